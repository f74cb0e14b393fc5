"""Why an episode store file cannot be used, in words: the file-system and
SQLite checks behind `memory.StoreError`'s messages.

SQLite says "unable to open database file" for a directory, a missing
permission and a read-only medium alike, and "database is locked" without
saying by whom; these functions look at the file itself (header, size,
permissions, immutable flag, mount flags) and at the POSIX locks SQLite
holds on it, so the message can say what to do.
"""
from __future__ import annotations

import errno
import fcntl
import os
import sqlite3
import stat
import struct
from pathlib import Path

MAGIC = b"SQLite format 3\x00"
FS_IOC_GETFLAGS = 0x80086601        # Linux ioctl: the inode flags (chattr)
FS_IMMUTABLE_FL = 0x00000010
PENDING_BYTE = 0x40000000           # SQLite's lock bytes in the database file ...
LOCK_RANGE = 512
WAL_LOCKS = (120, 121, 122)         # ... and in the -shm file: write, checkpoint, recovery
MOVE_ASIDE = "move it aside (the next `recall learn` then starts a new store)"


STD_STREAMS = ((0, "standard input"), (1, "standard output"), (2, "standard error"))


def not_a_store_file(path: str | os.PathLike) -> str | None:
    """Why `path` cannot be an episode store file, found without opening it:
    an empty path, a device, a FIFO or a socket (`/dev/null`, `/dev/tty`, a
    named pipe: SQLite would hang on one, or leave journals beside it), or
    the file the command's own standard input, output or error is
    (`/dev/stdout`, `/proc/self/fd/1`, the file stdout is redirected to).
    None for a regular file, a directory (said elsewhere) or a path that does
    not exist yet."""
    text = os.fspath(path)
    if text == "":
        return "an empty path names no episode store"
    try:
        st = os.stat(text)                  # follows links; never blocks, even on a FIFO
    except OSError:
        return None
    mode = st.st_mode
    what = ("a FIFO (named pipe)" if stat.S_ISFIFO(mode) else "a character device" if stat.S_ISCHR(mode)
            else "a block device" if stat.S_ISBLK(mode) else "a socket" if stat.S_ISSOCK(mode) else None)
    if what:
        return f"is {what}, not an episode store file"
    if stat.S_ISREG(mode):
        for fd, name in STD_STREAMS:
            try:
                other = os.fstat(fd)
            except OSError:
                continue
            if (other.st_dev, other.st_ino) == (st.st_dev, st.st_ino):
                return f"is this command's {name}, not an episode store file"
    return None


def in_wal_mode(path: Path) -> bool:
    """The database header says write-ahead-log mode (file format versions 2)."""
    try:
        with open(path, "rb") as f:
            header = f.read(20)
    except OSError:
        return False
    return header.startswith(MAGIC) and header[18:20] == b"\x02\x02"


def not_a_database(path: Path) -> str | None:
    """A non-empty file that does not start with SQLite's header: what it is instead."""
    try:
        with open(path, "rb") as f:
            head = f.read(len(MAGIC))
    except OSError as exc:
        return None if exc.errno in (errno.EACCES, errno.EPERM) else (exc.strerror or str(exc))
    if head == MAGIC or not head:
        return None
    if all(32 <= b < 127 or b in b"\t\r\n" for b in head):
        return "it is a text file, not a SQLite database"
    return "the file is not a SQLite database (unknown or corrupt content)"


def truncation(path: Path) -> str | None:
    """'N of M bytes' when the file is shorter than its header's page count says."""
    try:
        size = path.stat().st_size
        with open(path, "rb") as f:
            header = f.read(100)
    except OSError:
        return None
    if not header.startswith(MAGIC[:len(header)]) or not header:
        return None
    if len(header) < 100:
        return f"{size:,} bytes, shorter than a SQLite header"
    page_size = struct.unpack(">H", header[16:18])[0]
    page_size = 65536 if page_size == 1 else page_size
    pages, = struct.unpack(">I", header[28:32])
    valid = header[24:28] == header[92:96]      # the in-header size is trusted only then
    if valid and pages and size < pages * page_size:
        return f"{size:,} of {pages * page_size:,} bytes"
    if size % page_size:
        return f"{size:,} bytes, not a whole number of {page_size}-byte pages"
    return None


def _immutable(path: Path) -> bool:
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    except OSError:
        return False
    try:
        flags = struct.unpack("l", fcntl.ioctl(fd, FS_IOC_GETFLAGS, struct.pack("l", 0)))[0]
    except OSError:
        return False
    finally:
        os.close(fd)
    return bool(flags & FS_IMMUTABLE_FL)


def read_only_cause(path: Path) -> str | None:
    """Why the store cannot be written, or None when nothing stops it."""
    parent = path.parent if str(path.parent) else Path(".")
    for f, what in ((path, "the file"), (Path(f"{path}-wal"), f"{path.name}-wal"),
                    (Path(f"{path}-shm"), f"{path.name}-shm"), (parent, "its directory")):
        if f.exists() and _immutable(f):
            return f"{what} is immutable (chattr +i)"
    try:
        if os.statvfs(parent).f_flag & os.ST_RDONLY:
            return "the file system is mounted read-only"
    except OSError:
        pass
    if path.exists() and not os.access(path, os.W_OK):
        return "no write permission on the file"
    for side in (Path(f"{path}-wal"), Path(f"{path}-shm")):
        if side.exists() and not os.access(side, os.W_OK):
            return f"no write permission on {side.name}"
    if not os.access(parent, os.W_OK | os.X_OK):
        return "no write permission on its directory, where SQLite keeps the -wal and -shm files"
    return None


def _holder_of(path: Path, start: int, length: int) -> int | None:
    """The pid of a process holding a POSIX lock that conflicts with a write lock on the range."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    except OSError:
        return None
    try:
        query = struct.pack("hhqqi", fcntl.F_WRLCK, os.SEEK_SET, start, length, 0) + b"\0" * 4
        answer = fcntl.fcntl(fd, fcntl.F_GETLK, query)
        kind, _whence, _start, _len, pid = struct.unpack("hhqqi", answer[:struct.calcsize("hhqqi")])
    except OSError:
        return None
    finally:
        os.close(fd)
    return pid if kind != fcntl.F_UNLCK and pid > 0 else None


def command_of(pid: int) -> str:
    try:
        raw = Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return ""
    text = " ".join(" ".join(part.decode("utf-8", "replace").split()) for part in raw.split(b"\0") if part)
    return text if len(text) <= 100 else text[:97] + "..."


def lock_holder(path: Path) -> str:
    """Who holds the store's write lock: 'pid N (command line)', or 'another process'."""
    pid = None
    shm = Path(f"{path}-shm")
    for byte in WAL_LOCKS:
        pid = pid or _holder_of(shm, byte, 1)
    pid = pid or _holder_of(path, PENDING_BYTE, LOCK_RANGE)
    if pid is None:
        return "another process"
    command = command_of(pid)
    return f"pid {pid}" + (f" ({command})" if command else "")


def _no_space(path: Path) -> bool:
    try:
        st = os.statvfs(path.parent if str(path.parent) else ".")
    except OSError:
        return False
    return st.f_bavail * st.f_frsize < 64 * 1024


def diagnose(path: Path, exc: BaseException) -> str:
    """One clause saying what is wrong with the store, from the error and the file."""
    if isinstance(exc, OSError):
        if exc.errno == errno.ENOSPC:
            return "no space left on the device; nothing was stored"
        if exc.errno == errno.EISDIR:
            return "is a directory, not an episode store file"
        cause = read_only_cause(path)
        if cause and exc.errno in (errno.EACCES, errno.EPERM, errno.EROFS):
            return f"the episode store is read-only ({cause})"
        return f"cannot use the episode store: {exc.strerror or exc}"
    code = getattr(exc, "sqlite_errorcode", None)
    primary = code & 0xFF if isinstance(code, int) else None
    if path.is_dir():
        return "is a directory, not an episode store file"
    if primary == sqlite3.SQLITE_NOTADB:
        what = not_a_database(path) or "the file is not a SQLite database"
        short = truncation(path)
        return f"not an episode store: {what}" + (f" (truncated: {short})" if short else "") \
            + f"; {MOVE_ASIDE}"
    if primary == sqlite3.SQLITE_CORRUPT or "decode to UTF-8" in str(exc):
        short = truncation(path)
        what = (f"truncated: {short}" if short else "a stored text is not UTF-8" if "decode" in str(exc)
                else "the database image is malformed")
        return f"the episode store is corrupt ({what}); {MOVE_ASIDE}"
    if primary == sqlite3.SQLITE_FULL or (primary == sqlite3.SQLITE_IOERR and _no_space(path)):
        return "no space left on the device for the episode store; nothing was stored"
    if primary in (sqlite3.SQLITE_READONLY, sqlite3.SQLITE_CANTOPEN, sqlite3.SQLITE_PERM,
                   sqlite3.SQLITE_AUTH):
        cause = read_only_cause(path)
        if cause:
            return f"the episode store is read-only ({cause})"
        if not path.parent.exists():
            return "the store's directory does not exist"
    if primary in (sqlite3.SQLITE_BUSY, sqlite3.SQLITE_LOCKED):
        return f"the episode store is locked by {lock_holder(path)}"
    return f"cannot use the episode store: {exc}"
