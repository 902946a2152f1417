"""The loop's behaviour, pinned: a dozen fixed episodes and exactly what the robot did in each.

`CASES` names each episode by the `assemblyrl run` request that makes it; `record(case)` runs it
and keeps what the robot did (every step's kind, block, slot, timesteps and failure, its verdicts,
its recoveries, the order, the failure reason) and the scorer's judgement. `golden.json` holds
those records as made on the code before the loop's redesign (issue 31; `wall-vision-38` made
again when the release recovery changed on purpose, and `tower3-drop-1`, `tower3-nudge-0`,
`tower3-slip-0` and `wall-vision-38` when success became 5 mm and 5 degrees, issue 32: the
robot's own verdicts judge with the same tolerance; and every vision case when the frames'
depth became the stereo sensor's, with its noise and missing pixels, issue 32; and every case
when the robot began to check the whole build before calling it done, 14 to 20 more timesteps at
the end, and to look at blocks a frame cut in two before looking beyond the pick area, which
changed `wall-drop-nudge-fixed-5` from its 26th step, issue 32; and every vision case when a
top face became the readings within 4 mm of a band's median rather than a band from the
shallowest reading, which moved each block's estimate by a little: each episode built as before,
within 6 timesteps, `wall-drop-nudge-fixed-5` in 990 instead of 1217, issue 32);
`test_golden.py` checks
that the code today makes the same. A change that alters behaviour on purpose writes the file
again in the same commit and says why:

    python tests/loop/golden.py --write
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from assemblyrl.episode import run_episode
from assemblyrl.experiments.runs import RunRequest, build_config
from assemblyrl.metrics import EpisodeRecord

GOLDEN = Path(__file__).with_name("golden.json")
EXAMPLES = Path(__file__).parents[2] / "examples"

#: name -> (RunRequest keywords, seed). The defaults are the CLI's: vision, qlearning, measured
#: costs. Faults at rate 1 with one fault an episode show each recovery once; at rate 0.2 they
#: come one after another
CASES: dict[str, tuple[dict, int]] = {
    "tower-vision-0": ({"structure": "tower"}, 0),
    "tower-vision-7": ({"structure": "tower"}, 7),
    "wall-vision-0": ({"structure": "wall"}, 0),
    "wall-truth-fixed-3": ({"structure": "wall", "state": "truth", "planner": "fixed"}, 3),
    "mixed-vision-0": ({"structure": str(EXAMPLES / "mixed.yaml")}, 0),
    "wall3x5-batches-truth-0": ({"structure": "wall:3x5", "state": "truth", "planner": "fixed"}, 0),
    "tower3-drop-1": (
        {"structure": "tower:3", "inject": ("drop",), "fault_rate": 1.0, "max_faults": 1},
        1,
    ),
    "tower3-slip-0": (
        {"structure": "tower:3", "inject": ("slip",), "fault_rate": 1.0, "max_faults": 1},
        0,
    ),
    "tower3-nudge-0": (
        {"structure": "tower:3", "inject": ("nudge",), "fault_rate": 1.0, "max_faults": 1},
        0,
    ),
    "tower3-miss-0": (
        {"structure": "tower:3", "inject": ("miss",), "fault_rate": 1.0, "max_faults": 1},
        0,
    ),
    "tower3-noise-0": (
        {"structure": "tower:3", "inject": ("noise",), "fault_rate": 1.0, "max_faults": 1},
        0,
    ),
    # the finger hook: the last release stops at 28.1 of 35 mm, the pads holding the block;
    # pressed onto its support, the fingers open (recorded again in issue 32: it had taken
    # 28.1 mm as free, and the block rode away on the fingers)
    "wall-vision-38": ({"structure": "wall"}, 38),
    "wall-drop-nudge-fixed-5": (
        {"structure": "wall", "planner": "fixed", "inject": ("drop", "nudge"), "fault_rate": 0.2},
        5,
    ),
}


def record(name: str) -> dict:
    """Run case `name` and keep what the robot did and what the scorer found, as JSON."""
    kwargs, seed = CASES[name]
    request = RunRequest(
        **{k: v for k, v in kwargs.items() if k in RunRequest.__dataclass_fields__}
    )
    config = build_config(request)
    extra = {k: v for k, v in kwargs.items() if k not in RunRequest.__dataclass_fields__}
    if extra:
        from dataclasses import replace

        config = replace(config, **extra)
    return summary(run_episode(config, seed))


def summary(r: EpisodeRecord) -> dict:
    """What the robot did in `r`, in the form `golden.json` keeps."""
    return {
        "success": r.success,
        "failure": r.failure,
        "timesteps": r.timesteps,
        "extra_timesteps": r.extra_timesteps,
        "batches": r.batches,
        "order": [list(o) for o in r.order],
        "steps": [[s.kind, s.block, s.slot, s.timesteps, s.failure, s.recovery] for s in r.steps],
        "verdicts": [[i.slot, i.block, i.robot_ok, i.truth_ok, i.reason] for i in r.inspections],
        "recoveries": [[c.trigger, c.slot, c.block, c.detail, c.at_timestep] for c in r.recoveries],
        "faults": [[f.kind, f.at_timestep, f.effective, f.detected, f.trigger] for f in r.faults],
        "blocks_ok": [b.ok for b in r.blocks],
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write", action="store_true", help="write golden.json anew")
    parser.add_argument("names", nargs="*", help="cases to run (default: all)")
    args = parser.parse_args(argv)
    names = args.names or list(CASES)
    old = json.loads(GOLDEN.read_text()) if GOLDEN.exists() else {}
    for name in names:
        got = record(name)
        same = old.get(name) == got
        print(
            f"{name}: {got['timesteps']} timesteps, success {got['success']}",
            "same" if same else "CHANGED",
            flush=True,
        )
        old[name] = got
    if args.write:
        GOLDEN.write_text(json.dumps(old, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
