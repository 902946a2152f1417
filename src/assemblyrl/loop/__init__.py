"""The closed assembly loop: look → plan → act → inspect → recover → replan (`machine`), over
one world model (`world`), with its stages (`search`, `carrying`, `inspection`), one module
per recovery (`recovery`), and the tasks (`tasks`) it hands to agents (`agent`).

Its public face: `RunConfig` (with `LoopSettings`), `assemble` and what it returns, `Assembly`;
`assemblyrl.pipeline` re-exports them with the planners' and the judge's entry points.
"""

from assemblyrl.loop.config import SETTLE_SECONDS, LoopSettings, RunConfig
from assemblyrl.loop.journal import Assembly, Observers
from assemblyrl.loop.machine import assemble

__all__ = ["SETTLE_SECONDS", "Assembly", "LoopSettings", "Observers", "RunConfig", "assemble"]
