"""The neural sequencing policy's network: a shared scorer over any number of candidate pairs.

Each candidate (block, slot) pair is a token of `pair_features.FEATURES`. A shared MLP embeds
every token, one multi-head self-attention layer lets each pair see the others (which blocks
and slots compete), and a shared head scores each pair against the pooled state; the logits
of a state are those scores, so one set of weights plans a state of any size. The value head
reads the mean and max of the tokens (it is used in training only).

Imports torch at module level: import this module only where the `baselines` extra is known to
be installed (`planning.policy.require_torch`).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from torch import nn

from assemblyrl.planning.pair_features import N_FEATURES, VALID


@dataclass(frozen=True)
class NetConfig:
    """Sizes of the pair scorer.

    Attributes:
        n_features: features per pair token.
        hidden: width of the token embedding and the heads.
        heads: attention heads (must divide `hidden`).
    """

    n_features: int = N_FEATURES
    hidden: int = 48
    heads: int = 4

    def to_dict(self) -> dict[str, int]:
        """Plain values, as the model file stores them."""
        return asdict(self)


class PairScorer(nn.Module):
    """Logits per candidate pair and a state value.

    Args:
        config: the sizes.
    """

    def __init__(self, config: NetConfig = NetConfig()) -> None:
        super().__init__()
        self.config = config
        h = config.hidden
        self.embed = nn.Sequential(nn.Linear(config.n_features, h), nn.ReLU(), nn.Linear(h, h))
        self.attention = nn.MultiheadAttention(h, config.heads, batch_first=True)
        self.norm = nn.LayerNorm(h)
        self.score = nn.Sequential(nn.Linear(2 * h, h), nn.ReLU(), nn.Linear(h, 1))
        self.value = nn.Sequential(nn.Linear(2 * h, h), nn.ReLU(), nn.Linear(h, 1))

    def encode(self, tokens: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Token embeddings after attention, their masked mean, and the validity mask.

        Args:
            tokens: (batch, pairs, n_features); padding rows have 0 in the `valid` column.
        """
        valid = tokens[..., VALID] > 0.5
        # a batch row of padding only (never a real state) would make attention NaN
        valid = valid | (~valid.any(dim=1, keepdim=True) & _first(valid))
        x = self.embed(tokens)
        attended, _ = self.attention(x, x, x, key_padding_mask=~valid, need_weights=False)
        x = self.norm(x + attended)
        weight = valid.unsqueeze(-1).to(x.dtype)
        mean = (x * weight).sum(dim=1) / weight.sum(dim=1).clamp(min=1.0)
        return x, mean, valid

    def forward(self, tokens: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(logits (batch, pairs), values (batch, 1)); padding pairs get -1e8."""
        x, mean, valid = self.encode(tokens)
        context = mean.unsqueeze(1).expand_as(x)
        logits = self.score(torch.cat([x, context], dim=-1)).squeeze(-1)
        logits = logits.masked_fill(~valid, -1e8)
        peak = x.masked_fill(~valid.unsqueeze(-1), -1e4).max(dim=1).values
        return logits, self.value(torch.cat([mean, peak], dim=-1))


def _first(valid: torch.Tensor) -> torch.Tensor:
    first = torch.zeros_like(valid)
    first[:, 0] = True
    return first
