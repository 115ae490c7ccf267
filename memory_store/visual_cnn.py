"""The default visual encoder's network: a small CNN from a 64x64 RGB frame to a unit 128-d vector.

Small on purpose (about 0.1 M parameters, weights well under 2 MB) so it ships in the repository,
runs on a CPU in about a millisecond per frame and is retrained here by `roboharness train
visual_encoder`. torch is imported by the caller, never at package import.
"""

from __future__ import annotations

from typing import Any

INPUT_SIZE = 64
EMBED_DIM = 128


def build_network(n_classes: int = 0) -> Any:
    """The encoder (and, when n_classes > 0, a linear classification head used only in training)."""
    import torch
    from torch import nn

    class SceneCNN(nn.Module):
        def __init__(self) -> None:
            super().__init__()

            def block(cin: int, cout: int) -> nn.Sequential:
                return nn.Sequential(nn.Conv2d(cin, cout, 3, padding=1, bias=False), nn.BatchNorm2d(cout),
                                     nn.ReLU(inplace=True), nn.MaxPool2d(2))

            self.features = nn.Sequential(block(3, 16), block(16, 32), block(32, 64), block(64, 96),
                                          nn.AdaptiveAvgPool2d(2), nn.Flatten())
            self.project = nn.Linear(96 * 4, EMBED_DIM)
            self.head = nn.Linear(EMBED_DIM, n_classes) if n_classes > 0 else None

        def embed(self, x: torch.Tensor) -> torch.Tensor:
            return nn.functional.normalize(self.project(self.features(x)), dim=1)

        def forward(self, x: torch.Tensor) -> torch.Tensor:
            return self.classify(self.embed(x))

        def classify(self, z: torch.Tensor) -> torch.Tensor:
            # Cosine classifier: logits are scaled similarities to class prototypes, so the embedding
            # space itself clusters by scene (what retrieval compares), not only the head's output.
            assert self.head is not None
            w = nn.functional.normalize(self.head.weight, dim=1)
            return 16.0 * z @ w.t()

    return SceneCNN()


def preprocess(images: Any) -> Any:
    """uint8 (N, H, W, 3) frames -> float tensor (N, 3, 64, 64) in [-1, 1] (area resize)."""
    import numpy as np
    import torch

    arr = np.asarray(images)
    if arr.ndim == 3:
        arr = arr[None]
    x = torch.from_numpy(np.ascontiguousarray(arr)).permute(0, 3, 1, 2).float() / 127.5 - 1.0
    if x.shape[-1] != INPUT_SIZE or x.shape[-2] != INPUT_SIZE:
        x = torch.nn.functional.interpolate(x, size=(INPUT_SIZE, INPUT_SIZE), mode="area")
    return x
