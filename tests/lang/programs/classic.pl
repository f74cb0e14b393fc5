% Classic programs: queens, zebra, symbolic derivative, hanoi, quicksort, big fibonacci.
queens(N, Qs) :- numlist(1, N, Ns), permutation(Ns, Qs), safe(Qs).
safe([]). safe([Q|Qs]) :- no_attack(Q, Qs, 1), safe(Qs).
no_attack(_, [], _).
no_attack(Q, [Q1|Qs], D) :- Q =\= Q1 + D, Q =\= Q1 - D, D1 is D+1, no_attack(Q, Qs, D1).

queens2(N, Qs) :- numlist(1, N, Ns), q2(Ns, [], Qs).
q2([], Qs, Qs).
q2(Unplaced, Safe, Qs) :- select(Q, Unplaced, R), no_attack(Q, Safe, 1), q2(R, [Q|Safe], Qs).

right_of(X, Y, [Y,X|_]).
right_of(X, Y, [_|T]) :- right_of(X, Y, T).
next_to(X, Y, L) :- right_of(X, Y, L) ; right_of(Y, X, L).
zebra(Owner, Water) :-
    Hs = [h(_,norwegian,_,_,_), _, h(_,_,_,milk,_), _, _],
    member(h(red,english,_,_,_), Hs),
    member(h(_,spanish,dog,_,_), Hs),
    member(h(green,_,_,coffee,_), Hs),
    member(h(_,ukrainian,_,tea,_), Hs),
    right_of(h(green,_,_,_,_), h(ivory,_,_,_,_), Hs),
    member(h(_,_,snails,_,oldgold), Hs),
    member(h(yellow,_,_,_,kools), Hs),
    next_to(h(_,_,_,_,chesterfield), h(_,_,fox,_,_), Hs),
    next_to(h(_,_,_,_,kools), h(_,_,horse,_,_), Hs),
    member(h(_,_,_,orange_juice,lucky), Hs),
    member(h(_,japanese,_,_,parliament), Hs),
    next_to(h(_,norwegian,_,_,_), h(blue,_,_,_,_), Hs),
    member(h(_,Owner,zebra,_,_), Hs),
    member(h(_,Water,_,water,_), Hs).

d(X, X, 1) :- !.
d(C, _, 0) :- atomic(C), !.
d(U+V, X, DU+DV) :- d(U, X, DU), d(V, X, DV).
d(U-V, X, DU-DV) :- d(U, X, DU), d(V, X, DV).
d(U*V, X, DU*V+U*DV) :- d(U, X, DU), d(V, X, DV).
d(U^N, X, N*U^N1*DU) :- integer(N), N1 is N-1, d(U, X, DU).
d(-U, X, -DU) :- d(U, X, DU).
d(exp(U), X, exp(U)*DU) :- d(U, X, DU).
d(log(U), X, DU/U) :- d(U, X, DU).

hanoi(0, _, _, _) :- !.
hanoi(N, A, B, C) :- N1 is N-1, hanoi(N1, A, C, B), format("~w->~w ", [A, B]), hanoi(N1, C, B, A).

qsort([], []).
qsort([H|T], S) :- partition([X]>>(X < H), T, L, G), qsort(L, SL), qsort(G, SG), append(SL, [H|SG], S).
qsort2([], []).
qsort2([H|T], S) :- split(H, T, L, G), qsort2(L, SL), qsort2(G, SG), append(SL, [H|SG], S).
split(_, [], [], []).
split(H, [X|T], [X|L], G) :- X < H, !, split(H, T, L, G).
split(H, [X|T], L, [X|G]) :- split(H, T, L, G).

fib(0, 0). fib(1, 1).
fib(N, F) :- N > 1, fib2(N, 0, 1, F).
fib2(1, _, F, F) :- !.
fib2(N, A, B, F) :- N1 is N-1, C is A+B, fib2(N1, B, C, F).

main :-
    findall(Q, queens(6, Q), L6), length(L6, N6), format("queens6 ~w ~w~n", [N6, L6]),
    findall(Q, queens2(8, Q), L8), length(L8, N8), L8 = [F8|_], format("queens8 ~w first ~w~n", [N8, F8]),
    zebra(O, W), format("zebra ~w ~w~n", [O, W]),
    forall(member(E, [x^3+2*x, x*x*x, exp(x^2), log(x)*x, -(x)+3, (x+1)*(x-1)]),
           ( d(E, x, D), writeq(E), write(' -> '), writeq(D), nl )),
    hanoi(3, a, b, c), nl,
    qsort2([3,1,4,1,5,9,2,6,5,3,5], S), writeq(S), nl,
    fib(300, F), writeq(F), nl,
    atom_codes(A, "done"), writeq(A), nl.
