%   Arithmetic evaluation and comparison (ISO 8.6, 8.7, 9).

t(X is 1 + 2, all(X, [3])).
t(X is 7 - 10, all(X, [-3])).
t(X is 3 * 1.5, all(X, [4.5])).
t(X is 7 // 2, all(X, [3])).
t(X is -7 // 2, all(X, [-3])).
t(X is 7 mod 2, all(X, [1])).
t(X is -7 mod 2, all(X, [1])).
t(X is 7 mod -2, all(X, [-1])).
t(X is -7 rem 2, all(X, [-1])).
t(X is 7 / 2, all(X, [3.5])).
t(X is 1 / 4, all(X, [0.25])).
t(X is abs(-3), all(X, [3])).
t(X is abs(-3.0), all(X, [3.0])).
t(X is sign(-2), all(X, [-1])).
t(X is sign(2.5), all(X, [1.0])).
t(X is min(2, 3), all(X, [2])).
t(X is max(2, 3.0), all(X, [3.0])).
t(X is min(1, 1.0), all(X, [1.0])).
t(X is max(2, 1.0), all(X, [2])).
t(X is float(3), all(X, [3.0])).
t(X is float_integer_part(3.7), all(X, [3.0])).
t(X is float_fractional_part(-0.5), all(X, [-0.5])).
t(X is truncate(-3.7), all(X, [-3])).
t(X is round(2.5), all(X, [3])).
t(X is round(-2.5), all(X, [-3])).
t(X is ceiling(2.1), all(X, [3])).
t(X is floor(-2.1), all(X, [-3])).
t(X is 2 ** 3, all(X, [8])).
t(X is 2 ** -1, all(X, [0.5])).
t(X is 2.0 ** 3, all(X, [8.0])).
t(X is 2 ^ 3, all(X, [8])).
t(X is 2 ^ 100, all(X, [1267650600228229401496703205376])).
t(X is 1 >> 0, all(X, [1])).
t(X is 16 >> 2, all(X, [4])).
t(X is 1 << 4, all(X, [16])).
t(X is 5 /\ 3, all(X, [1])).
t(X is 5 \/ 3, all(X, [7])).
t(X is \ 5, all(X, [-6])).
t(X is xor(5, 3), all(X, [6])).
t(X is sqrt(4), all(X, [2.0])).
t(X is atan2(0, 1), all(X, [0.0])).
t(X is exp(0), all(X, [1.0])).
t(X is log(1), all(X, [0.0])).
t(X is 9007199254740993 + 1, all(X, [9007199254740994])).
t(X is - (3), all(X, [-3])).
t(X is max(1, 1.0), all(X, [1.0])).
t(X is gcd(12, 18), all(X, [6])).
t(X is msb(8), all(X, [3])).
t(X is cot(1.0) - 1 / tan(1.0), all(X, [0.0]), cot).
t(X is "a" + 0, all(X, [97])).
t(X is [x] + 0, all(X, [120])).
t(_ is _, error(instantiation_error)).
t(_ is 1 + _, error(instantiation_error)).
t(_ is foo + 1, error(type_error(evaluable, foo/0))).
t(_ is foo(1), error(type_error(evaluable, foo/1))).
t(_ is 1 / 0, error(evaluation_error(zero_divisor))).
t(_ is 1 // 0, error(evaluation_error(zero_divisor))).
t(_ is 1 mod 0, error(evaluation_error(zero_divisor))).
t(_ is 1.0 / 0, error(evaluation_error(zero_divisor))).
t(_ is 1 rem 0, error(evaluation_error(zero_divisor))).
t(_ is 1.5 // 2, error(type_error(integer, 1.5))).
t(_ is 1.5 mod 2, error(type_error(integer, 1.5))).
t(_ is 1 >> 1.0, error(type_error(integer, 1.0))).
t(_ is \ 2.0, error(type_error(integer, 2.0))).
t(_ is sqrt(-1), error(evaluation_error(undefined))).
t(_ is log(0), error(evaluation_error(undefined)), log_zero).
t(_ is log(-1.0), error(evaluation_error(undefined))).
t(_ is asin(2), error(evaluation_error(undefined))).
t(_ is acos(-2.0), error(evaluation_error(undefined))).
t(_ is exp(1000000), error(evaluation_error(float_overflow))).
t(_ is 10.0 ** 400, error(evaluation_error(float_overflow))).
t(_ is float(10 ^ 400), error(evaluation_error(float_overflow))).
t(_ is 2 ^ -1, error(type_error(float, 2)), int_power_negative).
t(_ is 0 ^ -1, error(evaluation_error(zero_divisor))).
t(_ is 0.0 ** -1, error(evaluation_error(zero_divisor))).
t(X is 1 ^ -3, all(X, [1])).
t(X is -1 ^ -3, all(X, [-1])).
t(_ is truncate(inf), error(evaluation_error(undefined)), float_special).
t(_ is round(nan), error(evaluation_error(undefined)), float_special).
t(_ is a, error(type_error(evaluable, a/0))).
t(_ is "ab" + 1, error(type_error(_, _))).
t(_ is f(a) + 1, error(type_error(evaluable, f/1)), evaluable_order).
t(_ is cot(0), error(evaluation_error(undefined)), cot).
t(_ is cot(0.0), error(evaluation_error(undefined)), cot).
t(X is 10 ^ 5000 // 10 ^ 4999, all(X, [10])).
t(1 =:= 1.0, true).
t(1 =\= 2, true).
t(1 < 2, true).
t(2 > 1.5, true).
t(1 =< 1, true).
t(1 >= 2, false).
t(_ < 1, error(instantiation_error)).
t(a < 1, error(type_error(evaluable, a/0))).
t(1 + a =:= 1, error(type_error(evaluable, a/0))).
t(9007199254740993 =:= 9007199254740992.0, true).
t(9007199254740993 > 9007199254740992.0, false).
t(10 ^ 400 > 1.0e300, true).
t(succ(X, 4), all(X, [3])).
t(succ(3, X), all(X, [4])).
t(succ(_, 0), false).
t(succ(_, _), error(instantiation_error)).
t(succ(a, _), error(type_error(integer, a))).
t(succ(_, -1), error(domain_error(not_less_than_zero, -1))).
t(succ(-1, _), error(domain_error(not_less_than_zero, -1))).
t(plus(1, 2, X), all(X, [3])).
t(plus(1, X, 3), all(X, [2])).
t(plus(_, _, 3), error(instantiation_error)).
t(between(1, 3, X), all(X, [1, 2, 3])).
t(between(3, 1, _), false).
t(between(1, inf, 3), true).
t(between(1, a, _), error(type_error(integer, a))).
t(between(_, 3, _), error(instantiation_error)).
t(between(1, 3, a), error(type_error(integer, a))).
t(X is 1 << -1, all(X, [0])).
t(X is 8 >> -2, all(X, [32])).
t(X is -5 >> 100, all(X, [-1])).
t(_ is 2 ** (2 ** 64), error(resource_error(_))).
t(_ is 1 << (2 ** 64), error(resource_error(_))).
t(_ is random(0), error(domain_error(not_less_than_one, 0))).
t(_ is 0.0 / 0, error(evaluation_error(undefined))).
t(X is 3 ^ 100000 mod 7, all(X, [4])).
