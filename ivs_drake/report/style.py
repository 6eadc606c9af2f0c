"""How the figures look and are written: sizes a journal asks for, fonts, colours, files.

- Sizes (:func:`parse_figure_size`): each figure has its own size (inches); ``column``
  (3.5 in wide) and ``page`` (7.16 in wide, IEEE's two columns) keep its aspect ratio,
  ``WxH`` sets both (inches; the six panels of ``combined_panels`` are never made lower
  than their aspect asks at that width); with a journal size the text is 8 pt. A figure
  narrower than :data:`NARROW_IN` lays out its panels in one column.
- Fonts: TrueType (Type 42) in PDF and PostScript, never Type 3 (``pdf.fonttype`` and
  ``ps.fonttype`` 42 while a figure is made and saved: :func:`rc`); SVG text as paths.
- Titles and captions are wrapped to the width they have (:func:`wrap_titles`) and the
  layout is constrained: no text leaves the figure.
- Colours (:func:`mark_colours`): one hue per part of the target, one shade of it per
  mark; a panel with many curves gets a legend of the parts (:func:`mark_legend`).
- Files (:func:`save_figure`): several formats at once (:func:`parse_formats`), the same
  bytes for the same data (no date in the files).
"""

from __future__ import annotations

import contextlib
import re
import textwrap
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib import colormaps
from matplotlib.lines import Line2D

from .figure_size import (  # noqa: F401 (the sizes and formats, re-exported)
    FONT_PT,
    FORMATS,
    JOURNAL_FONT_PT,
    MAX_SIDE_IN,
    MIN_SIDE_IN,
    NARROW_IN,
    WIDTHS_IN,
    FigureSize,
    parse_figure_size,
    parse_formats,
)

#: A panel drawing at least this many curves gets a legend of the parts, not of the marks.
MANY_CURVES = 11
#: The sequential colour maps of the parts, in the order of the target's parts.
PART_MAPS = ("Blues", "Oranges", "Greens", "Purples", "Reds", "Greys", "YlOrBr", "PuRd")


@contextlib.contextmanager
def rc(size: FigureSize | None = None):
    """The settings every figure is made and saved with: Type 42 fonts in PDF/PS, the
    size's text size (None: each figure's own size), fixed SVG ids."""
    size = FigureSize() if size is None else size
    pt = size.font_pt
    with matplotlib.rc_context({
            "pdf.fonttype": 42, "ps.fonttype": 42, "svg.fonttype": "path",
            "svg.hashsalt": "ivs_drake", "font.size": pt, "axes.titlesize": pt,
            "figure.titlesize": pt + 1, "axes.labelsize": pt, "legend.fontsize": pt - 2,
            "legend.title_fontsize": pt - 2, "xtick.labelsize": pt - 1,
            "ytick.labelsize": pt - 1}):
        yield


def new_figure(figsize_in, caption: str = ""):
    """A constrained-layout Figure on the Agg canvas (no display, nothing kept alive) of
    ``figsize_in`` (w, h inches), ``caption`` its suptitle; make it under :func:`rc`."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize_in, layout="constrained")
    FigureCanvasAgg(fig)
    if caption:
        fig.suptitle(caption)
    return fig


def wrap(text: str, chars: int) -> str:
    """``text`` broken into lines of at most ``chars`` characters at spaces; math
    ($...$) is never broken."""
    if not text:
        return text
    pieces = re.split(r"(\$[^$]*\$)", text)
    glued = "".join(p.replace(" ", "\0") if p.startswith("$") else p for p in pieces)
    lines = []
    for paragraph in glued.split("\n"):
        lines += textwrap.wrap(paragraph, max(int(chars), 8), break_long_words=False,
                               break_on_hyphens=False) or [""]
    return "\n".join(lines).replace("\0", " ")


def wrap_titles(fig) -> None:
    """Wrap the figure's suptitle to its width, and each axes' titles to the width of the
    axes' cell in the figure's grid (not the axes' own box, which an equal aspect may make
    narrower), measured with the figure's renderer (call once the figure is drawn into,
    under its :func:`rc`)."""
    renderer = fig.canvas.get_renderer()
    titles = [] if fig._suptitle is None else [(fig._suptitle, 0.98 * fig.bbox.width)]
    for ax in fig.axes:
        spec = ax.get_subplotspec()
        box = spec.get_position(fig) if spec is not None else ax.get_position()
        titles += [(artist, 0.95 * box.width * fig.bbox.width)
                   for artist in (ax._left_title, ax.title, ax._right_title)
                   if artist.get_text()]
    for artist, available in titles:
        text = artist.get_text().replace("\n", " ")
        for _ in range(6):  # each pass shortens the lines by the measured excess
            measured = artist.get_window_extent(renderer).width
            if measured <= available:
                break
            longest = max(len(line) for line in artist.get_text().split("\n"))
            artist.set_text(wrap(text, longest * available / measured - 1))


def save_figure(fig, out_dir, stem: str, formats=("png",), dpi: int = 110) -> list[Path]:
    """Write ``fig`` as out_dir/stem.<format> for each format (:data:`FORMATS`), with the
    settings of :func:`rc` and no date inside (the same data gives the same bytes);
    returns the paths."""
    out_dir = Path(out_dir)
    paths = []
    with rc():
        for fmt in formats:
            path = out_dir / f"{stem}.{fmt}"
            metadata = {"pdf": {"CreationDate": None}, "svg": {"Date": None}}.get(fmt)
            fig.savefig(path, dpi=dpi, format=fmt, metadata=metadata)
            paths.append(path)
    return paths


def mark_colours(mark_parts, part_names) -> list:
    """One colour per mark: the hue of its part (:data:`PART_MAPS`, in the order of
    ``part_names``), a shade per mark of the part (darker for the later ones);
    ``mark_parts`` (n,) the part name of each mark."""
    parts = list(part_names)
    counts = {part: list(mark_parts).count(part) for part in parts}
    seen = dict.fromkeys(parts, 0)
    colours = []
    for part in mark_parts:
        cmap = colormaps[PART_MAPS[parts.index(part) % len(PART_MAPS)]]
        k, count = seen[part], counts[part]
        colours.append(cmap(0.55 + 0.35 * (k / (count - 1) if count > 1 else 0.5)))
        seen[part] += 1
    return colours


def mark_legend(mark_ids, mark_parts, part_names, colours, curves: int) -> list:
    """Legend handles of the marks' colours: one per part ("P1: marks 1-4", the part's
    middle shade) when a panel draws ``curves`` >= :data:`MANY_CURVES`, else one per mark."""
    if curves < MANY_CURVES:
        return [Line2D([], [], color=c, label=f"mark {i}") for i, c in zip(mark_ids, colours)]
    handles = []
    for part in part_names:
        members = [j for j, p in enumerate(mark_parts) if p == part]
        if members:
            colour = colours[members[len(members) // 2]]
            ids = id_ranges([mark_ids[j] for j in members])
            handles.append(Line2D([], [], color=colour, linewidth=2.0,
                                  label=f"{part}: mark{'s' if len(members) > 1 else ''} {ids}"))
    return handles


def id_ranges(ids) -> str:
    """Sorted ids as ranges: [1, 2, 3, 5] -> "1-3, 5"."""
    ids = sorted(int(i) for i in ids)
    runs, start = [], None
    for k, i in enumerate(ids):
        if start is None:
            start = i
        if k + 1 == len(ids) or ids[k + 1] != i + 1:
            runs.append(f"{start}" if start == i else f"{start}-{i}")
            start = None
    return ", ".join(runs)


def finite_range(values, pad: float = 0.05) -> tuple[float, float] | None:
    """(lo, hi) of the finite values, padded by ``pad`` of the span; None when none."""
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    if not values.size:
        return None
    lo, hi = float(values.min()), float(values.max())
    span = hi - lo or max(abs(hi), 1.0)
    return lo - pad * span, hi + pad * span
