"""Wedge cutting on a homogeneous block (demos/wedge_cutting.toml, plane strain, on a coarse mesh): a round-edged
blade of radius R through a notch, no friction, Gc/(mu R) set with the cohesive length held at R.

Physics checked, against the wedge estimate of :mod:`skinfem.cutting` and the energy balance: at Gc/(mu R) = 0.3
the crack runs with the blade (cut rate 1) ahead of it by about the estimate's lead, the force plateaus, and the
needle's work per unit travel is Gc x the new crack area + the change of stored energy (+ what the snaps' damping
took) within 2 %; at Gc/(mu R) = 30 the blade's edge presses on the crack front and carries the block (no cut,
the force keeps rising)."""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import run_once

from skinfem.cutting import law_for, measure, wedge_lead
from skinfem import physics
from skinfem.scene import load_scene

SCENE = Path(__file__).resolve().parent.parent / "demos" / "wedge_cutting.toml"
H = 0.008  # mm along the path: two elements over the cohesive length R
QUIET = ["output.xdmf=false", "output.render=false", "output.plots=false", f"mesh.size_path_mm={H}"]


def _cut(ratio: float, travel: float):
    base = load_scene(SCENE)
    Gc, Tn = law_for(ratio, base.skin.layers[0].shear_modulus, base.needle.tip_radius_mm)
    scene, result = run_once(SCENE, QUIET + [f"cohesive.normal_toughness_J_per_m2={Gc:.6g}",
                                             f"cohesive.normal_strength_MPa={Tn:.6g}",
                                             f"motion.final_depth_mm={travel}"])
    return scene, result, measure(result.rows, scene.cohesive.notch_depth_mm, 2 * H)


def test_law_for_holds_the_ratio_and_the_cohesive_length():
    Gc, Tn = law_for(3.0, 0.1, 0.02)
    assert 1e-3 * Gc / (0.1 * 0.02) == pytest.approx(3.0)
    assert 4 * 0.1 * 1e-3 * Gc / Tn**2 == pytest.approx(0.02)


def test_a_tough_block_is_carried():
    scene, result, m = _cut(30.0, 0.12)
    assert m.regime == "carries"
    assert m.lead < 0.5 * H  # the edge sits on the front
    half = next(r for r in result.rows if r["needle_travel_mm"] >= 0.5 * result.rows[-1]["needle_travel_mm"])
    assert result.rows[-1]["reaction_force_N"] > 1.5 * half["reaction_force_N"]  # no plateau: the force rises


def test_a_brittle_block_is_cut_ahead_of_the_blade_in_steady_state():
    scene, result, m = _cut(0.3, 0.2)
    R = scene.needle.tip_radius_mm
    assert m.regime == "cuts"
    assert m.cut_rate == pytest.approx(1.0, abs=0.1)
    # the estimate's lead is from where the blade reaches its full thickness, R above the apex
    assert m.lead + R == pytest.approx(wedge_lead(0.3) * R, rel=0.15)
    # steady: the force plateaus, far below the tough block's
    tough = _cut(30.0, 0.12)[2]
    assert m.force < 0.2 * tough.force
    # energy: the work per unit travel goes into the crack and the stored energy (the audit's residual), and the
    # crack takes Gc per unit of new area (to 5 %: the failed area grows a node's share of an element at a time; its
    # rate is a slope fitted over the window)
    assert m.balance_error < 0.02
    Gc = physics.cohesive_law(scene).Gn
    assert m.fracture == pytest.approx(Gc * m.area_rate, rel=0.05)
