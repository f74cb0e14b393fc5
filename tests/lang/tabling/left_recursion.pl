% Left recursion over a cyclic graph, every binding pattern.
:- table path/2.
edge(a, b). edge(b, c). edge(c, a). edge(c, d). edge(d, e). edge(f, f).
path(X, Y) :- path(X, Z), edge(Z, Y).
path(X, Y) :- edge(X, Y).
show(G, T) :- findall(T, G, L), msort(L, S), length(S, N), writeq(N-S), nl.
main :- show(path(a, Y), Y), show(path(X, e), X), show(path(X, Y), X-Y),
        ( path(a, e) -> writeln(yes) ; writeln(no) ),
        ( path(e, a) -> writeln(yes) ; writeln(no) ),
        show(path(f, Y), Y), show(path(X, X), X).
