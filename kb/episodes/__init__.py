"""The episodes wing, the paper's sections 3 and 4: a failure situation,
learning an episode from a recovery that worked (generalize, abstract,
features, cluster), the store, and recovery planning guided by a retrieved
skeleton.

  situations      the state a failure leaves and the goal of its recovery
  learning        a demonstration -> a generalized, abstracted, clustered episode
  generalize      explanation-based generalization (section 3.2)
  clustering      logarithmic clustering of repeated patterns (section 3.4)
  store           the persistent episode store (SQLite), its records, merging and retirement
  store_postgres  the same store on a PostgreSQL server: locks, NOTIFY, reconnection
  store_url       a store's location: a path or a postgresql:// URL, printed redacted
  store_copy      episodes copied from one store into another (any two backends)
  store_check     every episode exactly once: counts, canonical texts, integrity
  store_watch     one failure family watched while a supervisor waits: another cell's new episode
  memory          how two episodes relate: the same up to renaming, one subsumes the other
  store_faults    why a store file cannot be used, in words
  failure_classes the failure taxonomy (kb/failure_taxonomy.kb) as retrieval reads it
  episode_frames  stored episodes as the frames episode_ID
  exchange        episodes exported as .kb facts and imported back as data
  demonstrations  scripted recovery demonstrations (kb data)
  recovery        the skeleton-guided search and the complete search (section 4)
  from_run        a situation from a supervised run, to learn from
  service         what the CLI and the top level share: engine, situation, store
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from recall.kb import wing_door

if TYPE_CHECKING:
    from recall.kb.episodes.demonstrations import DemonstrationBook, DemonstrationFileError, shipped_files
    from recall.kb.episodes.episode_frames import add_frames, frame_slots, frame_text, key_texts, names_of, utc
    from recall.kb.episodes.exchange import EpisodeImportError, export_text, read_export, write_export
    from recall.kb.episodes.failure_classes import taxonomy_candidates
    from recall.kb.episodes.generalize import DemonstrationError
    from recall.kb.episodes.learning import (
        EPISODE_KB,
        Episode,
        episode_from_stored,
        learn,
        show_episode,
        skeleton_json,
        variable_names,
    )
    from recall.kb.episodes.recovery import DEFAULT_ORDER, ORDERS, RecoveryProblem, RecoveryResult, plan_recovery
    from recall.kb.episodes.service import (
        NoEpisode,
        episode_engine,
        learn_and_store,
        learn_into,
        recover_situation,
        retrieve,
        situation_from_file,
        store_path,
        stored_episodes,
    )
    from recall.kb.episodes.situations import (
        RecoveryGoal,
        Situation,
        SituationError,
        build_situation,
        goal_of,
        make_situation,
    )
    from recall.kb.episodes.store import EpisodeStore, StoreError, default_store_path
    from recall.kb.episodes.store_check import check_store
    from recall.kb.episodes.store_copy import copy_store
    from recall.kb.episodes.store_faults import not_a_store_file
    from recall.kb.episodes.store_url import FLEET_EXTRA, StoreURL, is_url, redact, require_psycopg

_ENTRIES = {
    "RecoveryGoal": "situations",
    "Situation": "situations",
    "SituationError": "situations",
    "build_situation": "situations",
    "goal_of": "situations",
    "make_situation": "situations",
    "write_recovery_pddl": "situations",
    "EPISODE_KB": "learning",
    "Episode": "learning",
    "episode_from_stored": "learning",
    "learn": "learning",
    "show_episode": "learning",
    "skeleton_json": "learning",
    "variable_names": "learning",
    "DemonstrationError": "generalize",
    "EpisodeStore": "store",
    "StoreError": "store",
    "default_store_path": "store",
    "not_a_store_file": "store_faults",
    "copy_store": "store_copy",
    "check_store": "store_check",
    "FLEET_EXTRA": "store_url",
    "StoreURL": "store_url",
    "is_url": "store_url",
    "redact": "store_url",
    "require_psycopg": "store_url",
    "DemonstrationBook": "demonstrations",
    "DemonstrationFileError": "demonstrations",
    "shipped_files": "demonstrations",
    "RecoveryProblem": "recovery",
    "RecoveryResult": "recovery",
    "plan_recovery": "recovery",
    "DEFAULT_ORDER": "recovery",
    "ORDERS": "recovery",
    "add_frames": "episode_frames",
    "frame_slots": "episode_frames",
    "frame_text": "episode_frames",
    "key_texts": "episode_frames",
    "names_of": "episode_frames",
    "utc": "episode_frames",
    "EpisodeImportError": "exchange",
    "export_text": "exchange",
    "read_export": "exchange",
    "write_export": "exchange",
    "taxonomy_candidates": "failure_classes",
    "learn_into": "service",
    "NoEpisode": "service",
    "episode_engine": "service",
    "learn_and_store": "service",
    "recover_situation": "service",
    "retrieve": "service",
    "situation_from_file": "service",
    "store_path": "service",
    "stored_episodes": "service",
}
__all__ = [
    "FLEET_EXTRA",
    "StoreURL",
    "copy_store",
    "check_store",
    "is_url",
    "redact",
    "require_psycopg",
    "EpisodeImportError",
    "add_frames",
    "export_text",
    "frame_slots",
    "frame_text",
    "key_texts",
    "learn_into",
    "names_of",
    "read_export",
    "taxonomy_candidates",
    "utc",
    "write_export",
    "DEFAULT_ORDER",
    "ORDERS",
    "DemonstrationBook",
    "DemonstrationError",
    "DemonstrationFileError",
    "EPISODE_KB",
    "Episode",
    "EpisodeStore",
    "NoEpisode",
    "RecoveryGoal",
    "RecoveryProblem",
    "RecoveryResult",
    "Situation",
    "SituationError",
    "StoreError",
    "build_situation",
    "default_store_path",
    "episode_engine",
    "episode_from_stored",
    "goal_of",
    "learn",
    "learn_and_store",
    "make_situation",
    "not_a_store_file",
    "plan_recovery",
    "recover_situation",
    "retrieve",
    "shipped_files",
    "show_episode",
    "situation_from_file",
    "skeleton_json",
    "store_path",
    "stored_episodes",
    "variable_names",
    "write_recovery_pddl",
]
__getattr__, __dir__ = wing_door(__name__, _ENTRIES)
