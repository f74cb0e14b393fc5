"""The fast path for facts (lang/fact_reader.py) against the Lark path: a text
of generated facts and other clauses reads as the same items, lines,
variable names, operator table and flags either way (read_items(fast=False)
is Lark alone), or fails with the same located error; the fact shapes are
taken by the fast path, and the clauses it must decline are declined."""
from __future__ import annotations

import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from recall.lang import Engine
from recall.lang.consult import _apply_op_directive
from recall.lang.errors import PrologSyntaxError
from recall.lang.fact_reader import read_fact
from recall.lang.operators import STANDARD
from recall.lang.reader import Clause, FrameText, _parser, read_items
from recall.lang.terms import DOT, NIL, Atom, PString, Struct, Var, deref

# -- comparing the two paths ---------------------------------------------------

def shape(t: object, names: dict[int, int]) -> object:
    """A term as plain data, exact about types: NIL is not '[]', 1 is not 1.0,
    -0.0 is not 0.0; variables by order of first appearance."""
    t = deref(t)
    if type(t) is Struct:
        return ("S", t.name, tuple(shape(a, names) for a in t.args))
    if type(t) is Atom:
        return ("NIL",) if t is NIL else ("A", t.name)
    if type(t) is PString:
        return ("P", t.value)
    if type(t) is float:
        return ("F", repr(t))
    if type(t) is int:
        return ("I", t)
    if type(t) is Var:
        return ("V", names.setdefault(id(t), len(names)))
    raise AssertionError(f"unexpected {t!r}")


def item_shape(item: Clause | FrameText) -> object:
    names: dict[int, int] = {}
    if isinstance(item, Clause):
        term = shape(item.term, names)
        return ("C", term, [(k, shape(v, names)) for k, v in item.varnames.items()], item.line)
    slots = [(shape(k, names), shape(v, names), [(n, shape(x, names)) for n, x in vn.items()])
             for k, v, vn in item.slots]
    return ("F", item.name, slots, item.line)


def read_both(text: str) -> tuple[object, object]:
    """What each path makes of `text`, as consult reads it (op/3 and
    set_prolog_flag/2 directives applied as they are read)."""
    out = []
    for fast in (True, False):
        ops, flags = STANDARD.copy(), {}
        try:
            items = read_items(text, "t.pl", ops, flags, _apply_op_directive(), fast=fast)
        except PrologSyntaxError as exc:
            out.append(("error", str(exc), exc.args))
        else:
            out.append(([item_shape(i) for i in items], sorted(ops.prefix.items()),
                        sorted(ops.infix.items()), sorted(ops.postfix.items()), sorted(flags.items())))
    return out[0], out[1]


def fast_only(text: str) -> object:
    got = read_fact(text, 0, "string")
    return None if got is None else (shape(got[0], {}), got[1])


# -- generated facts -----------------------------------------------------------

OP_NAMES = ["is", "mod", "rem", "xor", "dynamic", "table", "spy", "as", "div", "rdiv"]
names = st.one_of(st.from_regex(r"[a-z][A-Za-z0-9_]{0,6}", fullmatch=True), st.sampled_from(OP_NAMES))
ATOM_CHARS = st.characters(codec="utf-8", exclude_categories=("Cs",))
GOOD_ESCAPES = ["\\n", "\\t", "\\\\", "\\'", '\\"', "\\x41\\", "\\101\\", "\\e", "\\s", "\\z", "\\\n"]


def quoted(quote: str) -> st.SearchStrategy[str]:
    """Quoted text whose escapes are all valid, in the several spellings."""
    def render(parts: list[str]) -> str:
        out = []
        for p in parts:
            if p in GOOD_ESCAPES:
                out.append(p)
            elif p == quote:
                out.append(quote * 2)
            elif p == "\\":
                out.append("\\\\")
            elif p == "\n":
                out.append("\\n")
            else:
                out.append(p)
        return quote + "".join(out) + quote
    return st.lists(st.one_of(ATOM_CHARS, st.sampled_from(GOOD_ESCAPES + [quote, " ", ".", ",", "(", "%"])),
                    max_size=8).map(render)


def integer() -> st.SearchStrategy[str]:
    return st.one_of(
        st.integers(min_value=-10**30, max_value=10**30).map(str),
        st.integers(min_value=0, max_value=10**6).map(lambda n: f"0x{n:x}"),
        st.integers(min_value=0, max_value=10**6).map(lambda n: f"-0o{n:o}"),
        st.integers(min_value=0, max_value=10**6).map(lambda n: f"0b{n:b}"),
        st.sampled_from(["1_000_000", "0", "-0", "007", str(10**400)]))


def real() -> st.SearchStrategy[str]:
    return st.one_of(
        st.floats(allow_nan=False, allow_infinity=False).map(lambda f: repr(f) if "e" in repr(f) or "." in repr(f)
                                                             else repr(f) + ".0"),
        st.sampled_from(["1.0e10", "1.5", "-2.5", "1e5", "1.5E-3", "-0.0", "1.0Inf", "-1.0Inf", "1.5NaN",
                         "123.456e+7"]))


def leaf() -> st.SearchStrategy[str]:
    return st.one_of(names, quoted("'"), quoted('"'), integer(), real(),
                     st.sampled_from(["[]", "[ ]", "'[]'", "{}", "'{}'", "''", "','", "'|'", "'-'"]))


def gap() -> st.SearchStrategy[str]:
    return st.sampled_from(["", "", "", " ", "  ", "\t", "\n", " \n  ", "\r\n"])


def term() -> st.SearchStrategy[str]:
    def extend(inner: st.SearchStrategy[str]) -> st.SearchStrategy[str]:
        args = st.lists(st.tuples(gap(), inner, gap()), min_size=1, max_size=4).map(
            lambda xs: ",".join(a + x + b for a, x, b in xs))
        functor = st.one_of(names, quoted("'"), st.just("'[|]'"))
        return st.one_of(st.tuples(functor, args).map(lambda fa: f"{fa[0]}({fa[1]})"),
                         args.map(lambda a: f"[{a}]"))
    return st.recursive(leaf(), extend, max_leaves=12)


def fact() -> st.SearchStrategy[str]:
    head = st.one_of(names, quoted("'"))
    compound = st.tuples(head, st.lists(term(), min_size=1, max_size=4)).map(
        lambda ha: f"{ha[0]}({', '.join(ha[1])})")
    return st.one_of(compound, head, compound)


# Clauses the fast path must decline, each valid on its own.
DECLINED = [
    "p(X).", "q(X, Y) :- p(X), Y is X + 1.", ":- dynamic(p/1).", "a :- b.", "f(a|b).", "f({a}).",
    "g(- (1)).", "g(-(1)).", "g(- 1).", "g(f(-)).", "g(- a).", "h(1 + 2).", "h(a = b).", "h((a, b)).",
    "c(0'a).", "c(0' ).", "c(0'''').", "k(a, % comment\n b).", "k(/* c */ a).", "foo (a).",
    "[a, b].", "'\\q'.", "f('\\q').", "f(\"\\q\").", "f([a|T]).", "f(\"a\" \"b\").", "f(+1).",
    "f(--1).", "- (1).", "-(1).", "Frame: cell {\n  speed: 3\n  name: f(a)\n}",
    ":- op(700, xfx, ===).", "t(a === b).", "t(===).", "t(===(a, b)).", "u(=== a).",
    ":- op(200, xfy, spy).", "v(a spy b).", ":- op(0, fy, -).", "w(- 1).",
    ":- set_prolog_flag(double_quotes, codes).", ":- set_prolog_flag(double_quotes, chars).",
    ":- set_prolog_flag(double_quotes, atom).", ":- set_prolog_flag(double_quotes, string).",
    "t(F, 'foo(X, Y, X). bar. ').", "t(F, \"a. b(1). c. \").", "t(F) :- X = 'a. b. c(2). '.",
]
# Facts it reads whatever came before: in the mixed texts they follow the
# directives above (an operator `spy`, `-` no longer an operator, strings as codes...).
ACCEPTED = ["f(a) .", "'a. b'(c).", "s('x. y', \"z. w\").", "v(spy).", "v(spy(a)).", "w(-1).", "s(\"abc\").",
            "x(1.0Inf)."]
OTHERS = DECLINED + ACCEPTED
BROKEN = ["f(a", "f(a,)", "f().", "f(a))", "'unterminated", "\"open", "f(a) b.", "1a(b).", "f(a, .",
          "[a, b", "g(0'", "x(1.e5).", "f(a)  )"]

FUZZ = settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@FUZZ
@given(fact())
def test_a_fact_is_read_by_the_fast_path_as_lark_reads_it(text):
    clause = text + "."
    fast, lark = read_both(clause)
    assert fast == lark
    assert fast_only(clause) is not None, clause


@FUZZ
@given(st.lists(st.one_of(fact().map(lambda f: f + "."), st.sampled_from(OTHERS)), max_size=12),
       st.lists(st.sampled_from(["\n", " ", "\n\n", "% note\n", "/* block\n comment */\n", "\t"]),
                min_size=12, max_size=12))
def test_a_mixed_text_reads_the_same_both_ways(clauses, gaps):
    text = "".join(g + c + "\n" for g, c in zip(gaps, clauses))
    fast, lark = read_both(text)
    assert fast == lark


@FUZZ
@given(st.lists(st.one_of(fact().map(lambda f: f + "."), st.sampled_from(OTHERS)), min_size=1, max_size=8),
       st.sampled_from(BROKEN), st.integers(min_value=0, max_value=8))
def test_a_syntax_error_is_the_one_lark_gives(clauses, broken, where):
    clauses.insert(min(where, len(clauses)), broken)
    text = "\n".join(clauses) + "\n"
    fast, lark = read_both(text)
    assert fast == lark


@pytest.mark.parametrize("text", DECLINED)
def test_what_the_fast_path_declines(text):
    assert fast_only(text) is None


@pytest.mark.parametrize("text", ACCEPTED)
def test_what_the_fast_path_takes(text):
    assert fast_only(text) is not None


# -- values, checked against what they must be (and against Lark) --------------

def one(text: str) -> object:
    (clause,) = read_items(text)
    assert item_shape(clause) == item_shape(read_items(text, fast=False)[0])
    return clause.term


def test_numbers():
    f = one("n(1.0e10, 1.5, -3, 1e5, -2.5, 123456789012345678901234567890, -0, 0x1F, -0b101, 1_000).")
    assert [type(a) for a in f.args] == [float, float, int, float, float, int, int, int, int, int]
    assert f.args == (1.0e10, 1.5, -3, 1e5, -2.5, 123456789012345678901234567890, 0, 31, -5, 1000)
    assert fast_only("n(-3).") is not None
    spaced = one("n(- 3).").args[0]
    assert type(spaced) is Struct and spaced.name == "-" and spaced.args == (3,)
    assert math.isinf(one("n(1.0Inf).").args[0])
    assert one("n(-0.0).").args[0] == 0.0 and math.copysign(1, one("n(-0.0).").args[0]) == -1


def test_a_big_integer():
    digits = "9" * 5000
    assert one(f"n({digits}, -{digits}).").args == (int(digits), -int(digits))


def test_empty_list_quoted_atom_and_curly():
    f = one("e([], '[]', {}, '{}', [ ], [a], '[|]'(h, t)).")
    assert f.args[0] is NIL and f.args[1] is Atom("[]") and f.args[1] is not NIL
    assert f.args[2] is Atom("{}") and f.args[3] is Atom("{}") and f.args[4] is NIL
    assert f.args[5] == Struct(DOT, (Atom("a"), NIL))
    assert f.args[6] == Struct(DOT, (Atom("h"), Atom("t")))


def test_quoted_atoms_with_escapes():
    f = one(r"q('it''s', 'a\nb', 'tab\there', '\x41\\101\', 'back\\slash', 'q\'uote', 'line\
join', 'é ü').")
    assert [a.name for a in f.args] == ["it's", "a\nb", "tab\there", "AA", "back\\slash", "q'uote",
                                        "linejoin", "é ü"]
    assert fast_only(r"q('a\nb').") is not None


def test_a_closed_hex_or_octal_escape_is_taken_whole_before_an_escaped_quote():
    # '\x41\\'(' is the atom A'( as swipl reads it: \x41\ is one escape, then
    # \' ; the quoted atom does not end at the second quote as a functor name
    for text, name in (("'\\x41\\\\'('.", "A'("), ("'\\101\\\\'('.", "A'(")):
        fast, lark = read_both(text)
        assert fast == lark
        [clause] = read_items(text)
        assert clause.term == Atom(name)


def test_strings_follow_the_double_quotes_flag():
    assert one('s("a b").').args[0] == PString("a b")
    text = ':- set_prolog_flag(double_quotes, codes).\ns("ab").\n'
    fast, lark = read_both(text)
    assert fast == lark
    ops, flags = STANDARD.copy(), {}
    items = read_items(text, "t.pl", ops, flags, _apply_op_directive())
    assert items[1].term.args[0] == Struct(DOT, (97, Struct(DOT, (98, NIL))))
    assert items[1].line == 2


def test_op_directive_then_facts_that_use_the_operator():
    text = (":- op(700, xfx, ===).\n"
            "t(a === b).\n"
            "t(===).\n"
            "t(===(a, b)).\n"
            ":- op(200, xfy, spy).\n"
            "v(spy).\nv(a spy b).\nv(spy(a)).\n")
    fast, lark = read_both(text)
    assert fast == lark
    items = read_items(text, "t.pl", STANDARD.copy(), {}, _apply_op_directive())
    terms = [deref(i.term) for i in items]
    assert terms[1] == Struct("t", (Struct("===", (Atom("a"), Atom("b"))),))
    assert terms[2] == Struct("t", (Atom("==="),))
    assert terms[5] == Struct("v", (Atom("spy"),))
    assert terms[6] == Struct("v", (Struct("spy", (Atom("a"), Atom("b"))),))
    assert [i.line for i in items] == list(range(1, 9))


def test_an_atom_declared_an_operator_reads_as_the_atom():
    for decl in ("", ":- op(700, fx, spy).\n", ":- op(700, xfx, spy).\n", ":- op(700, xf, spy).\n"):
        text = decl + "f(spy).\nf(spy, mod, dynamic, is).\n"
        fast, lark = read_both(text)
        assert fast == lark, decl


def test_lines_of_multi_line_facts_and_comments():
    text = "% head\n\n/* a\n block */ a(1).\nb(1,\n  2).\n  c(\n[x,\ny]).\n"
    items = read_items(text)
    assert [i.line for i in items] == [4, 5, 7]
    fast, lark = read_both(text)
    assert fast == lark


def test_a_clause_with_a_false_end_goes_to_lark():
    # The '.' in 'a. b' looks like an end; the slice that stops there fails
    # and the rest of the text is read by Lark.
    text = "a(1).\nq(X) :- X = 'a. b(2).'.\nb(3).\n"
    fast, lark = read_both(text)
    assert fast == lark
    assert len(fast[0]) == 3


def test_reading_goes_on_after_where_a_false_end_was_read_to():
    # The quoted text holds '. bar. ': the slice that stops inside it fails
    # and is read again to the end; nothing inside the quotes is then read
    # again as a fact of its own.
    text = "t(with_file('w2.txt', 'foo(X, Y, X). bar. ', F)).\nb(2).\n"
    fast, lark = read_both(text)
    assert fast == lark
    assert len(fast[0]) == 2


# -- a syntax error deep in a big file ----------------------------------------

def big_text(n: int, bad_line: int) -> str:
    lines = [f"edge(n{i}, n{i * 7 % n}, {i / 3:.3f}, 'v {i}', \"s\", [a, f({i})])." for i in range(n)]
    lines[bad_line - 1] = f"edge(n{bad_line}, oops oops)."
    return "\n".join(lines) + "\n"


def test_a_syntax_error_deep_in_a_big_file_is_located_as_by_lark():
    text = big_text(20_000, 19_990)
    with pytest.raises(PrologSyntaxError) as fast:
        read_items(text, "big.pl")
    with pytest.raises(PrologSyntaxError) as lark:
        read_items(text, "big.pl", fast=False)
    assert str(fast.value) == str(lark.value)
    assert fast.value.args == lark.value.args
    assert str(fast.value).startswith("big.pl:19990:")


def test_a_file_with_a_syntax_error_loads_nothing(tmp_path, monkeypatch):
    monkeypatch.setenv("RECALL_NO_CACHE", "1")
    path = tmp_path / "big.pl"
    path.write_text(big_text(5_000, 4_990))
    e = Engine()
    with pytest.raises(PrologSyntaxError) as exc:
        e.consult_file(str(path))
    assert f"{path}:4990:" in str(exc.value)
    assert ("edge", 6) not in e.preds or not e.preds[("edge", 6)].clauses


def test_the_token_patterns_are_larks():
    """fact_reader repeats grammar.lark's patterns; a change to one must be
    made to the other."""
    from recall.lang import fact_reader as fr
    terminals = {t.name: t.pattern.value for t in _parser().terminals}
    def as_lark(pattern: str) -> str:       # Lark's grammar reads \n in a pattern as a new line
        return pattern.replace("\\n", "\n")
    assert terminals["QATOM"] == as_lark(f"'{fr.QATOM_BODY}'")
    assert terminals["STRING"] == as_lark(f'"{fr.STRING_BODY}"')
    assert terminals["FLOAT"] == fr.FLOAT
    assert terminals["NAME"] == fr.NAME
    assert terminals["END"] == fr.END
    assert terminals["INT"].endswith(fr.INT_NO_CHAR)
    assert terminals["LAYOUT"] == "[ \t\f\r]+" and terminals["_NL"] == "\r?\n"     # fact_reader.LAYOUT



# -- a ground fact compiles to itself ------------------------------------------

@FUZZ
@given(fact())
def test_a_ground_fact_compiles_as_the_general_walk_compiles_it(text):
    from recall.lang import compile as comp
    (clause,) = read_items(text + ".")
    key, quick = comp.compile_clause(clause.term, "t.pl", 1)
    slots: dict[int, int] = {}
    head = comp.compile_term(deref(clause.term), slots)
    assert quick.head is head and quick.body == () and quick.nvars == len(slots) == 0
    assert key == comp.functor_key(clause.term)


def test_a_text_too_big_for_the_parse_cache_is_read_and_not_kept(tmp_path, monkeypatch):
    from recall.lang import parse_cache
    monkeypatch.setenv("RECALL_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.delenv("RECALL_NO_CACHE", raising=False)
    monkeypatch.setattr(parse_cache, "MAX_TEXT", 1000)
    small, big = "f(1).\n" * 10, "f(1).\n" * 1000
    for text in (small, big):
        items = parse_cache.cached_read(read_items, text, "t.pl", STANDARD.copy(), {}, None, consulting=False)
        assert len(items) == text.count("\n")
    assert len(list((tmp_path / "cache").glob("*.bin"))) == 1        # the small one only
