"""Terms nested 10^5 and 10^6 deep: read, written, unified, compared, copied,
asserted and called with no RecursionError (nothing recurses in Python per
nesting level), and a deep query does not end a piped top-level session."""
import io
import subprocess
import sys

import pytest

from recall.lang import Engine, PrologSyntaxError
from recall.lang.reader import read_items, read_term
from recall.lang.terms import Atom, Struct, Var, compare_terms, copy_term, deref, term_equal, to_list
from recall.lang.writer import Writer, write_canonical, writeq

N = 100_000


def nested(n: int, open_: str, close: str, leaf: str = "a") -> str:
    return open_ * n + leaf + close * n


FORMS = {
    "compound": nested(N, "f(", ")"),
    "cons": nested(N, "'[|]'(1,", ")", "[]"),
    "right_operators": "a" + "^a" * N,             # xfy: a^(a^(...))
    "left_operators": "a" + "-a" * N,              # yfx: ((a-a)-a)...
    "prefix_operators": "\\+ " * N + "a",
    "lists": nested(N, "[", "]"),
    "conjunction": ", ".join(["true"] * N),
}
# What writeq prints for each (None: read it back and compare the terms).
WRITTEN = {
    "compound": FORMS["compound"],
    "cons": "[" + ",".join(["1"] * N) + "]",
    "right_operators": FORMS["right_operators"],
    "left_operators": FORMS["left_operators"],
    "prefix_operators": None,
    "lists": FORMS["lists"],
    "conjunction": ",".join(["true"] * N),
}


def depth(t) -> int:
    """Nesting depth along the deepest path (iterative)."""
    best = 0
    stack = [(t, 1)]
    while stack:
        x, d = stack.pop()
        x = deref(x)
        if type(x) is Struct:
            best = max(best, d)
            stack.extend((a, d + 1) for a in x.args)
    return best


@pytest.mark.parametrize("form", sorted(FORMS))
def test_deep_term_reads_and_writes(form):
    term, _ = read_term(FORMS[form])
    assert depth(term) >= N - 1
    written = writeq(term)
    if WRITTEN[form] is None:
        assert term_equal(read_term(written)[0], term)
    else:
        assert written == WRITTEN[form]
    assert Writer(False).text(term) == written.replace("'[|]'", "")
    canonical = write_canonical(term)
    assert canonical.count("(") >= N - 1 or form in ("cons", "lists")
    if form == "cons":
        assert len(to_list(term)) == N


def test_cons_notation_is_a_list():
    assert term_equal(read_term(nested(1000, "'.'(1,", ")", "[]"))[0], read_term(nested(1000, "'[|]'(1,", ")", "[]"))[0])


@pytest.fixture(scope="module")
def engine():
    return Engine()


def with_other_bottom(t):
    """A copy of `t` whose deepest leaf is another atom."""
    t = copy_term(t)
    node = t
    while True:
        args = list(node.args)
        k = next((i for i, x in enumerate(args) if type(deref(x)) is Struct), len(args) - 1)
        child = deref(args[k])
        if type(child) is not Struct:
            args[k] = Atom("zz")
            node.args = tuple(args)
            return t
        node = child


@pytest.mark.parametrize("form", ["compound", "cons", "left_operators"])
def test_deep_term_unify_compare_copy_assert_call(engine, form):
    a, _ = read_term(FORMS[form])
    b = copy_term(a)
    assert engine.unify(a, b) and term_equal(a, b) and compare_terms(a, b) == 0
    # A different leaf at the bottom: unification fails, the order is decided there.
    other = with_other_bottom(a)
    assert compare_terms(a, other) != 0 and not term_equal(a, other) and not engine.once(Struct("=", (a, other)))
    engine.add_clause(Struct("deep_fact", (a,)))
    x = Var()
    assert engine.once(Struct("deep_fact", (x,)))
    assert engine.once(Struct("deep_fact", (copy_term(a),)))
    assert engine.once(Struct("copy_term", (a, Var())))
    assert engine.once(Struct("==", (a, copy_term(a))))
    assert engine.once(Struct("ground", (a,)))
    assert engine.once(Struct("term_variables", (a, Var())))


def test_deep_goals_are_called(engine):
    conj, _ = read_term(FORMS["conjunction"])
    assert engine.once(conj)
    nots, _ = read_term("\\+ " * (N - 1) + "\\+ fail")        # an even number of \+ around fail
    assert not engine.once(nots)
    engine.consult_text("deep_rule :- X = " + FORMS["compound"] + ", Y = X, Y == X.\n", "deep.pl")
    assert engine.once_text("deep_rule") is not None


def test_deep_arithmetic_is_evaluated_in_the_same_order(engine):
    total = "0" + "+1" * N                                    # yfx: ((0+1)+1)...
    assert engine.once_text(f"X is {total}, X =:= {N}") is not None
    assert engine.once_text("X is " + "-(" * N + "7" + ")" * N + ", X =:= 7") is not None
    # The first error left to right is the one raised, as at any depth.
    err = engine.once_text(f"catch(_ is {total} + foo + _, error(E, _), true)")
    assert err is not None and writeq(err["E"]) == "type_error(evaluable,foo/0)"


def test_deep_term_in_a_file_and_in_a_frame_slot():
    text = "p(" + FORMS["compound"] + ").\nFrame: deep {\nvalue: " + FORMS["cons"] + "\n}\n"
    e = Engine()
    e.consult_text(text, "deep.kb")
    sol = e.once_text("get_value(deep, value, V), length(V, N)")
    assert sol["N"] == N
    assert e.once_text("p(X), X = f(Y), Y == f(f(a))") is None
    assert e.once_text("p(X), copy_term(X, Y), X == Y") is not None
    e.out = io.StringIO()
    assert e.once_text("show_frame(deep)") is not None
    assert e.out.getvalue().count("1") >= N


def test_syntax_error_in_a_deep_term_is_located():
    text = "x :- " + nested(N, "f(", ")").replace("a", "a b", 1) + ".\n"
    with pytest.raises(PrologSyntaxError) as info:
        read_items(text, "deep.pl")
    assert info.value.line == 1 and info.value.column == 5 + 2 * N + 3
    assert "operator expected" in info.value.message


def test_million_deep():
    n = 1_000_000
    text = nested(n, "f(", ")")
    term, _ = read_term(text)
    assert writeq(term) == text
    assert write_canonical(term) == text
    copy = copy_term(term)
    e = Engine()
    assert e.unify(term, copy) and term_equal(term, copy) and compare_terms(term, copy) == 0
    e.add_clause(Struct("million", (term,)))
    assert e.once(Struct("million", (copy,)))
    assert e.once(Struct("million", (Var(),)))


def test_piped_top_level_survives_a_deep_query(tmp_path):
    queries = ("X = " + FORMS["compound"] + ", Y = X, Y == X, write(deep_ok), nl.\n"
               "Z = " + FORMS["cons"] + ", length(Z, N).\n"
               "W = 1.\n")
    p = subprocess.run([sys.executable, "-m", "recall.repl.cmd_repl", "--no-kb"], input=queries,
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    assert "Traceback" not in p.stderr and "RecursionError" not in p.stderr + p.stdout
    assert "deep_ok" in p.stdout
    assert f"N = {N}." in p.stdout
    assert p.stdout.rstrip().endswith("W = 1.")
