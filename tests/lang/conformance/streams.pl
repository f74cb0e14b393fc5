%   Streams (ISO 8.11-8.13).

t(current_output(S), true).
t((current_output(S), current_output(S)), true).
t(current_output(foo), error(domain_error(stream, foo)), current_stream_arg).
t(current_input(foo), error(domain_error(stream, foo)), current_stream_arg).
t(set_output(_), error(instantiation_error)).
t(set_input(foo), error(existence_error(stream, foo))).
t(set_input(user_output), error(permission_error(input, stream, user_output))).
t(set_output(user_input), error(permission_error(output, stream, user_input))).
t(set_output(f(x)), error(domain_error(stream_or_alias, f(x)))).
t((tmp_file_name('w1.txt', F), open(F, write, S), write(S, 'hello.'), nl(S), close(S),
   open(F, read, R), read_term(R, T, []), close(R)), all(T, [hello])).
t((with_file('w2.txt', 'foo(X, Y, X). bar. ', F), open(F, read, S),
   read_term(S, T, [variable_names(V), singletons(Sg), variables(Vs)]), read(S, T2), read(S, T3), close(S)),
  all(T-V-Sg-Vs-T2-T3, [foo(A, B, A)-['X' = A, 'Y' = B]-['Y' = B]-[A, B]-bar-end_of_file])).
t((with_file('w3.txt', 'f(_X, _, Y). ', F), open(F, read, S), read_term(S, _, [singletons(Sg)]), close(S)),
  all(Sg, [['_X' = _, 'Y' = _]])).
t((with_file('w4.txt', 'a. % trailing comment\n/* and a block */\n', F), open(F, read, S),
   read(S, T1), read(S, T2), close(S)), all(T1-T2, [a-end_of_file])).
t((with_file('w5.txt', '/* a. b. */ c. d.', F), open(F, read, S), read(S, T1), read(S, T2), close(S)),
  all(T1-T2, [c-d])).
t((with_file('w6.txt', 'x. y.', F), open(F, read, S), read(S, T1), read(S, T2), close(S)), all(T1-T2, [x-y])).
t((with_file('w7.txt', 'foo(', F), open(F, read, S), catch(read(S, _), error(E, _), true), close(S)),
  like(E, [syntax_error(_)])).
t((with_file('w8.txt', 'foo bar. baz.', F), open(F, read, S), catch(read(S, _), error(E, _), true), read(S, T),
   close(S)), all(T, [baz])).
t((with_file('w9.txt', 'a.', F), open(F, read, S), read(S, _), read(S, T), close(S)), all(T, [end_of_file])).
t((with_file('w10.txt', '\'a. b\'. "c. d". 0\'. .', F), open(F, read, S), read(S, A), read(S, B), read(S, C),
   close(S)), all(A-B-C, ['a. b'-"c. d"-0'.])).
t((with_file('c1.txt', 'ab', F), open(F, read, S), get_char(S, C1), peek_char(S, C2), get_char(S, C3),
   get_char(S, C4), close(S)), all([C1, C2, C3, C4], [[a, b, b, end_of_file]])).
t((with_file('c2.txt', 'ab', F), open(F, read, S), get_code(S, C1), peek_code(S, C2), get_code(S, _),
   get_code(S, C4), close(S)), all([C1, C2, C4], [[0'a, 0'b, -1]])).
t((with_file('c3.txt', '', F), open(F, read, S), get_char(S, end_of_file),
   catch(get_char(S, _), error(E, _), true), close(S)), like(E, [permission_error(input, past_end_of_stream, _)]), eof_action_default).
t((with_file('c4.txt', '', F), open(F, read, S, [eof_action(eof_code)]), get_char(S, C1), get_char(S, C2),
   close(S)), all(C1-C2, [end_of_file-end_of_file])).
t((with_file('c5.txt', 'x', F), open(F, read, S), (at_end_of_stream(S) -> A = at ; A = not), get_char(S, _),
   (at_end_of_stream(S) -> B = at ; B = not), close(S)), all(A-B, [not-at])).
t((with_file('c6.txt', 'x', F), open(F, read, S), catch(get_char(S, 1), error(E, _), true), close(S)),
  like(E, [type_error(in_character, 1)]), in_character_check).
t((with_file('c7.txt', 'x', F), open(F, read, S), catch(get_code(S, a), error(E, _), true), close(S)),
  like(E, [type_error(integer, a)]), in_character_check).
t((with_file('c8.txt', 'x', F), open(F, read, S), catch(get_code(S, -2), error(E, _), true), close(S)),
  like(E, [representation_error(in_character_code)]), in_character_check).
t((with_file('c9.txt', 'x', F), open(F, read, S), catch(put_char(S, a), error(E, _), true), close(S)),
  like(E, [permission_error(output, stream, _)])).
t((tmp_file_name('c10.txt', F), open(F, write, S), catch(get_char(S, _), error(E, _), true), close(S)),
  like(E, [permission_error(input, stream, _)])).
t((tmp_file_name('c11.txt', F), open(F, write, S), put_char(S, h), put_code(S, 0'i), close(S),
   open(F, read, R), get_char(R, A), get_char(R, B), close(R)), all(A-B, [h-i])).
t((tmp_file_name('c12.txt', F), open(F, write, S), catch(put_char(S, 1), error(E, _), true), close(S)),
  like(E, [type_error(character, 1)]), put_char_check).
t((tmp_file_name('c13.txt', F), open(F, write, S), catch(put_char(S, _), error(E, _), true), close(S)),
  like(E, [instantiation_error])).
t((tmp_file_name('c14.txt', F), open(F, write, S), catch(put_code(S, -1), error(E, _), true), close(S)),
  like(E, [representation_error(character_code)]), character_code_error).
t((tmp_file_name('b1.bin', F), open(F, write, S, [type(binary)]), put_byte(S, 7), put_byte(S, 255), close(S),
   open(F, read, R, [type(binary)]), get_byte(R, A), peek_byte(R, B), get_byte(R, _), get_byte(R, C), close(R)),
  all([A, B, C], [[7, 255, -1]])).
t((tmp_file_name('b2.bin', F), open(F, write, S, [type(binary)]), catch(put_byte(S, 256), error(E, _), true),
   close(S)), like(E, [type_error(byte, 256)])).
t((tmp_file_name('b3.bin', F), open(F, write, S, [type(binary)]), catch(put_char(S, a), error(E, _), true),
   close(S)), like(E, [permission_error(output, binary_stream, _)]), binary_text_mix).
t((with_file('b4.txt', 'x', F), open(F, read, S), catch(get_byte(S, _), error(E, _), true), close(S)),
  like(E, [permission_error(input, text_stream, _)])).
t((tmp_file_name('a1.txt', F), open(F, write, _, [alias(my_out)]), write(my_out, hi), write(my_out, '.'),
   close(my_out), open(F, read, R), read(R, T), close(R)), all(T, [hi])).
t((tmp_file_name('a2.txt', F), open(F, write, _, [alias(my_out2)]), format(my_out2, "~w-~a.~n", [f(x), y]),
   close(my_out2), open(F, read, R), read(R, T), close(R)), all(T, [f(x)-y])).
t((tmp_file_name('a3.txt', F), open(F, write, S), set_output(S), write('redirected.'), nl,
   current_output(C), set_output(user_output), close(S), open(F, read, R), read(R, T), close(R), C == S),
  all(T, [redirected])).
t((tmp_file_name('a4.txt', F), open(F, write, S), close(S), catch(write(S, x), error(E, _), true)),
  like(E, [existence_error(stream, S)])).
t((with_file('a5.txt', 'q.', F), open(F, read, S), set_input(S), read(T), current_input(C), set_input(user_input),
   close(S), C == S), all(T, [q])).
t((tmp_file_name('a6.txt', F), open(F, write, S), close(S, [force(true)])), true).
t((tmp_file_name('a7.txt', F), open(F, write, S), stream_property(S, mode(M)), stream_property(S, output), close(S)),
  all(M, [write])).
t((tmp_file_name('a8.txt', F), open(F, write, S), stream_property(S, file_name(N)), close(S), N == F), true).
t((tmp_file_name('a9.txt', F), open(F, write, S), write(S, x), close(S), open(F, append, S2), write(S2, 'y.'),
   close(S2), open(F, read, R), read(R, T), close(R)), all(T, [xy])).
t(open(_, read, _), error(instantiation_error)).
t(open(f, _, _), error(instantiation_error)).
t(open(f, read, s), error(uninstantiation_error(s)), open_checks).
t(open(f, badmode, _), error(domain_error(io_mode, badmode))).
t(open(f, 1, _), error(type_error(atom, 1))).
t(open(f(x), read, _), error(domain_error(source_sink, f(x))), open_checks).
t(open('/nonexistent/dir/file', read, _), error(existence_error(source_sink, '/nonexistent/dir/file'))).
t(open('/nonexistent/dir/file', write, _), error(existence_error(source_sink, '/nonexistent/dir/file'))).
t((tmp_file_name('o1.txt', F), open(F, write, _, [bad_option(1)])), error(domain_error(stream_option, bad_option(1))), open_checks).
t((tmp_file_name('o2.txt', F), open(F, write, _, [type(foo)])), error(domain_error(stream_option, type(foo)))).
t((tmp_file_name('o3.txt', F), open(F, write, _, foo)), error(type_error(list, foo))).
t((tmp_file_name('o4.txt', F), open(F, write, _, [_])), error(instantiation_error)).
t((tmp_file_name('o5.txt', F), open(F, write, _, [alias(user_output)])),
  error(permission_error(open, source_sink, alias(user_output)))).
t(close(_), error(instantiation_error)).
t(close(foo), error(existence_error(stream, foo))).
t(close(f(x)), error(domain_error(stream_or_alias, f(x)))).
t(close(user_output, [bad]), error(domain_error(close_option, bad)), option_errors).
t(close(user_input), true).
t(flush_output(user_output), true).
t(flush_output(user_input), error(permission_error(output, stream, user_input))).
t(nl(user_input), error(permission_error(output, stream, user_input))).
t(write(user_error, ''), true).
t(write(nosuchalias, x), error(existence_error(stream, nosuchalias))).
t(at_end_of_stream(foo), error(existence_error(stream, foo))).
t(put_char(_), error(instantiation_error)).
t(put_char(ab), error(type_error(character, ab))).
t(read_term(user_input, _, foo), error(type_error(list, foo))).
t(read_term(user_input, _, [foo(x)]), error(domain_error(read_option, foo(x))), option_errors).
t(read_term(user_output, _, []), error(permission_error(input, stream, user_output))).
t(write_term(x, [quoted(maybe)]), error(domain_error(write_option, quoted(maybe))), option_errors).
t(write_term(x, [foo]), error(domain_error(write_option, foo)), option_errors).
t(write_term(x, foo), error(type_error(list, foo))).
t(write_term(x, [_]), error(instantiation_error)).
t(stream_property(foo, _), error(domain_error(stream, foo)), current_stream_arg).
t((stream_property(S, alias(user_error)), stream_property(S, output)), true).
