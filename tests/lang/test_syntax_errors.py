"""Syntax errors: location, the line, a caret, what was expected; nothing half-loaded."""
import pytest

from recall.lang import Engine, PrologSyntaxError
from recall.lang.reader import read_items


def error_for(text: str, source: str = "bad.kb") -> PrologSyntaxError:
    with pytest.raises(PrologSyntaxError) as info:
        read_items(text, source)
    return info.value


def test_message_has_file_line_column_caret_and_expected():
    err = error_for("ok(1).\nfoo(a, b.\n")
    text = str(err)
    assert text.startswith("bad.kb:2:9: syntax error:")
    lines = text.splitlines()
    assert lines[1].strip() == "foo(a, b."
    assert lines[2].index("^") == lines[1].index("b.") + 1
    assert "expected:" in lines[3] and "')'" in lines[3]


def test_operator_expected():
    err = error_for("p :- a b.\n")
    assert (err.line, err.column) == (1, 8)
    assert "operator expected" in err.message


def test_missing_final_period():
    err = error_for("p :- q\n")
    assert "missing '.'" in err.message
    assert err.line == 1


def test_unterminated_quote_and_illegal_escape():
    assert "unterminated" in error_for("x('abc).\n").message
    assert "escape" in error_for("x('a\\qb').\n").message


def test_file_with_error_loads_nothing(tmp_path):
    path = tmp_path / "half.pl"
    path.write_text(":- op(700, xfx, ===>).\ngood(1).\ngood(2).\nbad(.\n")
    e = Engine()
    with pytest.raises(PrologSyntaxError) as info:
        e.consult_file(str(path))
    assert str(info.value).startswith(f"{path}:4:5:")
    assert ("good", 1) not in e.preds
    assert "===>" not in e.ops.infix          # the op/3 directive did not take effect either


def test_state_unchanged_after_bad_reconsult(tmp_path):
    path = tmp_path / "kb.pl"
    path.write_text("v(1).\n")
    e = Engine()
    e.consult_file(str(path))
    path.write_text("v(2).\nv(3\n")
    with pytest.raises(PrologSyntaxError):
        e.consult_file(str(path))
    assert [s["X"] for s in e.solve_text("v(X)")] == [1]


def test_fig2_parses_verbatim():
    from pathlib import Path
    text = (Path(__file__).parents[1] / "data" / "fig2_assemble_component.kb").read_text()
    (frame,) = read_items(text, "fig2")
    assert frame.name == "assemble_component"
    assert [str(k.name) for k, _, _ in frame.slots] == ["isa", "op_cost", "op_functionality", "get_op_expansion"]


def test_empty_list_and_braces_may_hold_layout_and_comments():
    (a, b) = read_items("x([% Info:\n ]).\ny({ /* none */ }).\n")
    from recall.lang.terms import NIL, Atom
    assert a.term.args[0] is NIL and b.term.args[0] is Atom("{}")
