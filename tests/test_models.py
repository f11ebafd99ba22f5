"""The same indentation in different models: the axisymmetric 2D model and the 3D quarter model agree (3 %)."""

from __future__ import annotations

import pytest

from skinfem.scene import load_scene
from skinfem.simulation import run

COMMON = ["motion.final_depth_mm=0.01", "mesh.size_path_mm=0.005", "mesh.fine_radius_mm=0.03",
          "solver.dt_initial_s=0.03", "solver.dt_max_s=0.03", "output.render=false", "output.xdmf=false",
          "output.plots=false"]


def test_axisymmetric_and_quarter_agree():
    """The paper's two-layer skin and rounded tip, indented 10 um: whole-needle forces within 3 % at each step."""
    rows = {kind: run(load_scene(None, [f'skin.model="{kind}"', *COMMON]), None, log=lambda m: None).rows
            for kind in ("axisymmetric", "quarter")}
    assert len(rows["axisymmetric"]) == len(rows["quarter"]) >= 3
    for a, q in zip(rows["axisymmetric"], rows["quarter"]):
        assert q["needle_depth_mm"] == pytest.approx(a["needle_depth_mm"], rel=1e-12)
        assert q["reaction_force_N"] == pytest.approx(a["reaction_force_N"], rel=0.03)
        assert q["support_reaction_N"] == pytest.approx(q["reaction_force_N"], rel=1e-6)


@pytest.mark.parametrize("speed, rho_inf, stiffness_damping_s", [(0.36, 0.5, 0.0), (0.01, 0.5, 0.0), (0.01, 0.0, 0.0),
                                                                (0.36, 0.5, 1e-4)])
def test_dynamic_matches_quasi_static_at_slow_speed(speed, rho_inf, stiffness_damping_s):
    """At 0.36 and 0.01 mm/s inertia is negligible (loading time 0.1 s vs the skin's 6e-4 s lowest period): the
    generalized-alpha run's force (at the alpha-level depth) equals the quasi-static force there within 1 %, also
    with the most dissipative rho_inf = 0. The automatic choice is quasi-static. Stiffness-proportional Rayleigh
    damping of b = 1e-4 s, the deep demos' (a viscous stress b x the rate of the elastic one: about 2e-3 of it under a
    tip of 20 um at 0.36 mm/s), keeps the force within the same 1 %, and its dissipation is positive and below 1 % of
    the work."""
    import numpy as np

    base = ["motion.final_depth_mm=0.02", "output.render=false", "output.xdmf=false", "output.plots=false",
            f"motion.velocity_mm_per_s={speed}", f"solver.rho_infinity={rho_inf}"]
    auto = run(load_scene(None, base), None, log=lambda m: None)
    assert auto.regime.analysis == "quasi-static"
    qs = auto.rows
    dyn = run(load_scene(None, base + ['solver.analysis="dynamic"',
                                       f"solver.rayleigh_stiffness_s={stiffness_damping_s}"]),
              None, log=lambda m: None).rows
    damped = dyn[-1]["damping_dissipation_mJ"]
    assert (0.0 < damped < 1e-2 * dyn[-1]["external_work_mJ"]) if stiffness_damping_s else damped == 0.0
    d_qs = np.array([0.0] + [r["needle_depth_mm"] for r in qs])
    f_qs = np.array([0.0] + [r["reaction_force_N"] for r in qs])
    checked = 0
    for r in dyn:
        if r["needle_depth_mm"] > 0.005:
            assert r["reaction_force_N"] == pytest.approx(np.interp(r["needle_depth_mm"], d_qs, f_qs), rel=0.01)
            checked += 1
    assert checked >= 3


def test_half_and_quarter_agree():
    """The half model (two mirrored quarters, meshed on their own) gives the quarter's whole-needle force: the
    models differ only by their meshes (2 % at this coarse 10 um mesh)."""
    coarse = ["motion.final_depth_mm=0.008", "mesh.size_path_mm=0.01", "mesh.size_far_mm=0.1",
              "mesh.fine_radius_mm=0.03", "output.render=false", "output.xdmf=false", "output.plots=false"]
    rows = {kind: run(load_scene(None, [f'skin.model="{kind}"', *coarse]), None, log=lambda m: None).rows
            for kind in ("quarter", "half")}
    assert len(rows["quarter"]) == len(rows["half"]) >= 5
    for q, h in zip(rows["quarter"], rows["half"]):
        if q["needle_depth_mm"] > 5e-4:
            assert h["reaction_force_N"] == pytest.approx(q["reaction_force_N"], rel=0.02)
            assert h["contact_area_mm2"] == pytest.approx(q["contact_area_mm2"], rel=0.1)
