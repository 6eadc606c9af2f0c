"""Reports of runs: figures of merit (metrics.py), the time series (timeseries.py), the
figures (figures.py and its panels, drawn from the time series), ``ivs-drake plot``
(replot.py) and ``ivs-drake compare`` (compare.py), the video (video.py), the preview's
figures (preview_figures.py).

None imports pydrake: they work on RunResults of the ideal loop and of the Drake runs. The
figures need matplotlib, which takes about 0.6 s to import: ``FIGURES`` and
``save_figures`` load them when first asked for, so that a campaign's worker (metrics
only) does not pay for it.
"""

from .metrics import run_metrics, write_metrics

__all__ = ["FIGURES", "run_metrics", "save_figures", "write_metrics"]


def __getattr__(name: str):
    if name in ("FIGURES", "save_figures"):
        from . import figures

        return getattr(figures, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
