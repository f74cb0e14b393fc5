"""A cache directory is kept within its budget (lang.cache_trim): the
oldest entries go first, never the key, the entry just written, a
subdirectory or a write in progress; a write through cache_dir trims once
per process and directory."""
import os
import time

import pytest

from recall.lang import cache_dir, cache_trim


def entry(where, name, size, age):
    p = where / name
    p.write_bytes(b"x" * size)
    t = time.time() - age
    os.utime(p, (t, t))
    return p


def test_the_oldest_go_until_a_quarter_of_the_budget_is_free(tmp_path):
    for i in range(10):                                   # e0 the oldest
        entry(tmp_path, f"e{i}.bin", 100, age=1000 - i)
    key = entry(tmp_path, "key", 32, age=5000)
    (tmp_path / "tasks").mkdir()
    kept = entry(tmp_path, "new.bin", 100, age=0)
    removed = cache_trim.trim(tmp_path, kept, "key", limit=800)
    assert removed == ["e0.bin", "e1.bin", "e2.bin", "e3.bin"]     # 1000 -> 600 <= 3/4 of 800
    left = sorted(p.name for p in tmp_path.iterdir())
    assert left == ["e4.bin", "e5.bin", "e6.bin", "e7.bin", "e8.bin", "e9.bin", "key", "new.bin", "tasks"]
    assert key.exists() and kept.exists()


def test_within_the_budget_nothing_goes_and_zero_turns_it_off(tmp_path):
    for i in range(4):
        entry(tmp_path, f"e{i}.bin", 100, age=i)
    assert cache_trim.trim(tmp_path, tmp_path / "none", "key", limit=400) == []
    assert cache_trim.trim(tmp_path, tmp_path / "none", "key", limit=0) == []
    assert len(list(tmp_path.iterdir())) == 4


def test_a_write_in_progress_stays_unless_a_crash_left_it_long_ago(tmp_path):
    fresh = entry(tmp_path, ".tmp-abc.part", 10, age=10)
    stale = entry(tmp_path, ".tmp-old.part", 10, age=2 * cache_trim.STALE_PART_SECONDS)
    assert cache_trim.trim(tmp_path, tmp_path / "none", "key", limit=1 << 20) == [".tmp-old.part"]
    assert fresh.exists() and not stale.exists()


@pytest.mark.parametrize("value, want", [("", 1024 << 20), ("3", 3 << 20), ("0", 0), ("lots", 1024 << 20),
                                         ("-1", 1024 << 20)])
def test_the_budget_comes_from_the_environment(monkeypatch, capsys, value, want):
    monkeypatch.setenv(cache_trim.BUDGET_ENV, value)
    monkeypatch.setattr(cache_trim, "_noted", set())
    assert cache_trim.budget() == want
    err = capsys.readouterr().err
    assert (cache_trim.BUDGET_ENV in err) == (value in ("lots", "-1"))


def test_writing_an_entry_trims_its_directory_once(tmp_path, monkeypatch):
    where = tmp_path / "cache"
    monkeypatch.setenv("RECALL_CACHE_DIR", str(where))
    monkeypatch.delenv("RECALL_NO_CACHE", raising=False)
    monkeypatch.setenv(cache_trim.BUDGET_ENV, "1")                # 1 MB
    monkeypatch.setattr(cache_trim, "_trimmed", set())
    d = cache_dir.cache_dir()
    assert cache_dir.write_entry(d / "a.bin", b"fmt\n", b"a" * 700_000) is None
    os.utime(d / "a.bin", (time.time() - 100, time.time() - 100))
    assert cache_dir.write_entry(d / "b.bin", b"fmt\n", b"b" * 700_000) is None    # trimmed already: stays
    assert (d / "a.bin").exists()
    monkeypatch.setattr(cache_trim, "_trimmed", set())           # a new process
    assert cache_dir.write_entry(d / "c.bin", b"fmt\n", b"c" * 10) is None
    assert not (d / "a.bin").exists() and (d / "b.bin").exists() and (d / "c.bin").exists()
    assert (d / cache_dir.KEY_NAME).exists()
    assert cache_dir.read_entry(d / "b.bin", b"fmt\n")[1] == b"b" * 700_000
