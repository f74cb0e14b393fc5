% Same generation: the classic Datalog benchmark.
:- table sg/2.
par(c1, p1). par(c2, p1). par(c3, p2). par(c4, p2). par(p1, g1). par(p2, g1). par(g1, g0). par(x, g0).
person(X) :- par(X, _).
person(X) :- par(_, X).
sg(X, X) :- person(X).
sg(X, Y) :- par(X, XP), sg(XP, YP), par(Y, YP).
main :- findall(X-Y, (sg(X, Y), X @< Y), L), msort(L, S), writeq(S), nl,
        findall(Y, sg(c1, Y), L1), msort(L1, S1), writeq(S1), nl.
