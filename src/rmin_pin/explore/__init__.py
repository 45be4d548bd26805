"""Design exploration for safety (issue 15): evaluate, sweep and search designs on Dask.

- :mod:`~rmin_pin.explore.settings`: the metrics and their settings;
- :mod:`~rmin_pin.explore.metrics`: one function per metric, flat columns;
- :mod:`~rmin_pin.explore.evaluation`: one design evaluated, a flat record;
- :mod:`~rmin_pin.explore.grid`: grids of designs (``KEY=START:STOP:COUNT``, lists);
- :mod:`~rmin_pin.explore.table`: the resumable results folder (Parquet, CSV);
- :mod:`~rmin_pin.explore.cluster`: designs as Dask tasks on the client of
  :func:`rmin_pin.executor.dask_client` (local cluster on 127.0.0.1 by default);
- :mod:`~rmin_pin.explore.sweep`: grid sweeps (:func:`explore`);
- :mod:`~rmin_pin.explore.search`: multi-objective search (NSGA-II, optuna);
- :mod:`~rmin_pin.explore.pareto`: non-dominated designs.

Import from the modules (``from rmin_pin.explore.grid import design_grid``): the
package ``rmin_pin`` binds the name ``explore`` to the function :func:`explore`.
Dask, pandas and optuna are imported only when used.
"""

from __future__ import annotations

from rmin_pin.explore.evaluation import evaluate, evaluate_design
from rmin_pin.explore.settings import DEFAULT_METRICS, METRICS, EvaluationSettings
from rmin_pin.explore.sweep import explore

__all__ = [
    "DEFAULT_METRICS",
    "METRICS",
    "EvaluationSettings",
    "evaluate",
    "evaluate_design",
    "explore",
]
