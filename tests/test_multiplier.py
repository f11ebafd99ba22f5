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
