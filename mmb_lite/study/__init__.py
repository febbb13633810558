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

* what a study is: :mod:`.spec` (the study and its parts), :mod:`.study_file` (read from
  ``studies/NAME.toml``), :mod:`.seeds` (seeds as merged ranges), :mod:`.cells` (one run
  each, its id and resolved scenario), :mod:`.options` (the checks of grid keys and sets),
  :mod:`.claims` (what the report checks);
* running it: :mod:`.sweep` (the driver: validate every cell, skip finished ones, run the
  rest), :mod:`.engines` (a local process pool or a Dask cluster), :mod:`.study_dir` (the
  study directory and its ``study.json``), :mod:`.merging` (``--merge``: runs made
  elsewhere), :mod:`.machine` (the facts of the machine runs and timings were made on),
  :mod:`.rundirs` (the one place a study reads a run directory), :mod:`.tables`
  (``results.csv`` and ``cycles.csv``);
* reporting it: :mod:`.report` (``report.md``, its sections), :mod:`.inputs` (the tables
  and ``study.json`` it reads, checked), :mod:`.groups` (runs grouped as the report counts
  them), :mod:`.stats` (intervals and tests of fractions), :mod:`.survival` (censored times
  to convergence), :mod:`.verdicts` (a claim judged), :mod:`.wording` (how numbers are
  written), :mod:`.figures` (the report's figures);
* a run's learning phases around sensor changes: :mod:`.phases` (one run's) and
  :mod:`.phase_report` (a study's runs compared).

>>> from mmb_lite.study import load_study, sweep            # doctest: +SKIP
>>> study = load_study("studies/reproduction.toml")         # doctest: +SKIP
>>> sweep(study, "runs/repro", jobs=2)                      # doctest: +SKIP
"""

from __future__ import annotations

from ..grammar import parse_grid
from .cells import Cell
from .seeds import parse_seeds
from .spec import Part, Study, study_from_scenario
from .study_file import load_study
from .sweep import SweepOutcome, sweep

__all__ = ["Cell", "Part", "Study", "SweepOutcome", "load_study", "parse_grid", "parse_seeds",
           "study_from_scenario", "sweep"]
