"""Parameter studies on Dask: sweeps over problem parameters and solve settings, continuation and
multi-start (:func:`sweep`), on a local cluster or an existing one.

* :mod:`.grid`: the points of a study (parameters x formulations x grids x starts);
* :mod:`.starts`: the default start and seeded or structured perturbations of it;
* :mod:`.task`: one point as a worker solves it, and the one function that makes its row;
* :mod:`.cluster`: the Dask client (LocalCluster by default; Dask is the ``sweep`` extra);
* :mod:`.sweep`: :func:`sweep` and its :class:`SweepResult`;
* :mod:`.plots`: the Pareto front with the multipliers' tangents, the cost of transport against
  speed, the multi-start histogram;
* :mod:`.command`: the ``dynopt-lite sweep`` command.
"""

from .cluster import INSTALL_HINT, open_client, require_dask
from .grid import Point, parse_range
from .starts import start_specs
from .sweep import Progress, SweepResult, format_sweep_table, sweep
from .task import study_row

__all__ = [
    "sweep",
    "SweepResult",
    "Progress",
    "Point",
    "parse_range",
    "start_specs",
    "study_row",
    "format_sweep_table",
    "open_client",
    "require_dask",
    "INSTALL_HINT",
]
