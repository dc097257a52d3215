"""python-control linearization of the closed loop against theory and the nonlinear simulation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from guidance import Gains, UAVParams
from guidance.linearize import analyze, closed_loop_system, operating_point


def _roots(damp: float, stiff: float) -> np.ndarray:
    return np.sort_complex(np.roots([1.0, damp, stiff]))


def _poles(rec) -> np.ndarray:
    return np.sort_complex(np.array([complex(re, im) for re, im in rec["poles"]]))


@pytest.fixture(scope="module")
def level():
    return analyze(Gains(), UAVParams(), direction=(1, 0, 0), distance=2000.0, dt=0.01)


@pytest.fixture(scope="module")
def inclined():
    return analyze(Gains(), UAVParams(), direction=(1, 1, 1), distance=2000.0, dt=0.01)


def test_level_poles_match_the_closed_form(level):
    g, V, D = Gains(), 12.0, 2000.0
    np.testing.assert_allclose(_poles(level["horizontal"]), _roots(g.K1 / V, g.K1 / D + g.R1), atol=1e-5)
    np.testing.assert_allclose(_poles(level["vertical"]), _roots(g.K2 / V, g.K2 / D + g.R2), atol=1e-5)
    assert level["coupling"] < 1e-6 and level["zero_eigenvalue"] < 1e-6
    assert level["horizontal"]["dc_gain"] == pytest.approx(1.0, abs=1e-6)


def test_inclined_poles_match_the_closed_form(inclined):
    g, V, D = Gains(), 12.0, 2000.0
    th = math.atan2(1.0, math.sqrt(2.0))
    np.testing.assert_allclose(
        _poles(inclined["horizontal"]), _roots(g.K1 / (V * math.cos(th)), g.K1 / (D * math.cos(th)) + g.R1), atol=1e-4
    )
    np.testing.assert_allclose(_poles(inclined["vertical"]), _roots(g.K2 / V, g.K2 / D + g.R2), atol=1e-4)
    assert inclined["coupling"] < 1e-4


def test_operating_point_is_steady_flight_on_the_segment():
    a, b = np.zeros(3), np.array([1500.0, 1500.0, 1500.0])
    sys = closed_loop_system(Gains(), UAVParams(), a, b)
    op = operating_point(sys, a, b, 1000.0)
    x = np.asarray(op.states)
    d = (b - a) / np.linalg.norm(b - a)
    np.testing.assert_allclose(x[:3], b - 1000.0 * d, atol=1e-6)
    assert x[3] == pytest.approx(math.pi / 4, abs=1e-8)
    assert x[4] == pytest.approx(math.atan2(1, math.sqrt(2)), abs=1e-8)


def test_linear_and_nonlinear_settling_agree_within_15_percent(level, inclined):
    for a in (level, inclined):
        for ch in ("horizontal", "vertical"):
            r = a[ch]
            assert r["relative_difference"] < 0.15, (ch, r["settling_time_linear"], r["settling_time_nonlinear"])
            assert r["overshoot_nonlinear"] == pytest.approx(r["overshoot_linear"], abs=1.0)


@pytest.mark.parametrize("gains", [Gains(K1=5.0, K2=5.0, R1=0.25, R2=0.25), Gains(K1=20.0, K2=20.0, R1=1.0, R2=1.0)])
def test_agreement_for_other_gains(gains):
    a = analyze(gains, UAVParams(), dt=0.02)
    for ch in ("horizontal", "vertical"):
        assert a[ch]["relative_difference"] < 0.15


def test_gain_roles_k_sets_pole_sum_r_sets_stiffness():
    base = analyze(Gains(), measure=False)
    more_r = analyze(Gains(R1=1.0, R2=1.0), measure=False)
    more_k = analyze(Gains(K1=20.0, K2=20.0), measure=False)
    total = lambda a: sum(p[0] for p in a["horizontal"]["poles"])  # noqa: E731
    assert total(more_r) == pytest.approx(total(base), rel=1e-6)  # R leaves the pole sum -K/V unchanged
    assert total(more_k) == pytest.approx(2 * total(base), rel=1e-6)
    assert more_r["horizontal"]["damping_ratio"] < base["horizontal"]["damping_ratio"]
    assert more_k["horizontal"]["damping_ratio"] > base["horizontal"]["damping_ratio"]


def test_analyze_rejects_unflyable_direction():
    with pytest.raises(ValueError, match="pitch"):
        analyze(Gains(), UAVParams(), direction=(1, 0, 5), measure=False)
    with pytest.raises(ValueError, match="direction"):
        analyze(Gains(), UAVParams(), direction=(0, 0, 0), measure=False)


def test_los_alone_is_undamped_and_reported_as_never_settling():
    a = analyze(Gains(K1=0.0, K2=0.0), UAVParams(), direction=(1, 1, 1), dt=0.05, t_end=30.0)
    for ch in ("horizontal", "vertical"):
        r = a[ch]
        assert not r["stable"] and r["settling_time_linear"] == math.inf
        np.testing.assert_allclose(sorted(abs(p[1]) for p in r["poles"]), [math.sqrt(0.5)] * 2, rtol=1e-6)
        assert max(abs(p[0]) for p in r["poles"]) < 1e-6
        assert math.isnan(r["settling_time_nonlinear"])


@pytest.mark.parametrize("curvature, slope", [(0.0, 0.0), (1 / 17.6, 0.0), (-1 / 17.6, 0.0), (1 / 17.6, 0.364), (0.0, -0.364)])
def test_tracker_linearization_matches_the_frenet_prediction(curvature, slope):
    """Horizontal: s^2 + (K1 / V_c) s + R1 + kappa^2 V_c^2; vertical: s^2 + (K2 / V) s + R2."""
    from guidance.linearize import analyze_tracker

    g, p = Gains(), UAVParams()
    a = analyze_tracker(g, p, curvature=curvature, slope=slope)
    assert a["equilibrium_residual"] < 1e-12  # steady flight on the piece is an equilibrium (feed-forward)
    vc = p.V * math.cos(math.atan(slope))
    want_h = np.sort_complex(np.roots([1.0, g.K1 / vc, g.R1 + (curvature * vc) ** 2]))
    want_v = np.sort_complex(np.roots([1.0, g.K2 / p.V, g.R2]))
    got_h = np.sort_complex(np.array([complex(*q) for q in a["horizontal"]["poles"]]))
    got_v = np.sort_complex(np.array([complex(*q) for q in a["vertical"]["poles"]]))
    np.testing.assert_allclose(got_h, want_h, atol=1e-5)
    np.testing.assert_allclose(got_v, want_v, atol=1e-5)


def test_tracker_on_a_line_settles_as_its_linearization_predicts():
    import control

    from guidance import PathFollower
    from guidance.linearize import analyze_tracker, tracker_system

    g, p = Gains(), UAVParams()
    lin = control.linearize(tracker_system(g, p), np.zeros(4), np.zeros(2))
    t = np.arange(0, 300) * 0.02
    resp = control.forced_response(lin, T=t, U=np.zeros((2, len(t))), X0=[-1.0, 0.0, 0.0, 0.0])
    f = PathFollower([[0, 0, 100], [5000, 0, 100]], g, p, [0.0, -1.0, 100.0, 0.0, 0.0], turn_radius=17.6)
    e = [-1.0]
    for _ in range(len(t) - 1):
        e.append(f.step(0.02)[0][1])
    np.testing.assert_allclose(np.array(e), np.asarray(resp.outputs)[0], atol=0.02)
    assert analyze_tracker(g, p)["horizontal"]["stable"]
