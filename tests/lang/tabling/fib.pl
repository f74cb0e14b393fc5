% A tabled predicate called with its first argument bound: one table per N.
:- table fib/2.
fib(0, 0).
fib(1, 1).
fib(N, F) :- N > 1, N1 is N - 1, N2 is N - 2, fib(N1, F1), fib(N2, F2), F is F1 + F2.
main :- fib(30, F), writeq(F), nl, fib(100, G), writeq(G), nl, findall(X, fib(10, X), L), writeq(L), nl.
