"""GCC-PHAT pools: hyperfix's core against a numpy/scipy GCC-PHAT baseline in the same run.

Paper 000's parameters: 12 channels at 96 kHz, a 2048-sample window every 1000 samples, lags
within ±800 samples, the 4 strongest local maxima per pair (66 pairs), parabolic interpolation.

* ``core``: ``hyperfix._core.GccStream`` fed 2 s blocks from memory, 1 and 2 threads;
* ``file``: :func:`hyperfix.audio.tdoa_pool` on a WAV file (reading with soundfile included);
* ``baseline``: what a numpy/scipy user would write, vectorised per frame: ``scipy.fft.rfft`` of
  the 12 channels (one FFT per channel), PHAT cross-spectra of all 66 pairs, one batched
  ``irfft``, local maxima, top 4, parabolic interpolation;
* ``--hour``: a one-hour 12-channel 96 kHz 16-bit WAV (RF64, 8.3 GB) written to a temporary directory, pooled
  in a subprocess by ``tdoa_pool`` with a counting sink; reports its wall time and peak RSS.

Run: ``.venv/bin/python benches/bench_gcc.py [--seconds 20] [--baseline-seconds 5] [--hour]``.
Prints a markdown table for docs/benchmarks.md.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from hyperfix import _core

FS = 96_000
CHANNELS = 12
WINDOW, HOP, LAG, PEAKS, SEP = 2048, 1000, 800, 4, 3


def recording(seconds: float, seed: int = 0) -> np.ndarray:
    """Independent noise plus a common delayed source: (samples, 12) float32."""
    rng = np.random.default_rng(seed)
    n = int(seconds * FS)
    s = rng.standard_normal(n + 2000).astype(np.float32)
    delays = rng.integers(0, 1500, CHANNELS)
    x = np.stack([s[d : d + n] for d in delays], axis=1)
    x += 0.3 * rng.standard_normal((n, CHANNELS)).astype(np.float32)
    return np.ascontiguousarray(0.05 * x, dtype=np.float32)


def pairs() -> tuple[np.ndarray, np.ndarray]:
    i, j = np.triu_indices(CHANNELS, 1)
    return i.astype(np.int64), j.astype(np.int64)


def run_core(x: np.ndarray, threads: int, block: int = 2 * FS) -> tuple[float, int]:
    i, j = pairs()
    st = _core.GccStream(CHANNELS, float(FS), i, j, np.array([LAG]), threads=threads)
    t0 = time.perf_counter()
    n = 0
    for a in range(0, x.shape[0], block):
        n += st.push(x[a : a + block])["lag"].size
    return time.perf_counter() - t0, n


def baseline(x: np.ndarray, workers: int) -> tuple[float, int]:
    """numpy/scipy GCC-PHAT, vectorised over the channels and pairs of each frame."""
    import scipy.fft as sfft

    i, j = pairs()
    nfft = 3072  # >= W + L + 2, as in the core (the seed code's 2W - 1 = 4095 would be slower)
    win = np.hanning(WINDOW + 1)[:-1]
    n_frames = (x.shape[0] - WINDOW) // HOP + 1
    lags = np.arange(-LAG, LAG + 1)
    count = 0
    t0 = time.perf_counter()
    for k in range(n_frames):
        fr = x[k * HOP : k * HOP + WINDOW].astype(np.float64)
        fr = (fr - fr.mean(axis=0)) * win[:, None]
        spec = sfft.rfft(fr, n=nfft, axis=0, workers=workers)  # one FFT per channel
        spec /= np.abs(spec) + 1e-12 * np.abs(spec).max(axis=0)
        cross = spec[:, i] * np.conj(spec[:, j])
        r = sfft.irfft(cross, n=nfft, axis=0, workers=workers)
        r = np.concatenate([r[-LAG - 1 :], r[: LAG + 2]], axis=0)  # lags -(L+1)..L+1
        mid = r[1:-1]
        is_max = (mid > r[:-2]) & (mid >= r[2:])
        vals = np.where(is_max, mid, -np.inf)
        # greedy top-4 with a minimum separation of 3 samples
        for p in range(vals.shape[1]):
            v = vals[:, p]
            cand = np.argsort(v)[::-1][: PEAKS * 3]
            taken: list[int] = []
            for c in cand:
                if not np.isfinite(v[c]) or any(abs(c - t) < SEP for t in taken):
                    continue
                taken.append(int(c))
                ym, y0, yp = r[c, p], r[c + 1, p], r[c + 2, p]
                den = ym - 2 * y0 + yp
                _delta = 0.5 * (ym - yp) / den if den < 0 else 0.0
                _lag = lags[c] + _delta
                count += 1
                if len(taken) == PEAKS:
                    break
    return time.perf_counter() - t0, count


def run_file(x: np.ndarray, d: Path, threads: int | None, csv: bool = False) -> float:
    """From a WAV file: the pool to a counting sink, or (``csv``) to a CSV file as `hyperfix tdoa`."""
    import hyperfix
    import soundfile as sf
    from hyperfix.audio import GccSettings, tdoa_pool, write_pool_stream

    path = d / "bench.wav"
    sf.write(str(path), x, FS, subtype="FLOAT")
    mics = hyperfix.SensorTable.from_positions(np.random.default_rng(1).uniform(0, 4, (CHANNELS, 3)))
    n = [0]
    t0 = time.perf_counter()
    if csv:
        out = d / "pool.csv"
        write_pool_stream(
            out, path, mics, settings=GccSettings(max_lag=LAG), threads=threads, progress=False, warn=False
        )
        out.unlink()
    else:
        tdoa_pool(
            path,
            mics,
            settings=GccSettings(max_lag=LAG),
            threads=threads,
            sink=lambda t: n.__setitem__(0, n[0] + len(t)),
            progress=False,
            warn=False,
        )
    dt = time.perf_counter() - t0
    path.unlink()
    return dt


HOUR_CHILD = """
import resource, sys, time, numpy as np, hyperfix
from hyperfix.audio import GccSettings, tdoa_pool
mics = hyperfix.SensorTable.from_positions(np.random.default_rng(1).uniform(0, 4, (12, 3)))
n = [0]
t0 = time.perf_counter()
_, rep = tdoa_pool(sys.argv[1], mics, settings=GccSettings(max_lag=800),
                   sink=lambda t: n.__setitem__(0, n[0] + len(t)), progress=False, warn=False)
dt = time.perf_counter() - t0
print(rep.n_frames, n[0], dt, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
"""


def hour(d: Path) -> tuple[float, float, int, int]:
    """Write a one-hour 16-bit WAV in 10 s blocks, pool it in a subprocess: (duration, wall
    seconds, peak RSS in kB, candidates)."""
    import soundfile as sf

    path = d / "hour.wav"
    block = recording(10.0, seed=5)
    q = np.clip(block, -1, 1)
    # RF64: a plain WAV header cannot describe more than 4 GiB
    with sf.SoundFile(str(path), "w", FS, CHANNELS, subtype="PCM_16", format="RF64") as f:
        for _ in range(360):
            f.write(q)
    out = subprocess.run(
        [sys.executable, "-c", HOUR_CHILD, str(path)], capture_output=True, text=True, check=True
    ).stdout.split()
    path.unlink()
    frames, cands, dt, rss = int(out[0]), int(out[1]), float(out[2]), int(out[3])
    assert frames == (3600 * FS - WINDOW) // HOP + 1, frames
    return 3600.0, dt, rss, cands


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=20.0, help="audio for the core and the file runs")
    ap.add_argument("--baseline-seconds", type=float, default=4.0, help="audio for the numpy/scipy baseline")
    ap.add_argument(
        "--hour", action="store_true", help="also the one-hour file (writes 8.3 GB to a temp dir)"
    )
    args = ap.parse_args()
    x = recording(args.seconds)
    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores; python {platform.python_version()}"
    )
    print(
        f"GCC-PHAT, 12 channels at 96 kHz, window {WINDOW}, hop {HOP}, lags ±{LAG}, {PEAKS} peaks, 66 pairs\n"
    )
    rows = []
    for th in (1, 2):
        run_core(x[: FS * 2], th)  # warm-up
        dt, _ = run_core(x, th)
        rows.append(
            (f"hyperfix core, {th} thread{'s' if th > 1 else ''}", args.seconds / dt, dt, args.seconds)
        )
    with tempfile.TemporaryDirectory() as tmp:
        dt = run_file(x, Path(tmp), 2)
        rows.append(("hyperfix tdoa_pool from a WAV file, 2 threads", args.seconds / dt, dt, args.seconds))
        dt = run_file(x, Path(tmp), 2, csv=True)
        rows.append(("WAV file to a pool CSV file (`hyperfix tdoa`), 2 threads", args.seconds / dt, dt, args.seconds))
        xb = x[: int(args.baseline_seconds * FS)]
        for w in (1, 2):
            dt, _ = baseline(xb, w)
            rows.append(
                (
                    f"numpy/scipy baseline, scipy.fft workers={w}",
                    args.baseline_seconds / dt,
                    dt,
                    args.baseline_seconds,
                )
            )
        core2 = rows[1][1]
        print("| run | audio (s) | wall (s) | x real time |")
        print("|---|---:|---:|---:|")
        for name, rt, dt, sec in rows:
            print(f"| {name} | {sec:g} | {dt:.2f} | {rt:.1f} |")
        best_base = max(r[1] for r in rows if r[0].startswith("numpy"))
        print(f"\nratio hyperfix core (2 threads) / best numpy-scipy baseline: {core2 / best_base:.1f}x")
        print(f"scaling 1 -> 2 threads: {rows[1][1] / rows[0][1]:.2f}x")
        if args.hour:
            dur, dt, rss, cands = hour(Path(tmp))
            print(
                f"\none-hour 12-channel 96 kHz 16-bit WAV (8.3 GB): {dt:.0f} s ({dur / dt:.1f}x real time), "
                f"{cands} candidates, peak RSS {rss / 1024:.0f} MB"
            )


if __name__ == "__main__":
    main()
