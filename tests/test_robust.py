"""Robust localisation from pools (paper 000) through the Python API: hyperfix.locate with RANSAC
and the baselines, their options and validation, the inlier outputs, and simulate_pool."""

from __future__ import annotations

from typing import Any

import hyperfix
import numpy as np
import pytest
from conftest import SEED
from hyperfix import InputError, TdoaTable, _core
from hyperfix.simulate import PAPER_DATASETS, room12, room_path
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

#: Radius of paper 000's "% within" figures (m).
RADIUS = 0.15


@pytest.fixture(scope="module")
def pool_c() -> hyperfix.Scene:
    """Dataset (c): 12 microphones, four candidates per pair, about 86 % outliers (120 frames)."""
    return hyperfix.simulate_pool(dataset="c", frames=120, seed=SEED + 11)


def frame_of_rows(t: TdoaTable) -> np.ndarray:
    return np.repeat(np.arange(t.n_frames), np.diff(t.offsets))


def predicted(r: np.ndarray, t: TdoaTable, s: np.ndarray) -> np.ndarray:
    """``||r_i - s|| - ||r_j - s||`` per row, for per-row positions ``s`` (m)."""
    return np.linalg.norm(r[t.i] - s, axis=1) - np.linalg.norm(r[t.j] - s, axis=1)


def test_ransac_locates_dataset_c_and_reports_its_inliers(pool_c: hyperfix.Scene) -> None:
    sc = pool_c
    assert 0.83 < float(np.mean(~sc.is_true)) < 0.89  # the dataset is what it claims
    res = hyperfix.locate(sc.sensors, sc.tdoa, method="ransac")
    ev = hyperfix.evaluate(res, sc.truth)
    assert ev.within >= 97.0, f"seed {SEED}: {ev}"
    assert ev.median < 0.02, f"seed {SEED}: {ev}"
    t = sc.tdoa
    fr = frame_of_rows(t)
    # n_inliers is the count of inlier rows of each frame, at most one per (frame, pair)
    np.testing.assert_array_equal(res.n_inliers, np.bincount(fr[res.inlier], minlength=t.n_frames))
    lo, hi = np.minimum(t.i, t.j), np.maximum(t.i, t.j)
    keys = (fr * 12 + lo) * 12 + hi
    assert np.unique(keys[res.inlier]).size == int(res.inlier.sum())
    # an inlier row fits the estimate within the threshold and the true source nearly as well;
    # most true rows are found (some "outliers" are echoes off a microphone's own wall, which
    # arrive with the direct sound and so agree with the truth as well)
    ok_rows = res.ok[fr]
    resid = t.z - predicted(sc.sensors.positions, t, res.position[fr])
    assert (np.abs(resid[res.inlier & ok_rows]) < 0.05 + 1e-9).all()
    to_truth = t.z - predicted(sc.sensors.positions, t, sc.truth.position[fr])
    assert float(np.mean(np.abs(to_truth[res.inlier]) < 0.07)) > 0.99
    assert float(np.mean(res.inlier[sc.is_true & ok_rows])) > 0.75
    assert (res.n_inliers[res.ok] >= 10).all()
    # the pool methods report n_used = the candidates they ended up with
    np.testing.assert_array_equal(res.n_used, res.n_inliers)
    e = res[3]
    assert e.n_inliers == res.n_inliers[3] and e.inlier.shape == (t.offsets[4] - t.offsets[3],)
    assert f"{e.n_inliers} inliers" in repr(e)


def test_ransac_beats_every_baseline_on_dataset_c(pool_c: hyperfix.Scene) -> None:
    sc = pool_c
    ours = hyperfix.evaluate(hyperfix.locate(sc.sensors, sc.tdoa, method="ransac"), sc.truth).within
    for method in hyperfix.BASELINE_METHODS:
        res = hyperfix.locate(sc.sensors, sc.tdoa, method=method)
        assert len(res) == sc.tdoa.n_frames and res.position.shape == (sc.tdoa.n_frames, 3)
        base = hyperfix.evaluate(res, sc.truth).within
        assert base < ours - 20.0, f"seed {SEED}: {method} {base} vs ransac {ours}"


def test_n_inliers_is_n_used_for_the_other_methods(pool_c: hyperfix.Scene) -> None:
    sc = pool_c
    for method in ("ml", "chan-ho-best", "velasco"):
        res = hyperfix.locate(sc.sensors, sc.tdoa, method=method)
        np.testing.assert_array_equal(res.n_inliers, res.n_used)
        assert not res.inlier.any() and res.inlier.shape == (len(sc.tdoa),)
        assert (res.n_used[res.ok] == 66).all()  # one candidate per pair
        table = hyperfix.EstimateTable.from_result(res)
        np.testing.assert_array_equal(table.n_inliers, res.n_used)
    rob = hyperfix.locate(sc.sensors, sc.tdoa, method="ransac")
    table = hyperfix.EstimateTable.from_result(rob)
    np.testing.assert_array_equal(table.n_inliers, rob.n_inliers)


def test_same_seed_same_result_on_any_thread_count(pool_c: hyperfix.Scene) -> None:
    sc = pool_c
    a = hyperfix.locate(sc.sensors, sc.tdoa, method="ransac", seed=7, sampling="uniform", threads=1)
    b = hyperfix.locate(sc.sensors, sc.tdoa, method="ransac", seed=7, sampling="uniform", threads=2)
    np.testing.assert_array_equal(a.position, b.position)
    np.testing.assert_array_equal(a.inlier, b.inlier)
    np.testing.assert_array_equal(a.iterations, b.iterations)
    assert a.seed == 7
    c = hyperfix.locate(sc.sensors, sc.tdoa, method="ransac", seed=8, sampling="uniform")
    assert not np.array_equal(a.iterations, c.iterations)  # the seed reaches the core


def test_options_reach_the_core(pool_c: hyperfix.Scene) -> None:
    sc = pool_c
    base = hyperfix.locate(sc.sensors, sc.tdoa, method="ransac")
    # a hard iteration limit of 1 ... 3 caps the reported RANSAC iterations
    capped = hyperfix.locate(sc.sensors, sc.tdoa, method="ransac", ransac_max_iterations=3, min_iterations=1)
    assert capped.iterations.max() <= 3 < base.iterations.max()
    # a wider threshold accepts more inliers; an impossible min_inliers fails every frame
    wide = hyperfix.locate(sc.sensors, sc.tdoa, method="ransac", threshold=0.15)
    assert wide.n_inliers.sum() > base.n_inliers.sum()
    none = hyperfix.locate(sc.sensors, sc.tdoa, method="ransac", min_inliers=67)
    assert set(none.status.tolist()) == {"no_consensus"}
    # the sampling reaches the core: uniform draws other samples than PROSAC (same seed)
    uni = hyperfix.locate(sc.sensors, sc.tdoa, method="ransac", sampling="uniform")
    assert not np.array_equal(base.iterations, uni.iterations)
    assert hyperfix.evaluate(uni, sc.truth).within >= 97.0
    # the tl1 truncation changes the baseline's answer
    t1 = hyperfix.locate(sc.sensors, sc.tdoa, method="tl1-random", truncation=0.05)
    t2 = hyperfix.locate(sc.sensors, sc.tdoa, method="tl1-random", truncation=1.0)
    assert not np.allclose(t1.position, t2.position, equal_nan=True)


@pytest.mark.parametrize(
    "kwargs,fragment",
    [
        ({"threshold": 0.0}, "threshold = 0.0: must be > 0"),
        ({"threshold": -0.05}, "threshold = -0.05: must be > 0"),
        ({"threshold": float("nan")}, "threshold"),
        ({"threshold": float("inf")}, "threshold"),
        ({"confidence": 1.0}, "confidence = 1.0: must be in (0, 1)"),
        ({"confidence": 0.0}, "confidence"),
        ({"min_iterations": -1}, "min_iterations"),
        ({"min_iterations": 30, "ransac_max_iterations": 10}, "must be <= ransac_max_iterations = 10"),
        ({"ransac_max_iterations": 0}, "ransac_max_iterations"),
        ({"min_inliers": 0}, "min_inliers"),
        ({"sampling": "random"}, "unknown sampling 'random'"),
        ({"seed": -1}, "seed = -1"),
        ({"seed": 2**64}, "seed"),
        ({"seed": 1.5}, "seed"),
        ({"velasco_outliers": -2}, "velasco_outliers"),
        ({"truncation": 0}, "truncation"),
        ({"method": "RANSAC"}, "unknown method 'RANSAC'"),
    ],
)
def test_bad_robust_options_are_input_errors(kwargs: dict[str, Any], fragment: str) -> None:
    sc = hyperfix.simulate_pool(dataset="c", frames=2, seed=1)
    opts = {"method": "ransac", **kwargs}
    with pytest.raises(InputError) as e:
        hyperfix.locate(sc.sensors, sc.tdoa, **opts)
    assert fragment in str(e.value)


def test_prosac_needs_scores_and_uniform_does_not() -> None:
    sc = hyperfix.simulate_pool(dataset="c", frames=3, seed=2)
    t = sc.tdoa
    bare = TdoaTable(t.frame, t.i, t.j, t.z)
    with pytest.raises(InputError, match="sampling 'prosac' needs scores"):
        hyperfix.locate(sc.sensors, bare, method="ransac", sampling="prosac")
    res = hyperfix.locate(sc.sensors, bare, method="ransac", sampling="uniform")
    assert hyperfix.evaluate(res, sc.truth).within == 100.0


def test_impossible_tdoas_are_kept_as_outliers() -> None:
    """A pool row with |z| beyond its sensors' distance is no error: it can only be an outlier."""
    sc = hyperfix.simulate_pool(dataset="a", frames=6, seed=3)
    t = sc.tdoa
    r = sc.sensors.positions
    z = t.z.copy()
    base = np.linalg.norm(r[t.i] - r[t.j], axis=1)
    bad = np.arange(len(z)) % 5 == 0
    z[bad] = np.where(z[bad] >= 0, 1.0, -1.0) * (base[bad] + 3.0)
    pool = TdoaTable(t.frame, t.i, t.j, z, score=t.score)
    res = hyperfix.locate(sc.sensors, pool, method="ransac")
    assert res.ok.all() and hyperfix.evaluate(res, sc.truth).within == 100.0
    assert not res.inlier[bad].any()
    assert (res.n_inliers == np.bincount(frame_of_rows(t)[~bad], minlength=6)).all()
    for method in hyperfix.METHODS:  # every method takes them without an error
        assert len(hyperfix.locate(sc.sensors, pool, method=method)) == 6


def test_frames_with_fewer_than_three_pairs_get_a_status() -> None:
    sc = hyperfix.simulate_pool(dataset="c", frames=2, seed=4)
    t = sc.tdoa
    # frame 2: eight rows over two distinct pairs (one of them written both ways round)
    extra_i = np.array([0, 0, 1, 0, 2, 2, 1, 0])
    extra_j = np.array([1, 1, 0, 2, 0, 0, 0, 1])
    table = TdoaTable(
        np.r_[t.frame, np.full(8, 2)],
        np.r_[t.i, extra_i],
        np.r_[t.j, extra_j],
        np.r_[t.z, np.linspace(-0.5, 0.5, 8)],
        score=np.r_[t.score, np.full(8, 0.9)],
    )
    for method in hyperfix.METHODS:
        res = hyperfix.locate(sc.sensors, table, method=method)
        assert len(res) == 3, method
        assert res.status[2] in ("underdetermined", "no_consensus"), (method, res.status[2])
        assert np.isnan(res.position[2]).all() and res.n_inliers[2] == 0


def test_ransac_in_2d() -> None:
    rng = np.random.default_rng(SEED + 5)
    r = rng.uniform(0.0, 6.0, (7, 2))
    truth = rng.uniform(1.0, 5.0, (20, 2))
    i, j = np.triu_indices(7, 1)
    rows = []
    for k, s in enumerate(truth):
        z = np.linalg.norm(r[i] - s, axis=1) - np.linalg.norm(r[j] - s, axis=1)
        z = z + 0.003 * rng.standard_normal(z.size)
        base = np.linalg.norm(r[i] - r[j], axis=1)
        wrong = rng.uniform(-1.0, 1.0, (2, z.size)) * base
        good = rng.random(z.size) < 0.6
        cands = np.vstack([np.where(good, z, wrong[0]), wrong])
        for h in range(3):
            rows.append((np.full(z.size, k), i, j, cands[h]))
    t = TdoaTable(*(np.concatenate([x[c] for x in rows]) for c in range(4)))
    res = hyperfix.locate(r, t, method="ransac", threshold=0.02)
    err = np.linalg.norm(res.position - truth, axis=1)
    assert res.ok.sum() >= 19 and np.nanmedian(err) < 0.01, f"seed {SEED}: {np.nanmedian(err)}"


def test_minimal_candidates_are_split_per_frame() -> None:
    sc = hyperfix.simulate(frames=5, sigma=0.0, seed=2)
    res = hyperfix.locate(sc.sensors, sc.tdoa, method="minimal")
    assert len(res.candidates) == 5
    for k, cand in enumerate(res.candidates):
        assert cand.shape == (res.n_candidates[k], 3)
        assert cand.shape[0] >= 1
        # the true source is one of the minimal solver's candidates
        assert np.linalg.norm(cand - sc.truth.position[k], axis=1).min() < 1e-6
        np.testing.assert_array_equal(res[k].candidates, cand)


def test_locate_frame_with_ransac() -> None:
    sc = hyperfix.simulate_pool(dataset="c", frames=1, seed=6)
    t = sc.tdoa
    e = hyperfix.locate_frame(sc.sensors, t.i, t.j, t.z, scores=t.score, method="ransac", seed=3)
    assert e.ok and np.linalg.norm(e.position - sc.truth.position[0]) < RADIUS
    assert e.n_inliers == int(e.inlier.sum()) > 10


# ----------------------------------------------------------------------------------------------
# simulate_pool
# ----------------------------------------------------------------------------------------------


def test_paper_datasets_match_the_core_defaults() -> None:
    r = room12()
    truth = room_path(5)
    for name, shape in PAPER_DATASETS.items():
        implicit = _core.simulate_pool(r, truth, dataset=name, seed=9)
        explicit = _core.simulate_pool(
            r,
            truth,
            dataset=name,
            seed=9,
            sigma_samples=shape.sigma_samples,
            hypotheses=shape.hypotheses,
            p_true=shape.p_true,
            missing=shape.missing,
        )
        for key in implicit:
            np.testing.assert_array_equal(implicit[key], explicit[key], err_msg=f"{name} {key}")


def test_simulate_pool_shapes() -> None:
    a = hyperfix.simulate_pool(dataset="a", frames=30, seed=1)
    assert len(a.tdoa) == 30 * 66 and a.is_true is not None and a.is_true.all()
    assert a.sigma == pytest.approx(2 * 343 / 96000)
    b = hyperfix.simulate_pool(dataset="b", frames=200, seed=1)
    assert b.is_true is not None
    assert 0.17 < 1 - len(b.tdoa) / (200 * 66) < 0.23  # 20 % of the pairs missing
    assert 0.17 < float(np.mean(~b.is_true)) < 0.23  # 20 % of the others are outliers
    c = hyperfix.simulate_pool(dataset="c", frames=10, seed=1)
    assert len(c.tdoa) == 10 * 66 * 4 and c.tdoa.score is not None
    # rows of a pair are listed by decreasing score; frame times follow the 1000-sample hop
    t = c.tdoa
    fr = frame_of_rows(t)
    same = (np.diff(fr) == 0) & (np.diff(t.i) == 0) & (np.diff(t.j) == 0)
    assert (np.diff(t.score)[same] <= 0).all()
    assert t.time is not None
    np.testing.assert_allclose(t.time, t.frame * 1000 / 96000)
    # the truth is the room path and the true rows agree with it
    np.testing.assert_allclose(c.truth.position, room_path(10, 96.0))
    true_rows = c.is_true
    assert true_rows is not None
    pred = predicted(c.sensors.positions, t, c.truth.position[fr])
    assert np.abs((t.z - pred)[true_rows]).max() < 6 * c.sigma
    assert c.sensors_est is None and c.locator_sensors is c.sensors
    # (d): perturbed microphones, same ids, errors of about mic_error
    d = hyperfix.simulate_pool(dataset="d", frames=3, seed=1, mic_error=0.05)
    assert d.sensors_est is not None and d.sensors_est.ids == d.sensors.ids
    dev = d.sensors_est.positions - d.sensors.positions
    assert 0.025 < float(np.std(dev)) < 0.08
    assert d.locator_sensors is d.sensors_est
    assert "dataset d" in repr(d) and "\n" not in repr(d)
    # overrides
    o = hyperfix.simulate_pool(dataset="c", frames=4, seed=1, hypotheses=2, missing=0.5, frame_rate=10)
    assert len(o.tdoa) < 4 * 66 * 2 and o.tdoa.time is not None and o.tdoa.time.max() == pytest.approx(0.3)


def test_simulate_pool_is_seeded() -> None:
    a = hyperfix.simulate_pool(dataset="d", frames=5, seed=3)
    b = hyperfix.simulate_pool(dataset="d", frames=5, seed=3)
    c = hyperfix.simulate_pool(dataset="d", frames=5, seed=4)
    np.testing.assert_array_equal(a.tdoa.z, b.tdoa.z)
    assert a.sensors_est is not None and b.sensors_est is not None and c.sensors_est is not None
    np.testing.assert_array_equal(a.sensors_est.positions, b.sensors_est.positions)
    assert not np.array_equal(a.tdoa.z, c.tdoa.z)
    assert not np.array_equal(a.sensors_est.positions, c.sensors_est.positions)


@pytest.mark.parametrize(
    "kwargs,fragment",
    [
        ({"dataset": "e"}, "unknown dataset 'e'"),
        ({"dataset": "c", "mic_error": 0.01}, "mic_error applies to dataset d only"),
        ({"dataset": "d", "mic_error": -0.01}, "mic_error"),
        ({"missing": 1.5}, "missing = 1.5"),
        ({"outliers": -0.1}, "outliers"),
        ({"hypotheses": 0}, "hypotheses"),
        ({"sigma": -1.0}, "sigma"),
        ({"frames": 0}, "frames"),
        ({"echo_share": 2.0}, "echo_share"),
        ({"fs": 0.0}, "fs"),
    ],
)
def test_simulate_pool_bad_arguments(kwargs: dict[str, Any], fragment: str) -> None:
    with pytest.raises(InputError) as e:
        hyperfix.simulate_pool(**kwargs)
    assert fragment in str(e.value)


# ----------------------------------------------------------------------------------------------
# Hypothesis: random pools give a result or an InputError, nothing else
# ----------------------------------------------------------------------------------------------

ODD_FLOATS = st.sampled_from([0.0, -0.05, 1e-12, 0.05, 1.0, 1e9, float("nan"), float("inf")])


@st.composite
def random_pools(draw: st.DrawFn) -> dict[str, Any]:
    """Random sensors and pools (repeated pairs, |z| beyond the baseline, few pairs) and
    random robust options, mostly valid."""
    dim = draw(st.sampled_from([2, 3]))
    n = draw(st.integers(1, 7))
    p = draw(st.integers(0, 40))
    elems = st.one_of(st.floats(-6.0, 6.0), st.sampled_from([0.0, 1e-9, 50.0, -50.0]))
    sensors = draw(hnp.arrays(np.float64, (n, dim), elements=elems))
    i = draw(hnp.arrays(np.int64, (p,), elements=st.integers(0, max(n - 1, 0))))
    j = draw(hnp.arrays(np.int64, (p,), elements=st.integers(0, max(n - 1, 0))))
    j = np.where(i == j, (j + 1) % max(n, 1), j)
    z = draw(hnp.arrays(np.float64, (p,), elements=elems))
    frame = np.sort(draw(hnp.arrays(np.int64, (p,), elements=st.integers(0, 3))))
    score = draw(st.one_of(st.none(), hnp.arrays(np.float64, (p,), elements=st.floats(0.0, 1.0))))
    opts: dict[str, Any] = {"method": draw(st.sampled_from(["ransac"] * 3 + list(hyperfix.POOL_METHODS)))}
    for key, strategy in (
        ("threshold", st.one_of(st.floats(1e-4, 1.0), ODD_FLOATS)),
        ("confidence", st.sampled_from([0.5, 0.99, 0.0, 1.0, 1.5])),
        ("min_iterations", st.sampled_from([0, 1, 20, -1, 10**6])),
        ("ransac_max_iterations", st.sampled_from([1, 5, 200, 0])),
        ("min_inliers", st.sampled_from([None, 1, 3, 0, 1000])),
        ("sampling", st.sampled_from(list(hyperfix.SAMPLINGS) + ["PROSAC"])),
        ("seed", st.sampled_from([0, 1, 2**64 - 1, -1, 2**64])),
        ("truncation", st.one_of(st.floats(1e-3, 2.0), ODD_FLOATS)),
        ("threads", st.sampled_from([None, 1, 2, 0])),
    ):
        if draw(st.booleans()):
            opts[key] = draw(strategy)
    return {"sensors": sensors, "frame": frame, "i": i, "j": j, "z": z, "score": score, "opts": opts}


@given(pb=random_pools())
def test_random_pools_give_a_result_or_an_input_error(pb: dict[str, Any]) -> None:
    try:
        table = TdoaTable(pb["frame"], pb["i"], pb["j"], pb["z"], score=pb["score"])
        res = hyperfix.locate(pb["sensors"], table, **pb["opts"])
    except InputError:
        return
    assert len(res) == table.n_frames and res.inlier.shape == (len(table),)
    assert set(res.status.tolist()) <= set(hyperfix.STATUS_NAMES)
    assert np.isfinite(res.position[res.ok]).all() and np.isnan(res.position[~res.ok]).all()
    assert (res.n_inliers >= 0).all() and (res.n_inliers[~res.ok] == 0).all()
    fr = frame_of_rows(table)
    np.testing.assert_array_equal(
        np.bincount(fr[res.inlier], minlength=table.n_frames)[res.ok], res.n_inliers[res.ok]
    )
    repr(res)
