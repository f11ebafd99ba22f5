"""Folded cells (skinfem.quantities.Distortion): the living cells the displacement has turned inside out.

A folded cell is found from the deformed map at its vertices, edge midpoints and centre. With the quadratic field
u = (-k x^2, 0), which P2 holds exactly, det(I + grad u) = 1 - 2 k x: a cell is folded exactly where its largest
vertex x reaches 1 / (2 k), a count read from the mesh's geometry alone."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

SCENE = Path(__file__).resolve().parent.parent / "demos" / "paper.toml"
COARSE = ["mesh.size_path_mm=0.02", "output.xdmf=false", "output.render=false", "output.plots=false"]


@pytest.fixture(scope="module")
def problem():
    from mpi4py import MPI

    from skinfem import mesh as meshing
    from skinfem.problem import Problem
    from skinfem.scene import load_scene

    scene = load_scene(SCENE, COARSE)
    return Problem(scene, meshing.build(scene, MPI.COMM_WORLD))


@pytest.mark.parametrize("x_fold", [0.05, 0.15, 0.25])
def test_folded_cells_are_those_past_the_fold_line(problem, x_fold):
    import dolfinx

    from skinfem.quantities import Distortion

    k = 1.0 / (2.0 * x_fold)
    u = dolfinx.fem.Function(problem.V)
    u.interpolate(lambda x: np.vstack([-k * x[0] ** 2, 0.0 * x[0]]))
    quantity = Distortion(problem, u)
    count = quantity.measure(None, {})["folded_cells"]  # type: ignore[arg-type]
    msh = problem.model.mesh
    n = msh.topology.index_map(2).size_local
    c2v = dolfinx.mesh.entities_to_geometry(msh, 2, np.arange(n, dtype=np.int32))
    x_max = msh.geometry.x[c2v, 0].max(axis=1)
    expected = int((x_max >= x_fold * (1 - 1e-12)).sum())
    assert 0 < count == expected < n
    worst = quantity.worst
    assert worst is not None and worst["det_F"] == pytest.approx(1.0 - 2.0 * k * x_max.max(), rel=1e-9)
    assert worst["x_mm"][0] == pytest.approx(worst["X_mm"][0] - k * worst["X_mm"][0] ** 2, rel=1e-9)


def test_no_cell_is_folded_short_of_the_fold(problem):
    import dolfinx

    from skinfem.quantities import Distortion

    x_fold = 1.01 * float(problem.model.mesh.geometry.x[:, 0].max())
    u = dolfinx.fem.Function(problem.V)
    u.interpolate(lambda x: np.vstack([-x[0] ** 2 / (2 * x_fold), 0.0 * x[0]]))
    quantity = Distortion(problem, u)
    assert quantity.measure(None, {})["folded_cells"] == 0 and quantity.worst is None  # type: ignore[arg-type]
