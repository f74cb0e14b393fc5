% Right recursion over a cycle: loops without tabling.
:- table reach/2.
link(1, 2). link(2, 3). link(3, 1). link(3, 4).
reach(X, Y) :- link(X, Y).
reach(X, Y) :- link(X, Z), reach(Z, Y).
main :- findall(X-Y, reach(X, Y), L), msort(L, S), writeq(S), nl,
        findall(Y, reach(4, Y), L4), writeq(L4), nl.
