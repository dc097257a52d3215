"""The 5-state model (Eq. 4), its limits and RK4.

(Named test_uav_model.py, not test_model.py: tests/planners/test_model.py exists and
the test directories are not packages.)
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from guidance import UAVParams, dynamics, rk4_step
from guidance.model import simulate_open_loop


def test_params_defaults_and_turn_radius():
    p = UAVParams()
    assert p.V == 12.0 and p.g == 9.81
    assert p.min_turn_radius == pytest.approx(12.0**2 / (9.81 * math.tan(math.radians(45))))
    assert p.max_turn_rate == pytest.approx(12.0 / p.min_turn_radius)
    assert p.replace(V=20.0).min_turn_radius == pytest.approx(400 / 9.81)
    assert set(p.as_dict()) >= {"V", "g", "max_bank", "eta_min", "eta_max", "max_climb", "max_descent"}


@pytest.mark.parametrize(
    "kw, word",
    [({"V": 0.0}, "V"), ({"V": float("nan")}, "V"), ({"max_bank": 2.0}, "max_bank"), ({"eta_min": 1.2}, "load factor"), ({"max_climb": -0.1}, "max_climb")],
)
def test_params_reject_bad_values(kw, word):
    with pytest.raises(ValueError, match=word):
        UAVParams(**kw)


def test_dynamics_matches_eq4_and_is_vectorized():
    rng = np.random.default_rng(1)
    x = rng.uniform([-50, -50, 0, -3, -0.5], [50, 50, 100, 3, 0.5], size=(7, 5))
    u = rng.uniform([-0.7, 0.5], [0.7, 2.0], size=(7, 2))
    V, g = 12.0, 9.81
    d = dynamics(0.0, x, u, UAVParams())
    for i in range(7):
        _, _, _, psi, th = x[i]
        phi, eta = u[i]
        ref = [V * math.cos(psi) * math.cos(th), V * math.sin(psi) * math.cos(th), V * math.sin(th),
               g / V * math.tan(phi) * eta, g * math.cos(th) / V * (eta - 1)]
        np.testing.assert_allclose(d[i], ref, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(dynamics(0.0, x[i], u[i], {"V": 12.0, "g": 9.81}), ref, rtol=1e-12)
    # speed is constant: |(xdot, ydot, zdot)| = V
    np.testing.assert_allclose(np.linalg.norm(d[:, :3], axis=1), V)


def test_rk4_level_turn_closes_the_circle():
    p = UAVParams()
    phi = math.radians(30)
    r = p.V**2 / (p.g * math.tan(phi))
    period = 2 * math.pi * r / p.V
    n = 2000
    dt = period / n
    x = np.array([0.0, 0.0, 100.0, 0.0, 0.0])
    traj = simulate_open_loop(x, np.tile([phi, 1.0], (n, 1)), dt, p)
    # centre at (0, r): every point at distance r, back at the start after one period
    dist = np.hypot(traj[:, 0], traj[:, 1] - r)
    np.testing.assert_allclose(dist, r, atol=1e-6)
    np.testing.assert_allclose(traj[-1, :3], x[:3], atol=1e-6)
    np.testing.assert_allclose(traj[:, 2], 100.0)  # eta = 1 keeps the pitch (and altitude) constant


def test_rk4_vectorized_equals_loop_and_rejects_bad_dt():
    rng = np.random.default_rng(2)
    x = rng.normal(size=(4, 5))
    u = np.column_stack([rng.uniform(-0.5, 0.5, 4), rng.uniform(0.6, 2.0, 4)])
    batch = rk4_step(x, u, 0.05, UAVParams())
    for i in range(4):
        np.testing.assert_allclose(batch[i], rk4_step(x[i], u[i], 0.05, UAVParams()), rtol=1e-14)
    for bad in (0.0, -0.1, float("inf")):
        with pytest.raises(ValueError, match="dt"):
            rk4_step(x, u, bad)


def test_python_control_wraps_dynamics():
    p = UAVParams()
    sys = control.nlsys(dynamics, states=5, inputs=2, params=p.as_dict(), name="uav")
    T = np.linspace(0, 5, 251)
    U = np.tile([[0.3], [1.2]], (1, len(T)))
    x0 = [0, 0, 50, 0.2, 0.1]
    resp = control.input_output_response(sys, T, U, x0, solve_ivp_kwargs={"rtol": 1e-9, "atol": 1e-9})
    ours = simulate_open_loop(np.array(x0, float), np.tile([0.3, 1.2], (250, 1)), 0.02, p)
    np.testing.assert_allclose(resp.states[:, -1], ours[-1], atol=1e-5)
