"""The product check run when the kb loads: a product the cell cannot make
is an input error that names the fact and where it is written.

What makes a product unusable is kb data (product_checks.kb:
`product_problem(Fact, Message)` -- a precedence cycle, a component without a
mate, a place the arm cannot reach, ...); this module runs it and finds the
file and line of each Fact among the consulted clauses, so the message reads
`kb/products/gearbox.kb:97: precedence cycle in product gearbox: ...`.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from recall.lang import Engine, RecallError, writeq
from recall.lang.cache_dir import cache_dir, read_entry, subdir, write_entry
from recall.lang.compile import decompile
from recall.lang.terms import Struct, Var, deref, resolve, variables_of

CHECK_PREDICATE = ("product_problem", 2)
CHECK_FORMAT = b"recall-product-check-2\n"     # -2: MAC-authenticated (lang.cache_dir)


class ProductError(RecallError):
    """A product whose knowledge is inconsistent or that the cell cannot make."""

    def __init__(self, problems: list[Problem]) -> None:
        self.problems = problems
        first = problems[0].text()
        more = len(problems) - 1
        super().__init__(first + (f" (and {more} more problem{'s' * (more != 1)} in the product kb)" if more else ""))


@dataclass(frozen=True)
class Problem:
    fact: str            # the fact as the kb holds it
    message: str
    where: str | None    # file:line of the fact, when a consulted clause holds it

    def text(self) -> str:
        return f"{self.where}: {self.message}" if self.where else f"{self.message} ({self.fact})"


def problems(engine: Engine) -> list[Problem]:
    """Every product_problem/2 of the engine's kb, located, in the order found."""
    if CHECK_PREDICATE not in engine.preds:
        return []
    f, m = Var(), Var()
    out: list[Problem] = []
    seen: set[tuple[str, str]] = set()
    for _ in engine.run(Struct("product_problem", (f, m))):
        fact, message = resolve(f), deref(m)
        text = message.name if hasattr(message, "name") else writeq(message)
        key = (writeq(fact), text)
        if key in seen:
            continue
        seen.add(key)
        out.append(Problem(key[0], text, location(engine, fact)))
    return out


def check(engine: Engine) -> None:
    """Raise ProductError when the kb holds a product the cell cannot make.

    The answer depends only on the consulted files, so a kb that passed is
    remembered (keyed by the files' contents, beside the parse cache) and
    not checked again; a situation file, facts that no check reads, does
    not change the key."""
    marker = _marker(engine)
    if marker is not None and read_entry(marker, CHECK_FORMAT)[1] == b"":
        return
    found = problems(engine)
    if found:
        raise ProductError(found)
    if marker is not None:
        write_entry(marker, CHECK_FORMAT, b"")


def _marker(engine: Engine) -> Path | None:
    from recall.kb.sources import SITUATION_FACTS, kb_digest
    where = cache_dir()
    digest = kb_digest(engine, CHECK_FORMAT, SITUATION_FACTS) if where is not None else None
    checked = subdir("checked") if digest is not None else None
    return None if checked is None else checked / digest.hexdigest()


def location(engine: Engine, fact: object) -> str | None:
    """file:line of the consulted clause whose head is `fact`."""
    fact = deref(fact)
    if type(fact) is not Struct or variables_of(fact):
        return None
    pred = engine.preds.get((fact.name, len(fact.args)))
    if pred is None:
        return None
    for clause in pred.clauses:
        if clause.erased or clause.body or clause.source is None:
            continue
        head = decompile(clause.head)
        if resolve(head) == fact:
            return f"{clause.source}:{clause.line}" if clause.line else clause.source
    return None
