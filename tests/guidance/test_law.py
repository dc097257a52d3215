"""The pursuit + LOS law (Eqs. 5-13): geometry, signs, the derived Eq. 12/13, saturation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from guidance import Gains, UAVParams, dynamics, to_controls, wrap_angle
from guidance.law import applied_accelerations, pursuit_los_accelerations, segment_errors

A = np.array([0.0, 0.0, 100.0])
B = np.array([1000.0, 0.0, 100.0])


def test_wrap_angle_range():
    a = np.array([0.0, math.pi, -math.pi, 3 * math.pi, -3 * math.pi + 1e-9, 7.0, -7.0])
    w = wrap_angle(a)
    assert np.all(w > -math.pi) and np.all(w <= math.pi)
    assert w[1] == pytest.approx(math.pi) and w[2] == pytest.approx(math.pi)
    np.testing.assert_allclose(np.cos(w), np.cos(a), atol=1e-12)


def test_gains_defaults_and_validation():
    g = Gains()
    assert (g.K1, g.K2) == (10.0, 10.0)
    assert g.acceptance(UAVParams()) == pytest.approx(UAVParams().min_turn_radius)
    assert Gains(switch_radius=5.0).acceptance(UAVParams()) == 5.0
    for kw in ({"K1": -1.0}, {"R2": float("nan")}, {"los_limit": 0.0}, {"K1": "ten"}):
        with pytest.raises(ValueError, match="Gains"):
            Gains(**kw)


def test_segment_errors_geometry():
    s = np.array([300.0, 5.0, 97.0, 0.1, -0.05])
    e = segment_errors(s, A, B)
    assert float(e.e_h) == pytest.approx(5.0)
    assert float(e.e_v) == pytest.approx(-3.0)
    assert float(e.along) == pytest.approx(300.0)
    assert float(e.length) == pytest.approx(1000.0)
    assert float(e.lambda_h) == pytest.approx(math.atan2(-5.0, 700.0))
    # inclined segment: deviation perpendicular in the vertical plane
    a, b = np.zeros(3), np.array([100.0, 0.0, 100.0])
    e2 = segment_errors(np.array([50.0, 0.0, 60.0, 0.0, 0.0]), a, b)
    assert float(e2.e_v) == pytest.approx(10.0 / math.sqrt(2))
    assert float(e2.theta_s) == pytest.approx(math.pi / 4)


def test_on_the_path_is_steady_flight():
    s = np.array([200.0, 0.0, 100.0, 0.0, 0.0])
    a_h, a_v = pursuit_los_accelerations(s, A, B)
    assert float(a_h) == pytest.approx(0.0, abs=1e-12) and float(a_v) == pytest.approx(0.0, abs=1e-12)
    phi, eta = to_controls(a_h, a_v, s[4], UAVParams())
    assert float(phi) == pytest.approx(0.0, abs=1e-12) and float(eta) == pytest.approx(1.0)


def test_signs_steer_back_toward_the_path():
    p = UAVParams()
    left = np.array([200.0, 10.0, 100.0, 0.0, 0.0])  # left of the path, heading along it
    below = np.array([200.0, 0.0, 90.0, 0.0, 0.0])
    turned_left = np.array([200.0, 0.0, 100.0, 0.3, 0.0])
    assert float(pursuit_los_accelerations(left, A, B)[0]) < 0  # turn right
    assert float(pursuit_los_accelerations(below, A, B)[1]) > 0  # pull up
    assert float(pursuit_los_accelerations(turned_left, A, B)[0]) < 0
    # and the inputs do what the accelerations ask
    ah, av = pursuit_los_accelerations(left, A, B)
    phi, eta = to_controls(ah, av, 0.0, p)
    assert float(phi) < 0 and float(eta) == pytest.approx(1.0, abs=0.05)


def test_los_term_is_linear_near_the_path_and_bounded_far_away():
    s = lambda y: np.array([0.0, y, 100.0, 0.0, 0.0])  # noqa: E731
    a_far = np.array([1e7, 0.0, 100.0])  # waypoint very far: pursuit contributes ~0
    b_far = np.array([2e7, 0.0, 100.0])
    g = Gains(K1=10.0, R1=0.5)
    ah_small = float(pursuit_los_accelerations(s(0.01), a_far, b_far, g.K1, g.K2, g.R1, g.R2, g.los_limit)[0])
    assert ah_small == pytest.approx(-0.5 * 0.01, rel=1e-3)
    ah_big = float(pursuit_los_accelerations(s(1e4), a_far, b_far, g.K1, g.K2, g.R1, g.R2, g.los_limit)[0])
    pursuit = g.K1 * math.atan2(1e4, 2e7)  # the pursuit term's share at that offset
    assert g.K1 * g.los_limit - 1e-6 <= abs(ah_big) - pursuit <= g.K1 * g.los_limit + 1e-9


def test_derived_eq12_eq13_realize_the_asked_rates():
    """eta = 1 + a_v / (g cos theta) and phi = atan(a_h / (eta g cos theta)) give
    psidot = a_h / (V cos theta) and thetadot = a_v / V in the Eq. 4 model (Eqs. 10-11)."""
    p = UAVParams()
    for ah, av, th in [(2.0, 1.0, 0.2), (-3.0, -2.0, -0.3), (0.5, 3.0, 0.0)]:
        phi, eta = to_controls(np.array(ah), np.array(av), np.array(th), p)
        assert float(eta) == pytest.approx(1 + av / (p.g * math.cos(th)))
        d = dynamics(0.0, np.array([0, 0, 0, 0.0, th]), np.array([float(phi), float(eta)]), p)
        assert d[3] == pytest.approx(ah / (p.V * math.cos(th)))
        assert d[4] == pytest.approx(av / p.V)
        back = applied_accelerations(phi, eta, th, p)
        assert float(back[0]) == pytest.approx(ah) and float(back[1]) == pytest.approx(av)


def test_saturation_and_envelope_protection():
    p = UAVParams()
    phi, eta = to_controls(np.array([100.0, -100.0]), np.array([100.0, -100.0]), np.array([0.0, 0.0]), p)
    np.testing.assert_allclose(np.abs(phi), p.max_bank)
    assert float(eta[0]) == p.eta_max and float(eta[1]) == p.eta_min
    # at the climb limit a pull-up is refused: thetadot <= 0
    _, eta = to_controls(np.array(0.0), np.array(5.0), np.array(p.max_climb), p)
    assert float(eta) <= 1.0 + 1e-12
    _, eta = to_controls(np.array(0.0), np.array(-5.0), np.array(-p.max_descent), p)
    assert float(eta) >= 1.0 - 1e-12


@settings(max_examples=60, deadline=None)
@given(
    st.floats(-500, 500), st.floats(-500, 500), st.floats(0, 400), st.floats(-10, 10), st.floats(-0.6, 0.6),
    st.floats(-500, 500), st.floats(-500, 500), st.floats(0, 400),
)
def test_inputs_always_finite_and_within_limits(x, y, z, psi, th, bx, by, bz):
    p = UAVParams()
    s = np.array([x, y, z, psi, th])
    b = np.array([bx, by, bz])
    a = b - np.array([100.0, 50.0, 10.0])
    ah, av = pursuit_los_accelerations(s, a, b)
    phi, eta = to_controls(ah, av, th, p)
    assert np.isfinite(phi) and np.isfinite(eta)
    assert abs(float(phi)) <= p.max_bank + 1e-12
    assert p.eta_min - 1e-12 <= float(eta) <= p.eta_max + 1e-12
