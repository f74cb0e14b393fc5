% Tables follow the clauses: an asserted or retracted edge is seen next time.
:- table conn/2.
:- dynamic road/2.
road(a, b). road(b, c).
conn(X, Y) :- road(X, Y).
conn(X, Y) :- conn(X, Z), road(Z, Y).
show :- findall(Y, conn(a, Y), L), msort(L, S), writeq(S), nl.
main :- show, assertz(road(c, d)), show, retract(road(a, b)), show, abolish_all_tables, show.
