"""Episodes copied from one store into another, whichever backends the two
are (a SQLite file, a PostgreSQL database): `recall episodes copy SRC DST`.

The source is opened for reading only and never changed. Every episode is
copied with its record (learned, retrieved, worked, ...) and merged into
the destination as an import merges (EpisodeStore.import_episodes): one
transaction for all, so a copy that fails leaves the destination as it
was, and an episode the destination already covers is kept once. Copying
a store into a copy of itself changes nothing.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from recall.kb.episodes.store import EpisodeStore


@dataclass(frozen=True)
class CopyReport:
    read: int            # episodes of the source
    new: int             # stored anew in the destination
    merged: int          # merged with one the destination had
    source: str          # the two stores, as they may be printed
    destination: str

    def to_json(self) -> dict[str, Any]:
        return {"source": self.source, "destination": self.destination, "read": self.read, "new": self.new,
                "merged": self.merged}


def copy_store(source: Any, destination: Any) -> CopyReport:
    """Copy every episode of the store at `source` into the one at
    `destination` (made if it does not exist); StoreError if either cannot
    be used, the destination then unchanged."""
    with EpisodeStore(source, readonly=True) as src:
        episodes = [(e.fop, e.fdg, e.skeleton, e.details, e.source, e.record) for e in src.all()]
        src_name = src.location()
    with EpisodeStore(destination) as dst:
        done = dst.import_episodes(episodes) if episodes else []
        dst_name = dst.location()
    new = sum(how is None for _, how in done)
    return CopyReport(len(episodes), new, len(done) - new, src_name, dst_name)
