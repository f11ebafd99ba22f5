"""Run by tests/test_parallel.py, under ``mpirun -n 2`` and serially: the plane-strain consumed core with a
scattered half of the mesh's cells eroded (chosen by the cells' midpoints, so alike on any partition), in
``PATTERNS`` patterns. Each rank writes its owned dof nodes' reference positions (mm) and, per pattern, whether a
living cell holds each and whether the needle's contact can act on each (:class:`skinfem.probes.NodeProbe`) to
``nodes<rank>.npz`` in the folder given."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from mpi4py import MPI

from skinfem import mesh as meshing
from skinfem.problem import Problem
from skinfem.scene import load_scene

SCENE = ['skin.model="plane-strain"', "cohesive.enabled=true", 'cohesive.mechanism="consumed-core"',
         "mesh.size_path_mm=0.01"]
PATTERNS = 24


def write_node_flags(out: Path) -> None:
    scene = load_scene(None, SCENE)
    problem = Problem(scene, meshing.build(scene, MPI.COMM_WORLD))
    erosion, nodes = problem.erosion, problem.nodes
    assert erosion is not None
    n, held, touchable = nodes.nown, [], []
    for k in range(PATTERNS):
        state = erosion.state()
        alive = state["alive"]
        mid = alive.function_space.tabulate_dof_coordinates()  # DG0: one dof per cell, at its midpoint
        scattered = np.sin(9.1e3 * mid[:, 0] + 3.7e3 * mid[:, 1] + k) > 0.0
        alive.x.array[:] = np.where(scattered, 0.0, 1.0)
        erosion.load_state(state)
        held.append(nodes.held()[:n])
        touchable.append(nodes.touchable()[:n])
    np.savez(out / f"nodes{MPI.COMM_WORLD.rank}.npz", X=nodes.X[:n], held=np.array(held).T,
             touchable=np.array(touchable).T)


if __name__ == "__main__":
    write_node_flags(Path(sys.argv[1]))
