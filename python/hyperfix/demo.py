"""``hyperfix demo``: the 12-microphone room, a moving source, every classical method, a table and a plot."""

from __future__ import annotations

import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

import numpy as np

from hyperfix import _core
from hyperfix.io import write_estimates
from hyperfix.locate import CLASSICAL_METHODS, locate
from hyperfix.results import LocateResult, SensorTable, TruthTable, as_float, evaluate
from hyperfix.simulate import ROOM_SIZE, simulate, write_scene

__all__ = ["DemoRow", "crb_rmse", "run_demo"]

#: Radius of the "within" column (m).
DEMO_RADIUS = 0.15


@dataclass(frozen=True)
class DemoRow:
    """One method's line of the demo table (errors in metres)."""

    method: str
    n_ok: int
    median: float
    p95: float
    within: float
    rmse_over_crb: float
    frames_per_s: float


def crb_rmse(sensors: SensorTable, truth: TruthTable, sigma: float, noise: str) -> np.ndarray:
    """``sqrt(trace CRB)`` (m) at every true position, shape (F,), for all pairs of the sensors."""
    pos = sensors.positions
    return np.array([_core.crb(pos, p, sigma, noise=noise)["rmse"] for p in truth.position])


def _row(method: str, res: LocateResult, truth: TruthTable, bound: np.ndarray, seconds: float) -> DemoRow:
    ev = evaluate(res, truth, radius=DEMO_RADIUS)
    ok = res.ok
    ratio = (
        float(np.sqrt(np.nanmean(ev.errors[ok] ** 2) / np.mean(bound[ok] ** 2))) if ok.any() else float("nan")
    )
    return DemoRow(
        method,
        int(ok.sum()),
        ev.median,
        ev.p95,
        ev.within,
        ratio,
        len(res) / seconds if seconds > 0 else float("inf"),
    )


def format_table(rows: list[DemoRow]) -> str:
    """The demo table as text (errors in cm)."""
    head = f"{'method':<10} {'ok':>5} {'median cm':>10} {'p95 cm':>8} {'% <15 cm':>9} {'RMSE/CRB':>9} {'frames/s':>10}"
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(
            f"{r.method:<10} {r.n_ok:>5d} {100 * r.median:>10.2f} {100 * r.p95:>8.2f} "
            f"{r.within:>9.1f} {r.rmse_over_crb:>9.2f} {r.frames_per_s:>10.3g}"
        )
    return "\n".join(lines)


def run_demo(
    out_dir: str | os.PathLike[str] = "out/demo",
    *,
    frames: int = 300,
    sigma: float = 0.01,
    noise: str = "pairs",
    seed: int = 0,
    threads: int | None = None,
    plot: bool = True,
    stream: TextIO | None = None,
) -> list[DemoRow]:
    """Simulate the room, locate every frame with every method, print a table, write a plot.

    Parameters
    ----------
    out_dir : path, default "out/demo"
        Created if needed; receives S.csv, M.csv, T.csv, E_<method>.csv and paths.png.
    frames : int, default 300
        Number of frames of the moving source.
    sigma : float, default 0.01
        TDOA noise standard deviation (m), all 66 pairs per frame.
    noise : {"pairs", "arrivals"}
        Noise model of the simulation, the estimators and the CRB.
    seed : int
        Simulation seed.
    threads : int, optional
        Worker threads of the core.
    plot : bool, default True
        Write ``paths.png``.
    stream : text stream, optional
        Where the table goes (default stdout).

    Returns
    -------
    list of DemoRow
        One row per classical method, in :data:`hyperfix.CLASSICAL_METHODS` order.
    """
    out = stream if stream is not None else sys.stdout
    d = Path(out_dir)
    sigma = as_float("sigma", sigma, positive=True)
    scene = simulate(layout="room12", frames=frames, sigma=sigma, noise=noise, seed=seed)
    d.mkdir(parents=True, exist_ok=True)
    write_scene(scene, d / "S.csv", d / "M.csv", d / "T.csv")
    bound = crb_rmse(scene.sensors, scene.truth, sigma, noise)
    x, y, z = ROOM_SIZE
    n = len(scene.sensors)
    print(
        f"hyperfix demo: {n} microphones in a {x} x {y} x {z} m room, {len(scene.truth)} frames of a "
        f"moving source, {n * (n - 1) // 2} pairs per frame, sigma {100 * sigma:g} cm ({noise} noise), "
        f"seed {seed}",
        file=out,
    )
    rows: list[DemoRow] = []
    paths: dict[str, np.ndarray] = {}
    for method in CLASSICAL_METHODS:
        t0 = time.perf_counter()
        res = locate(scene.sensors, scene.tdoa, method=method, noise=noise, threads=threads)
        dt = time.perf_counter() - t0
        rows.append(_row(method, res, scene.truth, bound, dt))
        paths[method] = res.position
        write_estimates(d / f"E_{method}.csv", res)
    print(format_table(rows), file=out)
    print(f"median CRB sqrt(trace) {100 * float(np.median(bound)):.2f} cm", file=out)
    written = "S.csv, M.csv, T.csv, E_<method>.csv"
    if plot:
        from hyperfix.plot import plot_paths

        plot_paths(
            d / "paths.png",
            scene.truth.position,
            paths,
            sensors=scene.sensors.positions,
            title=f"hyperfix demo: {len(scene.truth)} frames, sigma {100 * sigma:g} cm",
        )
        written += ", paths.png"
    print(f"wrote {written} in {d}", file=out)
    return rows
