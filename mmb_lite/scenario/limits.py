"""What a scenario may not exceed, refused at load before any work: the file's size, the
root seed's range, the number of instantiations, and the scenario's name."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from ..errors import ScenarioError
from ..grammar import check_name, shorten

if TYPE_CHECKING:
    from .tables import Meta, RewardSpec

MAX_FILE_BYTES = 16 * 2**20        # a scenario or study file (they are a few kB)
MAX_SEED = 2**63 - 1
MAX_INSTANTIATIONS = 10_000


def check_seed(seed: Any, source: str, key: str = "") -> int:
    """The one check of a root seed, wherever it comes from: ``mmb-lite run --seed``, a
    scenario's ``scenario.seed`` and every seed of a sweep (``--seeds``, a study file's
    ``seeds``): an integer in 0 .. ``MAX_SEED``, so that every run a sweep makes can be made
    again with ``mmb-lite run`` and its seed fits the TOML integers of ``scenario.toml``."""
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= MAX_SEED:
        if isinstance(seed, int) and not isinstance(seed, bool) and abs(seed).bit_length() > 128:
            got = f"an integer of {abs(seed).bit_length()} bits"
        else:
            got = shorten(repr(seed) if not isinstance(seed, int) else str(seed))
        raise ScenarioError(source, key, f"expected an integer in 0 .. 2^63-1, got {got}")
    return seed


def check_limits(meta: "Meta", reward: "RewardSpec", source: str) -> None:
    """What makes a run misplaced or explode, refused before any work:
    ``scenario.name`` is a name (:func:`mmb_lite.grammar.check_name`: it names the run
    directory and is typed on command lines, so ``-x`` is refused at load), the seed
    fits TOML's integers, and the reward set is not larger than ``MAX_INSTANTIATIONS``
    (counted, not enumerated)."""
    from ..learning.reward import count_instantiations, parse_unit
    from . import check_seed as check       # the package's: every seed goes through mmb_lite.scenario.check_seed

    check_name(meta.name, source, "scenario.name")
    check(meta.seed, source, "scenario.seed")
    if reward.instantiations is None:
        m = count_instantiations(reward.units)
    else:
        m = len(reward.instantiations)
    if m > MAX_INSTANTIATIONS:
        chems = ", ".join(dict.fromkeys(parse_unit(u)[0] for u in reward.units))
        raise ScenarioError(source, "reward.units", f"{m} instantiations of units ({', '.join(reward.units)}) "
                            f"over chemicals ({chems}): more than {MAX_INSTANTIATIONS}; use fewer units "
                            "or list the instantiations to try")
