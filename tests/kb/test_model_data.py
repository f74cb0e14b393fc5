"""The diagnosis model and envelope files are data (issue 28): parsed, never
run. A directive, a rule, a fact of another predicate or a frame demon is
refused with file:line (exit 2 from `recall diagnose eval`), before anything
of the file is called; the shipped files read exactly as consulted."""
import subprocess
import sys
from pathlib import Path

import pytest

from recall.kb.diagnosis import ENVELOPE_FILE, MODEL_FILE, DiagnosisError, Envelope, MonitorError, load_envelope
from recall.kb.diagnosis.diagnoser import TreeModel, load_model
from recall.lang import Engine

ROOT = Path(__file__).parents[2]


def recall(*args, timeout=120):
    return subprocess.run([sys.executable, "-m", "recall.repl.cli", *args], capture_output=True, text=True,
                          timeout=timeout, cwd=ROOT)


def _with(tmp_path, shipped, name, extra):
    p = tmp_path / f"{name}.kb"
    p.write_text(shipped.read_text() + "\n" + extra)
    return p, shipped.read_text().count("\n") + 2


CASES = {
    "halt": (":- halt(3).\n", "directive"),
    "loop": (":- repeat, fail.\n", "directive"),
    "query": ("?- halt(3).\n", "directive"),
    "init": (":- initialization(halt(3)).\n", "directive"),
    "rule": ("foo :- halt(3).\n", "rule"),
    "own_rule": ("diagnosis_feature(99, x) :- halt(3).\n", "rule"),
    "other": ("declare_fluent(levitating/1).\n", "only facts of"),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_code_in_a_model_or_envelope_is_refused_never_run(tmp_path, name):
    extra, what = CASES[name]
    model, line = _with(tmp_path, MODEL_FILE, "m_" + name, extra)
    with pytest.raises(DiagnosisError, match=f"{model}:{line}: .*{what}"):
        load_model(model)
    envelope, line = _with(tmp_path, ENVELOPE_FILE, "e_" + name, extra.replace("diagnosis_feature", "ft_envelope"))
    with pytest.raises(MonitorError, match=f"{envelope}:{line}: .*{what}"):
        load_envelope(Engine(), envelope)


def test_a_frame_demon_in_a_model_is_refused(tmp_path):
    model, line = _with(tmp_path, MODEL_FILE, "demon", "Frame: dnode_0 {\nif_needed(root): halt\n}\n")
    with pytest.raises(DiagnosisError, match=f"{model}:{line}: slot if_needed\\(root\\)"):
        load_model(model)


def test_a_directive_that_writes_a_file_does_not_run(tmp_path):
    target = tmp_path / "planted.txt"
    directive = f":- open('{target}', write, S), write(S, x), close(S).\n"
    model, line = _with(tmp_path, MODEL_FILE, "writer", directive)
    with pytest.raises(DiagnosisError, match="directive"):
        load_model(model)
    envelope, _ = _with(tmp_path, ENVELOPE_FILE, "writer_env", directive)
    with pytest.raises(MonitorError, match="directive"):
        load_envelope(Engine(), envelope)
    assert not target.exists()


@pytest.mark.parametrize("which", ["--model", "--envelope"])
def test_diagnose_eval_refuses_code_with_exit_2(tmp_path, which):
    target = tmp_path / "planted.txt"
    shipped = MODEL_FILE if which == "--model" else ENVELOPE_FILE
    path, line = _with(tmp_path, shipped, "bad", f":- open('{target}', write, S), close(S), halt(3).\n")
    r = recall("diagnose", "eval", which, str(path), "--examples", "1")
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert f"{path}:{line}: a directive" in r.stderr and "Traceback" not in r.stderr
    assert not target.exists()
    rule, line = _with(tmp_path, shipped, "rule", "ft_envelope(a, b, c, [], []) :- halt(3).\n")
    r = recall("diagnose", "eval", which, str(rule), "--examples", "1")
    assert r.returncode == 2 and f"{rule}:{line}: a rule" in r.stderr, r.stderr


def test_shipped_model_and_envelope_read_as_data_equal_consulted():
    from recall.lang.frames import frame_store
    data, code = Engine(), Engine()
    got = load_model(MODEL_FILE, data)
    code.consult_file(str(MODEL_FILE))
    want = TreeModel.from_engine(code, str(MODEL_FILE))
    assert got.features == want.features and got.info == want.info
    assert [vars(n) for n in got.nodes] == [vars(n) for n in want.nodes]
    assert data.loaded_files == code.loaded_files
    fd, fc = frame_store(data).frames, frame_store(code).frames
    assert sorted(fd) == sorted(fc) and all(fd[k].slots.keys() == fc[k].slots.keys() for k in fd)
    data, code = Engine(), Engine()
    code.consult_file(str(ENVELOPE_FILE))
    assert load_envelope(data).bands == Envelope.from_engine(code).bands
    assert data.loaded_files == code.loaded_files


ODD_MODELS = {
    "atom id": ("diagnosis_node(a, leaf(x, 1.0, 3)).\n", "the id is not an integer"),
    "var id": ("diagnosis_node(X, Y).\n", "the id is not an integer"),
    "huge id": ("diagnosis_node(99999999999, leaf(a, 1.0, 3)).\n", "ids are not 0..19"),
    "negative id": ("diagnosis_node(-1, leaf(a, 1.0, 3)).\n", "ids are not 0..19"),
    "var feature": ("diagnosis_feature(X, y).\n", "the index is not an integer"),
}


@pytest.mark.parametrize("name", sorted(ODD_MODELS))
def test_odd_ids_in_a_model_are_a_diagnosis_error(tmp_path, name):
    """Found by tests/fuzz/test_data_fuzz.py: a TypeError, or a list of 10^11 nodes."""
    extra, what = ODD_MODELS[name]
    model, _ = _with(tmp_path, MODEL_FILE, "odd", extra)
    with pytest.raises(DiagnosisError, match=f"{model}: .*{what}"):
        load_model(model)


def test_a_cycle_in_the_tree_is_refused(tmp_path):
    """A child must come after its parent: the walk down the tree ends."""
    model = tmp_path / "cycle.kb"
    model.write_text(MODEL_FILE.read_text().replace("diagnosis_node(0, split(tx_peak, 0.04491342790424824, 1, 16)).",
                                                    "diagnosis_node(0, split(tx_peak, 0.5, 0, 16))."))
    with pytest.raises(DiagnosisError, match="bad threshold or child"):
        load_model(model)


@pytest.mark.parametrize("band", ["[1, 2, 3, 4, 5, 6], [a, b, c, d, e, f]", "[1, 2, 3, 4, 5, 6], [1, 2, 3, 4, 5, X]"])
def test_an_envelope_band_that_is_not_numbers_names_the_file(tmp_path, band):
    path = tmp_path / "env.kb"
    path.write_text(f"ft_envelope(a, b, c, {band}).\n")
    with pytest.raises(MonitorError, match=f"{path}: ft_envelope.*expected two lists of 6 numbers"):
        load_envelope(Engine(), path)
