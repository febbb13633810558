"""The Pursuing-target task as a Gymnasium environment: one Motor-Map decision per step.

The world, the chemicals, the detectors, the robot, the CPG and the locomotion are a
scenario file's, built exactly as a run builds them (:class:`~mmb_lite.experiment.Experiment`);
a step is what one decision of the Motor Map is in a run
(:class:`~mmb_lite.training.RobotWorld`: turn toward the heading set-point, then one leg
cycle of stride, :class:`~mmb_lite.control.locomotion.HeadingSetpoint`), and an episode
ends where the run's evaluation ends (the critic's verdict is settled, or t_max). So a
policy trained here acts in the world the Motor Map learns in, through the same
interface, and the two can be compared in simulated time.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Sequence

import gymnasium
import numpy as np
from gymnasium import spaces

from ..errors import ScenarioError
from ..experiment import Experiment
from ..plugins import Registry, registry
from ..scenario import Scenario, check_seed, load
from ..cosim import Trace
from ..training import RobotWorld, set_point

#: the scenario an environment is built from when none is named
DEFAULT_SCENARIO = Path(__file__).resolve().parents[2] / "scenarios" / "paper_exp1.toml"

#: what a step's reward is when no instantiation is chosen
DISTANCE = "distance"

#: the detector readings are read in learning cycle 1 (see "Observation Space")
CYCLE = 1


class PursuingTargetEnv(gymnasium.Env):
    """Pursuing target: walk the hexapod to the chemical source, one heading set-point per step.

    Use it like any Gymnasium environment: ``gymnasium.make("mmb_lite/PursuingTarget-v0",
    scenario=..., reward=...)`` after ``import mmb_lite``; seed it once with
    ``reset(seed=...)`` and the episodes that follow are the same on every machine. A step
    is a whole decision of simulated walking (a turn of at most ``locomotion.turn_timeout_s``,
    then one leg cycle): on several cores, step several copies with
    ``gymnasium.vector.AsyncVectorEnv``.

    ## Description

    The task the paper's Motor Map learns ("Pursuing target", Sec. V): a hexapod driven by
    a CNN Central Pattern Generator reads chemical detectors and chooses a heading; the
    target is the source of the chemicals. Everything is the scenario file's (default
    ``scenarios/paper_exp1.toml``): world, target, fields, detector noise and faults, robot,
    CPG, locomotion, ``protocol.t_max_s``, ``protocol.d_threshold_m`` and the critic, on the
    planar (pymunk) backend or, with ``backend="dart"``, the 3-D (dartpy) one. A step is one
    decision of the Motor Map in a run: the robot turns in place toward the heading
    set-point (until within ``locomotion.turn_tolerance_deg`` or ``turn_timeout_s``), then
    walks one leg cycle steering toward it.

    ## Action Space

    ``Box(-pi, pi, (1,), float32)``: the heading set-point, in radians in the world frame
    (counter-clockwise from +x), what the Motor Map outputs. With ``frame="body"`` it is a
    turn from the robot's heading at the decision instead (counter-clockwise positive), as a
    Motor Map with ``output = "relative"`` outputs: the set-point is wrap(heading + action).
    Any finite value is taken modulo 2 pi; a non-finite one is refused with ``ValueError``.

    ## Observation Space

    ``Box(-inf, inf, (n,), float32)``: the readings of the scenario's detectors after the
    step, each where it sits on the body, one per detector in the order a run reads them
    (their names: ``env.unwrapped.detectors``), noise and faults included (a fault is read
    as in learning cycle 1, on the simulated clock since the environment was seeded). With
    ``observe_heading=True`` two entries follow: ``cos(heading)`` and ``sin(heading)`` of the
    robot's measured heading.

    ## Rewards

    With ``reward="distance"`` (default): minus the distance from the robot to the target
    after the step (m). With an instantiation of the scenario's reward set, ``reward=k``
    (1-based, the paper's numbering in paper files) or ``reward=alpha`` (e.g.
    ``(0, 0, 1, 0)``): R_k of eq. (1), R = sum_j -alpha_j r_j^2, from the readings after the
    step (what the Motor Map's reward increase is computed from). The step's reward is that
    value times the decision's simulated duration (s): an episode's return is then the time
    integral of R (or of minus the distance) up to its end, and a slow decision (a long
    turn) costs the time it takes. Both are never positive, so reaching the target sooner
    earns more. With ``time_weighted=False`` the value itself, once per decision: a policy
    that does not reach the target then collects fewer penalties before t_max by turning
    longer: fewer, slower decisions, each one penalty fewer.

    ## Starting State

    The robot at rest at ``protocol.start`` moved by a uniform draw within
    ``protocol.start_jitter`` (m, deg), as every learning cycle of a run starts; or at
    ``options={"start": (x, y, heading_deg)}`` given to ``reset``. The CPG keeps its rhythm
    from one episode to the next.

    ## Episode End

    ``terminated`` once the critic's verdict is settled (rule ``any_time``: the robot within
    ``protocol.d_threshold_m`` of the target at a communication point, mid-stride
    included); ``truncated`` once ``protocol.t_max_s`` of simulated time has passed in the
    episode (the last step may be cut short). The last step's ``info["success"]`` is the
    critic's verdict on the whole episode, as a run's evaluation is judged.

    ## Arguments

    * ``scenario``: a scenario file (str or Path) or a loaded :class:`~mmb_lite.scenario.Scenario`.
    * ``backend``: a backend plugin name (``"planar"``, ``"dart"``); default the scenario's.
    * ``reward``: ``"distance"``, an instantiation index k (1-based) or an alpha vector.
    * ``frame``: ``"world"`` (default), the action is a world heading; ``"body"``, a turn.
    * ``observe_heading``: append cos and sin of the heading to the observation.
    * ``time_weighted``: the step's reward is the value times the decision's duration (default).
    * ``overrides``: ``key.path=value`` strings, as ``mmb-lite run --set`` takes them.
    * ``render_mode``: None (nothing is drawn).

    Bad arguments raise :class:`~mmb_lite.errors.ScenarioError` (a ``ValueError``) with one
    line naming the argument and what was expected.

    ``info`` at every step: ``pose`` (x, y, heading), ``distance_m``, ``decision_time_s``
    (the simulated time of this step), ``sim_time_s`` (of the episode so far); at the last
    step also ``success``.

    ## Version History

    * v0: the first version.
    """

    metadata = {"render_modes": []}

    def __init__(self, scenario: str | Path | Scenario | None = None, backend: str | None = None,
                 reward: int | str | Sequence[int] = DISTANCE, observe_heading: bool = False, frame: str = "world",
                 time_weighted: bool = True,
                 overrides: Sequence[str] = (), render_mode: str | None = None, reg: Registry | None = None):
        self._reg = reg or registry()
        self.scenario = _scenario(scenario, overrides, self._reg)
        if backend is not None:
            if not isinstance(backend, str):
                raise ScenarioError("PursuingTargetEnv", "backend", f"expected a backend plugin name, got {backend!r}")
            self._reg.load("backends", backend, "PursuingTargetEnv", "backend")   # unknown: one line, the names
        if frame not in ("world", "body"):
            raise ScenarioError("PursuingTargetEnv", "frame", f"expected 'world' or 'body', got {frame!r}")
        self.frame = frame
        if not isinstance(time_weighted, bool):
            raise ScenarioError("PursuingTargetEnv", "time_weighted", f"expected True or False, got {time_weighted!r}")
        self.time_weighted = time_weighted
        if not isinstance(observe_heading, bool):
            raise ScenarioError("PursuingTargetEnv", "observe_heading", f"expected True or False, got {observe_heading!r}")
        if render_mode is not None:
            raise ScenarioError("PursuingTargetEnv", "render_mode", f"expected None (nothing is drawn), got {render_mode!r}")
        self.render_mode = render_mode
        self.backend_name = backend or self.scenario.meta.backend
        self.observe_heading = observe_heading
        self._build(self.scenario.meta.seed)
        self.k = _instantiation(reward, self.exp.rewards)          # 1-based, or None: the distance
        self.alpha = None if self.k is None else tuple(int(a) for a in self.exp.rewards.alpha(self.k))
        self.reward_name = DISTANCE if self.k is None else f"R{self.k} = {self.exp.rewards.formula(self.k)}"
        #: what the observation's first entries are, one per detector
        self.detectors = tuple(getattr(d, "name", d.chemical) for d in self.exp.senses.detectors)
        n = len(self.detectors) + (2 if observe_heading else 0)
        low = np.full(n, -np.inf, dtype=np.float32)
        high = np.full(n, np.inf, dtype=np.float32)
        if observe_heading:
            low[-2:], high[-2:] = -1.0, 1.0
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self.action_space = spaces.Box(-np.pi, np.pi, shape=(1,), dtype=np.float32)
        self.world: RobotWorld | None = None

    # ------------------------------------------------------------------ seeding
    def _build(self, seed: int) -> None:
        """The run's components for root seed ``seed``: backend, CPG, detectors, critic and
        the start stream, each from its own child of ``SeedSequence(seed)``."""
        self.exp = Experiment(self.scenario, backend=self.backend_name, seed=seed, reg=self._reg)
        self.target = self.exp.target
        self.t_max = self.scenario.protocol.t_max_s
        # gymnasium's np_random, for wrappers and users; the environment draws its starts
        # from the run's own "start" stream (Experiment.draw_start)
        self._np_random = self.exp.streams.generator("gymnasium")
        self._np_random_seed = seed

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start an episode. ``seed`` rebuilds every random stream from ``SeedSequence(seed)``
        (without it, the streams go on; a new environment starts from the scenario's
        ``[scenario] seed``). ``options={"start": (x, y, heading_deg)}`` places the robot
        there instead of drawing a start."""
        if seed is not None:
            self._build(check_seed(seed, "PursuingTargetEnv.reset", "seed"))
        start = self._start(options)
        exp = self.exp

        def arrived(pose) -> bool:
            return exp.critic.settled(math.hypot(pose[0] - self.target[0], pose[1] - self.target[1]))

        self.world = RobotWorld(exp.cosim, lambda: exp.read(CYCLE), exp.inputs, record=True,
                                t_end=self.t_max, stop=arrived)
        self.world.place(start)
        self._reading = exp.read(CYCLE)
        return self._observation(self._reading), self._info(0.0)

    def _start(self, options: dict[str, Any] | None) -> tuple[float, float, float]:
        if options is None or "start" not in options:
            return self.exp.draw_start()
        s = options["start"]
        try:
            x, y, h = (float(v) for v in s)
            ok = all(math.isfinite(v) for v in (x, y, h)) and not isinstance(s, (str, bytes))
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise ScenarioError("PursuingTargetEnv.reset", "options.start",
                                f"expected three finite numbers (x m, y m, heading deg), got {s!r}")
        return (x, y, math.radians(h))

    # ------------------------------------------------------------------ one decision
    def step(self, action):
        world, trace = self._episode("step")
        if not world.running:
            raise RuntimeError("PursuingTargetEnv.step: the episode has ended; call reset() first")
        a = np.asarray(action, dtype=float).reshape(-1)
        if a.size != 1 or not math.isfinite(a[0]):
            raise ValueError(f"PursuingTargetEnv.step: expected one finite heading set-point (rad), got {action!r}")
        before = trace.duration
        world.act(set_point(self, world, float(a[0])))      # the run's reading of a world or body-frame action
        self._reading = z = self.exp.read(CYCLE)
        x, y, _ = self.exp.cosim.backend.pose()
        d = math.hypot(x - self.target[0], y - self.target[1])
        value = -d if self.k is None else self.exp.reward(self.k, z)
        duration = trace.duration - before
        reward = value * duration if self.time_weighted else value
        terminated = bool(self.exp.critic.settled(d))
        truncated = not terminated and not world.running
        info = self._info(duration)
        if terminated or truncated:
            times, poses = self.trace
            dist = np.hypot(poses[:, 0] - self.target[0], poses[:, 1] - self.target[1])
            info["success"] = bool(self.exp.critic(times, dist))
        return self._observation(z), float(reward), terminated, truncated, info

    def _observation(self, z: np.ndarray) -> np.ndarray:
        if not self.observe_heading:
            return z.astype(np.float32)
        h = self.exp.cosim.backend.pose()[2]
        return np.concatenate([z, [math.cos(h), math.sin(h)]]).astype(np.float32)

    def _info(self, decision_time: float) -> dict[str, Any]:
        x, y, h = self.exp.cosim.backend.pose()
        return {"pose": np.array([x, y, h]), "distance_m": math.hypot(x - self.target[0], y - self.target[1]),
                "decision_time_s": decision_time, "sim_time_s": self._episode("info")[1].duration}

    def _episode(self, what: str) -> tuple[RobotWorld, Trace]:
        """The episode's world and its trace (recorded from the start)."""
        if self.world is None or self.world.trace is None:
            raise RuntimeError(f"PursuingTargetEnv.{what}: no episode yet; call reset() first")
        return self.world, self.world.trace

    @property
    def trace(self) -> tuple[np.ndarray, np.ndarray]:
        """The episode so far at every communication point: times (n,) since its start (s)
        and poses (n, 3) (x, y m, heading rad) — what the critic judges."""
        return self._episode("trace")[1].arrays()

    @property
    def sim_time_s(self) -> float:
        """Simulated time since this environment was built or last seeded (s)."""
        return self.exp.cosim.time


def _scenario(scenario, overrides: Sequence[str], reg: Registry) -> Scenario:
    """The scenario from a path (default :data:`DEFAULT_SCENARIO`) or a Scenario, with ``overrides``."""
    if isinstance(overrides, str) or not all(isinstance(o, str) for o in overrides):
        raise ScenarioError("PursuingTargetEnv", "overrides", f"expected a list of 'key.path=value' strings, got {overrides!r}")
    if isinstance(scenario, Scenario):
        return scenario.replace(overrides, reg) if overrides else scenario
    if scenario is None:
        scenario = DEFAULT_SCENARIO
    if not isinstance(scenario, (str, Path)):
        raise ScenarioError("PursuingTargetEnv", "scenario", f"expected a scenario file or a Scenario, got {scenario!r}")
    return load(scenario, overrides, reg)


def _instantiation(reward, rewards) -> int | None:
    """The instantiation k (1-based) ``reward`` names (k or an alpha vector), or None for the distance."""
    if isinstance(reward, str):
        if reward == DISTANCE:
            return None
    elif isinstance(reward, (int, np.integer)) and not isinstance(reward, bool):
        if 1 <= reward <= rewards.M:
            return int(reward)
    elif isinstance(reward, Sequence) and all(isinstance(a, (int, np.integer)) and a in (0, 1) for a in reward):
        try:
            return rewards.index(tuple(int(a) for a in reward))
        except KeyError:
            pass
    labels = ", ".join(f"{k} {rewards.label(k)}" for k in range(1, rewards.M + 1))
    raise ScenarioError("PursuingTargetEnv", "reward",
                        f"expected 'distance' or an instantiation of the reward set, k or alpha ({labels}), got {reward!r}")
