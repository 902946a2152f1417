"""The `policy` planner: a neural sequencing policy trained across structures.

The policy scores every feasible (block, slot) pair of a state from size-independent features
(`pair_features`) with a shared attention network (`policy_net`), so it plans structures of
any size, larger than any it was trained on (`experiments/policy.py` trains it). Decoding, as
is standard in neural combinatorial optimisation: the greedy (argmax) rollout plus `samples`
rollouts sampled from the policy, all run as one batch, keeping the cheapest plan; sampling
draws from the planner's seed, so the same seed gives the same plan.

Needs torch (the `baselines` extra), imported when a plan is first made. Without `policy` the
planner loads the small policy shipped in `planning/models/policy.pt`.
"""

from __future__ import annotations

import functools
import importlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from assemblyrl.errors import MissingDependencyError, PlanningError
from assemblyrl.inputs import show_path
from assemblyrl.planning.pair_features import FEATURES, MAX_PAIRS, N_FEATURES, PairFeatures
from assemblyrl.planning.problem import Plan, SequencingProblem, State, plan_from_actions

#: the policy that ships with the package
SHIPPED_POLICY = Path(__file__).parent / "models" / "policy.pt"
#: what a policy file says it is, and its layout version
FORMAT, VERSION = "assemblyrl-pair-policy", 1
#: sampled rollouts besides the argmax one (measured under 1 s for 30 blocks on 2 cores)
DEFAULT_SAMPLES = 15
#: a policy file larger than this is not one of ours
MAX_POLICY_BYTES = 16 << 20


def require_torch() -> None:
    """Refuse at once, naming the extra, if torch is missing."""
    try:
        importlib.import_module("torch")
    except ImportError:
        raise MissingDependencyError("torch", "baselines") from None


def save_policy(scorer, path: Path) -> None:
    """Write a scorer's weights and sizes as a policy file (atomically)."""
    import io

    import torch

    from assemblyrl.outputs import atomic_write_bytes

    buffer = io.BytesIO()
    payload = {
        "format": FORMAT,
        "version": VERSION,
        "features": list(FEATURES),
        "config": scorer.config.to_dict(),
        "state_dict": {k: v.detach().cpu() for k, v in scorer.state_dict().items()},
    }
    torch.save(payload, buffer)
    atomic_write_bytes(path, buffer.getvalue())


def load_policy(path: Path | None = None):
    """The scorer of a policy file (None: the shipped one), in eval mode.

    Raises:
        MissingDependencyError: torch is not installed.
        PlanningError: the file is missing, unreadable, or not a policy of these features.
    """
    require_torch()
    path = SHIPPED_POLICY if path is None else Path(path)
    try:
        stat = path.stat()
    except OSError as exc:
        raise PlanningError(f"policy file {show_path(path)}: {exc.strerror or exc}") from None
    return _load(str(path.resolve()), stat.st_mtime_ns, stat.st_size)


@functools.lru_cache(maxsize=4)
def _load(path: str, mtime_ns: int, size: int):
    import torch

    from assemblyrl.planning.policy_net import NetConfig, PairScorer

    where = f"policy file {show_path(path)}"
    if size > MAX_POLICY_BYTES:
        raise PlanningError(f"{where} is {size} bytes, too large to be a policy file")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises many kinds on a damaged or foreign file
        raise PlanningError(f"{where} cannot be read as a policy: {type(exc).__name__}") from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise PlanningError(f"{where} is not an assemblyrl policy file")
    if payload.get("version") != VERSION or payload.get("features") != list(FEATURES):
        raise PlanningError(f"{where} was made for other features; train it again")
    try:
        scorer = PairScorer(NetConfig(**payload["config"]))
        scorer.load_state_dict(payload["state_dict"])
    except (KeyError, TypeError, ValueError, RuntimeError, AssertionError) as exc:
        # torch asserts on shapes it cannot build (attention heads that do not divide)
        detail = " ".join(str(exc).split()) or type(exc).__name__
        raise PlanningError(f"{where} has damaged weights: {detail}") from None
    scorer.eval()
    return scorer


@dataclass(frozen=True)
class PolicyPlanner:
    """The `policy` planner.

    Attributes:
        policy: the policy file; None: the shipped one.
        samples: sampled rollouts besides the argmax one (0: argmax only).
        max_pairs: the most candidates a state shows the policy, the cheapest (as in
            training); None: every feasible pair.
    """

    policy: Path | None = None
    samples: int = DEFAULT_SAMPLES
    max_pairs: int | None = MAX_PAIRS

    def __post_init__(self) -> None:
        if not isinstance(self.samples, int) or isinstance(self.samples, bool):
            raise PlanningError(f"samples must be a whole number, not {self.samples!r}")
        if not 0 <= self.samples <= 1000:
            raise PlanningError(f"samples must be 0 to 1000, not {self.samples!r}")
        if self.max_pairs is not None and (
            not isinstance(self.max_pairs, int) or self.max_pairs < 1
        ):
            raise PlanningError(
                f"max_pairs must be a positive whole number, not {self.max_pairs!r}"
            )

    def plan(self, problem: SequencingProblem, rng: np.random.Generator | int = 0) -> Plan:
        """The cheapest of the argmax rollout and the sampled ones; same seed, same plan."""
        import torch

        scorer = load_policy(self.policy)
        gen = np.random.default_rng(rng)
        features = PairFeatures(problem)
        rollouts = 1 + int(self.samples)
        states = [problem.initial_state()] * rollouts
        actions: list[list[int]] = [[] for _ in range(rollouts)]
        with torch.inference_mode():
            for _ in problem.slots:
                choices = [features.candidates(s, self.max_pairs) for s in states]
                tokens = _batch(features, states, choices)
                logits = scorer(torch.from_numpy(tokens))[0].double().numpy()
                picks = _pick(logits, [len(c) for c in choices], gen)
                for i, pick in enumerate(picks):
                    action = int(choices[i][pick])
                    actions[i].append(action)
                    states[i] = problem.next_state(states[i], action)
        plans = [plan_from_actions(problem, a) for a in actions]
        return min(plans, key=lambda p: p.cost)  # ties: the argmax rollout first


def _batch(features: PairFeatures, states: list[State], choices: list[np.ndarray]) -> np.ndarray:
    """Feature rows of every rollout's candidates, zero-padded to the longest."""
    width = max(len(c) for c in choices)
    tokens = np.zeros((len(states), width, N_FEATURES), dtype=np.float32)
    cache: dict[State, np.ndarray] = {}
    for i, (state, actions) in enumerate(zip(states, choices, strict=True)):
        rows = cache.get(state)
        if rows is None:
            rows = cache[state] = features.features(state, actions)
        tokens[i, : len(actions)] = rows
    return tokens


def _pick(logits: np.ndarray, counts: list[int], gen: np.random.Generator) -> list[int]:
    """Row 0 takes the argmax, the others sample from the softmax over their candidates."""
    picks = []
    for i, n in enumerate(counts):
        row = logits[i, :n]
        if i == 0:
            picks.append(int(np.argmax(row)))
            continue
        p = np.exp(row - row.max())
        picks.append(int(gen.choice(n, p=p / p.sum())))
    return picks
