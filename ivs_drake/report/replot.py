"""``ivs-drake plot RUN_DIR``: every figure of a run drawn again from the data the run
wrote (its time series, :mod:`.timeseries`), through the same figure functions as the run
(:func:`.figures.save_figures`): the same data gives the same figures, in any format and
size.
"""

from __future__ import annotations

from pathlib import Path

from .figures import FIGURES, save_figures
from .style import FORMATS
from .timeseries import read_run_folder


def replot(run_dir, out=None, formats=None, **options) -> list[Path]:
    """Write every figure of the run in ``run_dir`` into ``out`` (default: ``run_dir``), in
    ``formats`` (default: those of the figures in ``run_dir``, :func:`run_formats`);
    ``options``: :func:`.figures.save_figures`'s (dpi, size, only). Returns the paths
    written; SeriesError when ``run_dir`` holds no readable run."""
    series = read_run_folder(run_dir)
    return save_figures(series, Path(run_dir) if out is None else Path(out),
                        formats=formats or run_formats(run_dir), **options)


def run_formats(run_dir) -> tuple[str, ...]:
    """The formats (of :data:`.style.FORMATS`) of the figures in ``run_dir``: of the files
    named after a figure (FIGURES' stems); ("png",) when there is none."""
    found = {path.suffix[1:] for path in Path(run_dir).iterdir() if path.stem in FIGURES}
    return tuple(fmt for fmt in FORMATS if fmt in found) or ("png",)
