"""PNG figures of one run (:func:`run_figures`) and of a comparison (:func:`compare_figures`).

The public entry of the figures: the run figures live in :mod:`~atcr_mj.render.run_plots`,
the comparison figures (the paper's Sec. IV, Figs. 2-7) in
:mod:`~atcr_mj.render.compare_plots`, what both share (labels, method colours, the run-0
access :func:`~atcr_mj.render.plot_common.run0`) in :mod:`~atcr_mj.render.plot_common`.
"""

from __future__ import annotations

from .compare_plots import compare_figures
from .plot_common import DPI, FIGSIZE, METHOD_COLORS, method_color, method_label
from .run_plots import run_figures

__all__ = ["DPI", "FIGSIZE", "METHOD_COLORS", "compare_figures", "method_color", "method_label",
           "run_figures"]
