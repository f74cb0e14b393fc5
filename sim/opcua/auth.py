"""User/password authentication of a served cell, on both sides.

A password never comes from the command line (other users see it in the
process list): the server reads it from a file only its owner can read
(`recall cell serve --user NAME --password-file FILE`), the client from
`--cell-password-file FILE` or `$RECALL_CELL_PASSWORD`, the user name
from the URL (`opc.tcp://NAME@HOST:PORT`). A password in the URL itself is
refused. Whatever is printed -- messages, --json, logs -- shows the URL
without a password (`redact`), and asyncua's own debug log (-vv), which
would show the session's activation request, is filtered (`hide_in_logs`).

The server's admission (`Admission`) checks the user name and password in
constant time, and with --trust the client's certificate too: both are
required when both are given. Importing this module does not need asyncua.
"""
from __future__ import annotations

import hmac
import logging
import os
import re
import stat
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

PASSWORD_ENV = "RECALL_CELL_PASSWORD"
USER_NAME = re.compile(r"[A-Za-z0-9._-]{1,64}")
# what comes before the last @ is the user info: a password may hold any character
_USERINFO = re.compile(r"^(opc\.tcp://)(.*)@(?=[^@]*$)", re.S)


class CredentialError(ValueError):
    """A user name, password or password file that cannot be used (says why, never the password)."""


@dataclass(frozen=True)
class Credentials:
    """A user name and its password (the password is left out of repr)."""

    user: str
    password: str = field(repr=False)


def check_user(name: str, option: str) -> str:
    if not USER_NAME.fullmatch(name):
        raise CredentialError(f"{option} {name[:70]!r}: a user name is 1 to 64 letters, digits, '.', '_' or '-'")
    return name


def read_password_file(path: str | Path, option: str) -> str:
    """The password in the file's first line (its line end left out).
    Refused: no such file, not a regular file, a mode that lets the group
    or others in (chmod 600, as ssh asks of a key), an empty password."""
    p = Path(path)
    try:
        st = p.stat()
    except FileNotFoundError:
        raise CredentialError(f"{option} {p}: no such file") from None
    except OSError as e:
        raise CredentialError(f"{option} {p}: {e.strerror}") from None
    if not stat.S_ISREG(st.st_mode):
        raise CredentialError(f"{option} {p}: not a regular file")
    if st.st_mode & 0o077:
        raise CredentialError(f"{option} {p}: its mode {stat.S_IMODE(st.st_mode):04o} lets the group or others "
                              f"in; a password file must be the owner's only (chmod 600 {p})")
    try:
        with open(p, encoding="utf-8") as fh:
            first = fh.readline(4097)
    except OSError as e:
        raise CredentialError(f"{option} {p}: {e.strerror}") from None
    except UnicodeDecodeError:
        raise CredentialError(f"{option} {p}: not UTF-8 text") from None
    password = first.rstrip("\r\n")
    if len(password) > 4096:
        raise CredentialError(f"{option} {p}: the password is longer than 4096 characters")
    if not password:
        raise CredentialError(f"{option} {p}: the first line (the password) is empty")
    return password


def split_user(url: str) -> tuple[str | None, str]:
    """(the user name, the URL without it) of opc.tcp://[USER@]HOST:PORT;
    CredentialError for a password in the URL or a bad user name."""
    m = _USERINFO.match(url)
    if not m:
        return None, url
    userinfo = m.group(2)
    if ":" in userinfo:
        raise CredentialError(f"--cell {redact(url)}: a password does not go in the URL (anyone can read a "
                              f"command line): give it in --cell-password-file FILE or ${PASSWORD_ENV}")
    return check_user(userinfo, "--cell user"), m.group(1) + url[m.end():]


def redact(url: str) -> str:
    """The URL as it may be shown: a password in it replaced by ***."""
    m = _USERINFO.match(url)
    if not m or ":" not in m.group(2):
        return url
    return f"{m.group(1)}{m.group(2).split(':', 1)[0]}:***@{url[m.end():]}"


def client_password(file: str | None, environ: dict[str, str] | None = None) -> str | None:
    """The client's password: --cell-password-file, else $RECALL_CELL_PASSWORD, else None."""
    if file:
        return read_password_file(file, "--cell-password-file")
    value = (os.environ if environ is None else environ).get(PASSWORD_ENV)
    return value or None


class Admission:
    """asyncua's user manager for a served cell: the user and password
    (`credentials`), and the client certificates of --trust (DER bytes);
    a client must pass each check that is set. Called by asyncua with the
    decrypted password and the channel's client certificate."""

    def __init__(self, credentials: Credentials | None = None, trusted: list[bytes] | None = None) -> None:
        self.credentials = credentials
        self.trusted = list(trusted or [])

    def get_user(self, iserver: Any, username: str | None = None, password: str | None = None,
                 certificate: Any = None) -> Any:
        from asyncua.crypto.permission_rules import User, UserRole
        if self.trusted and (certificate is None or not any(hmac.compare_digest(certificate, t)
                                                             for t in self.trusted)):
            return None
        name = "certificate"
        if self.credentials is not None:
            if not (isinstance(username, str) and isinstance(password, str)):
                return None
            user_ok = hmac.compare_digest(username.encode(), self.credentials.user.encode())
            password_ok = hmac.compare_digest(password.encode(), self.credentials.password.encode())
            if not (user_ok and password_ok):
                return None
            name = self.credentials.user
        return User(role=UserRole.User, name=name)


class _Hide:
    """Replace the secrets in a log record's text (asyncua logs whole requests at debug level)."""

    def __init__(self) -> None:
        self.needles: set[str] = set()

    def add(self, secret: str) -> None:
        self.needles |= {secret, repr(secret.encode())[2:-1], secret.encode().hex()}

    def __call__(self, record: logging.LogRecord) -> None:
        try:
            text = record.getMessage()
        except Exception:                 # a record that cannot be formatted shows nothing of ours
            return
        if any(n in text for n in self.needles):
            for n in sorted(self.needles, key=len, reverse=True):
                text = text.replace(n, "***")
            record.msg, record.args = text, None


_HIDE = _Hide()


def hide_in_logs(secret: str) -> None:
    """Take `secret` out of every log record asyncua makes from now on. (The
    record factory, not logger filters: asyncua makes loggers per connection,
    and a logger's filters see only the records made at it.) A record is
    made only for a level that is logged, so this costs nothing otherwise."""
    global _FACTORY
    _HIDE.add(secret)
    if _FACTORY is None:
        previous = logging.getLogRecordFactory()

        def factory(*args: Any, **kwargs: Any) -> logging.LogRecord:
            record = previous(*args, **kwargs)
            if record.name.startswith("asyncua"):
                _HIDE(record)
            return record
        _FACTORY = factory
        logging.setLogRecordFactory(factory)


_FACTORY: Any = None
