"""``ivs-drake plot RUN_DIR``: every figure of a run drawn again from the data the run
wrote (its time series, :mod:`.timeseries`), through the same figure functions as the run
(:func:`.figures.save_figures`): the same data gives the same figures, in any format and
size.
"""

from __future__ import annotations

from pathlib import Path

from .figures import save_figures
from .timeseries import read_run_folder


def replot(run_dir, out=None, **options) -> list[Path]:
    """Write every figure of the run in ``run_dir`` into ``out`` (default: ``run_dir``);
    ``options``: :func:`.figures.save_figures`'s (formats, dpi, size, only). Returns the
    paths written; SeriesError when ``run_dir`` holds no readable run."""
    series = read_run_folder(run_dir)
    return save_figures(series, Path(run_dir) if out is None else Path(out), **options)
