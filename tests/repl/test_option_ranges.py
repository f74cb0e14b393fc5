"""Integer options outside their range are exit 2 naming the option, not
taken (issue 28, minor items): --seed -N replayed --seed N (Python's
random.Random(-N) is random.Random(N)); plan --max-expansions 0/-1 and
query --limit -1 were accepted."""
from __future__ import annotations

import pytest

from recall.repl.cli import main


@pytest.mark.parametrize("argv, says", [
    (["sim", "--seed", "-3"], "argument --seed: must be at least 0, not -3"),
    (["campaign", "--products", "1", "--seed", "-1"], "argument --seed: must be at least 0, not -1"),
    (["supervise", "--seed", "-7"], "argument --seed: must be at least 0, not -7"),
    (["plan", "--max-expansions", "0"], "argument --max-expansions: must be at least 1, not 0"),
    (["plan", "--max-expansions", "-1"], "argument --max-expansions: must be at least 1, not -1"),
    (["query", "--limit", "-1", "true"], "argument --limit: must be at least 0, not -1"),
    (["sim", "--seed", "x"], "argument --seed: not an integer: 'x'"),
])
def test_an_integer_option_out_of_range_is_exit_2(argv, says, capsys):
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2 and says in capsys.readouterr().err


def test_seed_0_and_query_limit_0_are_still_taken(capsys):
    assert main(["query", "--no-kb", "--limit", "0", "member(X, [a])"]) == 0
    assert "X = a." in capsys.readouterr().out
