"""Text to terms: the Lark LALR parser plus the operator-precedence resolver.

`read_items` turns a whole source text into clauses and frames, or raises one
`PrologSyntaxError` -- nothing is returned for a text with an error, which is
how a file with an error loads nothing.
"""
from __future__ import annotations

import _thread
import functools
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .digest import content_hash
from .errors import PrologSyntaxError
from .memory import gc_paused, poll_memory
from .operators import STANDARD, OpTable
from .record import Record
from .terms import DOT, NIL, Atom, Struct, Var, mklist
from .token_text import float_value, int_value, string_term, unescape

if TYPE_CHECKING:
    from lark import Lark, Token
    from lark.exceptions import UnexpectedInput

# Lark is imported when the first text is parsed, not with this module: a
# run whose texts all come from the parse cache never needs it.


class Clause(Record):
    FIELDS = ("term", "varnames", "line")
    # Slots: a fact file's clauses are 10^5-10^6 of these (made, then freed).
    # `ground`: True for a clause the fast path read -- a ground fact, which
    # the consult adds without walking it again (lang.consult). Not a field:
    # the same clause read by Lark is equal to it.
    __slots__ = ("term", "varnames", "line", "ground")

    def __init__(self, term: Any, varnames: dict[str, Var], line: int) -> None:
        self.term = term
        self.varnames = varnames
        self.line = line
        self.ground = False

    def __reduce__(self) -> tuple:
        # A call per clause for the unpickler, not a state dict (the parse cache).
        if self.ground:
            return (ground_fact, (self.term, self.line))
        return (Clause, (self.term, self.varnames, self.line))


def ground_fact(term: Any, line: int) -> Clause:
    """A clause the fast path read (Clause.ground). Made without __init__:
    one call per fact read or unpickled, not two."""
    clause = _new_clause(Clause)
    clause.term = term
    clause.varnames = {}
    clause.line = line
    clause.ground = True
    return clause


_new_clause = object.__new__


def fact_key(item: Any) -> tuple[str, int] | None:
    """The predicate of a ground fact the fast path read (not a directive
    such as `':-'(op(...))`), which a consult may add with others of a run;
    None for any other item."""
    if type(item) is not Clause or not item.ground:
        return None
    term = item.term
    if type(term) is not Struct or term.name in (":-", "?-"):
        return None
    return (term.name, len(term.args))


def fact_run(items: list, start: int) -> tuple[tuple[str, int] | None, int]:
    """The predicate of the run of ground facts (fact_key) that starts at
    items[start], and where the run ends; (None, start + 1) when the item
    is not such a fact."""
    key = fact_key(items[start])
    end = start + 1
    if key is not None:
        while end < len(items) and fact_key(items[end]) == key:
            end += 1
    return key, end


class FactRun(Record):
    """Consecutive ground facts of one predicate, as the parse cache keeps
    them for a consult (lang.parse_cache): one record for the run, not one
    clause each, and the consult adds it in one pass. read_items never
    returns one."""

    FIELDS = ("name", "arity", "terms", "lines")
    __slots__ = FIELDS

    def __init__(self, name: str, arity: int, terms: list[Any], lines: list[int]) -> None:
        self.name = name
        self.arity = arity
        self.terms = terms
        self.lines = lines

    def __reduce__(self) -> tuple:
        return (FactRun, (self.name, self.arity, self.terms, self.lines))

    def clauses(self) -> list[Clause]:
        return [ground_fact(term, line) for term, line in zip(self.terms, self.lines)]


class FrameText(Record):
    FIELDS = ("name", "slots", "line")

    def __init__(self, name: str, slots: list[tuple[Any, Any, dict[str, Var]]], line: int) -> None:
        self.name = name
        self.slots = slots              # (key, value, varnames of that value)
        self.line = line


class ReadContext(Record):
    FIELDS = ("source", "text", "ops", "flags")

    def __init__(self, source: str, text: str, ops: OpTable, flags: dict[str, Any] | None = None) -> None:
        self.source = source
        self.text = text
        self.ops = ops
        self.flags = {} if flags is None else flags


# ---------------------------------------------------------------------------
# The post-lexer: newlines end a slot inside a frame body, nowhere else.

class _FramePostLexer:
    always_accept = ("_NL",)

    def process(self, stream: Iterator[Token]) -> Iterator[Token]:
        in_body = False
        header = False
        depth = 0
        line_start = True
        for tok in stream:
            kind = tok.type
            if kind == "FRAME_START":
                header = True
                yield tok
                continue
            if header:
                if kind == "LBRACE":
                    header, in_body, depth, line_start = False, True, 0, True
                if kind != "_NL":
                    yield tok
                continue
            if not in_body:
                if kind != "_NL":
                    yield tok
                continue
            if kind == "_NL":
                if depth == 0:
                    line_start = True
                    yield tok
                continue
            if depth == 0 and kind == "RBRACE":
                in_body = False
                yield tok
                continue
            if depth == 0 and line_start and kind == "SYMATOM" and tok.value == ":":
                line_start = False
                yield type(tok).new_borrow_pos("SLOT_COLON", ":", tok)
                continue
            if kind in ("LPAR", "LSQB", "LBRACE", "EMPTY_LIST_F", "NAME_F", "QATOM_F",
                        "SYMATOM_F", "SEMI_F", "EMPTY_CURLY_F"):
                if kind in ("LPAR", "LSQB", "LBRACE"):
                    depth += 1
            elif kind in ("RPAR", "RSQB", "RBRACE"):
                depth -= 1
            yield tok


GRAMMAR_FORMAT = b"recall-grammar-1\n"


@functools.lru_cache(maxsize=1)
def _parser() -> Lark:
    """The Lark parser of grammar.lark. Building its LALR tables takes 0.14
    to 0.25 s here (loading them 0.01 s), so they are kept in the cache directory -- not
    by Lark's own cache= (which unpickles its file before any check and
    writes it through symlinks) but as an authenticated entry of
    lang.cache_dir, read back only once its MAC is verified."""
    grammar = Path(__file__).with_name("grammar.lark").read_text(encoding="utf-8")
    from lark import Lark

    from . import cache_dir as cache

    options = dict(parser="lalr", lexer="basic", maybe_placeholders=False)
    local = dict(postlex=_FramePostLexer(), transformer=_CALLBACKS)     # not kept: code of this module
    where = cache.cache_dir()
    path = None
    if where is not None:
        import lark
        h = content_hash(GRAMMAR_FORMAT + grammar.encode() + repr(sorted(options.items())).encode()
                           + lark.__version__.encode())
        path = where / f"grammar-{h.hexdigest()[:32]}.lark"
        there, kept = cache.load_pickle(path, GRAMMAR_FORMAT)
        if type(kept) is dict and set(kept) == {"data", "memo"}:
            try:
                return Lark._load_from_dict(kept["data"], kept["memo"], **local)
            except Exception:
                pass
        if there:
            import sys
            print(f"recall: the grammar cache {path} is corrupt or stale; building it again", file=sys.stderr)
    parser = Lark(grammar, **options, **local)
    if path is not None:
        _keep_tables(parser, path)
    return parser


def _keep_tables(parser: Lark, path: Path) -> None:
    import pickle

    from lark.lark import Rule, TerminalDef

    from . import cache_dir as cache
    try:
        data, memo = parser.memo_serialize([TerminalDef, Rule])
        data["options"] = {k: v for k, v in data["options"].items() if k not in ("postlex", "transformer")}
        payload = pickle.dumps({"data": data, "memo": memo}, protocol=pickle.HIGHEST_PROTOCOL)
    except Exception:
        return
    cache.write_entry(path, GRAMMAR_FORMAT, payload)


# ---------------------------------------------------------------------------
# Building terms as the parser reduces: Lark calls one method per grammar rule
# the moment it reduces it, so no parse tree is kept and nothing recurses per
# nesting level. A run of operands and operators (expr, argexpr, cargexpr) is
# kept as a flat list of items; the rule that contains it resolves it against
# the operator table with the priority its position allows.

_NAME_KINDS = {"NAME", "QATOM", "SYMATOM", "SEMI", "COMMA", "BAR"}


@functools.lru_cache(maxsize=1)
def _no_token() -> Token:
    """The position of an item the text gives none for (line 1, column 1)."""
    from lark import Token
    return Token("X", "", line=1, column=1)


class _Item:
    __slots__ = ("kind", "value", "tok", "quoted", "number", "functor_group")

    def __init__(self, kind: str, value: Any, tok: Token, quoted: bool = False, number: bool = False,
                 functor_group: Any = None) -> None:
        self.kind = kind            # "term" or "name"
        self.value = value          # a term, or the operator/atom name
        self.tok = tok
        self.quoted = quoted
        self.number = number
        # A compound `op(...)` may be `X op (...)`: what its brackets hold read
        # as one expression (or the syntax error that reading it gives).
        self.functor_group = functor_group


class _Builder:
    """The reduction callbacks for one text. Variables are scoped to a clause,
    and to a slot key or a slot value in a frame."""

    def __init__(self, ctx: ReadContext, on_clause: Any = None) -> None:
        self.ctx = ctx
        self.on_clause = on_clause
        self.varnames: dict[str, Var] = {}
        self.key_varnames: dict[str, Var] = {}
        self.first_seen: dict[str, int] = {}    # where each variable first occurs

    def error(self, tok: Token, message: str, expected: list[str] | None = None) -> PrologSyntaxError:
        lines = self.ctx.text.splitlines()
        line = getattr(tok, "line", 1) or 1
        col = getattr(tok, "column", 1) or 1
        text_line = lines[line - 1] if 0 < line <= len(lines) else ""
        return PrologSyntaxError(message, self.ctx.source, line, col, text_line, expected)

    # -- operands -------------------------------------------------------------
    def var(self, tok: Token) -> Var:
        name = str(tok)
        if name == "_":
            return Var("_")
        v = self.varnames.get(name)
        if v is None:
            v = self.varnames[name] = Var(name)
            self.first_seen[name] = tok.start_pos
        elif tok.start_pos < self.first_seen[name]:
            self.first_seen[name] = tok.start_pos
        return v

    def take_varnames(self) -> dict[str, Var]:
        """The variables read since the last call, in the order they occur in
        the text (inner terms reduce first, but names keep source order)."""
        names, self.varnames = self.varnames, {}
        if len(names) > 1:
            names = dict(sorted(names.items(), key=lambda kv: self.first_seen[kv[0]]))
        self.first_seen = {}
        return names

    def atom_text(self, tok: Token) -> str:
        text = str(tok)
        kind = tok.type
        if kind.endswith("_F"):
            kind = kind[:-2]
        if kind == "QATOM":
            try:
                return unescape(text[1:-1], "'")
            except ValueError as exc:
                raise self.error(tok, str(exc)) from None
        if kind == "EMPTY_LIST":
            return "[]"
        if kind == "EMPTY_CURLY":
            return "{}"
        return text

    def item(self, node: Any) -> _Item:
        """A run element: a token becomes an operand or a name; a reduced
        bracketed construct already is an item."""
        if type(node) is _Item:
            return node
        kind = node.type
        if kind == "VAR":
            return _Item("term", self.var(node), node)
        if kind == "INT":
            return _Item("term", int_value(str(node)), node, number=True)
        if kind == "FLOAT":
            return _Item("term", float_value(str(node)), node, number=True)
        if kind == "STRING":
            try:
                return _Item("term", self._string(unescape(str(node)[1:-1], '"')), node)
            except ValueError as exc:
                raise self.error(node, str(exc)) from None
        if kind == "BACKQ":
            try:
                text = unescape(str(node)[1:-1], "`")
            except ValueError as exc:
                raise self.error(node, str(exc)) from None
            return _Item("term", mklist([ord(c) for c in text]), node)
        if kind == "CUT":
            return _Item("term", Atom("!"), node)
        if kind == "EMPTY_LIST":
            return _Item("term", NIL, node)
        if kind == "EMPTY_CURLY":
            return _Item("term", Atom("{}"), node)
        if kind in _NAME_KINDS:
            name = self.atom_text(node)
            if kind == "QATOM" and name in (",", "|"):
                return _Item("term", Atom(name), node)
            return _Item("name", name, node, quoted=kind == "QATOM")
        raise self.error(node, f"unexpected token {node!s}")

    def _string(self, text: str) -> Any:
        return string_term(text, self.ctx.flags.get("double_quotes", "string"))

    def resolve(self, run: list[_Item], max_priority: int) -> Any:
        return _Resolver(self, run, self.ctx.ops).parse_all(max_priority)

    # -- the grammar's rules, called by the parser as it reduces them ---------
    def start(self, children: list) -> list:
        return children

    def run(self, children: list) -> list[_Item]:
        return [self.item(c) for c in children]

    expr = argexpr = cargexpr = run

    def clause(self, children: list) -> Clause:
        run = children[0]
        clause = Clause(self.resolve(run, 1200), self.take_varnames(), run[0].tok.line)
        poll_memory()
        if self.on_clause is not None:
            self.on_clause(clause, self.ctx)
        return clause

    def compound(self, children: list) -> _Item:
        functor = children[0]
        args = tuple(self.resolve(run, 1200) for run in children[1:])
        name = self.atom_text(functor)
        if name == "[|]" and len(args) == 2:
            name = DOT     # SWI-Prolog 7's list constructor: '[|]'(H, T) is [H|T]
        group: Any = None
        if name in self.ctx.ops.infix:
            group = args[0]
            if len(args) > 1:
                # Read now, while the runs inside are fresh: `b^(p|a,c)` is b^((p|a),c)
                # only as a compound; as an operand the bar spans the comma.
                inside: list[_Item] = []
                for run in children[1:]:
                    if inside:
                        inside.append(_Item("name", ",", run[0].tok))
                    inside.extend(run)
                try:
                    group = self.resolve(inside, 1200)
                except PrologSyntaxError as exc:
                    group = exc
        return _Item("term", Struct(name, args), functor, functor_group=group)

    def group(self, children: list) -> _Item:
        run = children[0]
        return _Item("term", self.resolve(run, 1200), run[0].tok)

    def curly(self, children: list) -> _Item:
        run = children[0]
        return _Item("term", Struct("{}", (self.resolve(run, 1200),)), run[0].tok)

    def empty_list(self, children: list) -> _Item:
        return _Item("term", NIL, _no_token())

    def empty_curly(self, children: list) -> _Item:
        return _Item("term", Atom("{}"), _no_token())

    def list(self, children: list) -> _Item:
        tail: Any = NIL
        if len(children) >= 2 and type(children[-2]) is not list and children[-2].type == "BAR":
            tail = self.resolve(children[-1], 999)
            children = children[:-2]
        first = children[0][0].tok
        return _Item("term", mklist([self.resolve(run, 1200) for run in children], tail), first)

    def slotkey(self, children: list) -> Any:
        key = self.resolve(self.run(children), 1200)
        self.key_varnames = self.take_varnames()
        return key

    def slot(self, children: list) -> tuple[Any, Any, dict[str, Var]]:
        key, _colon, run = children
        value = self.resolve(run, 1200)
        names = self.take_varnames()
        names.update({k: v for k, v in self.key_varnames.items() if k not in names})
        self.key_varnames = {}
        return (key, value, names)

    def frame(self, children: list) -> FrameText:
        start, name_tok, *slots = children
        return FrameText(self.atom_text(name_tok), slots, start.line)


class _Resolver:
    """Operator-precedence parsing of a flat operand/operator run, following
    SWI-Prolog's leniency where ISO would reject (a prefix operator whose
    priority is too high for its context is still accepted). Pending
    operators wait on an explicit stack: `a:-b,c,...` with 10^6 goals or
    `- - - ... 1` does not recurse."""

    def __init__(self, builder: _Builder, items: list[_Item], ops: OpTable) -> None:
        self.b = builder
        self.ops = ops
        self.items = self._split_infix_calls(items)
        self.pos = 0

    def _split_infix_calls(self, items: list[_Item]) -> list[_Item]:
        """`1-(2-3)` lexes as `1` followed by the compound `-(2-3)`; after an
        operand, such a compound is an infix operator and a bracketed term."""
        out: list[_Item] = []
        for item in items:
            prev = out[-1] if out else None
            if item.functor_group is not None and prev is not None and \
                    item.value.name in self.ops.infix and \
                    (prev.kind == "term" or not self.ops.is_op(prev.value)):
                if isinstance(item.functor_group, PrologSyntaxError):
                    raise item.functor_group
                out.append(_Item("name", item.value.name, item.tok))
                out.append(_Item("term", item.functor_group, item.tok))
            else:
                out.append(item)
        return out

    def peek(self, offset: int = 0) -> _Item | None:
        i = self.pos + offset
        return self.items[i] if i < len(self.items) else None

    def parse_all(self, max_priority: int) -> Any:
        term = self.parse(max_priority)
        if self.pos < len(self.items):
            bad = self.items[self.pos]
            raise self.b.error(bad.tok, "operator expected", ["an infix operator", "'.'"])
        return term

    def _is_term_start(self, item: _Item | None) -> bool:
        if item is None:
            return False
        if item.kind == "term":
            return True
        name = item.value
        if name in (",", "|"):
            return False
        if name in self.ops.infix and name not in self.ops.prefix:
            # An infix operator right after a prefix operator: the prefix one is an atom,
            # unless what follows the infix one cannot continue an expression.
            return False
        return True

    def primary(self, max_priority: int) -> tuple[Any, int, str | None, int]:
        """The next operand: (term, priority, None, 0), or (None, priority,
        name, arg_max) for a prefix operator whose argument comes next."""
        item = self.peek()
        if item is None:
            last = self.items[-1].tok if self.items else None
            raise self.b.error(last, "unexpected end of term", ["a term"]) if last else \
                PrologSyntaxError("unexpected end of term", self.b.ctx.source, 1, 1)
        self.pos += 1
        if item.kind == "term":
            return item.value, 0, None, 0
        name = item.value
        nxt = self.peek()
        if name == "-" and not item.quoted and nxt is not None and nxt.number \
                and nxt.tok.start_pos == item.tok.end_pos:
            self.pos += 1
            return -nxt.value, 0, None, 0
        if name in self.ops.prefix and name not in (",", "|"):
            priority, kind = self.ops.prefix[name]
            if self._is_term_start(nxt):
                if priority > max_priority:
                    priority = max_priority
                return None, priority, name, priority if kind == "fy" else priority - 1
            return Atom(name), 0, None, 0
        if name in (",",):
            raise self.b.error(item.tok, "unexpected comma", ["a term"])
        if name == "|":
            raise self.b.error(item.tok, "unexpected '|'", ["a term"])
        return Atom(name), 0, None, 0

    def operator(self, max_priority: int, left_priority: int) -> tuple[str, int, int] | None:
        """Consume the infix or postfix operator that may follow an operand of
        `left_priority` here: (name, priority, right_max; -1 for postfix)."""
        item = self.peek()
        if item is None or item.kind != "name":
            return None
        name = item.value
        if name in self.ops.infix:
            priority, kind = self.ops.infix[name]
            left_max = priority if kind == "yfx" else priority - 1
            if priority > max_priority or left_priority > left_max:
                return None
            self.pos += 1
            return name, priority, priority if kind == "xfy" else priority - 1
        if name in self.ops.postfix:
            priority, kind = self.ops.postfix[name]
            left_max = priority if kind == "yf" else priority - 1
            if priority > max_priority or left_priority > left_max:
                return None
            self.pos += 1
            return name, priority, -1
        return None

    def parse(self, max_priority: int) -> Any:
        # Each pending entry is an operator still waiting for its right (or
        # only) argument: (name, priority, the level to resume, left or _PREFIX).
        pending: list[tuple[str, int, int, Any]] = []
        level = max_priority
        while True:
            term, priority, prefix, arg_max = self.primary(level)
            if prefix is not None:
                pending.append((prefix, priority, level, _PREFIX))
                level = arg_max
                continue
            left, left_priority = term, priority
            while True:
                op = self.operator(level, left_priority)
                if op is not None:
                    name, priority, right_max = op
                    if right_max < 0:
                        left, left_priority = Struct(name, (left,)), priority
                        continue
                    pending.append((name, priority, level, left))
                    level = right_max
                    break
                if not pending:
                    return left
                name, priority, level, lhs = pending.pop()
                left = Struct(name, (left,)) if lhs is _PREFIX else Struct(name, (lhs, left))
                left_priority = priority


_PREFIX = object()


class _Callbacks:
    """What Lark calls on each reduction: the builder of the text being read
    (a stack, so a read inside a read -- from a directive -- is safe)."""

    def __init__(self) -> None:
        self.builders: list[_Builder] = []

    def __getattr__(self, rule: str) -> Any:
        if rule.startswith("_") or rule.isupper():   # Lark probes for __default__ and terminal hooks
            raise AttributeError(rule)
        return lambda children: getattr(self.builders[-1], rule)(children)


_CALLBACKS = _Callbacks()
_LOCK = _thread.RLock()      # threading's own RLock, without importing threading at every start


# ---------------------------------------------------------------------------
# Public entry points.

_FRIENDLY = {
    "END": "'.' (end of clause)", "RPAR": "')'", "LPAR": "'('", "RSQB": "']'", "LSQB": "'['",
    "RBRACE": "'}'", "LBRACE": "'{'", "COMMA": "','", "BAR": "'|'", "VAR": "a variable",
    "NAME": "an atom", "QATOM": "a quoted atom", "SYMATOM": "a symbol atom", "INT": "a number",
    "FLOAT": "a number", "STRING": "a string", "SLOT_COLON": "':' after a slot name",
    "_NL": "a new line", "NAME_F": "a compound term", "CUT": "'!'", "SEMI": "';'",
}


_TERM_START = {"VAR", "NAME", "QATOM", "SYMATOM", "SEMI", "CUT", "INT", "FLOAT", "STRING",
               "BACKQ", "LPAR", "LSQB", "LBRACE", "EMPTY_LIST", "EMPTY_CURLY", "NAME_F",
               "QATOM_F", "SYMATOM_F", "SEMI_F", "EMPTY_LIST_F", "EMPTY_CURLY_F"}


def _friendly(expected: set[str]) -> list[str]:
    """Lark's terminal names, said the way a Prolog programmer would."""
    names = [_FRIENDLY[e] for e in ("RPAR", "RSQB", "RBRACE", "COMMA", "BAR", "END")
             if e in expected]
    if expected & _TERM_START:
        names.append("a term")
    if not names:
        names = sorted(_FRIENDLY.get(e, e) for e in expected if not e.startswith("__"))
    return names


def _syntax_error_from_lark(exc: UnexpectedInput, ctx: ReadContext) -> PrologSyntaxError:
    from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedToken
    lines = ctx.text.splitlines()
    line = getattr(exc, "line", None) or (len(lines) or 1)
    col = getattr(exc, "column", None) or 1
    if line == -1 or col == -1:
        line, col = max(1, len(lines)), (len(lines[-1]) + 1 if lines else 1)
    text_line = lines[line - 1] if 0 < line <= len(lines) else ""
    if isinstance(exc, UnexpectedCharacters):
        ch = ctx.text[exc.pos_in_stream] if exc.pos_in_stream < len(ctx.text) else "end of file"
        if ch in "'\"`":
            msg = "unterminated quoted text"
        else:
            msg = f"illegal character {ch!r}"
        return PrologSyntaxError(msg, ctx.source, line, col, text_line)
    if isinstance(exc, UnexpectedEOF) or (isinstance(exc, UnexpectedToken) and exc.token.type == "$END"):
        expected = set(getattr(exc, "expected", ()) or ())
        msg = "unexpected end of file" + (" (missing '.' at the end of a clause?)" if "END" in expected else "")
        stripped = ctx.text.rstrip()
        line = stripped.count("\n") + 1
        last = stripped.splitlines()[-1] if stripped else ""
        return PrologSyntaxError(msg, ctx.source, line, len(last) + 1, last, _friendly(expected))
    assert isinstance(exc, UnexpectedToken)
    tok = exc.token
    shown = str(tok).replace("\n", "\\n")
    msg = f"unexpected {shown!r}"
    if tok.type == "END":
        msg = "unexpected end of clause"
    return PrologSyntaxError(msg, ctx.source, line, col, text_line, _friendly(set(exc.expected)))


def read_items(text: str, source: str = "<string>", ops: OpTable | None = None,
               flags: dict[str, Any] | None = None,
               on_clause: Any = None, fast: bool = True) -> list[Clause | FrameText]:
    """Parse a whole text. `on_clause(clause, ctx)` is called as each clause is
    read so that `:- op/3` directives can change how later clauses read.
    `fast=False` reads it all with Lark: the reference the fast path is
    tested against.

    Each clause is tried by the fast path (lang/fact_reader.py); a run of
    clauses it declines goes to Lark as one slice of the text, read with the
    true line and column of its start, so terms, lines and errors are the ones
    a Lark parse of the whole text gives. A run ends at a '.' after which the
    fast path reads a fact; if that '.' was not the end of a clause after all
    (it sat in quoted text or a comment) the slice fails, and the rest of the
    text is read by Lark in one piece -- as it is when it has a syntax error,
    so the error is Lark's, located as before. `on_clause` may only change
    ctx.ops and ctx.flags (what is undone when a slice is read again)."""
    ctx = ReadContext(source, text, ops if ops is not None else STANDARD.copy(), flags or {})
    with gc_paused():        # terms are trees: reference counting frees them
        if not fast:
            return _read_slice(_parser(), ctx, on_clause, 0, len(text), 1)[0]
        return _read_all(ctx, on_clause)


def _read_all(ctx: ReadContext, on_clause: Any) -> list[Clause | FrameText]:
    """The fast path where it reads, Lark for the runs it declines. The
    parser is made (importing Lark and loading its tables: 0.1 s of a start)
    only when a run needs it, so a text of facts alone -- a ground query such
    as `true` -- never waits for it."""
    # Imported here: their regexes are compiled on import, and a warm start
    # (everything from the caches) reads no text at all.
    from .fact_reader import read_fact, skip_layout
    from .fact_shapes import Shapes
    text = ctx.text
    n = len(text)
    items: list[Clause | FrameText] = []
    pos = skip_layout(text, 0)
    line, counted = 1 + text.count("\n", 0, pos), pos        # the line of `counted`
    fact_flags = ctx.flags
    shapes = Shapes()
    while pos < n:
        double_quotes = fact_flags.get("double_quotes", "string")
        got = shapes.read(text, pos, double_quotes) if shapes.last is not None else None
        if got is None:
            got = read_fact(text, pos, double_quotes)
            if got is not None:
                shapes.learn(got[0], text, pos, got[1])
        if got is not None:
            line += text.count("\n", counted, pos)
            counted = pos
            term, end = got
            clause = ground_fact(term, line)
            poll_memory()
            if on_clause is not None:
                on_clause(clause, ctx)
            items.append(clause)
            pos = skip_layout(text, end)
            continue
        line += text.count("\n", counted, pos)
        counted = pos
        end = _slow_run_end(text, pos)
        read, end = _read_slice(_parser(), ctx, on_clause, pos, end, line)
        items.extend(read)
        pos = skip_layout(text, end)
    return items


def _slow_run_end(text: str, pos: int) -> int:
    """Where the run of clauses the fast path declines, from `pos`, may end:
    after a '.' that the fast path can read a fact after, or the end of text."""
    from .fact_reader import next_end, read_fact, skip_layout
    end = next_end(text, pos)
    while end is not None:
        after = skip_layout(text, end + 1)
        if after >= len(text) or read_fact(text, after, "string") is not None:
            return end + 1
        end = next_end(text, end + 1)
    return len(text)


def _read_slice(parser: Lark, ctx: ReadContext, on_clause: Any, start: int, end: int,
                line: int) -> tuple[list[Clause | FrameText], int]:
    """Lark on text[start:end] (`line`: the line of `start`), and where the
    reading ended. A slice that fails before the end of the text is read
    again to the end of the text: its '.' sat in quoted text or a comment."""
    from lark.exceptions import UnexpectedInput
    text = ctx.text
    kept = (dict(ctx.ops.prefix), dict(ctx.ops.infix), dict(ctx.ops.postfix), dict(ctx.flags))
    with _LOCK:
        _CALLBACKS.builders.append(_Builder(ctx, on_clause))
        try:
            return _parse_slice(parser, text, start, end, line), end
        except (UnexpectedInput, PrologSyntaxError) as exc:
            if end >= len(text):
                if isinstance(exc, PrologSyntaxError):
                    raise
                raise _syntax_error_from_lark(exc, ctx) from None
        finally:
            _CALLBACKS.builders.pop()
    ctx.ops.prefix, ctx.ops.infix, ctx.ops.postfix = kept[0], kept[1], kept[2]
    ctx.flags.clear()
    ctx.flags.update(kept[3])
    return _read_slice(parser, ctx, on_clause, start, len(text), line)


def _parse_slice(parser: Lark, text: str, start: int, end: int, line: int) -> list:
    """Lark's parse of text[start:end] with positions counted from the
    start of `text`, without copying it or counting its lines again."""
    if start == 0 and end == len(text):
        return parser.parse(text)
    from lark.utils import TextSlice
    piece = TextSlice(text, start, end)
    try:
        from lark.lexer import LexerState, LexerThread, LineCounter
        counter = LineCounter("\n")
        counter.char_pos, counter.line = start, line
        counter.line_start_pos = text.rfind("\n", 0, start) + 1
        counter.column = start - counter.line_start_pos + 1
        frontend = parser.parser
        stream = LexerThread(frontend.lexer, LexerState(piece, counter))
        run = frontend.parser.parse
    except (ImportError, AttributeError, TypeError):     # another Lark: its public way (counts the lines)
        return parser.parse(piece)
    return run(stream, "start")


def read_term(text: str, source: str = "<query>", ops: OpTable | None = None,
              flags: dict[str, Any] | None = None, read: Any = None) -> tuple[Any, dict[str, Var]]:
    """One term from text, with or without its final '.'. `read(text, source,
    ops, flags)` reads the items (default read_items): for texts read again
    run after run, such as stored episodes, lang.parse_cache.read_cached
    reads them through the parse cache."""
    stripped = text.rstrip()
    if not stripped.endswith(".") or stripped.endswith(("..", "=..")) and not stripped.endswith(" ."):
        text = stripped + " ."
    items = (read or read_items)(text, source, ops, flags)
    clauses = [i for i in items if isinstance(i, Clause)]
    if len(clauses) != 1 or len(items) != 1:
        raise PrologSyntaxError("expected exactly one term", source, 1, 1, text.splitlines()[0] if text else "")
    return clauses[0].term, clauses[0].varnames
