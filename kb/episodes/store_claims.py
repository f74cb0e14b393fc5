"""Claims on a failure family's demonstration, so that a fleet asks once
per family (issue 26: one demonstration per failure family per fleet).

A supervisor about to ask for a demonstration (an operator, or the planner
as expert) claims the failure's family on its store; another supervisor
meeting the same family while the claim is held waits for the episode the
claimant will store (kb.supervision.supervisor: `_claim_or_wait`), instead
of asking its own operator the same question at the same time.

A claim is a lock that the operating system or the server drops with its
holder, so a supervisor that dies, or loses its connection, never leaves a
family claimed:
  * SQLite -- an exclusive `flock` on a file of the family's in a directory
    beside the store (`STORE.claims/`, one empty file per family, named by
    the family's hash). flock locks belong to the open file, so two stores
    opened in one process hold claims of their own too. A store opened for
    reading only, a directory that cannot be made, or a platform without
    flock claims nothing: every claim is granted (no coordination, no harm);
  * PostgreSQL -- a session-level advisory lock, two-key form (CLAIM_CLASS,
    hashtext(family)), a key space apart from the transaction-level locks
    that serialize learning; a lost connection drops it.
A claim is re-entrant within one store (a recovery's own failure of the same
family): counted, released when the count is back at 0. A store that cannot
be read while claiming grants the claim (retrieval, not the claim, reports a
lost store). Families whose hashes collide share a claim; the wait is
bounded, so the cost is a wait, never a deadlock.
"""
from __future__ import annotations

import logging
import os
import zlib
from pathlib import Path
from typing import Any

from recall.kb.episodes.settings import seconds_from_env
from recall.lang.terms import functor_key

log = logging.getLogger(__name__)

DEFAULT_CLAIM_WAIT = 120.0   # seconds a supervisor waits for another's demonstration of its family


def default_claim_wait() -> float:
    """$RECALL_CLAIM_WAIT (seconds; 0: never wait) or DEFAULT_CLAIM_WAIT."""
    return seconds_from_env("RECALL_CLAIM_WAIT", DEFAULT_CLAIM_WAIT)


def family_of(fop: Any, fdg: Any) -> str:
    """A failure family as text: the failed operation's and the diagnosis'
    name/arity (the key retrieval reads), as the server store's NOTIFY names it."""
    (fn, fa), (dn, da) = functor_key(fop), functor_key(fdg)
    return f"{fn}/{fa}|{dn}/{da}"


class Claims:
    """The claim counting of a store; a backend gives `_try_claim(family)`
    (True: held now) and `_unclaim(family)`."""

    _claims: dict[str, int]

    def claim(self, fop: Any, fdg: Any) -> bool:
        """Claim (fop, fdg)'s family for this store's holder: True when it
        holds the claim now, False when another holds it."""
        family = family_of(fop, fdg)
        held = self.__dict__.setdefault("_claims", {})
        if held.get(family, 0) == 0 and not self._try_claim(family):
            return False
        held[family] = held.get(family, 0) + 1
        return True

    def release(self, fop: Any, fdg: Any) -> None:
        """Give a claim back (never raises: a store away has dropped it already)."""
        family = family_of(fop, fdg)
        held = self.__dict__.setdefault("_claims", {})
        if held.get(family, 0) <= 0:
            return
        held[family] -= 1
        if held[family] == 0:
            del held[family]
            try:
                self._unclaim(family)
            except Exception as exc:         # the claim went with the connection or the file
                log.debug("a claim on %s was not given back: %s", family, exc)

    def _try_claim(self, family: str) -> bool:
        return True

    def _unclaim(self, family: str) -> None:
        pass


class ClaimFiles:
    """The SQLite store's claims: one flock'ed file per family beside the store."""

    def __init__(self, store_path: Path) -> None:
        self.dir = store_path.with_name(store_path.name + ".claims")
        self.open: dict[str, int] = {}

    def try_claim(self, family: str) -> bool:
        try:
            import fcntl
        except ImportError:                 # no flock here: nothing to coordinate with
            return True
        name = f"{zlib.crc32(family.encode()):08x}"
        try:
            self.dir.mkdir(exist_ok=True)
            fd = os.open(self.dir / name, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            log.debug("claims cannot be kept beside the store (%s): granted", exc)
            return True
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            return False
        self.open[family] = fd
        return True

    def unclaim(self, family: str) -> None:
        fd = self.open.pop(family, None)
        if fd is not None:
            os.close(fd)                    # closing the file drops its lock

    def close(self) -> None:
        for family in list(self.open):
            self.unclaim(family)
