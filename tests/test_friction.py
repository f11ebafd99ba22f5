"""Coulomb friction (skinfem.friction) on a case with an independent answer: a block squeezed against the needle's
straight shaft, which then slides down along it.

The block (plane strain, or a ring around the shaft in axisymmetry) is pushed onto the shaft by its clamped outer
face; the needle then moves down. Once the whole face slides, equilibrium of the block alone says that the clamped
face carries the friction: its axial reaction (from the bulk stresses) equals the axial friction force on the
needle, and that equals mu x the normal contact force (Coulomb). In steady sliding the needle's work per travel goes
into friction: work = frictional dissipation + change of stored energy.
"""

import math
from pathlib import Path

import dolfinx
import dolfinx.fem.petsc
import numpy as np
import pytest
import ufl
from mpi4py import MPI

from skinfem import ogden
from skinfem.assembly import assemble_scalar, assemble_vector
from skinfem.contact import PenaltyContact
from skinfem.friction import CoulombFriction
from skinfem.kinematics import Kinematics
from skinfem.needle import Frustum
from skinfem.scene import load_scene
from skinfem.simulation import run
from skinfem.solver import NonlinearSolver

A, L, H = 0.05, 0.1, 0.1  # shaft radius, block width and height (mm)
MU_F, SQUEEZE, TRAVEL, STEPS = 0.3, 0.002, 0.02, 20  # friction coefficient, squeeze (mm), needle travel (mm)
EPS = 1e-5  # the stick's elastic slip (mm): 1 % of a step's slip
DEEP = Path(__file__).resolve().parent.parent / "demos" / "deep_insertion_plane_strain.toml"


def slide(kind: str, travel: float = TRAVEL, steps: int = STEPS, hold: int = 0):
    """Rows (travel, friction, normal, ...) of the squeeze, of the needle's ``steps`` down to ``travel`` (mm) and of
    ``hold`` steps more with the needle held there."""
    msh = dolfinx.mesh.create_rectangle(MPI.COMM_WORLD, [[A, -H], [A + L, 0.0]], [8, 8],
                                        dolfinx.mesh.CellType.triangle)
    V = dolfinx.fem.functionspace(msh, ("Lagrange", 2, (2,)))
    u = dolfinx.fem.Function(V)
    kin = Kinematics(kind, ufl.SpatialCoordinate(msh))
    weight = kin.weight()
    tip = dolfinx.fem.Constant(msh, -0.5)  # the tip far below: the block faces the straight shaft x = A
    contact = PenaltyContact(Frustum(A, A, 1.0), kind, 1e4, tip)
    fdim = msh.topology.dim - 1
    left = dolfinx.mesh.locate_entities_boundary(msh, fdim, lambda x: np.isclose(x[0], A))
    right = dolfinx.mesh.locate_entities_boundary(msh, fdim, lambda x: np.isclose(x[0], A + L))
    tags = dolfinx.mesh.meshtags(msh, fdim, left, np.full(left.size, 1, dtype=np.int32))
    ds = ufl.Measure("ds", domain=msh, subdomain_data=tags, metadata={"quadrature_degree": 6})(1)
    surface = lambda density: density * weight * ds  # noqa: E731
    friction = CoulombFriction(contact, MU_F, EPS, V, kin.position, surface, axis=1, reach_mm=L / 8)

    F = kin.F(u)
    W_iso, U = ogden.split_energy(F, [0.1], [2.0], 2.0)
    dx = ufl.dx(metadata={"quadrature_degree": 4})
    elastic = (W_iso + U) * weight * dx
    penalty = contact.energy_density(kin.position(u)) * weight * ds
    v = ufl.TestFunction(V)
    f_int = ufl.derivative(elastic, u, v)
    R = f_int + ufl.derivative(penalty, u, v) + friction.virtual_work(u, v)
    Vx, _ = V.sub(0).collapse()
    ux = dolfinx.fem.Function(Vx)
    dofs_x = dolfinx.fem.locate_dofs_topological((V.sub(0), Vx), fdim, right)
    dofs_z = dolfinx.fem.locate_dofs_topological(V.sub(1), fdim, right)
    bcs = [dolfinx.fem.dirichletbc(ux, dofs_x, V.sub(0)),
           dolfinx.fem.dirichletbc(dolfinx.default_scalar_type(0.0), dofs_z, V.sub(1))]
    solver = NonlinearSolver(R, ufl.derivative(R, u, ufl.TrialFunction(V)), u, bcs, {"pc_type": "lu"},
                             rtol=1e-10, atol=1e-12)

    normal = dolfinx.fem.form(surface(contact.needle_force_density(kin.position(u), 0)))
    forms = {name: dolfinx.fem.form(f) for name, f in (("elastic", elastic), ("penalty", penalty))}
    f_vec = dolfinx.fem.petsc.create_vector(dolfinx.fem.form(f_int))
    f_form = dolfinx.fem.form(f_int)
    nown = V.dofmap.index_map.size_local * V.dofmap.index_map_bs
    z_dofs = dofs_z[dofs_z < nown]

    def reaction_z() -> float:
        assemble_vector(f_vec, f_form)
        return msh.comm.allreduce(float(f_vec.array_r[z_dofs].sum()), op=MPI.SUM)

    def step(travel: float, squeezed: float):
        friction.start_step()
        tip.value = -0.5 - travel
        ux.x.array[:] = -squeezed
        solver.solve()
        row = dict(travel=travel, friction=friction.force(u), normal=-assemble_scalar(normal),
                   support=reaction_z(), **{k: assemble_scalar(f) for k, f in forms.items()})
        friction.update(u)
        row["dissipated"] = friction.dissipated
        return row

    for i in range(1, 5):  # squeeze the block onto the shaft
        row = step(0.0, SQUEEZE * i / 4)
    rows = [row] + [step(travel * i / steps, SQUEEZE) for i in range(1, steps + 1)]
    rows += [step(travel, SQUEEZE) for _ in range(hold)]
    solver.destroy()
    return rows


@pytest.mark.parametrize("kind", ["plane-strain", "axisymmetric"])
def test_sliding_block_carries_coulomb_friction(kind):
    rows = slide(kind)
    last = rows[-1]
    assert last["normal"] > 0.0
    # sliding: the friction is mu x the normal force, and the clamped face carries it (equilibrium of the block:
    # the bulk stresses against the needle's friction)
    # the return map's sliding traction is mu p at every point, so both hold to the solver's tolerance
    assert last["friction"] == pytest.approx(MU_F * last["normal"], rel=1e-9)
    assert abs(last["support"]) == pytest.approx(last["friction"], rel=1e-9)
    # the needle's first steps only shear the block (stick): less than mu N
    assert rows[1]["friction"] < 0.9 * MU_F * rows[1]["normal"]
    # energy: the needle's work over the travel = frictional dissipation + change of stored energy
    work = sum(0.5 * (a["friction"] + b["friction"]) * (b["travel"] - a["travel"]) for a, b in zip(rows, rows[1:]))
    stored = (last["elastic"] + last["penalty"]) - (rows[0]["elastic"] + rows[0]["penalty"])
    dissipated = last["dissipated"] - rows[0]["dissipated"]
    assert dissipated > 0.5 * work
    assert work == pytest.approx(dissipated + stored, rel=0.005)
    # and the sliding block dissipates mu N per unit slip: most of the travel is slip
    assert dissipated == pytest.approx(MU_F * last["normal"] * TRAVEL, rel=0.25)
    assert math.isfinite(work)


def test_stick_carries_its_traction_from_step_to_step():
    """A small travel leaves the face stuck, carrying part of mu N. Held there, the stick keeps its traction (the
    return map keeps the elastic slip; a law that restarts each step's slip from zero lets it creep by about
    eps T / (mu p) a step, 0.3 % of the force here), and the force at the end of the travel does not depend on how
    many steps reached it."""
    travel, hold = 0.0005, 8
    coarse = slide("plane-strain", travel, 5, hold)
    fine = slide("plane-strain", travel, 10)
    end, held = coarse[5], coarse[-1]
    assert 0.05 < end["friction"] / (MU_F * end["normal"]) < 0.5  # stuck, partly mobilised
    assert held["friction"] == pytest.approx(end["friction"], rel=2e-3)
    assert fine[-1]["friction"] == pytest.approx(end["friction"], rel=5e-4)


def test_friction_on_a_tented_skin_does_not_depend_on_the_step():
    """The deep plane-strain scene before its first erosion: the blade tents the skin and the skin slides and sticks
    along its flanks, with contact zones whose edges move. The friction force at 80 um of travel is the same with
    the largest step halved (a law that forgot the stick at zero-pressure nodes lost 7 % here, 4 to 2 um)."""
    base = ["mesh.size_path_mm=0.012", 'cohesive.core_criterion="nonlocal"', "motion.final_depth_mm=0.08",
            "output.xdmf=false", "output.plots=false", "output.render=false"]
    forces = []
    for step in (0.004, 0.002):
        result = run(load_scene(DEEP, base + [f"solver.max_travel_per_step_mm={step}"]), None,
                     log=lambda msg: None)
        last = result.rows[-1]
        assert last["needle_travel_mm"] == pytest.approx(0.08)
        assert last["crack_through_mm"] == 0.0  # not cut yet
        forces.append((last["friction_force_N"], last["reaction_force_N"]))
    (f4, total4), (f2, total2) = forces
    assert 0.05 * total4 < f4  # friction is a share of the force
    assert f2 == pytest.approx(f4, rel=0.01)
    assert total2 == pytest.approx(total4, rel=0.002)
