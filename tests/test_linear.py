"""The linear solver inside Newton (skinfem.linear): the automatic choice follows its stated rules (memory, the scene's
own PETSc options), and the iterative path (GMRES + GAMG) gives the direct path's forces on a small
3D quarter indentation (to the Newton tolerance), with the choice and its reason in analysis.txt; the block
storage of the Jacobian (LU and Cholesky) gives the scalar storage's run."""

from __future__ import annotations

import dolfinx.fem.petsc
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
    assert linear.choose("auto", 1000, 3, True, {}, free_GB=2.1 * need).name == "MUMPS Cholesky"
    # beyond that out of core (its factors on disk) while that fits and the disk holds the factors ...
    ooc = linear.choose("auto", 1000, 3, True, {}, free_GB=1.9 * need, disk_GB=2.1 * need)
    assert ooc.name == "MUMPS Cholesky, out of core" and ooc.options == {"mat_mumps_icntl_22": 1}
    assert linear.choose("auto", 1000, 3, False, {}, free_GB=1.9 * need, disk_GB=2.1 * need).options == {
        "pc_type": "lu", "mat_mumps_icntl_22": 1}
    # ... and the iterative solver beyond both
    for free, disk in ((1.9 * need, 1.9 * need), (0.5 * need, 1e3)):
        tight = linear.choose("auto", 1000, 3, True, {}, free_GB=free, disk_GB=disk)
        assert tight.name == "GMRES + GAMG" and "GB" in tight.reason
    assert linear.free_disk_GB() > 0.0
    # friction: the non-symmetric variants, LU reading the Jacobian in blocks (Cholesky cannot)
    assert linear.choose("direct", 1000, 3, False, {}).options == {"pc_type": "lu"}
    assert linear.choose("direct", 1000, 3, False, {}).matrix_type == "baij"
    assert linear.choose("auto", 1000, 2, False, {}, free_GB=1.9 * need, disk_GB=1e3).matrix_type == "baij"
    # Cholesky reads a copy: the upper triangle of blocks on one rank, AIJ on more (skinfem.linear)
    for ranks, copy in ((1, "sbaij"), (2, "aij")):
        cholesky = linear.choose("direct", 1000, 3, True, {}, ranks=ranks)
        assert (cholesky.matrix_type, cholesky.factor_type) == ("baij", copy)
        lu = linear.choose("direct", 1000, 3, False, {}, ranks=ranks)
        assert (lu.matrix_type, lu.factor_type) == ("baij", "")
    assert linear.choose("iterative", 1000, 3, True, {}).factor_type == ""
    assert linear.choose("iterative", 1000, 3, False, {}).matrix_type == "aij"
    assert linear.choose("auto", 1000, 3, False, {"pc_type": "lu"}).matrix_type == "aij"
    # the factorisation is kept across Newton iterations in 3D from REUSE_FROM_DOFS_3D, or when asked
    n = linear.REUSE_FROM_DOFS_3D
    assert linear.choose("auto", n, 3, True, {}, free_GB=1e3, factorisation="auto").reuse
    assert not linear.choose("auto", n - 1, 3, True, {}, free_GB=1e3, factorisation="auto").reuse
    assert not linear.choose("auto", 100 * n, 2, True, {}, free_GB=1e3, factorisation="auto").reuse
    assert linear.choose("auto", 10, 2, True, {}, free_GB=1e3, factorisation="reused").reuse
    assert not linear.choose("auto", 100 * n, 3, True, {}, free_GB=1e3, factorisation="every-iteration").reuse
    assert "kept as GMRES's preconditioner" in linear.choose("auto", n, 3, True, {}, 1e3, "auto").describe()
    # the scene's own solver options win over any choice
    own = linear.choose("iterative", 10**6, 3, True, {"pc_type": "jacobi"})
    assert own.name == "the scene's PETSc options" and own.options == {}


QUARTER = ['skin.model="quarter"', "motion.final_depth_mm=0.008", "mesh.size_path_mm=0.01", "mesh.size_far_mm=0.1",
           "mesh.fine_radius_mm=0.03", "output.render=false", "output.plots=false", "output.xdmf=false"]


def test_iterative_and_reused_equal_direct(tmp_path):
    """GMRES + GAMG, GMRES preconditioned by a kept factorisation, and the factorisation out of core (factors on
    disk) give the direct solve's forces."""
    runs = {how: run(load_scene(None, QUARTER + sets), tmp_path / how, log=lambda m: None)
            for how, sets in (("direct", ['solver.linear_solver="direct"', 'solver.factorisation="every-iteration"']),
                              ("iterative", ['solver.linear_solver="iterative"']),
                              ("reused", ['solver.factorisation="reused"']),
                              ("out of core", ['solver.linear_solver="direct"',
                                               'solver.factorisation="every-iteration"',
                                               "solver.petsc_options={mat_mumps_icntl_22 = 1}"]))}
    assert "linear solver: MUMPS Cholesky: requested" in (tmp_path / "direct" / "analysis.txt").read_text()
    assert "linear solver: GMRES + GAMG: requested" in (tmp_path / "iterative" / "analysis.txt").read_text()
    assert "kept as GMRES's preconditioner" in (tmp_path / "reused" / "analysis.txt").read_text()
    direct = runs["direct"]
    assert runs["iterative"].krylov > 3 * runs["iterative"].newton  # the Krylov method did the work
    assert direct.krylov == direct.newton  # one triangular solve per Newton iteration
    assert runs["reused"].krylov > runs["reused"].newton  # a kept factorisation: more than one
    for how in ("iterative", "reused", "out of core"):
        assert len(direct.rows) == len(runs[how].rows) > 2
        for a, b in zip(direct.rows, runs[how].rows):
            assert b["reaction_force_N"] == pytest.approx(a["reaction_force_N"], rel=1e-6, abs=1e-12)


@pytest.mark.parametrize("friction", [0.3, 0.0])
def test_block_storage_gives_the_same_run(tmp_path, monkeypatch, friction):
    """The Jacobian is assembled in blocks (BAIJ): with friction MUMPS' LU reads it as it is, without friction its
    Cholesky reads the upper triangle of blocks (SBAIJ) copied from it. The same factorisation on the scalar storage
    (AIJ, as for a solver the scene names itself) gives the same history, in 2D and 3D."""
    made = []  # the storage of every matrix the runs create
    create = dolfinx.fem.petsc.create_matrix

    def spy(a, mat_type=None):
        A = create(a, mat_type)
        made.append(A.getType())
        return A

    monkeypatch.setattr(dolfinx.fem.petsc, "create_matrix", spy)
    cases = {"quarter": QUARTER, "plane strain": [*QUARTER[1:], 'skin.model="plane-strain"']}
    factor, storage = ("lu", "(BAIJ)") if friction else ("cholesky", "(BAIJ), factorised from a copy in SBAIJ")
    for model, sets in cases.items():
        sets = [*sets, f"contact.friction_coefficient={friction}", 'solver.factorisation="every-iteration"']
        own = {"pc_type": factor, "pc_factor_mat_solver_type": "mumps"}
        named = ", ".join(f'{k} = "{v}"' for k, v in own.items())
        runs = {}
        for how, extra in (("blocks", []), ("scalar", [f"solver.petsc_options={{{named}}}"])):
            made.clear()
            runs[how] = run(load_scene(None, sets + extra), tmp_path / f"{model}-{how}", log=lambda m: None)
            assert made and set(made) == ({"seqbaij"} if how == "blocks" else {"seqaij"}), (model, how, made)
        assert storage in (tmp_path / f"{model}-blocks" / "analysis.txt").read_text()
        assert "BAIJ" not in (tmp_path / f"{model}-scalar" / "analysis.txt").read_text()
        a, b = runs["blocks"], runs["scalar"]
        assert a.newton == b.newton and len(a.rows) == len(b.rows) > 2
        # friction acted (the Jacobian is not symmetric), or none did
        assert (max(abs(r["friction_force_N"]) for r in a.rows) > 0) == (friction > 0)
        for x, y in zip(a.rows, b.rows):
            assert x["reaction_force_N"] == pytest.approx(y["reaction_force_N"], rel=1e-9, abs=1e-14), model
