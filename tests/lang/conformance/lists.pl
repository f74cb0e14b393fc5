%   Sorting (ISO 8.4.3, 8.4.4) and list builtins.

t(msort([b, a, c, a], L), all(L, [[a, a, b, c]])).
t(sort([b, a, c, a], L), all(L, [[a, b, c]])).
t(sort([c, 1, b, 2.0, "s", f(a), _], L), all(L, [[_, 1, 2.0, "s", b, c, f(a)]])).
t(msort([1, 1.0], L), all(L, [[1.0, 1]])).
t(sort(_, _), error(instantiation_error)).
t(sort([a|_], _), error(instantiation_error)).
t(sort([a|b], _), error(type_error(list, [a|b]))).
t(sort(foo, _), error(type_error(list, foo))).
t(sort([b, a], [x|y]), error(type_error(list, [x|y])), sort_result_list).
t(sort([b, a], [a, b]), true).
t(sort([b, a], [b|_]), false).
t(sort(0, @>=, [1, 3, 2, 3], L), all(L, [[3, 3, 2, 1]])).
t(sort(1, @<, [f(2, a), f(1, b), f(2, c)], L), all(L, [[f(1, b), f(2, a)]])).
t(sort(1, @>=, [f(2, a), f(1, b), f(2, c)], L), all(L, [[f(2, a), f(2, c), f(1, b)]])).
t(sort(2, @<, [f(a)], _), error(_)).
t(sort(a, @<, [], _), error(type_error(integer, a)), sort4_checks).
t(sort(0, foo, [], _), error(domain_error(order, foo))).
t(keysort([b-1, a-2, b-0, a-1], L), all(L, [[a-2, a-1, b-1, b-0]])).
t(keysort([a-1, foo], _), error(type_error(pair, foo))).
t(keysort([a-1, _], _), error(instantiation_error)).
t(keysort([a-1|_], _), error(instantiation_error)).
t(keysort([a-1], [foo]), error(type_error(pair, foo)), sort_result_list).
t(keysort(foo, _), error(type_error(list, foo))).
t(length([a, b], N), all(N, [2])).
t(length(L, 2), all(L, [[_, _]])).
t(length([a|T], 3), all(T, [[_, _]])).
t((length(L, N), N >= 2, !), all(L, [[_, _]])).
t(length(_, -1), error(domain_error(not_less_than_zero, -1))).
t(length(_, a), error(type_error(integer, a))).
t(length([a|b], _), error(type_error(list, [a|b]))).
t(length(foo, _), error(type_error(list, foo))).
t(length([a, b], 3), false).
t(member(X, [a, b]), all(X, [a, b])).
t(memberchk(b, [a, b, c]), true).
t(append(X, Y, [1, 2]), all(X-Y, [[]-[1, 2], [1]-[2], [1, 2]-[]])).
t(reverse([1, 2, 3], L), all(L, [[3, 2, 1]])).
t(nth0(1, [a, b, c], E), all(E, [b])).
t(nth1(1, [a, b, c], E), all(E, [a])).
t(last([1, 2, 3], E), all(E, [3])).
t(sum_list([1, 2, 3], S), all(S, [6])).
t(max_list([1, 5, 3], M), all(M, [5])).
t(min_list([4, 2, 3], M), all(M, [2])).
t(numlist(1, 3, L), all(L, [[1, 2, 3]])).
t(list_to_set([a, b, a], S), all(S, [[a, b]])).
t(exclude([X]>>(X > 1), [1, 2, 3], L), all(L, [[1]])).
t(foldl([X, A0, A]>>(A is A0 + X), [1, 2, 3], 0, S), all(S, [6])).
t(maplist([X, Y]>>(Y is X * 2), [1, 2], L), all(L, [[2, 4]])).
t(select(b, [a, b, c], R), all(R, [[a, c]])).
t(subtract([1, 2, 3], [2], R), all(R, [[1, 3]])).
t(sumlist([1, 2], S), all(S, [3])).
t(msort(foo, _), error(type_error(list, foo))).
