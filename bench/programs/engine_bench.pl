% Programs timed by bench/engine.py under recall and swipl alike.
app([], L, L).
app([H|T], L, [H|R]) :- app(T, L, R).
nrev([], []).
nrev([H|T], R) :- nrev(T, RT), app(RT, [H], R).
range(N, N, [N]) :- !.
range(I, N, [I|T]) :- I1 is I+1, range(I1, N, T).
nrev_loop(0, _) :- !.
nrev_loop(N, L) :- nrev(L, _), N1 is N-1, nrev_loop(N1, L).

queens(N, Qs) :- numlist(1, N, Ns), q(Ns, [], Qs).
q([], Qs, Qs).
q(Unplaced, Safe, Qs) :- select(Q, Unplaced, R), safe(Q, Safe, 1), q(R, [Q|Safe], Qs).
safe(_, [], _).
safe(Q, [Q1|Qs], D) :- Q =\= Q1 + D, Q =\= Q1 - D, D1 is D+1, safe(Q, Qs, D1).
queens_all(N, Count) :- findall(Q, queens(N, Q), L), length(L, Count).

right_of(X, Y, [Y,X|_]).
right_of(X, Y, [_|T]) :- right_of(X, Y, T).
next_to(X, Y, L) :- right_of(X, Y, L) ; right_of(Y, X, L).
zebra(Owner) :-
    Hs = [h(_,norwegian,_,_,_), _, h(_,_,_,milk,_), _, _],
    member(h(red,english,_,_,_), Hs), member(h(_,spanish,dog,_,_), Hs),
    member(h(green,_,_,coffee,_), Hs), member(h(_,ukrainian,_,tea,_), Hs),
    right_of(h(green,_,_,_,_), h(ivory,_,_,_,_), Hs), member(h(_,_,snails,_,oldgold), Hs),
    member(h(yellow,_,_,_,kools), Hs), next_to(h(_,_,_,_,chesterfield), h(_,_,fox,_,_), Hs),
    next_to(h(_,_,_,_,kools), h(_,_,horse,_,_), Hs), member(h(_,_,_,orange_juice,lucky), Hs),
    member(h(_,japanese,_,_,parliament), Hs), next_to(h(_,norwegian,_,_,_), h(blue,_,_,_,_), Hs),
    member(h(_,Owner,zebra,_,_), Hs).
zebra_loop(0) :- !.
zebra_loop(N) :- zebra(_), !, N1 is N-1, zebra_loop(N1).

d(X, X, 1) :- !.
d(C, _, 0) :- atomic(C), !.
d(U+V, X, DU+DV) :- d(U, X, DU), d(V, X, DV).
d(U-V, X, DU-DV) :- d(U, X, DU), d(V, X, DV).
d(U*V, X, DU*V+U*DV) :- d(U, X, DU), d(V, X, DV).
d(U^N, X, N*U^N1*DU) :- integer(N), N1 is N-1, d(U, X, DU).
d(exp(U), X, exp(U)*DU) :- d(U, X, DU).
d(log(U), X, DU/U) :- d(U, X, DU).
deriv_loop(0) :- !.
deriv_loop(N) :- d(((x+1)*((x^2+2)*(x^3+3)))*log(x^4+exp(x*x)), x, _), N1 is N-1, deriv_loop(N1).

time_goal(Name, G) :-
    statistics(cputime, T0), get_time(W0),
    ( call(G) -> true ; true ),
    statistics(cputime, T1), get_time(W1),
    T is T1 - T0, W is W1 - W0,
    format("~w ~6f ~6f~n", [Name, T, W]).
