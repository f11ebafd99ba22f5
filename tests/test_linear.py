"""The linear solver inside Newton (skinfem.linear): the automatic choice follows its stated rules (memory, the scene's
own PETSc options), and the iterative path (GMRES + GAMG) gives the direct path's forces on a small
3D quarter indentation (to the Newton tolerance), with the choice and its reason in analysis.txt."""

from __future__ import annotations

import pytest

from skinfem import linear
from skinfem.scene import load_scene
from skinfem.simulation import run


def test_choice_rules():
    # a mesh is factorised while the factorisation fits in half the free memory ...
    assert linear.choose("auto", 10**6, 2, True, {}, free_GB=1e3).name == "MUMPS Cholesky"
    assert linear.free_memory_GB() > 0.1  # this machine says what it has free
    # ... and nothing is factorised that would take more than half the free memory
    need = linear.FACTOR_BYTES_PER_DOF[3] * 1000 / 1e9
    tight = linear.choose("auto", 1000, 3, True, {}, free_GB=1.9 * need)
    assert tight.name == "GMRES + GAMG" and "GB" in tight.reason
    assert linear.choose("auto", 1000, 3, True, {}, free_GB=2.1 * need).name == "MUMPS Cholesky"
    # friction: the non-symmetric variants
    assert linear.choose("direct", 1000, 3, False, {}).options == {"pc_type": "lu"}
    # the scene's own solver options win over any choice
    own = linear.choose("iterative", 10**6, 3, True, {"pc_type": "jacobi"})
    assert own.name == "the scene's PETSc options" and own.options == {}


QUARTER = ['skin.model="quarter"', "motion.final_depth_mm=0.008", "mesh.size_path_mm=0.01", "mesh.size_far_mm=0.1",
           "mesh.fine_radius_mm=0.03", "output.render=false", "output.plots=false", "output.xdmf=false"]


def test_iterative_equals_direct(tmp_path):
    direct = run(load_scene(None, QUARTER + ['solver.linear_solver="direct"']), tmp_path / "d", log=lambda m: None)
    iterative = run(load_scene(None, QUARTER + ['solver.linear_solver="iterative"']), tmp_path / "i",
                    log=lambda m: None)
    assert "linear solver: MUMPS Cholesky: requested" in (tmp_path / "d" / "analysis.txt").read_text()
    assert "linear solver: GMRES + GAMG: requested" in (tmp_path / "i" / "analysis.txt").read_text()
    assert iterative.krylov > 3 * iterative.newton  # the Krylov method did the work
    assert len(direct.rows) == len(iterative.rows) > 2
    for a, b in zip(direct.rows, iterative.rows):
        assert b["reaction_force_N"] == pytest.approx(a["reaction_force_N"], rel=1e-6, abs=1e-12)
