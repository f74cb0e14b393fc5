"""A product of one's own for the CLI tests: the shipped gear-box under
another name, its components renamed, so that it loads beside the shipped one."""
from __future__ import annotations

import re
from pathlib import Path

from recall.kb import KB_DIR

COMPONENTS = r"\b(hs1|sh1|sh2|gr1|gr2|cv1|sc[1-4])\b"


def renamed_gearbox(tmp_path: Path, name: str, stem: str) -> list[str]:
    """The --kb options of the gear-box written as product `name` (its text
    as in a .kb file: a quoted atom keeps its quotes) to STEM.kb and
    STEM_layout.kb under `tmp_path`; components become x_<component>."""
    def rename(text: str) -> str:
        text = re.sub(r"\bgearbox\b", name.replace("\\", "\\\\"), text)
        return re.sub(COMPONENTS, r"x_\1", text)
    product = (KB_DIR / "products" / "gearbox.kb").read_text()
    layout = (KB_DIR / "products" / "gearbox_layout.kb").read_text().splitlines()
    (tmp_path / f"{stem}.kb").write_text(rename(product[product.index("% --- the product ---"):]))
    (tmp_path / f"{stem}_layout.kb").write_text(rename("\n".join(ln for ln in layout if "(gearbox," in ln) + "\n"))
    return ["--kb", str(tmp_path / f"{stem}.kb"), "--kb", str(tmp_path / f"{stem}_layout.kb")]
