%   The clause database (ISO 8.8, 8.9).

:- dynamic(fact/1).
:- dynamic(counter/1).
fact(1).
fact(2).
static_fact(a).
static_fact(b).
static_victim(1).
my_rule(X) :- fact(X), X > 1.

t(clause(my_rule(X), B), all(B, [(fact(X), X > 1)])).
t(clause(fact(X), true), all(X, [1, 2])).
t(clause(static_fact(X), B), all(X-B, [a-true, b-true])).
t(clause(_, true), error(instantiation_error)).
t(clause(4, _), error(type_error(callable, 4))).
t(clause(fact(_), 4), error(type_error(callable, 4)), clause_body_type).
t(clause(atom(_), _), error(permission_error(access, private_procedure, atom/1))).
t(clause(no_such_thing(_), _), false).
t((assertz(counter(1)), counter(X)), all(X, [1])).
t((asserta(fact(0)), findall(X, fact(X), L), retract(fact(0))), all(L, [[0, 1, 2]])).
t((assertz((newp(X) :- X > 0)), newp(1)), true).
t(assertz(_), error(instantiation_error)).
t(assertz((_ :- true)), error(instantiation_error)).
t(assertz(4), error(type_error(callable, 4))).
t(assertz((4 :- true)), error(type_error(callable, 4))).
t(asserta((foo :- 4)), error(type_error(callable, _))).
t(asserta((foo :- (true, 4))), error(type_error(callable, _))).
t(assertz((atom(_) :- true)), error(permission_error(modify, static_procedure, atom/1))).
t(assertz(static_fact(c)), error(permission_error(modify, static_procedure, static_fact/1))).
t((assertz(tmp_r(1)), assertz(tmp_r(2)), retract(tmp_r(1)), findall(X, tmp_r(X), L)), all(L, [[2]])).
t((assertz(tmp_s(1)), retract(tmp_s(X))), all(X, [1])).
t(retract(no_such_clause_x(_)), false).
t(retract((atom(_) :- true)), error(permission_error(modify, static_procedure, atom/1))).
t(retract(static_fact(a)), error(permission_error(modify, static_procedure, static_fact/1))).
t(retract(_), error(instantiation_error)).
t(retract((4 :- true)), error(type_error(callable, 4))).
t((assertz((tmp_t(X) :- X > 1)), retract((tmp_t(Y) :- B))), all(B-Y, [(Y > 1)-Y])).
t((assertz(tmp_u(1)), assertz(tmp_u(2)), retractall(tmp_u(_)), \+ tmp_u(_)), true).
t((retractall(never_defined_v(_)), predicate_property(never_defined_v(_), dynamic)), true).
t(retractall(_), error(instantiation_error)).
t(retractall(3), error(type_error(callable, 3))).
t(retractall(atom(_)), error(permission_error(modify, static_procedure, atom/1))).
t((assertz(tmp_w(1)), abolish(tmp_w/1), catch(tmp_w(_), error(E, _), true)), all(E, [existence_error(procedure, tmp_w/1)])).
t(abolish(_), error(instantiation_error)).
t(abolish(foo/_), error(instantiation_error)).
t(abolish(foo), error(type_error(predicate_indicator, foo))).
t(abolish(foo/a), error(type_error(integer, a))).
t(abolish(1/2), error(type_error(atom, 1))).
t(abolish(foo/(-1)), error(domain_error(not_less_than_zero, -1))).
t(abolish(abolish/1), error(permission_error(modify, static_procedure, abolish/1))).
t(abolish(static_victim/1), error(permission_error(modify, static_procedure, static_victim/1)), abolish_static).
t(current_predicate(my_rule/1), true).
t(current_predicate(my_rule/2), false).
t(current_predicate(atom/1), false, current_predicate_builtins).
t(current_predicate(static_fact/A), all(A, [1])).
t(current_predicate(0/dog), error(type_error(predicate_indicator, 0/dog))).
t(current_predicate(foo), error(type_error(predicate_indicator, foo))).
t(current_predicate(foo/bar), error(type_error(predicate_indicator, foo/bar))).
t((assertz(tmp_x(1)), retract(tmp_x(1)), current_predicate(tmp_x/1)), true).
t(predicate_property(fact(_), dynamic), true).
t(predicate_property(static_fact(_), static), true).
t(predicate_property(atom(_), built_in), true).
t(predicate_property(static_fact(_), number_of_clauses(N)), all(N, [2])).
t(dynamic(atom/1), error(permission_error(modify, static_procedure, atom/1))).
t(dynamic(foo), error(type_error(predicate_indicator, foo))).
t((dynamic(tmp_y/1), tmp_y(_)), false).
% The logical update view: a running call does not see clauses added or removed under it.
t((assertz(tmp_z(1)), assertz(tmp_z(2)), findall(X, (tmp_z(X), assertz(tmp_z(9))), L)), all(L, [[1, 2]])).
