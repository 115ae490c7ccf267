"""The network of the learned policies: a small MLP from (state features, instruction embedding) to a
short chunk of OSC_POSE actions, and the weight-file format.

Why this shape: the inputs are low-dimensional and already object-relative (features.py), so an MLP
is enough; the language embedding goes through its own small projection so that 384 near-identical
numbers ("open …" vs "close …" embeddings are ~0.9 cosine-similar) are turned into a few
discriminative ones before they meet the state. Inputs are standardised with statistics of the
training set stored in the weight file. A chunk of k actions (action chunking) smooths the gripper
and lets the second policy execute open-loop for a few steps.

A net may also read the subtask's skill as a one-hot over a vocabulary stored with it
(``NetConfig.skills``): the run_policy tool hands every policy a structured subtask, and the projected
embedding alone did not keep "open" and "close" of one drawer apart (they share start and end states).

Weight files: format 1 is a net without a skill input (its config has no ``skills``), format 3 one with
it; both load, and a net without skills is still written as format 1, so its file is unchanged.
(Format 2 was the per-skill-family file of f116e95, reverted in a99f47f; it is not read.)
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
PLAIN_FORMAT = 1
SKILL_FORMAT = 3
FORMAT_VERSION = SKILL_FORMAT  # the newest format; load_weights reads every one of FORMATS
FORMATS = (PLAIN_FORMAT, SKILL_FORMAT)


@dataclass(frozen=True)
class NetConfig:
    state_dim: int = STATE_DIM
    lang_dim: int = LANG_DIM
    lang_proj: int = 32
    hidden: int = 256
    layers: int = 3
    chunk: int = 1
    skills: tuple[str, ...] = ()  # the skill vocabulary of the one-hot input; () = no skill input


class BCNet(nn.Module):
    """state (B, S) + language (B, L) [+ skill one-hot (B, K)] -> actions (B, chunk, 7) in [-1, 1]."""

    state_mean: torch.Tensor
    state_std: torch.Tensor

    def __init__(self, cfg: NetConfig):
        super().__init__()
        self.cfg = cfg
        self.register_buffer("state_mean", torch.zeros(cfg.state_dim))
        self.register_buffer("state_std", torch.ones(cfg.state_dim))
        self.lang = nn.Sequential(nn.Linear(cfg.lang_dim, cfg.lang_proj), nn.Tanh())
        dims = [cfg.state_dim + cfg.lang_proj + len(cfg.skills)] + [cfg.hidden] * cfg.layers
        body: list[nn.Module] = []
        for a, b in zip(dims[:-1], dims[1:], strict=True):
            body += [nn.Linear(a, b), nn.GELU()]
        self.body = nn.Sequential(*body)
        self.head = nn.Linear(cfg.hidden, cfg.chunk * ACTION_DIM)

    def set_normalisation(self, mean: torch.Tensor, std: torch.Tensor) -> None:
        self.state_mean.copy_(mean)
        self.state_std.copy_(torch.clamp(std, min=1e-3))

    def skill_onehot(self, skills: list[str]) -> torch.Tensor:
        """(len(skills), K): each skill's row of the vocabulary; a skill outside it is all zeros (the net
        still acts, on language and state alone — never a refusal)."""
        out = torch.zeros(len(skills), len(self.cfg.skills))
        for i, sk in enumerate(skills):
            if sk in self.cfg.skills:
                out[i, self.cfg.skills.index(sk)] = 1.0
        return out

    def forward(self, state: torch.Tensor, lang: torch.Tensor, skill: torch.Tensor | None = None) -> torch.Tensor:
        x = (state - self.state_mean) / self.state_std
        parts = [x, self.lang(lang)]
        if self.cfg.skills:
            if skill is None:
                raise InvalidInput("this net reads the subtask's skill: pass skill_onehot(...)", field="skill")
            parts.append(skill)
        h = self.body(torch.cat(parts, dim=-1))
        return torch.tanh(self.head(h)).view(-1, self.cfg.chunk, ACTION_DIM)


def save_weights(net: BCNet, path: str | Path, meta: dict[str, Any]) -> Path:
    """Write a weight file: half-precision parameters (small, in the repo) plus metadata."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().to(torch.float16) if v.is_floating_point() else v
             for k, v in net.state_dict().items()}
    config = asdict(net.cfg)
    if net.cfg.skills:
        config["skills"] = list(net.cfg.skills)
        fmt = SKILL_FORMAT
    else:  # a net without the skill input keeps the format-1 file it always had
        del config["skills"]
        fmt = PLAIN_FORMAT
    torch.save({"format": fmt, "config": config, "state_dict": state, "meta": meta}, p)
    return p


def load_weights(path: str | Path) -> tuple[BCNet, dict[str, Any]]:
    """Load a weight file written by save_weights (weights_only: no code runs from the file)."""
    p = Path(path)
    if not p.is_file():
        raise InvalidInput(f"weight file {str(p)!r} does not exist; run `roboharness train …`", field="weights")
    blob = torch.load(p, map_location="cpu", weights_only=True)
    if blob.get("format") not in FORMATS:
        raise InvalidInput(f"weight file {str(p)!r} has format {blob.get('format')!r}, "
                           f"expected one of {FORMATS}", field="weights")
    config = dict(blob["config"])
    if blob["format"] == SKILL_FORMAT and not config.get("skills"):
        raise InvalidInput(f"weight file {str(p)!r} has format {SKILL_FORMAT} but no skill vocabulary",
                           field="weights")
    config["skills"] = tuple(config.get("skills", ()))
    net = BCNet(NetConfig(**config))
    net.load_state_dict({k: v.float() if v.is_floating_point() else v for k, v in blob["state_dict"].items()})
    net.eval()
    return net, dict(blob["meta"])
