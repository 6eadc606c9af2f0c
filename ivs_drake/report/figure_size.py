"""The figures' sizes and formats as the command line gives them, parsed without matplotlib
(so that a bad option is refused before any figure library starts): ``column`` (3.5 in
wide) and ``page`` (7.16 in wide, IEEE's two columns) keep a figure's aspect ratio, ``WxH``
sets both (inches); with a journal size the text is 8 pt. :mod:`.style` draws with them.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

#: The file formats of the figures (pdf and svg: vector output).
FORMATS = ("png", "pdf", "svg")
#: Named widths (inches): IEEE's column and page (two columns).
WIDTHS_IN = {"column": 3.5, "page": 7.16}
#: A figure narrower than this (inches) lays its panels out in one column.
NARROW_IN = 5.0
#: Bounds of a figure's side (inches).
MIN_SIDE_IN, MAX_SIDE_IN = 1.0, 50.0
#: Text size of the figures at their own size and at a journal size (points).
FONT_PT, JOURNAL_FONT_PT = 10.0, 8.0

@dataclass(frozen=True)
class FigureSize:
    """A figure size: ``width_in`` and ``height_in`` (None: the figure's own; a width
    alone keeps the figure's aspect ratio); ``spec`` the text it was parsed from."""

    width_in: float | None = None
    height_in: float | None = None
    spec: str = ""

    @property
    def journal(self) -> bool:
        return self.width_in is not None

    def inches(self, default_in, narrow_in=None, tall: bool = False) -> tuple[float, float]:
        """(width, height) of a figure whose own size is default_in (w, h); narrow_in
        (w, h), if given, is its aspect when narrower than :data:`NARROW_IN` (a layout of
        its own: one column of panels). ``tall``: a figure of many panels, whose height
        is never less than its aspect asks at that width (with WxH: at least H)."""
        w, h = default_in
        if self.width_in is None:
            return float(w), float(h)
        if narrow_in is not None and self.width_in < NARROW_IN:
            w, h = narrow_in
        if self.height_in is None:
            return self.width_in, self.width_in * h / w
        if tall:
            return self.width_in, max(self.height_in, self.width_in * h / w)
        return self.width_in, self.height_in

    @property
    def font_pt(self) -> float:
        return JOURNAL_FONT_PT if self.journal else FONT_PT


def parse_figure_size(text: str | None) -> FigureSize:
    """``None`` or "" (each figure's own size), "column" (3.5 in wide), "page" (7.16 in
    wide) or "WxH" in inches (e.g. "3.5x2.6"); ValueError for anything else or a side
    outside [1, 50] in."""
    if text is None or text == "":
        return FigureSize()
    spec = text.strip().lower()
    if spec in WIDTHS_IN:
        return FigureSize(WIDTHS_IN[spec], None, spec)
    match = re.fullmatch(r"(\d+(?:\.\d*)?|\.\d+)\s*x\s*(\d+(?:\.\d*)?|\.\d+)", spec)
    if not match:
        raise ValueError(f"--figure-size must be column, page or WxH in inches (e.g. 3.5x2.6), "
                         f"got {text!r}")
    w, h = (float(x) for x in match.groups())
    for side in (w, h):
        if not MIN_SIDE_IN <= side <= MAX_SIDE_IN:
            raise ValueError(f"--figure-size: each side must be in [{MIN_SIDE_IN:g}, "
                             f"{MAX_SIDE_IN:g}] in, got {text!r}")
    return FigureSize(w, h, spec)


def parse_formats(text) -> tuple[str, ...]:
    """The formats of a comma list (e.g. "pdf,png"; or an iterable of names), in order,
    each once; ValueError naming an unknown one."""
    items = text.split(",") if isinstance(text, str) else list(text)
    formats = []
    for item in (str(x).strip().lower().lstrip(".") for x in items):
        if item not in FORMATS:
            raise ValueError(f"--format: {item!r} is not one of {', '.join(FORMATS)}")
        if item not in formats:
            formats.append(item)
    if not formats:
        raise ValueError(f"--format: give at least one of {', '.join(FORMATS)}")
    return tuple(formats)
