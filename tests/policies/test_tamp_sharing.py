"""Two things on a surface with a small goal box (policies/tamp/sharing.py): side by side, each at one end
if need be, measured by their perceived boxes turned by their yaws."""

from __future__ import annotations

import numpy as np
import pytest

from policies.tamp.sharing import extent, side_by_side, squaring_turn

MOKA = [[-0.041, -0.056, -0.066], [0.041, 0.091, 0.086]]  # a moka pot's perceived box: its handle toward +y
CHEESE = [[-0.041, -0.021, 0.0], [0.041, 0.021, 0.018]]
GOAL = (0.045, 0.045)  # the stove cook region's goal box


def test_a_footprint_reaches_along_an_axis_as_its_box_turned_by_its_yaw():
    x = np.array([1.0, 0.0])
    assert extent(MOKA, 0.0, np.array([0.0, 1.0]), 0.08) == pytest.approx((-0.056, 0.091))
    assert extent(MOKA, np.pi, np.array([0.0, 1.0]), 0.08) == pytest.approx((-0.091, 0.056))  # handle toward -y
    assert extent(MOKA, np.pi / 2, x, 0.08) == pytest.approx((-0.091, 0.056))
    assert extent(None, 0.3, x, 0.05) == (-0.05, 0.05)  # no box: a disc


def test_a_second_pot_fits_only_with_the_first_moved_to_one_end_of_the_goal_box():
    centre = np.array([0.1, 0.2])
    places = side_by_side(centre, 0.0, GOAL, centre + [0.0, -0.02], (np.pi, MOKA, 0.084), (np.pi, MOKA, 0.084))
    assert places is not None and places.moves
    # along x (across the handles: 8.2 cm each); along y the handle and spout make it 15 cm
    assert places.standing == pytest.approx(centre + [-0.045, 0.0])
    assert places.held == pytest.approx(centre + [-0.045 + 0.087, 0.0])  # facing sides 5 mm apart
    assert abs(places.held[0] - centre[0]) <= GOAL[0]


def test_pots_left_askew_are_turned_square_to_the_box_where_only_square_they_fit():
    """Two 8.2 cm pots fit a 9 cm box side by side only square to it: 3 degrees askew, the first reaches
    9.0 cm along the box's x, and the pair would not fit. Both are turned square as they are set down."""
    centre = np.zeros(2)
    askew = np.radians(177.0)
    assert extent(MOKA, askew, np.array([1.0, 0.0]), 0.084)[1] - extent(MOKA, askew, np.array([1.0, 0.0]), 0.084)[0] \
        > 0.09 - 0.005
    places = side_by_side(centre, 0.0, GOAL, np.array([-0.018, -0.01]), (askew, MOKA, 0.084),
                          (np.radians(-176.0), MOKA, 0.084))
    assert places is not None and places.moves
    assert places.turn_standing == pytest.approx(np.radians(3.0))
    assert places.turn_held == pytest.approx(np.radians(-4.0))
    assert places.standing == pytest.approx([-0.045, 0.0]) and places.held == pytest.approx([-0.045 + 0.087, 0.0])


def test_the_squaring_turn_is_the_least_one_to_either_axis():
    assert squaring_turn(np.radians(30.0), 0.0) == pytest.approx(np.radians(-30.0))
    assert squaring_turn(np.radians(60.0), 0.0) == pytest.approx(np.radians(30.0))
    assert squaring_turn(np.radians(100.0), np.radians(10.0)) == pytest.approx(0.0, abs=1e-12)


def test_the_region_turns_the_axes_and_the_standing_one_moves_toward_its_nearer_end():
    centre = np.zeros(2)
    yaw = np.pi / 2  # the region's x is the world's y
    places = side_by_side(centre, yaw, GOAL, np.array([0.0, 0.001]), (0.0, CHEESE, 0.04), (0.0, CHEESE, 0.04))
    assert places is not None and places.moves
    # the cheese's 4.2 cm side lies along the world's y (the region's x): two fit there, 4.7 cm apart, so
    # from the centre the standing one goes 4.4 cm to its nearer end rather than 4.6 to the other
    assert places.standing == pytest.approx([0.0, 0.045], abs=1e-9)
    assert places.held == pytest.approx([0.0, 0.045 - 0.047], abs=1e-9)


def test_one_standing_off_centre_with_room_beside_it_stays_where_it_is():
    at = np.array([-0.03, 0.01])
    places = side_by_side(np.zeros(2), 0.0, GOAL, at, (np.pi / 2, CHEESE, 0.04), (np.pi / 2, CHEESE, 0.04))
    assert places is not None and not places.moves
    assert places.standing == pytest.approx(at)
    assert places.held == pytest.approx([-0.03 + 0.047, 0.0])  # beside it along x, on the box's centre line


def test_two_that_fit_along_neither_axis_get_no_places():
    assert side_by_side(np.zeros(2), 0.0, GOAL, np.zeros(2), (0.0, None, 0.054), (0.0, None, 0.054)) is None
