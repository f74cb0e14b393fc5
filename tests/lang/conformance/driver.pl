/*  The conformance driver: the same program runs under recall and under
    swipl. A family file (beside this one) states cases as

        t(Goal, Expected)            both systems must meet Expected
        t(Goal, Expected, Key)       recall must; SWI-Prolog deliberately
                                     differs, as docs/conformance.md says
                                     under Key (skipped under swipl)

    where Expected is one of
        true | false                 Goal succeeds / fails
        error(Formal)                Goal raises error(F, _) with F an
                                     instance of Formal
        all(Template, Solutions)     findall(Template, Goal, L), L a variant
                                     of Solutions
        like(Template, Patterns)     findall(Template, Goal, L), each element
                                     of L an instance of its pattern
        out(Atom)                    Goal succeeds, writing exactly Atom
    Each failing case prints one line starting with FAIL; the last line
    says how many passed and failed.                                    */

:- dynamic(tmp_dir/1).

run :- run(recall).
run(System) :-
    findall(c(G, E, K), case(G, E, K), Cases),
    run_cases(Cases, System, 0, P, 0, F),
    format("~d passed, ~d failed~n", [P, F]).

case(G, E, none) :- catch(t(G, E), error(existence_error(_, _), _), fail).
case(G, E, K) :- catch(t(G, E, K), error(existence_error(_, _), _), fail).

run_cases([], _, P, P, F, F).
run_cases([c(G, E, K)|Cs], System, P0, P, F0, F) :-
    (   K \== none, System == swi
    ->  P1 = P0, F1 = F0
    ;   copy_term(G-E, G1-E1),
        outcome(G1, E1, Got),
        (   meets(E1, Got)
        ->  P1 is P0 + 1, F1 = F0
        ;   F1 is F0 + 1, P1 = P0,
            format("FAIL ~q expected ~q got ~q~n", [G, E, Got])
        )
    ),
    run_cases(Cs, System, P1, P, F1, F).

outcome(G, like(T, _), Got) :- !,
    catch((findall(T, G, L), Got = all(L)), Ex, Got = caught(Ex)).
outcome(G, all(T, _), Got) :- !,
    catch((findall(T, G, L), Got = all(L)), Ex, Got = caught(Ex)).
outcome(G, out(_), Got) :- !,
    catch(( with_output_to(atom(A), G) -> Got = out(A) ; Got = false ), Ex, Got = caught(Ex)).
outcome(G, _, Got) :-
    catch(( call(G) -> Got = true ; Got = false ), Ex, Got = caught(Ex)).

meets(true, true).
meets(false, false).
meets(error(F), caught(error(F1, _))) :- subsumes_term(F, F1).
meets(all(_, L), all(L1)) :- L1 =@= L.
meets(out(A), out(A)).
meets(like(_, Ps), all(L)) :- instances(Ps, L).

instances([], []).
instances([P|Ps], [X|Xs]) :- subsumes_term(P, X), instances(Ps, Xs).

%   A file name in the directory the runner gives (tmp_dir/1).
tmp_file_name(Name, Path) :- tmp_dir(D), atomic_list_concat([D, '/', Name], Path).

%   Write Text to the file Name, then run Goal on it.
with_file(Name, Text, Path) :-
    tmp_file_name(Name, Path),
    open(Path, write, S), write(S, Text), close(S).
