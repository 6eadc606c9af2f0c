"""Reports of runs: figures of merit (metrics.py) and the paper's plots (figures.py).

Neither imports pydrake: both work on RunResults of the ideal loop and of the Drake runs.
"""

from .figures import FIGURES, save_figures
from .metrics import run_metrics, write_metrics

__all__ = ["FIGURES", "run_metrics", "save_figures", "write_metrics"]
