"""mmb-lite: Motor Map Behaviors with an adaptive reward function on a CNN-CPG hexapod.

A hexapod walks with a CNN Central Pattern Generator; a Motor Map learns the
"Pursuing target" behaviour from a reward R = sum_j -alpha_j r_j^2 (eq. 1) whose
structure alpha is learned by a linear reward-penalty automaton fed by a critic
(eqs. 2-3). The same plugins and scenario files run on a planar pymunk backend and a
3-D dartpy backend.

Start with ``mmb-lite run scenarios/paper_exp1.toml --plots`` or the lessons in
``tutorials/``. The public API (typed: the package ships ``py.typed``; docs/api.md has an
example of every name):

* :func:`load` a scenario, :class:`Experiment` to run it, :func:`resume` a killed run,
  :func:`read_run` to read a run directory: a :class:`Run` with its :class:`Cycle` objects,
  k 1-based (:mod:`mmb_lite.record`, docs/run-directory.md);
* :func:`load_study` a study file (or :func:`study_from_scenario` for one scenario) and
  :func:`sweep` it: seeds x grid x backends, each cell an ordinary run (:mod:`mmb_lite.study`,
  docs/studies.md);
* :func:`evaluate` a behaviour — a run's trained Motor Map or a baseline — from a grid of
  starts around the target (:mod:`mmb_lite.evaluation`, docs/evaluate.md);
* :mod:`mmb_lite.control` (CPGs, locomotion, Motor Map, the baseline behaviours), :mod:`mmb_lite.learning`
  (reward set, automata, critic), :mod:`mmb_lite.world` (fields, detectors, the kinematic
  pursuit task);
* :mod:`mmb_lite.training`: the Motor Map's training and evaluation loops, in any world;
* :mod:`mmb_lite.assembly` to build any component from a scenario;
* :mod:`mmb_lite.envs`: the task as a Gymnasium environment, ``mmb_lite/PursuingTarget-v0``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

from .errors import MMBError, ScenarioError, SimulationError  # noqa: E402
from .scenario import Scenario, load, loads  # noqa: E402
from .envs import register as _register_environments  # noqa: E402

_register_environments()   # gymnasium.make("mmb_lite/PursuingTarget-v0") after `import mmb_lite` (docs/gym.md)

if TYPE_CHECKING:          # what __getattr__ hands out, as a type checker sees it
    from .evaluation import evaluate
    from .experiment import Experiment
    from .record import Cycle, Run
    from .run import resume
    from .runlog import read_run
    from .study.spec import study_from_scenario
    from .study.study_file import load_study
    from .study.sweep import sweep


def __getattr__(name: str) -> Any:
    # heavy pieces load on first use, so `import mmb_lite` stays light
    if name == "Experiment":
        from .experiment import Experiment

        return Experiment
    if name == "resume":
        from .run import resume

        return resume
    if name == "read_run":
        from .runlog import read_run

        return read_run
    if name == "evaluate":
        from .evaluation import evaluate

        return evaluate
    if name in ("Run", "Cycle"):
        from . import record

        return getattr(record, name)
    if name in ("load_study", "study_from_scenario", "sweep"):
        from . import study

        return getattr(study, name)
    raise AttributeError(f"module 'mmb_lite' has no attribute {name!r}")


__all__ = ["Cycle", "evaluate", "Experiment", "MMBError", "Run", "read_run", "resume", "Scenario", "ScenarioError", "SimulationError", "load", "load_study", "loads",
           "study_from_scenario", "sweep", "__version__"]
