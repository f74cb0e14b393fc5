"""The caches' digests (lang.digest) are BLAKE2b's: the MAC is keyed
BLAKE2b, as hashlib computes it, and depends on the key and on every part."""
import hashlib

from hypothesis import given
from hypothesis import strategies as st

from recall.lang.digest import SIZE, content_hash, mac, same_digest

keys = st.binary(min_size=1, max_size=64)
parts = st.lists(st.binary(max_size=200), max_size=4)


@given(keys, parts)
def test_the_mac_is_keyed_blake2b_of_the_parts_joined(key, chunks):
    want = hashlib.blake2b(b"".join(chunks), key=key, digest_size=SIZE).digest()
    assert mac(key, *chunks) == want
    assert same_digest(mac(key, *chunks), want)


@given(keys, keys, st.binary(max_size=200))
def test_another_key_gives_another_mac(k1, k2, data):
    if k1 != k2:
        assert not same_digest(mac(k1, data), mac(k2, data))


def test_a_content_hash_is_unkeyed_blake2b_and_grows_by_update():
    h = content_hash(b"ab")
    h.update(b"c")
    assert h.hexdigest() == hashlib.blake2b(b"abc", digest_size=SIZE).hexdigest()
    assert len(h.hexdigest()) == 2 * SIZE
