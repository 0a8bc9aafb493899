"""The paper 004 examples, run in a fast mode that still asserts the paper's thresholds."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

import pytest

ROOT = Path(__file__).resolve().parents[1]
PYRAMIC = ROOT.parent / "shared" / "data" / "pyramic"
if not PYRAMIC.is_dir():
    PYRAMIC = Path("/work/shared/data/pyramic")


def load(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(name, ROOT / "examples" / f"{name}.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


def test_section_2_3_simulation_fast(tmp_path: Path) -> None:
    sim = load("paper004_simulation")
    res = sim.main(["--trials", "300", "--out", str(tmp_path)])
    for row in res["algebraic"]:
        if row["R"] >= 5.0:
            # Paper: beyond about 5 m, distance errors < 0.1 m, angle errors < 2°, failures < 1 %.
            assert abs(row["d1_mean"]) < 0.1 and abs(row["d2_mean"]) < 0.1, row
            assert abs(row["alpha_mean"]) < 2.0 and row["failure"] < 0.01, row
        if row["R"] <= 3.0:
            # ... and a systematic under-estimation within the receiver perimeter.
            assert row["d1_mean"] < -0.05, row
    far = next(r for r in res["algebraic"] if r["R"] == 20.0)
    near = next(r for r in res["algebraic"] if r["R"] == 5.0)
    assert far["alpha_std"] < near["alpha_std"]
    # Stress test: 2 ms noise over-estimates the distances (the paper's "slight over-estimation").
    assert res["stress_algebraic"][-1]["d1_mean"] > 0.2
    for name in ("fig3_distance", "fig4_angle", "fig5_failures", "fig6_stress"):
        assert (tmp_path / f"paper004_{name}.png").stat().st_size > 10_000


def test_outdoor_fast(tmp_path: Path) -> None:
    ex = load("paper004_outdoor")
    png = tmp_path / "outdoor.png"
    res = ex.main(["--trials", "4", "--plot", str(png)])
    assert res["algebraic"]["mean"] < 0.38 and res["geometric"]["mean"] < 0.38
    assert res["geometric"]["mean"] <= res["algebraic"]["mean"]
    for r in res.values():
        assert r["refined_max_rms"] < 0.05 and r["failures"] == 0
    assert png.stat().st_size > 10_000


@pytest.mark.skipif(not (PYRAMIC / "pyramic_tdoa.json").is_file(), reason="shared Pyramic data not present")
def test_pyramic_example(tmp_path: Path) -> None:
    ex = load("paper004_pyramic")
    png = tmp_path / "pyramic.png"
    r = ex.main(["--data", str(PYRAMIC), "--plot", str(png)])
    assert r["gross_rejected"] == r["n_gross"] >= 4
    assert r["vs_manual"].rms < 0.005 and r["vs_calibrated"].rms < 0.002
    assert png.stat().st_size > 10_000


def test_claps_end_to_end_fast() -> None:
    ex = load("paper004_claps")
    r = ex.main(["--claps", "12"])
    assert r["with clocks: events"] == 12
    # Clock-corrected onsets: the far field within the paper's 38 cm, the refinement within 5 cm.
    assert r["with clocks: far-field mean error (m)"] < 0.38
    assert r["with clocks: refined RMS error (m)"] < 0.05
    # Without the clock correction (offsets up to 0.4 s, 300 ppm) the network is metres off.
    assert r["without clocks: far-field mean error (m)"] > 1.0
