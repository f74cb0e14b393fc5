%   Atoms, characters and codes (ISO 8.16) and SWI-Prolog's text predicates.

t(atom_length(abc, N), all(N, [3])).
t(atom_length('', N), all(N, [0])).
t(atom_length('scarab\x41\', N), all(N, [7])).
t(atom_length(abc, 3), true).
t(atom_length(abc, 4), false).
t(atom_length(_, _), error(instantiation_error)).
t(atom_length(f(a), _), error(type_error(atom, f(a))), text_type_error).
t(atom_length(abc, foo), error(type_error(integer, foo))).
t(atom_length(abc, -1), error(domain_error(not_less_than_zero, -1)), atom_length_negative).
t(atom_length(123, N), all(N, [3]), text_accepts_numbers).
t(atom_length("abc", N), all(N, [3])).
t(atom_concat(ab, cd, X), all(X, [abcd])).
t(atom_concat(X, cd, abcd), all(X, [ab])).
t(atom_concat(ab, X, abcd), all(X, [cd])).
t(atom_concat(X, Y, ab), all(X-Y, [''-ab, a-b, ab-''])).
t(atom_concat(a, b, ab), true).
t(atom_concat(a, b, ba), false).
t(atom_concat(_, b, _), error(instantiation_error)).
t(atom_concat(_, _, _), error(instantiation_error)).
t(atom_concat(f(a), b, _), error(type_error(atomic, f(a)))).
t(atom_concat(a, b, f(x)), error(type_error(atomic, f(x)))).
t(atom_concat(abc, 12, X), all(X, [abc12])).
t(sub_atom(abracadabra, 0, 5, _, S), all(S, [abrac])).
t(sub_atom(abracadabra, _, 5, 0, S), all(S, [dabra])).
t(sub_atom(abracadabra, B, 2, A, ab), all(B-A, [0-9, 7-2])).
t(sub_atom(abracadabra, 3, L, 3, S), all(L-S, [5-acada])).
t(sub_atom(ab, B, L, A, S), all(B-L-A-S, [0-0-2-'', 0-1-1-a, 0-2-0-ab, 1-0-1-'', 1-1-0-b, 2-0-0-''])).
t(sub_atom(abc, B, 1, A, S), all(S, [a, b, c])).
t(sub_atom(abc, 4, _, _, _), false).
t(sub_atom(_, _, _, _, _), error(instantiation_error)).
t(sub_atom(f(a), _, _, _, _), error(type_error(atom, f(a)))).
t(sub_atom('Banana', a, 2, _, _), error(type_error(integer, a))).
t(sub_atom('Banana', _, -1, _, _), error(domain_error(not_less_than_zero, -1))).
t(sub_atom(abc, _, _, _, f(x)), error(type_error(atom, f(x)))).
t(atom_chars(abc, L), all(L, [[a, b, c]])).
t(atom_chars(X, [a, b]), all(X, [ab])).
t(atom_chars('', L), all(L, [[]])).
t(atom_chars(X, []), all(X, [''])).
t(atom_chars(abc, [a|T]), all(T, [[b, c]])).
t(atom_chars(_, _), error(instantiation_error)).
t(atom_chars(_, [a|_]), error(instantiation_error)).
t(atom_chars(_, [a, b|_]), error(instantiation_error)).
t(atom_chars(_, [a, _]), error(instantiation_error)).
t(atom_chars(_, iso), error(type_error(list, iso))).
t(atom_chars(_, [a|foo]), error(type_error(list, [a|foo]))).
t(atom_chars(_, [a, f(b)]), error(type_error(character, f(b)))).
t(atom_chars(_, [a, bc]), error(type_error(character, bc))).
t(atom_chars(f(a), _), error(type_error(atom, f(a)))).
t(atom_chars(12, L), all(L, [['1', '2']]), text_accepts_numbers).
t(atom_codes(abc, L), all(L, [[0'a, 0'b, 0'c]])).
t(atom_codes(X, [0'a, 0'b]), all(X, [ab])).
t(atom_codes(_, 0'x), error(type_error(list, 0'x))).
t(atom_codes(_, [0'a|_]), error(instantiation_error)).
t(atom_codes(_, [a]), error(representation_error(character_code)), character_code_error).
t(atom_codes(_, [-1]), error(representation_error(character_code)), character_code_error).
t(atom_codes(_, [f(x)]), error(representation_error(character_code)), character_code_error).
t(char_code(a, X), all(X, [0'a])).
t(char_code(X, 0'b), all(X, [b])).
t(char_code(a, 0'a), true).
t(char_code(_, _), error(instantiation_error)).
t(char_code(ab, _), error(type_error(character, ab))).
t(char_code(1, _), error(type_error(character, 1))).
t(char_code(a, x), error(type_error(integer, x))).
t(char_code(_, x), error(type_error(integer, x))).
t(char_code(_, -2), error(representation_error(character_code)), character_code_error).
t(char_code(_, -1), error(representation_error(character_code)), character_code_error).
t(char_code(_, 1114112), error(representation_error(character_code)), character_code_error).
t(number_chars(N, ['3', '3']), all(N, [33])).
t(number_chars(33, L), all(L, [['3', '3']])).
t(number_chars(33.0, L), all(L, [['3', '3', '.', '0']])).
t(number_chars(N, ['-', '2', '5']), all(N, [-25])).
t(number_chars(N, [' ', '1']), all(N, [1])).
t(number_chars(N, ['0', x, f]), all(N, [15])).
t(number_chars(N, ['0', '''', a]), all(N, [97])).
t(number_chars(N, ['4', '.', '2']), all(N, [4.2])).
t(number_chars(N, ['4', '2', '.', '0', e, '-', '1']), all(N, [4.2])).
t(number_chars(3.3, ['3'|T]), all(T, [['.', '3']])).
t(number_chars(N, ['3', ' ']), error(syntax_error(_))).
t(number_chars(N, [a]), error(syntax_error(_))).
t(number_chars(N, []), error(syntax_error(_))).
t(number_chars(_, _), error(instantiation_error)).
t(number_chars(_, ['1'|_]), error(instantiation_error)).
t(number_chars(a, _), error(type_error(number, a))).
t(number_chars(_, foo), error(type_error(list, foo))).
t(number_chars(_, ['4', 2]), error(type_error(character, 2))).
t(number_chars(_, ['4', f(x)]), error(type_error(character, f(x)))).
t(number_codes(N, [0'1, 0'2]), all(N, [12])).
t(number_codes(12, L), all(L, [[0'1, 0'2]])).
t(number_codes(N, " 12"), all(N, [12])).
t(number_codes(N, "0x1A"), all(N, [26])).
t(number_codes(_, [0'a]), error(syntax_error(_))).
t(number_codes(_, [0'1|_]), error(instantiation_error)).
t(number_codes(_, [-1]), error(representation_error(character_code)), character_code_error).
t(number_codes(a, _), error(type_error(number, a))).
t(atom_number('12', N), all(N, [12])).
t(atom_number(abc, _), false).
t(atom_number(A, 3.5), all(A, ['3.5'])).
t(atom_number(_, _), error(instantiation_error)).
t(atom_string(abc, S), all(S, ["abc"])).
t(atom_string(A, "xy"), all(A, [xy])).
t(string_concat("ab", "cd", S), all(S, ["abcd"])).
t(string_concat(X, Y, "ab"), all(X-Y, [""-"ab", "a"-"b", "ab"-""])).
t(string_chars(S, [h, i]), all(S, ["hi"])).
t(string_codes("hi", L), all(L, [[0'h, 0'i]])).
t(string_length("abc", N), all(N, [3])).
t(string_code(1, "abc", C), all(C, [0'a])).
t(string_code(4, "abc", _), false).
t(sub_string("hello", 1, 3, _, S), all(S, ["ell"])).
t(split_string("a,b,,c", ",", "", L), all(L, [["a", "b", "", "c"]])).
t(split_string("  hi  ", "", " ", L), all(L, [["hi"]])).
t(atomic_list_concat([a, b, 1], X), all(X, [ab1])).
t(atomic_list_concat([a, b], '-', X), all(X, ['a-b'])).
t(atomic_list_concat(L, '-', 'a-b-c'), all(L, [[a, b, c]])).
t(atomic_list_concat(L, '', abc), error(domain_error(non_empty_atom, ''))).
t(atomic_list_concat([a, _], X), error(instantiation_error)).
t(upcase_atom(abc, X), all(X, ['ABC'])).
t(downcase_atom('AbC', X), all(X, [abc])).
t(char_type(a, alpha), true).
t(char_type('1', digit(W)), all(W, [1])).
t(char_type(a, to_lower(U)), all(U, ['A'])).
t(char_type('A', to_upper(L)), all(L, [a])).
t(term_to_atom(T, 'foo(X, bar)'), all(T, [foo(_, bar)])).
t(term_to_atom(_, 'foo('), error(syntax_error(_))).
t(term_to_atom(f(a, 'B'), A), all(A, ['f(a,\'B\')'])).
t(atom_to_term('f(X, Y, X)', T, B), all(T-B, [f(X, Y, X)-['X' = X, 'Y' = Y]])).
t(term_string(S, "g(1)"), all(S, [g(1)])).
t(atom_length('\x41\\x42\', N), all(N, [2])).
t(atom_codes('\x41\', L), all(L, [[65]])).
t(atom_codes('\101\', L), all(L, [[65]])).
t(atom_codes('a\
b', L), all(L, [[0'a, 0'b]])).
t(atom_codes('it''s', L), all(L, [[0'i, 0't, 39, 0's]])).
