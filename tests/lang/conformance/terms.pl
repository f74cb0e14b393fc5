%   Unification, comparison, type tests, term construction (ISO 8.2-8.5).

t(a = a, true).
t(a = b, false).
t(f(X, b) = f(a, Y), all(X-Y, [a-b])).
t(f(X, Y, X) = f(a, b, c), false).
t(1 = 1.0, false).
t(a \= b, true).
t(f(X) \= f(a), false).
t(unify_with_occurs_check(X, f(X)), false).
t(unify_with_occurs_check(f(X, Y), f(Y, a)), all(X-Y, [a-a])).
t(subsumes_term(f(_), f(a)), true).
t(subsumes_term(f(a), f(_)), false).
t(subsumes_term(f(X, X), f(Y, Z)), false).
t(subsumes_term(f(X, Y), f(Z, Z)), true).
t((subsumes_term(f(X), f(Y)), var(X), var(Y)), true).
t(a == a, true).
t(X == X, true).
t(_ == _, false).
t(f(a) \== f(b), true).
t(1 @< 1.0, false).
t(1.0 @< 1, true).
t(a @< b, true).
t(f(b) @< g(a), true).
t(f(a, b) @< g(a), false).
t(_ @< 1, true).
t(1 @< a, true).
t(a @< f(a), true).
t(compare(O, 1, 2), all(O, [<])).
t(compare(O, b, a), all(O, [>])).
t(compare(O, f(X), f(X)), all(O, [=])).
t(compare(=, 1, 1), true).
t(compare(<, 2, 1), false).
t(compare(foo, 1, 2), error(domain_error(order, foo))).
t(compare(1, 1, 2), error(type_error(atom, 1))).
t(var(_), true).
t(var(a), false).
t(nonvar(a), true).
t(atom(a), true).
t(atom([]), true, nil_is_atom).
t(atom('[]'), true).
t(atom("a"), false).
t(atom(1), false).
t(number(1.5), true).
t(integer(1.0), false).
t(integer(-3), true).
t(float(1.0), true).
t(atomic(f(a)), false).
t(atomic(1), true).
t(compound(f(a)), true).
t(compound([a]), true).
t(compound([]), false).
t(compound(-(1)), true).
t(compound(-1), false).
t(callable(foo), true).
t(callable(f(x)), true).
t(callable(3), false).
t(is_list([a|_]), false).
t(ground(f(a, b)), true).
t(ground(f(a, _)), false).
t(functor(foo(a, b, c), N, A), all(N/A, [foo/3])).
t(functor(T, foo, 3), all(T, [foo(_, _, _)])).
t(functor(T, foo, 0), all(T, [foo])).
t(functor(T, 1.5, 0), all(T, [1.5])).
t(functor(1.5, N, A), all(N/A, [1.5/0])).
t(functor(_, _, 3), error(instantiation_error)).
t(functor(_, foo, _), error(instantiation_error)).
t(functor(_, foo, a), error(type_error(integer, a))).
t(functor(_, foo, -1), error(domain_error(not_less_than_zero, -1))).
t(functor(_, 1.5, 1), error(type_error(atom, 1.5))).
t(functor(_, foo(a), 1), error(type_error(atomic, foo(a)))).
t(functor(_, foo(a), 0), error(type_error(atomic, foo(a)))).
t(arg(1, foo(a, b), A), all(A, [a])).
t(arg(3, foo(a, b), _), false).
t(arg(0, foo(a, b), _), false).
t(arg(N, foo(a, b), A), all(N-A, [1-a, 2-b])).
t(arg(1, foo(X), u), all(X, [u])).
t(arg(_, foo, _), error(type_error(compound, foo))).
t(arg(1, _, _), error(instantiation_error)).
t(arg(a, foo(a), _), error(type_error(integer, a))).
t(arg(1, 3, _), error(type_error(compound, 3))).
t(arg(-3, foo(a, b), _), error(domain_error(not_less_than_zero, -3))).
t(foo(a, b) =.. L, all(L, [[foo, a, b]])).
t(T =.. [foo, a], all(T, [foo(a)])).
t(T =.. [foo], all(T, [foo])).
t(T =.. [1.5], all(T, [1.5])).
t(a =.. L, all(L, [[a]])).
t(1 =.. L, all(L, [[1]])).
t(_ =.. _, error(instantiation_error)).
t(_ =.. [foo|_], error(instantiation_error)).
t(_ =.. [_, a], error(instantiation_error)).
t(_ =.. [foo|bar], error(type_error(list, [foo|bar]))).
t(_ =.. [], error(domain_error(non_empty_list, []))).
t(_ =.. [1, a], error(type_error(atom, 1))).
t(_ =.. [f(a)], error(type_error(atomic, f(a)))).
t(_ =.. [f(a), b], error(type_error(atom, f(a)))).
t(copy_term(f(X, Y, X), C), all(C, [f(A, B, A)])).
t((copy_term(f(X), f(Y)), X \== Y), true).
t(copy_term(a, a), true).
t(copy_term(f(a, foo, b), C), all(C, [f(a, foo, b)])).
t(term_variables(f(X, g(Y, X), _Z), Vs), all(Vs-X-Y, [[X, Y, _]-X-Y])).
t(term_variables(a, Vs), all(Vs, [[]])).
t(term_variables(f(_), foo), error(type_error(list, foo)), term_variables_list).
t(f(X, Y) =@= f(A, B), true).
t(f(X, X) =@= f(A, B), false).
t(f(X, a) \=@= f(Y, b), true).
t(numbervars(f(X, Y), 0, E), all(E, [2])).
t((numbervars(f(X, Y), 0, _), X == '$VAR'(0)), true).
t(setarg(1, foo(a), b), true).
t((T = f(a), setarg(1, T, b), T == f(b)), true).
t(acyclic_term(f(X, g(X))), true).
t((X = f(X), acyclic_term(X)), false).
t((X = f(Y), Y = g(X), cyclic_term(X)), true).
t(acyclic_term(a), true).
