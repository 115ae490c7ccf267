"""Input quality of a camera image by conventional image processing (paper App. B.1).

Raw metrics: exposure (mean grey level, fractions of under- and over-exposed pixels), sharpness
(variance of the 4-neighbour Laplacian), contrast (grey-level standard deviation), entropy of the
256-bin intensity histogram (bits) and sensor noise σ (Immerkær's estimator: the mean absolute
response of a Laplacian-difference mask that cancels edges and smooth structure).

Each metric is normalised to [0, 1] (1 = good) and the weighted mean is the quality score. Noise
matters twice: it inflates the Laplacian variance (a noisy image looks "sharp"), so the noise
component is what lets the score tell a noisy frame from a crisp one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.errors import InvalidInput


@dataclass(frozen=True)
class QualityWeights:
    exposure: float = 0.3
    sharpness: float = 0.2
    contrast: float = 0.1
    entropy: float = 0.1
    noise: float = 0.3


@dataclass(frozen=True)
class QualityConfig:
    under_level: int = 20
    over_level: int = 235
    sharpness_ref: float = 100.0  # Laplacian variance counted as fully sharp
    contrast_ref: float = 64.0  # grey std counted as full contrast
    noise_ref: float = 8.0  # noise σ (grey levels) at which the noise component reaches 0
    weights: QualityWeights = QualityWeights()


def to_grey(image: np.ndarray) -> np.ndarray:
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
    return g.astype(np.float64)


def laplacian_variance(g: np.ndarray) -> float:
    lap = g[1:-1, :-2] + g[1:-1, 2:] + g[:-2, 1:-1] + g[2:, 1:-1] - 4.0 * g[1:-1, 1:-1]
    return float(lap.var())


def noise_sigma(g: np.ndarray) -> float:
    """Immerkær (1996) fast noise variance estimation: σ = √(π/2)/(6(W−2)(H−2)) Σ|g * N|."""
    c = g[1:-1, 1:-1]
    n = (g[:-2, :-2] + g[:-2, 2:] + g[2:, :-2] + g[2:, 2:]
         - 2.0 * (g[:-2, 1:-1] + g[2:, 1:-1] + g[1:-1, :-2] + g[1:-1, 2:]) + 4.0 * c)
    h, w = g.shape
    return float(np.sqrt(np.pi / 2.0) * np.abs(n).sum() / (6.0 * (w - 2) * (h - 2)))


def histogram_entropy(g: np.ndarray) -> float:
    hist = np.bincount(np.clip(g, 0, 255).astype(np.uint8).ravel(), minlength=256).astype(float)
    p = hist[hist > 0] / hist.sum()
    return float(-(p * np.log2(p)).sum())


def raw_metrics(image: np.ndarray, cfg: QualityConfig = QualityConfig()) -> dict[str, float]:
    g = to_grey(image)
    return {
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
    }


def quality_score(components: dict[str, float], weights: QualityWeights) -> float:
    w = {k: getattr(weights, k) for k in components}
    total = sum(w.values())
    if total <= 0:
        raise InvalidInput("the quality weights sum to zero", field="weights")
    return float(sum(components[k] * w[k] for k in components) / total)


def assess(image: np.ndarray, cfg: QualityConfig = QualityConfig()) -> tuple[dict[str, float], dict[str, float], float]:
    """(raw metrics, normalised components, combined score) of one image."""
    raw = raw_metrics(image, cfg)
    comp = normalised_components(raw, cfg)
    return raw, comp, quality_score(comp, cfg.weights)
