% Stratified negation: a tabled closure below a negation.
:- table path/2.
node(a). node(b). node(c). node(d).
arc(a, b). arc(b, a). arc(b, c).
path(X, Y) :- arc(X, Y).
path(X, Y) :- path(X, Z), arc(Z, Y).
unreachable(X, Y) :- node(X), node(Y), \+ path(X, Y).
:- table isolated/1.
isolated(X) :- node(X), \+ path(X, _), \+ path(_, X).
main :- findall(X-Y, unreachable(X, Y), L), msort(L, S), length(S, N), writeq(N-S), nl,
        findall(X, isolated(X), I), writeq(I), nl.
