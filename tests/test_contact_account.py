"""The augmented Lagrangian's contact in the energy audit while a needle cuts (skinfem.quantities.ContactAccount).

Physics checked: a contact held near its impenetrable limit (Uzawa's passes within a step to the penetration
tolerance) stores no energy, so the work done into it over a run is a vanishing share of the needle's work, however
the steps' multipliers moved. The plane-strain deep demo (a blade into the forearm skin, its consumed strip cut
row by row, friction 0.3) on a coarse path mesh to 300 um of travel, where the rows go with passes in the same
steps: the contact holds less than 1 % of the work at the end (the trapezoid of the contact's nodal forces between a
step's ends, the account before 2026-12-22, put 6.8 % there) and less than 2 % at every row on the way (1.2 % at
most, in the first erosion's snap), while the audit's other terms keep their meaning at every row: friction's
dissipation and the eroded energy never fall and end positive, the residual (the integrator's damping of the rows'
snaps) stays positive and below the work."""

from __future__ import annotations

from pathlib import Path

from conftest import run_once

DEMO = Path(__file__).resolve().parent.parent / "demos" / "deep_insertion_plane_strain.toml"


def test_the_cutting_needle_leaves_almost_nothing_in_the_augmented_contact():
    scene, result = run_once(DEMO, ["mesh.size_path_mm=0.016", "motion.final_depth_mm=0.3", "output.xdmf=false",
                                    "output.render=false", "output.plots=false"])
    assert scene.contact.enforcement == "augmented-lagrangian"
    rows = result.rows
    last = rows[-1]
    work = last["external_work_mJ"]
    assert last["crack_through_mm"] > 0.1  # the strip is being consumed
    assert sum(1 for a, b in zip(rows, rows[1:]) if b["eroded_energy_mJ"] > a["eroded_energy_mJ"]) > 10
    assert abs(last["contact_energy_mJ"]) < 0.01 * work
    assert last["friction_dissipation_mJ"] > 0.0 and last["eroded_energy_mJ"] > 0.0
    assert 0.0 < last["energy_residual_mJ"] < work
    for a, b in zip(rows, rows[1:]):
        for dissipated in ("friction_dissipation_mJ", "eroded_energy_mJ"):
            assert b[dissipated] >= a[dissipated], (dissipated, b["needle_travel_mm"])
    for r in rows:
        if r["needle_travel_mm"] > 0.01:  # past the first steps, where the work is still near zero
            assert abs(r["contact_energy_mJ"]) < 0.02 * r["external_work_mJ"], r["needle_travel_mm"]
            assert 0.0 < r["energy_residual_mJ"] < r["external_work_mJ"], r["needle_travel_mm"]
