"""A held object set into a region narrower than it is: turned so that it fits, and centred there.

A book 11 cm wide and 3 cm thick goes into a caddy's compartment 12 cm long and 5.6 cm wide only
lengthwise; set down as it was carried, askew, it lands across the walls and topples out. Where the
object's footprint (its perceived box turned by its yaw) does not fit the region's extents as it is,
the turns that square it to the region and make it fit are tried first, the least first, and the
object's box (not its origin, which need not be its middle) is centred in the region. A footprint that
fits as it is, or that no turn makes fit, is not turned. Dropped into a container, an object is released
only where all of its footprint is over the interior (:func:`inside`): one over a wall lands on it.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from policies.tamp.sharing import extent, squaring_turn

Box = Sequence[Sequence[float]] | np.ndarray
Point = Sequence[float] | np.ndarray


def _axes(region_yaw: float) -> tuple[np.ndarray, np.ndarray]:
    c, s = np.cos(region_yaw), np.sin(region_yaw)
    return np.array([c, s]), np.array([-s, c])


def fits(box: Box, yaw: float, region_yaw: float, half_size: Sequence[float]) -> bool:
    """Whether a footprint at ``yaw`` is no longer along each of the region's axes than the region."""
    for axis, half in zip(_axes(region_yaw), half_size, strict=True):
        lo, hi = extent(box, yaw, axis, 0.0)
        if hi - lo > 2.0 * float(half):
            return False
    return True


def _wrap(turn: float) -> float:
    return float((turn + np.pi) % (2.0 * np.pi) - np.pi)


def fitting_turns(box: Box | None, yaw: float, region_yaw: float, half_size: Sequence[float]) -> tuple[float, ...]:
    """The turns about the vertical (rad, in (-pi, pi], the least first) that square a footprint to a region
    and make it fit the region's half extents; () when it fits as it is, no turn makes it fit, or perception
    gives no box."""
    if box is None or fits(box, yaw, region_yaw, half_size):
        return ()
    square = squaring_turn(yaw, region_yaw)
    turns = {_wrap(square + k * np.pi / 2) for k in range(4)}
    return tuple(sorted((t for t in turns if fits(box, yaw + t, region_yaw, half_size)), key=abs))


def centred(centre: Point, box: Box, yaw: float, region_yaw: float) -> np.ndarray:
    """Where the origin goes (world xy) so that the footprint at ``yaw`` is centred on ``centre``."""
    at = np.asarray(centre, float)[:2].copy()
    for axis in _axes(region_yaw):
        lo, hi = extent(box, yaw, axis, 0.0)
        at -= 0.5 * (lo + hi) * axis
    return at


def inside(at: Point, box: Box, yaw: float, centre: Point, region_yaw: float,
           half_size: Sequence[float]) -> bool:
    """Whether a footprint at ``yaw`` with its origin at ``at`` (world xy) lies within the region."""
    d = np.asarray(at, float)[:2] - np.asarray(centre, float)[:2]
    for axis, half in zip(_axes(region_yaw), half_size, strict=True):
        lo, hi = extent(box, yaw, axis, 0.0)
        off = float(d @ axis)
        if off + lo < -float(half) or off + hi > float(half):
            return False
    return True
