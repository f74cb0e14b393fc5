% Stack safety: long lists and deep non-tail recursion.
len([], 0).
len([_|T], N) :- len(T, M), N is M+1.
mk(0, []) :- !.
mk(N, [N|T]) :- N1 is N-1, mk(N1, T).
main :-
    length(L, 300000), len(L, N), write(N), nl,
    numlist(1, 300000, NL), sum_list(NL, S), write(S), nl,
    mk(200000, M), msort(M, Sorted), last(Sorted, Last), write(Last), nl,
    atom_codes(A, "x"), findall(A, between(1, 100000, _), As), length(As, K), write(K), nl.
