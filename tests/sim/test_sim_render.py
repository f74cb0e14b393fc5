from PIL import Image
from simtest_support import items_for, nominal_plan

from recall.sim.cell import Cell
from recall.sim.executor import run_task_ops
from recall.sim.render import render_frame, save_gif, save_png


def test_png_snapshot_is_not_blank(layout, tmp_path):
    cell = Cell(layout)
    run_task_ops(cell, items_for(nominal_plan()[:5]))
    path = save_png(cell.snapshot(), tmp_path / "cell.png")
    img = Image.open(path).convert("RGB")
    assert img.size[0] == 800
    colours = img.getcolors(maxcolors=1 << 16)
    assert colours is not None and len(colours) > 20
    # the side plate's colour is where the fixture is
    assert any(abs(c[1][0] - 70) < 30 and abs(c[1][2] - 190) < 30 and c[0] > 500 for c in colours)


def test_frame_shows_task_label(layout):
    cell = Cell(layout)
    cell.begin_task(3, "feed_part(feeder_sp,obj_1,side_plate)")
    a = render_frame(cell.snapshot())
    cell.begin_task(3, "")
    b = render_frame(cell.snapshot())
    header = (0, 0, a.size[0], 30)
    assert a.crop(header).tobytes() != b.crop(header).tobytes()


def test_gif_of_a_run(layout, tmp_path):
    cell = Cell(layout, frame_every=0.5)
    run_task_ops(cell, items_for(nominal_plan()[:3]))
    path = save_gif(cell.frames, tmp_path / "run.gif", width=320)
    img = Image.open(path)
    assert img.n_frames == len(cell.frames) > 3
