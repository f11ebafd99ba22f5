"""The axisymmetric puncture model: the cohesive cylinder's core consumed where its strain energy density reaches
2 Gc / Rc (skinfem.erosion), on the paper's scene with a coarse mesh.

Physics checked: until the first cell erodes the model is the intact skin (the same force history as without
fracture, within the Newton tolerance: the living-cell and hole-surface terms add nothing); erosion starts at the
surface under the tip and the hole grows down the axis from there, within the core; the needle force falls as the
core under the tip is consumed; the eroded energy only grows, and no energy is created (work >= stored + eroded).
Griffith's criterion (the front eroded on trial, kept when the potential it releases pays for the crack area): it
erodes no later than the local one (removing cells at fixed needle releases at least their own energy), and as it
counts the whole released energy as dissipated, the energy balance of its quasi-static run closes. The nonlocal
criterion (the loading averaged over a material length): the plane-strain strip's first erosion does not move with
the mesh, where the local criterion's does; in the 3D quarter model the averaged loading is the axisymmetric one's
and the first erosion comes at the same travel."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from conftest import run_once

from skinfem import physics
from skinfem.stepping import EVENT_BAND

SCENE = Path(__file__).resolve().parent.parent / "demos" / "paper.toml"
COARSE = ['solver.analysis="hybrid"', 'solver.snap="dynamic-relaxation"', "solver.dt_max_s=0.02",
          "solver.dt_initial_s=0.01", "mesh.size_path_mm=0.01", "output.xdmf=false", "output.render=false",
          "output.plots=false"]


def _run(erosion: bool, depth: float, criterion: str = "local"):
    return run_once(SCENE, COARSE + [f"cohesive.enabled={str(erosion).lower()}", f"motion.final_depth_mm={depth}",
                                     f'cohesive.core_criterion="{criterion}"'])


def _strip(criterion: str, depth: float, h: float = 0.01):
    """The plane-strain strip consumed at Gc = 0.5 J/m^2 by ``criterion``, ``h`` (mm) at the path, to ``depth``
    (mm): one override list for every test, so a worker runs each variant once."""
    return run_once(SCENE, COARSE + ["cohesive.enabled=true", 'skin.model="plane-strain"',
                                     'cohesive.mechanism="consumed-core"', f"motion.final_depth_mm={depth}",
                                     "cohesive.shear_toughness_J_per_m2=0.5", f'cohesive.core_criterion="{criterion}"',
                                     f"mesh.size_path_mm={h}"])


def _consumed_within_the_core(scene, rows: list[dict]) -> None:
    """Each row of an eroding run: the hole open from the surface, down the path to within 2 elements of its
    deepest eroded cell; nothing eroded outside the core; no energy created (work >= stored + eroded)."""
    h = scene.mesh.h_path
    for r in rows:
        assert r["crack_failed_depth_mm"] - 2.0 * h <= r["crack_through_mm"] <= r["crack_failed_depth_mm"] + 1e-12
        assert r["crack_damaged_radius_mm"] <= scene.cohesive.radius_mm + 1e-12
        stored = r["elastic_energy_mJ"] + r["contact_energy_mJ"] + r["eroded_energy_mJ"]
        assert r["external_work_mJ"] >= stored - 1e-3 * abs(r["external_work_mJ"])


def test_intact_until_the_first_cell_erodes():
    _, intact = _run(False, 0.08)
    _, eroding = _run(True, 0.095)
    before = [r for r in eroding.rows if r["eroded_energy_mJ"] == 0.0 and r["crack_failed_depth_mm"] == 0.0]
    assert len(before) >= 10
    for a, b in zip(intact.rows, before):
        assert a["time_s"] == b["time_s"]
        # within the Newton tolerance (the residuals differ in rounding, so the iterates do)
        assert math.isclose(a["reaction_force_N"], b["reaction_force_N"], rel_tol=1e-5)
        assert math.isclose(a["elastic_energy_mJ"], b["elastic_energy_mJ"], rel_tol=1e-5)


def test_the_core_is_consumed_from_the_surface_down():
    scene, result = _run(True, 0.095)
    rows = result.rows
    first = next(i for i, r in enumerate(rows) if r["crack_failed_depth_mm"] > 0.0)
    h = scene.mesh.h_path
    for r in rows[first:]:  # a hole open from the surface: down the axis to within 2 elements of its deepest cell
        assert r["crack_failed_depth_mm"] - 2.0 * h <= r["crack_through_mm"] <= r["crack_failed_depth_mm"] + 1e-12
    through = [r["crack_through_mm"] for r in rows[first:]]
    assert through[-1] > 2.0 * h and all(b >= a for a, b in zip(through, through[1:]))
    assert rows[-1]["crack_damaged_radius_mm"] <= scene.cohesive.radius_mm + 1e-12  # only the core erodes
    peak = max(r["reaction_force_N"] for r in rows)
    assert rows[-1]["reaction_force_N"] < 0.9 * peak  # the consumed core no longer carries the tip


def test_the_front_loading_rises_to_one_and_no_accepted_state_is_past_it():
    """The front's loading (largest W / W_c over its cells) rises with the indentation while the core is intact; the
    local criterion erodes every front cell that reaches 1 (within the step that takes it there: the hybrid
    stepper settles the erosion before it accepts), so no accepted state holds a front past 1 unless the next step
    erodes it."""
    _, result = _run(True, 0.095)
    rows = result.rows
    loading = [r["core_front_loading"] for r in rows]
    assert all(math.isfinite(x) and x >= 0.0 for x in loading)
    first = next(i for i, r in enumerate(rows) if r["eroded_energy_mJ"] > 0.0)
    assert first >= 5 and all(b > a for a, b in zip(loading[1:first], loading[2:first]))
    assert 0.5 < loading[first - 1] < 1.0
    for a, b in zip(rows, rows[1:]):
        assert a["core_front_loading"] < 1.0 or b["eroded_energy_mJ"] > a["eroded_energy_mJ"]


def _onset(rows: list[dict]) -> tuple[float, float, float]:
    """(travel (um), force (N), loading) of the first row whose front loading is >= 1, before any erosion."""
    r = next(r for r in rows if r["core_front_loading"] >= 1.0)
    assert r["eroded_energy_mJ"] == 0.0
    return 1e3 * r["needle_travel_mm"], r["reaction_force_N"], r["core_front_loading"]


def test_a_located_onset_is_the_fine_steps_breakthrough():
    """The breakthrough force, the force at which the front's first cell reaches its criterion, with steps of 7.2 um
    of travel: with the onset located (solver.locate_erosion = 'first') the step that reaches it is taken again
    shorter and ends with the front's loading in its band, and its force is the one steps eight times finer give,
    interpolated to the loading 1 (within 1 %); without, it is that of the step that passes it, several per cent
    higher. Generalized-alpha with rho_inf = 0, so the row's state is the step's end, where the criterion is
    checked."""
    common = [*COARSE[3:], "cohesive.enabled=true", 'solver.analysis="dynamic"', "solver.rho_infinity=0"]
    _, fine = run_once(SCENE, [*common, "solver.dt_max_s=0.0025", "motion.final_depth_mm=0.0747"])
    rows = fine.rows
    k = next(i for i, r in enumerate(rows) if r["core_front_loading"] >= 1.0)  # the fine steps' onset, interpolated
    (f0, l0), (f1, l1) = ((rows[i]["reaction_force_N"], rows[i]["core_front_loading"]) for i in (k - 1, k))
    reference = f0 + (f1 - f0) * (1.0 - l0) / (l1 - l0)
    assert l1 - l0 < 0.05  # fine steps: within 5 % of the loading
    _, coarse = run_once(SCENE, [*common, "solver.dt_max_s=0.02", "motion.final_depth_mm=0.0775"])
    _, located = run_once(SCENE, [*common, "solver.dt_max_s=0.02", "motion.final_depth_mm=0.0775",
                                  'solver.locate_erosion="first"'])
    _, force, loading = _onset(located.rows)
    assert 1.0 <= loading <= (1.0 + EVENT_BAND) ** 2 + 1e-12
    assert force == pytest.approx(reference, rel=0.01)
    _, passed, overshoot = _onset(coarse.rows)
    assert overshoot > 1.05 and passed > 1.03 * reference


def test_eroded_energy_and_balance():
    scene, result = _run(True, 0.095)
    rows = result.rows
    # 2 Gc / Rc with the paper's mode II toughness, 33.664 J/m^2 = 0.033664 N/mm, and Rc = 25 um: 2.69 MPa
    assert math.isclose(physics.erosion_energy_density(scene, "epidermis"), 2 * 33.664e-3 / 0.025)
    eroded = [r["eroded_energy_mJ"] for r in rows]
    assert eroded[-1] > 0.0 and all(b >= a for a, b in zip(eroded, eroded[1:]))  # dissipated for good
    for r in rows:  # the rest's released energy is lost in the quasi-static steps, never created
        stored = r["elastic_energy_mJ"] + r["contact_energy_mJ"] + r["eroded_energy_mJ"]
        assert r["external_work_mJ"] >= stored - 1e-3 * abs(r["external_work_mJ"])


def test_griffith_erodes_no_later_and_its_energy_balance_closes():
    scene, local = _run(True, 0.095)
    _, griffith = _run(True, 0.06, "griffith")
    first = lambda rows: next(r["needle_travel_mm"] for r in rows if r["eroded_energy_mJ"] > 0.0)  # noqa: E731
    assert first(griffith.rows) <= first(local.rows)
    rows = griffith.rows
    assert rows[-1]["crack_through_mm"] > 0.0 and rows[-1]["crack_damaged_radius_mm"] <= scene.cohesive.radius_mm
    assert rows[-1]["eroded_energy_mJ"] > 0.0
    for r in rows:  # work = stored + contact + released (quasi-static steps: the trapezoidal rule's error only)
        stored = r["elastic_energy_mJ"] + r["contact_energy_mJ"] + r["eroded_energy_mJ"]
        assert abs(r["external_work_mJ"] - stored) <= 0.01 * rows[-1]["external_work_mJ"]


@pytest.mark.parametrize("criterion", ["local", "nonlocal"])
def test_plane_strain_strip_is_consumed_from_the_surface_down_within_it(criterion):
    """``cohesive.mechanism = 'consumed-core'`` in plane strain: no crack line, the strip |x| < Rc erodes at
    W_c = Gc / Rc (one wall per slab of the half model, half the axisymmetric core's 2 Gc / Rc), from the surface
    down the symmetry line and never outside the strip; no energy is created; no accepted state holds a front
    loading past 1 unless the next step erodes. A toughness low enough (0.5 J/m^2) for the paper's epidermis to
    reach it under the blade within 70 um. The same with the nonlocal criterion (the loading averaged over
    l = Rc / 2)."""
    scene, result = _strip(criterion, 0.07)
    assert math.isclose(physics.erosion_energy_density(scene, "epidermis"), 0.5e-3 / 0.025)
    assert scene.consumes_core and math.isnan(result.rows[-1]["crack_lead_mm"])  # no crack line to lead
    rows = result.rows
    for a, b in zip(rows, rows[1:]):
        assert a["core_front_loading"] < 1.0 or b["eroded_energy_mJ"] > a["eroded_energy_mJ"]
    first = next(i for i, r in enumerate(rows) if r["crack_failed_depth_mm"] > 0.0)
    h = scene.mesh.h_path
    _consumed_within_the_core(scene, rows[first:])
    for r in rows[first:]:
        assert r["crack_area_mm2"] >= 2.0 * r["crack_through_mm"]  # the blade's hole has two walls (mm^2 per mm)
    assert rows[-1]["crack_through_mm"] > 2.0 * h


def _strip_onset(criterion: str, h: float, depth: float) -> tuple[float, float, float]:
    """The plane-strain strip's first erosion (travel (mm), force (N)) and the travel of one step (mm), in a run to
    ``depth`` (mm)."""
    _, result = _strip(criterion, depth, h)
    rows = result.rows
    i = next((i for i, r in enumerate(rows) if r["crack_failed_depth_mm"] > 0.0), None)
    assert i is not None, f"{criterion}, h = {h} mm: nothing eroded to {depth} mm of travel"
    return rows[i]["needle_travel_mm"], rows[i]["reaction_force_N"], rows[i]["needle_travel_mm"] - rows[i - 1][
        "needle_travel_mm"]


def test_the_nonlocal_strip_starts_to_erode_where_the_mesh_does_not_say():
    """Under a rounded edge the strain energy density peaks at the contact, and a finer mesh holds a higher peak
    in the front cell: the local criterion's first erosion comes more than 10 % earlier on 7 than on 10 um cells.
    The nonlocal criterion averages the loading over l = Rc / 2 = 12.5 um, a length of the material: its first
    erosion is within one step of travel and 5 % of force on the two meshes."""
    # (h, depth): the coarse runs are the test's above, the fine ones stop a few steps past their first erosion
    local = [_strip_onset("local", h, depth) for h, depth in [(0.01, 0.07), (0.007, 0.03)]]
    averaged = [_strip_onset("nonlocal", h, depth) for h, depth in [(0.01, 0.07), (0.007, 0.046)]]
    assert local[1][0] < 0.9 * local[0][0]
    (x1, f1, step), (x2, f2, _) = averaged
    assert abs(x2 - x1) <= step + 1e-9
    assert abs(f2 - f1) <= 0.05 * max(f1, f2)


def test_the_nodes_only_eroded_cells_hold_are_not_the_surface():
    """An eroded cell's nodes that no living cell holds are kept by a weak spring only and drift (in a dynamic run
    they coasted 80 um down): the deformed surface and the material under the tip are read from living cells."""
    from mpi4py import MPI

    from skinfem import mesh as meshing
    from skinfem.problem import Problem
    from skinfem.scene import load_scene

    scene = load_scene(SCENE, COARSE + ["cohesive.enabled=true"])
    problem = Problem(scene, meshing.build(scene, MPI.COMM_WORLD))
    u, e = problem.u, problem.erosion
    assert abs(problem.nodes.surface_and_tip(u)[0]) < 1e-12  # undeformed: the surface beside the needle is at z = 0
    e._set_alive(e.core[e._front()], 0.0)  # the core's top row eroded
    drifting = ~problem.nodes.held()
    assert drifting.any()
    u.x.array.reshape(-1, problem.gdim)[drifting, -1] = -0.08
    rim, below = problem.nodes.surface_and_tip(u)
    assert abs(rim) < 1e-12 and below > 0.0  # the hole's rim, and the floor of living cells under the tip


@pytest.mark.parametrize("model", ["axisymmetric", "quarter"])
def test_the_needle_touches_each_face_next_to_the_hole_once(model):
    """The contact on the hole is integrated one-sided, each face from one of its cells with the weight its two
    cells' ``near`` give it: it equals the interior-facet integral over the same faces weighted by max(near+, near-)
    (the formulation it replaced), in the needle's energy and in the touched area, with three rows of the core
    eroded and the needle overlapping the hole's walls and floor."""
    import dolfinx
    import numpy as np
    import ufl
    from mpi4py import MPI

    from skinfem import mesh as meshing
    from skinfem.assembly import assemble_scalar
    from skinfem.problem import Problem
    from skinfem.scene import load_scene

    extra = ['cohesive.mechanism="consumed-core"', "mesh.size_far_mm=0.1", "mesh.fine_radius_mm=0.04"]
    scene = load_scene(SCENE, COARSE + ["cohesive.enabled=true", f'skin.model="{model}"']
                       + (extra if model == "quarter" else []))
    problem = Problem(scene, meshing.build(scene, MPI.COMM_WORLD))
    e, msh = problem.erosion, problem.model.mesh
    for _ in range(3):
        e._set_alive(e.core[e._front()], 0.0)
    problem.set_time(0.2)  # 70 um of travel: the needle overlaps the faces of the eroded rows' neighbours
    rim = np.union1d(e.core, e._neighbours[e.core][e._exists[e.core]])
    faces = np.unique(e._c2f[rim].ravel()).astype(np.int32)
    tags = dolfinx.mesh.meshtags(msh, msh.topology.dim - 1, faces, np.ones(faces.size, dtype=np.int32))
    dS = ufl.Measure("dS", domain=msh, subdomain_data=tags, metadata={"quadrature_degree": 6})(1)
    weight = ufl.max_value(e.near("+"), e.near("-"))
    density = problem.contact.energy_density(problem.kin.position(problem.u)) * problem.w
    for f in (density, ufl.as_ufl(problem.w)):
        two_sided = assemble_scalar(dolfinx.fem.form(weight * f("+") * dS))
        one_sided = assemble_scalar(dolfinx.fem.form(e.touching(f, problem.ds_touch)))
        assert two_sided > 0.0
        assert one_sided == pytest.approx(two_sided, rel=1e-12)


def test_the_3d_quarter_core_erodes_as_the_axisymmetric_one():
    """``cohesive.mechanism = 'consumed-core'`` in the 3D quarter model erodes the cylinder's core at the same
    2 Gc / Rc as the axisymmetric model: with a toughness low enough (2 J/m^2) for the paper's epidermis to reach it
    within 8 um, the two models agree before it (3 %, their known mesh difference), erode first at the same step
    and by the same energy (within 10 %), the hole from the surface down within the core; no energy is created."""
    common = COARSE + ["cohesive.enabled=true", "cohesive.shear_toughness_J_per_m2=2.0",
                       "motion.final_depth_mm=0.014"]
    _, axi = run_once(SCENE, common)
    scene, quarter = run_once(SCENE, common + ['skin.model="quarter"', 'cohesive.mechanism="consumed-core"',
                                               "mesh.size_far_mm=0.1", "mesh.fine_radius_mm=0.04"])
    assert math.isclose(physics.erosion_energy_density(scene, "epidermis"), 2 * 2e-3 / 0.025)
    first = [next(i for i, r in enumerate(run.rows) if r["eroded_energy_mJ"] > 0.0) for run in (axi, quarter)]
    assert first[0] == first[1]
    a, q = axi.rows[first[0]], quarter.rows[first[1]]
    assert q["needle_travel_mm"] == pytest.approx(a["needle_travel_mm"], rel=1e-9)
    assert q["eroded_energy_mJ"] == pytest.approx(a["eroded_energy_mJ"], rel=0.10)
    for ra, rq in zip(axi.rows[: first[0]], quarter.rows):
        if ra["needle_travel_mm"] >= 0.001:
            assert rq["reaction_force_N"] == pytest.approx(ra["reaction_force_N"], rel=0.03)
    _consumed_within_the_core(scene, quarter.rows[first[1]:])
    assert quarter.rows[-1]["crack_through_mm"] > scene.mesh.h_path


def test_the_3d_quarter_nonlocal_core_erodes_as_the_axisymmetric_one():
    """The nonlocal criterion in the 3D quarter model (its average over the quarter's living skin, zero flux on the
    symmetry planes as on every boundary) against the axisymmetric one on the same scene: the averaged front
    loading at the travels both step paths reach before the first erosion within 5 % (the two models' forces differ
    by 3 % at this mesh), the first erosion at the same travel, the hole from the surface down within the core; no
    energy is created."""
    common = COARSE + ["cohesive.enabled=true", "cohesive.shear_toughness_J_per_m2=2.0",
                       'cohesive.core_criterion="nonlocal"', "motion.final_depth_mm=0.02"]
    _, axi = run_once(SCENE, common)
    scene, quarter = run_once(SCENE, common + ['skin.model="quarter"', 'cohesive.mechanism="consumed-core"',
                                               "mesh.size_far_mm=0.1", "mesh.fine_radius_mm=0.04"])
    first = [next(i for i, r in enumerate(run.rows) if r["eroded_energy_mJ"] > 0.0) for run in (axi, quarter)]
    onset = [run.rows[i]["needle_travel_mm"] for run, i in zip((axi, quarter), first)]
    assert onset[1] == pytest.approx(onset[0], rel=1e-9)  # the two step paths differ, and meet there
    loading = {round(r["needle_travel_mm"], 9): r["core_front_loading"] for r in axi.rows[: first[0]]}
    compared = [(loading[t], r["core_front_loading"]) for r in quarter.rows[: first[1]]
                if (t := round(r["needle_travel_mm"], 9)) in loading and t >= 0.003]
    assert len(compared) >= 3
    for a, q in compared:
        assert q == pytest.approx(a, rel=0.05)
    assert max(a for a, _ in compared) > 0.5  # compared where the loading is on its way to 1
    for run, i in zip((axi, quarter), first):  # nothing went before its loading reached 1
        assert run.rows[i - 1]["core_front_loading"] < 1.0
    _consumed_within_the_core(scene, quarter.rows[first[1]:])


def test_a_fragment_cut_loose_erodes_with_the_front():
    """Cells of the core that no chain of living cells joins to the skin once a front goes are fragments: a cup
    of cells going (a ring round the axis from the surface down to D, closed by a band below it) cuts loose the
    cells inside it, exactly those; the ring alone, still joined below, cuts nothing loose."""
    from dolfinx.mesh import compute_midpoints

    from skinfem import mesh as meshing
    from skinfem.problem import Problem
    from skinfem.scene import load_scene

    scene = load_scene(SCENE, COARSE + ["cohesive.enabled=true"])
    problem = Problem(scene, meshing.build(scene))
    e = problem.erosion
    h = scene.mesh.h_path
    mid = compute_midpoints(problem.model.mesh, problem.gdim, e.core)
    r, depth = mid[:, 0], -mid[:, 1]
    D, r1 = 3.0 * h, 0.6 * h
    ring = (depth < D) & (r > r1)
    band = (depth >= D) & (depth < D + 2.5 * h)
    inside = (depth < D) & (r <= r1)
    assert inside.sum() >= 2
    assert set(e._fragments(e.core[ring | band]).tolist()) == set(e.core[inside].tolist())
    assert e._fragments(e.core[ring]).size == 0
