"""The digests behind the caches: content keys and the MAC that
authenticates an entry, both BLAKE2b (keyed, for the MAC: BLAKE2 is a MAC
by design, RFC 7693, no HMAC construction needed).

Not through `hashlib`/`hmac`: importing either loads OpenSSL's libcrypto,
3.6 ms of the 80 ms `recall query true` may take, for digests that
CPython's own BLAKE2 module computes as fast. `hashlib.blake2b` is that
module's type (hashlib prefers it to OpenSSL's); the fallbacks are for an
interpreter built without it.
"""
from __future__ import annotations

try:
    from _blake2 import blake2b
except ImportError:                      # pragma: no cover - CPython always builds it
    from hashlib import blake2b
try:
    from _operator import _compare_digest as same_digest  # what hmac.compare_digest is
except ImportError:                      # pragma: no cover
    from hmac import compare_digest as same_digest

SIZE = 32                                # bytes: a key's hex is 64 characters


def content_hash(data: bytes = b"") -> blake2b:
    """A hash object of `data` (update it with more): keys of cache entries."""
    return blake2b(data, digest_size=SIZE)


def mac(key: bytes, *parts: bytes | memoryview) -> bytes:
    """The MAC of `parts` under `key` (at most 64 bytes)."""
    h = blake2b(key=key, digest_size=SIZE)
    for part in parts:
        h.update(part)
    return h.digest()


__all__ = ["SIZE", "content_hash", "mac", "same_digest"]
