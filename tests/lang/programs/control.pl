% Control, exceptions, database, bagof/setof, format.
:- dynamic fact/2.
fact(1, a). fact(2, b). fact(3, a).
t(1). t(2). t(3).
cut_test(X) :- t(X), X > 1, !.
neg(X) :- \+ t(X).
ite(X, R) :- ( X > 2 -> R = big ; X > 1 -> R = mid ; R = small ).
count(N) :- findall(x, t(_), L), length(L, N).
main :-
    forall(cut_test(X), (write(cut(X)), nl)),
    ( neg(5) -> write(neg5) ; write(notneg5) ), nl,
    forall(member(X, [1,2,3]), (ite(X, R), write(R), nl)),
    ( bagof(K, fact(K, V), Ks), write(V-Ks), nl, fail ; true ),
    setof(V-K, fact(K, V), S), writeq(S), nl,
    ( setof(K, V^fact(K, V), S2) -> writeq(S2) ; write(none) ), nl,
    catch(atom_length(1, _), E1, (print(E1), nl)),
    catch(foo(1), error(E2, _), (print(E2), nl)),
    catch(X3 is 1 + a, error(E3, _), (print(E3), nl)),
    catch(throw(custom(1)), custom(C), (print(got(C)), nl)),
    retract(fact(2, b)), assertz(fact(4, c)), findall(K-V, fact(K, V), Fs), writeq(Fs), nl,
    format("~a|~w|~q|~d|~2d|~e|~4f|~g|~s|~c~n", [abc, 'A b', 'A b', 42, 314, 1.5, 2.0, 0.5, "str", 65]),
    format("~t~w~10||~w~t~10+|~t~d~6|~n", [right, left, 123]),
    format("~a~t~15|~a~n", [name, value]),
    format("~8|abc~n", []), format("~`-t~30|~n"),
    format("~D ~r ~8r ~16r ~R~n", [1234567, 10, 255, 255, 255]) ,
    format("~p and ~i~w~n", [quoted('X'), skipped, shown]),
    format("no args~n"), format("~w", hello), nl,
    count(N), writeq(N), nl,
    length(LL, 2), writeq(LL), nl,
    atom(foo), \+ atom(1), atomic("s"), compound(f(x)), \+ compound(a), var(_), callable(foo),
    is_list([a]), \+ is_list([a|_]), number(1.0), integer(3), float(3.0), ground(f(a)),
    write(types_ok), nl,
    X5 = "a string", string_concat(X5, " more", S5), string_length(S5, L5), writeq(S5-L5), nl,
    sort([c-1, a-2, b-3], Sorted), writeq(Sorted), nl,
    ( \+ \+ (X6 = 1, X6 == 1) -> write(dnot_ok) ; true ), nl,
    copy_term([A7, B7, A7], Cp), Cp = [P, Q, R7], ( P == R7, P \== Q -> write(copy_ok) ; write(copy_bad) ), nl,
    tab(3), write(x), nl,
    atom_chars(X8, [a, b]), atom_length(X8, L8), writeq(X8/L8), nl.
