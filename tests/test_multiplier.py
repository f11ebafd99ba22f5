"""The augmented Lagrangian's runaway check (skinfem.simulation.check_multiplier): a multiplier beyond what the
skin can bear stops the run before the state is reported, naming the node; one within it passes.

The node, its lambda and its distance from the needle are set by hand, so the message's numbers are known."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

SCENE = Path(__file__).resolve().parent.parent / "demos" / "paper.toml"


@pytest.fixture(scope="module")
def problem():
    from mpi4py import MPI

    from skinfem import mesh as meshing
    from skinfem.problem import Problem
    from skinfem.scene import load_scene

    scene = load_scene(SCENE, ["mesh.size_path_mm=0.02", 'contact.enforcement="augmented-lagrangian"'])
    return Problem(scene, meshing.build(scene, MPI.COMM_WORLD))


def test_a_runaway_multiplier_stops_the_run_naming_its_node(problem):
    from skinfem.simulation import RUNAWAY, check_multiplier
    from skinfem.stepping import SteppingError

    m, u = problem.multiplier, problem.u
    bound = RUNAWAY * max(layer.bulk_modulus for layer in problem.layers)
    X = problem.nodes.X
    node = int(np.argmin(np.linalg.norm(X[:, :2] - np.array([0.0, 0.0]), axis=1)))  # the surface node on the axis
    m.field.x.array[:] = 0.0
    m.field.x.array[node] = 0.5 * bound
    check_multiplier(problem, u, 0.1, 0.01)  # within the bound: nothing said
    m.field.x.array[node] = 2.0 * bound
    with pytest.raises(SteppingError) as err:
        check_multiplier(problem, u, 0.1, 0.01)
    gap = problem.nodes.all_gaps(u)[0][node]  # the needle's initial gap above the surface
    assert err.value.t == 0.1
    text = str(err.value)
    assert f"{2.0 * bound:.3g} MPa at the node (0.0, 0.0) um of the reference" in text
    assert f"{1e3 * gap:.3g} um from the needle" in text
    m.field.x.array[:] = 0.0


def test_the_multiplier_gathers_only_where_the_contact_acts():
    """With a consumed core, a node inside the living body that is pushed into the needle (as a folded cell lets one)
    gathers no multiplier: no pressure reaches it, and what it gathered would act at once when a cell beside it goes
    (trial N's runaway). A node on the contact's surface, pushed in as far, does; once the cells above the inner node
    go, it is on the hole's floor and gathers too. A pass within a step starts only for a node the contact acts on."""
    import dolfinx
    from mpi4py import MPI

    from skinfem import mesh as meshing
    from skinfem.problem import Problem
    from skinfem.scene import load_scene

    scene = load_scene(SCENE, ["mesh.size_path_mm=0.02", 'contact.enforcement="augmented-lagrangian"',
                               "cohesive.enabled=true"])
    problem = Problem(scene, meshing.build(scene, MPI.COMM_WORLD))
    m, X = problem.multiplier, problem.nodes.X
    surface = int(np.argmin(np.linalg.norm(X - np.array([0.0, 0.0]), axis=1)))
    inner = int(np.argmin(np.linalg.norm(X - np.array([0.0, -0.06]), axis=1)))
    u = dolfinx.fem.Function(problem.V)
    uz = u.x.array.reshape(-1, 2)[:, 1]
    uz[surface], uz[inner] = 0.001, -X[inner, 1] + 0.001  # both 1 um into the needle, above the skin's top
    m.update(u)
    lam = m.state()["lambda"].x.array
    assert lam[surface] == pytest.approx(m.penalty * 0.001, rel=1e-6) and lam[inner] == 0.0
    # nor does a pass within a step start for it: the inner node alone 1 um in (past the tolerance) makes none, as
    # no pass can move it (every step of the 8 um deep demo spent all its passes on such a node, 2026-12-25); the
    # surface node as far in makes one
    inner_only = dolfinx.fem.Function(problem.V)
    inner_only.x.array.reshape(-1, 2)[inner, 1] = -X[inner, 1] + 0.001
    assert m.tolerance < 0.001 and problem.nodes.penetration(inner_only) == pytest.approx(0.001, rel=1e-6)
    m.save()
    assert not m.augment(inner_only) and m.passes == 0
    assert m.augment(u) and m.passes == 1
    m.restore()
    e = problem.erosion
    above = e.core[(e._bottom[e.core] <= -X[inner, 1] + 1e-9)]  # the core's cells above the inner node
    e._set_alive(above, 0.0)
    m.update(u)
    assert m.state()["lambda"].x.array[inner] == pytest.approx(m.penalty * 0.001, rel=1e-6)
