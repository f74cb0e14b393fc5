"""Resolution, backtracking, cut, control constructs and exceptions."""
import pytest

from recall.lang.errors import PrologError


def test_backtracking_order(pl):
    assert [s["X"] for s in pl.all("member(X, [c,a,b])")] == ["c", "a", "b"]


def test_cut_commits_to_clause(pl):
    pl.consult("""
        t(1). t(2). t(3).
        first(X) :- t(X), !.
        c(X, Y) :- t(X), !, t(Y).
        c(9, 9).
    """)
    assert pl.all("first(X)") == [{"X": "1"}]
    assert [s["Y"] for s in pl.all("c(X, Y)")] == ["1", "2", "3"]


def test_cut_inside_if_then_else_condition_is_local(pl):
    pl.consult("""
        t(1). t(2).
        p(X) :- ( t(X), ! -> true ; fail ).
        q(X) :- ( t(X) -> true ; true ), t(_).
    """)
    assert pl.all("p(X)") == [{"X": "1"}]
    assert len(pl.all("q(X)")) == 2


def test_cut_in_disjunction_cuts_clause(pl):
    pl.consult("""
        r(X) :- ( X = 1, ! ; X = 2 ).
        r(3).
    """)
    assert pl.all("r(X)") == [{"X": "1"}]


def test_call_is_opaque_to_cut(pl):
    pl.consult("t(1). t(2). s(X) :- t(X), call(!).")
    assert len(pl.all("s(X)")) == 2


def test_if_then_else_and_negation(pl):
    assert pl.one("( member(X, [1,2,3]), X > 1 -> Y = X ; Y = none )", "Y") == "2"
    assert pl.one("( fail -> Y = a ; Y = b )", "Y") == "b"
    assert not pl.ok("( fail -> true )")
    assert pl.ok("\\+ member(z, [a,b])")
    assert pl.ok("not(member(z, [a,b]))")
    assert not pl.ok("\\+ member(a, [a,b])")


def test_soft_cut(pl):
    assert [s["X"] for s in pl.all("( member(X, [1,2]) *-> true ; X = 0 )")] == ["1", "2"]
    assert pl.all("( fail *-> X = 1 ; X = 0 )") == [{"X": "0"}]


def test_call_n_and_meta(pl):
    assert pl.one("G = format(atom(A)), call(G, '~w', [x]), X = A") == "x"
    pl.consult("double(X, Y) :- Y is X*2. add(X, A0, A) :- A is A0+X.")
    assert pl.one("maplist(double, [1,2,3], X)") == "[2,4,6]"
    assert pl.one("foldl(add, [1,2,3], 0, X)") == "6"
    assert pl.one("include(integer, [a,1,b,2], X)") == "[1,2]"
    assert pl.one("exclude(integer, [a,1,b,2], X)") == "[a,b]"


def test_findall_bagof_setof_forall(pl):
    pl.consult("p(1,a). p(2,b). p(3,a).")
    assert pl.one("findall(X-Y, p(X,Y), L)", "L") == "[1-a,2-b,3-a]"
    assert [(s["Y"], s["L"]) for s in pl.all("bagof(X, p(X,Y), L)")] == [("a", "[1,3]"), ("b", "[2]")]
    assert [s["L"] for s in pl.all("bagof(X, Y^p(X,Y), L)")] == ["[1,2,3]"]
    assert not pl.ok("bagof(X, p(X,zzz), L)")
    assert pl.one("setof(Y, X^p(X,Y), L)", "L") == "[a,b]"
    assert pl.ok("forall(p(X,_), X > 0)")
    assert not pl.ok("forall(p(X,_), X > 1)")
    assert pl.one("findall(X, member(X,[a,b]), L, [c])", "L") == "[a,b,c]"


def test_catch_and_throw(pl):
    assert pl.one("catch(throw(my_error), E, true)", "E") == "my_error"
    assert pl.one("catch(undefined_pred_xyz, error(E, _), true)", "E") == \
        "existence_error(procedure,undefined_pred_xyz/0)"
    assert pl.one("catch(X is foo + 1, error(E, _), true)", "E") == "type_error(evaluable,foo/0)"
    assert pl.one("catch(atom_length(X, _), error(E, _), true)", "E") == "instantiation_error"
    assert pl.one("catch(atom_length(f(x), _), error(E, _), true)", "E") == "type_error(atom,f(x))"
    # the catcher must unify; otherwise the ball goes on
    assert pl.one("catch(catch(throw(b), a, true), b, X = outer)") == "outer"
    # bindings made before the throw are undone
    assert pl.one("catch((X = 1, throw(t)), t, true), Y = X", "Y").startswith("_")


def test_catch_is_inactive_after_exit(pl):
    # a throw after catch/3 has exited is not caught by it, even with choicepoints left
    with pytest.raises(PrologError):
        pl.all("catch(member(X, [1,2]), t, true), X == 1, throw(t)")
    # ... but backtracking into the catch goal makes it active again
    assert pl.one("catch((member(X, [1,2]), X == 2, throw(t)), t, Y = caught)", "Y") == "caught"


def test_uncaught_error_is_a_prolog_error(pl):
    with pytest.raises(PrologError) as info:
        pl.all("foo_bar_baz(1)")
    assert "Unknown procedure: foo_bar_baz/1" in str(info.value)


def test_once_ignore_between(pl):
    assert pl.all("once(member(X, [a,b]))") == [{"X": "a"}]
    assert pl.ok("ignore(fail)")
    assert [s["X"] for s in pl.all("between(1, 3, X)")] == ["1", "2", "3"]
    assert pl.ok("between(1, inf, 5)")


def test_database_updates(pl):
    pl.consult(":- dynamic counter/1. counter(0).")
    pl.all("retract(counter(N)), N1 is N+1, assertz(counter(N1))")
    assert pl.one("counter(X)") == "1"
    pl.all("asserta(counter(-1))")
    assert [s["X"] for s in pl.all("counter(X)")] == ["-1", "1"]
    pl.all("retractall(counter(_))")
    assert not pl.ok("counter(_)")
    pl.all("assertz((sq(X, Y) :- Y is X*X))")
    assert pl.one("sq(3, X)") == "9"
    assert pl.ok("clause(sq(A, B), Body), Body == (B is A*A)")


def test_logical_update_view(pl):
    pl.consult(":- dynamic q/1. q(1). q(2).")
    # clauses added while q/1 runs are not seen by that call
    assert [s["X"] for s in pl.all("q(X), assertz(q(3))")] == ["1", "2"]


def test_assert_on_builtin_is_refused(pl):
    assert pl.one("catch(assertz(atom(x)), error(E, _), true)", "E") == \
        "permission_error(modify,static_procedure,atom/1)"
