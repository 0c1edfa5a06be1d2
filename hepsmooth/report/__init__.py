"""Pictures and reports of meshes: off-screen renders, matplotlib plots, an HTML report.

* :mod:`~hepsmooth.report.render`: :func:`render`, a PNG of a mesh coloured by quality.
* :mod:`~hepsmooth.report.plots`: quality histograms and the convergence history.
* :mod:`~hepsmooth.report.html`: :func:`write_report`, one self-contained HTML file.

matplotlib and pyvista (the ``[plot]`` extra) are imported inside the functions that
draw; without them those raise :class:`MissingExtraError`, naming the extra to install.
"""

from .extras import PLOT_EXTRA, MissingExtraError
from .html import write_report
from .render import Picture, render

__all__ = ["PLOT_EXTRA", "MissingExtraError", "Picture", "render", "write_report"]
