% Non-linear (doubly recursive) transitive closure.
:- table tc/2.
e(1, 2). e(2, 3). e(3, 4). e(4, 1). e(4, 5). e(5, 6).
tc(X, Y) :- e(X, Y).
tc(X, Y) :- tc(X, Z), tc(Z, Y).
main :- findall(X-Y, tc(X, Y), L), msort(L, S), length(S, N), writeq(N), nl, writeq(S), nl,
        findall(Y, tc(5, Y), L5), msort(L5, S5), writeq(S5), nl.
