"""Puncture of the epidermis by a blade-like needle (plane strain, the paper's skin and Table 2 cohesive law on
the crack line, generalized-alpha dynamics at 0.36 mm/s), on coarse meshes so the suite stays fast.

Physics checked: the epidermis splits (the crack runs through the layer) with a force drop, the dermis does not
crack with the paper's law (its strength is 32 x the dermis shear modulus), the energy balance closes up to the
insertion force (work = strain + contact + cohesive energy), the cohesive dissipation is at least Gc x the
traction-free crack area, and the insertion force and puncture travel are mesh-objective (< 5 % between two meshes).
The runs go to 200 um of travel, past the puncture (125 um) and the tip's entry into the dermis (148 um); the one at
h = 8 um is also the dynamic reference of the hybrid analysis tests (test_hybrid.py)."""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import plane_strain_puncture

from skinfem import physics
from skinfem.scene import load_scene
from skinfem.simulation import run

SCENE = Path(__file__).resolve().parent.parent / "demos" / "puncture_plane_strain.toml"
QUIET = ["output.xdmf=false", "output.render=false", "output.plots=false"]
MESHES = (0.008, 0.0057)  # mesh size at the needle path (mm)
pytestmark = pytest.mark.xdist_group("plane-strain-puncture")  # with test_hybrid.py: the h = 8 um run is shared


def _run(h: float):
    return plane_strain_puncture(h)


@pytest.fixture(params=MESHES, ids=[f"h{h * 1e3:g}um" for h in MESHES])
def punctured(request):
    return _run(request.param)


def test_epidermis_splits_with_a_force_drop(punctured):
    scene, result = punctured
    ev = result.events_by_name
    assert {"insertion_force", "first_force_drop", "epidermis_puncture", "dermis_entry"} <= set(ev)
    peak, punct = ev["insertion_force"], ev["epidermis_puncture"]
    t_epi = scene.skin.layers[0].thickness_mm
    assert t_epi < peak.needle_depth_mm <= punct.needle_depth_mm  # the layer bends before it splits
    last = result.rows[-1]
    assert last["reaction_force_N"] < 0.5 * peak.reaction_force_N  # the split epidermis stops carrying the needle
    assert last["crack_through_mm"] >= t_epi
    # the paper's law does not crack the dermis: damage stays within two elements of the interface
    assert last["crack_damaged_depth_mm"] < t_epi + 2.5 * scene.mesh.h_path
    # the snap's steps are cut back; their failed attempts' Newton iterations are counted beside the kept ones
    failed = [r["failed_newton_iterations"] for r in result.rows]
    assert all(f == 0 for f, r in zip(failed, result.rows) if r["cutbacks"] == 0)
    assert result.failed_newton == sum(failed) > 0


def test_energy_balance_and_dissipation(punctured):
    scene, result = punctured
    rows = result.rows
    law = physics.cohesive_law(scene)
    peak = next(i for i, r in enumerate(rows) if r["time_s"] >= result.events_by_name["insertion_force"].time_s)
    for r in rows[1:peak + 1]:  # quasi-static part: numerical dissipation negligible, balance within 2 %
        assert abs(r["energy_residual_mJ"]) < 0.02 * r["external_work_mJ"]
    last = rows[-1]
    # generalized-alpha damps the snap's kinetic energy: the residual is that numerical dissipation, never a gain
    assert last["energy_residual_mJ"] > -0.02 * last["external_work_mJ"]
    assert last["crack_area_mm2"] > 0
    assert last["cohesive_dissipation_mJ"] >= law.Gn * last["crack_area_mm2"] * (1 - 1e-9)


def test_mesh_objectivity():
    """Insertion force and puncture travel of the two meshes within 5 %."""
    out = [_run(h)[1].events_by_name for h in MESHES]
    for name in ("insertion_force", "epidermis_puncture"):
        a, b = out[0][name], out[1][name]
        assert b.needle_depth_mm == pytest.approx(a.needle_depth_mm, rel=0.05), name
    assert out[1]["insertion_force"].reaction_force_N == pytest.approx(out[0]["insertion_force"].reaction_force_N,
                                                                       rel=0.05)


def test_3d_crack_starts_at_the_epidermis_bottom_and_spreads_to_its_strip_edge():
    """Quarter model, crack on x = 0 (quasi-static, coarse): the damage starts at the bottom of the epidermis (the
    tension of the layer bending over the soft dermis, as in plane strain), not under the tip, and spreads sideways
    along the layer's bottom until the cohesive strip's edge holds it: the lateral reach never exceeds the strip's
    radius and the edge event is reported."""
    rc, te = 0.05, 0.075
    scene = load_scene(SCENE.parent / "puncture_quarter.toml", [
        *QUIET, "motion.final_depth_mm=0.03", "mesh.size_path_mm=0.01", "mesh.size_far_mm=0.1",
        "mesh.fine_radius_mm=0.03", 'solver.analysis="quasi-static"', f"cohesive.radius_mm={rc}"])
    result = run(scene, None, log=lambda m: None)
    rows = result.rows
    first = next(r for r in rows if r["crack_damaged_depth_mm"] > 0)
    assert 0.01 < first["needle_travel_mm"] < 0.025
    assert 0.8 * te <= first["crack_damaged_depth_mm"] <= te + 1e-9  # at the layer's bottom
    reach = [r["crack_damaged_radius_mm"] for r in rows]
    assert max(reach) <= rc + 1e-9 and reach == sorted(reach)  # bounded by the strip; damage does not heal
    assert max(reach) > 0.5 * rc  # it spread sideways, well beyond the tip's 20 um
    assert "crack_at_cohesive_edge" in result.events_by_name
