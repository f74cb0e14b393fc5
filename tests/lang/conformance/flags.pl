%   Prolog flags (ISO 7.11, 8.17) and operators (ISO 8.14.3, 8.14.4).

t(current_prolog_flag(bounded, B), all(B, [false])).
t(current_prolog_flag(max_integer, M), all(M, [9223372036854775807]), integer_flags).
t(current_prolog_flag(min_integer, M), all(M, [-9223372036854775808]), integer_flags).
t(current_prolog_flag(integer_rounding_function, F), all(F, [toward_zero])).
t(current_prolog_flag(unknown, F), all(F, [error])).
t(current_prolog_flag(debug, F), all(F, [false])).
t(current_prolog_flag(no_such_flag_abc, _), false).
t(current_prolog_flag(5, _), error(type_error(atom, 5))).
t((current_prolog_flag(F, _), F == bounded), true).
t((set_prolog_flag(debug, true), current_prolog_flag(debug, V), set_prolog_flag(debug, false)), all(V, [true])).
t((set_prolog_flag(unknown, fail), (undefined_thing_q -> R = yes ; R = no), set_prolog_flag(unknown, error)), all(R, [no])).
t(set_prolog_flag(_, true), error(instantiation_error)).
t(set_prolog_flag(debug, _), error(instantiation_error)).
t(set_prolog_flag(5, true), error(type_error(atom, 5))).
t(set_prolog_flag(no_such_flag_abc, true), error(domain_error(prolog_flag, no_such_flag_abc)), unknown_flag).
t(set_prolog_flag(max_arity, 40), error(permission_error(modify, flag, max_arity))).
t(set_prolog_flag(bounded, true), error(permission_error(modify, flag, bounded))).
t(set_prolog_flag(debug, maybe), error(domain_error(flag_value, debug+maybe)), flag_value_error).
t(set_prolog_flag(unknown, foo), error(domain_error(flag_value, unknown+foo)), flag_value_error).
t((op(200, xfx, ++), term_to_atom(X, 'a ++ b'), X =.. L), all(L, [[++, a, b]])).
t((op(700, xfx, ===>), current_op(P, T, ===>)), all(P-T, [700-xfx])).
t((op(0, xfx, ===>), current_op(_, xfx, ===>)), false).
t(op(_, xfx, foo), error(instantiation_error)).
t(op(100, _, foo), error(instantiation_error)).
t(op(100, xfx, _), error(instantiation_error)).
t(op(1201, xfx, foo), error(domain_error(operator_priority, 1201))).
t(op(a, xfx, foo), error(type_error(integer, a))).
t(op(100, abc, foo), error(domain_error(operator_specifier, abc))).
t(op(100, 1, foo), error(type_error(atom, 1))).
t(op(100, xfx, 1), error(type_error(list, 1))).
t(op(100, xfx, [a, 1]), error(type_error(atom, 1))).
t(op(100, xfx, [a|_]), error(instantiation_error)).
t(op(1000, xfy, ','), error(permission_error(modify, operator, ','))).
t(op(1000, xfy, '|'), error(permission_error(create, operator, '|'))).
t(op(1000, fy, '|'), error(permission_error(create, operator, '|'))).
t(op(100, xfx, {}), error(permission_error(create, operator, {})), op_curly).
t(current_op(P, xfy, ','), all(P, [1000])).
t(current_op(P, T, mod), all(P-T, [400-yfx])).
t(current_op(1201, _, _), error(domain_error(operator_priority, 1201))).
t(current_op(_, foo, _), error(domain_error(operator_specifier, foo))).
t(current_op(_, _, 1), error(type_error(atom, 1))).
t(current_op(a, _, _), error(_)).
t((char_conversion(a, b), current_char_conversion(a, X), char_conversion(a, a)), all(X, [b])).
t(char_conversion(ab, c), error(representation_error(character)), char_conversion_error).
t(char_conversion(_, c), error(instantiation_error)).
