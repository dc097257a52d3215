"""Polyline flights (``turn_radius=None``) are bit for bit those of the original follower.

The reference was recorded by ``tests/guidance/polyline_reference.py`` on commit 2045c43,
before the law, the conversion and RK4 were written once (:mod:`guidance.kernel`).
"""

from __future__ import annotations

import numpy as np
import pytest

from polyline_reference import DATA, cases, thinned


@pytest.fixture(scope="module")
def flown() -> dict[str, np.ndarray]:
    return thinned(cases())


@pytest.mark.parametrize("name", ["fig3", "square", "climb_turns", "repeated", "sharp", "stepped", "batch_states",
                                  "batch_controls", "margin"])
def test_polyline_flight_is_bit_identical_to_the_original(flown, name):
    ref = np.load(DATA)
    assert flown[name].shape == ref[name].shape
    assert np.array_equal(flown[name], ref[name])
