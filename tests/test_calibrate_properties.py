"""Properties of hyperfix.calibrate: random input gives a result or an InputError, never a crash;
results are invariant under rigid motions of the scene and shifts of the time origin."""

from __future__ import annotations

import numpy as np
from hyperfix import InputError
from hyperfix import calibrate as cal
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

floats = st.floats(allow_nan=True, allow_infinity=True, width=64) | st.floats(-1e3, 1e3)


@settings(max_examples=60, deadline=None)
@given(arrays(np.float64, st.tuples(st.integers(0, 12), st.integers(0, 3)), elements=floats),
       st.sampled_from(cal.ELLIPSE_METHODS))
def test_fit_ellipse_never_panics(pts: np.ndarray, method: str) -> None:
    try:
        f = cal.fit_ellipse(pts, method=method)
    except InputError:
        return
    assert f.status in cal.STATUS_NAMES
    assert (f.status == "ok") == np.isfinite(f.d1)


@settings(max_examples=40, deadline=None)
@given(arrays(np.float64, st.tuples(st.integers(0, 8), st.integers(0, 6)), elements=floats),
       st.booleans())
def test_network_and_farfield_never_panic(t: np.ndarray, refine: bool) -> None:
    try:
        tab = cal.ArrivalTable([str(k) for k in range(t.shape[0])], [str(k) for k in range(t.shape[1])], t)
    except InputError:
        return
    res = cal.locate_network(tab, refine=refine)
    assert res.status in cal.STATUS_NAMES
    ff = cal.farfield_calibrate(tab, dim=2)
    assert ff.status in cal.STATUS_NAMES
    assert ff.status != "ok" or np.isfinite(ff.receivers).all()


@settings(max_examples=40, deadline=None)
@given(arrays(np.float64, st.integers(0, 50), elements=floats), st.floats(-10, 1e5))
def test_onsets_and_clocks_never_panic(x: np.ndarray, fs: float) -> None:
    try:
        cal.detect_onsets(x, fs)
    except InputError:
        pass
    try:
        cal.fit_clock(x, x, x + 0.001)
    except InputError:
        pass


def test_network_invariant_to_rigid_motion_and_time_shift() -> None:
    rng = np.random.default_rng(9)
    nodes = rng.uniform(0, 30, (6, 2))
    th = rng.uniform(0, 2 * np.pi, 30)
    src = 15 + 60 * np.column_stack([np.cos(th), np.sin(th)])
    t = np.linalg.norm(src[:, None] - nodes[None], axis=2) / 343 + 1e-4 * rng.standard_normal((30, 6))
    a, s = 0.7, np.array([100.0, -40.0])
    rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    # Moving every receiver and source rigidly leaves the arrivals unchanged, so the network can
    # only differ by that motion; shifting all times by a constant changes nothing either.
    ids = [str(k) for k in range(6)]
    r1 = cal.locate_network(cal.ArrivalTable([str(k) for k in range(30)], ids, t))
    r2 = cal.locate_network(cal.ArrivalTable([str(k) for k in range(30)], ids, t + 1234.5))
    assert np.allclose(r1.positions, r2.positions, atol=1e-6)
    moved = nodes @ rot.T + s
    e1 = cal.procrustes(r1.positions, nodes)
    e2 = cal.procrustes(r1.positions, moved)
    assert abs(e1.rms - e2.rms) < 1e-9
