/*  The library every Prolog programmer expects, in Prolog.
    Loaded into each engine before user code; user files may not redefine
    these predicates by accident (they are marked as library).          */

append([], L, L).
append([H|T], L, [H|R]) :- append(T, L, R).

append(ListOfLists, List) :- '$append_all'(ListOfLists, List).
'$append_all'([], []).
'$append_all'([L|Ls], As) :- append(L, Ws, As), '$append_all'(Ls, Ws).

member(X, [Y|Ys]) :- '$member'(Ys, X, Y).    % as SWI: no choicepoint after the last element
'$member'(_, X, X).
'$member'([Y|Ys], X, _) :- '$member'(Ys, X, Y).

reverse(L, R) :- '$reverse'(L, [], R).
'$reverse'([], A, A).
'$reverse'([H|T], A, R) :- '$reverse'(T, [H|A], R).

nth0(I, L, E) :- integer(I), !, I >= 0, '$nth_det'(I, L, E).
nth0(I, L, E) :- var(I), '$nth_gen'(L, E, 0, I).
nth1(I, L, E) :- integer(I), !, I >= 1, I0 is I-1, '$nth_det'(I0, L, E).
nth1(I, L, E) :- var(I), '$nth_gen'(L, E, 1, I).
'$nth_det'(0, [E|_], E) :- !.
'$nth_det'(I, [_|T], E) :- I1 is I-1, '$nth_det'(I1, T, E).
'$nth_gen'([E|_], E, B, B).
'$nth_gen'([_|T], E, B0, B) :- B1 is B0+1, '$nth_gen'(T, E, B1, B).

nth0(I, L, E, R) :- integer(I), !, I >= 0, '$nth_del'(I, L, E, R).
nth0(I, L, E, R) :- var(I), '$nth_gen_del'(L, E, R, 0, I).
nth1(I, L, E, R) :- integer(I), !, I >= 1, I0 is I-1, '$nth_del'(I0, L, E, R).
nth1(I, L, E, R) :- var(I), '$nth_gen_del'(L, E, R, 1, I).
'$nth_del'(0, [E|T], E, T) :- !.
'$nth_del'(I, [H|T], E, [H|R]) :- I1 is I-1, '$nth_del'(I1, T, E, R).
'$nth_gen_del'([E|T], E, T, B, B).
'$nth_gen_del'([H|T], E, [H|R], B0, B) :- B1 is B0+1, '$nth_gen_del'(T, E, R, B1, B).

last([X], X) :- !.
last([_|T], X) :- last(T, X).

select(X, [X|T], T).
select(X, [H|T], [H|R]) :- select(X, T, R).

selectchk(X, L, R) :- select(X, L, R), !.

select(X, Xs, Y, Ys) :- '$select4'(Xs, X, Y, Ys).
'$select4'([X|T], X, Y, [Y|T]).
'$select4'([H|T], X, Y, [H|T2]) :- '$select4'(T, X, Y, T2).

exclude(_, [], []).
exclude(P, [H|T], R) :- ( call(P, H) -> R = R1 ; R = [H|R1] ), exclude(P, T, R1).

include(_, [], []).
include(P, [H|T], R) :- ( call(P, H) -> R = [H|R1] ; R = R1 ), include(P, T, R1).

partition(_, [], [], []).
partition(P, [H|T], I, E) :-
    (   call(P, H) -> I = [H|I1], E = E1 ; I = I1, E = [H|E1] ),
    partition(P, T, I1, E1).

maplist(_, []).
maplist(G, [A|As]) :- call(G, A), maplist(G, As).
maplist(_, [], []).
maplist(G, [A|As], [B|Bs]) :- call(G, A, B), maplist(G, As, Bs).
maplist(_, [], [], []).
maplist(G, [A|As], [B|Bs], [C|Cs]) :- call(G, A, B, C), maplist(G, As, Bs, Cs).
maplist(_, [], [], [], []).
maplist(G, [A|As], [B|Bs], [C|Cs], [D|Ds]) :- call(G, A, B, C, D), maplist(G, As, Bs, Cs, Ds).

foldl(G, L, V0, V) :- '$foldl1'(L, G, V0, V).
'$foldl1'([], _, V, V).
'$foldl1'([X|Xs], G, V0, V) :- call(G, X, V0, V1), '$foldl1'(Xs, G, V1, V).
foldl(G, L1, L2, V0, V) :- '$foldl2'(L1, L2, G, V0, V).
'$foldl2'([], [], _, V, V).
'$foldl2'([X|Xs], [Y|Ys], G, V0, V) :- call(G, X, Y, V0, V1), '$foldl2'(Xs, Ys, G, V1, V).
foldl(G, L1, L2, L3, V0, V) :- '$foldl3'(L1, L2, L3, G, V0, V).
'$foldl3'([], [], [], _, V, V).
'$foldl3'([X|Xs], [Y|Ys], [Z|Zs], G, V0, V) :- call(G, X, Y, Z, V0, V1), '$foldl3'(Xs, Ys, Zs, G, V1, V).

subtract([], _, []).
subtract([H|T], L, R) :- ( memberchk(H, L) -> R = R1 ; R = [H|R1] ), subtract(T, L, R1).

intersection([], _, []).
intersection([H|T], L, R) :- ( memberchk(H, L) -> R = [H|R1] ; R = R1 ), intersection(T, L, R1).

union([], L, L).
union([H|T], L, R) :- ( memberchk(H, L) -> R = R1 ; R = [H|R1] ), union(T, L, R1).

delete([], _, []).
delete([H|T], X, R) :- ( H \= X -> R = [H|R1] ; R = R1 ), delete(T, X, R1).

permutation([], []).
permutation(L, [H|T]) :- select(H, L, R), permutation(R, T).

flatten(List, Flat) :- '$flatten'(List, [], Flat0), !, Flat = Flat0.
'$flatten'(Var, Tl, [Var|Tl]) :- var(Var), !.
'$flatten'([], Tl, Tl) :- !.
'$flatten'([Hd|Tl], Tail, List) :- !, '$flatten'(Hd, FlatHeadTail, List), '$flatten'(Tl, Tail, FlatHeadTail).
'$flatten'(NonList, Tl, [NonList|Tl]).

max_member(M, L) :- '$max_member'(L, M).
'$max_member'([H|T], M) :- '$max_member_'(T, H, M).
'$max_member_'([], M, M).
'$max_member_'([H|T], M0, M) :- ( H @> M0 -> M1 = H ; M1 = M0 ), '$max_member_'(T, M1, M).
min_member(M, L) :- '$min_member'(L, M).
'$min_member'([H|T], M) :- '$min_member_'(T, H, M).
'$min_member_'([], M, M).
'$min_member_'([H|T], M0, M) :- ( H @< M0 -> M1 = H ; M1 = M0 ), '$min_member_'(T, M1, M).

pairs_keys_values([], [], []).
pairs_keys_values([K-V|T], [K|Ks], [V|Vs]) :- pairs_keys_values(T, Ks, Vs).
pairs_keys([], []).
pairs_keys([K-_|T], [K|Ks]) :- pairs_keys(T, Ks).
pairs_values([], []).
pairs_values([_-V|T], [V|Vs]) :- pairs_values(T, Vs).

predsort(P, L, Sorted) :-
    length(L, N),
    (   N < 2 -> Sorted = L
    ;   '$predsort'(P, N, L, _, Sorted1), Sorted = Sorted1 ).
'$predsort'(P, 2, [X1,X2|L], L, R) :- !,
    call(P, Delta, X1, X2), '$sort2'(Delta, X1, X2, R).
'$predsort'(_, 1, [X|L], L, [X]) :- !.
'$predsort'(_, 0, L, L, []) :- !.
'$predsort'(P, N, L1, L3, R) :-
    N1 is N // 2, plus(N1, N2, N),
    '$predsort'(P, N1, L1, L2, R1), '$predsort'(P, N2, L2, L3, R2),
    '$predmerge'(P, R1, R2, R).
'$sort2'(<, X1, X2, [X1,X2]).
'$sort2'(=, X1, _, [X1]).
'$sort2'(>, X1, X2, [X2,X1]).
'$predmerge'(_, [], R, R) :- !.
'$predmerge'(_, R, [], R) :- !.
'$predmerge'(P, [H1|T1], [H2|T2], Result) :-
    call(P, Delta, H1, H2), !,
    '$predmerge_'(Delta, P, H1, H2, T1, T2, Result).
'$predmerge_'(<, P, H1, H2, T1, T2, [H1|R]) :- '$predmerge'(P, T1, [H2|T2], R).
'$predmerge_'(=, P, H1, _, T1, T2, [H1|R]) :- '$predmerge'(P, T1, T2, R).
'$predmerge_'(>, P, H1, H2, T1, T2, [H2|R]) :- '$predmerge'(P, [H1|T1], T2, R).

concat_atom(L, R) :- atomic_list_concat(L, R).
concat_atom(L, Sep, R) :- atomic_list_concat(L, Sep, R).

%   bagof/3 and setof/3 in the classic way: collect Witness-Template pairs
%   with findall/3, then enumerate the groups of equal witnesses.
bagof(Template, Goal0, List) :-
    '$strip_carets'(Goal0, Goal, ExVars),
    term_variables(Template+ExVars, Bound),
    term_variables(Goal, GoalVars),
    '$free_vars'(GoalVars, Bound, Free),
    (   Free == []
    ->  findall(Template, Goal, List), List \== []
    ;   Witness =.. ['$w'|Free],
        findall(Witness-Template, Goal, Pairs), Pairs \== [],
        '$bagof_groups'(Pairs, Witness, List)
    ).

%   Ground witnesses are grouped in the standard order (as SWI-Prolog
%   does); witnesses with variables are grouped in the order their first
%   solution came, each group gathering the solutions whose witness is a
%   variant of its first (ISO 8.10.2.4).
'$bagof_groups'(Pairs, Witness, List) :-
    (   '$ground_keys'(Pairs)
    ->  keysort(Pairs, Sorted), '$pick_groups'(Sorted, Groups)
    ;   '$variant_groups'(Pairs, Groups)
    ),
    member(W-List, Groups),
    Witness = W.

'$ground_keys'([]).
'$ground_keys'([W-_|Ps]) :- ground(W), '$ground_keys'(Ps).

'$pick_groups'([], []).
'$pick_groups'([W-T|Rest], [W-[T|Ts]|Groups]) :-
    '$same_witness'(Rest, W, Ts, Rest1),
    '$pick_groups'(Rest1, Groups).
'$same_witness'([W1-T|Rest], W, [T|Ts], Rest1) :- W1 == W, !,
    '$same_witness'(Rest, W, Ts, Rest1).
'$same_witness'(Rest, _, [], Rest).

'$variant_groups'([], []).
'$variant_groups'([W-T|Rest], [W-[T|Ts]|Groups]) :-
    '$variant_pick'(Rest, W, Ts, Others),
    '$variant_groups'(Others, Groups).
'$variant_pick'([], _, [], []).
'$variant_pick'([W1-T|Rest], W, Ts, Others) :-
    (   W1 =@= W
    ->  W1 = W, Ts = [T|Ts1], Others = Others1
    ;   Ts = Ts1, Others = [W1-T|Others1]
    ),
    '$variant_pick'(Rest, W, Ts1, Others1).

setof(Template, Goal, List) :-
    bagof(Template, Goal, List0),
    sort(List0, List).

'$strip_carets'(G, G, []) :- var(G), !.
'$strip_carets'(V^G0, G, [V|Vs]) :- !, '$strip_carets'(G0, G, Vs).
'$strip_carets'(G, G, []).

'$free_vars'([], _, []).
'$free_vars'([V|Vs], Bound, Free) :-
    (   '$var_memberchk'(V, Bound) -> Free = Free1 ; Free = [V|Free1] ),
    '$free_vars'(Vs, Bound, Free1).
'$var_memberchk'(V, [W|Ws]) :- ( V == W -> true ; '$var_memberchk'(V, Ws) ).

aggregate_all(count, G, C) :- !, findall(x, G, L), length(L, C).
aggregate_all(count(T), G, C) :- !, findall(T, G, L), length(L, C).
aggregate_all(sum(E), G, S) :- !, findall(E, G, L), sum_list(L, S).
aggregate_all(max(E), G, M) :- !, findall(E, G, L), L \== [], max_list(L, M).
aggregate_all(min(E), G, M) :- !, findall(E, G, L), L \== [], min_list(L, M).
aggregate_all(max(E, W), G, max(M, MW)) :- !, findall(E-W, G, L), L = [H|T], '$max_pair'(T, H, M-MW).
aggregate_all(min(E, W), G, min(M, MW)) :- !, findall(E-W, G, L), L = [H|T], '$min_pair'(T, H, M-MW).
aggregate_all(bag(E), G, L) :- !, findall(E, G, L).
aggregate_all(set(E), G, S) :- !, findall(E, G, L), sort(L, S).
'$max_pair'([], P, P).
'$max_pair'([E-W|T], E0-W0, P) :- ( E > E0 -> '$max_pair'(T, E-W, P) ; '$max_pair'(T, E0-W0, P) ).
'$min_pair'([], P, P).
'$min_pair'([E-W|T], E0-W0, P) :- ( E < E0 -> '$min_pair'(T, E-W, P) ; '$min_pair'(T, E0-W0, P) ).

%   The paper's condition language (DESIGN.md §3): a list is a conjunction,
%   not/1 is negation as failure, all(X, List, Cond) quantifies over a list,
%   and [C..] -> [D..] inside a condition is an implication: every way the
%   antecedent holds, the consequent holds too.
holds(C) :- var(C), !, throw(error(instantiation_error, holds/1)).
holds([]) :- !.
holds([C|Cs]) :- !, holds(C), holds(Cs).
holds(not(C)) :- !, \+ holds(C).
holds(\+ C) :- !, \+ holds(C).
holds(all(X, List, C)) :- !, \+ ( member(X, List), \+ holds(C) ).
holds((A -> B)) :- !, \+ ( holds(A), \+ holds(B) ).
holds((A, B)) :- !, holds(A), holds(B).
holds((A ; B)) :- !, ( holds(A) ; holds(B) ).
holds(C) :- call(C).

all(X, List, C) :- holds(all(X, List, C)).

partition(Pred, List, Less, Equal, Greater) :- '$partition5'(List, Pred, Less, Equal, Greater).
'$partition5'([], _, [], [], []).
'$partition5'([H|T], Pred, L, E, G) :-
    call(Pred, Diff, H),
    '$partition5_'(Diff, H, Pred, T, L, E, G).
'$partition5_'(<, H, Pred, T, [H|L], E, G) :- '$partition5'(T, Pred, L, E, G).
'$partition5_'(=, H, Pred, T, L, [H|E], G) :- '$partition5'(T, Pred, L, E, G).
'$partition5_'(>, H, Pred, T, L, E, [H|G]) :- '$partition5'(T, Pred, L, E, G).

phrase(G, L) :- phrase(G, L, []).
phrase(G, L, R) :- call(G, L, R).

apply(G, Args) :- G =.. L0, append(L0, Args, L1), G1 =.. L1, call(G1).

%   Lambda expressions (library(yall)): [X1,...]>>Body and Free/[X1,...]>>Body.
%   The lambda is copied before each call, except for the Free variables.
'>>'(Ps, B) :- '$yall'(Ps>>B, []).
'>>'(Ps, B, A1) :- '$yall'(Ps>>B, [A1]).
'>>'(Ps, B, A1, A2) :- '$yall'(Ps>>B, [A1,A2]).
'>>'(Ps, B, A1, A2, A3) :- '$yall'(Ps>>B, [A1,A2,A3]).
'>>'(Ps, B, A1, A2, A3, A4) :- '$yall'(Ps>>B, [A1,A2,A3,A4]).
'>>'(Ps, B, A1, A2, A3, A4, A5) :- '$yall'(Ps>>B, [A1,A2,A3,A4,A5]).
'>>'(Ps, B, A1, A2, A3, A4, A5, A6) :- '$yall'(Ps>>B, [A1,A2,A3,A4,A5,A6]).
'$yall'(Free/Ps>>B, Args) :- !,
    copy_term(Free/Ps>>B, Free1/Ps1>>B1), Free1 = Free,
    '$yall_call'(Ps1, B1, Args).
'$yall'(Ps>>B, Args) :-
    copy_term(Ps>>B, Ps1>>B1),
    '$yall_call'(Ps1, B1, Args).
'$yall_call'([], B, Args) :- !, ( Args == [] -> call(B) ; G =.. [call, B|Args], call(G) ).
'$yall_call'([P|Ps], B, [A|As]) :- !, P = A, '$yall_call'(Ps, B, As).
'$yall_call'([_|_], B, []) :- call(B).

repeat.
repeat :- repeat.

print_message(Kind, Msg) :- '$print_message'(Kind, Msg).
