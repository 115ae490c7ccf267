"""Input quality of a camera image by conventional image processing (paper App. B.1).

Raw metrics: exposure (mean grey level, fractions of under- and over-exposed pixels), sharpness
(variance of the 4-neighbour Laplacian), contrast (grey-level standard deviation), entropy of the
256-bin intensity histogram (bits) and sensor noise σ (Immerkær's estimator: the mean absolute
response of a Laplacian-difference mask that cancels edges and smooth structure).

Each metric is normalised to [0, 1] (1 = good) and the weighted mean is the quality score. Noise
matters twice: it inflates the Laplacian variance (a noisy image looks "sharp"), so the noise
component is what lets the score tell a noisy frame from a crisp one.

Absolute metrics cannot see a lighting change: a brighter or re-tinted scene often has *more*
contrast, sharpness and entropy than the nominal one (measured on libero_goal: mean grey 117 →
147, Laplacian variance 2.2k → 4.1k under a lighting perturbation, so the absolute score rose).
What a camera's images should look like is only known relative to that camera's own past frames.
So when reference frames of the same camera and scene are available (nominal frames from memory,
:class:`PhotometricReference`), a sixth component, ``reference``, measures the photometric shift
from them: the log mean of each colour channel (exposure and colour temperature) and the log grey
standard deviation (contrast), each as a z-score against the reference's spread (with a floor, so a
very uniform reference does not turn rendering jitter into alarms); the component is
exp(−½ (z_max / tolerance)²). Without a reference the score is the five absolute components alone.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from core.errors import InvalidInput


@dataclass(frozen=True)
class QualityWeights:
    exposure: float = 0.3
    sharpness: float = 0.2
    contrast: float = 0.1
    entropy: float = 0.1
    noise: float = 0.3
    reference: float = 0.5  # used only when reference frames are given


@dataclass(frozen=True)
class QualityConfig:
    under_level: int = 20
    over_level: int = 235
    sharpness_ref: float = 100.0  # Laplacian variance counted as fully sharp
    contrast_ref: float = 64.0  # grey std counted as full contrast
    noise_ref: float = 8.0  # noise σ (grey levels) at which the noise component reaches 0
    reference_floor: float = 0.01  # least spread (log units, ~1 %) a reference feature is credited with
    reference_tolerance: float = 3.0  # z of the largest shift at which the reference component is exp(-1/2)
    weights: QualityWeights = QualityWeights()


PHOTOMETRIC_FEATURES = ("log_mean_red", "log_mean_green", "log_mean_blue", "log_contrast")
MIN_REFERENCE_FRAMES = 3  # a spread needs a few frames; fewer and the component is left out


def photometric_features(image: NDArray[np.uint8]) -> NDArray[np.float64]:
    """(4,) log(1 + mean) of R, G, B and log(1 + grey std) of an HxWx3 frame: exposure, colour
    temperature and contrast on a log scale, where a lighting gain is a shift."""
    img = np.asarray(image, dtype=np.float64)
    if img.ndim != 3 or img.shape[2] != 3:
        raise InvalidInput(f"a photometric reference needs HxWx3 colour frames, got shape {img.shape}",
                           field="image")
    return np.concatenate([np.log1p(img.mean(axis=(0, 1))), [np.log1p(to_grey(img).std())]])


@dataclass(frozen=True)
class PhotometricReference:
    """What one camera's nominal frames look like: per-feature median and spread (standard deviation)."""

    median: NDArray[np.float64]
    spread: NDArray[np.float64]
    n: int

    @classmethod
    def from_images(cls, images: list[NDArray[np.uint8]] | NDArray[np.uint8]) -> PhotometricReference:
        if len(images) < MIN_REFERENCE_FRAMES:
            raise InvalidInput(f"a photometric reference needs >= {MIN_REFERENCE_FRAMES} frames, got {len(images)}",
                               field="reference")
        f = np.stack([photometric_features(im) for im in images])
        return cls(np.median(f, axis=0), f.std(axis=0), len(f))

    def shift(self, image: NDArray[np.uint8], floor: float) -> dict[str, float]:
        """Per feature: z = (x − median) / max(spread, floor), signed (positive = brighter/more)."""
        z = (photometric_features(image) - self.median) / np.maximum(self.spread, floor)
        return {f"z_{k}": float(v) for k, v in zip(PHOTOMETRIC_FEATURES, z, strict=True)}


def to_grey(image: NDArray[np.number[Any]]) -> NDArray[np.float64]:
    """HxWx3 uint8 (or HxW) -> HxW float grey levels 0..255 (ITU-R BT.601 luma)."""
    img = np.asarray(image)
    if img.ndim == 3 and img.shape[2] == 3:
        g = img[..., 0] * 0.299 + img[..., 1] * 0.587 + img[..., 2] * 0.114
    elif img.ndim == 2:
        g = img
    else:
        raise InvalidInput(f"image must be HxWx3 or HxW, got shape {img.shape}", field="image")
    if g.shape[0] < 3 or g.shape[1] < 3:
        raise InvalidInput(f"image too small for quality metrics: {g.shape}", field="image")
    grey: NDArray[np.float64] = g.astype(np.float64)
    return grey


def laplacian_variance(g: NDArray[np.float64]) -> float:
    lap = g[1:-1, :-2] + g[1:-1, 2:] + g[:-2, 1:-1] + g[2:, 1:-1] - 4.0 * g[1:-1, 1:-1]
    return float(lap.var())


def noise_sigma(g: NDArray[np.float64]) -> float:
    """Immerkær (1996) fast noise variance estimation: σ = √(π/2)/(6(W−2)(H−2)) Σ|g * N|."""
    c = g[1:-1, 1:-1]
    n = (g[:-2, :-2] + g[:-2, 2:] + g[2:, :-2] + g[2:, 2:]
         - 2.0 * (g[:-2, 1:-1] + g[2:, 1:-1] + g[1:-1, :-2] + g[1:-1, 2:]) + 4.0 * c)
    h, w = g.shape
    return float(np.sqrt(np.pi / 2.0) * np.abs(n).sum() / (6.0 * (w - 2) * (h - 2)))


def histogram_entropy(g: NDArray[np.float64]) -> float:
    hist = np.bincount(np.clip(g, 0, 255).astype(np.uint8).ravel(), minlength=256).astype(float)
    p = hist[hist > 0] / hist.sum()
    return float(-(p * np.log2(p)).sum())


def raw_metrics(image: NDArray[np.uint8], cfg: QualityConfig = QualityConfig(),
                reference: PhotometricReference | None = None,
                reference_view: NDArray[np.uint8] | None = None) -> dict[str, float]:
    """The absolute metrics, plus (with a reference) the signed z-shift of each photometric feature
    and ``reference_z_max``, the largest absolute one, and ``reference_frames``.

    ``reference_view`` is the same view rendered at the reference frames' size (memory keeps small
    frames); the shift is measured on it so that like is compared with like, while the absolute
    metrics keep the full-resolution ``image`` (noise and sharpness estimates need the pixels)."""
    g = to_grey(image)
    extra: dict[str, float] = {}
    if reference is not None:
        extra = reference.shift(image if reference_view is None else reference_view, cfg.reference_floor)
        extra["reference_z_max"] = max(abs(v) for v in extra.values())
        extra["reference_frames"] = float(reference.n)
    return extra | {
        "mean_grey": float(g.mean()),
        "under_exposed_fraction": float((g < cfg.under_level).mean()),
        "over_exposed_fraction": float((g > cfg.over_level).mean()),
        "laplacian_variance": laplacian_variance(g),
        "contrast_std": float(g.std()),
        "entropy_bits": histogram_entropy(g),
        "noise_sigma": noise_sigma(g),
    }


def normalised_components(raw: dict[str, float], cfg: QualityConfig = QualityConfig()) -> dict[str, float]:
    clipped = raw["under_exposed_fraction"] + raw["over_exposed_fraction"]
    mid = 1.0 - abs(raw["mean_grey"] - 127.5) / 127.5
    return {
        "exposure": float(np.clip(1.0 - clipped, 0, 1) * np.sqrt(max(mid, 0.0))),
        "sharpness": float(min(1.0, raw["laplacian_variance"] / cfg.sharpness_ref)),
        "contrast": float(min(1.0, raw["contrast_std"] / cfg.contrast_ref)),
        "entropy": float(min(1.0, raw["entropy_bits"] / 8.0)),
        "noise": float(max(0.0, 1.0 - raw["noise_sigma"] / cfg.noise_ref)),
    } | ({"reference": float(np.exp(-0.5 * (raw["reference_z_max"] / cfg.reference_tolerance) ** 2))}
         if "reference_z_max" in raw else {})


def quality_score(components: dict[str, float], weights: QualityWeights) -> float:
    w = {k: getattr(weights, k) for k in components}
    total = sum(w.values())
    if total <= 0:
        raise InvalidInput("the quality weights sum to zero", field="weights")
    return float(sum(components[k] * w[k] for k in components) / total)


def assess(
    image: NDArray[np.uint8],
    cfg: QualityConfig = QualityConfig(),
    reference: PhotometricReference | None = None,
    reference_view: NDArray[np.uint8] | None = None,
) -> tuple[dict[str, float], dict[str, float], float]:
    """(raw metrics, normalised components, combined score) of one image, against the camera's
    reference frames when given (``reference_view``: the view at the reference's size, see
    :func:`raw_metrics`)."""
    raw = raw_metrics(image, cfg, reference, reference_view)
    comp = normalised_components(raw, cfg)
    return raw, comp, quality_score(comp, cfg.weights)
