"""The implicit-gradient average of the consumed core's loading (skinfem.nonlocal_average).

Physics checked against closed forms: a loading that steps from 1 to 0 across a plane, in a strip (a bar in 3D)
many lengths l long with zero flux on its boundary, averages to the 1D screened-Poisson solution
1 - exp(x / l) / 2 (x < 0), exp(-x / l) / 2 (x > 0), the error falling as the mesh is refined (P1: second order);
a uniform loading is its own average on the living cells whatever has eroded (the hole neither dilutes nor
carries it)."""

from __future__ import annotations

import dolfinx
import numpy as np
import pytest
import ufl
from mpi4py import MPI

from skinfem.nonlocal_average import GradientAverage

LENGTH = 0.02  # mm
HALF = 0.3  # mm: the strip's half-length, 15 l


def _strip(n: int, dim: int = 2):
    """A strip (dim 2, triangles) or a bar of square section (dim 3, tetrahedra) 2 HALF long, 40 um across."""
    across = max(2, n // 15)
    if dim == 3:
        return dolfinx.mesh.create_box(MPI.COMM_WORLD, [np.array([-HALF, 0.0, 0.0]), np.array([HALF, 0.04, 0.04])],
                                       [n, across, across], dolfinx.mesh.CellType.tetrahedron)
    return dolfinx.mesh.create_rectangle(MPI.COMM_WORLD, [np.array([-HALF, 0.0]), np.array([HALF, 0.04])],
                                         [n, across], dolfinx.mesh.CellType.triangle)


def _alive(msh, dead=lambda x: np.zeros(x.shape[1], dtype=bool)):
    alive = dolfinx.fem.Function(dolfinx.fem.functionspace(msh, ("DG", 0)))
    midpoints = dolfinx.mesh.compute_midpoints(msh, msh.topology.dim, np.arange(
        msh.topology.index_map(msh.topology.dim).size_local + msh.topology.index_map(msh.topology.dim).num_ghosts,
        dtype=np.int32))
    alive.x.array[:] = np.where(dead(midpoints.T), 0.0, 1.0)
    return alive


def _step_error(n: int, dim: int = 2) -> float:
    msh = _strip(n, dim)
    x = ufl.SpatialCoordinate(msh)
    alive = _alive(msh)
    dx = ufl.Measure("dx", domain=msh, metadata={"quadrature_degree": 6})
    step = ufl.conditional(ufl.lt(x[0], 0.0), 1.0, 0.0)
    average = GradientAverage(msh, lambda v: step * v * dx, alive, 1.0, LENGTH)
    ybar = average.update()
    exact = ufl.conditional(ufl.lt(x[0], 0.0), 1.0 - 0.5 * ufl.exp(x[0] / LENGTH), 0.5 * ufl.exp(-x[0] / LENGTH))
    err = dolfinx.fem.assemble_scalar(dolfinx.fem.form((ybar - exact) ** 2 * dx))
    norm = dolfinx.fem.assemble_scalar(dolfinx.fem.form(exact ** 2 * dx))
    return float(np.sqrt(msh.comm.allreduce(err, op=MPI.SUM) / msh.comm.allreduce(norm, op=MPI.SUM)))


@pytest.mark.parametrize("dim", [2, 3])
def test_a_step_averages_to_the_screened_poisson_solution_and_converges(dim):
    coarse, fine = _step_error(60, dim), _step_error(120, dim)  # h = 10 and 5 um against l = 20 um
    assert fine < 5e-3
    assert coarse / fine > 3.0  # second order in h (4 in the limit), far from the ends' e^-15


@pytest.mark.parametrize("weight", ["plane", "axisymmetric", "3d"])
def test_a_uniform_loading_is_its_own_average_round_a_hole(weight):
    msh = _strip(60, 3 if weight == "3d" else 2)
    x = ufl.SpatialCoordinate(msh)
    w = 2.0 * np.pi * (x[0] + HALF) if weight == "axisymmetric" else 1.0  # r from the strip's end
    alive = _alive(msh, lambda p: (np.abs(p[0]) < 0.03) & (p[1] > 0.02))  # a hole from the top, 60 um wide
    living = lambda f: ufl.conditional(ufl.gt(alive, 0.5), f, 0.0)  # noqa: E731
    dx = ufl.Measure("dx", domain=msh, metadata={"quadrature_degree": 2})
    average = GradientAverage(msh, lambda v: living(0.7) * v * w * dx, alive, w, LENGTH)
    ybar = average.update()
    on_living = dolfinx.fem.assemble_scalar(dolfinx.fem.form(living((ybar - 0.7) ** 2) * dx))
    volume = dolfinx.fem.assemble_scalar(dolfinx.fem.form(living(1.0) * dx))
    assert np.sqrt(msh.comm.allreduce(on_living, op=MPI.SUM) / msh.comm.allreduce(volume, op=MPI.SUM)) < 1e-6
