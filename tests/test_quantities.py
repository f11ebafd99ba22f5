"""Reported quantities and advice: the step bound in needle travel, the warning of a small skin domain, the
energy-residual warning, events.csv written as the run goes."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np

import skinfem
from skinfem.simulation import residual_warning

REPO = Path(__file__).resolve().parent.parent
QUIET = {"render": False, "plots": False, "xdmf": False}


def test_travel_bound_limits_every_step():
    scene = skinfem.load(None, motion={"final_depth_mm": 0.012, "ramp_time_s": 0.0},
                         solver={"max_travel_per_step_mm": 0.001}, output=QUIET)
    travel = np.r_[0.0, skinfem.simulate(scene, log=lambda m: None).history["needle_travel_mm"]]
    assert np.diff(travel).max() <= 0.001 * (1 + 1e-9) and travel[-1] == 0.012 and len(travel) >= 13


def test_validate_warns_of_a_small_domain():
    p = subprocess.run([sys.executable, "-m", "skinfem", "validate", "--quiet"], cwd=REPO, capture_output=True,
                       text=True)
    assert p.returncode == 0 and "warning: skin.radius_mm = 0.3 is less than 3 x" in p.stderr
    p = subprocess.run([sys.executable, "-m", "skinfem", "validate", "--quiet", "--set", "skin.radius_mm=0.5"],
                       cwd=REPO, capture_output=True, text=True)
    assert p.returncode == 0 and "warning" not in p.stderr


def test_energy_residual_warning_threshold():
    rows = [dict(external_work_mJ=1.0, energy_residual_mJ=0.04)]
    assert residual_warning(rows, viscous=False) == ""
    rows[0]["energy_residual_mJ"] = 0.08
    assert "8 % of the largest work, beyond the 5 %" in residual_warning(rows, viscous=False)
    assert residual_warning(rows, viscous=True) == ""  # with a Prony series the residual holds the viscous work


def test_cross_section_and_animation(tmp_path):
    """deformed.png (the mirrored cross-section) and, on request, insertion.gif with one frame per field output."""
    from PIL import Image

    scene = skinfem.load(None, skin={"model": "plane-strain"}, motion={"final_depth_mm": 0.01},
                         output={"xdmf": False, "plots": False, "animation": True, "interval_s": 0.02})
    result = skinfem.simulate(scene, tmp_path / "a", log=lambda m: None)
    assert (tmp_path / "a" / "deformed.png").stat().st_size > 20000
    gif = Image.open(tmp_path / "a" / "insertion.gif")
    frames = len(list((tmp_path / "a" / "frames").glob("frame_*.png")))
    assert gif.n_frames == frames == sum(1 for _ in np.arange(0.02, result.rows[-1]["time_s"] + 1e-12, 0.02)) + 1


def test_each_layer_gets_its_cut_through_and_tip_entry():
    """A three-layer history written by hand: each layer's cut-through is the first row whose cut on the path
    reaches that layer's bottom, each tip entry the first row with the tip in it; a layer never reached has none."""
    from skinfem import events

    def row(t, cut, layer):
        return dict(time_s=t, needle_travel_mm=t, needle_depth_mm=0.8 * t, reaction_force_N=t, crack_through_mm=cut,
                    tip_layer=layer)
    rows = [row(0.01, 0.0, "sc"), row(0.02, 0.019, "sc"), row(0.03, 0.02, "ve"), row(0.04, 0.05, "ve"),
            row(0.05, 0.09, "dermis")]
    found = {e.name: e for e in events.detect(rows, 0.02, None, "sc",
                                              [("sc", 0.02), ("ve", 0.075), ("dermis", 1.0)])}
    assert found["sc_cut_through"].time_s == 0.03 and found["ve_cut_through"].time_s == 0.05
    assert "dermis_cut_through" not in found and "tip_in_sc" not in found
    assert found["tip_in_ve"].time_s == 0.03 and found["tip_in_dermis"].time_s == 0.05
    assert found["epidermis_puncture"].time_s == found["sc_cut_through"].time_s  # the top layer's, by its old name
    assert found["dermis_entry"].time_s == found["tip_in_dermis"].time_s  # the dermis, not the layer under the top
