"""The ``hyperfix`` command line: locate, crb, eval, simulate, demo, bench.

Every subcommand reads its inputs completely before writing anything, and writes atomically, so a
failed command leaves no output file behind. Malformed input (:class:`hyperfix.InputError`) and
unreadable files (``OSError``) print ``hyperfix: error: <message>`` to stderr and exit with 2, like
argparse usage errors.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from hyperfix._core import SPEED_OF_SOUND_DEFAULT, InputError
from hyperfix.locate import FORMULATIONS, LOSS_ALIASES, LOSSES, METHODS, NOISE_MODELS, speed_of_sound

__all__ = ["main"]

#: Exit code of bad input and usage errors.
EXIT_INPUT = 2


def _speed_of_sound(args: argparse.Namespace) -> float:
    if getattr(args, "temperature", None) is not None:
        return speed_of_sound(args.temperature)
    c = args.speed_of_sound
    if not (math.isfinite(c) and c > 0):
        raise InputError(f"--speed-of-sound {c}: must be finite and > 0 m/s")
    return float(c)


def _parse_point(text: str, option: str) -> np.ndarray:
    parts = [p.strip() for p in text.split(",")]
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise InputError(f"{option} {text!r}: expected comma-separated numbers X,Y[,Z]") from None
    if len(values) not in (2, 3) or not all(math.isfinite(v) for v in values):
        raise InputError(f"{option} {text!r}: expected 2 or 3 finite coordinates X,Y[,Z] (m)")
    return np.array(values)


def _fmt(v: float, unit: str = " m") -> str:
    return "n/a" if not math.isfinite(v) else f"{v:.6g}{unit}"


# ----------------------------------------------------------------------------------------------
# Subcommands.
# ----------------------------------------------------------------------------------------------


def cmd_locate(args: argparse.Namespace) -> int:
    """``hyperfix locate``: estimates of every frame of a TDOA file."""
    from hyperfix.io import read_sensors, read_tdoa, write_estimates
    from hyperfix.locate import locate

    c = _speed_of_sound(args)
    sensors = read_sensors(args.sensors)
    tdoa = read_tdoa(args.tdoa, sensors, speed_of_sound=c, sign=args.sign)
    t0 = time.perf_counter()
    res = locate(
        sensors,
        tdoa,
        method=args.method,
        loss=args.loss,
        loss_scale=args.loss_scale,
        reference=args.reference,
        noise=args.noise,
        sigma=args.sigma,
        formulation=args.formulation,
        max_iterations=args.max_iterations,
        threads=args.threads,
    )
    dt = time.perf_counter() - t0
    write_estimates(args.out, res)
    n_ok = int(res.ok.sum())
    print(
        f"located {len(res)} frames with {args.method}: {n_ok} ok, {len(res) - n_ok} failed "
        f"({dt:.3f} s) -> {args.out}"
    )
    return 0


def cmd_crb(args: argparse.Namespace) -> int:
    """``hyperfix crb``: the Cramér-Rao bound at one source position."""
    from hyperfix.crb import crb
    from hyperfix.io import read_sensors

    sensors = read_sensors(args.sensors)
    source = _parse_point(args.source, "--source")
    if source.shape[0] != sensors.dimension:
        raise InputError(
            f"--source has {source.shape[0]} coordinates but the sensors in {args.sensors} "
            f"are {sensors.dimension}-D"
        )
    b = crb(sensors, source, args.sigma, noise=args.noise)
    if args.json:
        print(
            json.dumps(
                {
                    "matrix": b.matrix.tolist(),
                    "rmse": b.rmse,
                    "axes": b.axes.tolist(),
                    "directions": b.directions.tolist(),
                    "status": b.status,
                    "noise": b.noise,
                    "sigma": b.sigma,
                }
            )
        )
        return 0
    n = len(sensors)
    pairs = n * (n - 1) // 2
    src = ", ".join(f"{v:g}" for v in source)
    print(f"CRB at source ({src}) m: {n} sensors, {b.noise} noise ({pairs} pairs), sigma {b.sigma:g} m")
    print("matrix (m^2):")
    for row in b.matrix:
        print("  " + " ".join(f"{v:14.6e}" for v in row))
    print(f"rmse bound sqrt(trace): {b.rmse:.6e} m")
    print("1-sigma axes (m): " + " ".join(f"{a:.6e}" for a in b.axes))
    print("axis directions (columns):")
    for row in b.directions:
        print("  " + " ".join(f"{v:10.6f}" for v in row))
    print(f"status: {b.status}")
    return 0


def cmd_eval(args: argparse.Namespace) -> int:
    """``hyperfix eval``: accuracy of an estimates file against a truth file."""
    from hyperfix.io import read_estimates, read_truth
    from hyperfix.results import evaluate

    est = read_estimates(args.estimates)
    truth = read_truth(args.truth)
    ev = evaluate(
        est, truth, radius=args.radius, estimates_name=str(args.estimates), truth_name=str(args.truth)
    )
    if args.json:
        print(json.dumps(ev.as_dict()))
        return 0
    pct_failed = 100.0 * ev.n_failed / ev.n_frames if ev.n_frames else float("nan")
    print(f"frames: {ev.n_frames}")
    print(f"within {ev.radius:g} m: {ev.within:.2f} %")
    print(f"median error: {_fmt(ev.median)}")
    print(f"mean error: {_fmt(ev.mean)}")
    print(f"95th percentile error: {_fmt(ev.p95)}")
    print(f"rmse: {_fmt(ev.rmse)}")
    print(f"frames failed: {ev.n_failed} ({pct_failed:.2f} %)")
    extra = int(np.setdiff1d(est.frame, truth.frame).size)
    if extra:
        print(f"frames without truth (ignored): {extra}")
    return 0


def cmd_simulate(args: argparse.Namespace) -> int:
    """``hyperfix simulate``: S.csv, M.csv and T.csv of a seeded scene."""
    from hyperfix.simulate import simulate, write_scene

    c = _speed_of_sound(args)
    scene = simulate(
        layout=args.layout,
        dim=args.dim,
        n_sensors=args.n_sensors,
        frames=args.frames,
        sigma=args.sigma,
        noise=args.noise,
        missing=args.missing,
        outliers=args.outliers,
        hypotheses=args.hypotheses,
        frame_rate=args.frame_rate,
        seed=args.seed,
    )
    out_dir = Path(args.out_dir)
    targets = [
        Path(p) if p is not None else out_dir / default
        for p, default in ((args.sensors_out, "S.csv"), (args.tdoa_out, "M.csv"), (args.truth_out, "T.csv"))
    ]
    if len({os.path.abspath(t) for t in targets}) != 3:
        raise InputError("simulate: --sensors-out, --tdoa-out and --truth-out must be different files")
    needs_dir = [t.parent for t in targets if t.parent == out_dir]
    if needs_dir:
        out_dir.mkdir(parents=True, exist_ok=True)
    existed = [t.exists() for t in targets]
    try:
        write_scene(scene, *targets, units=args.units, speed_of_sound=c)
    except BaseException:
        for t, e in zip(targets, existed):
            if not e and t.exists():
                t.unlink()
        raise
    print(f"simulated {scene!r}")
    print("wrote " + ", ".join(str(t) for t in targets))
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    """``hyperfix demo``: every method on the simulated room."""
    from hyperfix.demo import run_demo

    run_demo(
        args.out_dir,
        frames=args.frames,
        sigma=args.sigma,
        noise=args.noise,
        seed=args.seed,
        threads=args.threads,
        plot=not args.no_plot,
    )
    return 0


def _bench_script() -> Path | None:
    for base in (Path.cwd(), Path(__file__).resolve().parents[2]):
        p = base / "benches" / "bench_locate.py"
        if p.is_file():
            return p
    return None


def cmd_bench(args: argparse.Namespace) -> int:
    """``hyperfix bench``: runs ``benches/bench_locate.py`` with this Python."""
    script = _bench_script()
    if script is None:
        raise InputError("bench: benches/bench_locate.py not found (run from the repository root)")
    extra = [a for a in args.bench_args if a != "--"]
    return subprocess.call([sys.executable, str(script), *extra])


# ----------------------------------------------------------------------------------------------
# Parser.
# ----------------------------------------------------------------------------------------------


def _add_speed(p: argparse.ArgumentParser) -> None:
    g = p.add_mutually_exclusive_group()
    g.add_argument(
        "--speed-of-sound",
        type=float,
        default=SPEED_OF_SOUND_DEFAULT,
        metavar="C",
        help=f"speed of sound in m/s for tau columns (default {SPEED_OF_SOUND_DEFAULT:g})",
    )
    g.add_argument(
        "--temperature",
        type=float,
        default=None,
        metavar="T",
        help="air temperature in degrees C: c = 331.3 sqrt(1 + T / 273.15) m/s",
    )


def build_parser() -> argparse.ArgumentParser:
    """The argparse parser of the ``hyperfix`` command."""
    parser = argparse.ArgumentParser(
        prog="hyperfix",
        description="Where things are, from time differences of arrival. Sign convention: "
        "z = ||r_i - s|| - ||r_j - s|| (m) = c (t_i - t_j).",
    )
    parser.add_argument("--version", action="version", version=f"hyperfix {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    p = sub.add_parser(
        "locate",
        help="locate the source of every frame of a TDOA file",
        description="Writes frame,x,y[,z],status,cost,n_inliers,sx,sy[,sz]: one row per "
        "input frame; failed frames have empty coordinates and their status.",
    )
    p.add_argument("--sensors", required=True, metavar="S.csv", help="sensors: id,x,y[,z]")
    p.add_argument("--tdoa", required=True, metavar="M.csv", help="TDOAs: frame,i,j,z|tau[,score][,time]")
    p.add_argument("--method", choices=METHODS, default="ml", help="estimator (default ml)")
    p.add_argument(
        "--loss",
        choices=list(LOSSES) + list(LOSS_ALIASES),
        default="l2",
        help="loss of the ml method (default l2)",
    )
    p.add_argument(
        "--loss-scale",
        type=float,
        default=None,
        metavar="X",
        help="loss scale in metres (needed by huber, cauchy, tl2, tl1)",
    )
    _add_speed(p)
    p.add_argument(
        "--sign",
        choices=("i-minus-j", "j-minus-i"),
        default="i-minus-j",
        help="sign convention of the file: i-minus-j (tau = t_i - t_j, hyperfix's) or "
        "j-minus-i (tau = t_j - t_i, negated on reading)",
    )
    p.add_argument("--reference", default=None, metavar="ID", help="reference sensor id")
    p.add_argument("--noise", choices=NOISE_MODELS, default="pairs", help="noise model (default pairs)")
    p.add_argument(
        "--sigma",
        type=float,
        default=None,
        metavar="M",
        help="noise std in metres for the covariance (default: from the residuals)",
    )
    p.add_argument(
        "--formulation", choices=FORMULATIONS, default="pairs", help="ML objective (default pairs)"
    )
    p.add_argument("--max-iterations", type=int, default=100, metavar="K", help="LM iteration limit")
    p.add_argument(
        "--threads", type=int, default=None, metavar="N", help="worker threads (default: all cores)"
    )
    p.add_argument("--out", required=True, metavar="E.csv", help="estimates file to write")
    p.set_defaults(func=cmd_locate)

    p = sub.add_parser("crb", help="Cramér-Rao bound at a source position")
    p.add_argument("--sensors", required=True, metavar="S.csv")
    p.add_argument(
        "--source",
        required=True,
        metavar="X,Y[,Z]",
        help="source position in metres (write --source=-1,2 for a leading minus)",
    )
    p.add_argument("--sigma", required=True, type=float, metavar="METRES", help="noise std (m)")
    p.add_argument(
        "--noise",
        choices=NOISE_MODELS,
        default="pairs",
        help="pairs: all N(N-1)/2 pairs independent; arrivals: per-sensor arrival noise",
    )
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.set_defaults(func=cmd_crb)

    p = sub.add_parser("eval", help="accuracy of estimates against the truth")
    p.add_argument("--estimates", required=True, metavar="E.csv")
    p.add_argument("--truth", required=True, metavar="T.csv")
    p.add_argument("--radius", type=float, default=0.15, metavar="M", help="radius in metres (default 0.15)")
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.set_defaults(func=cmd_eval)

    p = sub.add_parser("simulate", help="write S.csv, M.csv and T.csv of a seeded scene")
    p.add_argument(
        "--layout",
        choices=("room12", "random"),
        default="room12",
        help="room12: 12 microphones in a 4.0 x 4.6 x 1.5 m room (3-D); random: uniform in it",
    )
    p.add_argument("--dim", type=int, choices=(2, 3), default=3)
    p.add_argument("--n-sensors", type=int, default=12, metavar="N", help="sensors of the random layout")
    p.add_argument("--frames", type=int, default=100, metavar="F")
    p.add_argument(
        "--sigma", type=float, default=0.01, metavar="M", help="noise std in metres (default 0.01)"
    )
    p.add_argument("--noise", choices=NOISE_MODELS, default="pairs")
    p.add_argument("--missing", type=float, default=0.0, metavar="FRAC", help="fraction of pairs dropped")
    p.add_argument(
        "--outliers",
        type=float,
        default=0.0,
        metavar="FRAC",
        help="fraction of pairs replaced by uniform outliers",
    )
    p.add_argument(
        "--hypotheses",
        type=int,
        default=1,
        metavar="K",
        help="rows per pair; the extra ones are outliers, with a score column",
    )
    p.add_argument(
        "--frame-rate", type=float, default=10.0, metavar="HZ", help="frames per second (time column)"
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--units", choices=("z", "tau"), default="z", help="write z in metres (default) or tau in seconds"
    )
    _add_speed(p)
    p.add_argument("--out-dir", default=".", metavar="DIR", help="directory of S.csv, M.csv, T.csv")
    p.add_argument("--sensors-out", default=None, metavar="PATH")
    p.add_argument("--tdoa-out", default=None, metavar="PATH")
    p.add_argument("--truth-out", default=None, metavar="PATH")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("demo", help="simulate the 12-microphone room and compare every method")
    p.add_argument("--out-dir", default="out/demo", metavar="DIR")
    p.add_argument("--frames", type=int, default=300, metavar="N")
    p.add_argument(
        "--sigma", type=float, default=0.01, metavar="M", help="noise std in metres (default 0.01)"
    )
    p.add_argument("--noise", choices=NOISE_MODELS, default="pairs")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=None, metavar="N")
    p.add_argument("--no-plot", action="store_true", help="skip the PNG")
    p.set_defaults(func=cmd_demo)

    p = sub.add_parser("bench", help="run benches/bench_locate.py (arguments after -- are passed on)")
    p.add_argument("bench_args", nargs=argparse.REMAINDER)
    p.set_defaults(func=cmd_bench)
    return parser


def _version() -> str:
    from hyperfix import __version__

    return __version__


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``hyperfix`` command line; returns the exit code.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name (default ``sys.argv[1:]``).

    Returns
    -------
    int
        0 on success, 2 on bad input or a usage error.
    """
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:
        return int(e.code) if isinstance(e.code, int) else EXIT_INPUT
    try:
        return int(args.func(args))
    except InputError as e:
        print(f"hyperfix: error: {e}", file=sys.stderr)
        return EXIT_INPUT
    except OSError as e:
        print(f"hyperfix: error: {e}", file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
