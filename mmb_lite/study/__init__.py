"""Studies: many runs of the protocol, seeds x grid x backends, and their tidy tables.

A *study* is what a research question needs: the same scenario over many seeds, a grid
of parameter values, one or more backends. Each *cell* of the product is an ordinary run
(:class:`mmb_lite.experiment.Experiment`, exactly what ``mmb-lite run`` does) written to
``DIR/runs/<cell-id>/``; the study's results are two tidy tables, one row per
observation, that pandas reads without options:

``DIR/results.csv``  one row per run (status, converged, winner, cycles, successes and
                     trials per instantiation, sim and wall time, run directory)
``DIR/cycles.csv``   one row per learning cycle of every run

Modules, one concept each:

* :mod:`.spec` — the study (from ``studies/NAME.toml`` or the command line) and its cells;
* :mod:`.engines` — where the runs go: a local process pool or a Dask cluster;
* :mod:`.rundirs` — the one place a study reads a run directory;
* :mod:`.tables` — ``results.csv`` and ``cycles.csv``;
* :mod:`.sweep` — the driver: validate every cell, skip finished ones, run the rest;
* :mod:`.stats` — Wilson intervals for rates, bootstrap intervals for medians;
* :mod:`.report` — ``report.md`` and its figures from the two tables.

>>> from mmb_lite.study import load_study, sweep            # doctest: +SKIP
>>> study = load_study("studies/reproduction.toml")         # doctest: +SKIP
>>> sweep(study, "runs/repro", jobs=2)                      # doctest: +SKIP
"""

from __future__ import annotations

from .spec import Cell, Part, Study, load_study, parse_grid, parse_seeds, study_from_scenario
from .sweep import SweepOutcome, sweep

__all__ = ["Cell", "Part", "Study", "SweepOutcome", "load_study", "parse_grid", "parse_seeds",
           "study_from_scenario", "sweep"]
