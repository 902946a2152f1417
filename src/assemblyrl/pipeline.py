"""The assembly loop's public face: what a run is asked to do (`RunConfig`), the loop that does
it (`assemble`), and what it did (`Assembly`).

The loop itself lives in `assemblyrl.loop`: a short state machine (`loop.machine`) over one
world model (`loop.world`), its stages (`loop.search`, `loop.carrying`, `loop.inspection`) and
one module per recovery (`loop.recovery`), handing tasks to agents (`loop.agent`). It imports
nothing from the simulator.
"""

from __future__ import annotations

from assemblyrl.executor import Carrier, travel_heights
from assemblyrl.judging import check_failure, judge
from assemblyrl.loop.config import SETTLE_SECONDS, LoopSettings, RunConfig
from assemblyrl.loop.journal import Assembly, Observers
from assemblyrl.loop.machine import assemble
from assemblyrl.loop.world import same_place
from assemblyrl.planning.scene import COST_AWARE, CostSource, build_problem, plan_scene

#: carries into one slot before the episode gives up (`LoopSettings.max_attempts`)
MAX_ATTEMPTS = LoopSettings().max_attempts

__all__ = [
    "COST_AWARE",
    "MAX_ATTEMPTS",
    "SETTLE_SECONDS",
    "Assembly",
    "Carrier",
    "CostSource",
    "LoopSettings",
    "Observers",
    "RunConfig",
    "assemble",
    "build_problem",
    "check_failure",
    "judge",
    "plan_scene",
    "same_place",
    "travel_heights",
]
