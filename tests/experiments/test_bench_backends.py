"""The same small grid on local processes and on a local Ray cluster gives the same numbers:
every CSV but timing.csv (wall-clock seconds) is byte for byte the same, and so are the
report's tables."""

from __future__ import annotations

import pytest

from assemblyrl.experiments.bench import BenchRequest, bench
from assemblyrl.experiments.bench.grid import Grid

pytestmark = [pytest.mark.sim, pytest.mark.slow]

#: one job of every kind, as small as each can be (fault runs are episodes: none here)
TINY = Grid(
    name="tiny",
    layouts=1,
    baseline_timesteps=400,  # past the first 350-step episode: the learner trains
    baseline_eval=1,
    fault_layouts=1,
    detection_scenes=2,
    convergence_seeds=1,
    scaling=("wall:2x3",),
    scaling_time_limit=5.0,
    robots=("panda",),
    structures=("tower",),
    planners=("random", "greedy"),  # random: its draws are seeded the same on both
    algorithms=("ddpg",),
    fault_kinds=(),
)


def _tables(text: str) -> list[str]:
    """The report's table rows, but the planners' seconds (wall clock)."""
    return [line for line in text.splitlines() if line.startswith("|") and "wall:2x3" not in line]


def test_local_and_ray_give_the_same_numbers(tmp_path, monkeypatch):
    pytest.importorskip("ray")
    monkeypatch.setenv("ASSEMBLYRL_CACHE", str(tmp_path / "cache"))
    runs = {}
    for backend in ("local", "ray"):
        summary = bench(BenchRequest(out=tmp_path / backend, backend=backend, workers=2, grid=TINY))
        assert summary.failed == 0 and summary.done == summary.jobs
        runs[backend] = tmp_path / backend
    local, ray = runs["local"], runs["ray"]
    csvs = sorted(p.name for p in local.glob("*.csv"))
    assert "methods.csv" in csvs and "timing.csv" in csvs
    for name in csvs:
        if name != "timing.csv":
            assert (local / name).read_text() == (ray / name).read_text(), name
    assert "| random | 1/1 |" in (local / "RESULTS.md").read_text()
    assert _tables((local / "RESULTS.md").read_text()) == _tables((ray / "RESULTS.md").read_text())
    assert len(list(local.glob("*.png"))) >= 2 and len(list(ray.glob("*.png"))) >= 2
