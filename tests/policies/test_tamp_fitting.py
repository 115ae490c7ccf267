"""A held object set into a region narrower than it: turned to fit, its box centred (policies/tamp/fitting.py)."""

import numpy as np
import pytest

from policies.tamp.fitting import centred, fits, fitting_turns, inside

# a book standing on its spine's edge: 2.9 cm thick (x), 11 cm wide (y), its origin 1.2 cm off its middle in y
BOOK = [[-0.0148, -0.0673, 0.002], [0.0139, 0.0430, 0.137]]
SLOT = (0.0245, 0.064)  # a caddy compartment's half extents: 4.9 x 12.8 cm


def test_a_book_askew_is_turned_lengthwise_into_a_narrow_slot_the_least_turn_first():
    yaw = np.radians(-130.4)  # as it lay on the table
    turns = fitting_turns(BOOK, yaw, np.pi, SLOT)
    assert turns and all(fits(BOOK, yaw + t, np.pi, SLOT) for t in turns)
    assert np.degrees(turns[0]) == pytest.approx(-49.6, abs=0.1)  # its thin side along the slot's narrow axis
    assert np.degrees(turns[1]) == pytest.approx(130.4, abs=0.1)  # the same, turned half round
    assert len(turns) == 2 and abs(turns[0]) < abs(turns[1])


def test_what_fits_as_it_is_or_fits_no_way_is_not_turned():
    assert fitting_turns(BOOK, 0.0, 0.0, SLOT) == ()  # already lengthwise
    assert fitting_turns(BOOK, np.radians(40.0), 0.0, (0.10, 0.10)) == ()  # a wide compartment takes it askew
    assert fitting_turns(BOOK, np.radians(40.0), 0.0, (0.01, 0.03)) == ()  # narrower than the book every way
    assert fitting_turns(None, 0.0, 0.0, SLOT) == ()  # no perceived box: nothing to measure


def test_the_box_not_the_origin_is_centred_on_the_region():
    at = centred((-0.334, -0.142), BOOK, 0.0, np.pi)
    # unturned, the box's middle lies 1.2 cm toward -y of the origin: the origin goes 1.2 cm toward +y
    assert at == pytest.approx((-0.334 + 0.00045, -0.142 + 0.01215), abs=1e-4)
    turned = centred((-0.334, -0.142), BOOK, np.pi, np.pi)
    assert turned == pytest.approx((-0.334 - 0.00045, -0.142 - 0.01215), abs=1e-4)


def test_a_footprint_is_inside_a_region_only_when_all_of_it_is():
    centre, half = (-0.307, -0.288), (0.054, 0.056)  # a caddy's end compartment
    assert inside(centred(centre, BOOK, np.radians(40.0), 0.0), BOOK, np.radians(40.0), centre, 0.0, half)
    off = (centre[0] - 0.014, centre[1] - 0.016)  # a corner of the place grid: the book's end is over the wall
    assert not inside(off, BOOK, np.radians(40.0), centre, 0.0, half)
