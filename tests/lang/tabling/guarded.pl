% Negation of facts inside a Datalog rule (the planner's guards, such as
% not(tool_breakdown(T))): evaluated bottom up, as a filter.
:- table reach/1, usable/2.
:- dynamic broken/1.
tool(t1). tool(t2). tool(t3).
broken(t2).
link(s, a, t1). link(a, b, t2). link(a, c, t3). link(c, d, t1). link(b, e, t1).
start(s).
usable(X, Y) :- link(X, Y, T), tool(T), \+ broken(T).
reach(X) :- start(X).
reach(Y) :- reach(X), usable(X, Y).
main :- findall(X, reach(X), L), msort(L, S), writeq(S), nl,
        findall(X-Y, usable(X, Y), U), msort(U, V), writeq(V), nl,
        ( reach(b) -> writeq(yes) ; writeq(no) ), nl.
