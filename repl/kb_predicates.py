"""Predicates the kb adds to the top level (repl.commands.COMMAND_PROVIDERS)
and to `recall query`: the episode store, planning and recovery.

  failure_recovery_episode(FOp, FDg, Skeleton)   stored episodes, by unification
  plan(Problem)            print the nominal plan of a problem (A*); its operations become frames op_1 ...
  show_episode(Id)         print a stored episode in the layout of Fig. 7
  recover(SituationFile)   plan a recovery with the stored episodes and print it

use_store() makes the episodes of a named store (--store, $RECALL_STORE)
frames, episode_ID, for show_frame/1 and get_value/3.
"""
from __future__ import annotations

import os
import weakref
from typing import Any

# the store an engine's top level or `recall query` was given (--store, or
# $RECALL_STORE); an engine not in it uses store_path(None)
_STORES: weakref.WeakKeyDictionary[Any, Any] = weakref.WeakKeyDictionary()

HELP = [
    "failure_recovery_episode(FOp, FDg, Skel)  stored recovery episodes (recall learn stores them)",
    "plan(Problem)              print the nominal plan of a problem (problem/2 in the kb)",
    "show_episode(Id)           print stored episode Id in the layout of Fig. 7",
    "recover(File)              plan a recovery for the failure situation in File",
]


def install(engine: Any, toplevel: Any = None) -> None:
    from recall.lang.iso_errors import PrologThrow
    from recall.lang.terms import PString, Struct, Var, deref

    @engine.nondet("failure_recovery_episode", 3)
    def _episodes(e: Any, a: tuple) -> Any:
        # the episode services load on the first call (a query that never
        # asks for an episode does not import them)
        from recall.kb.episodes import stored_episodes
        return stored_episodes(e, a, _STORES.get(e))

    def text_arg(t: Any) -> str:
        from recall.lang.textutil import text_of
        return text_of(t)

    def fail_with(message: str) -> None:
        raise PrologThrow(Struct("error", (Struct("recall_error", (PString(message),)), Var())))

    @engine.det("plan", 1)
    def _plan(e: Any, a: tuple) -> bool:
        from recall.kb.planning import PlanningError, domain_for, plan_search, problem_of
        problem = text_arg(a[0])
        try:
            domain = domain_for(e)
            init, goal = problem_of(e, domain, problem)
        except PlanningError as exc:
            fail_with(str(exc))
        result = plan_search(domain, init, goal)
        for i, op in enumerate(result.plan, 1):
            e.out.write(f"{i:3d}  {op}\n")
        e.out.write(f"% {result.length} operations, cost {result.cost}, optimal: {result.optimal}; "
                    f"{result.expanded} expanded, {result.seconds:.2f} s\n")
        if result.solved and result.steps:
            from recall.kb.supervision import OperationFrames, operator_frames
            OperationFrames(e, operator_frames(domain)).plan([s.op for s in result.steps])
            e.out.write(f"% each operation is a frame: op_1 ... op_{len(result.steps)} (show_frame(op_1))\n")
        return result.solved

    @engine.det("show_episode", 1)
    def _show(e: Any, a: tuple) -> bool:
        from recall.kb.episodes import EpisodeStore, episode_from_stored, show_episode, store_path
        wanted = deref(a[0])
        if type(wanted) is not int:
            fail_with("show_episode/1 takes the id that recall learn printed")
        path = _STORES.get(e) or store_path(None)
        if not path.exists():
            return False
        with EpisodeStore(path) as store:
            for stored in store.all():
                if stored.id == wanted:
                    episode = episode_from_stored(stored.fop, stored.fdg, stored.skeleton, stored.details)
                    e.out.write(show_episode(episode, _names(e, episode)) + "\n")
                    return True
        return False

    @engine.det("recover", 1)
    def _recover(e: Any, a: tuple) -> bool:
        from recall.kb.episodes import EpisodeStore, NoEpisode, recover_situation, situation_from_file, store_path
        from recall.lang import RecallError
        try:
            engine2, domain, situation = situation_from_file(text_arg(a[0]))
            with EpisodeStore(_STORES.get(e) or store_path(None)) as store:
                result, eid = recover_situation(engine2, domain, situation, store)
        except (NoEpisode, RecallError, OSError) as exc:
            fail_with(str(exc))
        for i, op in enumerate(result.plan, 1):
            e.out.write(f"{i:3d}  {op}\n")
        e.out.write(f"% {'plan of ' + str(result.length) + ' steps' if result.solved else 'no plan'} "
                    f"from episode {eid}; {result.expanded} nodes, {result.seconds:.2f} s\n")
        return result.solved

    if toplevel is not None and hasattr(toplevel, "add_help"):
        for line in HELP:
            toplevel.add_help(line)


def use_store(engine: Any, store: str | None) -> int:
    """The store named by `store` (--store) or $RECALL_STORE, if either is:
    the engine's episode predicates read it, and each of its episodes is
    the frame episode_ID (kb.episodes.episode_frames). Returns how many
    frames were made (0 when no store is named, or the named one does not
    exist yet); a store that cannot be read raises StoreError."""
    if store is None and not os.environ.get("RECALL_STORE"):
        return 0
    from recall.kb.episodes import EpisodeStore, add_frames, store_path
    path = store_path(store)
    _STORES[engine] = path
    if not path.exists():
        return 0
    with EpisodeStore(path, readonly=True) as s:
        return add_frames(engine, s)


def _names(engine: Any, episode: Any) -> dict[int, str]:
    """Key variables named after the failed operator's template (R, T, Obj...);
    the rest as Fig. 7 writes them (_10, _20, ...)."""
    from recall.kb.episodes import variable_names
    from recall.kb.planning import domain_for
    from recall.lang.terms import Struct, deref, variables_of
    names = variable_names(episode, None)
    fop = deref(episode.fop)
    operator = domain_for(engine).by_key.get((fop.name, len(fop.args))) if type(fop) is Struct else None
    if operator is not None:
        tmpl = deref(operator.template)
        for arg, targ in zip(fop.args, tmpl.args):
            arg = deref(arg)
            if type(arg).__name__ == "Var" and id(deref(targ)) in operator.varnames:
                names[id(arg)] = operator.varnames[id(deref(targ))]
    used = set(names.values())
    for k, v in enumerate(variables_of(episode.fdg), 1):
        if id(v) not in names or names[id(v)].startswith("_"):
            name = f"Dg{k}"
            while name in used:
                name += "_"
            names[id(v)] = name
    return names
