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
    """Walk with constant steering; returns per-frame backend states and stance, and the
    backend's declared ``DIMENSIONS`` (2: top-down drawing; 3: 3-D stick figure)."""
    from ..rng import Streams

    cosim = assembly.cosimulation(sc, backend, streams=Streams(sc.meta.seed if seed is None else seed))
    cosim.place((0.0, 0.0, 0.0))
    frames, times, stance = [], [], []
    n = int(round(seconds / cosim.h))
    for i in range(n):
        cosim.tick(steer)
        stance.append(~cosim.cpg.swing())
        times.append((i + 1) * cosim.h)
        if i % every == 0:
            frames.append(cosim.backend.state())
    return {"frames": frames, "t": np.array(times), "stance": np.array(stance), "every": every,
            "robot": sc.robot, "backend": backend, "dimensions": getattr(cosim.backend, "DIMENSIONS", 2)}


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


def walk_figure(rec: dict, path: Path) -> Path:
    """Snapshots of the robot and the footfall pattern (black = stance)."""
    three_d = rec["dimensions"] == 3
    fig = new_figure(figsize=(11, 4.8), layout="constrained")
    if three_d:
        ax = fig.add_subplot(1, 2, 1, projection="3d")
    else:
        ax = fig.add_subplot(1, 2, 1)
    frames = rec["frames"]
    picks = np.linspace(0, len(frames) - 1, 5).astype(int) if three_d else np.linspace(0, len(frames) - 1, 9).astype(int)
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
        ax.set_box_aspect((1, 1, 0.25 / (2 * span)))
        ax.set_zlabel("z (m)")
    else:
        ax.plot(xy[:, 0], xy[:, 1], "k:", lw=0.8)
        ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{rec['backend']}: five snapshots (red legs: stance)", fontsize=9)
    ax2 = fig.add_subplot(1, 2, 2)
    st = rec["stance"]
    for leg in range(6):
        on = st[:, leg]
        ax2.fill_between(rec["t"], leg - 0.4, leg + 0.4, where=on, color="k", step="mid")
    ax2.set_yticks(range(6), LEGS)
    ax2.invert_yaxis()
    ax2.set_xlabel("time (s)")
    ax2.set_title("footfall pattern (black: foot on the ground)", fontsize=9)
    return save_figure(fig, Path(path))


def walk_gif(rec: dict, path: Path, fps: int = 15) -> Path:
    """A short animation of the walk (Pillow writer; written atomically)."""
    import tempfile

    from matplotlib.animation import FuncAnimation, PillowWriter
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from ..runlog import atomic_write

    three_d = rec["dimensions"] == 3
    fig = new_figure(figsize=(4.8, 4.2))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1, projection="3d" if three_d else None)
    frames = rec["frames"]
    step = max(1, len(frames) // 60)
    xy = np.array([f["pose"][:2] for f in frames])
    span = max(np.ptp(xy[:, 0]), np.ptp(xy[:, 1]), 0.4) / 2 + 0.25
    mid = xy.mean(axis=0)

    def draw(i):
        ax.cla()
        _draw_frame(ax, frames[i], rec["robot"], three_d)
        ax.set_xlim(mid[0] - span, mid[0] + span)
        ax.set_ylim(mid[1] - span, mid[1] + span)
        if three_d:
            ax.set_zlim(0, 0.25)
            ax.set_box_aspect((1, 1, 0.25 / (2 * span)))
        else:
            ax.set_aspect("equal")
        ax.set_title(f"{rec['backend']}  t = {rec['t'][i * rec['every']]:.2f} s", fontsize=9)

    anim = FuncAnimation(fig, draw, frames=range(0, len(frames), step))
    with tempfile.TemporaryDirectory() as tmp:
        tmp_gif = Path(tmp) / "walk.gif"
        anim.save(tmp_gif, writer=PillowWriter(fps=fps))
        atomic_write(Path(path), tmp_gif.read_bytes())
    return Path(path)
