"""print -> parse is the identity: writeq's text reads back as the same term."""
from hypothesis import given, settings
from hypothesis import strategies as st

from recall.lang.reader import read_term
from recall.lang.terms import Atom, PString, Struct, Var, mklist
from recall.lang.writer import writeq

from .support import variant

ATOM_NAMES = ["a", "foo", "fooBar", "x_1", "[]", "{}", "!", ";", ",", "|", "-", "+", "*", "=",
              ":-", "-->", "\\+", "is", "mod", "dynamic", "'", "hello world", "A", "_x", "é",
              "a\nb", "\\", "", "[", "]", "{", "}", "(", "->", ".", "a.b", "=..", "@", "#", "$"]
OPERATORS_2 = [",", ";", "->", ":-", "=", "is", "+", "-", "*", "/", "//", "mod", "^", "**",
               ":", "=..", "<", "|", "\\="]
OPERATORS_1 = ["-", "+", "\\+", "\\", ":-", "?-", "dynamic"]

atoms = st.sampled_from(ATOM_NAMES).map(Atom)
ints = st.integers(min_value=-(10 ** 30), max_value=10 ** 30)
floats = st.floats(allow_nan=False, allow_infinity=False)
strings = st.text(alphabet="ab \"'\\\n", max_size=4).map(PString)
variables = st.sampled_from(["X", "Y", "_G1"]).map(lambda n: _var(n))

_VARS: dict[str, Var] = {}


def _var(name: str) -> Var:
    return _VARS.setdefault(name, Var(name))


def compounds(children):
    named = st.tuples(st.sampled_from(["f", "g", "'A'", "foo bar", "[]", "{}", "-", "."]),
                      st.lists(children, min_size=1, max_size=3)).map(
        lambda t: Struct(t[0].strip("'"), tuple(t[1])))
    binary = st.tuples(st.sampled_from(OPERATORS_2), children, children).map(
        lambda t: Struct(t[0], (t[1], t[2])))
    unary = st.tuples(st.sampled_from(OPERATORS_1), children).map(lambda t: Struct(t[0], (t[1],)))
    lists = st.tuples(st.lists(children, max_size=3), st.one_of(st.just(Atom("[]")), children)).map(
        lambda t: mklist(t[0], t[1]) if t[0] else t[1])
    curly = children.map(lambda c: Struct("{}", (c,)))
    return st.one_of(named, binary, unary, lists, curly)


terms = st.recursive(st.one_of(atoms, ints, floats, strings, variables), compounds, max_leaves=12)


@settings(max_examples=600, deadline=None)
@given(terms)
def test_writeq_reads_back(term):
    text = writeq(term)
    back, _ = read_term(text)
    assert variant(back, term), f"{text!r} read back as {writeq(back)!r}"
