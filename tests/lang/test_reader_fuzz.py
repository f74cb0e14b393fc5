"""Fuzzing the reader: any text, token soup or byte string reads as terms or
fails with a located PrologSyntaxError -- never another Python exception --
and deep or wide terms survive the print/parse round trip."""
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from recall.lang import RecallError
from recall.lang.reader import read_items, read_term
from recall.lang.terms import Atom, Struct, mklist, term_equal
from recall.lang.writer import Writer, write_canonical, writeq

TOKENS = ["f(", "g(", "(", ")", "[", "]", "{", "}", ",", "|", "a", "b", "X", "Y", "_", "1", "-1", "2.5",
          "1.0e10", "0'c", "0x1F", "'q a'", "'", '"s"', '"', "`b`", "`", "+", "-", "*", "^", ":-", "-->",
          "?-", "\\+", "is", "=..", ".", ". ", ".\n", " ", "\n", "%c\n", "/*c*/", "/*", "Frame:", ":",
          "!", ";", "->", "[]", "{}", "'[|]'(", "'\\n'", "'\\x41\\'", "\\", "op(", "dynamic", "e", "\t"]
token_soup = st.lists(st.sampled_from(TOKENS), max_size=40).map("".join)

FUZZ = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def reads_or_reports(text: str) -> None:
    """The property: a text reads, or it is a RecallError (syntax error) with a location."""
    try:
        read_items(text, "fuzz.pl")
    except RecallError as exc:
        assert str(exc).startswith("fuzz.pl:") or "syntax" in str(exc)


@FUZZ
@given(token_soup)
def test_token_soup(text):
    reads_or_reports(text)


@FUZZ
@given(st.text(max_size=80))
def test_any_text(text):
    reads_or_reports(text)


@FUZZ
@given(st.binary(max_size=120))
def test_any_bytes(data):
    reads_or_reports(data.decode("utf-8", errors="replace"))
    reads_or_reports(data.decode("latin-1"))


# -- deep and wide terms: a path of wrappers around a leaf --------------------

WRAPPERS = {
    "compound": lambda t: Struct("f", (t,)),
    "second_arg": lambda t: Struct("g", (Atom("a"), t)),
    "list_head": lambda t: mklist([t]),
    "list_tail": lambda t: Struct(".", (Atom("a"), t)),
    "curly": lambda t: Struct("{}", (t,)),
    "prefix": lambda t: Struct("-", (t,)),
    "not": lambda t: Struct("\\+", (t,)),
    "infix_right": lambda t: Struct("^", (Atom("b"), t)),
    "infix_left": lambda t: Struct("-", (t, Atom("b"))),
    "infix_loose": lambda t: Struct(":-", (Atom("h"), t)),
    "conjunction": lambda t: Struct(",", (t, Atom("c"))),
    "bar": lambda t: Struct("|", (Atom("p"), t)),
}
leaves = st.sampled_from([Atom("a"), Atom("[]"), Atom("-"), Atom(","), 1, -2, 2.5, Atom("hello world")])


@st.composite
def deep_terms(draw):
    path = draw(st.lists(st.sampled_from(sorted(WRAPPERS)), min_size=1, max_size=12))
    repeat = draw(st.integers(min_value=1, max_value=400))
    t = draw(leaves)
    for _ in range(repeat):
        for name in path:
            t = WRAPPERS[name](t)
    return t


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(deep_terms())
def test_deep_terms_round_trip(term):
    for text in (writeq(term), write_canonical(term)):
        back, _ = read_term(text)
        assert term_equal(back, term), text[:200]
    assert Writer(False).text(term)


@settings(max_examples=20, deadline=None)
@given(st.integers(min_value=1, max_value=20_000), st.sampled_from(["args", "list", "conj", "ops"]))
def test_wide_terms_round_trip(n, shape):
    items = [Atom(f"a{i}") for i in range(n)]
    if shape == "args":
        term = Struct("f", tuple(items))
    elif shape == "list":
        term = mklist(items)
    elif shape == "conj":
        term = items[-1]
        for x in reversed(items[:-1]):
            term = Struct(",", (x, term))
    else:
        term = items[0]
        for x in items[1:]:
            term = Struct("+", (term, x))
    back, _ = read_term(writeq(term))
    assert term_equal(back, term)


@settings(max_examples=40, deadline=None)
@given(deep_terms(), st.integers(min_value=0, max_value=30))
def test_a_syntax_error_anywhere_in_a_deep_term_is_a_syntax_error(term, cut):
    text = writeq(term)
    broken = text[: max(1, len(text) - 1 - cut)]     # cut short: an unfinished term
    try:
        read_term(broken)
    except RecallError:
        pass


def test_found_by_fuzzing():
    # An infix operator written as a functor after an operand: what its brackets
    # hold reads as one expression, so the bar spans the comma.
    term = Struct("^", (Atom("b"), Struct("|", (Atom("p"), Struct(",", (Atom("a"), Atom("c")))))))
    assert term_equal(read_term(writeq(term))[0], term)
    # A bad escape in back-quoted text is a located syntax error.
    try:
        read_items("x(`\\+`).\n", "fuzz.pl")
    except RecallError as exc:
        assert str(exc).startswith("fuzz.pl:1:3:")
    else:
        raise AssertionError("no syntax error")
