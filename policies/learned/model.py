"""The network of the learned policies: a small MLP from (state features, instruction embedding) to a
short chunk of OSC_POSE actions, and the weight-file format.

Why this shape: the inputs are low-dimensional and already object-relative (features.py), so an MLP
is enough; the language embedding goes through its own small projection so that 384 near-identical
numbers ("open …" vs "close …" embeddings are ~0.9 cosine-similar) are turned into a few
discriminative ones before they meet the state. Inputs are standardised with statistics of the
training set stored in the weight file. A chunk of k actions (action chunking) smooths the gripper
and lets the second policy execute open-loop for a few steps.

A policy may instead hold one such net per skill family (``FamilyBCNet``: e.g. drawer and microwave
opening/closing, the stove knob, pick-and-place), each trained on only its family's demos, so that
one skill's data cannot pull another's actions; the subtask's skill picks the net at reset.

Weight files: format 1 holds one BCNet; format 2 a FamilyBCNet (its families and one state dict per
member). Both load; a single net is still written as format 1.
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
SINGLE_FORMAT = 1
FAMILY_FORMAT = 2
FORMAT_VERSION = FAMILY_FORMAT  # the newest format; load_weights reads every one of FORMATS
FORMATS = (SINGLE_FORMAT, FAMILY_FORMAT)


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

    def family_of(self, skill: str, lang: torch.Tensor) -> str | None:
        """One net serves every skill: no family."""
        return None

    def for_skill(self, skill: str, lang: torch.Tensor) -> BCNet:
        return self


class FamilyBCNet(nn.Module):
    """One BCNet per skill family (same NetConfig each); ``for_skill`` picks the one a subtask runs.

    A skill no family lists still gets a net, never a refusal: the family whose demos' instructions
    are nearest (cosine) to its instruction — what the net then does is down to that family's data.
    """

    lang_centroids: torch.Tensor

    def __init__(self, cfg: NetConfig, families: dict[str, tuple[str, ...]]):
        super().__init__()
        if not families:
            raise InvalidInput("a FamilyBCNet needs at least one family", field="families")
        self.cfg = cfg
        self.families = {name: tuple(skills) for name, skills in families.items()}
        self.nets = nn.ModuleDict({name: BCNet(cfg) for name in self.families})
        # Mean instruction embedding of each family's demos (row order = families' order).
        self.register_buffer("lang_centroids", torch.zeros(len(self.families), cfg.lang_dim))

    def family_of(self, skill: str, lang: torch.Tensor) -> str:
        """The family listing ``skill``; else the one whose demo instructions are nearest to ``lang``."""
        for name, skills in self.families.items():
            if skill in skills:
                return name
        sim = torch.nn.functional.cosine_similarity(self.lang_centroids, lang.reshape(1, -1), dim=-1)
        return list(self.families)[int(torch.argmax(sim))]

    def for_skill(self, skill: str, lang: torch.Tensor) -> BCNet:
        return self.nets[self.family_of(skill, lang)]  # type: ignore[return-value]

    def forward(self, state: torch.Tensor, lang: torch.Tensor, skills: list[str]) -> torch.Tensor:
        """Each sample through its skill's net (``skills``: one per row)."""
        out = torch.empty(len(state), self.cfg.chunk, ACTION_DIM)
        for name in self.families:
            rows = [i for i, sk in enumerate(skills) if self.family_of(sk, lang[i]) == name]
            if rows:
                idx = torch.tensor(rows)
                out[idx] = self.nets[name](state[idx], lang[idx])
        return out


def _half(net: nn.Module) -> dict[str, torch.Tensor]:
    return {k: v.detach().to(torch.float16) if v.is_floating_point() else v for k, v in net.state_dict().items()}


def save_weights(net: BCNet | FamilyBCNet, path: str | Path, meta: dict[str, Any]) -> Path:
    """Write a weight file: half-precision parameters (small, in the repo) plus metadata."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    if isinstance(net, FamilyBCNet):
        blob = {"format": FAMILY_FORMAT, "config": asdict(net.cfg),
                "families": {k: list(v) for k, v in net.families.items()}, "state_dict": _half(net), "meta": meta}
    else:
        blob = {"format": SINGLE_FORMAT, "config": asdict(net.cfg), "state_dict": _half(net), "meta": meta}
    torch.save(blob, p)
    return p


def load_weights(path: str | Path) -> tuple[BCNet | FamilyBCNet, dict[str, Any]]:
    """Load a weight file written by save_weights (weights_only: no code runs from the file)."""
    p = Path(path)
    if not p.is_file():
        raise InvalidInput(f"weight file {str(p)!r} does not exist; run `roboharness train …`", field="weights")
    blob = torch.load(p, map_location="cpu", weights_only=True)
    if blob.get("format") not in FORMATS:
        raise InvalidInput(f"weight file {str(p)!r} has format {blob.get('format')!r}, "
                           f"expected one of {FORMATS}", field="weights")
    cfg = NetConfig(**blob["config"])
    net: BCNet | FamilyBCNet
    if blob["format"] == FAMILY_FORMAT:
        net = FamilyBCNet(cfg, {k: tuple(v) for k, v in blob["families"].items()})
    else:
        net = BCNet(cfg)
    net.load_state_dict({k: v.float() if v.is_floating_point() else v for k, v in blob["state_dict"].items()})
    net.eval()
    return net, dict(blob["meta"])
