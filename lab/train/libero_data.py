"""bc_libero's training set: recorded whole-task episodes (lab/train/libero_demos.py) as samples.

Every recorded step is a sample seen two ways, so one demonstration teaches both uses of the policy:

    task view     the LIBERO instruction, no roles, labels chunked over the whole episode — what the
                  policy sees when it is given a whole task (only episodes whose task succeeded);
    subtask view  a templated wording of the step's planned subtask (subtask_wordings), its skill,
                  the tokens of its object and target flagged, labels chunked within the subtask —
                  what the harness's run_policy gives it (only subtasks that succeeded).

Tokens are stored without their role columns (added per view when a batch is drawn) in half
precision; texts (token names and instructions) are indices into vocabularies embedded once by MiniLM.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from core.errors import InvalidInput
from lab.train.bc import chunk_labels
from lab.train.dataset import Demos
from policies.learned.instructions import subtask_wordings
from policies.learned.language import embed_many
from policies.learned.scene_tokens import ROLE_SLICE, TOKEN_DIM, layout_of, subtask_roles, tokens
from sim.subtasks import SKILLS, Subtask

BASE_DIM = TOKEN_DIM - 2  # a token without its two role columns


@dataclass
class LiberoData:
    tokens: np.ndarray  # (S, N, BASE_DIM) float16
    text_ids: np.ndarray  # (S, N) int32 into ``texts``
    pad: np.ndarray  # (S, N) bool, True = no token
    roles: np.ndarray  # (S, N, 2) bool: the subtask view's object and target tokens
    robot: np.ndarray  # (S, 16) float32
    task_lang: np.ndarray  # (S,) int32 into ``instructions``
    sub_lang: np.ndarray  # (S,) int32 into ``instructions``
    skill: np.ndarray  # (S,) int8 into SKILLS
    labels_task: np.ndarray  # (S, chunk, 7) float32
    labels_sub: np.ndarray  # (S, chunk, 7) float32
    task_ok: np.ndarray  # (S,) bool: usable in the task view
    sub_ok: np.ndarray  # (S,) bool: usable in the subtask view
    episode: np.ndarray  # (S,) int32
    texts: list[str]
    instructions: list[str]
    episodes: list[str]  # file names, per episode

    @property
    def n(self) -> int:
        return len(self.robot)

    def samples(self) -> np.ndarray:
        """Indices into the two views: i < S is sample i in the task view, S + i in the subtask view."""
        s = self.n
        return np.concatenate([np.nonzero(self.task_ok)[0], s + np.nonzero(self.sub_ok)[0]])

    def save(self, path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".tmp.npz")
        arrays = {k: getattr(self, k) for k in ("tokens", "text_ids", "pad", "roles", "robot", "task_lang",
                                                 "sub_lang", "skill", "labels_task", "labels_sub", "task_ok",
                                                 "sub_ok", "episode")}
        np.savez(tmp, **arrays, texts=np.array(self.texts), instructions=np.array(self.instructions),
                 episodes=np.array(self.episodes))
        tmp.replace(path)

    @classmethod
    def load(cls, path: Path) -> LiberoData:
        z = np.load(path, allow_pickle=False)
        lists: dict[str, Any] = {k: [str(x) for x in z[k]] for k in ("texts", "instructions", "episodes")}
        arrays: dict[str, Any] = {k: z[k] for k in z.files if k not in lists}
        return cls(**arrays, **lists)


def digest(files: Sequence[Path], chunk: int, lead: int) -> str:
    h = hashlib.sha1(f"{chunk}|{lead}|v1".encode())
    for f in files:
        h.update(f"{f.parent.parent.name}/{f.parent.name}/{f.name}:{f.stat().st_size}".encode())
    return h.hexdigest()[:12]


def _labels(actions: np.ndarray, segment: np.ndarray, chunk: int, lead: int) -> np.ndarray:
    demos = Demos(states=np.zeros((len(actions), 0), np.float32), actions=actions, episode=segment,
                  instructions=[], skills=[], spec_keys=[])
    return chunk_labels(demos, chunk, lead)


def build(files: Sequence[Path], *, chunk: int, lead: int, seed: int = 0) -> LiberoData:
    """Read episode files into one training set (every step, both views)."""
    if not files:
        raise InvalidInput("no recorded episodes to train on; generate demonstrations first", field="demos")
    rng = np.random.default_rng(seed)
    texts: dict[str, int] = {}
    instr: dict[str, int] = {}
    parts: list[dict[str, np.ndarray]] = []
    n_max = 0
    names: list[str] = []
    for ep_i, f in enumerate(files):
        with np.load(f, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            arr = {k: z[k] for k in ("robot", "pos", "quat", "box", "joints", "action", "stage")}
            bodies, joints = [str(b) for b in z["bodies"]], [str(j) for j in z["joint_names"]]
        names.append(f"{f.parent.parent.name}/{f.parent.name}/{f.name}")
        T = len(arr["robot"])
        if T == 0:
            continue
        layout = layout_of(bodies, joints)
        tok = tokens(layout, arr["robot"], arr["pos"], arr["quat"], arr["box"], arr["joints"])
        n_max = max(n_max, layout.n)
        tid = np.array([texts.setdefault(t, len(texts)) for t in layout.texts()], np.int32)
        plan = meta["plan"]
        stage = arr["stage"].astype(np.int64)
        roles = np.zeros((T, layout.n, 2), bool)
        sub_lang = np.zeros(T, np.int32)
        skill = np.zeros(T, np.int8)
        sub_ok = np.zeros(T, bool)
        for k, p in enumerate(plan):
            at = stage == k
            if not at.any():
                continue
            st = Subtask(p["skill"], p["obj"], p["target"])
            words = subtask_wordings(st)
            sub_lang[at] = instr.setdefault(words[int(rng.integers(len(words)))], len(instr))
            skill[at] = SKILLS.index(st.skill)
            try:
                roles[at] = subtask_roles(layout, st) > 0
                sub_ok[at] = bool(p["success"])
            except Exception:  # a target the tokens cannot flag (an unperceived table zone): no subtask view
                sub_ok[at] = False
        parts.append({
            "tokens": tok[..., :BASE_DIM], "text_ids": np.broadcast_to(tid, (T, layout.n)),
            "roles": roles, "robot": arr["robot"].astype(np.float32),
            "task_lang": np.full(T, instr.setdefault(meta["instruction"], len(instr)), np.int32),
            "sub_lang": sub_lang, "skill": skill,
            "labels_task": _labels(arr["action"], np.zeros(T, np.int64), chunk, lead),
            "labels_sub": _labels(arr["action"], stage, chunk, lead),
            "task_ok": np.full(T, bool(meta["success"])), "sub_ok": sub_ok,
            "episode": np.full(T, ep_i, np.int32),
        })
    S = sum(len(p["robot"]) for p in parts)
    out_tokens = np.zeros((S, n_max, BASE_DIM), np.float16)
    out_text = np.zeros((S, n_max), np.int32)
    out_pad = np.ones((S, n_max), bool)
    out_roles = np.zeros((S, n_max, 2), bool)
    i = 0
    for p in parts:
        T, n = p["tokens"].shape[:2]
        out_tokens[i:i + T, :n] = p["tokens"]
        out_text[i:i + T, :n] = p["text_ids"]
        out_pad[i:i + T, :n] = False
        out_roles[i:i + T, :n] = p["roles"]
        i += T

    def cat(k: str) -> np.ndarray:
        return np.concatenate([p[k] for p in parts])

    return LiberoData(tokens=out_tokens, text_ids=out_text, pad=out_pad, roles=out_roles, robot=cat("robot"),
                      task_lang=cat("task_lang"), sub_lang=cat("sub_lang"), skill=cat("skill"),
                      labels_task=cat("labels_task"), labels_sub=cat("labels_sub"), task_ok=cat("task_ok"),
                      sub_ok=cat("sub_ok"), episode=cat("episode"), texts=list(texts), instructions=list(instr),
                      episodes=names)


def batch(data: LiberoData, idx: np.ndarray) -> dict[str, np.ndarray]:
    """The arrays of samples ``idx`` (indices from :meth:`LiberoData.samples`), roles set per view."""
    s = data.n
    sub = idx >= s
    i = np.where(sub, idx - s, idx)
    tok = np.zeros((len(i), data.tokens.shape[1], TOKEN_DIM), np.float32)
    tok[..., :BASE_DIM] = data.tokens[i]
    tok[..., ROLE_SLICE] = data.roles[i] & sub[:, None, None]
    skill = np.zeros((len(i), len(SKILLS)), np.float32)
    skill[np.nonzero(sub)[0], data.skill[i[sub]]] = 1.0
    return {
        "robot": data.robot[i], "lang": np.where(sub, data.sub_lang[i], data.task_lang[i]), "skill": skill,
        "tokens": tok, "text_ids": data.text_ids[i], "pad": data.pad[i],
        "labels": np.where(sub[:, None, None], data.labels_sub[i], data.labels_task[i]),
    }


def embeddings(texts: Sequence[str]) -> np.ndarray:
    return embed_many(list(texts))
