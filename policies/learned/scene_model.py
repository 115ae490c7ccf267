"""The network of bc_libero: a small transformer over scene tokens, read out by an instruction query.

    query  = robot state (16), instruction embedding (384) and, for a grounded subtask, its skill
             (one-hot; zeros for a whole task), projected to d
    tokens = token features (scene_tokens.py) and the token's text embedding, projected to d, plus the
             instruction's projection (every token knows what is asked)
    ``self_layers`` pre-norm transformer layers over the tokens (how things stand to each other), then
    ``read_layers`` blocks in which the query attends to them (padding masked; no positional encoding,
    so nothing depends on token order) -> an MLP -> a chunk of ``chunk`` OSC_POSE actions in [-1, 1].

Why this split: on two shared CPU cores the training budget is compute, and full self-attention over
query and tokens in three layers cost ~0.8 s per batch of 256; one token layer and two cheap readouts
keep relations between things at a fraction of that.

Token features and the robot state are standardised with statistics of the training set, stored in
the weight file. Weight files hold half-precision parameters, the config and the training record.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import torch
from torch import nn

from core.errors import InvalidInput
from policies.learned.language import LANG_DIM
from policies.learned.scene_tokens import ROBOT_DIM, TOKEN_DIM
from sim.subtasks import SKILLS

ACTION_DIM = 7
SCENE_FORMAT = 4  # distinct from the BCNet formats (policies/learned/model.py)


@dataclass(frozen=True)
class SceneNetConfig:
    token_dim: int = TOKEN_DIM
    robot_dim: int = ROBOT_DIM
    lang_dim: int = LANG_DIM
    d: int = 128
    heads: int = 4
    self_layers: int = 1  # token self-attention layers (relations between things: "the bowl next to the plate")
    read_layers: int = 2  # query cross-attention blocks reading the tokens out
    ff: int = 256
    chunk: int = 4
    skills: tuple[str, ...] = SKILLS  # the one-hot skill input of a grounded subtask (all 0: a whole task)


class _Read(nn.Module):
    """One readout block: the query attends to the tokens, then a feed-forward step (pre-norm, residual)."""

    def __init__(self, d: int, heads: int, ff: int):
        super().__init__()
        self.nq, self.nk = nn.LayerNorm(d), nn.LayerNorm(d)
        self.attn = nn.MultiheadAttention(d, heads, batch_first=True)
        self.nf = nn.LayerNorm(d)
        self.ff = nn.Sequential(nn.Linear(d, ff), nn.GELU(), nn.Linear(ff, d))

    def forward(self, q: torch.Tensor, kv: torch.Tensor, pad: torch.Tensor) -> torch.Tensor:
        k = self.nk(kv)
        q = q + self.attn(self.nq(q), k, k, key_padding_mask=pad, need_weights=False)[0]
        return q + self.ff(self.nf(q))


class SceneNet(nn.Module):
    """(robot (B,16), lang (B,384), skill (B,K), tokens (B,N,F), text ids (B,N) into vocab (V,384),
    pad (B,N) True = padding)
    -> (B, chunk, 7). Token texts come as indices into a vocabulary of embeddings so that each distinct
    text is projected once per batch, not once per token."""

    token_mean: torch.Tensor
    token_std: torch.Tensor
    robot_mean: torch.Tensor
    robot_std: torch.Tensor

    def __init__(self, cfg: SceneNetConfig):
        super().__init__()
        self.cfg = cfg
        for name, dim in (("token", cfg.token_dim), ("robot", cfg.robot_dim)):
            self.register_buffer(f"{name}_mean", torch.zeros(dim))
            self.register_buffer(f"{name}_std", torch.ones(dim))
        d = cfg.d
        self.robot_in = nn.Linear(cfg.robot_dim, d)
        self.skill_in = nn.Linear(len(cfg.skills), d, bias=False)
        self.lang_in = nn.Sequential(nn.Linear(cfg.lang_dim, d), nn.GELU(), nn.Linear(d, d))
        self.token_in = nn.Sequential(nn.Linear(cfg.token_dim, d), nn.GELU(), nn.Linear(d, d))
        self.text_in = nn.Linear(cfg.lang_dim, d)
        self.relate = nn.ModuleList(
            nn.TransformerEncoderLayer(d, cfg.heads, cfg.ff, dropout=0.0, activation="gelu", batch_first=True,
                                       norm_first=True) for _ in range(cfg.self_layers))
        self.read = nn.ModuleList(_Read(d, cfg.heads, cfg.ff) for _ in range(cfg.read_layers))
        self.norm = nn.LayerNorm(d)
        self.head = nn.Sequential(nn.Linear(d, 2 * d), nn.GELU(), nn.Linear(2 * d, cfg.chunk * ACTION_DIM))

    def set_normalisation(self, token_mean: torch.Tensor, token_std: torch.Tensor, robot_mean: torch.Tensor,
                          robot_std: torch.Tensor) -> None:
        self.token_mean.copy_(token_mean)
        self.token_std.copy_(torch.clamp(token_std, min=1e-3))
        self.robot_mean.copy_(robot_mean)
        self.robot_std.copy_(torch.clamp(robot_std, min=1e-3))

    def skill_onehot(self, skill: str | None) -> torch.Tensor:
        """(1, K): the subtask's skill; all zeros for a whole-task instruction or a skill outside the vocabulary."""
        out = torch.zeros(1, len(self.cfg.skills))
        if skill in self.cfg.skills:
            out[0, self.cfg.skills.index(skill)] = 1.0
        return out

    def forward(self, robot: torch.Tensor, lang: torch.Tensor, skill: torch.Tensor, tokens: torch.Tensor,
                text_ids: torch.Tensor, vocab: torch.Tensor, pad: torch.Tensor) -> torch.Tensor:
        instr = self.lang_in(lang)
        q = (self.robot_in((robot - self.robot_mean) / self.robot_std) + self.skill_in(skill) + instr)[:, None]
        t = self.token_in((tokens - self.token_mean) / self.token_std) + self.text_in(vocab)[text_ids] + instr[:, None]
        for layer in self.relate:
            t = layer(t, src_key_padding_mask=pad)
        for block in self.read:
            q = block(q, t, pad)
        return torch.tanh(self.head(self.norm(q[:, 0]))).view(-1, self.cfg.chunk, ACTION_DIM)


def save_scene_weights(net: SceneNet, path: str | Path, meta: dict[str, Any]) -> Path:
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().to(torch.float16) if v.is_floating_point() else v for k, v in net.state_dict().items()}
    config = {**asdict(net.cfg), "skills": list(net.cfg.skills)}
    torch.save({"format": SCENE_FORMAT, "config": config, "state_dict": state, "meta": meta}, p)
    return p


def load_scene_weights(path: str | Path) -> tuple[SceneNet, dict[str, Any]]:
    """Load a file written by save_scene_weights (weights_only: no code runs from the file)."""
    p = Path(path)
    if not p.is_file():
        raise InvalidInput(f"weight file {str(p)!r} does not exist; run `roboharness train bc_libero`",
                           field="weights")
    blob = torch.load(p, map_location="cpu", weights_only=True)
    if blob.get("format") != SCENE_FORMAT:
        raise InvalidInput(f"weight file {str(p)!r} has format {blob.get('format')!r}, expected {SCENE_FORMAT}",
                           field="weights")
    config = dict(blob["config"])
    config["skills"] = tuple(config.get("skills", SKILLS))
    net = SceneNet(SceneNetConfig(**config))
    net.load_state_dict({k: v.float() if v.is_floating_point() else v for k, v in blob["state_dict"].items()})
    net.eval()
    return net, dict(blob["meta"])
