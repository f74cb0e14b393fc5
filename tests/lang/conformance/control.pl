%   Control constructs and meta-calls (ISO 7.8, 8.15).

t(true, true).
t(fail, false).
t(false, false).
t(call(true), true).
t(call(fail), false).
t((X = 1, X == 1), true).
t(call(_), error(instantiation_error)).
t(call(1), error(type_error(callable, 1))).
t(call((fail, 1)), error(type_error(callable, (fail, 1)))).
t(call((write(3), 1)), error(type_error(callable, (write(3), 1)))).
t(call((1 ; true)), error(type_error(callable, (1 ; true)))).
t(call((true -> 2 ; true)), error(type_error(callable, (true -> 2 ; true)))).
t(call(foo:bar:baz:1), error(_)).
t(call(atom, a), true).
t(call(atom_length, abc, N), all(N, [3])).
t(call(1, a), error(type_error(callable, _))).
t(call(_, a), error(instantiation_error)).
t(call(call, call, true), true).
t((X = 1 ; X = 2), all(X, [1, 2])).
t((true ; fail), all(x, [x])).
t((true ; true), all(x, [x, x])).
t((! ; true), all(x, [x])).
t(((X = 1, !) ; X = 2), all(X, [1])).
t((fail -> true ; true), true).
t((true -> fail ; true), false).
t((true -> X = 1 ; X = 2), all(X, [1])).
t(((X = 1 ; X = 2) -> true ; true), all(X, [1])).
t((fail -> true), false).
t((member(X, [1,2,3]) *-> true ; X = none), all(X, [1, 2, 3])).
t((fail *-> true ; X = none), all(X, [none])).
t(\+ true, false).
t(\+ fail, true).
t(\+ 3, error(type_error(callable, _))).
t(\+ _, error(instantiation_error)).
t((X = 1, \+ X = 2), true).
t(once(member(X, [a, b])), all(X, [a])).
t(once(_), error(instantiation_error)).
t(once(4), error(type_error(callable, 4))).
t(ignore(fail), true).
t(forall(member(X, [1, 2]), X > 0), true).
t(forall(member(X, [1, -2]), X > 0), false).
t(catch(true, _, fail), true).
t(catch(fail, _, true), false).
t(catch(throw(ball), ball, true), true).
t(catch(throw(f(X)), f(Y), Y == X), false).
t(catch(throw(f(a)), f(Y), true), all(Y, [a])).
t(catch(catch(throw(ball), other, true), ball, X = caught), all(X, [caught])).
t(catch(number_codes(_, _), error(E, _), true), all(E, [instantiation_error])).
t(throw(_), error(instantiation_error)).
t(catch((member(X, [1, 2, 3]), X > 1, throw(found(X))), found(Y), true), all(Y, [2])).
t(catch(member(X, [1, 2]), _, true), all(X, [1, 2])).
t((catch(X = 1, _, true), X == 1), true).
t(findall(X, catch(member(X, [1,2]), _, true), L), all(L, [[1, 2]])).
t(repeat_three(L), all(L, [[1, 2, 3]])).
t(call((!, X = 1 ; X = 2)), all(X, [1])).
t((call(!) , fail ; true), true).
t(not(fail), true).
t(not(true), false).

repeat_three(L) :- nb_setval(rc, 0), findall(N, (repeat, nb_getval(rc, N0), N is N0 + 1, nb_setval(rc, N), (N >= 3 -> ! ; true)), L0), msort(L0, L1), L = L1.

% ^/2 is not a predicate outside bagof/setof.
t(call(_^true), error(existence_error(procedure, (^)/2))).
% Unknown procedures.
t(no_such_predicate_xyz, error(existence_error(procedure, no_such_predicate_xyz/0))).
t(catch(call(no_such_pred_abc, 1), error(existence_error(procedure, PI), _), true), all(PI, [no_such_pred_abc/1])).
t(\+ (fail, 1), error(type_error(callable, _))).
t(once((fail, 1)), error(type_error(callable, (fail, 1)))).
t(catch((fail, 1), error(E, _), true), all(E, [type_error(callable, (fail, 1))])).
t(ignore(3), error(type_error(callable, 3))).
