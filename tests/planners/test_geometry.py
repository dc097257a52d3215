"""The exact segment/box test against exact rational arithmetic (hypothesis)."""

from __future__ import annotations

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from planners.collision import evaluate_batch, segment_box_interval, segments_hit_boxes
from planners.reference import segment_box_interval_reference, segment_hits_box_exact

# coordinates on a binary grid (multiples of 1/4 m): differences are exact in floats,
# so the float test must agree with exact arithmetic except within one ulp of t
grid = st.integers(-40, 40).map(lambda i: i / 4.0)
point = st.tuples(grid, grid, grid)


@st.composite
def boxes(draw):
    lo = draw(point)
    size = draw(st.tuples(*(st.integers(0, 20).map(lambda i: i / 4.0) for _ in range(3))))
    return (lo[0], lo[1], lo[2], lo[0] + size[0], lo[1] + size[1], lo[2] + size[2])


@st.composite
def touching_segments(draw):
    """Segments built to graze a box: through a face, an edge or a corner, or lying in a face."""
    b = draw(boxes())
    lo, hi = np.array(b[:3]), np.array(b[3:])
    # a point on the boundary: pick for each axis lo, hi or in between
    choice = draw(st.tuples(*(st.sampled_from(["lo", "hi", "mid"]) for _ in range(3))))
    assume(any(c != "mid" for c in choice))
    on = np.array([lo[a] if c == "lo" else hi[a] if c == "hi" else (lo[a] + hi[a]) / 2 for a, c in enumerate(choice)])
    d = np.array(draw(st.tuples(*(st.integers(-8, 8) for _ in range(3)))), dtype=float)
    # keep the segment outside on the touching axes: direction tangent there
    for a, c in enumerate(choice):
        if c != "mid":
            d[a] = 0.0 if draw(st.booleans()) else d[a]
    s = draw(st.integers(0, 4)) / 4.0
    p = on - s * d
    q = on + (1 - s) * d
    return tuple(p), tuple(q), b


BIG = (np.full(3, -1e3), np.full(3, 1e3))


def _check(p, q, b):
    exact = segment_hits_box_exact(p, q, b)
    # the batch kernel (reciprocal slabs, widened by T_EPS) must never miss a contact either
    _, v, _ = evaluate_batch(np.array([[p, q]], dtype=float), np.array([b], dtype=float), *BIG, 2.0, 0.5)
    if exact:
        assert v[0] > 0, (p, q, b)
    hit, t0, t1 = segment_box_interval(np.array(p), np.array(q), np.array(b))
    ref_hit, rt0, rt1 = segment_box_interval_reference(p, q, b)
    assert hit == ref_hit
    if hit:
        assert (t0, t1) == (rt0, rt1)
    # never misses a real contact; a false contact only across a sub-ulp gap
    if exact:
        assert hit, (p, q, b)
    elif hit:
        assert abs(t1 - t0) <= 1e-12, (p, q, b, t0, t1)


@settings(max_examples=400, deadline=None)
@given(point, point, boxes())
def test_random_segments_match_exact_arithmetic(p, q, b):
    _check(p, q, b)


@settings(max_examples=400, deadline=None)
@given(touching_segments())
def test_grazing_segments_are_collisions(data):
    p, q, b = data
    _check(p, q, b)


@settings(max_examples=200, deadline=None)
@given(boxes(), st.tuples(*(st.floats(0, 1) for _ in range(3))), st.tuples(*(st.floats(0, 1) for _ in range(3))))
def test_segment_fully_inside_hits(b, u, w):
    lo, hi = np.array(b[:3]), np.array(b[3:])
    p, q = lo + np.array(u) * (hi - lo), lo + np.array(w) * (hi - lo)
    hit, t0, t1 = segment_box_interval(p, q, np.array(b))
    assert hit and t0 == 0.0 and t1 == 1.0


@settings(max_examples=200, deadline=None)
@given(point, boxes())
def test_degenerate_segment_is_point_in_box(p, b):
    hit, _, _ = segment_box_interval(np.array(p), np.array(p), np.array(b))
    inside = all(b[a] <= p[a] <= b[a + 3] for a in range(3))
    assert hit == inside


def test_hand_cases():
    b = np.array([0.0, 0.0, 0.0, 1.0, 1.0, 1.0])
    cases = [
        ((-1, 0.5, 0.5), (2, 0.5, 0.5), True),  # through
        ((-1, 1.0, 0.5), (2, 1.0, 0.5), True),  # lies in the face y = 1
        ((-1, 1.0, 1.0), (2, 1.0, 1.0), True),  # along an edge
        ((-1, -1, 0.5), (1, 1, 0.5), True),  # through the edge x=0,y=0 only... and inside
        ((-1, 0, 0.5), (1, 2, 0.5), True),  # touches the edge x=0, y=1 only
        ((-1, 1e-7, 0.5), (1, 2 + 1e-7, 0.5), False),  # misses that edge by 1e-7
        ((1, 1, 1), (2, 2, 2), True),  # starts at a corner
        ((2, 2, 2), (3, 3, 3), False),
        ((0.5, 0.5, 2), (0.5, 0.5, 1.0), True),  # ends on the top face
        ((0.5, 0.5, 2), (0.5, 0.5, 1.0 + 1e-9), False),
        ((-1, 0.5, 0.5), (-0.5, 0.5, 0.5), False),  # short of the box
    ]
    for p, q, expected in cases:
        assert segment_box_interval(np.array(p, float), np.array(q, float), b)[0] is expected, (p, q)
        assert segment_hits_box_exact(p, q, b) is expected, (p, q)


def test_segments_hit_boxes_matrix(rng):
    p = rng.uniform(-2, 3, size=(50, 3))
    q = rng.uniform(-2, 3, size=(50, 3))
    bx = np.array([[0, 0, 0, 1, 1, 1], [1.5, 1.5, 1.5, 2, 2, 2.0]])
    m = segments_hit_boxes(p, q, bx)
    for i in range(50):
        for j in range(2):
            assert m[i, j] == segment_hits_box_exact(p[i], q[i], bx[j])
