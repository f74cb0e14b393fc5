"""The product check run as the kb loads: an inconsistent precedence graph, a
component without a mate, a place the arm cannot reach -- each a clear error
naming the fact and its file:line, exit 2 from `recall plan`, `recall sim`,
`recall supervise` (and `recall campaign`), nothing run and no store made."""
from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from recall.kb import KB_DIR
from recall.kb.product_check import ProductError, check, problems
from recall.lang import Engine
from recall.repl.cli import main

CYCLE = """\
product_fixture(widget, fix_1).
mate(widget, w1, side_plate, pose(0.0, 0.0, 0.0, 0.0), [], [w2]).
mate(widget, w2, spacer_peg, pose(0.0, 0.0, 0.0, 0.002), [w1, w3], [w3]).
mate(widget, w3, spacer_peg, pose(0.0, 0.0, 0.0, 0.002), [w2], [w2]).
problem(widget, widget).
"""
UNMATED = """\
product_fixture(widget, fix_1).
mate(widget, w1, side_plate, pose(0.0, 0.0, 0.0, 0.0), [], [w2]).
mate(widget, w2, spacer_peg, pose(0.0, 0.0, 0.0, 0.002), [w1], []).
component_contacts(w1, [w2]).
component_contacts(w2, [w1, w9]).
problem(widget, widget).
"""
UNREACHABLE = """\
feeder(feeder_far).
feeder_pose(feeder_far, 0.38, 0.30, 0.0).
feeder_part(feeder_far, side_plate).
"""
CASES = {"cycle": (CYCLE, 3, "precedence cycle in product widget: w2 -> w3 -> w2"),
         "unmated": (UNMATED, 5, "component w9 (a contact of w2) has no mate/6 fact"),
         "unreachable": (UNREACHABLE, 2, "feeder feeder_far at (0.380, 0.300): out of the reach of scara")}


def write(tmp_path: Path, name: str) -> tuple[Path, str]:
    text, line, message = CASES[name]
    path = tmp_path / f"{name}.kb"
    path.write_text(text)
    return path, f"{path}:{line}: {message}"


def test_the_shipped_products_pass_the_check():
    from recall.kb.load import load_engine
    assert problems(load_engine()) == []


@pytest.mark.parametrize("name", sorted(CASES))
@pytest.mark.parametrize("command", [["plan"], ["sim"], ["supervise", "--operator", "none"],
                                     ["campaign", "--products", "1"]])
def test_a_bad_product_is_exit_2_naming_the_fact_and_its_line(tmp_path, capsys, name, command):
    path, want = write(tmp_path, name)
    store = tmp_path / "episodes.sqlite"
    extra = ["--store", str(store)] if command[0] in ("supervise", "campaign") else []
    code = main(command + ["--kb", str(path)] + extra)
    err = capsys.readouterr().err
    assert code == 2
    assert want in err and "Traceback" not in err
    assert not store.exists()


CELL = ("vocabulary.kb", "taxonomy.kb", "cell.kb", "cell_layout.kb", "products/cranfield.kb", "product_checks.kb")


def checked(text: str) -> list[str]:
    """The problems of a product written alone with the cell's layout."""
    e = Engine()
    for name in CELL:
        e.consult_file(str(KB_DIR / name))
    e.consult_text(text, source="product.kb")
    return [p.text() for p in problems(e)]


def test_a_component_listed_before_one_it_needs():
    got = checked("mate(w, a, side_plate, pose(0.0, 0.0, 0.0, 0.0), [b], []).\n"
                  "mate(w, b, side_plate, pose(0.0, 0.0, 0.0, 0.0), [], [a]).\n")
    assert got == ["product.kb:1: mate/6 of product w lists a before b, which it needs: "
                   "list every component after the ones in its Prev"]


def test_next_lists_must_be_the_inverse_of_prev():
    got = checked("mate(w, a, side_plate, pose(0.0, 0.0, 0.0, 0.0), [], []).\n"
                  "mate(w, b, side_plate, pose(0.0, 0.0, 0.0, 0.0), [a], []).\n")
    assert got == ["product.kb:1: b needs a first, but the Next list of a lacks b (Next is the inverse of Prev)"]


def test_a_laid_out_product_needs_a_mate_pose_for_every_component():
    got = checked("product_fixture(w, fix_1).\n"
                  "mate(w, a, side_plate, pose(0.0, 0.0, 0.0, 0.0), [], []).\n"
                  "mate(w, b, side_plate, pose(0.0, 0.0, 0.0, 0.0), [], []).\n"
                  "mate_pose(w, a, side_plate, 0.0, 0.0, 0.0, 0.0, 0.004).\n")
    assert got == ["product.kb:3: component b of product w has no mate pose (mate_pose/8): the cell cannot place it"]


def test_a_place_inside_the_reach_but_beyond_the_elbow_limit():
    # 0.08 m from the shoulder: within |l1 - l2|..l1 + l2, but the elbow would
    # have to fold further than its 2.53 rad
    got = checked("table_spot(ts_near, 0.08, 0.0).\n")
    assert got == ["product.kb:1: table spot ts_near at (0.080, 0.000): scara reaches it only beyond its joint limits"]


def test_a_mate_pose_out_of_reach_in_its_fixture():
    got = checked("product_fixture(w, fix_1).\n"
                  "mate(w, a, side_plate, pose(0.0, 0.2, 0.0, 0.0), [], []).\n"
                  "mate_pose(w, a, side_plate, 0.0, 0.2, 0.0, 0.0, 0.004).\n")
    assert len(got) == 1 and got[0].startswith("product.kb:3: mate pose of a in fixture fix_1 at (0.000, 0.440)")


def test_product_error_names_the_first_problem_and_counts_the_rest():
    e = Engine()
    for name in CELL:
        e.consult_file(str(KB_DIR / name))
    e.consult_text(CYCLE + "component_contacts(w1, [w9]).\n", source="p.kb")
    with pytest.raises(ProductError) as err:
        check(e)
    assert str(err.value).startswith("p.kb:3: precedence cycle") and "more problem" in str(err.value)


@st.composite
def dags(draw):
    n = draw(st.integers(2, 6))
    edges = {(i, j) for j in range(n) for i in range(j) if draw(st.booleans())}
    return n, edges


def product_text(n: int, edges: set[tuple[int, int]]) -> str:
    """Components c0..c{n-1} in index order; (i, j): c_j needs c_i."""
    lines = []
    for k in range(n):
        prev = [f"c{i}" for i, j in sorted(edges) if j == k]
        nxt = [f"c{j}" for i, j in sorted(edges) if i == k]
        lines.append(f"mate(w, c{k}, side_plate, pose(0.0, 0.0, 0.0, 0.0), [{', '.join(prev)}], [{', '.join(nxt)}]).")
    return "\n".join(lines) + "\n"


@settings(max_examples=25, deadline=None)
@given(dags())
def test_an_acyclic_precedence_graph_in_order_passes_and_a_back_edge_is_a_cycle(graph):
    n, edges = graph
    assert checked(product_text(n, edges)) == []
    i, j = 0, n - 1                      # c0 now also needs c{n-1}: with a path c0 ... c{n-1}, a cycle
    path = edges | {(k, k + 1) for k in range(n - 1)}
    got = checked(product_text(n, path | {(j, i)}))
    assert got and "precedence cycle in product w" in got[0]


# ---------------------------------------------------------------------------
# a kb that passed is remembered by its files' contents

def _files(tmp_path, text):
    from recall.kb import default_kb_files
    extra = tmp_path / "extra.kb"
    extra.write_text(text)
    return list(default_kb_files()) + [str(extra)]


@pytest.fixture
def checked_once(tmp_path, monkeypatch):
    """A kb loaded (and checked) once; then every product check is counted."""
    import recall.kb.product_check as pc
    from recall.kb.load import load_engine
    monkeypatch.setenv("RECALL_CACHE_DIR", str(tmp_path / "cache"))
    files = _files(tmp_path, "spare_note(one).\n")
    load_engine(base=files)
    calls = []
    monkeypatch.setattr(pc, "problems", lambda e: calls.append(1) or [])
    return files, calls


def test_a_kb_that_passed_is_not_checked_again(checked_once):
    from recall.kb.load import load_engine
    files, calls = checked_once
    load_engine(base=files)
    assert calls == []
    # another content is another kb: checked
    Path(files[-1]).write_text("spare_note(two).\n")
    load_engine(base=files)
    assert calls == [1]


def test_a_situation_file_does_not_change_what_was_checked(checked_once, tmp_path):
    from recall.kb.load import load_engine
    files, calls = checked_once
    situation = tmp_path / "s.kb"
    situation.write_text("failure_situation(s, cranfield, defective_part(x), feed_part(a, b, c)).\n")
    load_engine([str(situation)], base=files)
    assert calls == []


def test_a_bad_kb_is_never_remembered_and_a_corrupt_mark_is_not_trusted(tmp_path, monkeypatch):
    import recall.kb.product_check as pc
    from recall.kb.load import load_engine
    monkeypatch.setenv("RECALL_CACHE_DIR", str(tmp_path / "cache"))
    files = _files(tmp_path, CYCLE)
    for _ in range(2):
        with pytest.raises(ProductError):
            load_engine(base=files)
    assert not (tmp_path / "cache" / "checked").exists() or not any((tmp_path / "cache" / "checked").iterdir())
    files = _files(tmp_path, "spare_note(one).\n")
    load_engine(base=files)
    (mark,) = (tmp_path / "cache" / "checked").iterdir()
    mark.write_bytes(b"garbage")
    calls = []
    monkeypatch.setattr(pc, "problems", lambda e: calls.append(1) or [])
    load_engine(base=files)
    assert calls == [1]


# --- the mistakes of a product written from the tutorial: a broken copy of the
# shipped gear-box (its product and problem renamed, so that it loads beside it)
def gearbox_copy() -> str:
    import re
    text = (KB_DIR / "products" / "gearbox.kb").read_text()
    text = text[text.index("% --- the product ---"):]
    text = re.sub(r"\bgearbox\b", "gbx", text)
    return re.sub(r"\b(hs1|sh1|sh2|gr1|gr2|cv1|sc[1-4])\b", r"x_\1", text)


def line_of(text: str, fragment: str) -> int:
    return next(i for i, ln in enumerate(text.splitlines(), 1) if fragment in ln)


def broken(name: str) -> tuple[str, str, str]:
    """(file text, a fragment of the line named, the message) of one mistake."""
    import re
    g = gearbox_copy()
    if name == "part type typo":
        return (g.replace("mate(gbx, x_gr1, pinion,", "mate(gbx, x_gr1, pinon,"), "mate(gbx, x_gr1, pinon,",
                "component x_gr1 of product gbx has part type pinon, which no part_tool/2, part_feeder/2, "
                "pallet_holds/2, pallet_stock/4 or part_type frame declares")
    if name == "no stock":
        return (re.sub(r"pallet_stock\(gbx, pal_3, pn_o\d, pinion\)\.\n", "", g), "mate(gbx, x_gr1, pinion,",
                "component x_gr1 of product gbx is a pinion, but problem gbx has no pinion in stock "
                "(pallet_stock/4) and no feeder supplies one")
    if name == "no gripper":
        return (re.sub(r"\bscrew\b", "bolt", g) + "part_tool(bolt, gp_9).\npallet_holds(pal_4, bolt).\n",
                "part_tool(bolt, gp_9)", "part type bolt is handled by gp_9, which is not a gripper of the cell")
    if name == "asymmetric contacts":
        return (g.replace("component_contacts(x_gr2, [x_sh2, x_gr1]).", "component_contacts(x_gr2, [x_sh2])."),
                "component_contacts(x_gr1,", "x_gr1 lists x_gr2 as a contact, but the contacts of x_gr2 lack x_gr1")
    if name == "overlapping slots":       # 4 mm from sh_o2 (shafts are 10 mm across)
        return ("pallet_stock_slot(pal_3, sh_o4, gear_shaft, 0.030, 0.012, 0.0).\n", "sh_o4",
                "stock slots sh_o2 and sh_o4 of pallet pal_3 are too close: their parts overlap")
    assert name == "fingers on a spare"   # a tall peg 9 mm from a lock pin: clear of the pin, not of the fingers
    return ("pallet_stock_slot(pal_2, peg_o6, spacer_peg, 0.03, 0.024, 0.0).\n", "peg_o6",
            "stock slots p_o9 and peg_o6 of pallet pal_2 are too close: picking p_o9 the fingers come down on peg_o6")


MISTAKES = ["part type typo", "no stock", "no gripper", "asymmetric contacts", "overlapping slots",
            "fingers on a spare"]


def test_the_gearbox_copy_itself_passes_and_plans(tmp_path, capsys):
    path = tmp_path / "gbx.kb"
    path.write_text(gearbox_copy())
    assert main(["plan", "--kb", str(path), "--problem", "gbx", "--json"]) == 0


@pytest.mark.parametrize("name", MISTAKES)
def test_a_product_mistake_is_exit_2_from_plan_naming_file_line_before_any_planning(tmp_path, capsys, monkeypatch,
                                                                                    name):
    import recall.kb.planning as planning
    text, fragment, message = broken(name)
    path = tmp_path / "broken.kb"
    path.write_text(text)
    planned = []
    monkeypatch.setattr(planning, "plan_search", lambda *a, **k: planned.append(a))
    code = main(["plan", "--kb", str(path)])
    err = capsys.readouterr().err
    assert code == 2, err
    assert f"{path}:{line_of(text, fragment)}: {message}" in err
    assert "Traceback" not in err and not planned


def test_the_slot_check_uses_the_simulators_constants():
    from recall.kb.load import load_engine
    from recall.sim.bodies import FINGER_PROBE_RADIUS, GRASP_FRACTION
    e = load_engine()
    assert e.once_text("finger_probe_radius(X)")["X"] == FINGER_PROBE_RADIUS
    assert e.once_text("grasp_fraction(X)")["X"] == GRASP_FRACTION


@pytest.mark.parametrize("a, b, clash", [
    # two 10 mm shafts: 1 mm of clearance needed
    ("gear_shaft, 0.0, 0.0, 0.0", "gear_shaft, 0.0115, 0.0, 0.0", False),
    ("gear_shaft, 0.0, 0.0, 0.0", "gear_shaft, 0.0105, 0.0, 0.0", True),
    # 50 x 10 mm boxes side by side, 12 mm apart; turned a quarter turn, the second overlaps
    ("bar, 0.0, 0.0, 0.0", "bar, 0.0, 0.012, 0.0", False),
    ("bar, 0.0, 0.0, 0.0", "bar, 0.0, 0.012, 1.5708", True),
    # a shaft beside a box, 2 mm clear of its end; then 0.5 mm
    ("bar, 0.0, 0.0, 0.0", "gear_shaft, 0.032, 0.0, 0.0", False),
    ("bar, 0.0, 0.0, 0.0", "gear_shaft, 0.0305, 0.0, 0.0", True)])
def test_slot_spacing_follows_the_simulators_footprints(a, b, clash):
    found = checked(f"pallet_stock_slot(pal_9, s1, {a}).\npallet_stock_slot(pal_9, s2, {b}).\n"
                    "part_shape(gear_shaft, circle, 0.005, 0.004).\npart_shape(bar, box, 0.05, 0.01, 0.004).\n")
    assert bool(found) == clash, found
    from recall.sim.geometry import footprints_overlap
    from recall.sim.layout import PartShape, Pose
    shapes = {"gear_shaft": PartShape("circle", (0.005,), 0.004), "bar": PartShape("box", (0.05, 0.01), 0.004)}
    (pa, *xa), (pb, *xb) = ([v.strip() for v in s.split(",")] for s in (a, b))
    assert footprints_overlap(Pose(*map(float, xa)), shapes[pa], Pose(*map(float, xb)), shapes[pb]) == clash


def test_a_part_type_no_gripper_handles_and_jaws_of_a_gripper_the_cell_lacks():
    found = checked("pallet_holds(pal_2, widget_pin).\n"
                    "pallet_stock(cranfield, pal_2, wp_o1, widget_pin).\n"
                    "mate(cranfield, wp1, widget_pin, pose(0.0, 0.0, 0.0, 0.0), [], []).\n"
                    "tool_grasps(gp_9, lock_pin).\n")
    assert "product.kb:3: component wp1 of product cranfield is a widget_pin, but no gripper handles " \
           "widget_pin (part_tool/2)" in found
    assert "product.kb:4: tool_grasps names gp_9, which is not a gripper of the cell (gripper/1)" in found


def test_a_contact_whose_partner_has_no_contacts_at_all():
    found = checked("mate(cranfield, wq1, side_plate, pose(0.0, 0.0, 0.0, 0.0), [], []).\n"
                    "component_contacts(sp1, [wq1]).\n")
    assert any("product.kb:2: sp1 lists wq1 as a contact, but wq1 has no component_contacts/2 fact" in p
               for p in found), found
