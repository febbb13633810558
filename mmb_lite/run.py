"""A run on disk: the protocol's cycles recorded as they complete, and resumed after a kill.

:meth:`Experiment.run <mmb_lite.experiment.Experiment.run>` is the loop; this module is
what happens around it. :func:`recording` commits every cycle to the run directory as one
step (its events line, its arrays, the state at its end and the summary so far, through
:class:`~mmb_lite.runlog.RunWriter`), shows the progress bar, and on the way out writes the
final status: ``finished``, ``failed`` (an exception, kept as ``error``) or
``interrupted`` (Ctrl-C, SIGTERM). :func:`resume` continues a run from the state saved
with its last complete cycle (:func:`state`, :func:`restore`), so that the resumed run is
the uninterrupted one, bit for bit.

>>> summary = Experiment(load("scenarios/paper_exp1.toml"), seed=3).run(out="runs/demo")  # doctest: +SKIP
>>> summary = resume("runs/demo")          # after a kill: the same result               # doctest: +SKIP
"""

from __future__ import annotations

import time
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterator

from . import checkpoint, runlog
from .outcome import run_summary
from .plugins import Registry
from .record import Cycle
from .runlog import RunWriter

if TYPE_CHECKING:
    from .experiment import Experiment


class Recording:
    """What :func:`recording` yields: call :meth:`cycle` with each completed cycle;
    ``summary`` is the run's summary once the ``with`` block has ended."""

    def __init__(self, exp: Experiment, writer: RunWriter | None, bar: Any, wall0: float) -> None:
        self.exp, self.writer, self.bar, self.wall0 = exp, writer, bar, wall0
        self.summary: dict | None = None

    def wall(self) -> float:
        return time.perf_counter() - self.wall0

    def cycle(self, res: Cycle) -> None:
        """Commit one completed cycle (with the state at its end) and advance the bar."""
        exp, w = self.exp, self.writer
        if w:
            w.commit_cycle(runlog.event_record(w.run_id, res), runlog.cycle_arrays(res), state(exp),
                           run_summary(exp, self.wall(), "running"))
        self.bar.update(1)
        self.bar.set_postfix(k=res.k, ok=res.success, max_p=f"{exp.learner.p.max():.2f}")


@contextmanager
def recording(exp: Experiment, writer: RunWriter | None, quiet: bool = True) -> Iterator[Recording]:
    """Record the cycles ``exp`` runs inside the block into ``writer``'s run directory (or
    nowhere, with None); the wall time counts on from ``exp.wall_before`` (a resumed run)."""
    from tqdm import tqdm

    p = exp.scenario.protocol
    bar = tqdm(total=p.max_cycles, initial=len(exp.results), disable=quiet, desc=exp.scenario.name,
               unit="cycle", leave=False)
    rec = Recording(exp, writer, bar, time.perf_counter() - exp.wall_before)
    status, error = "interrupted", None
    try:
        if writer and not exp.results:
            writer.write_summary(run_summary(exp, rec.wall(), "running"))
        yield rec
        status = "finished"
    except Exception as exc:
        status, error = "failed", f"{type(exc).__name__}: {exc}"
        raise
    finally:
        bar.close()
        if writer:
            del exp.results[writer.cycles:]      # a cycle stopped while being written
        rec.summary = run_summary(exp, rec.wall(), status, error)
        if writer:
            writer.close(rec.summary)


# ---------------------------------------------------------------------- the state at a cycle boundary

def components(exp: Experiment) -> dict[str, Any]:
    """Every component of ``exp`` whose state may carry from one cycle to the next, by name."""
    out = {"learner": exp.learner, "behavior": exp.behavior, "critic": exp.critic,
           "cpg": exp.cosim.cpg, "cosimulation": exp.cosim, "backend": exp.cosim.backend,
           "senses": exp.senses}
    for d in exp.senses.detectors:
        out[f"detector:{d.chemical}"] = d
    return out


def state(exp: Experiment) -> str:
    """The state of ``exp`` at this cycle boundary, as JSON (see :mod:`mmb_lite.checkpoint`)."""
    return checkpoint.dumps({
        "cycle": len(exp.results), "mode": exp.mode, "stopped": exp.stopped,
        "streams": exp.streams.state(),
        "components": {n: checkpoint.capture(c) for n, c in components(exp).items()},
    })


def restore(exp: Experiment, saved: str, results: list[Cycle]) -> None:
    """Continue ``exp`` after the cycle whose end ``saved`` (:func:`state`) was taken at;
    ``results`` are the cycles done so far (:attr:`Run.cycles <mmb_lite.record.Run.cycles>`)."""
    s = checkpoint.loads(saved)
    exp.streams.restore(s["streams"])
    comps = components(exp)
    if set(s["components"]) != set(comps):
        raise ValueError(f"saved components {sorted(s['components'])} are not this run's {sorted(comps)}")
    if s["mode"] not in ("learning", "converged") or not isinstance(s["stopped"], bool):
        raise ValueError(f"saved mode {s['mode']!r} and stopped {s['stopped']!r} are not a run's")
    for name, c in comps.items():
        checkpoint.restore(c, s["components"][name])
    exp.mode, exp.stopped = s["mode"], s["stopped"]
    exp.results = list(results)


def resume(path: str | Path, quiet: bool = True, reg: Registry | None = None) -> dict[str, Any]:
    """Continue the interrupted or killed run at ``path`` from its last complete cycle.

    The result is the uninterrupted run's: every random stream and every component's
    declared state is restored from the last cycle file. Raises
    :class:`~mmb_lite.runlog.RunDirError` if the directory is live, finished, or damaged.
    """
    from .experiment import Experiment
    from .scenario import loads

    writer, rec = RunWriter.resume(path)
    try:
        if rec.status == "finished":
            raise runlog.RunDirError(path, "the run has finished; nothing to resume")
        sc = loads(rec.scenario_text, source=str(Path(path) / "scenario.toml"), reg=reg)
        exp = Experiment(sc, reg=reg)
        if rec.cycles:
            full = runlog.read_run(path)             # with the arrays: each cycle's exact simulated time
            assert full.last_state is not None       # read_run refuses an unfinished run with cycles and none
            try:
                restore(exp, full.last_state, list(full.cycles))
            except (KeyError, IndexError, TypeError, ValueError, AttributeError, OverflowError) as exc:
                raise runlog.RunDirError(path, f"the state saved in cycles/{len(rec.cycles):06d}.npz is not a state of "
                                               f"this run ({type(exc).__name__}); it cannot be resumed") from None
        exp.wall_before = rec.wall_time_s
    except BaseException:
        writer.release()
        raise
    return exp.run(writer=writer, quiet=quiet)
