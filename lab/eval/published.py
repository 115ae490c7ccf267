"""Published LIBERO success rates (%), shown beside ours only as published figures with their source.

All were measured by their authors on LIBERO's 50 fixed initial states per task (500 episodes per
suite) with their own models; none was run here. Ours come from the split named in each table.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class Published:
    model: str
    source: str
    per_suite: dict[str, float] = field(default_factory=dict)  # suite -> success %, where the source gives it
    average: float | None = None  # the source's average over the four standard suites

    def column(self) -> str:
        return f"{self.model} (published)"


PUBLISHED: tuple[Published, ...] = (
    Published("π0.5", "openpi, examples/libero/README.md",
              {"libero_spatial": 98.8, "libero_object": 98.2, "libero_goal": 98.0, "libero_10": 92.4}, 96.85),
    Published("OpenVLA-OFT", "OpenVLA-OFT paper (Kim et al. 2025), average only", {}, 97.1),
    Published("Diffusion Policy", "OpenVLA paper (Kim et al. 2024), LIBERO table",
              {"libero_spatial": 78.3, "libero_object": 92.5, "libero_goal": 68.3, "libero_10": 50.5}, 72.4),
)
