"""The campaign's plot: the learning curve and the recovery time per product."""
from pathlib import Path
from types import SimpleNamespace as NS

import pytest

from recall.repl.cmd_campaign import learning_curve, plot_learning_curve, recovery_times


def report():
    def product(index, *failures):
        return NS(index=index, interventions=sum(f.recovered_by in ("operator", "planner") for f in failures),
                  result=NS(failures=list(failures)))
    f = lambda by, secs: NS(recovered_by=by, recovery_seconds=secs)
    products = [product(1, f("planner", 2.0)), product(2), product(3, f("episode", 0.05), f("none", 9.0)),
                product(4, f("episode", 0.04), f("search", 1.5))]
    return NS(products=products, families=lambda: {("assemble", "defective_assembly"): []})


def test_recovery_times_by_who_recovered():
    times = recovery_times(report())
    assert times == {"planner": ([1], [2.0]), "episode": ([3, 4], [0.05, 0.04]), "search": ([4], [1.5])}


def test_the_curve_counts_interventions_and_episodes():
    assert learning_curve(report()) == ([1, 2, 3, 4], [1, 1, 1, 1], [0, 0, 1, 2])


def test_the_plot_has_both_panels(tmp_path, monkeypatch):
    import matplotlib.figure
    saved = []
    real = matplotlib.figure.Figure.savefig
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig",
                        lambda fig, path, **kw: (saved.append(fig), real(fig, path, **kw)))
    out = tmp_path / "curve.png"
    plot_learning_curve(report(), str(out))
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    curve, times = saved[0].axes
    assert times.get_ylabel() == "recovery time (s)"
    assert sorted(t.get_text() for t in times.get_legend().get_texts()) == [
        "recovered by episode", "recovered by planner", "recovered by search"]
    assert all(float(t).is_integer() for t in curve.get_yticks())


def test_the_plot_is_written_by_rename_never_through_a_link(tmp_path):
    """A symlink planted at the --plot path after the check is replaced, not
    written through: its target is untouched (issue 28)."""
    target = tmp_path / "precious.txt"
    target.write_bytes(b"precious\n")
    out = tmp_path / "curve.png"
    out.symlink_to(target)
    plot_learning_curve(report(), str(out))
    assert target.read_bytes() == b"precious\n"
    assert not out.is_symlink() and out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["curve.png", "precious.txt"]     # no temporary left


def test_a_failed_plot_write_leaves_the_old_file(tmp_path, monkeypatch):
    import matplotlib.figure
    out = tmp_path / "curve.png"
    out.write_bytes(b"old")

    def fail(fig, path, **kw):
        Path(path).write_bytes(b"half")
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", fail)
    with pytest.raises(OSError):
        plot_learning_curve(report(), str(out))
    assert out.read_bytes() == b"old" and [p.name for p in tmp_path.iterdir()] == ["curve.png"]
