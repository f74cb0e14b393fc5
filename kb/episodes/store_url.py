"""Where an episode store is: a file path (SQLite) or a server URL
(`postgresql://user@host:port/db`, PostgreSQL), told apart by the scheme.

A URL is kept whole (libpq reads it: `sslmode=...` and the other query
parameters, `PGPASSWORD`, `PGPASSFILE`, `PGSSLMODE`, ... all as libpq
documents them) but is only ever printed through `redact`: its password,
given in the URL (`user:secret@`) or as a `password=` parameter, becomes
`***`. A StoreURL's str() is the redacted text, so a report, a log line or
an error message that names the store cannot show the password.
"""
from __future__ import annotations

import re
from typing import Any
from urllib.parse import parse_qsl, urlsplit

SCHEMES = ("postgresql", "postgres")
FLEET_EXTRA = "pip install 'recall[fleet]'"
_SCHEME = re.compile(r"^(postgresql|postgres)://", re.IGNORECASE)


class StoreURLError(ValueError):
    """A malformed store URL (the message never holds the password)."""


def is_url(location: Any) -> bool:
    """True for a StoreURL or a text with a postgresql:// (postgres://) scheme."""
    return isinstance(location, StoreURL) or (isinstance(location, str) and bool(_SCHEME.match(location)))


def redact(url: str) -> str:
    """`url` with its password (in the authority or as password=...) replaced by ***."""
    text = re.sub(r"^([a-zA-Z]+://[^/@?#]*?:)[^/@?#]*@", r"\1***@", url)
    return re.sub(r"(?i)([?&]password=)[^&#]*", r"\1***", text)


class StoreURL:
    """A PostgreSQL store's URL: the whole text for libpq, the redacted one for people."""

    def __init__(self, url: str) -> None:
        self._url = url
        self.redacted = redact(url)
        self.check()

    def check(self) -> None:
        """The URL's shape (scheme, a database name, a port that is a number);
        what libpq alone can tell (the host, the password) is told at connect."""
        parts = urlsplit(self._url)
        if parts.scheme.lower() not in SCHEMES:
            raise StoreURLError(f"{self.redacted}: not a postgresql:// URL")
        try:
            _ = parts.port
        except ValueError:
            raise StoreURLError(f"{self.redacted}: the port is not a number") from None
        database = parts.path.lstrip("/")
        params = dict(parse_qsl(parts.query))
        if not database and "dbname" not in params:
            raise StoreURLError(f"{self.redacted}: no database named (postgresql://user@host:port/DATABASE)")
        if "/" in database:
            raise StoreURLError(f"{self.redacted}: a database name has no '/'")

    def conninfo(self) -> str:
        """The URL as given, password included: for libpq only, never printed."""
        return self._url

    def secrets(self) -> list[str]:
        """The password texts of the URL, to scrub from any message that might echo them."""
        parts = urlsplit(self._url)
        found = [parts.password] if parts.password else []
        found += [v for k, v in parse_qsl(parts.query) if k.lower() == "password" and v]
        return found

    def exists(self) -> bool:
        """A server store is there to be opened (whether it can be is told on connecting)."""
        return True

    def __str__(self) -> str:
        return self.redacted

    def __repr__(self) -> str:
        return f"StoreURL({self.redacted!r})"

    def __eq__(self, other: object) -> bool:
        return isinstance(other, StoreURL) and other._url == self._url

    def __hash__(self) -> int:
        return hash(self._url)


def require_psycopg() -> Any:
    """The psycopg module, imported only when a server store is used; a
    clear ImportError naming the extra when it is not installed."""
    try:
        import psycopg
    except ImportError:
        raise ImportError(f"a postgresql:// episode store needs psycopg: {FLEET_EXTRA}") from None
    return psycopg
