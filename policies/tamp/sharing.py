"""Two things on one surface whose goal box is small: side by side, each at one end of it.

A stove's burner area counts a pot as on it only while the pot's origin is within a few centimetres
of its centre (the region's ``place_half_size``, LIBERO's goal box). One pot set at the centre leaves
no room for a second anywhere in that box; the two fit only each at one end, facing sides almost
touching. So when a second object is to go where one already stands, the first is moved to one end
first (the end it need move the least toward) and the second set at the other. Footprints are the
perceived boxes turned by their yaws, so an asymmetric object (a pot's handle) is measured on the side
that faces the other. Of the box's two axes and the two sides, the arrangement that moves the standing
one least (not at all when the second fits beside it as it stands).

Whatever is set down there is first turned square to the box (the least turn, under 45 degrees): a pot left
a few degrees askew by another policy reaches further along the box's axes than it need, and two 8.2 cm pots
fit in a 9 cm box only square to it. The one standing keeps its yaw only where it is not moved.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

GAP = 0.005  # m left between the two footprints' facing sides


@dataclass(frozen=True)
class SidePlaces:
    """Where each origin goes (world xy): the one standing there, and the one to be set beside it."""

    standing: np.ndarray
    held: np.ndarray
    moves: bool  # the one standing there must be moved to its place first
    turn_standing: float = 0.0  # its turn about the vertical as it is set there (rad; 0 when it stays)
    turn_held: float = 0.0


def squaring_turn(yaw: float, region_yaw: float) -> float:
    """The least turn (|turn| <= pi/4) that sets a box at ``yaw`` square to a region at ``region_yaw``."""
    return float((region_yaw - yaw + np.pi / 4) % (np.pi / 2) - np.pi / 4)


def extent(box: Sequence[Sequence[float]] | np.ndarray | None, yaw: float, axis: np.ndarray,
           radius: float) -> tuple[float, float]:
    """How far an object's footprint reaches from its origin back and forth along world ``axis`` (unit,
    xy): from its perceived box (origin-relative, in its upright frame) turned by ``yaw``, or a disc of
    ``radius`` where perception gives no box."""
    if box is None:
        return -radius, radius
    b = np.asarray(box, float)
    c, s = np.cos(yaw), np.sin(yaw)
    corners = np.array([[x, y] for x in (b[0][0], b[1][0]) for y in (b[0][1], b[1][1])])
    along = (corners @ np.array([[c, s], [-s, c]])) @ axis  # each corner turned into the world, then projected
    return float(along.min()), float(along.max())


Footprint = tuple[float, "Sequence[Sequence[float]] | np.ndarray | None", float]  # yaw, perceived box, radius


def side_by_side(centre: np.ndarray, region_yaw: float, goal_half: Sequence[float], standing_xy: np.ndarray,
                 standing: Footprint, held: Footprint) -> SidePlaces | None:
    """Places in a region's goal box (its centre, yaw and ``place_half_size``) for the object standing there
    (at ``standing_xy``) and a held one, or None when the two fit along neither of the box's axes. The
    standing one stays where it is when the held one fits beside it as it stands."""
    centre = np.asarray(centre, float)[:2]
    pos = np.asarray(standing_xy, float)[:2]
    yaw_s, box_s, rad_s = standing
    yaw_h, box_h, rad_h = held
    turn_s, turn_h = squaring_turn(yaw_s, region_yaw), squaring_turn(yaw_h, region_yaw)
    c, s = np.cos(region_yaw), np.sin(region_yaw)
    options = []
    for k, half in enumerate(goal_half):
        axis = np.array([c, s]) if k == 0 else np.array([-s, c])
        as_is = extent(box_s, yaw_s, axis, rad_s)
        square = extent(box_s, yaw_s + turn_s, axis, rad_s)
        lo_h, hi_h = extent(box_h, yaw_h + turn_h, axis, rad_h)
        now = float((pos - centre) @ axis)
        for sign in (1.0, -1.0):  # sign: the held one goes on this side of the standing one
            for (lo_s, hi_s), stays in ((as_is, True), (square, False)):
                apart = (hi_s - lo_h if sign > 0 else hi_h - lo_s) + GAP  # origin to origin, facing sides GAP apart
                if apart > 2.0 * half:
                    continue
                beside = centre + (now + sign * apart) * axis
                if stays and abs(now + sign * apart) <= half and abs(now) <= half:  # fits beside it as it stands
                    options.append((0.0, k, centre + (pos - centre) @ axis * axis, beside))
                elif not stays:
                    at = -sign * half  # the standing one at the far end from the held one's side
                    options.append((abs(at - now) + 1e-9, k, centre + at * axis, centre + (at + sign * apart) * axis))
    if not options:
        return None
    move, _, at_s, at_h = min(options, key=lambda o: (o[0], o[1]))  # the least move, then the box's x first
    moves = move > 0.0
    return SidePlaces(at_s if moves else pos.copy(), at_h, moves, turn_s if moves else 0.0, turn_h)
