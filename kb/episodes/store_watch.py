"""One failure family watched on an episode store while a supervisor waits
for a demonstration (issue 26: learning from each other, live).

A supervisor about to retrieve for a failure makes a FamilyWatch of the
failure's family (the failed operation's and the diagnosis' name/arity,
the key retrieval reads) first; `arrived()` then says whether an episode
of that family was stored, or learned again, since -- by another cell on
the same store. The store tells: a PostgreSQL store by NOTIFY (LISTEN on
its own connection), a SQLite store by its family's mark, read every
POLL_SECONDS (`StoreLogic.wait_for_family`, one interface on both).

No thread and no second connection: whoever waits looks at its own pace
-- the ask prompt's event loop with `arrived(0)` between keystrokes, a
demonstrator that blocks with `arrived(timeout)`. A store that cannot be
read while it is watched is not waited for (a prompt must not freeze): the
look says nothing, and the next looks are spaced out, BACKOFF_FIRST
doubling to BACKOFF_MOST seconds; retrieval, not the watch, reports a lost
store. A PostgreSQL store whose connection was made again (a server
restarted) did not hear what was announced before it: a look that finds
a new connection (the store's `connections_made`) reads the family's mark
as well, so an episode stored meanwhile is still told.
"""
from __future__ import annotations

import logging
import time
from typing import Any

from recall.kb.episodes.store_base import StoreError, grown_since

log = logging.getLogger(__name__)

BACKOFF_FIRST, BACKOFF_MOST = 1.0, 30.0
TOLD = 1 << 62              # an arrival already told, when the family cannot be read again


class FamilyWatch:
    """Episodes of one family stored on `store` since the watch was made."""

    def __init__(self, store: Any, fop: Any, fdg: Any) -> None:
        self.store, self.fop, self.fdg = store, fop, fdg
        with store.looking():           # a store away is the retrieval's to wait for and report
            store.listen()
            self.mark: dict[int, int] = store.family_mark(fop, fdg)
        self._connection = self._connections()
        self._quiet_until = 0.0
        self._backoff = BACKOFF_FIRST

    def arrived(self, timeout: float = 0.0) -> int | None:
        """The id of an episode of the family stored since the watch was made
        (or since the last one this told), waiting up to `timeout` seconds
        (0: only look); None when none came or the store cannot be read."""
        now = time.monotonic()
        if now < self._quiet_until:
            return None
        try:
            found = self.store.wait_for_family(self.fop, self.fdg, timeout, since=self.mark)
            if found is None and self._connections() != self._connection:   # announced unheard, maybe
                with self.store.looking():
                    found = grown_since(self.store.family_mark(self.fop, self.fdg), self.mark)
            self._connection = self._connections()
        except StoreError as exc:
            log.debug("the watch of a failure family looked away: %s", exc)
            self._quiet_until = time.monotonic() + self._backoff
            self._backoff = min(2 * self._backoff, BACKOFF_MOST)
            return None
        self._backoff = BACKOFF_FIRST
        if found is not None:       # told once: the next arrival is a newer one
            try:
                self.mark = self.store.family_mark(self.fop, self.fdg)
            except StoreError:
                self.mark = {**self.mark, found: TOLD}
        return found

    def _connections(self) -> int:
        """The connections the store has made (0 for one that is polled)."""
        return getattr(self.store, "connections_made", 0)
