"""The fuzz suite's shared files and environment."""
from __future__ import annotations

import pytest

from .inputs import make_files


@pytest.fixture(scope="session")
def files(tmp_path_factory):
    return make_files(tmp_path_factory.mktemp("fuzz-files"))


@pytest.fixture(scope="session")
def sandbox(tmp_path_factory):
    """Where the commands run: their cwd, episode store, history and cache."""
    home = tmp_path_factory.mktemp("fuzz-home")
    (home / "work").mkdir()
    return {"cwd": str(home / "work"),
            "env": {"RECALL_STORE": str(home / "episodes.sqlite"), "XDG_DATA_HOME": str(home / "data"),
                    "XDG_CACHE_HOME": str(home / "cache"), "RECALL_STORE_TIMEOUT": "2",
                    "NO_COLOR": "1"}}
