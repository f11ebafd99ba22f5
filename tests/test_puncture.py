"""Puncture of the epidermis by a blade-like needle (plane strain, the paper's skin and Table 2 cohesive law on
the crack line, generalized-alpha dynamics at 0.36 mm/s), on coarse meshes so the suite stays fast.

Physics checked: the epidermis splits (the crack runs through the layer) with a force drop, the dermis does not
crack with the paper's law (its strength is 32 x the dermis shear modulus), the energy balance closes up to the
insertion force (work = strain + contact + cohesive energy), the cohesive dissipation is at least Gc x the
traction-free crack area, and the insertion force and puncture travel are mesh-objective (< 5 % between two meshes).
The hybrid analysis (quasi-static steps, dynamic ones only through the snap) gives the dynamic run's puncture."""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pytest

from skinfem.run import run
from skinfem.scene import load_scene

SCENE = Path(__file__).resolve().parent.parent / "demos" / "puncture_plane_strain.toml"
QUIET = ["output.xdmf=false", "output.render=false", "output.plots=false", "motion.final_depth_mm=0.165"]


MESHES = (0.008, 0.0057)  # mesh size at the needle path (mm)


@functools.cache
def _run(h: float):
    scene = load_scene(SCENE, QUIET + [f"mesh.size_path_mm={h}"])
    return scene, run(scene, None, log=lambda m: None)


@pytest.fixture(params=MESHES, ids=[f"h{h * 1e3:g}um" for h in MESHES])
def punctured(request):
    return _run(request.param)


def _events(result):
    return {e.name: e for e in result.events}


def test_epidermis_splits_with_a_force_drop(punctured):
    scene, result = punctured
    ev = _events(result)
    assert {"insertion_force", "first_force_drop", "epidermis_puncture", "dermis_entry"} <= set(ev)
    peak, punct = ev["insertion_force"], ev["epidermis_puncture"]
    t_epi = scene.skin.layers[0].thickness_mm
    assert t_epi < peak.needle_depth_mm <= punct.needle_depth_mm  # the layer bends before it splits
    last = result.rows[-1]
    assert last["reaction_force_N"] < 0.5 * peak.reaction_force_N  # the split epidermis stops carrying the needle
    assert last["crack_through_mm"] >= t_epi
    # the paper's law does not crack the dermis: damage stays within two elements of the interface
    assert last["crack_damaged_depth_mm"] < t_epi + 2.5 * scene.mesh.h_path


def test_energy_balance_and_dissipation(punctured):
    scene, result = punctured
    rows = result.rows
    law = scene.cohesive_law()
    peak = next(i for i, r in enumerate(rows) if r["time_s"] >= _events(result)["insertion_force"].time_s)
    for r in rows[1:peak + 1]:  # quasi-static part: numerical dissipation negligible, balance within 2 %
        assert abs(r["energy_residual_mJ"]) < 0.02 * r["external_work_mJ"]
    last = rows[-1]
    # generalized-alpha damps the snap's kinetic energy: the residual is that numerical dissipation, never a gain
    assert last["energy_residual_mJ"] > -0.02 * last["external_work_mJ"]
    assert last["crack_area_mm2"] > 0
    assert last["cohesive_dissipation_mJ"] >= law.Gn * last["crack_area_mm2"] * (1 - 1e-9)


def test_mesh_objectivity():
    """Insertion force and puncture travel of the two meshes within 5 %."""
    out = [_events(_run(h)[1]) for h in MESHES]
    for name in ("insertion_force", "epidermis_puncture"):
        a, b = out[0][name], out[1][name]
        assert b.needle_depth_mm == pytest.approx(a.needle_depth_mm, rel=0.05), name
    assert out[1]["insertion_force"].reaction_force_N == pytest.approx(out[0]["insertion_force"].reaction_force_N,
                                                                       rel=0.05)


@pytest.mark.parametrize("snap, tol", [("inertia", 0.01), ("relaxation", 0.03)])
def test_hybrid_gives_the_dynamic_puncture(snap, tol):
    """Quasi-static stepping with the snap crossed by dynamics from rest, or by relaxation (an overdamped flow),
    against dynamics throughout, on the same mesh: before the snap all are in equilibrium, after it the dynamic
    run's ringing has decayed, so forces and dissipation agree — to 1 % with inertia; the overdamped flow arrests
    the crack a little earlier than inertia does (measured: -2.3 % dissipation just after the snap, the force +2 %),
    so 3 % for it. The energy audit stays closed: what the switch removes is counted or is numerical dissipation."""
    dyn = _run(MESHES[0])[1]
    scene = load_scene(SCENE, QUIET + [f"mesh.size_path_mm={MESHES[0]}", 'solver.analysis="hybrid"',
                                       f'solver.snap="{snap}"'])
    hyb = run(scene, None, log=lambda m: None)
    kinds = [r["step_kind"] for r in hyb.rows]
    assert ("dynamic" if snap == "inertia" else "relaxed") in kinds and kinds[0] == kinds[-1] == "static"
    a, b = _events(dyn), _events(hyb)
    assert b["insertion_force"].reaction_force_N == pytest.approx(a["insertion_force"].reaction_force_N, rel=0.02)
    assert b["epidermis_puncture"].needle_depth_mm == pytest.approx(a["epidermis_puncture"].needle_depth_mm,
                                                                    rel=0.05)
    last_a, last_b = dyn.rows[-1], hyb.rows[-1]
    assert last_b["needle_depth_mm"] == pytest.approx(last_a["needle_depth_mm"], rel=0.02)
    force = np.interp(last_b["needle_depth_mm"], [r["needle_depth_mm"] for r in dyn.rows[-5:]],
                      [r["reaction_force_N"] for r in dyn.rows[-5:]])
    assert last_b["reaction_force_N"] == pytest.approx(force, rel=tol)
    assert last_b["cohesive_dissipation_mJ"] == pytest.approx(last_a["cohesive_dissipation_mJ"], rel=tol)
    W = last_b["external_work_mJ"]
    assert last_b["relaxed_kinetic_mJ"] > 0 if snap == "inertia" else last_b["relaxed_kinetic_mJ"] == 0
    assert -0.02 * W < last_b["energy_residual_mJ"] < 0.06 * W
