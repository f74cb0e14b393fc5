% Arithmetic results a classic program would notice.
show(E) :- catch((X is E, writeq(E = X)), error(Err, _), writeq(E-Err)), nl.
main :-
    forall(member(E, [7/2, 8/2, 7//2, -7//2, 7 rem -2, -7 rem 2, 7 mod -2, -7 mod 2, -7 div 2,
                      2**3, 2**(-1), 2^100, 2.0**3, 2^3.0, 9**0.5, 1/0, 1/0.0, 0/5,
                      round(2.5), round(-2.5), round(3.4), truncate(-3.7), ceiling(2.1), floor(-2.1),
                      integer(2.5), float(7), float_integer_part(-3.7), float_fractional_part(2.5),
                      abs(-3), sign(-2.5), min(2, 3.0), max(2, 2.0), sqrt(16), 10.0, 1.0e10, 1.0e15,
                      1.5e-7, 123456789.0*1000000000.0, 0.1+0.2, 1.0e100, -0.0, 5 xor 3, 5 /\ 3, 5 \/ 3,
                      \ 5, 1 << 70, -17 >> 2, msb(1000), gcd(12, 18), 100!, e, pi, cot(1.0), atan2(1, 2),
                      atan(1, 2), copysign(2, -0.0), log(2, 8), exp(0), 3 * -2, - (3), -(-(3)),
                      123456789012345678901234567890 * 98765432109876543210, 7 / 7.0, 2 ** 0.5,
                      truncate(1.0e20), max(1, 1.0), cos(0), 5 - 3 - 1, 2 ** 3 ** 2, 2 ^ 3 ^ 2,
                      foo + 1, a, "a" + 0]),
           show(E)).
