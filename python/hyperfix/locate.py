"""Source localisation from TDOAs: the public wrappers of ``hyperfix._core``'s estimators.

Every function coerces its arrays (``float64`` / ``int64``, C-contiguous), validates enum-like
options against closed sets, and makes exactly one call into the Rust core, which runs the frames
in parallel with the GIL released. Malformed input raises :class:`hyperfix.InputError`; a valid
frame that cannot be solved gets a status instead (see :data:`STATUS_NAMES`).

Sign convention: a measurement ``(i, j, z)`` means ``z = ||r_i - s|| - ||r_j - s||`` (m), i.e.
``z = c (t_i - t_j)``; ``(i, j, z)`` and ``(j, i, -z)`` are the same measurement.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from hyperfix import _core
from hyperfix._core import InputError
from hyperfix.results import (
    AveragedTdoa,
    Estimate,
    LocateResult,
    SensorTable,
    TdoaTable,
    as_choice,
    as_float,
    as_float_array,
    as_index_array,
    as_int,
)

__all__ = [
    "FORMULATIONS",
    "LOSSES",
    "LOSSES_WITH_SCALE",
    "METHODS",
    "NOISE_MODELS",
    "STATUS_NAMES",
    "average_tdoa",
    "locate",
    "locate_frame",
    "minimal_reference",
    "speed_of_sound",
]

#: Localisation methods, in the order of the docs.
METHODS: tuple[str, ...] = tuple(_core.METHODS)
#: Losses of the ML method (``truncated-l2`` / ``truncated-l1`` are accepted aliases of tl2 / tl1).
LOSSES: tuple[str, ...] = tuple(_core.LOSSES)
#: Losses that need ``loss_scale`` (metres).
LOSSES_WITH_SCALE: tuple[str, ...] = tuple(x for x in LOSSES if x not in ("l2", "l1"))
LOSS_ALIASES: dict[str, str] = {"truncated-l2": "tl2", "truncated-l1": "tl1"}
#: Noise models: independent error per pair, or per sensor arrival (pairs then correlated).
NOISE_MODELS: tuple[str, ...] = ("pairs", "arrivals")
#: ML objectives: the pair residuals, or the reference vector with its noise covariance.
FORMULATIONS: tuple[str, ...] = ("pairs", "reference")
#: Frame statuses, indexed by the core's ``uint8`` code.
STATUS_NAMES: tuple[str, ...] = tuple(_core.STATUS_NAMES)
#: Most worker threads a call may ask for.
MAX_THREADS = 1024


def _sensor_positions(sensors: SensorTable | npt.ArrayLike) -> np.ndarray:
    if isinstance(sensors, SensorTable):
        return sensors.positions
    pos = as_float_array("sensors", sensors, 2)
    if pos.shape[0] == 0 or pos.shape[1] not in (2, 3):
        raise InputError(f"sensors: expected shape (N, 2) or (N, 3) with N >= 1, got {pos.shape}")
    return pos


def _reference_index(sensors: SensorTable | npt.ArrayLike, reference: int | str | None, n: int) -> int | None:
    if reference is None:
        return None
    if isinstance(reference, str):
        if not isinstance(sensors, SensorTable):
            raise InputError(f"reference {reference!r}: a sensor id needs a SensorTable; pass an index")
        return sensors.index(reference)
    r = as_int("reference", reference, minimum=0)
    if r >= n:
        raise InputError(f"reference = {r}: not a sensor index (there are {n} sensors)")
    return r


def _options(
    method: Any,
    loss: Any,
    loss_scale: Any,
    noise: Any,
    sigma: Any,
    formulation: Any,
    max_iterations: Any,
    threads: Any,
) -> dict[str, Any]:
    method = as_choice("method", method, METHODS)
    loss = as_choice("loss", loss, LOSSES, LOSS_ALIASES)
    scale = None if loss_scale is None else as_float("loss_scale", loss_scale, positive=True)
    if loss in LOSSES_WITH_SCALE and scale is None:
        raise InputError(f"loss {loss!r} needs loss_scale (metres)")
    return {
        "method": method,
        "loss": loss,
        "loss_scale": scale,
        "noise": as_choice("noise model", noise, NOISE_MODELS),
        "sigma": None if sigma is None else as_float("sigma", sigma, positive=True),
        "formulation": as_choice("formulation", formulation, FORMULATIONS),
        "max_iterations": as_int("max_iterations", max_iterations, minimum=1, maximum=2**31),
        "threads": None if threads is None else as_int("threads", threads, minimum=1, maximum=MAX_THREADS),
    }


def locate(
    sensors: SensorTable | npt.ArrayLike,
    frames: TdoaTable,
    *,
    method: str = "ml",
    loss: str = "l2",
    loss_scale: float | None = None,
    reference: int | str | None = None,
    noise: str = "pairs",
    sigma: float | None = None,
    formulation: str = "pairs",
    starts: npt.ArrayLike | None = None,
    max_iterations: int = 100,
    threads: int | None = None,
) -> LocateResult:
    """Locate the source of every frame of a TDOA table.

    All frames go to the Rust core in one call and run in parallel (rayon), with the GIL released.

    Parameters
    ----------
    sensors : SensorTable or array_like, shape (N, D), float64
        Sensor positions in metres, ``D`` = 2 or 3.
    frames : TdoaTable
        Measurements; ``frames.i`` / ``frames.j`` index rows of ``sensors``. Several rows of a frame
        with the same pair are hypotheses: the one with the highest score (else the first) is used.
    method : {"spherical", "srls", "chan-ho", "plane", "minimal", "ml"}, default "ml"
        Unconstrained spherical LS, Beck-Stoica SR-LS, Chan-Ho two-stage WLS, Schmidt's plane
        intersection, the reference minimal solver (D + 1 sensors, best candidate), or maximum
        likelihood by Levenberg-Marquardt started from a closed form.
    loss : {"l2", "l1", "huber", "cauchy", "tl2", "tl1"}, default "l2"
        Loss of the ML method (``truncated-l2`` / ``truncated-l1`` are aliases). The closed forms
        ignore it and report the L2 cost.
    loss_scale : float, optional
        Scale of the loss in metres; required by huber, cauchy, tl2 and tl1 (for l1 it is the
        residual floor of the IRLS weights; l2 ignores it).
    reference : int or str, optional
        Reference sensor (row index, or id when ``sensors`` is a :class:`SensorTable`) for the
        reference-vector methods; by default the core picks one.
    noise : {"pairs", "arrivals"}, default "pairs"
        Noise model for weights and covariances: independent per pair, or per sensor arrival.
    sigma : float, optional
        Noise standard deviation (m) for the covariance; estimated from the residuals if omitted.
    formulation : {"pairs", "reference"}, default "pairs"
        ML objective: pair residuals, or the reference vector with its noise covariance.
    starts : array_like, shape (F, D), optional
        ML start position per frame (m), replacing the closed-form initialisation.
    max_iterations : int, default 100
        LM iteration limit.
    threads : int, optional
        Worker threads (default: rayon's global pool, one per core).

    Returns
    -------
    LocateResult
        One entry per frame of ``frames`` (labels in ``result.frames``).

    Raises
    ------
    InputError
        Malformed input: a bad shape, a non-finite value, a sensor index out of range, an unknown
        option value; the message names the argument and the measurement index.

    Examples
    --------
    >>> import numpy as np, hyperfix
    >>> r = np.array([[0, 0, 0], [4, 0, 0.2], [4, 4.6, 0], [0, 4.6, 0.3], [2, 0, 1.5], [0, 2.3, 1.5]])
    >>> s = np.array([1.0, 2.0, 0.7])
    >>> i, j = np.triu_indices(len(r), 1)
    >>> z = np.linalg.norm(r[i] - s, axis=1) - np.linalg.norm(r[j] - s, axis=1)
    >>> res = hyperfix.locate(r, hyperfix.TdoaTable.single(i, j, z), method="srls")
    >>> res.status.tolist(), np.allclose(res.position[0], s)
    (['ok'], True)
    """
    if not isinstance(frames, TdoaTable):
        raise InputError(f"frames: expected a TdoaTable, got {type(frames).__name__}")
    opts = _options(method, loss, loss_scale, noise, sigma, formulation, max_iterations, threads)
    pos = _sensor_positions(sensors)
    n, d = pos.shape
    ref = _reference_index(sensors, reference, n)
    if len(frames) and int(max(frames.i.max(), frames.j.max())) >= n:
        bad = np.flatnonzero((frames.i >= n) | (frames.j >= n))
        k = int(bad[0])
        raise InputError(
            f"measurement {k} (frame {frames.frame[k]}): sensor index out of range "
            f"(i = {frames.i[k]}, j = {frames.j[k]}, {n} sensors)"
        )
    st = None
    if starts is not None:
        st = as_float_array("starts", starts, 2)
        if st.shape != (frames.n_frames, d):
            raise InputError(f"starts: expected shape ({frames.n_frames}, {d}), got {st.shape}")
    out = _core.locate_batch(
        pos,
        frames.offsets,
        frames.i,
        frames.j,
        frames.z,
        scores=frames.score,
        method=opts["method"],
        loss=opts["loss"],
        loss_scale=opts["loss_scale"],
        reference=ref,
        noise=opts["noise"],
        sigma=opts["sigma"],
        formulation=opts["formulation"],
        starts=st,
        max_iterations=opts["max_iterations"],
        threads=opts["threads"],
    )
    if out["position"].shape != (frames.n_frames, d):  # pragma: no cover - a core bug
        raise RuntimeError(f"core returned positions of shape {out['position'].shape}")
    return LocateResult.from_core(frames.labels, frames.offsets, out, opts["method"], opts["loss"])


def locate_frame(
    sensors: SensorTable | npt.ArrayLike,
    i: npt.ArrayLike,
    j: npt.ArrayLike,
    z: npt.ArrayLike,
    *,
    scores: npt.ArrayLike | None = None,
    start: npt.ArrayLike | None = None,
    method: str = "ml",
    loss: str = "l2",
    loss_scale: float | None = None,
    reference: int | str | None = None,
    noise: str = "pairs",
    sigma: float | None = None,
    formulation: str = "pairs",
    max_iterations: int = 100,
) -> Estimate:
    """Locate the source of a single frame of measurements.

    Parameters
    ----------
    sensors : SensorTable or array_like, shape (N, D), float64
        Sensor positions in metres.
    i, j : array_like of int, shape (P,)
        Sensor row indices of each measurement.
    z : array_like of float, shape (P,)
        Range differences ``||r_i - s|| - ||r_j - s||`` in metres.
    scores : array_like of float, shape (P,), optional
        Hypothesis scores (see :class:`TdoaTable`).
    start : array_like, shape (D,), optional
        ML start position (m).
    method, loss, loss_scale, reference, noise, sigma, formulation, max_iterations
        As in :func:`locate`.

    Returns
    -------
    Estimate
        The frame's estimate (``frame`` = 0); ``residuals`` follow the input order.

    Raises
    ------
    InputError
        As :func:`locate`.

    Examples
    --------
    >>> import numpy as np, hyperfix
    >>> r = np.array([[0.0, 0.0], [3.0, 0.0], [0.0, 3.0], [3.0, 3.0]])
    >>> s = np.array([1.0, 2.0])
    >>> d = np.linalg.norm(r - s, axis=1)
    >>> est = hyperfix.locate_frame(r, [1, 2, 3], [0, 0, 0], d[1:] - d[0])
    >>> est.status, np.round(est.position, 9).tolist()
    ('ok', [1.0, 2.0])
    """
    table = TdoaTable.single(i, j, z, score=scores)
    st = None
    if start is not None:
        st = as_float_array("start", start, 1)[None, :]
    res = locate(
        sensors,
        table,
        method=method,
        loss=loss,
        loss_scale=loss_scale,
        reference=reference,
        noise=noise,
        sigma=sigma,
        formulation=formulation,
        starts=st,
        max_iterations=max_iterations,
    )
    if len(res) == 0:
        raise InputError("locate_frame: no measurements")
    return res[0]


def average_tdoa(
    n_sensors: int,
    i: npt.ArrayLike,
    j: npt.ArrayLike,
    z: npt.ArrayLike,
    *,
    weights: npt.ArrayLike | None = None,
) -> AveragedTdoa:
    """TDOA averaging: the consistent TDOA vector closest to an arbitrary set of pairs.

    Solves the weighted least-squares projection of the pair measurements onto consistent TDOAs
    ``z_ij = v_i - v_j`` over the largest connected component of the pair graph (gauge
    ``sum(v) = 0``).

    Parameters
    ----------
    n_sensors : int
        Number of sensors; every index must be below it.
    i, j : array_like of int, shape (P,)
        Sensor indices of each pair.
    z : array_like of float, shape (P,)
        Range differences (m).
    weights : array_like of float, shape (P,), optional
        Positive pair weights (default 1).

    Returns
    -------
    AveragedTdoa
        The component's sensors and ``v`` (m); empty when there are no pairs.

    Raises
    ------
    InputError
        On bad shapes, ``i == j``, an index ``>= n_sensors``, non-finite values or weights ``<= 0``.

    Examples
    --------
    >>> a = average_tdoa(3, [0, 1, 0], [1, 2, 2], [1.0, 1.0, 2.0])
    >>> a.sensors.tolist(), round(a.z(0, 2), 12)
    ([0, 1, 2], 2.0)
    """
    n = as_int("n_sensors", n_sensors, minimum=1)
    ii = as_index_array("i", i)
    jj = as_index_array("j", j)
    zz = as_float_array("z", z, 1)
    if not ii.shape == jj.shape == zz.shape:
        raise InputError(f"i, j, z: lengths differ ({ii.shape[0]}, {jj.shape[0]}, {zz.shape[0]})")
    w = None
    if weights is not None:
        w = as_float_array("weights", weights, 1)
        if w.shape != zz.shape:
            raise InputError(f"weights: expected {zz.shape[0]} values, got {w.shape[0]}")
    if ii.size:
        bad = np.flatnonzero((ii >= n) | (jj >= n))
        if bad.size:
            k = int(bad[0])
            raise InputError(
                f"measurement {k}: sensor index out of range (i = {ii[k]}, j = {jj[k]}, {n} sensors)"
            )
        # Only the sensors that appear matter; do not let the core size its graph by n.
        n = int(max(ii.max(), jj.max())) + 1
    out = _core.average_tdoa(n, ii, jj, zz, weights=w)
    return AveragedTdoa(sensors=out["sensors"], v=out["v"])


def minimal_reference(sensors: npt.ArrayLike, d: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Every solution of the reference minimal case: ``D + 1`` sensors, ``D`` range differences.

    Parameters
    ----------
    sensors : array_like, shape (D + 1, D), float64
        Sensor positions (m), the reference sensor first.
    d : array_like, shape (D,), float64
        ``d[k] = ||r_{k+1} - s|| - ||r_0 - s||`` (m).

    Returns
    -------
    ndarray, shape (k, D), float64
        The ``k`` (0, 1 or 2) real, sign-consistent candidate positions (m).

    Raises
    ------
    InputError
        On bad shapes or non-finite values.

    Examples
    --------
    >>> import numpy as np
    >>> r = np.array([[0.0, 0.0], [4.0, 0.0], [0.0, 3.0]])
    >>> s = np.array([1.0, 1.0])
    >>> dist = np.linalg.norm(r - s, axis=1)
    >>> cands = minimal_reference(r, dist[1:] - dist[0])
    >>> bool(np.isclose(cands, s).all(axis=1).any())
    True
    """
    pos = as_float_array("sensors", sensors, 2)
    dd = as_float_array("d", d, 1)
    if pos.shape[1] not in (2, 3) or pos.shape[0] != pos.shape[1] + 1 or dd.shape[0] != pos.shape[1]:
        raise InputError(
            f"minimal_reference: expected sensors (D + 1, D) and d (D,) with D = 2 or 3, "
            f"got {pos.shape} and {dd.shape}"
        )
    return _core.minimal_reference(pos, dd)


def speed_of_sound(celsius: float) -> float:
    """Speed of sound in dry air, ``331.3 * sqrt(1 + T / 273.15)`` m/s.

    Parameters
    ----------
    celsius : float
        Air temperature in °C (above -273.15).

    Returns
    -------
    float
        Speed of sound in m/s.

    Raises
    ------
    InputError
        For a non-finite temperature or one at or below absolute zero.

    Examples
    --------
    >>> round(speed_of_sound(20.0), 1)
    343.2
    """
    return float(_core.speed_of_sound(as_float("temperature", celsius)))
