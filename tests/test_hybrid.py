"""The hybrid analysis (quasi-static steps; a snap crossed by dynamics from rest, by an overdamped implicit relaxation
or by explicit dynamic relaxation) against dynamics throughout, on the plane-strain puncture (the same mesh, past
the snap to 200 um).

Before the snap every run is in equilibrium; after it the dynamic run's ringing has decayed, so the insertion
force, the puncture travel, the force at the end and the cohesive dissipation must agree. How closely is measured,
not assumed: where the crack arrests after an unstable snap depends on the path through it (inertia overshoots, a
return to static steps or an overdamped flow stops it earlier): 2.6 % (inertia) and 4.7 % (relaxation, before its
cut-back-once rule) in the force just after the snap (165 um), 0.4 % / 0.7 % by 200 um, dissipation within 0.5 %
(2026-12-13). On another machine (2026-12-14) the same inertia crossing arrested 1.7 % lower in force than the
dynamic run (-2.2 % at 200 um, where the crack's next advance, into the dermis at 185 um, is being crossed;
dissipation +1.1 %), and with solver.atol 2e-10 instead of 1e-10, a roundoff-level change, within 0.1 % again:
the arrest after a snap has nearby states that roundoff selects between (the dynamic run gave the same digits with
either tolerance). Hence 3 % and 2 %, against the snap's 70 % force drop. The dissipation is compared at 180 um,
where the crack has arrested: over the advance into the dermis that follows, the analyses part by more (with the
2026-12-18 default quadrature, degree 2: both 2.157 uJ/mm at 185 um, at 199-200 um the dynamic run's 2.4 % below the
hybrid's; with degree 4 they agreed to 0.1 % at the end)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import plane_strain_puncture

H = 0.008  # mesh size on the path (mm): the dynamic run is test_puncture.py's at this mesh
pytestmark = pytest.mark.xdist_group("plane-strain-puncture")


def _run(analysis: str, snap: str = "inertia"):
    if analysis == "dynamic":  # the shared run: generalized-alpha throughout
        return plane_strain_puncture(H)[1]
    return plane_strain_puncture(H, f'solver.analysis="{analysis}"', f'solver.snap="{snap}"')[1]


# the default crossing in make test; the other two (about 2.5 min of one worker) in make test-all
@pytest.mark.parametrize("snap", [pytest.param("inertia", marks=pytest.mark.heavy),
                                  pytest.param("relaxation", marks=pytest.mark.heavy), "dynamic-relaxation"])
def test_hybrid_gives_the_dynamic_puncture(snap):
    dyn, hyb = _run("dynamic"), _run("hybrid", snap)
    kinds = [r["step_kind"] for r in hyb.rows]
    crossed = "dynamic" if snap == "inertia" else "relaxed"
    assert kinds[0] == "static" and crossed in kinds
    assert "static" in kinds[kinds.index(crossed):]  # back to quasi-static steps after the snap
    a, b = dyn.events_by_name, hyb.events_by_name
    assert b["insertion_force"].reaction_force_N == pytest.approx(a["insertion_force"].reaction_force_N, rel=0.02)
    assert b["epidermis_puncture"].needle_depth_mm == pytest.approx(a["epidermis_puncture"].needle_depth_mm,
                                                                    rel=0.05)
    last_b = hyb.rows[-1]
    tail = dyn.rows[-4:]  # settled (kinetic energy ~1e-11 mJ/mm) and monotone in depth
    force = np.interp(last_b["needle_depth_mm"], [r["needle_depth_mm"] for r in tail],
                      [r["reaction_force_N"] for r in tail])
    assert last_b["reaction_force_N"] == pytest.approx(force, rel=0.03)
    # the dissipation where the snap's crack has arrested, before its advance into the dermis (from 185 um)
    settled = [np.interp(0.18, [r["needle_depth_mm"] for r in x.rows], [r["cohesive_dissipation_mJ"] for r in x.rows])
               for x in (dyn, hyb)]
    assert settled[1] == pytest.approx(settled[0], rel=0.02)
    W = last_b["external_work_mJ"]
    assert (last_b["relaxed_kinetic_mJ"] > 0) if snap == "inertia" else (last_b["relaxed_kinetic_mJ"] == 0)
    assert -0.02 * W < last_b["energy_residual_mJ"] < 0.06 * W  # numerical dissipation, never a gain
