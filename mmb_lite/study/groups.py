"""The runs of a study grouped as its report counts them: one :class:`Group` per part,
backend and grid point, with the counts, pooled success rates and times to convergence
the report's tables, claims and figures are built from."""

from __future__ import annotations

import math
import statistics
from collections import OrderedDict
from typing import Any, Sequence

from .survival import KaplanMeier, kaplan_meier


class Group:
    """The runs of one part on one backend at one grid point."""

    def __init__(self, part: str, backend: str, grid: tuple[tuple[str, Any], ...], rows: list[dict]):
        self.part, self.backend, self.grid, self.rows = part, backend, grid, rows

    @property
    def label(self) -> str:
        g = ", ".join(f"{k} = {v}" for k, v in self.grid)
        return f"{self.part} / {self.backend}" + (f" / {g}" if g else "")

    @property
    def n(self) -> int:
        return len(self.rows)

    @property
    def m(self) -> int:
        return max([int(k[len("trials_k"):]) for r in self.rows for k, v in r.items()
                    if k.startswith("trials_k") and v is not None] or [0])

    def count(self, pred) -> int:
        return sum(1 for r in self.rows if pred(r))

    @property
    def finished(self) -> int:
        return self.count(lambda r: r["status"] == "finished")

    @property
    def converged(self) -> int:
        return self.count(lambda r: r["status"] == "finished" and r["converged"])

    def into(self, suitable: Sequence[int]) -> int:
        return self.count(lambda r: r["status"] == "finished" and r["converged"] and r["winner"] in suitable)

    def winners(self) -> dict[int | None, int]:
        out: dict[int | None, int] = {}
        for r in self.rows:
            w = r["winner"] if r["status"] == "finished" and r["converged"] else None
            out[w] = out.get(w, 0) + 1
        return out

    def pooled(self, ks: Sequence[int]) -> tuple[int, int]:
        """(successes, trials) of the instantiations ``ks``, pooled over every run."""
        s = sum(r.get(f"successes_k{k}") or 0 for r in self.rows for k in ks)
        t = sum(r.get(f"trials_k{k}") or 0 for r in self.rows for k in ks)
        return int(s), int(t)

    def cycles_to_convergence(self) -> list[int]:
        """The cycles of the converged runs only (see :meth:`times` for every finished run)."""
        return [r["cycles"] for r in self.rows if r["status"] == "finished" and r["converged"]]

    def times(self) -> tuple[list[int], list[bool]]:
        """Every finished run's cycles and whether it converged then: a run that did not is
        censored at its last cycle (the cap). Failed runs are no observation."""
        done = [r for r in self.rows if r["status"] == "finished"]
        return [r["cycles"] for r in done], [bool(r["converged"]) for r in done]

    def kaplan_meier(self) -> KaplanMeier:
        return kaplan_meier(*self.times())

    def per_cycle_sim_time(self) -> float:
        """Median over the finished runs of simulated time per learning cycle (s)."""
        v = [r["sim_time_s"] / r["cycles"] for r in self.rows
             if r["status"] == "finished" and r.get("cycles") and r.get("sim_time_s") is not None]
        return float(statistics.median(v)) if v else math.nan

    def median(self, column: str) -> float:
        v = sorted(r[column] for r in self.rows if r.get(column) is not None)
        if not v:
            return math.nan
        mid = len(v) // 2
        return float(v[mid]) if len(v) % 2 else (v[mid - 1] + v[mid]) / 2


def groups(results: list[dict], parts: Sequence[str], grid_keys: Sequence[str]) -> list[Group]:
    """The runs grouped by part, backend and grid values, in the study's order."""
    order = {p: i for i, p in enumerate(parts)}
    by: "OrderedDict[tuple, list[dict]]" = OrderedDict()
    for r in results:
        grid = tuple((k, r.get(k)) for k in grid_keys if r.get(k) is not None)
        by.setdefault((r["part"], r["backend"], grid), []).append(r)
    keys = sorted(by, key=lambda k: (order.get(k[0], len(order)), k[0]))     # stable: keeps backend/grid order
    return [Group(p, b, g, by[(p, b, g)]) for p, b, g in keys]


