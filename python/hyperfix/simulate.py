"""Seeded scenes for tests, the demo and ``hyperfix simulate``: sensors, a moving source, TDOAs.

A scene is a sensor layout, a smooth source path (a Lissajous curve inside the room, one point per
frame) and, per frame, the TDOAs of every sensor pair with Gaussian noise (independent per pair, or
per sensor arrival), some pairs missing, some replaced by outliers drawn uniformly on the feasible
range ``|z| <= ||r_i - r_j||``, and optionally several hypotheses per pair (the extra ones uniform
outliers), each with a ``score`` where the true hypothesis tends to score higher.

Randomness comes from ``numpy.random.default_rng(seed)`` only, drawn in a fixed order, so a seed
gives the same scene on every machine.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from hyperfix._core import SPEED_OF_SOUND_DEFAULT, InputError
from hyperfix.results import SensorTable, TdoaTable, TruthTable, as_choice, as_float, as_int

__all__ = [
    "LAYOUTS",
    "ROOM_SIZE",
    "Scene",
    "random_layout",
    "room12",
    "simulate",
    "source_path",
    "write_scene",
]

#: The room of paper 000: 4.0 x 4.6 x 1.5 m.
ROOM_SIZE: tuple[float, float, float] = (4.0, 4.6, 1.5)
#: Sensor layouts of :func:`simulate`.
LAYOUTS: tuple[str, ...] = ("room12", "random")
#: The path stays within this fraction of the room around its centre, per axis.
PATH_EXTENT = 0.6
#: Score distributions (Beta parameters) of true and of outlier hypotheses.
TRUE_SCORE_BETA = (5.0, 2.0)
OUTLIER_SCORE_BETA = (2.0, 5.0)


def room12() -> npt.NDArray[np.float64]:
    """The 12-microphone room of paper 000, shape (12, 3), metres.

    Microphones on the walls of the 4.0 x 4.6 x 1.5 m box at several heights; identical to
    ``hyperfix::synth::room12()`` in the Rust core.

    Examples
    --------
    >>> r = room12()
    >>> r.shape, r.min(axis=0).tolist(), r.max(axis=0).tolist()
    ((12, 3), [0.0, 0.0, 0.0], [4.0, 4.6, 1.5])
    """
    x, y, z = ROOM_SIZE
    return np.array(
        [
            [0.0, 0.0, 0.0],
            [x, 0.0, 0.2],
            [x, y, 0.0],
            [0.0, y, 0.3],
            [0.5 * x, 0.0, z],
            [x, 0.5 * y, z],
            [0.5 * x, y, z],
            [0.0, 0.5 * y, z],
            [0.0, 0.0, z],
            [x, y, z],
            [0.3 * x, 0.0, 0.6 * z],
            [x, 0.7 * y, 0.4 * z],
        ]
    )


def random_layout(n: int, dim: int, rng: np.random.Generator) -> npt.NDArray[np.float64]:
    """``n`` sensors uniform in the room box (its floor plan when ``dim == 2``), shape (n, dim), m."""
    out: npt.NDArray[np.float64] = rng.uniform(0.0, 1.0, (n, dim)) * np.asarray(ROOM_SIZE[:dim])
    return out


def source_path(n_frames: int, dim: int) -> npt.NDArray[np.float64]:
    """A smooth closed Lissajous path inside the room, shape (n_frames, dim), metres.

    Frame ``k`` is at phase ``u = 2 pi k / n_frames``:
    ``x = cx + ax sin(u + 0.3)``, ``y = cy + ay sin(2u)``, ``z = cz + az sin(3u + 1)``, centred in
    the room with amplitudes ``PATH_EXTENT / 2`` of its size.

    Examples
    --------
    >>> p = source_path(100, 3)
    >>> p.shape, bool((p > 0).all() and (p < [4.0, 4.6, 1.5]).all())
    ((100, 3), True)
    """
    u = 2.0 * np.pi * np.arange(n_frames) / max(n_frames, 1)
    size = np.asarray(ROOM_SIZE[:dim])
    centre, amp = 0.5 * size, 0.5 * PATH_EXTENT * size
    waves = [np.sin(u + 0.3), np.sin(2.0 * u), np.sin(3.0 * u + 1.0)][:dim]
    path: npt.NDArray[np.float64] = centre + amp * np.column_stack(waves)
    return path


@dataclass(frozen=True, eq=False)
class Scene:
    """A simulated scene.

    Attributes
    ----------
    sensors : SensorTable
        Ids ``m0, m1, ...`` and positions (m).
    tdoa : TdoaTable
        Measurements with frame labels ``0 .. F-1`` and frame times (s); a ``score`` column when
        ``hypotheses > 1``.
    truth : TruthTable
        The source position of every frame (m) that has at least one measurement (a frame whose
        pairs all went missing has no TDOA rows, so it is not a frame).
    seed : int
        The seed that made it.
    sigma : float
        Noise standard deviation (m).
    noise : str
        ``"pairs"`` or ``"arrivals"``.
    """

    sensors: SensorTable
    tdoa: TdoaTable
    truth: TruthTable
    seed: int
    sigma: float
    noise: str

    def __repr__(self) -> str:
        return (
            f"Scene({len(self.sensors)} sensors in {self.sensors.dimension}-D, "
            f"{len(self.truth)} frames, {len(self.tdoa)} measurements, sigma {self.sigma:g} m "
            f"({self.noise}), seed {self.seed})"
        )


def simulate(
    *,
    layout: str = "room12",
    dim: int = 3,
    n_sensors: int = 12,
    frames: int = 100,
    sigma: float = 0.01,
    noise: str = "pairs",
    missing: float = 0.0,
    outliers: float = 0.0,
    hypotheses: int = 1,
    frame_rate: float = 10.0,
    seed: int = 0,
) -> Scene:
    """Simulate sensors, a moving source and noisy TDOAs of every sensor pair.

    Parameters
    ----------
    layout : {"room12", "random"}, default "room12"
        The 12-microphone room (3-D only), or ``n_sensors`` sensors uniform in the room.
    dim : {2, 3}, default 3
        Spatial dimension.
    n_sensors : int, default 12
        Number of sensors of the random layout (ignored by room12).
    frames : int, default 100
        Number of frames ``F`` (labels 0 .. F-1).
    sigma : float, default 0.01
        Noise standard deviation in metres (``>= 0``).
    noise : {"pairs", "arrivals"}, default "pairs"
        Independent noise per pair, or per sensor arrival (then ``z_ij = e_i - e_j`` + truth).
    missing : float, default 0.0
        Fraction of pairs dropped per frame, in [0, 1].
    outliers : float, default 0.0
        Fraction of kept pairs whose value is replaced by a uniform draw on
        ``[-||r_i - r_j||, ||r_i - r_j||]``, in [0, 1].
    hypotheses : int, default 1
        Rows per pair ``K``; the ``K - 1`` extra ones are uniform outliers. With ``K > 1`` the
        table has scores (Beta(5, 2) for the true value, Beta(2, 5) for outliers) and each pair's
        rows are in random order.
    frame_rate : float, default 10.0
        Frames per second, for the ``time`` column (s).
    seed : int, default 0
        Seed of ``numpy.random.default_rng``.

    Returns
    -------
    Scene

    Raises
    ------
    InputError
        On an out-of-range argument (e.g. room12 in 2-D, a fraction outside [0, 1]).

    Examples
    --------
    >>> sc = simulate(frames=5, sigma=0.0, seed=1)
    >>> len(sc.sensors), sc.tdoa.n_frames, len(sc.tdoa)
    (12, 5, 330)
    """
    lay = as_choice("layout", layout, LAYOUTS)
    d = as_int("dim", dim, minimum=2, maximum=3)
    f = as_int("frames", frames, minimum=1, maximum=10**8)
    s = as_float("sigma", sigma)
    if s < 0:
        raise InputError(f"sigma = {s}: must be >= 0 metres")
    model = as_choice("noise model", noise, ("pairs", "arrivals"))
    miss = as_float("missing", missing)
    outl = as_float("outliers", outliers)
    for name, v in (("missing", miss), ("outliers", outl)):
        if not 0.0 <= v <= 1.0:
            raise InputError(f"{name} = {v}: must be a fraction in [0, 1]")
    k_hyp = as_int("hypotheses", hypotheses, minimum=1, maximum=100)
    rate = as_float("frame_rate", frame_rate, positive=True)
    if not np.isfinite((f - 1) / rate):
        raise InputError(f"frame_rate = {rate}: too small, the frame times overflow")
    sd = as_int("seed", seed, minimum=0)
    rng = np.random.default_rng(sd)

    if lay == "room12":
        if d != 3:
            raise InputError("layout 'room12' is 3-D; use dim=3, or layout='random' for 2-D")
        r = room12()
    else:
        n = as_int("n_sensors", n_sensors, minimum=d + 1, maximum=1000)
        r = random_layout(n, d, rng)
    n = r.shape[0]
    truth = source_path(f, d)
    ii, jj = np.triu_indices(n, 1)
    p = ii.shape[0]
    dist = np.linalg.norm(r[None, :, :] - truth[:, None, :], axis=2)  # (F, N)
    z = dist[:, ii] - dist[:, jj]  # (F, P)
    if model == "pairs":
        z = z + s * rng.standard_normal((f, p))
    else:
        e = s * rng.standard_normal((f, n))
        z = z + e[:, ii] - e[:, jj]
    baseline = np.linalg.norm(r[ii] - r[jj], axis=1)  # (P,)
    keep = rng.random((f, p)) >= miss
    is_outlier = rng.random((f, p)) < outl
    z = np.where(is_outlier, rng.uniform(-1.0, 1.0, (f, p)) * baseline, z)

    values = z[:, :, None]
    scores = None
    if k_hyp > 1:
        extra = rng.uniform(-1.0, 1.0, (f, p, k_hyp - 1)) * baseline[None, :, None]
        values = np.concatenate([values, extra], axis=2)
        good = rng.beta(*TRUE_SCORE_BETA, (f, p))
        bad = rng.beta(*OUTLIER_SCORE_BETA, (f, p, k_hyp))
        first = np.where(is_outlier, bad[:, :, 0], good)
        scores = np.concatenate([first[:, :, None], bad[:, :, 1:]], axis=2)
        order = np.argsort(rng.random((f, p, k_hyp)), axis=2)
        values = np.take_along_axis(values, order, axis=2)
        scores = np.take_along_axis(scores, order, axis=2)
    mask = np.broadcast_to(keep[:, :, None], values.shape)
    frame = np.broadcast_to(np.arange(f)[:, None, None], values.shape)[mask]
    ti = np.broadcast_to(ii[None, :, None], values.shape)[mask]
    tj = np.broadcast_to(jj[None, :, None], values.shape)[mask]
    table = TdoaTable(
        frame.astype(np.int64),
        ti.astype(np.int64),
        tj.astype(np.int64),
        values[mask],
        score=None if scores is None else scores[mask],
        time=frame / rate,
    )
    sensors = SensorTable(tuple(f"m{k}" for k in range(n)), r)
    # A frame whose pairs all went missing has no rows, so it is not a frame of the TDOA file.
    present = np.isin(np.arange(f), table.labels)
    return Scene(sensors, table, TruthTable(np.arange(f)[present], truth[present]), sd, s, model)


def write_scene(
    scene: Scene,
    sensors_out: str | os.PathLike[str],
    tdoa_out: str | os.PathLike[str],
    truth_out: str | os.PathLike[str],
    *,
    units: str = "z",
    speed_of_sound: float = SPEED_OF_SOUND_DEFAULT,
) -> list[Path]:
    """Write a scene's sensors, TDOAs and truth (atomically, CSV or ``.npz`` by suffix).

    Parameters
    ----------
    scene : Scene
    sensors_out, tdoa_out, truth_out : path
        Targets.
    units : {"z", "tau"}, default "z"
        TDOAs in metres, or in seconds with ``speed_of_sound`` (m/s).

    Returns
    -------
    list of Path
        The three paths written.
    """
    from hyperfix.io import write_sensors, write_tdoa, write_truth

    write_sensors(sensors_out, scene.sensors)
    write_tdoa(tdoa_out, scene.tdoa, scene.sensors, units=units, speed_of_sound=speed_of_sound)
    write_truth(truth_out, scene.truth)
    return [Path(sensors_out), Path(tdoa_out), Path(truth_out)]
