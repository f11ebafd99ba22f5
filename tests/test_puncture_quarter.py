"""Puncture in 3D on the quarter model as the demo runs it (demos/puncture_quarter.toml: crack on x = 0 in a 100 um
strip, 4 x penalty, hybrid analysis whose epidermis snap is crossed by dynamic relaxation), through the snap to
100 um of travel, on two coarse meshes so the suite stays fast (h = 20 and 15 um at the path within 30 um of it; the
fine check, to the demo's 12 um, is ``benchmarks/puncture.py quarter``).

Physics checked: the force rises while the epidermis bends over the dermis and then falls at once by more than half
(the crack snaps open through the epidermis and the tip sits between its faces: the 3D puncture); the peak force
and the travel at that first force drop are mesh-objective (< 5 % between the meshes); the work balances before the
snap (to 1 % of the work done up to it), and across it energy only leaves the model (the relaxation removes the
snap's kinetic energy)."""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import run_once

SCENE = Path(__file__).resolve().parent.parent / "demos" / "puncture_quarter.toml"
COARSE = ["output.xdmf=false", "output.render=false", "output.plots=false", "motion.final_depth_mm=0.1",
          "mesh.fine_radius_mm=0.03", "mesh.size_far_mm=0.1"]
REFINE = (0.6, 0.8)  # mesh.refine: h = 20 and 15 um at the path (the demo's 12 um / refine)


def _run(refine: float):
    return run_once(SCENE, COARSE + [f"mesh.refine={refine}"])


@pytest.fixture(params=REFINE, ids=[f"h{12 / f:g}um" for f in REFINE])
def punctured(request):
    return _run(request.param)


def test_the_epidermis_snaps_open_under_the_needle(punctured):
    scene, result = punctured
    ev = result.events_by_name
    peak, drop = ev["peak_force"], ev["first_force_drop"]
    t_epi = scene.skin.layers[0].thickness_mm
    assert t_epi < peak.needle_travel_mm < drop.needle_travel_mm  # the layer bends well past its thickness first
    assert drop.reaction_force_N < 0.5 * peak.reaction_force_N  # at once: one step (a snap), not a gradual fall
    after = [r for r in result.rows if r["time_s"] >= drop.time_s]
    assert all(r["crack_through_mm"] >= t_epi for r in after)  # cracked through the layer on the needle's path
    assert max(r["reaction_force_N"] for r in after) < 0.5 * peak.reaction_force_N  # and it stays punctured
    assert "dermis_entry" in ev and result.rows[-1]["tip_layer"] == "dermis"


def test_energy_balance_through_the_snap(punctured):
    _, result = punctured
    drop = result.events_by_name["first_force_drop"]
    before = [r for r in result.rows if r["time_s"] < drop.time_s]
    work = before[-1]["external_work_mJ"]  # done up to the snap
    assert all(abs(r["energy_residual_mJ"]) < 0.01 * work for r in before)
    for r in result.rows:  # removed (the snap's kinetic energy), never created
        assert r["energy_residual_mJ"] > -0.02 * r["external_work_mJ"]
    assert result.rows[-1]["energy_residual_mJ"] > 0.05 * result.rows[-1]["external_work_mJ"]  # a snap, released


def test_mesh_objectivity():
    """Peak force and the travel at the first force drop of the two meshes within 5 %."""
    coarse, fine = (_run(f)[1].events_by_name for f in REFINE)
    assert fine["peak_force"].reaction_force_N == pytest.approx(coarse["peak_force"].reaction_force_N, rel=0.05)
    assert fine["first_force_drop"].needle_travel_mm == pytest.approx(coarse["first_force_drop"].needle_travel_mm,
                                                                       rel=0.05)
