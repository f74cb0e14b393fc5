"""The resolution machine: SLD resolution with a trail, choicepoints and cut.

It knows the control constructs only. The builtins, frames and library are
installed by the engine (engine.py), which sits above this module and above
the builtins: they are written against `Machine` and never import the engine.

The machine is iterative. The continuation is a linked list of
`(goal, cut_barrier, next)` tuples, and choicepoints live on a Python list,
so recursion depth in Prolog is bounded by memory, never by Python's
recursion limit. A cut barrier is the height of the choicepoint stack when
the clause that contains the cut was called; `!` truncates the stack to it.

Special continuation goals are Python tuples (never Prolog terms):
  ("$cut", height)             cut back to height (if-then-else, once/1)
  ("$collect", cp)             findall/3: record a solution and fail
  ("$catch_exit", cp)          leave the scope of a catch/3
  ("$pop", cp)                 drop a barrier choicepoint on success
  ("$call_gen", gen)           resume a nondeterministic builtin (internal)
"""
from __future__ import annotations

import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any, Self

from . import codegen, codegen_loop, memory
from .compile import DEEP, Clause, CStruct, Local, build, compile_clause
from .database import UNBUILT, Pred
from .dispatch import (
    BODY_CONTROL,
    C_CALL,
    C_CATCH,
    C_CONJ,
    C_CUT,
    C_FAIL,
    C_FINDALL,
    C_FINDALL4,
    C_FORALL,
    C_IGNORE,
    C_ITE,
    C_NOT,
    C_ONCE,
    C_OR,
    C_SOFT,
    C_THROW,
    C_TRUE,
    CONTROL,
    K_CONTROL,
    K_DET,
    K_FLUENT,
    K_NONDET,
    K_USER,
    LAST,
    non_callable_part,
)
from .errors import Halt, InferenceLimitExceeded, Interrupted, PrologError, PrologSyntaxError, RecallError
from .iso_errors import (
    PrologThrow,
    existence_error,
    indicator,
    instantiation_error,
    memory_error_term,
    permission_error,
    representation_error,
    type_error,
)
from .memory import (
    POLL_INFERENCES,
    enter_query,
    leave_query,
    lend_collector,
    poll_query_memory,
    take_back_collector,
)
from .operators import STANDARD, OpTable
from .terms import NIL, SAFE_STEPS, Atom, CyclicTermError, Goal, Struct, Var, copy_term, deref, resolve

# a call with this many candidates by its first argument is narrowed by
# another bound argument (Pred.by_argument)
JIT_INDEX_MIN = 8
UNDO_BY_SLICE = 6      # undo_to: more entries than this are cut off the trail in one slice

# Choicepoint kinds.
CP_CLAUSES = 0   # (kind, trail_len, goal_args, clauses, index, n, next, cut_parent, pred)
CP_GEN = 1       # (kind, trail_len, generator, next)
CP_ALT = 2       # (kind, trail_len, alternative_continuation)
CP_CATCH = 3     # (kind, trail_len, catcher, recovery, next, cutb, state)
CP_FINDALL = 4   # (kind, trail_len, results, result_var, next, mode)
CP_DEAD = 5      # a disabled choicepoint (soft cut, if-then without else)

EXHAUSTED = object()   # what _backtrack returns when no choicepoint is left
DEFAULT_LIMIT = 0   # 0: no inference limit (the CLI sets one)
CODEGEN_FACTS = 256  # facts of a predicate compiled to Python, at most


# What the last-resort guard lets through: the engine's own signals, the
# resource errors the machine maps itself, and a closed output pipe (the CLI
# ends quietly with exit 141, as other Unix tools do: it is not an error of
# the builtin that wrote).
PASS_THROUGH = (RecallError, Halt, MemoryError, RecursionError, BrokenPipeError)


def python_error(exc: Exception, key: tuple[str, int] | None) -> PrologThrow:
    """The last-resort guard: a Python exception that escaped a builtin, as a
    catchable error(Formal, context(Name/Arity, Message)). A builtin should
    raise its ISO error itself; this keeps a missed case from being a crash."""
    if isinstance(exc, PrologSyntaxError):
        formal: Any = Struct("syntax_error", (Atom(exc.message),))
    elif isinstance(exc, ZeroDivisionError):
        formal = Struct("evaluation_error", (Atom("zero_divisor"),))
    elif isinstance(exc, OverflowError):
        formal = Struct("evaluation_error", (Atom("float_overflow"),)) if "float" in str(exc) or \
            "math range" in str(exc) else Struct("representation_error", (Atom("max_integer"),))
    else:
        formal = Struct("system_error", (Atom(f"{type(exc).__name__}: {exc}"),))
    where = indicator(*key) if key is not None else Var()
    return PrologThrow(Struct("error", (formal, Struct("context", (where, Var())))))


class Machine:
    """A Prolog machine with its database, flags and output stream: the
    control constructs only, until the engine installs its builtins."""

    def __init__(self) -> None:
        self.table: dict[tuple[str, int], tuple[int, Any]] = {}
        self.preds: dict[tuple[str, int], Pred] = {}
        self.trail: list[Any] = []
        self.ops: OpTable = STANDARD.copy()
        self.flags: dict[str, Any] = {"double_quotes": "string", "unknown": "error"}
        self.globals: dict[str, Any] = {}
        self.out = sys.stdout
        self.inference_limit = DEFAULT_LIMIT
        self.inferences = 0
        self.redos = 0              # solutions taken from nondeterministic builtins
        self.redo_mark = 0          # self.redos when the current query started
        self.deterministic = True   # set at each answer: no alternatives are left
        self.state: Any = None          # fluent overlay, see declare_fluent
        self.frames: Any = None         # lang.frames.FrameStore, attached by frames.install
        self.loaded_files: dict[str, list[tuple[str, int]]] = {}
        self.initialization_goals: list[tuple[Any, str, int]] = []
        self.library_keys: set[tuple[str, int]] = set()
        self.warnings: list[str] = []
        self.warn: Callable[[str], None] = lambda msg: print(msg, file=sys.stderr)
        for key, code in CONTROL.items():
            self.set_entry(key, K_CONTROL, code)

    # -- registration ---------------------------------------------------------
    def det(self, name: str, arity: int) -> Callable:
        def register(fn: Callable) -> Callable:
            self.set_entry((name, arity), K_DET, fn)
            return fn
        return register

    def nondet(self, name: str, arity: int) -> Callable:
        def register(fn: Callable) -> Callable:
            self.set_entry((name, arity), K_NONDET, fn)
            return fn
        return register

    def set_entry(self, key: tuple[str, int], kind: int, obj: Any) -> None:
        """Bind `key` in the dispatch table. Entries are mutable cells that
        compiled clauses hold on to, so rebinding (a fluent declared after the
        rules that call it were consulted) reaches them too."""
        cell = self.table.get(key)
        if type(cell) is list:
            if cell[0] == K_USER and type(cell[1]) is Pred:
                cell[1].loop = UNBUILT      # its loop calls itself through this cell: made again
            cell[0] = kind
            cell[1] = obj
        else:
            self.table[key] = [kind, obj]

    def alias(self, key: tuple[str, int], target: tuple[str, int]) -> None:
        self.set_entry(key, *self.table[target])

    def declare_fluent(self, name: str, arity: int) -> None:
        """Calls to name/arity are answered from `self.state` (a lookup object
        with `.match(goal) -> iterable of ground facts`), not the database."""
        self.set_entry((name, arity), K_FLUENT, None)

    def pred(self, key: tuple[str, int], create: bool = True) -> Pred | None:
        p = self.preds.get(key)
        if p is None and create:
            kind = self.table.get(key)
            if kind is not None and kind[0] != K_USER:
                raise permission_error("modify", "static_procedure", indicator(*key))
            p = self.preds[key] = Pred(*key)
            self.set_entry(key, K_USER, p)
        return p

    def is_user_predicate(self, goal: Any) -> bool:
        """Whether `goal` calls a fluent or a predicate the consulted files
        define -- not a builtin, nor a library predicate (maplist/2 and its
        kind call any goal): what data may ask of a state."""
        goal = deref(goal)
        if type(goal) is Atom:
            key = (goal.name, 0)
        elif type(goal) is Struct:
            key = (goal.name, len(goal.args))
        else:
            return False
        entry = self.table.get(key)
        return entry is not None and (entry[0] == K_FLUENT or entry[0] == K_USER and key not in self.library_keys)

    def entry_for(self, key: tuple[str, int]) -> tuple[int, Any]:
        """The table entry a call to `key` dispatches on; an undefined user
        predicate gets its (empty) Pred now so compiled calls can hold it."""
        entry = self.table.get(key)
        if entry is None:
            self.pred(key)
            entry = self.table[key]
        return entry

    def add_clause(self, term: Any, at_end: bool = True, source: str | None = None,
                   line: int | None = None, generate: bool = False) -> tuple[tuple[str, int], Clause]:
        """Add a clause; `generate` compiles it to Python (consulted code, not
        asserted facts, where compiling would cost more than it saves)."""
        try:
            key, clause = compile_clause(term, source, line)
        except CyclicTermError:
            raise representation_error("cyclic_term") from None
        except TypeError:
            raise instantiation_error() from None
        except ValueError:
            raise type_error("callable", term) from None
        self.add_compiled(key, clause, at_end, generate)
        return key, clause

    def add_compiled(self, key: tuple[str, int], clause: Clause, at_end: bool = True,
                     generate: bool = False) -> None:
        """Add a clause compiled already (lang.clause_cache keeps a text's)."""
        source = clause.source
        p = self.pred(key)
        # A rule, or a fact of a small table, runs as generated Python; the
        # facts of a big table use the generic head match (generating code
        # for each of 10^6 facts would cost more than it saves).
        if generate and (clause.body or len(p.clauses) < CODEGEN_FACTS):
            clause.fn = codegen.deferred(clause, self)
        if source is not None and p.source is None:
            p.source = source
        p.add(clause, at_end)

    def add_facts(self, key: tuple[str, int], facts: list[Clause]) -> None:
        """Add ground facts, compiled already, at the end of `key`'s clauses,
        as add_compiled(generate=True) one by one would: a fact file's runs."""
        p = self.pred(key)
        first = 0
        while first < len(facts) and len(p.clauses) < CODEGEN_FACTS:
            self.add_compiled(key, facts[first], True, generate=True)
            first += 1
        if first < len(facts):
            if p.source is None:
                p.source = facts[first].source
            p.extend(facts[first:] if first else facts)

    # -- unification ----------------------------------------------------------
    def bind(self, v: Var, value: Any) -> None:
        v.ref = value
        self.trail.append(v)

    def unify(self, a: Any, b: Any) -> bool:
        trail = self.trail
        stack: list[Any] | None = None
        steps = 0
        while True:
            while type(a) is Var:
                r = a.ref
                if r is None:
                    break
                a = r
            while type(b) is Var:
                r = b.ref
                if r is None:
                    break
                b = r
            if a is not b:
                ta = type(a)
                tb = type(b)
                if ta is Var:
                    a.ref = b
                    trail.append(a)
                elif tb is Var:
                    b.ref = a
                    trail.append(b)
                elif ta is Struct:
                    if tb is not Struct or a.name != b.name:
                        return False
                    aa = a.args
                    ba = b.args
                    n = len(aa)
                    if n != len(ba):
                        return False
                    if stack is None:
                        stack = []
                    else:
                        steps += 1
                        if steps > SAFE_STEPS:
                            # Long enough to be a cycle: go on remembering pairs.
                            stack.append((a, b))
                            return _unify_rational(stack, trail)
                    for i in range(n - 1, 0, -1):
                        stack.append((aa[i], ba[i]))
                    a = aa[0]
                    b = ba[0]
                    continue
                elif ta is not tb or ta is Atom or a != b:
                    return False
            if not stack:
                return True
            a, b = stack.pop()

    def undo_to(self, mark: int) -> None:
        trail = self.trail
        if len(trail) - mark > UNDO_BY_SLICE:
            # a long trail (a deterministic run leaves one entry per binding:
            # 10^6 for naive reverse 2000 times) is cut off in one slice and
            # undone from its end (900,000 entries: 0.06 s, a pop each 0.33 s)
            undone = trail[mark:]
            del trail[mark:]
            for v in reversed(undone):
                if type(v) is Var:
                    v.ref = None
                else:
                    v()
            return
        while len(trail) > mark:
            v = trail.pop()
            if type(v) is Var:
                v.ref = None
            else:
                v()   # an undo action (catch/3 scope re-entry, b_setval)

    # -- running queries ------------------------------------------------------
    def solve(self, goal: Any, varnames: dict[str, Var] | None = None) -> Iterator[dict[str, Any]]:
        """Solutions of `goal` as {name: resolved term}; bindings are undone when
        the iterator is exhausted or closed."""
        names = varnames or {}
        for _ in self.run(goal):
            yield {name: resolve(v) for name, v in names.items()}

    def solve_text(self, text: str) -> Iterator[dict[str, Any]]:
        from .reader import read_term
        goal, names = read_term(text, ops=self.ops, flags=self.flags)
        visible = {k: v for k, v in names.items() if not k.startswith("_")}
        return self.solve(goal, visible)

    def once(self, goal: Any) -> bool:
        for _ in self.run(goal):
            return True
        return False

    def once_text(self, text: str) -> dict[str, Any] | None:
        for sol in self.solve_text(text):
            return sol
        return None

    # -- the seam the planners use ----------------------------------------------
    @contextmanager
    def overlay(self, state: Any) -> Iterator[Self]:
        """Answer fluent calls from `state` (see declare_fluent) inside the
        block, and restore the previous state after it."""
        old = self.state
        self.state = state
        try:
            yield self
        finally:
            self.state = old

    def prove(self, goal: Any) -> bool:
        """Prove `goal` once and keep the bindings of that proof on the trail
        (the caller undoes them with undo_to(mark)); False if it has none.
        Explanation-based generalization needs the first proof's bindings."""
        enter_query()
        try:
            for _ in self._machine(goal):
                return True
        except KeyboardInterrupt as exc:
            raise (exc if isinstance(exc, Interrupted) else Interrupted()) from None
        finally:
            leave_query()
        return False

    def run(self, goal: Any) -> Iterator[None]:
        """The machine. Yields once per solution with the bindings in place."""
        mark = len(self.trail)
        self.redo_mark = self.redos
        lent = False
        enter_query()
        try:
            for _ in self._machine(goal):
                if memory.query_paused:        # by this query's poll? (lang.memory)
                    lent = lend_collector()
                yield
                if lent:
                    take_back_collector()
                    lent = False
        except KeyboardInterrupt as exc:
            raise (exc if isinstance(exc, Interrupted) else Interrupted()) from None
        except RecursionError:
            raise PrologError(Struct("error", (Struct("resource_error", (Atom("python_stack"),)),
                                                Var()))) from None
        except MemoryError:
            raise PrologError(memory_error_term()) from None
        finally:
            self.undo_to(mark)
            if lent:
                take_back_collector()
            leave_query()

    def _machine(self, goal: Any) -> Iterator[None]:
        trail = self.trail
        cps: list[tuple] = []
        table = self.table
        unify = self.unify
        limit = self.inference_limit
        # The limit is per query; the count is cumulative and kept in a local,
        # written back to self.inferences around builtins, yields and errors.
        inferences = self.inferences
        # `stop` is the next inference count to look up from the hot loop at:
        # the limit, or sooner the next memory poll.
        limit_stop = inferences + limit if limit else 1 << 62
        stop = min(limit_stop, inferences + POLL_INFERENCES)
        cont: Any = (goal, 0, None)
        base = len(trail)

        try:
            while True:
                try:
                    while True:
                        if cont is None:
                            self.inferences = inferences
                            # Whether this answer is the last (SWI prints `X = 1.` then).
                            self.deterministic = all(cp[0] in (CP_CATCH, CP_DEAD) for cp in cps)
                            yield None
                            inferences = self.inferences
                            cont = self._backtrack(cps)
                            if cont is EXHAUSTED:
                                return
                            continue
                        goal, cutb, nxt = cont
                        tg = type(goal)
                        if tg is Goal:
                            # A body goal of generated code: its table entry was resolved
                            # when the clause was compiled.
                            args = goal.args
                            entry = goal.entry
                        else:
                            if tg is tuple:
                                cont = self._special(goal, cutb, nxt, cps)
                                if cont is False:
                                    cont = self._backtrack(cps)
                                    if cont is EXHAUSTED:
                                        return
                                continue
                            while tg is Var:
                                goal = goal.ref
                                if goal is None:
                                    raise instantiation_error()
                                tg = type(goal)
                            if tg is Struct:
                                args = goal.args
                                key = (goal.name, len(args))
                            elif tg is Atom:
                                args = ()
                                key = (goal.name, 0)
                            else:
                                raise type_error("callable", goal)
                            entry = table.get(key)
                        inferences += 1
                        if inferences > stop:
                            self.inferences = inferences
                            if inferences > limit_stop:
                                raise InferenceLimitExceeded(limit)
                            stop = min(limit_stop, inferences + POLL_INFERENCES)
                            poll_query_memory()
                        if entry is None:
                            entry = self._unknown((goal.name, len(args)), goal)
                            if entry is None:
                                cont = self._backtrack(cps)
                                if cont is EXHAUSTED:
                                    return
                                continue
                        kind, obj = entry
                        if kind == K_USER:
                            loop = obj.loop
                            if loop is not None:
                                # -- deterministic self-recursion run as a loop (lang.codegen_loop)
                                if loop is UNBUILT:
                                    loop = obj.loop = codegen_loop.loop_function(obj, self)
                                if loop is not None:
                                    tl = len(trail)
                                    found, extra = loop(args, trail, unify, nxt, len(cps), stop - inferences)
                                    if found is not None:
                                        inferences += extra
                                        if found is False:
                                            while len(trail) > tl:
                                                trail.pop().ref = None
                                            cont = self._backtrack(cps)
                                            if cont is EXHAUSTED:
                                                return
                                        else:
                                            cont = found
                                        continue
                            # -- user predicate: try candidate clauses in order
                            index = obj.index
                            if index:
                                first = args[0]
                                while type(first) is Var:
                                    r = first.ref
                                    if r is None:
                                        break
                                    first = r
                                tf = type(first)
                                if tf is Atom:
                                    clauses = index.get(first, obj.var_clauses)
                                elif tf is Struct:
                                    clauses = index.get(first.name, obj.var_clauses)
                                elif tf is Var:
                                    clauses = obj.clauses
                                else:
                                    clauses = obj.candidates(first)
                            else:
                                clauses = obj.clauses
                            n = len(clauses)
                            if n >= JIT_INDEX_MIN:
                                clauses = obj.by_argument(args, clauses)
                                n = len(clauses)
                            if n == 1:
                                # One candidate (the usual case once indexed): no loop,
                                # no choicepoint.
                                fn = clauses[0].fn
                                if fn is not None and not clauses[0].erased:
                                    tl = len(trail)
                                    cont = fn(args, trail, unify, nxt, len(cps))
                                    if cont is False:
                                        while len(trail) > tl:
                                            trail.pop().ref = None
                                        cont = self._backtrack(cps)
                                        if cont is EXHAUSTED:
                                            return
                                    continue
                            tl = len(trail)
                            found, i = _try_clauses(clauses, 0, n, args, nxt, len(cps), tl, trail, unify)
                            if found is False:
                                if not n and not obj.defined and not obj.dynamic:
                                    self._unknown_user(obj)
                                cont = self._backtrack(cps)
                                if cont is EXHAUSTED:
                                    return
                                continue
                            if i < n:
                                cps.append((CP_CLAUSES, tl, args, clauses, i, n, nxt, obj))
                            cont = found
                            continue
                        if kind == K_DET:
                            self.inferences = inferences
                            try:
                                ok = obj(self, args)
                            except PrologThrow as exc:
                                _add_context(exc.term, (goal.name, len(args)))
                                raise
                            except PASS_THROUGH:
                                raise
                            except Exception as exc:
                                raise python_error(exc, (goal.name, len(args))) from None
                            inferences = self.inferences
                            if ok:
                                cont = nxt
                            else:
                                cont = self._backtrack(cps)
                                if cont is EXHAUSTED:
                                    return
                            continue
                        if kind == K_CONTROL:
                            # The commonest constructs inline; the rest in _control.
                            if obj == C_CONJ:
                                cont = (args[0], cutb, (args[1], cutb, nxt))
                                continue
                            if obj == C_TRUE:
                                cont = nxt
                                continue
                            if obj == C_CUT:
                                del cps[cutb:]
                                cont = nxt
                                continue
                            cont = self._control(obj, goal, args, cutb, nxt, cps)
                            if cont is False:
                                cont = self._backtrack(cps)
                                if cont is EXHAUSTED:
                                    return
                            continue
                        if kind == K_NONDET:
                            self.inferences = inferences
                            try:
                                gen = obj(self, args)
                                cont = self._resume_gen(gen, len(trail), nxt, cps)
                            except PrologThrow as exc:
                                _add_context(exc.term, (goal.name, len(args)))
                                raise
                            except PASS_THROUGH:
                                raise
                            except Exception as exc:
                                raise python_error(exc, (goal.name, len(args))) from None
                            if cont is False:
                                cont = self._backtrack(cps)
                                if cont is EXHAUSTED:
                                    return
                            continue
                        if kind == K_FLUENT:
                            gen = self._fluent_gen(Struct(goal.name, args) if tg is Goal else goal)
                            cont = self._resume_gen(gen, len(trail), nxt, cps)
                            if cont is False:
                                cont = self._backtrack(cps)
                                if cont is EXHAUSTED:
                                    return
                            continue
                        raise RuntimeError(f"bad table entry for {key}")
                except PrologThrow as exc:
                    self.inferences = max(self.inferences, inferences)
                    cont = self._handle_throw(exc.term, cps, base)
                except PrologError as exc:
                    # A nested run (or a Python-level caller) raised a Prolog error: catchable here.
                    cont = self._handle_throw(exc.term, cps, base)
                except MemoryError:
                    # Over the budget, or Python itself out of memory: catchable
                    # resource_error(memory). What the goal built is dropped with
                    # its continuation, so the handler has room to run.
                    self.inferences = max(self.inferences, inferences)
                    cont = goal = args = nxt = None
                    cont = self._handle_throw(memory_error_term(), cps, base)
        finally:
            self.inferences = max(self.inferences, inferences)

    # -- the pieces of the machine that are not on the hottest path ----------
    def _backtrack(self, cps: list) -> Any:
        trail = self.trail
        while cps:
            cp = cps[-1]
            kind = cp[0]
            self.undo_to(cp[1])
            if kind == CP_CLAUSES:
                _, tl, args, clauses, i, n, nxt, pred = cp
                c, i = _try_clauses(clauses, i, n, args, nxt, len(cps) - 1, tl, trail, self.unify)
                if c is not False:
                    if i < n:
                        cps[-1] = (CP_CLAUSES, tl, args, clauses, i, n, nxt, pred)
                    else:
                        cps.pop()
                    return c
                cps.pop()
                continue
            if kind == CP_GEN:
                cps.pop()
                cont = self._resume_gen(cp[2], cp[1], cp[3], cps)
                if cont is not False:
                    return cont
                continue
            if kind == CP_ALT:
                cps.pop()
                return cp[2]
            if kind == CP_FINDALL:
                cps.pop()
                _, tl, results, target, nxt, mode = cp
                if mode == "findall":
                    from .terms import mklist
                    tail = NIL
                    if type(target) is tuple:
                        target, tail = target
                    if self.unify(target, mklist(results, tail)):
                        return nxt
                    continue
                if mode == "not":
                    # \+ G: G failed, so \+ succeeds.
                    return nxt
                continue
            cps.pop()   # CP_CATCH, CP_DEAD: nothing to retry
        return EXHAUSTED

    def _resume_gen(self, gen: Iterator, tl: int, nxt: Any, cps: list) -> Any:
        # A solution of a nondeterministic builtin counts like an inference
        # for the memory poll and the limit: `between(1, inf, X), fail` stops.
        self.redos += 1
        if not self.redos & (POLL_INFERENCES - 1):
            poll_query_memory()
            if self.inference_limit and self.redos - self.redo_mark > self.inference_limit:
                raise InferenceLimitExceeded(self.inference_limit)
        try:
            r = next(gen, False)
        except StopIteration:
            return False
        except (PrologThrow, *PASS_THROUGH):
            raise
        except Exception as exc:
            key = self._generator_key(gen)
            if key is None:
                raise      # not a builtin's: the fluent overlay's, for its host to catch
            raise python_error(exc, key) from None
        if r is False:
            return False
        if r is not LAST:
            cps.append((CP_GEN, tl, gen, nxt))
        return nxt

    def _generator_key(self, gen: Any) -> tuple[str, int] | None:
        """The predicate whose generator `gen` is (only on the guard's path)."""
        code = getattr(gen, "gi_code", None)
        for key, (kind, obj) in self.table.items():
            if kind == K_NONDET and getattr(obj, "__code__", None) is code:
                return key
        return None

    def _fluent_gen(self, goal: Any) -> Iterator[bool]:
        state = self.state
        if state is None:
            return
        trail = self.trail
        tl = len(trail)
        for fact in state.match(goal):
            if self.unify(goal, fact):
                yield True
            self.undo_to(tl)

    def _unknown_user(self, pred: Pred) -> None:
        """A call to a predicate that exists only because something refers to it."""
        if not self._unknown_tolerated((pred.name, pred.arity)):
            raise existence_error("procedure", indicator(pred.name, pred.arity))

    def _unknown(self, key: tuple[str, int], goal: Any) -> tuple[int, Any] | None:
        p = self.preds.get(key)
        if p is not None:
            return (K_USER, p)
        if self._unknown_tolerated(key):
            return None
        raise existence_error("procedure", indicator(*key))

    def _unknown_tolerated(self, key: tuple[str, int]) -> bool:
        """The unknown flag: error (raise), fail, or warning (say so and fail)."""
        mode = self.flags.get("unknown")
        if mode == "warning":
            self.warn(f"Warning: Unknown procedure: {key[0]}/{key[1]}")
        return mode in ("fail", "warning")

    def _special(self, goal: tuple, cutb: int, nxt: Any, cps: list) -> Any:
        tag = goal[0]
        if tag == "$cut":
            del cps[goal[1]:]
            return nxt
        if tag == "$collect":
            cp_ref = goal[1]
            cp_ref[0].append(copy_term(cp_ref[1]))
            return False
        if tag == "$catch_exit":
            cp = goal[1]
            if cps and cps[-1] is cp:
                cps.pop()
            else:
                cp[6][0] = False
                self.trail.append(lambda s=cp[6]: s.__setitem__(0, True))
            return nxt
        if tag == "$not_exit":
            # \+ G: G succeeded, so cut G's choicepoints and the marker, then fail.
            del cps[goal[1]:]
            return False
        if tag == "$pop_to":
            del cps[goal[1]:]
            return nxt
        if tag == "$soft":
            i = goal[1]
            if i < len(cps):
                cps[i] = (CP_DEAD, cps[i][1])
            return nxt
        raise RuntimeError(f"unknown special goal {tag}")

    def _control(self, code: int, goal: Any, args: tuple, cutb: int, nxt: Any, cps: list) -> Any:
        if code == C_TRUE:
            return nxt
        if code == C_FAIL:
            return False
        if code == C_CONJ:
            return (args[0], cutb, (args[1], cutb, nxt))
        if code == C_CUT:
            del cps[cutb:]
            return nxt
        if code == C_OR:
            left = deref(args[0])
            if type(left) is Struct and left.name == "->" and len(left.args) == 2:
                height = len(cps)
                cps.append((CP_ALT, len(self.trail), (args[1], cutb, nxt)))
                return (left.args[0], height + 1, (("$cut", height), cutb, (left.args[1], cutb, nxt)))
            if type(left) is Struct and left.name == "*->" and len(left.args) == 2:
                height = len(cps)
                cps.append((CP_ALT, len(self.trail), (args[1], cutb, nxt)))
                return (left.args[0], height + 1, (("$soft", height), cutb, (left.args[1], cutb, nxt)))
            cps.append((CP_ALT, len(self.trail), (args[1], cutb, nxt)))
            return (left, cutb, nxt)
        if code == C_ITE:
            height = len(cps)
            cps.append((CP_DEAD, len(self.trail)))
            return (args[0], height + 1, (("$cut", height), cutb, (args[1], cutb, nxt)))
        if code == C_SOFT:
            return (args[0], len(cps), (args[1], cutb, nxt))
        if code == C_NOT:
            check_goal(args[0])
            height = len(cps)
            cps.append((CP_FINDALL, len(self.trail), None, None, nxt, "not"))
            return (args[0], height + 1, (("$not_exit", height), cutb, None))
        if code == C_CALL:
            g = deref(args[0])
            if len(args) > 1:
                g = add_args(g, args[1:])
            elif type(g) is Var:
                raise instantiation_error()
            elif type(g) not in (Atom, Struct):
                raise type_error("callable", g)
            elif g.name in BODY_CONTROL:
                check_body(g)
            return (g, len(cps), nxt)
        if code == C_ONCE:
            check_goal(args[0])
            height = len(cps)
            return (args[0], height, (("$cut", height), cutb, nxt))
        if code == C_IGNORE:
            check_goal(args[0])
            height = len(cps)
            cps.append((CP_ALT, len(self.trail), nxt))
            return (args[0], height + 1, (("$cut", height), cutb, nxt))
        if code == C_FINDALL or code == C_FINDALL4:
            check_goal(args[1])
            if code == C_FINDALL:
                check_partial_list(args[2])
            results: list[Any] = []
            height = len(cps)
            target = args[2] if code == C_FINDALL else (args[2], args[3])
            cps.append((CP_FINDALL, len(self.trail), results, target, nxt, "findall"))
            return (args[1], height + 1, (("$collect", (results, args[0])), cutb, None))
        if code == C_FORALL:
            # forall(C, A) :- \+ (C, \+ A).
            inner = Struct("\\+", (args[1],))
            return (Struct("\\+", (Struct(",", (args[0], inner)),)), cutb, nxt)
        if code == C_CATCH:
            height = len(cps)
            cp = (CP_CATCH, len(self.trail), args[1], args[2], nxt, cutb, [True])
            cps.append(cp)
            check_goal(args[0])     # inside the catch: its errors are caught here
            return (args[0], height + 1, (("$catch_exit", cp), cutb, nxt))
        if code == C_THROW:
            ball = deref(args[0])
            if type(ball) is Var:
                raise instantiation_error()
            raise PrologThrow(copy_term(ball))
        raise RuntimeError(f"unknown control {code}")

    def _handle_throw(self, ball: Any, cps: list, base: int) -> Any:
        ball = resolve(ball)
        while cps:
            cp = cps.pop()
            if cp[0] == CP_CATCH and cp[6][0]:
                self.undo_to(cp[1])
                mark = len(self.trail)
                if self.unify(cp[2], ball):
                    return (cp[3], cp[5], cp[4])
                self.undo_to(mark)
        self.undo_to(base)
        raise PrologError(ball)

    # -- sub-runs for builtins that need all solutions of a goal --------------
    def solutions(self, goal: Any) -> Iterator[None]:
        """Run `goal` inside a builtin; bindings stay in place at each yield
        and are undone afterwards. Nested machines share the trail."""
        mark = len(self.trail)
        yield from self._machine(goal)
        # Only on exhaustion: a generator dropped by a cut must not undo
        # bindings that the continuing computation now owns.
        self.undo_to(mark)




def _unify_rational(stack: list, trail: list) -> bool:
    """Unification of rational trees: as Engine.unify, but a pair of
    compounds met a second time is already being unified (coinduction), so
    X = f(X), Y = f(Y), X = Y ends."""
    seen: set[tuple[int, int]] = set()
    while stack:
        a, b = stack.pop()
        a = deref(a)
        b = deref(b)
        if a is b:
            continue
        ta = type(a)
        tb = type(b)
        if ta is Var:
            a.ref = b
            trail.append(a)
        elif tb is Var:
            b.ref = a
            trail.append(b)
        elif ta is Struct or ta is Goal:
            if tb is not Struct and tb is not Goal or a.name != b.name or len(a.args) != len(b.args):
                return False
            pair = (id(a), id(b))
            if pair in seen:
                continue
            seen.add(pair)
            stack.extend(zip(reversed(a.args), reversed(b.args)))
        elif ta is not tb or ta is Atom or a != b:
            return False
    return True


def _try_clauses(clauses: list, i: int, n: int, args: tuple, nxt: Any, height: int, tl: int,
                 trail: list, unify: Callable) -> tuple[Any, int]:
    """Try clauses[i:n] against a call's arguments: the continuation of the
    first whose head matches (its body goals before `nxt`, cut barrier
    `height`) and the index after it, or False with the trail back at `tl`."""
    while i < n:
        clause = clauses[i]
        i += 1
        if clause.erased:
            continue
        fn = clause.fn
        if fn is not None:
            c = fn(args, trail, unify, nxt, height)
            if c is not False:
                return c, i
        else:
            frame = [None] * clause.nvars if clause.nvars else None
            if _unify_head(clause.head, args, frame, unify, trail):
                c = nxt
                for g in reversed(clause.body):
                    c = (build(g, frame), height, c)
                return c, i
        while len(trail) > tl:
            trail.pop().ref = None
    return False, i


def _unify_head(head: Any, args: tuple, frame: list | None, unify: Callable, trail: list) -> bool:
    th = type(head)
    if th is Atom:
        return True
    for p, t in zip(head.args, args):
        while type(t) is Var:
            r = t.ref
            if r is None:
                break
            t = r
        tp = type(p)
        if tp is Local:
            v = frame[p.i]
            if v is None:
                frame[p.i] = t
            elif not unify(v, t):
                return False
        elif tp is CStruct:
            if type(t) is Var:
                t.ref = build(p, frame)
                trail.append(t)
            elif p.depth > DEEP:
                if not unify(build(p, frame), t):     # no recursion on a deep head
                    return False
            elif type(t) is not Struct or t.name != p.name or len(t.args) != len(p.args):
                return False
            elif not _unify_head(p, t.args, frame, unify, trail):
                return False
        elif p is t:
            continue
        elif type(t) is Var:
            t.ref = p
            trail.append(t)
        elif tp is Atom or type(t) is Atom:
            return False
        elif not unify(p, t):
            return False
    return True


def _add_context(ball: Any, key: tuple[str, int]) -> None:
    """error(Formal, _) from a builtin gets context(Name/Arity, _), as in SWI."""
    if type(ball) is Struct and ball.name == "error" and len(ball.args) == 2:
        ctx = deref(ball.args[1])
        if type(ctx) is Var:
            ctx.ref = Struct("context", (indicator(*key), Var()))


def check_goal(goal: Any) -> None:
    """A goal about to be called: bound, callable, its body callable."""
    g = deref(goal)
    if type(g) is Var:
        raise instantiation_error()
    if type(g) is not Struct:
        if type(g) is not Atom:
            raise type_error("callable", g)
    elif g.name in BODY_CONTROL:
        check_body(g)


def check_partial_list(t: Any) -> None:
    """findall/3's result: a list or partial list, else type_error(list, t) (ISO 8.10.1.3)."""
    x = deref(t)
    seen: set[int] = set()
    while type(x) is Struct and x.name == "." and len(x.args) == 2 and id(x) not in seen:
        seen.add(id(x))
        x = deref(x.args[1])
    if x is not NIL and type(x) is not Var:
        raise type_error("list", deref(t))


def check_body(goal: Any) -> None:
    """call/1 converts its whole goal to a body first (ISO 7.6.2): a number
    anywhere in its control structure is type_error(callable, Goal) before
    any of it runs."""
    if non_callable_part(goal) is not None:
        raise type_error("callable", goal)


def add_args(goal: Any, extra: tuple) -> Any:
    goal = deref(goal)
    if type(goal) is Atom:
        return Struct(goal.name, tuple(extra))
    if type(goal) is Struct:
        return Struct(goal.name, goal.args + tuple(extra))
    if type(goal) is Var:
        raise instantiation_error()
    raise type_error("callable", goal)
