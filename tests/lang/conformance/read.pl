%   Reading text: escapes in quoted text and read_term/2,3 over strings.

t(atom_codes('\x41\\x42\', L), all(L, [[65, 66]])).
t(atom_length('\x2124\', N), all(N, [1])).
t(atom_codes('\a\b\f\v\0\', L), all(L, [[7, 8, 12, 11, 0]])).
t(atom_codes('\\', L), all(L, [[92]])).
t(atom_codes('\'', L), all(L, [[39]])).
t(atom_codes('\"', L), all(L, [[34]])).
t(atom_codes('\`', L), all(L, [[96]])).
t(atom_codes("a\x41\b", L), all(L, [[0'a, 65, 0'b]])).
t(X = 0' , all(X, [32])).
t(X = 0'a, all(X, [97])).
t(X = 0''', all(X, [39])).
t(X = 0'\n, all(X, [10])).
t(X = "", all(X, [""])).
t(X = 'a''b', all(X, ['a\'b'])).
t(X = 0x1F, all(X, [31])).
t(X = 0o17, all(X, [15])).
t(X = 0b101, all(X, [5])).
t(X = 1.5e3, all(X, [1500.0])).
t(X = 1_000_000, all(X, [1000000])).
t(X = - 1, all(X, [-(1)])).
t(X = -1, all(X, [-1])).
t(X = -(1), all(X, [-(1)])).
t(X = - a, all(X, [-(a)])).
t(X = [a|[]], all(X, [[a]])).
t(X = '[]', all(X, ['[]'])).
t(X = {a}, all(X, ['{}'(a)])).
t(X = f(a;b), all(X, [f(;(a, b))])).
t(X = (a :- b, c), all(X, [':-'(a, ','(b, c))])).
t(term_to_atom(T, 'f(X, Y, X)'), all(T, [f(A, _, A)])).
t(term_to_atom(T, 'a + b * c'), all(T, [a + b * c])).
t(term_to_atom(_, 'f(a'), error(syntax_error(_))).
t(term_to_atom(_, 'a b'), error(syntax_error(_))).
t(term_string(T, "[1, 2 | X]"), all(T, [[1, 2|_]])).
t(read_term_from_atom('foo(X, bar)', T, []), all(T, [foo(_, bar)])).
