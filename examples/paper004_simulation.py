"""Paper 004 §2.3 (Figs. 3-6): accuracy of the Ellipsoid TDOA method against the source distance.

Three microphones on a 2.3 m circle (an equilateral triangle, edges 3.98 m), 8 sound sources at
random angles on a circle of radius R, Gaussian timing noise on every arrival; per radius, the
mean and standard deviation of the d1, d2 and alpha errors of the successful fits, and the failure
rate (the fitted conic is not an ellipse). Also the stress test: far sources (R = 1000 m) with the
timing noise raised to 2 ms (Fig. 6's regime).

    python examples/paper004_simulation.py [--trials 1000] [--seed 2023] [--sigma 0.2e-3] [--out DIR]

Writes DIR/paper004_fig3_distance.png, _fig4_angle.png, _fig5_failures.png, _fig6_stress.png and
prints the tables recorded in docs/accuracy.md.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
from hyperfix import calibrate as cal

C = 343.0
RADII = (1.5, 2.0, 2.3, 2.5, 3.0, 3.5, 4.0, 5.0, 6.0, 8.0, 10.0, 12.5, 15.0, 17.5, 20.0)
STRESS_SIGMAS = (0.1e-3, 0.25e-3, 0.5e-3, 1.0e-3, 1.5e-3, 2.0e-3)


def trials(rng: np.random.Generator, n: int, radius: float, sigma: float) -> tuple[np.ndarray, np.ndarray]:
    """Point sets (n, 8, 2) in metres and the true (d1, d2, alpha) of each trial's triangle."""
    rot = rng.uniform(0, 2 * np.pi, n)
    ang = rot[:, None] + np.arange(3) * 2 * np.pi / 3
    mics = 2.3 * np.stack([np.cos(ang), np.sin(ang)], axis=-1)  # (n, 3, 2)
    th = rng.uniform(0, 2 * np.pi, (n, 8))
    src = radius * np.stack([np.cos(th), np.sin(th)], axis=-1)  # (n, 8, 2)
    t = np.linalg.norm(src[:, :, None, :] - mics[:, None, :, :], axis=-1) / C
    t += sigma * rng.standard_normal(t.shape)
    pts = C * np.stack([t[..., 1] - t[..., 0], t[..., 2] - t[..., 0]], axis=-1)
    b, c = mics[:, 1] - mics[:, 0], mics[:, 2] - mics[:, 0]
    d1, d2 = np.linalg.norm(b, axis=1), np.linalg.norm(c, axis=1)
    alpha = np.arccos(np.clip((b * c).sum(axis=1) / (d1 * d2), -1, 1))
    return pts, np.column_stack([d1, d2, alpha])


def stats(pts: np.ndarray, truth: np.ndarray, method: str) -> dict[str, float]:
    f = cal.fit_ellipse_batch(pts, method=method)
    ok = f["status"] == "ok"
    e = np.column_stack([f["d1"] - truth[:, 0], f["d2"] - truth[:, 1], np.degrees(f["alpha"] - truth[:, 2])])[ok]
    out = {"failure": 1.0 - ok.mean()}
    for k, name in enumerate(("d1", "d2", "alpha")):
        out[f"{name}_mean"] = float(e[:, k].mean()) if len(e) else math.nan
        out[f"{name}_std"] = float(e[:, k].std()) if len(e) else math.nan
        out[f"{name}_median_abs"] = float(np.median(np.abs(e[:, k]))) if len(e) else math.nan
    return out


def run(n_trials: int, seed: int, sigma: float, radii: tuple[float, ...] = RADII,
        stress: tuple[float, ...] = STRESS_SIGMAS) -> dict[str, list[dict[str, float]]]:
    """Every radius (and stress level) for the algebraic and geometric fits, seeded per radius."""
    res: dict[str, list[dict[str, float]]] = {"algebraic": [], "geometric": [], "stress_algebraic": [],
                                               "stress_geometric": []}
    for k, r in enumerate(radii):
        pts, truth = trials(np.random.default_rng([seed, k]), n_trials, r, sigma)
        for m in ("algebraic", "geometric"):
            res[m].append({"R": r, **stats(pts, truth, m)})
    for k, s in enumerate(stress):
        pts, truth = trials(np.random.default_rng([seed, 1000 + k]), n_trials, 1000.0, s)
        for m in ("algebraic", "geometric"):
            res[f"stress_{m}"].append({"sigma_ms": s * 1e3, **stats(pts, truth, m)})
    return res


def plot(res: dict[str, list[dict[str, float]]], out: Path, sigma: float) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    paths = []
    title = f"3 mics on a 2.3 m circle, 8 sources, {sigma * 1e3:g} ms noise"
    figs = (
        ("fig3_distance", ("d1", "d2"), "distance error (m)", (-2.0, 1.0)),
        ("fig4_angle", ("alpha",), "alpha error (deg)", (-25.0, 25.0)),
    )
    for name, keys, ylabel, ylim in figs:
        fig, ax = plt.subplots(figsize=(7, 4.5))
        for j, (m, style) in enumerate((("algebraic", "-o"), ("geometric", "--s"))):
            rows = res[m]
            R = [r["R"] + 0.12 * j for r in rows]
            for key in keys:
                mu = np.array([r[f"{key}_mean"] for r in rows])
                sd = np.array([r[f"{key}_std"] for r in rows])
                ax.errorbar(R, mu, yerr=sd, fmt=style, ms=4, capsize=3, label=f"{key} ({m}): mean ± std")
        ax.axhline(0, color="k", lw=0.5)
        ax.set_ylim(*ylim)
        ax.set_xlabel("source distance R (m)")
        ax.set_ylabel(ylabel)
        ax.set_title(title)
        ax.legend(fontsize=8)
        fig.tight_layout()
        p = out / f"paper004_{name}.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for m, style in (("algebraic", "-o"), ("geometric", "--s")):
        ax.plot([r["R"] for r in res[m]], [100 * r["failure"] for r in res[m]], style, label=m)
    ax.axhline(1.0, color="r", lw=0.7, ls=":", label="1 %")
    ax.set_xlabel("source distance R (m)")
    ax.set_ylabel("failed fits (%)")
    ax.set_title(title)
    ax.legend()
    fig.tight_layout()
    p = out / "paper004_fig5_failures.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    paths.append(p)
    fig, axs = plt.subplots(1, 2, figsize=(11, 4.5))
    for m, style in (("algebraic", "-o"), ("geometric", "--s")):
        rows = res[f"stress_{m}"]
        s = [r["sigma_ms"] for r in rows]
        axs[0].errorbar(s, [r["d1_mean"] for r in rows], yerr=[r["d1_std"] for r in rows], fmt=style, capsize=3,
                        label=f"d1 error ({m})")
        axs[1].plot(s, [100 * r["failure"] for r in rows], style, label=m)
    axs[0].set_xlabel("timing noise (ms)")
    axs[0].set_ylabel("d1 error (m)")
    axs[1].set_xlabel("timing noise (ms)")
    axs[1].set_ylabel("failed fits (%)")
    for ax in axs:
        ax.legend()
    fig.suptitle("stress test: R = 1000 m, 8 sources")
    fig.tight_layout()
    p = out / "paper004_fig6_stress.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    paths.append(p)
    return paths


def table(res: dict[str, list[dict[str, float]]]) -> str:
    lines = [("| R (m) | fit | d1 error mean ± std (m) | d2 error mean ± std (m) | alpha error mean ± std (°) "
             "| median abs d1 error (m) | median abs alpha error (°) | failures |"),
             "|---|---|---|---|---|---|---|---|"]
    for ra, rg in zip(res["algebraic"], res["geometric"]):
        for m, r in (("algebraic", ra), ("geometric", rg)):
            lines.append(
                f"| {r['R']:g} | {m} | {r['d1_mean']:+.3f} ± {r['d1_std']:.3f} | {r['d2_mean']:+.3f} ± {r['d2_std']:.3f} "
                f"| {r['alpha_mean']:+.2f} ± {r['alpha_std']:.2f} | {r['d1_median_abs']:.3f} "
                f"| {r['alpha_median_abs']:.2f} | {100 * r['failure']:.1f} % |"
            )
    lines += ["", "| noise (ms), R = 1000 m | fit | d1 error mean ± std (m) | alpha error mean ± std (°) | failures |",
              "|---|---|---|---|---|"]
    for ra, rg in zip(res["stress_algebraic"], res["stress_geometric"]):
        for m, r in (("algebraic", ra), ("geometric", rg)):
            lines.append(f"| {r['sigma_ms']:g} | {m} | {r['d1_mean']:+.3f} ± {r['d1_std']:.3f} "
                         f"| {r['alpha_mean']:+.2f} ± {r['alpha_std']:.2f} | {100 * r['failure']:.1f} % |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> dict[str, list[dict[str, float]]]:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--trials", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=2023)
    ap.add_argument("--sigma", type=float, default=0.2e-3, help="timing noise std (s)")
    ap.add_argument("--out", type=Path, default=Path("docs/figures"))
    ap.add_argument("--no-plots", action="store_true")
    a = ap.parse_args(argv)
    res = run(a.trials, a.seed, a.sigma)
    print(f"# paper004_simulation: {a.trials} trials per radius, seed {a.seed}, sigma {a.sigma * 1e3:g} ms")
    print(table(res))
    if not a.no_plots:
        for p in plot(res, a.out, a.sigma):
            print(f"wrote {p}")
    return res


if __name__ == "__main__":
    main()
