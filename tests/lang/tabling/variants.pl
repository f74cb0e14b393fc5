% Non-ground answers: kept once per variant.
:- table t/1, u/2.
t(f(_)).
t(f(_)).
t(f(A, A)).
t(f(_, _)).
t(g(X)) :- t(X), X = f(_).
u(X, Y) :- X = Y.
u(1, _).
main :- findall(X, t(X), L), length(L, N), writeq(N), nl,
        ( t(f(a, b)) -> writeln(yes) ; writeln(no) ),
        findall(X-Y, u(X, Y), U), length(U, NU), writeq(NU), nl,
        ( u(2, 3) -> writeln(yes) ; writeln(no) ),
        ( u(1, 3) -> writeln(yes) ; writeln(no) ).
