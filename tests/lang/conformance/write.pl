%   Writing terms (ISO 8.14.2).

t(write(f(a, 'B c', "s")), out('f(a,B c,s)')).
t(writeq(f(a, 'B c', "s")), out('f(a,\'B c\',"s")')).
t(print(f('B')), out('f(\'B\')')).
t(writeq([a, 'B'|c]), out('[a,\'B\'|c]')).
t(writeq('\n'), out('\'\\n\'')).
t(writeq(''), out('\'\'')).
t(writeq([]), out('[]')).
t(writeq({a, b}), out('{a,b}')).
t(writeq(- 1), out('- 1')).
t(writeq(-(1)), out('- 1')).
t(writeq(1 - -1), out('1- -1')).
t(writeq(- a), out('-a')).
t(writeq(-(-(a))), out('- -a')).
t(writeq((a :- b, c ; d -> e)), out('a:-b,c;d->e')).
t(writeq(f((a :- b))), out('f((a:-b))')).
t(writeq(f((a, b))), out('f((a,b))')).
t(writeq(f((:-))), out('f(:-)')).
t(writeq(1 + 2 * 3), out('1+2*3')).
t(writeq((1 + 2) * 3), out('(1+2)*3')).
t(writeq(a - (b - c)), out('a-(b-c)')).
t(writeq(f(;)), out('f(;)')).
t(writeq('hello world'), out('\'hello world\'')).
t(writeq(f('$VAR'(1), '$VAR'(27))), out('f(B,B1)')).
t(print('$VAR'(3)), out('D')).
t(write('$VAR'(0)), out('A')).
t(write_canonical(f('$VAR'(1), [a], "s", X, X, _)), out('f(\'$VAR\'(1),[a],"s",A,A,_)')).
t(write_canonical(1 + 2), out('+(1,2)')).
t(write_term(f('$VAR'(1)), [numbervars(true)]), out('f(B)')).
t(write_term(f('$VAR'(1)), [numbervars(false), quoted(true)]), out('f(\'$VAR\'(1))')).
t(write_term(1 + 2, [ignore_ops(true)]), out('+(1,2)')).
t(write_term('A', [quoted(true)]), out('\'A\'')).
t(write_term(f(X, Y), [variable_names(['X' = X, 'Y' = Y])]), out('f(X,Y)')).
t(write_term(f(a, b), [spacing(next_argument)]), out('f(a, b)')).
t(write_term(a, [fullstop(true), nl(true)]), out('a.\n')).
t(writeq(1.0), out('1.0')).
t(writeq(-0.0), out('-0.0')).
t(writeq(1.0e10), out('10000000000.0')).
t(writeq(1.5e300), out('1.5e+300')).
t(writeq(2.0e-5), out('2.0e-5')).
t(writeq(123456789012345678901234567890), out('123456789012345678901234567890')).
t(writeq('\\'), out('\\')).
t(writeq(f(',')), out('f(\',\')')).
t(writeq(f('|')), out('f(\'|\')')).
t(writeq(a:b:c), out('a:b:c')).
t(writeq((a , b)), out('a,b')).
t(writeq(1 = (:-)), out('1=(:-)')).
t(writeq(\+ (a)), out('\\+a')).
t(writeq(- (-)), out('- (-)')).
t(writeq([-]), out('[-]')).
t(writeq('\t'), out('\'\\t\'')).
t(nl, out('\n')).
t(tab(3), out('   ')).
t(tab(1 + 1), out('  ')).
t(tab(a), error(type_error(evaluable, a/0))).
t(format("~w and ~q~n", [a, 'B']), out('a and \'B\'\n')).
t(format("~a~t~10|~w", [abc, x]), out('abc       x')).
t(format("~t~w~10|", [right]), out('     right')).
t(format("~d", [42]), out('42')).
t(format("~2d", [1234]), out('12.34')).
t(format("~D", [1234567]), out('1,234,567')).
t(format("~2f", [3.14159]), out('3.14')).
t(format("~e", [1.0]), out('1.000000e+00')).
t(format("~s", [[0'h, 0'i]]), out('hi')).
t(format("~c~c", [104, 105]), out('hi')).
t(format("~8|~a", [x]), out('        x')).
t(format("~r", [10]), out('12')).
t(format("~8r", [64]), out('100')).
t(format("~16r", [255]), out(ff)).
t(format("~i~w", [a, b]), out(b)).
t(format("~p", ['X']), out('\'X\'')).
t(format("~~"), out('~')).
t(format("~w", x), out(x)).
t(format("~d", [a]), error(type_error(evaluable, a/0))).
t(format("~d", [1.5]), error(format_argument_type(d, 1.5))).
t(format("~a", []), error(format(_))).
t(format("~w ~w", [a]), error(format(_))).
t(format("~w", [a, b]), error(format(_))).
t(format("~z", [a]), error(existence_error(format_character, z))).
t(format(_, []), error(instantiation_error)).
t(format(atom(A), "~w-~w", [a, b]), all(A, ['a-b'])).
t(format(string(S), "~a", [x]), all(S, ["x"])).
t(format(codes(C), "ab", []), all(C, [[0'a, 0'b]])).
t(with_output_to(string(S), (write(a), write(b))), all(S, ["ab"])).
t(with_output_to(atom(A), fail), false).
t(with_output_to(foo, true), error(_)).
t(catch(with_output_to(atom(_), throw(x)), x, true), true).
t((with_output_to(atom(_), write(inner)), write(after)), out(after)).
