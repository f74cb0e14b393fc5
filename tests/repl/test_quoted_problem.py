"""A product whose name needs quotes ('my plug', 'Plug-2') is selected with
--problem, typed as the shell gives it (my plug) or as the kb writes it
('my plug'), on every command that takes --problem (issue 28); an unknown
name is exit 2 listing the known problems, quoted as the kb writes them."""
from __future__ import annotations

import json

import pytest

from recall.repl.cli import main
from tests.repl.product_support import renamed_gearbox


def quoted_product(tmp_path, name: str) -> list[str]:
    """The shipped gear-box under the name `name` (a quoted atom), its components renamed."""
    return renamed_gearbox(tmp_path, name, "q")


@pytest.mark.parametrize("atom, given", [("'my plug'", "my plug"), ("'Plug-2'", "'Plug-2'")])
def test_plan_sim_supervise_campaign_select_a_quoted_product(tmp_path, capsys, atom, given):
    kb = quoted_product(tmp_path, atom)
    assert main(["plan", *kb, "--problem", given, "--json"]) == 0
    plan = json.loads(capsys.readouterr().out)["plan"]
    assert plan and any("x_hs1" in op for op in plan)
    assert main(["sim", *kb, "--problem", given, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["final"]["completed"]
    assert main(["supervise", *kb, "--problem", given, "--operator", "none", "--json",
                 "--store", str(tmp_path / "s.sqlite")]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["completed"] and data["problem"] == atom.strip("'")
    assert main(["campaign", *kb, "--problem", given, "--products", "1", "--json",
                 "--store", str(tmp_path / "c.sqlite")]) == 0
    assert json.loads(capsys.readouterr().out)["completed"] == 1


def test_an_unknown_name_lists_the_known_ones_quoted(tmp_path, capsys):
    kb = quoted_product(tmp_path, "'my plug'")
    for cmd in (["plan"], ["sim"], ["supervise", "--operator", "none"], ["campaign", "--products", "1"]):
        store = tmp_path / "s.sqlite"
        code = main([*cmd, *kb, "--problem", "my plugs", "--store", str(store)] if cmd[0] in ("supervise", "campaign")
                    else [*cmd, *kb, "--problem", "my plugs"])
        err = capsys.readouterr().err
        assert code == 2 and "'my plugs'" in err and "cranfield, gearbox, 'my plug')" in err, (cmd, err)
        assert not store.exists()
