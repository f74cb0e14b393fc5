% Mutual recursion through two tabled predicates, and a cycle between them.
:- table even/1, odd/1.
succ_of(0, 1). succ_of(1, 2). succ_of(2, 3). succ_of(3, 4). succ_of(4, 5). succ_of(5, 0).
even(0).
even(Y) :- odd(X), succ_of(X, Y).
odd(Y) :- even(X), succ_of(X, Y).
:- table a/1, b/1.
a(X) :- b(X).
a(1).
b(X) :- a(X).
b(2).
main :- findall(X, even(X), E), msort(E, SE), writeq(SE), nl,
        findall(X, odd(X), O), msort(O, SO), writeq(SO), nl,
        findall(X, a(X), A), msort(A, SA), writeq(SA), nl,
        findall(X, b(X), B), msort(B, SB), writeq(SB), nl.
