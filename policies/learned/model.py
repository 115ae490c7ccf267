"""The network of the learned policies: a small MLP from (state features, instruction embedding) to a
short chunk of OSC_POSE actions, and the weight-file format.

Why this shape: the inputs are low-dimensional and already object-relative (features.py), so an MLP
is enough; the language embedding goes through its own small projection so that 384 near-identical
numbers ("open …" vs "close …" embeddings are ~0.9 cosine-similar) are turned into a few
discriminative ones before they meet the state. Inputs are standardised with statistics of the
training set stored in the weight file. A chunk of k actions (action chunking) smooths the gripper
and lets the second policy execute open-loop for a few steps.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import torch
from torch import nn

from core.errors import InvalidInput
from policies.learned.features import STATE_DIM
from policies.learned.language import LANG_DIM

ACTION_DIM = 7
FORMAT_VERSION = 1


@dataclass(frozen=True)
class NetConfig:
    state_dim: int = STATE_DIM
    lang_dim: int = LANG_DIM
    lang_proj: int = 32
    hidden: int = 256
    layers: int = 3
    chunk: int = 1


class BCNet(nn.Module):
    """state (B, S) + language (B, L) -> actions (B, chunk, 7) in [-1, 1]."""

    state_mean: torch.Tensor
    state_std: torch.Tensor

    def __init__(self, cfg: NetConfig):
        super().__init__()
        self.cfg = cfg
        self.register_buffer("state_mean", torch.zeros(cfg.state_dim))
        self.register_buffer("state_std", torch.ones(cfg.state_dim))
        self.lang = nn.Sequential(nn.Linear(cfg.lang_dim, cfg.lang_proj), nn.Tanh())
        dims = [cfg.state_dim + cfg.lang_proj] + [cfg.hidden] * cfg.layers
        body: list[nn.Module] = []
        for a, b in zip(dims[:-1], dims[1:], strict=True):
            body += [nn.Linear(a, b), nn.GELU()]
        self.body = nn.Sequential(*body)
        self.head = nn.Linear(cfg.hidden, cfg.chunk * ACTION_DIM)

    def set_normalisation(self, mean: torch.Tensor, std: torch.Tensor) -> None:
        self.state_mean.copy_(mean)
        self.state_std.copy_(torch.clamp(std, min=1e-3))

    def forward(self, state: torch.Tensor, lang: torch.Tensor) -> torch.Tensor:
        x = (state - self.state_mean) / self.state_std
        h = self.body(torch.cat([x, self.lang(lang)], dim=-1))
        return torch.tanh(self.head(h)).view(-1, self.cfg.chunk, ACTION_DIM)


def save_weights(net: BCNet, path: str | Path, meta: dict[str, Any]) -> Path:
    """Write a weight file: half-precision parameters (small, in the repo) plus metadata."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().to(torch.float16) if v.is_floating_point() else v
             for k, v in net.state_dict().items()}
    torch.save({"format": FORMAT_VERSION, "config": asdict(net.cfg), "state_dict": state, "meta": meta}, p)
    return p


def load_weights(path: str | Path) -> tuple[BCNet, dict[str, Any]]:
    """Load a weight file written by save_weights (weights_only: no code runs from the file)."""
    p = Path(path)
    if not p.is_file():
        raise InvalidInput(f"weight file {str(p)!r} does not exist; run `roboharness train …`", field="weights")
    blob = torch.load(p, map_location="cpu", weights_only=True)
    if blob.get("format") != FORMAT_VERSION:
        raise InvalidInput(f"weight file {str(p)!r} has format {blob.get('format')!r}, "
                           f"expected {FORMAT_VERSION}", field="weights")
    net = BCNet(NetConfig(**blob["config"]))
    net.load_state_dict({k: v.float() if v.is_floating_point() else v for k, v in blob["state_dict"].items()})
    net.eval()
    return net, dict(blob["meta"])
