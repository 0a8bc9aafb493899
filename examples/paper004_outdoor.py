"""Paper 004 §3.2, simulated: the outdoor scene (Figs. 11 and 12), then the near-field refinement.

8 nodes placed at random in a 30 m x 30 m square, 50 sounds around the perimeter (random bearings,
40-80 m from the centre), 0.2 ms Gaussian timing noise on every arrival. Every triplet is fitted
(168 fits, 12 estimates per pair), the pair distances are combined by the median, MDS + SMACOF give
the network, Procrustes aligns it onto the truth. The paper reports 38 cm mean error (std 14 cm)
on its real data. ``--refine`` adds the near-field joint refinement.

    python examples/paper004_outdoor.py [--trials 100] [--seed 4] [--plot out.png]

Prints per fit the mean (std) position error over all nodes and trials and the median per-scene
RMS; the plot shows one triplet's ellipse (like Fig. 12) and the network against the truth (Fig. 11).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from hyperfix import calibrate as cal

C = 343.0


def scene(seed: int, trial: int, sigma: float = 2e-4, r_min: float = 40.0, r_max: float = 80.0
          ) -> tuple[np.ndarray, cal.ArrivalTable]:
    rng = np.random.default_rng([seed, trial])
    nodes = rng.uniform(0, 30, (8, 2))
    th, r = rng.uniform(0, 2 * np.pi, 50), rng.uniform(r_min, r_max, 50)
    src = 15 + np.column_stack([r * np.cos(th), r * np.sin(th)])
    t = 10 + 3 * np.arange(50)[:, None] + np.linalg.norm(src[:, None] - nodes[None], axis=2) / C
    t += sigma * rng.standard_normal(t.shape)
    return nodes, cal.ArrivalTable([f"s{k + 1}" for k in range(50)], [f"({k + 1})" for k in range(8)], t)


def run(trials: int, seed: int, methods: tuple[str, ...] = ("algebraic", "direct", "geometric"),
        refine: bool = True) -> dict[str, dict[str, float]]:
    out: dict[str, dict[str, float]] = {}
    for m in methods:
        ff, rf, ff_rms, rf_rms, fail = [], [], [], [], 0
        for k in range(trials):
            nodes, tab = scene(seed, k)
            res = cal.locate_network(tab, method=m, refine=refine)
            if res.status != "ok":
                fail += 1
                continue
            a = cal.procrustes(res.farfield_positions, nodes)
            ff.extend(a.errors)
            ff_rms.append(a.rms)
            if refine and res.selfcal is not None and res.selfcal.status == "ok":
                b = cal.procrustes(res.positions, nodes)
                rf.extend(b.errors)
                rf_rms.append(b.rms)
            elif refine:
                fail += 1
        out[m] = {
            "mean": float(np.mean(ff)), "std": float(np.std(ff)), "median_rms": float(np.median(ff_rms)),
            "refined_mean": float(np.mean(rf)) if rf else float("nan"),
            "refined_std": float(np.std(rf)) if rf else float("nan"),
            "refined_median_rms": float(np.median(rf_rms)) if rf_rms else float("nan"),
            "refined_max_rms": float(np.max(rf_rms)) if rf_rms else float("nan"),
            "failures": fail,
        }
    return out


def plot(seed: int, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    nodes, tab = scene(seed, 0)
    res = cal.locate_network(tab, method="geometric", refine=True)
    a = cal.procrustes(res.farfield_positions, nodes)
    b = cal.procrustes(res.positions, nodes)
    pts = cal.tdoa_points(tab, (0, 2, 7))
    fit = cal.fit_ellipse(pts, method="geometric")
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 5.5))
    ax1.plot(pts[:, 0], pts[:, 1], "o", ms=4, label="TDOA pairs (50 sounds)")
    th = np.linspace(0, 2 * np.pi, 400)
    p = np.array([[fit.d1, 0.0], [fit.d2 * np.cos(fit.alpha), fit.d2 * np.sin(fit.alpha)]])
    e = p @ np.vstack([np.cos(th), np.sin(th)])
    ax1.plot(e[0], e[1], "-", label=f"geometric fit: d(1)(3) = {fit.d1:.2f} m, d(1)(8) = {fit.d2:.2f} m")
    ax1.set_title("Outdoor scene, nodes (1), (3), (8) (cf. Fig. 12)")
    ax1.set_xlabel("c (t(3) - t(1)) (m)")
    ax1.set_ylabel("c (t(8) - t(1)) (m)")
    ax1.axis("equal")
    ax1.legend(fontsize=8)
    ax2.plot(nodes[:, 0], nodes[:, 1], "ks", mfc="none", ms=10, label="ground truth")
    ax2.plot(a.aligned[:, 0], a.aligned[:, 1], "b+", ms=10, label=f"far field (mean error {100 * a.mean:.1f} cm)")
    ax2.plot(b.aligned[:, 0], b.aligned[:, 1], "rx", ms=8, label=f"refined (mean error {100 * b.mean:.1f} cm)")
    for k, r in enumerate(tab.receivers):
        ax2.annotate(r, nodes[k], xytext=(5, 5), textcoords="offset points", fontsize=8)
    ax2.set_title("Network mapped onto the ground truth (cf. Fig. 11)")
    ax2.set_xlabel("x (m)")
    ax2.set_ylabel("y (m)")
    ax2.axis("equal")
    ax2.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> dict[str, dict[str, float]]:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--trials", type=int, default=100)
    ap.add_argument("--seed", type=int, default=4)
    ap.add_argument("--plot", type=Path, default=None)
    a = ap.parse_args(argv)
    res = run(a.trials, a.seed)
    print(f"# paper004_outdoor.py: {a.trials} scenes, seed {a.seed}")
    print("| fit | far-field mean (std) | far-field median RMS | refined mean (std) | refined median RMS "
          "| refined worst RMS | failures |")
    print("|---|---|---|---|---|---|---|")
    for m, r in res.items():
        print(f"| {m} | {100 * r['mean']:.1f} ({100 * r['std']:.1f}) cm | {100 * r['median_rms']:.1f} cm "
              f"| {100 * r['refined_mean']:.2f} ({100 * r['refined_std']:.2f}) cm | {100 * r['refined_median_rms']:.2f} cm "
              f"| {100 * r['refined_max_rms']:.2f} cm | {int(r['failures'])} |")
    if a.plot:
        plot(a.seed, a.plot)
        print(f"wrote {a.plot}")
    return res


if __name__ == "__main__":
    main()
