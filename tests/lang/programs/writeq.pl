% writeq/print of operators, negative numbers, quoting and special atoms.
main :-
    forall(member(T, [- 1, -(1), -(-(1)), 1 - -1, - a, \+ a, -(-(a)), f(:-, -, (a:-b), [a|b], 'A', []),
                      - (-1), 'hello world', "str", {a,b}, '\n', f(a;b), (a:-b,c;d->e), f(','),
                      f((a,b)), -(2.0), 1 + -2, a=b, [a=b,c], a is b, a mod b, (- = a), [-], -1+2,
                      -(3)-1, 1-(2-3), (1-2)-3, 2^3^4, (2^3)^4, - (1+2), \+ (a,b), f(- 1), f(-1),
                      'don''t', [], '[]', {}, 'a\\b', f(;, '|', '||'), (a|b), a=..b, -(-), - - - a,
                      "it's", 'Ä', f(_X), (a,b,c), (a->b;c), [1,2|_], - (1^2), (-1)^2, -(1)^2,
                      1.0, -1.0, 1.0e-10, 1.5e300, 0.1, (a:-b), (:- a), (?- a), f(?-), [a|[]],
                      'hello'(world), [](a), {}(x), 'x'+'Y', f(a- -1), 1*(2+3), (1*2)+3, 2*(-1),
                      a- (-(1)), -(3.0), - - 1, f(- - 1), 1 rdiv 2, @(a), #, $, 'end', f(!, [])]),
           ( writeq(T), nl )),
    print(f('A', "b", c)), nl,
    write(f('A', "b", 'c d')), nl,
    write_canonical([a, 'B'|_]), nl,
    write_canonical(f(X, Y, X, "s")), nl.
