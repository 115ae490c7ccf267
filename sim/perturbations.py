"""LIBERO-Plus's seven perturbation categories as a session setting ``Perturbation(category, severity)``.

Three kinds of effect, applied by the session at every reset:

* model edits (``background``, ``lighting``, ``camera``): MuJoCo model arrays, restored from a
  snapshot before each application so that perturbations never accumulate;
* state edits after the scene is placed (``robot_init``, ``layout``): joint and object positions;
* sensing (``language``, ``sensor_noise``): what the agent is told (a hand-written paraphrase of the
  instruction, from the test half of sim/human_paraphrases.yaml) and how noisy its images and pose
  estimates are.

Every random choice comes from a generator seeded by the episode seed, so a perturbed episode is
as repeatable as an unperturbed one. Severity 0 is exactly no change.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from core.errors import InvalidInput
from sim.human_paraphrases import perturbed
from sim.paraphrase import paraphrase
from sim.types import PERTURBATION_CATEGORIES, Perturbation

# Magnitudes at severity 1 (scaled linearly by severity).
ROBOT_INIT_JOINT_STD = 0.12  # rad per joint
LAYOUT_SHIFT = 0.06  # m, uniform in a square of this half-width
CAMERA_SHIFT = 0.12  # m
CAMERA_ROTATE = np.deg2rad(12.0)  # rad
LIGHT_SCALE = 0.7  # diffuse multiplied by (1 ± this)
LIGHT_TILT = np.deg2rad(45.0)
IMAGE_NOISE_STD = 30.0  # intensity levels of 255
POSE_NOISE_POS = 0.02  # m
POSE_NOISE_ROT = 0.15  # rad
JOINT_NOISE = 0.02  # m or rad, for articulation estimates

_BACKGROUND_KEYS = ("floor", "wall", "table")


def validate(perturbation: Perturbation | None) -> Perturbation | None:
    """Reject unknown categories and severities outside [0, 1] with a field-level error."""
    if perturbation is None:
        return None
    if not isinstance(perturbation, Perturbation):
        raise InvalidInput("perturbation must be a Perturbation(category, severity)", field="perturbation")
    if perturbation.category not in PERTURBATION_CATEGORIES:
        raise InvalidInput(f"unknown perturbation category {perturbation.category!r}; one of "
                           f"{', '.join(PERTURBATION_CATEGORIES)}", field="perturbation.category")
    sev = perturbation.severity
    if isinstance(sev, bool) or not isinstance(sev, (int, float)) or not 0.0 <= float(sev) <= 1.0:
        raise InvalidInput(f"severity must be a number in [0, 1], got {sev!r}", field="perturbation.severity")
    return perturbation


def severity_of(perturbation: Perturbation | None, category: str) -> float:
    if perturbation is None or perturbation.category != category:
        return 0.0
    return float(perturbation.severity)


@dataclass
class ModelSnapshot:
    """The model arrays the model-level perturbations touch, as loaded."""

    light_diffuse: np.ndarray
    light_ambient: np.ndarray
    light_dir: np.ndarray
    cam_pos: np.ndarray
    cam_quat: np.ndarray
    mat_rgba: np.ndarray
    mat_texid: np.ndarray

    @classmethod
    def take(cls, model: Any) -> ModelSnapshot:
        return cls(model.light_diffuse.copy(), model.light_ambient.copy(), model.light_dir.copy(),
                   model.cam_pos.copy(), model.cam_quat.copy(), model.mat_rgba.copy(), model.mat_texid.copy())

    def restore(self, model: Any) -> None:
        model.light_diffuse[:] = self.light_diffuse
        model.light_ambient[:] = self.light_ambient
        model.light_dir[:] = self.light_dir
        model.cam_pos[:] = self.cam_pos
        model.cam_quat[:] = self.cam_quat
        model.mat_rgba[:] = self.mat_rgba
        model.mat_texid[:] = self.mat_texid


def _random_rotation(rng: np.random.Generator, angle_std: float) -> np.ndarray:
    """A 3x3 rotation about a random axis by a Gaussian angle."""
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    angle = rng.normal() * angle_std
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * (k @ k)


def _quat_wxyz_to_mat(q: np.ndarray) -> np.ndarray:
    import mujoco

    m = np.zeros(9)
    mujoco.mju_quat2Mat(m, np.asarray(q, dtype=float))
    return m.reshape(3, 3)


def _mat_to_quat_wxyz(r: np.ndarray) -> np.ndarray:
    import mujoco

    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.asarray(r, dtype=float).reshape(9))
    return q


def apply_model(model: Any, snapshot: ModelSnapshot, perturbation: Perturbation | None,
                rng: np.random.Generator) -> None:
    """Restore the loaded look, then apply a background / lighting / camera perturbation."""
    snapshot.restore(model)
    if perturbation is None or perturbation.severity <= 0:
        return
    s = float(perturbation.severity)
    if perturbation.category == "background":
        _background(model, s, rng)
    elif perturbation.category == "lighting":
        for i in range(model.nlight):
            scale = 1.0 + LIGHT_SCALE * s * rng.choice([-1.0, 1.0]) * rng.uniform(0.6, 1.0)
            tint = 1.0 + s * rng.uniform(-0.5, 0.5, size=3)
            model.light_diffuse[i] = np.clip(snapshot.light_diffuse[i] * scale * tint, 0.0, 2.0)
            d = _random_rotation(rng, LIGHT_TILT * s) @ snapshot.light_dir[i]
            model.light_dir[i] = d / np.linalg.norm(d)
    elif perturbation.category == "camera":
        import mujoco

        cid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "agentview")
        if cid >= 0:
            shift = rng.uniform(-1.0, 1.0, size=3)
            shift *= CAMERA_SHIFT * s / max(float(np.linalg.norm(shift)), 1e-9)
            model.cam_pos[cid] = snapshot.cam_pos[cid] + shift
            rot = _random_rotation(rng, CAMERA_ROTATE * s) @ _quat_wxyz_to_mat(snapshot.cam_quat[cid])
            model.cam_quat[cid] = _mat_to_quat_wxyz(rot)


def _background(model: Any, s: float, rng: np.random.Generator) -> None:
    """Re-colour floor, walls and table, and at higher severity swap their textures among themselves."""
    names = [model.material(i).name.lower() for i in range(model.nmat)]
    scene = [i for i, n in enumerate(names) if any(k in n for k in _BACKGROUND_KEYS)
             and not n.startswith("robot") and "_1_" not in n]
    textured = [i for i in scene if (model.mat_texid[i] >= 0).any()]
    for i in scene:
        colour = rng.uniform(0.1, 1.0, size=3)
        base = model.mat_rgba[i, :3]
        model.mat_rgba[i, :3] = np.clip((1 - s) * base + s * colour, 0.0, 1.0)
    if s > 0.5 and len(textured) >= 2:
        order = list(rng.permutation(len(textured)))
        if order == list(range(len(textured))):
            order = order[1:] + order[:1]
        original = model.mat_texid[textured].copy()
        for dst, src in zip(textured, order, strict=True):
            model.mat_texid[dst] = original[src]


def apply_robot_init(env: Any, severity: float, rng: np.random.Generator) -> None:
    """Perturb the arm's initial joint angles (within the joint limits)."""
    if severity <= 0:
        return
    robot = env.robots[0]
    sim = env.sim
    idx = robot._ref_joint_pos_indexes
    lo, hi = sim.model.jnt_range[robot._ref_joint_indexes].T
    q = sim.data.qpos[idx] + rng.normal(size=len(idx)) * ROBOT_INIT_JOINT_STD * severity
    sim.data.qpos[idx] = np.clip(q, lo + 1e-3, hi - 1e-3)
    sim.data.qvel[robot._ref_joint_vel_indexes] = 0.0
    sim.forward()


def apply_layout(env: Any, severity: float, rng: np.random.Generator) -> None:
    """Shift every movable object in the table plane (fixtures stay: they are part of the scene)."""
    if severity <= 0:
        return
    sim = env.sim
    for obj in env.objects_dict.values():
        joint = obj.joints[-1]
        adr = sim.model.get_joint_qpos_addr(joint)
        start = adr[0] if isinstance(adr, tuple) else adr
        sim.data.qpos[start:start + 2] += rng.uniform(-1.0, 1.0, size=2) * LAYOUT_SHIFT * severity
    sim.forward()


def noisy_image(image: np.ndarray, severity: float, rng: np.random.Generator) -> np.ndarray:
    if severity <= 0:
        return image
    noise = rng.normal(scale=IMAGE_NOISE_STD * severity, size=image.shape)
    return np.clip(image.astype(np.float32) + noise, 0, 255).astype(np.uint8)


def pose_noise(perturbation: Perturbation | None, base_pos: float = 0.0, base_rot: float = 0.0
               ) -> tuple[float, float, float]:
    """(position std m, rotation std rad, joint std) of the perception estimates."""
    s = severity_of(perturbation, "sensor_noise")
    return base_pos + POSE_NOISE_POS * s, base_rot + POSE_NOISE_ROT * s, JOINT_NOISE * s


def instruction_for(instruction: str, perturbation: Perturbation | None, seed: int) -> str:
    """The instruction as the agent is told it: under a language perturbation, one of the hand-written
    ``test`` paraphrases of it (sim/human_paraphrases.yaml); an instruction the file does not cover (a
    free one) is reworded by sim/paraphrase.py's rules instead."""
    s = severity_of(perturbation, "language")
    if s <= 0:
        return instruction
    return perturbed(instruction, s, seed) or paraphrase(instruction, s, seed)
