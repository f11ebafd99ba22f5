"""The speed study end to end on a coarse scene: one CLI command writes the table and the plots; the elastic force
does not depend on the speed (inertia < 1 % at these speeds), the viscoelastic one grows with it and stays between
the relaxed and the instantaneous elastic response."""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
COARSE = ["motion.final_depth_mm=0.01", "mesh.size_path_mm=0.01", "mesh.size_far_mm=0.1", "mesh.fine_radius_mm=0.03",
          "output.render=false", "output.xdmf=false", "output.plots=false"]


def test_speed_study_from_the_command_line(tmp_path):
    sets = sum((["--set", o] for o in COARSE), [])
    p = subprocess.run([sys.executable, "-m", "skinfem", "study", "speed", "--out", str(tmp_path), *sets],
                       capture_output=True, text=True, cwd=REPO, timeout=900)
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    rows = list(csv.DictReader(open(tmp_path / "speed.csv")))
    assert len(rows) == 21 and all(r["status"] == "completed" for r in rows)
    for png in ("speed.png", "speed_force_time.png", "speed_force_depth.png"):
        assert (tmp_path / png).stat().st_size > 5000
    elastic = [r for r in rows if r["variant"].startswith("elastic")]
    assert all(abs(float(r["vs_elastic"])) < 0.01 for r in elastic)
    assert {r["analysis"] for r in rows if "auto" in r["variant"]} == {"quasi-static"}
    visco = [float(r["vs_elastic"]) for r in rows if r["variant"].startswith("viscoelastic")]
    assert all(b > a for a, b in zip(visco, visco[1:]))  # faster is stiffer
    g_inf = 0.5  # the study's series relaxes half of the isochoric stiffness
    assert -(1 - g_inf) < visco[0] and visco[-1] < 0.0
    assert float(rows[-1]["paper_travel_mm"]) == 1.0 * (2.0 - 0.05)  # the paper's 1 mm/s run: 1.95 mm of travel


def test_speed_study_keeps_the_analysis_a_scene_names(tmp_path):
    """A scene that names its analysis (dynamic here, as the deep scenes do for their erosion snaps) is run at each
    speed elastic and viscoelastic with it: 14 runs, every one dynamic; the elastic force at one depth is the same
    at every speed (implicit dynamics at v/c_s < 2e-3 adds < 1 %), the viscoelastic one grows with the speed."""
    sets = sum((["--set", o] for o in COARSE + ['solver.analysis="dynamic"']), [])
    p = subprocess.run([sys.executable, "-m", "skinfem", "study", "speed", "--quiet", "--out", str(tmp_path), *sets],
                       capture_output=True, text=True, cwd=REPO, timeout=900)
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    rows = list(csv.DictReader(open(tmp_path / "speed.csv")))
    assert [r["variant"].rsplit("-", 1)[0] for r in rows] == ["elastic-dynamic", "viscoelastic-dynamic"] * 7
    assert {r["analysis"] for r in rows} == {"dynamic"} and all(r["status"] == "completed" for r in rows)
    elastic = [float(r["force_at_reference_depth"]) for r in rows if r["skin"] == "elastic"]
    assert max(elastic) / min(elastic) - 1.0 < 0.01
    visco = [float(r["vs_elastic"]) for r in rows if r["skin"] == "viscoelastic"]
    assert all(b > a for a, b in zip(visco, visco[1:])) and visco[-1] < 0.0


def test_tip_radius_study_reports_a_variant_it_cannot_run(tmp_path):
    """A mesh too coarse for the 5 um tip: that row says why (before any mesh is built), the other radii still run,
    and at equal depth a blunter tip needs more force (Hertz: F ~ R^1/2 d^3/2)."""
    sets = sum((["--set", o] for o in COARSE + ["mesh.size_path_mm=0.008"]), [])
    p = subprocess.run([sys.executable, "-m", "skinfem", "study", "tip-radius", "--quiet", "--out", str(tmp_path),
                        *sets], capture_output=True, text=True, cwd=REPO, timeout=900)
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    assert "not run" in p.stdout and not any(line.lstrip().startswith("step ") for line in p.stdout.splitlines())
    rows = list(csv.DictReader(open(tmp_path / "tip_radius.csv")))
    assert [r["variant"] for r in rows] == ["rounded-cone-5um", "rounded-cone-10um", "rounded-cone-20um",
                                          "rounded-cone-22um"]
    assert rows[0]["status"].startswith("not run") and "tip_radius_mm = 0.005" in rows[0]["status"]
    assert not (tmp_path / "rounded-cone-5um").exists()
    table = (tmp_path / "tip_radius.md").read_text().splitlines()  # the refusal's lines kept in its cell
    assert len(table) == 2 + len(rows) and "tip_radius_mm = 0.005" in table[2]
    assert all(r["status"] == "completed" for r in rows[1:])
    forces = [float(r["peak_force"]) for r in rows[1:]]
    assert forces[0] < forces[1] < forces[2]
    for r in rows[1:]:  # where the stroke ended: the variant's own last history row
        last = list(csv.DictReader(open(tmp_path / r["variant"] / "history.csv")))[-1]
        assert float(r["end_travel_mm"]) == pytest.approx(0.01) == float(last["needle_travel_mm"])
        assert float(r["end_force"]) == pytest.approx(float(last["reaction_force_N"]), rel=1e-9)
        assert float(r["end_force"]) == float(r["peak_force"])  # still loading
        inside = float(last["tip_below_deformed_surface_mm"])  # mm, of the default needle's 0.6 mm
        assert 0 < float(r["end_tip_below_surface_fraction"]) * 0.6 == pytest.approx(inside)
        assert r["backing_travel_mm"] == ""  # the default needle has no backing to meet the skin
