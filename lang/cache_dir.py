"""The cache directory, checked, and its files, authenticated.

Every cache recall keeps (parsed texts and their clause code,
lang/parse_cache.py; their compiled clauses, lang/clause_cache.py; the
Lark grammar, lang/reader.py; ground tasks, kb/planning/task_cache.py;
the product check's markers) goes through this
module, the only one that turns cache bytes back into objects
(pickle.loads, marshal.loads):

  * Where: $XDG_CACHE_HOME/recall/parsed (default ~/.cache/recall/parsed);
    RECALL_CACHE_DIR names another directory; RECALL_NO_CACHE=1 turns the
    cache off. The directory is created with mode 0700.
  * Checked: it must be a directory owned by the current user and not
    group- or world-writable; otherwise recall runs without a cache, with
    one note on stderr. A directory that cannot be made or used (a file, a
    path under a file, too long a name, a read-only $HOME) is simply not
    used: no note, no error.
  * Authenticated: each file carries a MAC (keyed BLAKE2b, lang/digest.py)
    of its format line and payload under a per-user secret key (the file
    `key` in the directory, 32 random bytes, created with mode 0600 and
    O_EXCL, also for the subdirectories `tasks` and `checked`; refused
    unless it is a regular file of the user's with no group or other
    permission). The MAC is checked before any payload is unpickled or unmarshalled: a file
    whoever else wrote (a changed payload, a recomputed digest) is not
    trusted, it is rebuilt.
  * Written atomically: a temporary file in the same (checked) directory,
    renamed into place; the rename replaces a symlink planted at the path,
    it never writes through it, and a file is read with O_NOFOLLOW.
  * Kept within a budget: the first write of a process into a directory
    removes its oldest entries when they hold more than RECALL_CACHE_MAX_MB
    (default 1024 MB; lang/cache_trim.py).
"""
from __future__ import annotations

import os
import stat
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from .digest import SIZE, mac, same_digest

KEY_NAME = "key"
_KEY_BYTES = 32
_MAC = SIZE
_NOFOLLOW = getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0)     # no link, no wait on a FIFO
_noted: set[str] = set()
_keys: dict[tuple[str, int, int, int, int], bytes] = {}


def _note(where: Any, why: str) -> None:
    if str(where) in _noted:
        return
    _noted.add(str(where))
    print(f"recall: the cache directory {where} {why}; running without a cache "
          "(RECALL_CACHE_DIR names another directory, RECALL_NO_CACHE=1 turns the cache off)", file=sys.stderr)


def location() -> Path | None:
    """Where the cache would be (unchecked), or None when it is turned off."""
    if os.environ.get("RECALL_NO_CACHE", "") not in ("", "0"):
        return None
    explicit = os.environ.get("RECALL_CACHE_DIR")
    if explicit:
        return Path(explicit)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "recall" / "parsed"


def _unsafe(st: os.stat_result) -> str | None:
    """Why a directory's owner or mode makes it unfit for a cache, or None."""
    if not stat.S_ISDIR(st.st_mode):
        return "is not a directory"
    if hasattr(os, "getuid") and st.st_uid != os.getuid():
        return f"is owned by another user (uid {st.st_uid})"
    if st.st_mode & 0o022:
        return f"is group- or world-writable (mode {stat.S_IMODE(st.st_mode):o})"
    return None


def checked(path: Path) -> Path | None:
    """`path`, made (mode 0700) if missing, when it is a directory fit for a
    cache; None otherwise (with the note, once, when its owner or mode is wrong)."""
    try:
        os.makedirs(path, mode=0o700, exist_ok=True)
        st = os.stat(path)
    except (OSError, ValueError):
        return None
    why = _unsafe(st)
    if why is not None:
        _note(path, why)
        return None
    return path


def cache_dir() -> Path | None:
    """The checked cache directory, or None when the cache is off or unfit."""
    where = location()
    return None if where is None else checked(where)


def subdir(name: str) -> Path | None:
    """A checked directory `name` inside the cache directory, or None."""
    where = cache_dir()
    return None if where is None else checked(where / name)


def _secret(where: Path) -> bytes | None:
    """The per-user key of the cache directory `where` (made on first use), or None."""
    path = where / KEY_NAME
    for _ in range(3):
        try:
            fd = os.open(path, os.O_RDONLY | _NOFOLLOW)
        except FileNotFoundError:
            _make_key(where, path)
            continue
        except OSError as e:
            _note(where, f"has an unusable key file {path} ({e.strerror or e})")
            return None
        try:
            st = os.fstat(fd)
            memo = (str(path), st.st_ino, st.st_mtime_ns, st.st_mode, st.st_uid)
            if memo in _keys:
                return _keys[memo]
            if not stat.S_ISREG(st.st_mode) or (hasattr(os, "getuid") and st.st_uid != os.getuid()) \
                    or st.st_mode & 0o077:
                _note(where, f"has a key file {path} that is not the user's own with mode 0600")
                return None
            data = os.read(fd, _KEY_BYTES + 1)
        except OSError:
            return None
        finally:
            os.close(fd)
        if len(data) != _KEY_BYTES:
            _note(where, f"has a key file {path} of the wrong size")
            return None
        _keys[memo] = data
        return data
    return None


def _make_key(where: Path, path: Path) -> None:
    """Create the key file whole or not at all: written to a temporary file
    (mkstemp: O_EXCL, mode 0600), then linked to its name (which fails if
    another run made it first)."""
    import tempfile
    try:
        fd, tmp = tempfile.mkstemp(dir=where, prefix=".key-")
    except OSError:
        return
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(os.urandom(_KEY_BYTES))
        try:
            os.link(tmp, path)
        except FileExistsError:
            pass
        except OSError:                     # no hard links here: O_EXCL on the name itself
            try:
                fd2 = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | _NOFOLLOW, 0o600)
            except OSError:
                return
            with os.fdopen(fd2, "wb") as f:
                f.write(Path(tmp).read_bytes())
    except OSError:
        pass
    finally:
        try:
            os.unlink(tmp)
        except OSError:
            pass


def _key_for(path: Path) -> tuple[Path, bytes] | None:
    """The checked directory of the cache file `path` and the user's key (kept
    in the cache directory, for its subdirectories too), or None."""
    root = cache_dir()
    if root is None or root not in (path.parent, path.parent.parent):
        return None
    where = checked(path.parent)
    key = _secret(root) if where is not None else None
    return None if key is None else (where, key)


def _mac(key: bytes, fmt: bytes, payload: bytes | memoryview) -> bytes:
    return mac(key, fmt, payload)


def read_blob(path: Path) -> bytes | None:
    """The bytes of a cache file, or None (missing, unreadable, a symlink, not a regular file)."""
    try:
        fd = os.open(path, os.O_RDONLY | _NOFOLLOW)
    except (OSError, ValueError):
        return None
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            return None
        with os.fdopen(fd, "rb", closefd=False) as f:
            return f.read()
    except OSError:
        return None
    finally:
        os.close(fd)


def verify(blob: bytes | None, fmt: bytes, path: Path) -> bytes | None:
    """The payload of a cache file's bytes, if it has the format `fmt` and its
    MAC under the user's key (the directories checked); else None."""
    payload = _verified(blob, fmt, path)
    return None if payload is None else bytes(payload)


def _verified(blob: bytes | None, fmt: bytes, path: Path) -> memoryview | None:
    """verify() without copying the payload (tens of MB for a fact file's parse)."""
    if blob is None or not blob.startswith(fmt) or len(blob) < len(fmt) + _MAC:
        return None
    found = _key_for(path)
    if found is None:
        return None
    key = found[1]
    found_mac, payload = blob[len(fmt):len(fmt) + _MAC], memoryview(blob)[len(fmt) + _MAC:]
    return payload if same_digest(found_mac, _mac(key, fmt, payload)) else None


def read_entry(path: Path, fmt: bytes) -> tuple[bool, bytes | None]:
    """(whether a file is there, its authenticated payload or None). A
    symlink, a FIFO or anything else planted at the path is there (and never
    read): its reader says so and writes the entry anew."""
    blob = read_blob(path)
    return blob is not None or _planted(path), verify(blob, fmt, path)


def _planted(path: Path) -> bool:
    """Whether something other than a regular file is at `path` (a regular
    file there now was renamed into place by a concurrent run after the read
    found none: not planted)."""
    try:
        return not stat.S_ISREG(os.lstat(path).st_mode)
    except (OSError, ValueError):
        return False


def load_pickle(path: Path, fmt: bytes, allowed: dict[tuple[str, str], Any] | None = None) -> tuple[bool, Any]:
    """(whether a file is there, the object pickled in it or None): unpickled
    only once its MAC is verified; with `allowed`, the pickle may name only
    those classes and functions ((module, name) -> the object), any other
    makes it unreadable (None)."""
    import pickle
    if allowed is None:
        return _load_verified(path, fmt, pickle.loads)

    class Restricted(pickle.Unpickler):
        def find_class(self, module: str, name: str) -> Any:
            found = allowed.get((module, name))
            if found is None:
                raise pickle.UnpicklingError(f"{module}.{name} is not allowed here")
            return found

    import io
    return _load_verified(path, fmt, lambda payload: Restricted(io.BytesIO(payload)).load())


def load_marshal(path: Path, fmt: bytes) -> tuple[bool, Any]:
    """(whether a file is there, the marshalled object or None): unmarshalled
    only once its MAC is verified."""
    import marshal
    return _load_verified(path, fmt, marshal.loads)


def _load_verified(path: Path, fmt: bytes, loads: Callable[[bytes], Any]) -> tuple[bool, Any]:
    blob = read_blob(path)
    there, payload = blob is not None or _planted(path), _verified(blob, fmt, path)
    if payload is None:
        return there, None
    try:
        return there, loads(payload)
    except Exception:
        return there, None


def write_entry(path: Path, fmt: bytes, payload: bytes) -> str | None:
    """Write a cache file (format line, MAC, payload) atomically in its
    checked directory; an unusable cache is not an error. Returns why the
    file could not be written (its directory or key unusable, a failed
    write), or None when it was."""
    found = _key_for(path)
    if found is None:
        return "no usable cache directory or key"
    where, key = found
    import tempfile
    try:
        fd, tmp = tempfile.mkstemp(dir=where, prefix=".tmp-", suffix=".part")
    except OSError as e:
        return e.strerror or str(e)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(fmt + _mac(key, fmt, payload) + payload)
        os.replace(tmp, path)         # replaces a link planted at `path`, never writes through it
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if not isinstance(exc, OSError):
            raise
        return exc.strerror or str(exc)
    from .cache_trim import trim_once
    trim_once(where, path, KEY_NAME)
    return None
