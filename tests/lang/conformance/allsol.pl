%   All solutions (ISO 8.10).

p(1, a). p(2, b). p(3, a).
q(1). q(2).

t(findall(X, member(X, [c, a, b]), L), all(L, [[c, a, b]])).
t(findall(X, fail, L), all(L, [[]])).
t(findall(X-Y, member(X, [1]), L), all(L, [[1-_]])).
t(findall(X, (X = 1 ; X = 2), [A, B]), all(A-B, [1-2])).
t(findall(X, G, _), error(instantiation_error)).
t(findall(X, 4, _), error(type_error(callable, 4))).
t(findall(X, (fail, 1), _), error(type_error(callable, (fail, 1)))).
t(findall(X, true, [a|b]), error(type_error(list, [a|b])), findall_result_list).
t(findall(X, member(X, [1, 2]), L, [3]), all(L, [[1, 2, 3]])).
t(bagof(X, p(X, Y), L), all(Y-L, [a-[1, 3], b-[2]])).
t(bagof(X, Y^p(X, Y), L), all(L, [[1, 2, 3]])).
t(bagof(X, fail, _), false).
t(bagof(X, (X = Y ; X = Z), L), all(L-Y-Z, [[Y, Z]-Y-Z])).
t(bagof(X, (X = Y ; X = Z ; Y = 1), L), all(L-Y, [[Y, Z]-Y, [_]-1])).
t(bagof(X, (Y^p(X, Y) ; q(X)), L), error(existence_error(procedure, (^)/2))).
t(bagof(X, Y^(p(X, Y) ; q(X)), L), all(L, [[1, 2, 3, 1, 2]])).
t(bagof(X, _, _), error(instantiation_error)).
t(bagof(X, 1, _), error(type_error(callable, 1))).
t(bagof(f(X, Y), (X = a ; Y = b), L), all(L, [[f(a, _), f(_, b)]])).
t(setof(X, member(X, [c, a, b, a]), L), all(L, [[a, b, c]])).
t(setof(X-Y, member(X-Y, [b-1, a-2]), L), all(L, [[a-2, b-1]])).
t(setof(X, p(X, Y), L), all(Y-L, [a-[1, 3], b-[2]])).
t(setof(Y, X^p(X, Y), L), all(L, [[a, b]])).
t(setof(X, fail, _), false).
t(setof(X, member(X, [f(_), f(a)]), L), all(L, [[f(_), f(a)]])).
t(aggregate_all(count, q(_), N), all(N, [2])).
t(aggregate_all(sum(X), q(X), S), all(S, [3])).
t(aggregate_all(max(X), q(X), M), all(M, [2])).
t(aggregate_all(bag(X), q(X), B), all(B, [[1, 2]])).
t(forall(q(X), X > 0), true).
