"""Episodes exported as `.kb` text, and imported back as data.

An export is facts only, one per episode, that a person can review and
share:

    stored_episode(Id, failure_recovery_episode(FailedOp, Diagnosis, Skeleton),
                   details(Info, Plan, Initial),
                   record(Source, Learned, Retrieved, Worked, FailedInRow, LastUsed, Retired)).

Source is source(Text) or none; LastUsed and Retired are seconds since the
epoch or none. Id is the episode's id in the exporting store (an import
gives new ids). The variables of one fact are one episode's: its key and
skeleton share them, as the store keeps them.

An import reads the file through kb.load.read_data_file, the reader of
situation files: a directive, a rule, a frame or any other fact is refused
with its file:line, and nothing of the file is ever run. Every episode is
checked before anything is stored -- its shape, its failed operation a
task-level operator of the kb, every abstract operation of its skeleton
one the operator taxonomy has -- and the first that fails is named by
file:line; then all are stored in one transaction (EpisodeStore.import_episodes).
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any

from recall.kb.episodes.clustering import skeleton_from_term
from recall.kb.episodes.episode_frames import names_of
from recall.kb.episodes.learning import episode_from_stored
from recall.kb.episodes.recovery import unknown_classes
from recall.kb.episodes.store import Record, StoredEpisode
from recall.kb.load import DataFileError, read_data_file
from recall.lang import RecallError
from recall.lang.terms import Atom, Struct, deref, functor_key, mklist, to_list
from recall.lang.writer import Writer

EXPORT_FACTS = frozenset({("stored_episode", 4)})
KIND = "file of exported episodes"
HEADER = """\
% recall episodes export: {n} episode(s) of {origin}
% Facts only, read back by `recall episodes import FILE` as data (never run):
%   stored_episode(Id, failure_recovery_episode(FailedOp, Diagnosis, Skeleton), details(Info, Plan, Initial),
%                  record(Source, Learned, Retrieved, Worked, FailedInRow, LastUsed, Retired)).
"""


class EpisodeImportError(RecallError):
    """An export file that cannot be imported (the message gives file:line)."""


def _none_or(value: Any) -> Any:
    return Atom("none") if value is None else value


def export_fact(stored: StoredEpisode) -> str:
    r = stored.record
    record = Struct("record", (Struct("source", (Atom(stored.source),)) if stored.source is not None else Atom("none"),
                               r.learned, r.retrieved, r.worked, r.failed_in_row, _none_or(r.last_used),
                               _none_or(r.retired)))
    fact = Struct("stored_episode", (stored.id, Struct("failure_recovery_episode",
                                                       (stored.fop, stored.fdg, stored.skeleton)),
                                     stored.details, record))
    return Writer(True, var_names=names_of(stored)).text(fact) + "."


def export_text(episodes: list[StoredEpisode], origin: str) -> str:
    lines = [HEADER.format(n=len(episodes), origin=origin)]
    for stored in episodes:
        lines.append(export_fact(stored))
    return "\n".join(lines) + "\n"


def write_export(path: str, text: str) -> None:
    """Write `text` to `path` whole or not at all (a temporary file renamed)."""
    target = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", dir=target.parent if str(target.parent) else ".")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def read_export(path: str, domain: Any) -> list[tuple[Any, Any, Any, Any, str | None, Record]]:
    """The episodes of the export file at `path`, checked against `domain`'s
    operators (EpisodeImportError names the first bad one by file:line)."""
    try:
        resolved, facts = read_data_file(path, EXPORT_FACTS, KIND, error=EpisodeImportError)
    except DataFileError as exc:
        raise EpisodeImportError(str(exc)) from None
    out = []
    for fact, line in facts:
        where = f"{resolved}:{line}"
        out.append(_episode(fact, where, domain))
    return out


def _episode(fact: Any, where: str, domain: Any) -> tuple[Any, Any, Any, Any, str | None, Record]:
    _, episode, details, record = (deref(a) for a in fact.args)
    if not (type(episode) is Struct and episode.name == "failure_recovery_episode" and len(episode.args) == 3):
        raise EpisodeImportError(f"{where}: the second argument must be failure_recovery_episode(FailedOp, "
                                 f"Diagnosis, Skeleton)")
    fop, fdg, skeleton = (deref(a) for a in episode.args)
    if type(fop) is not Struct or type(fdg) not in (Struct, Atom):
        raise EpisodeImportError(f"{where}: the failed operation must be a compound term and the diagnosis "
                                 f"an atom or a compound term")
    if tuple(functor_key(fop)) not in domain.by_key:
        name, arity = functor_key(fop)
        raise EpisodeImportError(f"{where}: the episode names an unknown operator {name}/{arity} "
                                 f"(no task-level operator of the kb has that template)")
    items = to_list(skeleton)
    if items is None or any(_entry_error(item) for item in items):
        raise EpisodeImportError(f"{where}: the skeleton must be a list of [AbstractOp, Features] or "
                                 f"[[AbstractOp, ...], Features] entries")
    if not (type(details) is Struct and details.name == "details" and len(details.args) == 3
            and all(to_list(a) is not None for a in details.args)):
        raise EpisodeImportError(f"{where}: the third argument must be details(Info, Plan, Initial), three lists")
    unknown = unknown_classes(domain, episode_from_stored(fop, fdg, skeleton, details))
    if unknown:
        raise EpisodeImportError(f"{where}: the skeleton names {', '.join(unknown)}, which no operator of the "
                                 f"kb abstracts to")
    source, rec = _record(record, where)
    return fop, fdg, mklist(items), details, source, rec


def _entry_error(item: Any) -> bool:
    pair = to_list(item)
    if pair is None or len(pair) != 2 or to_list(pair[1]) is None:
        return True
    try:
        skeleton_from_term(mklist([item]))
    except (TypeError, ValueError):
        return True
    return False


def _record(term: Any, where: str) -> tuple[str | None, Record]:
    bad = EpisodeImportError(f"{where}: the fourth argument must be record(Source, Learned, Retrieved, Worked, "
                             f"FailedInRow, LastUsed, Retired): Source source(Text) or none, four counts "
                             f"(integers >= 0), two times (numbers) or none")
    if not (type(term) is Struct and term.name == "record" and len(term.args) == 7):
        raise bad
    source_t, *counts_t, last_t, retired_t = (deref(a) for a in term.args)
    if type(source_t) is Atom and source_t.name == "none":
        source = None
    elif type(source_t) is Struct and source_t.name == "source" and len(source_t.args) == 1 \
            and type(deref(source_t.args[0])) is Atom:
        source = deref(source_t.args[0]).name
    else:
        raise bad
    if not all(type(c) is int and c >= 0 for c in counts_t):
        raise bad
    times = []
    for t in (last_t, retired_t):
        if type(t) is Atom and t.name == "none":
            times.append(None)
        elif type(t) in (int, float):
            times.append(float(t))
        else:
            raise bad
    learned, retrieved, worked, failed = counts_t
    if learned < 1 or worked > retrieved:
        raise bad
    return source, Record(learned, retrieved, worked, failed, times[0], times[1])
