"""Hypothesis properties.

(a) ``locate`` (ml and srls) is equivariant under translating and rotating the whole scene, and
    invariant under swapping ``i`` and ``j`` with ``z`` negated (and, for ml, scaling the units).
(b) Random arrays and random files fed to every public function give a result or an
    ``InputError``, and nothing else (no other exception, no crash).
"""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any

import hyperfix
import numpy as np
import pytest
from hyperfix import EstimateTable, InputError, SensorTable, TdoaTable, TruthTable
from hyperfix.io import read_estimates, read_sensors, read_tdoa, read_truth
from hypothesis import assume, given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

# ----------------------------------------------------------------------------------------------
# (a) invariances
# ----------------------------------------------------------------------------------------------

#: Agreement required between transformed estimates (m); LM stops at a 1e-10 relative step.
INVARIANCE_TOL = 1e-6


def rotation(dim: int, angles: list[float]) -> np.ndarray:
    if dim == 2:
        c, s = np.cos(angles[0]), np.sin(angles[0])
        return np.array([[c, -s], [s, c]])
    q = np.array(angles[:4]) + np.array([1e-3, 0.0, 0.0, 0.0])
    w, x, y, z = q / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


@st.composite
def scenes(draw: st.DrawFn, star: bool) -> dict[str, Any]:
    """A well-conditioned noisy frame plus a rigid motion and a swap mask."""
    dim = draw(st.sampled_from([2, 3]))
    n = draw(st.integers(dim + 3, 10))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    r = rng.uniform(-5.0, 5.0, (n, dim))
    s = rng.uniform(-2.0, 2.0, dim)
    assume(np.linalg.norm(r - s, axis=1).min() > 0.5)
    if star:
        i, j = np.arange(1, n), np.zeros(n - 1, dtype=np.int64)
    else:
        i, j = np.triu_indices(n, 1)
    d = np.linalg.norm(r - s, axis=1)
    z = d[i] - d[j] + 0.005 * rng.standard_normal(len(i))
    angles = draw(st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4))
    if dim == 2:
        angles[0] *= np.pi
    shift = np.array(draw(st.lists(st.floats(-100.0, 100.0), min_size=dim, max_size=dim)))
    swap = np.array(draw(st.lists(st.booleans(), min_size=len(i), max_size=len(i))))
    return {
        "r": r,
        "s": s,
        "i": i.astype(np.int64),
        "j": j.astype(np.int64),
        "z": z,
        "rot": rotation(dim, angles),
        "shift": shift,
        "swap": swap,
        "seed": seed,
    }


def locate_one(r: np.ndarray, i: np.ndarray, j: np.ndarray, z: np.ndarray, method: str) -> np.ndarray:
    e = hyperfix.locate_frame(r, i, j, z, method=method)
    assume(e.ok)
    return e.position


def check_invariances(sc: dict[str, Any], method: str) -> None:
    r, i, j, z = sc["r"], sc["i"], sc["j"], sc["z"]
    assume(hyperfix.crb(r, sc["s"], 0.005).rmse < 0.2)  # well conditioned: a unique, stable optimum
    base = locate_one(r, i, j, z, method)
    assume(np.linalg.norm(base - sc["s"]) < 0.5)
    moved = locate_one(r @ sc["rot"].T + sc["shift"], i, j, z, method)
    np.testing.assert_allclose(
        moved,
        base @ sc["rot"].T + sc["shift"],
        atol=INVARIANCE_TOL,
        err_msg=f"rigid motion, seed {sc['seed']}",
    )
    w = sc["swap"]
    swapped = locate_one(r, np.where(w, j, i), np.where(w, i, j), np.where(w, -z, z), method)
    np.testing.assert_allclose(swapped, base, atol=INVARIANCE_TOL, err_msg=f"i <-> j, seed {sc['seed']}")


@given(scenes(star=False))
def test_ml_is_equivariant(sc: dict[str, Any]) -> None:
    check_invariances(sc, "ml")
    # units: the same scene in millimetres
    base = locate_one(sc["r"], sc["i"], sc["j"], sc["z"], "ml")
    mm = locate_one(sc["r"] * 1000.0, sc["i"], sc["j"], sc["z"] * 1000.0, "ml")
    np.testing.assert_allclose(mm / 1000.0, base, atol=INVARIANCE_TOL)


@given(scenes(star=True))
def test_srls_is_equivariant(sc: dict[str, Any]) -> None:
    check_invariances(sc, "srls")


# ----------------------------------------------------------------------------------------------
# (b) random arrays and files: a result or an InputError, nothing else
# ----------------------------------------------------------------------------------------------

FLOATS = st.one_of(
    st.floats(-10.0, 10.0),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e-300, 1e300, np.nan, np.inf]),
)


def float_arrays(max_dims: int = 2) -> st.SearchStrategy[Any]:
    return st.one_of(
        hnp.arrays(
            np.float64,
            hnp.array_shapes(min_dims=0, max_dims=max_dims, min_side=0, max_side=6),
            elements=FLOATS,
        ),
        hnp.arrays(
            np.int64,
            hnp.array_shapes(min_dims=1, max_dims=max_dims, min_side=0, max_side=6),
            elements=st.integers(-3, 8),
        ),
        st.lists(FLOATS, max_size=5),
        st.sampled_from([None, "abc", [[1.0, 2.0], [3.0]], True, {"a": 1}]),
    )


def index_arrays(n: int) -> st.SearchStrategy[Any]:
    return st.one_of(
        hnp.arrays(np.int64, st.just((n,)), elements=st.integers(-2, 8)),
        hnp.arrays(np.float64, st.just((n,)), elements=st.sampled_from([0.0, 1.0, 2.5, np.nan, 3.0])),
        hnp.arrays(
            np.int64, hnp.array_shapes(min_dims=1, max_dims=2, max_side=5), elements=st.integers(0, 5)
        ),
        hnp.arrays(np.uint64, st.just((n,)), elements=st.sampled_from([0, 1, 2**64 - 1])),
        st.sampled_from([None, "x", [0.5], [True, False]]),
    )


BAD_OPTIONS = st.fixed_dictionaries(
    {},
    optional={
        "method": st.sampled_from(["", "ML", None, 3, "chanho"]),
        "loss": st.sampled_from(["huber2", None, "L2"]),
        "loss_scale": st.one_of(FLOATS, st.just("big")),
        "noise": st.sampled_from(["colour", 1]),
        "sigma": FLOATS,
        "formulation": st.sampled_from(["both", None]),
        "max_iterations": st.sampled_from([-2, 0, 2.0, 1.5, True]),
        "reference": st.one_of(st.integers(-2, 9), st.just("m0"), st.just(1.0)),
    },
)


@st.composite
def options(draw: st.DrawFn) -> dict[str, Any]:
    """Mostly valid options of locate; sometimes one or two bad ones."""
    loss = draw(st.sampled_from(list(hyperfix.LOSSES) + ["truncated-l2", "truncated-l1"]))
    opts: dict[str, Any] = {
        "method": draw(st.sampled_from(hyperfix.METHODS)),
        "loss": loss,
        "noise": draw(st.sampled_from(hyperfix.NOISE_MODELS)),
        "formulation": draw(st.sampled_from(hyperfix.FORMULATIONS)),
        "max_iterations": draw(st.integers(1, 30)),
    }
    if loss not in ("l2", "l1") or draw(st.booleans()):
        opts["loss_scale"] = draw(st.sampled_from([1e-6, 0.01, 0.5, 1e6]))
    if draw(st.booleans()):
        opts["sigma"] = draw(st.sampled_from([1e-9, 0.01, 3.0]))
    if draw(st.booleans()):
        opts["reference"] = draw(st.integers(0, 3))
    if draw(st.integers(0, 3)) == 0:
        opts.update(draw(BAD_OPTIONS))
    return opts


def only_input_errors(f: Any, *args: Any, **kwargs: Any) -> Any:
    try:
        return f(*args, **kwargs)
    except InputError:
        return None


GOOD_FLOATS = st.one_of(st.floats(-10.0, 10.0), st.sampled_from([0.0, 1e-12, 1e6, -1e6]))


@st.composite
def problems(draw: st.DrawFn) -> dict[str, Any]:
    """Mostly valid sensors and measurements of several frames, sometimes with one corruption."""
    dim = draw(st.sampled_from([2, 3]))
    n = draw(st.integers(1, 8))
    p = draw(st.integers(0, 20))
    sensors = draw(hnp.arrays(np.float64, (n, dim), elements=GOOD_FLOATS))
    i = draw(hnp.arrays(np.int64, (p,), elements=st.integers(0, max(n - 1, 0))))
    j = draw(hnp.arrays(np.int64, (p,), elements=st.integers(0, max(n - 1, 0))))
    j = np.where(i == j, (j + 1) % max(n, 1), j)
    z = draw(hnp.arrays(np.float64, (p,), elements=GOOD_FLOATS))
    frame = np.sort(draw(hnp.arrays(np.int64, (p,), elements=st.integers(-3, 3))))
    score = draw(st.one_of(st.none(), hnp.arrays(np.float64, (p,), elements=GOOD_FLOATS)))
    starts = None
    out = {"sensors": sensors, "frame": frame, "i": i, "j": j, "z": z, "score": score, "dim": dim}
    kind = draw(st.sampled_from(["none"] * 6 + ["sensors", "i", "z", "score", "shape", "starts", "dtype"]))
    if kind == "sensors":
        out["sensors"] = draw(float_arrays())
    elif kind in ("i", "z", "score") and p:
        arr = np.array(out[kind] if out[kind] is not None else np.zeros(p), dtype=float)
        arr[draw(st.integers(0, p - 1))] = draw(st.sampled_from([np.nan, np.inf, -1.0, 99.0, 0.5]))
        out[kind] = arr
    elif kind == "shape":
        out["z"] = draw(float_arrays(1))
    elif kind == "starts":
        starts = draw(float_arrays())
    elif kind == "dtype":
        out["i"] = out["i"].astype(draw(st.sampled_from([np.uint8, np.float32, np.int16, object])))
    out["starts"] = starts
    return out


@given(pb=problems(), opts=options(), threads=st.sampled_from([None, None, 1, 2, 0, -1, 10**9]))
def test_locate_random_arrays(pb: dict[str, Any], opts: dict[str, Any], threads: Any) -> None:
    table = only_input_errors(TdoaTable, pb["frame"], pb["i"], pb["j"], pb["z"], score=pb["score"])
    if table is None:
        return
    res = only_input_errors(
        hyperfix.locate, pb["sensors"], table, starts=pb["starts"], threads=threads, **opts
    )
    if res is not None:
        assert len(res) == table.n_frames and res.position.shape[0] == table.n_frames
        assert res.residuals.shape == (len(table),)
        assert set(res.status.tolist()) <= set(hyperfix.STATUS_NAMES)
        # an ok frame has a finite position; a failed one has none
        assert np.isfinite(res.position[res.ok]).all()
        assert np.isnan(res.position[~res.ok]).all()
        repr(res)


@given(pb=problems(), opts=options(), start=st.one_of(st.none(), float_arrays(1)))
def test_locate_frame_random_arrays(pb: dict[str, Any], opts: dict[str, Any], start: Any) -> None:
    e = only_input_errors(
        hyperfix.locate_frame,
        pb["sensors"],
        pb["i"],
        pb["j"],
        pb["z"],
        scores=pb["score"],
        start=start,
        **opts,
    )
    if e is not None:
        assert e.status in hyperfix.STATUS_NAMES
        repr(e)


@given(
    sensors=float_arrays(),
    source=float_arrays(1),
    sigma=st.one_of(FLOATS, st.just("1")),
    noise=st.sampled_from(["pairs", "arrivals", "x"]),
    pairs=st.one_of(
        st.none(),
        float_arrays(),
        hnp.arrays(np.int64, st.tuples(st.integers(0, 5), st.just(2)), elements=st.integers(-1, 6)),
    ),
)
def test_crb_random_arrays(sensors: Any, source: Any, sigma: Any, noise: str, pairs: Any) -> None:
    b = only_input_errors(hyperfix.crb, sensors, source, sigma, noise=noise, pairs=pairs)
    if b is not None:
        assert b.status in ("ok", "unobservable")
        repr(b)


@given(n=st.one_of(st.integers(-2, 10**12), st.just(2.5), st.just("3")), data=st.data())
def test_average_tdoa_random_arrays(n: Any, data: st.DataObject) -> None:
    p = data.draw(st.integers(0, 8))
    a = only_input_errors(
        hyperfix.average_tdoa,
        n,
        data.draw(index_arrays(p)),
        data.draw(index_arrays(p)),
        data.draw(float_arrays(1)),
        weights=data.draw(st.one_of(st.none(), float_arrays(1))),
    )
    if a is not None:
        assert a.sensors.shape == a.v.shape


@given(sensors=float_arrays(), d=float_arrays(1))
def test_minimal_reference_random_arrays(sensors: Any, d: Any) -> None:
    out = only_input_errors(hyperfix.minimal_reference, sensors, d)
    if out is not None:
        assert out.ndim == 2 and out.shape[0] <= 2 and np.isfinite(out).all()


@given(c=st.one_of(FLOATS, st.just(None), st.just("20")))
def test_speed_of_sound_random(c: Any) -> None:
    v = only_input_errors(hyperfix.speed_of_sound, c)
    assert v is None or (np.isfinite(v) and v > 0)


@given(
    ids=st.one_of(
        st.lists(st.one_of(st.text(max_size=3), st.integers(0, 3)), max_size=5), st.just("ab"), st.none()
    ),
    pos=float_arrays(),
    frame=index_arrays(3),
    position=float_arrays(),
    status=st.lists(st.sampled_from(["ok", "degenerate", "lost", ""]), max_size=4),
    cost=float_arrays(1),
)
def test_table_constructors_random(
    ids: Any, pos: Any, frame: Any, position: Any, status: Any, cost: Any
) -> None:
    only_input_errors(SensorTable, ids, pos)
    only_input_errors(TruthTable, frame, position)
    est = only_input_errors(EstimateTable, frame, position, status, cost)
    truth = only_input_errors(TruthTable, frame, position)
    if est is not None and truth is not None:
        only_input_errors(hyperfix.evaluate, est, truth, radius=0.1)


@given(
    kwargs=st.fixed_dictionaries(
        {},
        optional={
            "layout": st.sampled_from(["room12", "random", "ring"]),
            "dim": st.sampled_from([2, 3, 4, 2.0]),
            "n_sensors": st.integers(-1, 8),
            "frames": st.integers(-1, 6),
            "sigma": FLOATS,
            "noise": st.sampled_from(["pairs", "arrivals", "pink"]),
            "missing": FLOATS,
            "outliers": FLOATS,
            "hypotheses": st.integers(-1, 4),
            "frame_rate": FLOATS,
            "seed": st.integers(-1, 2**40),
        },
    )
)
def test_simulate_random_arguments(kwargs: dict[str, Any]) -> None:
    sc = only_input_errors(hyperfix.simulate, **kwargs)
    if sc is not None:
        res = hyperfix.locate(sc.sensors, sc.tdoa)
        assert len(res) == sc.tdoa.n_frames


CELLS = st.one_of(
    st.sampled_from(["", "0", "1", "-2.5", "nan", "inf", "a", "b", "ok", "1e400", " ", '"x,y"']),
    st.text(alphabet='ab01,.-e "', max_size=6),
)
HEADERS = st.sampled_from(
    [
        "id,x,y",
        "id,x,y,z",
        "frame,i,j,z",
        "frame,i,j,tau,score,time",
        "frame,x,y,status,cost",
        "frame,x,y,z,status,cost,n_inliers,sx,sy,sz",
        "frame,x,y",
        "x,y",
        "",
        "id,id,x",
    ]
)


@given(
    header=HEADERS,
    rows=st.lists(st.lists(CELLS, min_size=0, max_size=6), max_size=5),
    newline=st.sampled_from(["\n", "\r\n"]),
)
def test_readers_random_files(header: str, rows: list[list[str]], newline: str) -> None:
    text = newline.join([header] + [",".join(r) for r in rows]) + newline
    sensors = SensorTable(["a", "b", "0", "1"], np.eye(4, 3))
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "f.csv"
        p.write_text(text)
        for reader in (read_sensors, read_estimates, read_truth, lambda q: read_tdoa(q, sensors)):
            only_input_errors(reader, p)


@given(data=st.binary(max_size=64))
def test_readers_random_bytes(data: bytes) -> None:
    with tempfile.TemporaryDirectory() as d:
        for name in ("f.csv", "f.npz"):
            p = Path(d) / name
            p.write_bytes(data)
            for reader in (read_sensors, read_truth, read_estimates):
                only_input_errors(reader, p)


@pytest.mark.parametrize("dtype", ["<U2", "int64", "float64", "bool"])
def test_npz_columns_of_any_dtype(tmp_path: Path, dtype: str) -> None:
    p = tmp_path / "S.npz"
    np.savez(p, id=np.array(["a", "b"]), x=np.array([0, 1]).astype(dtype), y=np.array([1, 0]).astype(dtype))
    s = only_input_errors(read_sensors, p)
    if dtype in ("int64", "float64"):
        assert s is not None and s.positions.tolist() == [[0.0, 1.0], [1.0, 0.0]]
