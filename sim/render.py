"""Headless rendering of cell snapshots (PNG) and runs (animated GIF).

Works from `Cell.snapshot()` dictionaries only, so it draws exactly what a
snapshot says and can render recorded frames after the run.
"""
from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from PIL import Image, ImageDraw, ImageFont

from recall.sim.output import write_replacing

UNCOLOURED = (100, 100, 100)   # a part type whose layout gives no part_colour
HEADER = 34


def _colour(p: dict[str, Any]) -> tuple[int, int, int]:
    c = p.get("colour")
    return tuple(c) if c else UNCOLOURED  # type: ignore[return-value]


def _font(size: int) -> ImageFont.ImageFont | ImageFont.FreeTypeFont:
    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1
        return ImageFont.load_default()


class _View:
    def __init__(self, table: Sequence[float], width: int):
        self.x0, self.y0, self.x1, self.y1 = table
        self.s = width / (self.x1 - self.x0)
        self.w = width
        self.h = int((self.y1 - self.y0) * self.s) + HEADER

    def px(self, x: float, y: float) -> tuple[float, float]:
        return (x - self.x0) * self.s, HEADER + (self.y1 - y) * self.s

    def box(self, x: float, y: float, th: float, ln: float, wd: float) -> list[tuple[float, float]]:
        c, s = math.cos(th), math.sin(th)
        pts = [(-ln / 2, -wd / 2), (ln / 2, -wd / 2), (ln / 2, wd / 2), (-ln / 2, wd / 2)]
        return [self.px(x + c * a - s * b, y + s * a + c * b) for a, b in pts]

    def circle(self, x: float, y: float, r: float) -> list[float]:
        cx, cy = self.px(x, y)
        rr = max(1.0, r * self.s)
        return [cx - rr, cy - rr, cx + rr, cy + rr]


def _shade(rgb: tuple[int, int, int], z: float) -> tuple[int, int, int]:
    """Higher parts are drawn lighter so stacked parts stay readable."""
    k = min(0.45, z * 6)
    return tuple(int(v + (255 - v) * k) for v in rgb)  # type: ignore[return-value]


def _draw_shape(d: ImageDraw.ImageDraw, v: _View, kind: str, dims: Sequence[float], x: float, y: float,
                th: float, fill: Any, outline: Any, width: int = 1) -> None:
    if kind == "circle":
        d.ellipse(v.circle(x, y, dims[0]), fill=fill, outline=outline, width=width)
    else:
        d.polygon(v.box(x, y, th, dims[0], dims[1]), fill=fill, outline=outline, width=width)


def render_frame(snap: dict[str, Any], width: int = 800, label: str | None = None) -> Image.Image:
    """Draw one snapshot."""
    v = _View(snap["table"], width)
    img = Image.new("RGB", (v.w, v.h), (236, 236, 230))
    d = ImageDraw.Draw(img)
    d.rectangle([0, 0, v.w, HEADER], fill=(30, 34, 40))
    small = _font(max(9, width // 80))
    # reach envelope
    arm = snap["arm"]
    bx, by = arm["base"]
    for tp in snap["tool_places"]:
        d.rectangle(v.circle(tp["x"], tp["y"], 0.03), outline=(120, 120, 120), width=1)
        d.text(v.px(tp["x"] - 0.03, tp["y"] - 0.032), tp["name"], fill=(90, 90, 90), font=small)
    for fd in snap["feeders"]:
        c, s = math.cos(fd["th"]), math.sin(fd["th"])
        d.polygon(v.box(fd["x"] - 0.09 * c, fd["y"] - 0.09 * s, fd["th"], 0.10, 0.03),
                  fill=(200, 200, 190), outline=(110, 110, 100))   # the chute
        d.polygon(v.box(fd["x"], fd["y"], fd["th"], 0.12, 0.08), fill=(214, 214, 204), outline=(110, 110, 100))
        d.text(v.px(fd["x"] - 0.06, fd["y"] - 0.042), fd["name"], fill=(90, 90, 90), font=small)
    for ps in snap["pallet_systems"]:
        d.polygon(v.box(ps["x"], ps["y"], ps["th"], 0.11, 0.13), outline=(150, 150, 150))
        d.text(v.px(ps["x"] - 0.05, ps["y"] - 0.068), ps["name"], fill=(90, 90, 90), font=small)
    for pal in snap["pallets"]:
        d.polygon(v.box(pal["x"], pal["y"], pal["th"], *pal["size"]), fill=(222, 196, 150), outline=(140, 110, 70))
        d.text(v.px(pal["x"] - 0.05, pal["y"] + 0.075), pal["name"], fill=(110, 80, 40), font=small)
    for fx in snap["fixtures"]:
        d.polygon(v.box(fx["x"], fx["y"], fx["th"], *fx["size"]), fill=(190, 190, 195), outline=(80, 80, 90),
                  width=2)
        d.text(v.px(fx["x"] - 0.08, fx["y"] + 0.07),
               f"{fx['name']}" + (f" [{fx['product']}]" if fx["product"] else ""), fill=(60, 60, 70), font=small)
        for m in fx["mates"]:
            _draw_shape(d, v, m["kind"], m["dims"], m["x"], m["y"], m["th"], None, (140, 140, 150))
    for t in snap["tools"]:
        if not t["mounted"]:
            d.polygon(v.box(t["x"], t["y"], t["th"], *t["size"]), fill=(160, 160, 170), outline=(60, 60, 70))
            d.text(v.px(t["x"] - 0.012, t["y"] + 0.008), t["name"], fill=(20, 20, 20), font=small)
    held = []
    for p in snap["parts"]:
        if p.get("held"):
            held.append(p)
            continue
        col = _shade(_colour(p), p["z"])
        _draw_shape(d, v, p["kind"], p["dims"], p["x"], p["y"], p["th"], col, (20, 20, 20))
    for p in snap["parts"]:   # x-ray outlines: parts hidden under others stay visible
        if not p.get("held"):
            _draw_shape(d, v, p["kind"], p["dims"], p["x"], p["y"], p["th"], None, (20, 20, 20))
    for ob in snap["obstacles"]:
        d.polygon(v.box(ob["x"], ob["y"], ob["th"], ob["size"], ob["size"]), fill=(220, 40, 40),
                  outline=(90, 0, 0), width=2)
    # the arm, drawn above the table items (it moves over them)
    ex, ey = arm["elbow"]
    tx, ty, tth = arm["tip"]
    raised = arm["level"] == "up"
    link = (90, 90, 100) if raised else (60, 60, 70)
    d.line([v.px(bx, by), v.px(ex, ey)], fill=link, width=max(3, int(0.03 * v.s)))
    d.line([v.px(ex, ey), v.px(tx, ty)], fill=link, width=max(2, int(0.022 * v.s)))
    d.ellipse(v.circle(bx, by, 0.025), fill=(50, 50, 60))
    d.ellipse(v.circle(ex, ey, 0.016), fill=(50, 50, 60))
    for t in snap["tools"]:
        if t["mounted"]:
            d.polygon(v.box(tx, ty, tth, *t["size"]), fill=(150, 150, 165), outline=(20, 20, 30), width=2)
    for p in held:
        col = _colour(p)
        _draw_shape(d, v, p["kind"], p["dims"], p["x"], p["y"], p["th"], col, (255, 255, 255), 2)
    d.ellipse(v.circle(tx, ty, 0.006), fill=(255, 255, 255) if raised else (255, 200, 0), outline=(0, 0, 0))
    text = label if label is not None else (
        f"t={snap['t']:6.2f}s  " + (f"#{snap['index']} {snap['label']}" if snap.get("label") else ""))
    d.text((8, 8), text, fill=(255, 255, 255), font=_font(max(10, width // 60)))
    return img


def save_png(snap: dict[str, Any], path: str | Path, width: int = 800, label: str | None = None) -> Path:
    img = render_frame(snap, width, label)
    return write_replacing(path, lambda tmp: img.save(tmp, format="PNG"))


def save_gif(frames: Iterable[dict[str, Any]], path: str | Path, width: int = 480,
             frame_ms: int = 80) -> Path:
    """Animated GIF of recorded snapshots; the last frame is held longer."""
    images = [render_frame(s, width).convert("P", palette=Image.ADAPTIVE, colors=64) for s in frames]
    if not images:
        raise ValueError("no frames to render")
    durations = [frame_ms] * (len(images) - 1) + [2000]
    return write_replacing(path, lambda tmp: images[0].save(tmp, format="GIF", save_all=True,
                                                            append_images=images[1:], duration=durations,
                                                            loop=0, optimize=False))
