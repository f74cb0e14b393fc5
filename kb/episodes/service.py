"""The learning and recovery services the CLI and the REPL share: an engine
with the episode knowledge, a situation from a file, and the store."""
from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from recall.kb.episodes.learning import EPISODE_KB, Episode, episode_from_stored, learn
from recall.kb.episodes.recovery import DEFAULT_BUDGET, DEFAULT_ORDER, RecoveryResult, no_recovery, plan_recovery
from recall.kb.episodes.situations import Situation, build_situation, goal_of
from recall.kb.episodes.store import EpisodeStore, StoreError, default_store_path
from recall.kb.episodes.store_url import StoreURL, StoreURLError, is_url
from recall.kb.load import SITUATION_FACTS, load_engine, load_situation
from recall.kb.planning.planner import Domain, domain_for
from recall.lang import Engine, RecallError, writeq


class NoEpisode(RecallError):
    """No stored episode matches the failure: a demonstration is needed."""


def store_path(arg: str | None) -> Path | StoreURL:
    """--store, else $RECALL_STORE, else the per-user data directory: a
    path (SQLite), or a postgresql:// URL (store_url.StoreURL, printed
    without its password). An empty --store is refused (StoreError), not
    taken for the default; an empty $RECALL_STORE is taken as unset."""
    if arg is not None:
        if arg == "":
            raise StoreError("--store '': an empty path names no episode store")
        return _location(arg)
    env = os.environ.get("RECALL_STORE")
    return _location(env) if env else default_store_path()


def _location(text: str) -> Path | StoreURL:
    if not is_url(text):
        return Path(text)
    try:
        return StoreURL(text)
    except StoreURLError as exc:
        raise StoreError(str(exc)) from None


def episode_engine(extra: list[str] = ()) -> Engine:
    """The shipped kb plus diagnoses and feature definitions, then `extra`."""
    return load_engine(list(extra), knowledge=EPISODE_KB)


def situation_from_file(path: str, sid: str | None = None,
                        kb_files: list[str] = ()) -> tuple[Engine, Domain, Situation]:
    """The episode engine (with the user's `kb_files` after the shipped kb:
    a product of one's own) with the facts of the situation file at `path`
    (read as data, never run: kb.load.load_situation) and the situation `sid`."""
    engine = episode_engine(list(kb_files))
    load_situation(engine, path)
    domain = domain_for(engine)
    domain.disk_cache = True          # an engine of files only: its ground tasks may be kept
    domain.inert = SITUATION_FACTS
    return engine, domain, build_situation(engine, sid, source=path)


def learn_and_store(domain: Domain, situation: Situation, store: EpisodeStore) -> tuple[Episode, int]:
    """Learn the situation's demonstration and store it, merged with an
    equivalent stored episode (EpisodeStore.learn); returns it and its id."""
    episode, eid, _ = learn_into(domain, situation, store)
    return episode, eid


def learn_into(domain: Domain, situation: Situation, store: EpisodeStore) -> tuple[Episode, int, str | None]:
    """As learn_and_store, and how it was merged (None: stored anew)."""
    episode = learn(domain, situation)
    eid, how = store.learn(episode.fop, episode.fdg, episode.term().args[2], episode.details(),
                           source=situation.source or situation.id)
    return episode, eid, how


def retrieve(engine: Engine, store: EpisodeStore, situation: Situation) -> tuple[Episode, int]:
    """The best stored episode for the situation's failure, and its id."""
    found = store.matching(engine, situation.failed_op, situation.diagnosis, limit=1)
    if not found:
        raise _no_episode(situation)
    return episode_from_stored(found[0].fop, found[0].fdg, found[0].skeleton, found[0].details), found[0].id


def _no_episode(situation: Situation) -> NoEpisode:
    return NoEpisode(f"no stored episode for {writeq(situation.failed_op)} with "
                     f"{writeq(situation.diagnosis)}: a demonstration is needed -- add "
                     f"recovery_demonstration/2 to the situation and run `recall learn`")


def recover_situation(engine: Engine, domain: Domain, situation: Situation, store: EpisodeStore,
                      guided: bool = True, budget: int = DEFAULT_BUDGET, progress: Any = None,
                      require_episode: bool = False, order: str = DEFAULT_ORDER,
                      heuristic: str = "kb", lookup: bool = True) -> tuple[RecoveryResult, int | None]:
    """Recover with the stored episodes of the failure, or with the complete
    search alone (`guided=False`): recovery.plan_recovery, the policy the
    supervisor uses. When no stored episode matches, the complete search
    plans it (solved_by "search": no episode and no expert) -- unless
    `require_episode`, where NoEpisode says a demonstration is needed (if a
    recovery exists at all)."""
    # without an episode the same call goes on to the complete search, unless
    # a demonstration is required: then nothing is searched
    result = plan_recovery(domain, situation.failure, situation.failed_op, situation.diagnosis, situation.expected,
                           store, guided=guided, budget=budget, progress=progress,
                           replaced_types=goal_of(situation, domain),
                           search_unmatched=not (guided and require_episode), order=order, heuristic=heuristic,
                           lookup=lookup)
    if guided and result.matched == 0:
        if require_episode:
            why = no_recovery(domain, situation)
            if why is None:
                raise _no_episode(situation)
            return RecoveryResult(result.seconds, unsolvable=True, reason=why, heuristic=heuristic), None
        if result.solved:
            result.solved_by = "search"
    return result, result.episode


def install_predicates(engine: Engine, path: str | Path | None = None) -> None:
    """failure_recovery_episode(FOp, FDg, Skeleton): the stored episodes, by unification."""

    def episodes(e: Engine, a: tuple) -> Iterator[bool]:
        return stored_episodes(e, a, path)

    engine.nondet("failure_recovery_episode", 3)(episodes)


def stored_episodes(e: Engine, a: tuple, path: str | Path | None = None) -> Iterator[bool]:
    """The solutions of failure_recovery_episode(FOp, FDg, Skeleton) = a."""
    where = store_path(str(path) if path else None)
    if not where.exists():
        return
    with EpisodeStore(where) as store:
        stored = store.matching(e, a[0], a[1])
    for ep in stored:
        mark = len(e.trail)
        if e.unify(a[0], ep.fop) and e.unify(a[1], ep.fdg) and e.unify(a[2], ep.skeleton):
            yield True
        e.undo_to(mark)
