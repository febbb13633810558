"""Pictures of the robot walking: a 3-D stick figure (dart) or a top-down one (planar),
the footfall pattern, and a short GIF, all rendered headless."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .. import assembly
from ..robot import LEGS
from ..scenario import Scenario
from .canvas import new_figure, save_figure


def record_walk(sc: Scenario, backend: str, seconds: float = 4.0, steer: float = 0.0,
                every: int = 1, seed: int | None = None) -> dict:
    """Walk with constant steering; returns the backend's state every ``every`` ticks
    (``frames``), and at every tick the feet's ground contact from the backend's state
    (``stance``, shape (ticks, 6)) and the CPG's commanded stance (``commanded``).

    ``contacts`` is the backend's declared ``CONTACTS`` (``"measured"``: ``stance`` is the
    feet's contact found by the physics; ``"commanded"``: the backend carries the commanded
    stance out as given) and ``dimensions`` its ``DIMENSIONS`` (2: top-down drawing; 3: 3-D
    stick figure).
    """
    from ..rng import Streams

    cosim = assembly.cosimulation(sc, backend, streams=Streams(sc.meta.seed if seed is None else seed))
    cosim.place((0.0, 0.0, 0.0))
    frames, times, stance, commanded = [], [], [], []
    n = int(round(seconds / cosim.h))
    for i in range(n):
        cosim.tick(steer)
        state = cosim.backend.state()
        stance.append(np.asarray(state["stance"], dtype=bool))
        commanded.append(~cosim.cpg.swing())
        times.append((i + 1) * cosim.h)
        if i % every == 0:
            frames.append(state)
    return {"frames": frames, "t": np.array(times), "stance": np.array(stance), "commanded": np.array(commanded),
            "every": every, "robot": sc.robot, "backend": backend,
            "contacts": getattr(cosim.backend, "CONTACTS", "commanded"),
            "dimensions": getattr(cosim.backend, "DIMENSIONS", 2)}


def contact_fractions(stance: np.ndarray) -> np.ndarray:
    """Per leg (L1 L2 L3 R1 R2 R3), the fraction of ticks its foot is in contact."""
    return np.asarray(stance, dtype=float).mean(axis=0)


def _torso_corners(pose, robot, z=None, R=None):
    L, W, H = robot.torso_size_m
    c = np.array([[L / 2, W / 2, 0], [L / 2, -W / 2, 0], [-L / 2, -W / 2, 0], [-L / 2, W / 2, 0], [L / 2, W / 2, 0]])
    if R is None:
        h = pose[2]
        R = np.array([[math.cos(h), -math.sin(h), 0], [math.sin(h), math.cos(h), 0], [0, 0, 1]])
    return c @ R.T + np.array([pose[0], pose[1], 0.0 if z is None else z])


def _draw_frame(ax, st, robot, three_d: bool):
    if three_d:
        c = _torso_corners(st["pose"], robot, st["height"], st["torso_rotation"])
        ax.plot(c[:, 0], c[:, 1], c[:, 2], color="k", lw=2)
        for hip, knee, foot, down in zip(st["hips"], st["knees"], st["feet"], st["stance"]):
            seg = np.array([hip, knee, foot])
            ax.plot(seg[:, 0], seg[:, 1], seg[:, 2], color="#b2182b" if down else "#2166ac", lw=1.6)
    else:
        c = _torso_corners(st["pose"], robot)
        ax.plot(c[:, 0], c[:, 1], color="k", lw=2)
        x, y, h = st["pose"]
        hips = robot.hip_positions()
        R = np.array([[math.cos(h), -math.sin(h)], [math.sin(h), math.cos(h)]])
        for hip, foot, down in zip(hips @ R.T + [x, y], st["feet"], st["stance"]):
            ax.plot([hip[0], foot[0]], [hip[1], foot[1]], color="#b2182b" if down else "#2166ac", lw=2)


def walk_figure(rec: dict, path: Path, snapshots: int | None = None) -> Path:
    """:func:`draw_walk` written to ``path``; returns ``path``."""
    return save_figure(draw_walk(rec, snapshots), Path(path))


def draw_walk(rec: dict, snapshots: int | None = None):
    """Snapshots of the robot (default 5 in 3-D, 9 top-down) and the footfall pattern
    (black = the foot in contact; the title says whether measured or commanded).
    Returns the matplotlib Figure."""
    three_d = rec["dimensions"] == 3
    fig = new_figure(figsize=(11, 4.8), layout="constrained")
    # a 3-D axes draws its z label outside its box: a spacer keeps it off the footfall panel
    gs = fig.add_gridspec(1, 3, width_ratios=[1, 0.08 if three_d else 0.001, 1])
    ax = fig.add_subplot(gs[0], projection="3d" if three_d else None)
    frames = rec["frames"]
    if snapshots is None:
        snapshots = 5 if three_d else 9
    picks = np.unique(np.linspace(0, len(frames) - 1, snapshots).astype(int))
    for i in picks:
        _draw_frame(ax, frames[i], rec["robot"], three_d)
    xy = np.array([f["pose"][:2] for f in frames])
    if three_d:
        ax.plot(xy[:, 0], xy[:, 1], 0 * xy[:, 0], "k:", lw=0.8)
        span = max(np.ptp(xy[:, 0]), np.ptp(xy[:, 1]), 0.4) / 2 + 0.2
        mid = xy.mean(axis=0)
        ax.set_xlim(mid[0] - span, mid[0] + span)
        ax.set_ylim(mid[1] - span, mid[1] + span)
        ax.set_zlim(0, 0.25)
        ax.set_zticks([0.0, 0.1, 0.2])
        ax.set_box_aspect((1, 1, 0.25 / (2 * span)))
        ax.set_zlabel("z (m)", labelpad=2)
        ax.set_xlabel("x (m)", labelpad=10)
        ax.set_ylabel("y (m)", labelpad=10)
    else:
        ax.plot(xy[:, 0], xy[:, 1], "k:", lw=0.8)
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
    t_snap = [rec["t"][i * rec["every"]] for i in picks]
    ax.set_title(f"{rec['backend']}: {len(picks)} snapshots, t = {t_snap[0]:.2f} to {t_snap[-1]:.2f} s "
                 "(red legs: stance)", fontsize=9)
    ax2 = fig.add_subplot(gs[2])
    st = rec["stance"]
    for leg in range(6):
        ax2.fill_between(rec["t"], leg - 0.4, leg + 0.4, where=st[:, leg], color="k", step="mid", lw=0)
    ax2.set_yticks(range(6), LEGS)
    ax2.set_ylim(5.6, -0.6)
    ax2.set_xlim(rec["t"][0], rec["t"][-1])
    ax2.set_xlabel("time (s)")
    if rec.get("contacts") == "measured":
        title = "footfall pattern (black: foot on the ground, measured)"
    else:
        title = (f"footfall pattern (black: commanded stance)\n{rec['backend']} carries stance out as "
                 "commanded: no contact to measure")
    ax2.set_title(title, fontsize=9)
    return fig
