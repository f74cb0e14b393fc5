"""`--operator scripted` when no shipped demonstration fits says why (issue
27): the README's Fig. 4 fault in the planner's plan order, where the Fig. 5
demonstration's step 4 does not apply, and a failure no demonstration is for."""
from __future__ import annotations

import json

import pytest

from recall.repl.cli import main


@pytest.mark.parametrize("fault, why", [
    ("defective:sp1@cb1", "the operator gave no recovery: no demonstration fits: fig5_replace_side_plate: "
                          "step 4 disassemble(scara,gp_3,peg_o2,peg2,spacer_peg,cranfield,fix_1) does not apply"),
    ("defective:sft1@lv1", "the operator gave no recovery: no demonstration is for "
                           "assemble(scara,gp_2,lv_o1,lv1,lever,cranfield,fix_1) with "
                           "defective_assembly(sft_o1,sft1,cranfield,fix_1)"),
])
def test_no_demonstration_fits_and_the_run_says_why(tmp_path, capsys, fault, why):
    assert main(["supervise", "--fault", fault, "--operator", "scripted", "--store", str(tmp_path / "s.sqlite"),
                 "--json"]) == 4
    data = json.loads(capsys.readouterr().out)
    assert not data["completed"] and why in data["stopped"]
    assert data["failures"][-1]["message"].startswith("the operator gave no recovery: ")
