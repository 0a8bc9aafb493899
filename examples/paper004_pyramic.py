"""3-D Ellipsoid TDOA on real data: the 48 microphones of the Pyramic array from its GCC-PHAT TDOAs.

Data: Pyramic dataset, R. Scheibler, doi 10.5281/zenodo.1209563 (CC-BY 4.0), read in place from
``shared/data/pyramic`` (never copied). 540 far-field-ish sources (3 loudspeakers x 180 turntable
angles, 3.5-4 m away), TDOAs against microphone 0, about 5 gross outliers (> 1 ms).

The arrival matrix (540 x 48, microphone 0 at zero) goes through
:func:`hyperfix.calibrate.farfield_calibrate`: rank-3 factorisation, metric upgrade from the unit
source directions, truncated reweighting against the outliers (no TDOA is removed by hand). The
result is compared, after Procrustes (rotation, reflection, translation), with the manually
measured positions and with the dataset author's blind calibration.

    python examples/paper004_pyramic.py [--data DIR] [--plot out.png]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from hyperfix import calibrate as cal

DEFAULT_DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "pyramic"


def load(data: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Arrival table (540, 48), manual (48, 3) and calibrated (48, 3) positions, speed of sound."""
    d = json.loads((data / "pyramic_tdoa.json").read_text())
    c = json.loads((data / "calibrated_locations.json").read_text())
    delays = np.array(d["delays"])  # (47 microphones, 180 angles, 3 loudspeakers)
    t = np.zeros((delays.shape[1] * delays.shape[2], delays.shape[0] + 1))
    t[:, 1:] = delays.transpose(1, 2, 0).reshape(t.shape[0], delays.shape[0])
    return t, np.array(d["microphones"]).T, np.array(c["microphones"]), float(d["sound_speed_mps"])


def run(data: Path, outlier_sigmas: float = 10.0) -> dict[str, object]:
    t, manual, calibrated, c = load(data)
    res = cal.farfield_calibrate(t, dim=3, speed_of_sound=c, outlier_sigmas=outlier_sigmas)
    if res.status != "ok":
        raise SystemExit(f"far-field calibration failed: {res.status} ({res.note})")
    vs_manual = cal.procrustes(res.receivers, manual)
    vs_cal = cal.procrustes(res.receivers, calibrated)
    ref = cal.procrustes(calibrated, manual)
    gross = np.abs(t[:, 1:] - np.median(t[:, 1:], axis=0)) > 1e-3
    return {"result": res, "vs_manual": vs_manual, "vs_calibrated": vs_cal, "calibrated_vs_manual": ref,
            "n_gross": int(gross.sum()), "gross_rejected": int((~res.inliers[:, 1:][gross]).sum()),
            "manual": manual, "calibrated": calibrated, "shape": t.shape}


def plot(r: dict[str, object], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    vm = r["vs_manual"]
    manual = r["manual"]
    calibrated = cal.procrustes(r["calibrated"], manual).aligned  # type: ignore[arg-type]
    est = vm.aligned  # type: ignore[attr-defined]
    fig = plt.figure(figsize=(12, 5))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    ax.scatter(*manual.T, marker="s", facecolors="none", edgecolors="k", label="manual")  # type: ignore[union-attr]
    ax.scatter(*calibrated.T, marker="x", c="tab:blue", label="dataset calibration")
    ax.scatter(*est.T, marker="+", c="tab:red", s=50, label="hyperfix far-field")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_title("Pyramic: 48 microphones after Procrustes")
    ax.legend(fontsize=8)
    ax2 = fig.add_subplot(1, 2, 2)
    k = np.arange(len(est))
    ax2.bar(k - 0.2, 1e3 * vm.errors, width=0.4, label=f"vs manual (RMS {1e3 * vm.rms:.2f} mm)")  # type: ignore[attr-defined]
    vc = r["vs_calibrated"]
    ax2.bar(k + 0.2, 1e3 * vc.errors, width=0.4, label=f"vs calibrated (RMS {1e3 * vc.rms:.2f} mm)")  # type: ignore[attr-defined]
    ax2.set_xlabel("microphone")
    ax2.set_ylabel("error after Procrustes (mm)")
    ax2.legend(fontsize=8)
    ax2.set_title("Pyramic dataset, R. Scheibler, doi 10.5281/zenodo.1209563")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> dict[str, object]:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", type=Path, default=DEFAULT_DATA)
    ap.add_argument("--outlier-sigmas", type=float, default=10.0)
    ap.add_argument("--plot", type=Path, default=None)
    a = ap.parse_args(argv)
    if not (a.data / "pyramic_tdoa.json").is_file():
        raise SystemExit(f"{a.data}: Pyramic data not found")
    r = run(a.data, a.outlier_sigmas)
    res = r["result"]
    print(f"# paper004_pyramic: {r['shape'][0]} events x {r['shape'][1]} microphones, "  # type: ignore[index]
          f"outlier threshold {a.outlier_sigmas:g} sigma")
    print(f"far-field factorisation: {res}; singular values {np.round(res.singular_values, 3)}")  # type: ignore[attr-defined]
    print(f"gross outliers (> 1 ms) in the data: {r['n_gross']}, rejected: {r['gross_rejected']}; "
          f"arrivals rejected in total: {res.n_outliers}")  # type: ignore[attr-defined]
    for key, label in (("vs_manual", "vs manual positions"), ("vs_calibrated", "vs dataset calibration"),
                       ("calibrated_vs_manual", "dataset calibration vs manual")):
        al = r[key]
        print(f"{label}: RMS {1e3 * al.rms:.2f} mm, mean {1e3 * al.mean:.2f} mm, "  # type: ignore[attr-defined]
              f"max {1e3 * al.errors.max():.2f} mm")  # type: ignore[attr-defined]
    if a.plot:
        plot(r, a.plot)
        print(f"wrote {a.plot}")
    return r


if __name__ == "__main__":
    main()
