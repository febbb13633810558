"""Watch a run learn: one animation frame per learning cycle.

Each frame puts side by side what the paper shows in two places:

* left, the robot: that cycle's evaluation path over the first input's chemical field
  (green = success, red = failure; earlier cycles' paths faint), the start, the target
  and the critic's ``d_threshold`` circle;
* right, the automaton (the paper's Fig. 2): the probability vector p *before* the
  cycle's selection, the selected instantiation violet with a green (success) or red
  (failure) edge, the 0.9 stop line, and the cycle number, the mode (learning or
  converged) and any detector fault active in that cycle.

A last frame shows the final vector with the winner starred. ``write(rundir, out)``
writes a GIF (Pillow, which matplotlib already needs) or, when ``out`` ends in ``.mp4``,
an MP4 through ffmpeg: the one on PATH, else the one the ``[course]`` extra brings
(``imageio-ffmpeg``).

Usage::

    mmb-lite animate runs/paper-exp1-planar-1 --out learning.gif --fps 2

or ``mmb_lite.viz.animate.write(rundir, "learning.gif")``. The figure is drawn once and
only its artists are updated per frame, not redrawn.

The run directory is read with :func:`mmb_lite.read_run` (a :class:`~mmb_lite.record.Run`):
an interrupted or killed run is animated up to its last complete cycle, paths included
(they are saved with every cycle). :func:`frames` takes a :class:`~mmb_lite.record.Run`
read without its arrays too: the robot panel then says that no paths were recorded.

One concept over some 300 lines, the toolkit's animations: a run learning (:func:`write`)
and a robot walking (:func:`walk_gif`), drawn the same way (a fixed figure whose artists
are updated) and encoded the same way (GIF, or MP4 through ffmpeg).
"""

from __future__ import annotations

import io
import math
import shutil
import subprocess
from pathlib import Path

import numpy as np

from ..errors import ScenarioError
from ..record import Run
from .canvas import new_figure
from .figures import FAIL, GREY, OK, VIOLET

#: the --fps range: a GIF frame's duration is a 16-bit count of 10 ms (at most 655 s), and
#: below 10 ms a frame is not shown by most viewers
MIN_FPS, MAX_FPS = 0.01, 100.0


def _faults_active(scenario, cycle: int) -> list[str]:
    out = []
    for s in scenario.sensors:
        for f in s.faults:
            if cycle >= f.start_cycle:
                out.append(f"{s.chemical} {f.kind}")
    return out


def frames(run: Run, dpi: int = 80):
    """Yield the animation's frames as RGB arrays, shape (h, w, 3), one per cycle + the final."""
    from .. import assembly

    sc, cycles = run.scenario(), run.cycles
    paths = run.paths if len(run.paths) == len(cycles) else None   # None: read without its arrays
    M = len(run.instantiations)
    ks = np.arange(1, M + 1)
    fig = new_figure(figsize=(10, 4.4), dpi=dpi, layout="constrained")
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)
    ax1, ax2 = fig.subplots(1, 2, width_ratios=[1.05, 1])

    # left: the world, drawn once
    name = sc.behavior.inputs[0]
    field = assembly.fields(sc)[name]
    tx, ty = sc.world.target
    pts = [np.array([[tx, ty]]), np.array([sc.protocol.start[:2]])]
    if paths:
        pts += paths
    every = np.concatenate(pts)
    lo, hi = every.min(axis=0) - 0.8, every.max(axis=0) + 0.8
    gx, gy = np.meshgrid(np.linspace(lo[0], hi[0], 120), np.linspace(lo[1], hi[1], 120))
    ax1.imshow(field(gx, gy), origin="lower", extent=(lo[0], hi[0], lo[1], hi[1]), cmap="Blues",
               interpolation="bilinear", aspect="equal")
    circ = np.linspace(0, 2 * np.pi, 100)
    d = sc.protocol.d_threshold_m
    ax1.plot(tx + d * np.cos(circ), ty + d * np.sin(circ), "k--", lw=0.8)
    ax1.plot([tx], [ty], marker="*", color="gold", mec="k", ms=14)
    ax1.set_aspect("equal")
    ax1.set(xlim=(lo[0], hi[0]), ylim=(lo[1], hi[1]), xlabel="x (m)", ylabel="y (m)")
    old = [ax1.plot([], [], color="0.45", lw=0.6, alpha=0.5)[0] for _ in range(len(cycles))]
    path_line, = ax1.plot([], [], lw=2.0)
    start_dot, = ax1.plot([], [], "ko", ms=5)
    if not paths:
        ax1.text(0.5, 0.5, "no evaluation paths recorded\n(the run was read without its arrays)", transform=ax1.transAxes,
                 ha="center", va="center", fontsize=10, color="0.3")
    ax1.set_title(f"{name} field, evaluation path", fontsize=10)

    # right: the probability vector
    bars = ax2.bar(ks, np.full(M, 1.0 / M), color=GREY, linewidth=2.0)
    ax2.axhline(sc.learner.stop_probability if hasattr(sc.learner, "stop_probability") else 0.9,
                color="k", lw=0.6, ls=":")
    ax2.set(ylim=(0, 1.08), xticks=ks, xlabel="instantiation k", ylabel="probability p_k")
    star, = ax2.plot([], [], marker="*", color="k", ms=12, ls="none")
    label = ax2.text(0.02, 0.97, "", transform=ax2.transAxes, va="top", fontsize=9)
    title = fig.suptitle("", fontsize=11)

    ax2.set_title("p before the selection (violet: selected; edge green = success)", fontsize=9)
    subtitle = ax2.title
    dynamic = [*bars, *old, path_line, start_dot, star, label, title, subtitle]
    # Solve the layout once with representative texts (what a draw does first, without the
    # drawing), then draw everything static once and per frame only the artists that
    # change (blitting): ~20 ms a frame.
    who = f"{run.scenario_name} ({run.backend}, seed {run.seed})"
    title.set_text(f"{who} - cycle 00")
    fig.get_layout_engine().execute(fig)
    fig.set_layout_engine("none")
    for a in dynamic:
        a.set_animated(True)
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)

    def grab() -> np.ndarray:
        canvas.restore_region(background)
        for a in dynamic:
            fig.draw_artist(a)
        return np.asarray(canvas.buffer_rgba())[..., :3].copy()

    before = np.full(M, 1.0 / M)
    for i, c in enumerate(cycles):
        k, ok = c.k, c.success
        for j, b in enumerate(bars):
            b.set_height(before[j])
            b.set_color(VIOLET if j + 1 == k else GREY)
            b.set_edgecolor((OK if ok else FAIL) if j + 1 == k else "none")
        if paths:
            if i > 0:
                old[i - 1].set_data(paths[i - 1][:, 0], paths[i - 1][:, 1])
            p = paths[i]
            path_line.set_data(p[:, 0], p[:, 1])
            path_line.set_color(OK if ok else FAIL)
            start_dot.set_data([c.start[0]], [c.start[1]])
        faults = _faults_active(sc, c.cycle)
        title.set_text(f"{who} — cycle {c.cycle}" + (f"   [fault: {', '.join(faults)}]" if faults else ""))
        label.set_text(f"k = {k} selected ({c.mode}): {'success' if ok else 'failure'}, closest {c.min_distance_m:.2f} m")
        yield grab()
        before = np.asarray(c.probabilities, dtype=float)

    # the final frame: the vector after the last update
    for j, b in enumerate(bars):
        b.set_height(before[j])
        b.set_color(GREY)
        b.set_edgecolor("none")
    w = run.winner
    if w:
        bars[w - 1].set_color(VIOLET)
        star.set_data([w], [min(before[w - 1] + 0.05, 1.03)])
    label.set_text(f"final: winner k = {w}" if w else "final: not converged")
    title.set_text(f"{who} — after {len(cycles)} cycles")
    subtitle.set_text("final probability vector")
    yield grab()


def write(rundir: str | Path, out: str | Path | None = None, fps: float = 2.0) -> Path:
    """Write the learning animation of ``rundir`` to ``out`` (default RUNDIR/learning.gif)."""
    from ..files import write_output

    if out is not None and not str(out).strip():
        raise ScenarioError("--out", "", "expected a file path, got an empty string")
    rundir = Path(rundir)
    out = Path(out) if out is not None else rundir / "learning.gif"
    if not MIN_FPS <= fps <= MAX_FPS:              # (nan too) a GIF frame lasts 10 ms .. 100 s
        raise ScenarioError("--fps", "", f"expected frames per second in [{MIN_FPS:g}, {MAX_FPS:g}], got {fps}")
    suffix = out.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ScenarioError("--out", "", f"expected a file ending in .gif or .mp4, got {out.name}")
    ffmpeg = ffmpeg_executable() if suffix == ".mp4" else None
    if suffix == ".mp4" and ffmpeg is None:
        raise ScenarioError("--out", "", 'writing .mp4 needs ffmpeg: on PATH, or pip install "mmb-lite[course]"; '
                            "or write a .gif")
    from ..runlog import read_run

    run = read_run(rundir)
    if not run.cycles:
        raise ScenarioError(str(rundir), "events.jsonl", "the run has no complete cycle to animate")
    if suffix == ".gif":
        from PIL import Image

        images = [Image.fromarray(f).quantize(colors=96, method=Image.Quantize.FASTOCTREE) for f in frames(run)]
        buf = io.BytesIO()
        duration = int(round(1000 / fps))
        images[0].save(buf, format="GIF", save_all=True, append_images=images[1:], loop=0,
                       duration=[duration] * (len(images) - 1) + [4 * duration], optimize=False)
        write_output(out, buf.getvalue(), "an animation")
    else:
        assert ffmpeg is not None                      # found above, or refused
        write_output(out, _mp4(list(frames(run)), fps, ffmpeg), "an animation")
    return out


def ffmpeg_executable() -> str | None:
    """The ffmpeg to write MP4 with: the one on PATH, else imageio-ffmpeg's, else None."""
    found = shutil.which("ffmpeg")
    if found is None:
        try:
            import imageio_ffmpeg
        except ImportError:
            return None
        try:
            found = imageio_ffmpeg.get_ffmpeg_exe()
        except RuntimeError:
            return None
    return found


def _mp4(images: list[np.ndarray], fps: float, ffmpeg: str = "ffmpeg") -> bytes:
    import tempfile

    h, w, _ = images[0].shape
    with tempfile.TemporaryDirectory() as tmp:
        target = Path(tmp) / "out.mp4"
        cmd = [ffmpeg, "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{w}x{h}",
               "-r", f"{fps}", "-i", "-", "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-pix_fmt", "yuv420p",
               str(target)]
        subprocess.run(cmd, input=b"".join(f.tobytes() for f in images), check=True)
        return target.read_bytes()


def walk_gif(rec: dict, path: str | Path, fps: int = 15, max_frames: int = 30) -> Path:
    """A GIF of a planar walk recorded by :func:`mmb_lite.viz.walk.record_walk`.

    The robot as :func:`mmb_lite.viz.walk.walk_figure` draws it (torso, legs red in stance,
    blue in swing; a 3-D stick figure for the dart backend), drawn by updating line data on
    a blitted background with a fixed view: a few milliseconds a frame, not a full redraw.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from PIL import Image

    from ..files import write_output
    from . import walk

    frames_ = rec["frames"]
    three_d = "hips" in frames_[0]
    robot = rec["robot"]
    step = max(1, math.ceil(len(frames_) / max_frames))
    xy = np.array([f["pose"][:2] for f in frames_])
    span = max(np.ptp(xy[:, 0]), np.ptp(xy[:, 1]), 0.4) / 2 + 0.25
    mid = xy.mean(axis=0)
    fig = new_figure(figsize=(4.8, 4.2), dpi=80)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1, projection="3d" if three_d else None)
    ax.set(xlim=(mid[0] - span, mid[0] + span), ylim=(mid[1] - span, mid[1] + span), xlabel="x (m)", ylabel="y (m)")
    if three_d:
        ax.set_zlim(0, 0.25)
        ax.set_zticks([0, 0.25])
        ax.set_box_aspect((1, 1, 0.25 / (2 * span)))
        ax.plot(xy[:, 0], xy[:, 1], 0 * xy[:, 0], "k:", lw=0.6)
        torso, = ax.plot([], [], [], color="k", lw=2)
        legs = [ax.plot([], [], [], lw=1.6)[0] for _ in range(6)]
        clock = ax.text2D(0.03, 0.95, " ", transform=ax.transAxes, fontsize=9, va="top")
    else:
        ax.set_aspect("equal")
        ax.plot(xy[:, 0], xy[:, 1], "k:", lw=0.6)
        torso, = ax.plot([], [], color="k", lw=2)
        legs = [ax.plot([], [], lw=2)[0] for _ in range(6)]
        clock = ax.text(0.03, 0.95, " ", transform=ax.transAxes, fontsize=9, va="top")
    ax.set_title(f"{rec['backend']} (red legs: stance)", fontsize=9)
    if not three_d:
        fig.tight_layout()
    dynamic = [torso, *legs, clock]
    for a in dynamic:
        a.set_animated(True)
    canvas.draw()                    # static parts once; for 3-D this also fixes the projection
    background = canvas.copy_from_bbox(fig.bbox)
    hips = robot.hip_positions()
    images = []
    for i in range(0, len(frames_), step):
        st = frames_[i]
        if three_d:
            c = walk._torso_corners(st["pose"], robot, st["height"], st["torso_rotation"])
            torso.set_data_3d(c[:, 0], c[:, 1], c[:, 2])
            for line, hip, knee, foot, down in zip(legs, st["hips"], st["knees"], st["feet"], st["stance"]):
                seg = np.array([hip, knee, foot])
                line.set_data_3d(seg[:, 0], seg[:, 1], seg[:, 2])
                line.set_color("#b2182b" if down else "#2166ac")
        else:
            x, y, h = st["pose"]
            c = walk._torso_corners(st["pose"], robot)
            torso.set_data(c[:, 0], c[:, 1])
            R = np.array([[math.cos(h), -math.sin(h)], [math.sin(h), math.cos(h)]])
            for line, hip, foot, down in zip(legs, hips @ R.T + [x, y], st["feet"], st["stance"]):
                line.set_data([hip[0], foot[0]], [hip[1], foot[1]])
                line.set_color("#b2182b" if down else "#2166ac")
        clock.set_text(f"t = {rec['t'][i * rec['every']]:.2f} s")
        canvas.restore_region(background)
        for a in dynamic:
            ax.draw_artist(a) if three_d else fig.draw_artist(a)
        rgb = np.asarray(canvas.buffer_rgba())[..., :3]
        images.append(Image.fromarray(rgb).quantize(colors=16, method=Image.Quantize.FASTOCTREE))
    buf = io.BytesIO()
    images[0].save(buf, format="GIF", save_all=True, append_images=images[1:], loop=0,
                   duration=int(round(1000 / fps)))
    return write_output(Path(path), buf.getvalue(), "an animation")
