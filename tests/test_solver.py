"""The SNES owner: its options leave PETSc's global database, a non-finite residual (det F <= 0) is a domain error,
and divergence raises SolverError naming PETSc's reason and where the residual is largest."""

from __future__ import annotations

import csv
import shutil
import subprocess
import sys
from pathlib import Path

import dolfinx
import numpy as np
import pytest
import ufl
from mpi4py import MPI
from petsc4py import PETSc

from skinfem import ogden
from skinfem.solver import NonlinearSolver, SolverError


def _block(initial, n: int = 2, pulled: float | None = None):
    """A unit square of n x n cells of Ogden skin (mu 1 MPa, alpha 2, kappa 20 MPa) held at x = 0, from the state
    ``initial``; with ``pulled``, its side x = 1 moved by that much (mm) along x."""
    msh = dolfinx.mesh.create_unit_square(MPI.COMM_WORLD, n, n)
    V = dolfinx.fem.functionspace(msh, ("Lagrange", 1, (2,)))
    u = dolfinx.fem.Function(V)
    u.interpolate(initial)
    g = ufl.grad(u)
    F = ufl.as_tensor([[1 + g[0, 0], g[0, 1], 0], [g[1, 0], 1 + g[1, 1], 0], [0, 0, 1]])
    Wi, U = ogden.split_energy(F, [1.0], [2.0], 20.0)
    E = (Wi + U) * ufl.dx
    v, du = ufl.TestFunction(V), ufl.TrialFunction(V)
    R = ufl.derivative(E, u, v)
    fdim = msh.topology.dim - 1
    side = lambda x0: dolfinx.fem.locate_dofs_topological(  # noqa: E731
        V, fdim, dolfinx.mesh.locate_entities_boundary(msh, fdim, lambda x: np.isclose(x[0], x0)))
    bcs = [dolfinx.fem.dirichletbc(np.zeros(2), side(0.0), V)]
    if pulled is not None:
        moved = dolfinx.fem.Function(V)
        moved.interpolate(lambda x: np.vstack([pulled + 0.0 * x[0], 0.0 * x[1]]))
        bcs.append(dolfinx.fem.dirichletbc(moved, side(1.0)))
    return u, R, ufl.derivative(R, u, du), bcs


def test_options_are_private_and_removed():
    u, R, J, bcs = _block(lambda x: np.zeros((2, x.shape[1])))
    s = NonlinearSolver(R, J, u, bcs, options={"snes_max_it": 7, "ksp_type": "gmres"})
    assert s.prefix not in str(PETSc.Options().getAll())
    assert s.snes.getOptionsPrefix() == s.prefix
    assert s.snes.getTolerances()[3] == 7 and s.snes.getKSP().getType() == "gmres"
    assert s.snes.getType() == "newtonls"
    stats = s.solve()  # already in equilibrium: converges at once
    assert stats.newton == 0 and stats.reason.startswith("CONVERGED")


def test_mumps_controls_reach_the_factorisation():
    """MUMPS reads its controls when it factorises, after the solver's options have left the database: a scene's
    ICNTL(22) (out of core) and ICNTL(14) (workspace) are in force when it does."""
    u, R, J, bcs = _block(lambda x: np.stack([0.05 * x[0], 0.0 * x[1]]))
    s = NonlinearSolver(R, J, u, bcs, options={"mat_mumps_icntl_22": 1, "mat_mumps_icntl_14": 50})
    s.solve()
    F = s.snes.getKSP().getPC().getFactorMatrix()
    assert F.getMumpsIcntl(14) == 50 and F.getMumpsIcntl(22) == 1


def test_inverted_elements_are_a_domain_error():
    """Start from a state with det F < 0 everywhere: the residual is NaN and SNES stops with a domain error."""
    u, R, J, bcs = _block(lambda x: np.vstack([-2.0 * x[0], 0.0 * x[1]]))
    s = NonlinearSolver(R, J, u, [])
    with pytest.raises(SolverError) as err:
        s.solve()
    assert err.value.reason == "DIVERGED_FUNCTION_DOMAIN"
    assert "DIVERGED_FUNCTION_DOMAIN" in str(err.value)


def test_iteration_budget_gives_typed_error():
    u, R, J, bcs = _block(lambda x: np.vstack([0.3 * x[0] ** 2, 0.1 * x[1] * x[0]]))
    s = NonlinearSolver(R, J, u, bcs, max_it=1, rtol=1e-14, atol=1e-14)
    with pytest.raises(SolverError) as err:
        s.solve()
    assert err.value.reason == "DIVERGED_MAX_IT" and err.value.iterations == 1
    h = err.value.history  # |F| before and after the one Newton step: Newton from a smooth state reduces it
    assert len(h) == 2 and h[1] < h[0] and np.isclose(h[1], err.value.residual)
    assert f"{h[0]:.2e}" in err.value.path()


def test_a_stalled_solve_is_given_up_and_a_converging_one_is_not_changed():
    """With ``stall_iterations`` a solve whose |F| has stopped falling (here: at roundoff, the tolerances out of
    reach) ends as failed that many iterations after it stopped, not at the budget; a solve that converges takes
    exactly the iterates it takes without the rule (the rule replaces PETSc's own test, tolerances included)."""
    state = lambda x: np.vstack([0.3 * x[0] ** 2, 0.1 * x[1] * x[0]])  # noqa: E731
    out = {}
    for stall in (0, 3):
        u, R, J, bcs = _block(state)
        s = NonlinearSolver(R, J, u, bcs, {"snes_linesearch_type": "l2"}, rtol=1e-300, atol=1e-300, max_it=25,
                            stall_iterations=stall)  # l2: backtracking would stop at roundoff
        with pytest.raises(SolverError) as err:
            s.solve()
        out[stall] = err.value
    assert out[0].reason == "DIVERGED_MAX_IT" and out[0].iterations == 25
    h = np.array(out[3].history)
    assert out[3].reason == "DIVERGED_STALL" and 3 <= out[3].iterations < 20
    k = out[3].iterations
    assert h[k] > 0.5 * h[k - 3] and all(h[i] <= 0.5 * h[i - 3] for i in range(3, k))  # the first stall ends it
    assert h[k] < 1e-10 * h[0]  # converged as far as roundoff lets it first
    for tol in (dict(rtol=1e-9, atol=1e-14), dict(rtol=1e-30, atol=1e-10)):  # the relative, the absolute test
        runs = []
        for stall in (0, 8):  # backtracking creeps for 5 iterations here (|F| 3.0 -> 1.6) before it converges
            u, R, J, bcs = _block(state)
            stats = NonlinearSolver(R, J, u, bcs, stall_iterations=stall, **tol).solve()
            runs.append((stats.newton, stats.reason, u.x.array.copy()))
        assert runs[0][:2] == runs[1][:2] and runs[0][0] > 1 and np.array_equal(runs[0][2], runs[1][2])


def test_failure_names_where_the_residual_is_largest():
    """A block pulled by a load concentrated at the corner (1, 1): Newton given one iteration fails, and the node it
    names is that corner (mm; the message in um), where the load acts."""
    u, R, J, bcs = _block(lambda x: np.zeros((2, x.shape[1])))
    msh = u.function_space.mesh
    corner = dolfinx.mesh.locate_entities(msh, 0, lambda x: np.isclose(x[0], 1.0) & np.isclose(x[1], 1.0))
    dofs = dolfinx.fem.locate_dofs_topological(u.function_space, 0, corner)
    s = NonlinearSolver(R, J, u, bcs, max_it=1, rtol=1e-14, atol=1e-14)
    f = dolfinx.fem.Function(u.function_space)
    f.x.array.reshape(-1, 2)[dofs, 0] = -5.0
    base = s.assemble_residual

    def loaded(x, b):
        bad = base(x, b)
        with b.localForm() as bl, f.x.petsc_vec.localForm() as fl:
            bl.axpy(1.0, fl)
        return bad
    s.assemble_residual = loaded
    with pytest.raises(SolverError) as err:
        s.solve()
    w = err.value.worst
    assert w is not None and np.allclose(w.reference, [1.0, 1.0])
    assert np.allclose(w.current, w.reference + u.x.array.reshape(-1, 2)[dofs[0]])  # where Newton left it
    assert "(1000.0, 1000.0) um" in str(err.value)


def test_a_solve_resumed_after_a_probe_is_one_solve():
    """Newton stopped after a few iterations and resumed from its last iterate ends where one solve ends, in as many
    iterations, and the solver's own budget is back afterwards. The relaxations' confirming solve relies on it: it
    probes with PROBE_ITERATIONS and, when |F| is falling, goes on, so a try that converges is not cut short."""
    from skinfem.hybrid import PROBE_ITERATIONS, DynamicRelaxation

    def start(x):
        return np.vstack([0.5 * x[0] ** 2, 0.3 * x[1] * x[0]])
    u, R, J, bcs = _block(start)
    s = NonlinearSolver(R, J, u, bcs, max_it=25, rtol=1e-14, atol=1e-10)
    whole = s.solve()
    solution = u.x.array.copy()
    assert whole.newton > PROBE_ITERATIONS + 1  # a solve the probe alone cannot finish
    u.interpolate(start)
    with pytest.raises(SolverError) as probe:
        s.solve(max_it=2)
    assert probe.value.iterations == 2 and s.max_it == 25
    rest = s.solve()
    assert probe.value.iterations + rest.newton == whole.newton
    assert np.allclose(u.x.array, solution, atol=1e-9)
    u.interpolate(start)
    done, failed = DynamicRelaxation()._confirm(s, u, 3, 0, "confirmed")  # the relaxations' shared confirm
    assert failed is None and done.newton == 3 + whole.newton and np.allclose(u.x.array, solution, atol=1e-9)


@pytest.mark.parametrize("where", ["residual", "jacobian"])
def test_an_exception_in_a_callback_is_raised_as_itself(where):
    """A Python exception inside SNES's callbacks stops the solve and comes out unchanged (not as PETSc's "internal
    error"); an arithmetic one is a state outside the residual's domain, a SolverError the stepper cuts back."""
    for raised, expected in ((KeyError("a fault"), KeyError), (ZeroDivisionError("a crushed cell"), SolverError)):
        u, R, J, bcs = _block(lambda x: np.vstack([0.3 * x[0] ** 2, 0.1 * x[1] * x[0]]))
        s = NonlinearSolver(R, J, u, bcs)
        name = "assemble_residual" if where == "residual" else "_assemble_jacobian"
        base, calls = getattr(s, name), []

        def failing(*args, base=base, raised=raised, calls=calls):
            calls.append(1)
            if len(calls) >= 2:  # from the second evaluation on: the first step's line search cannot back off
                raise raised
            return base(*args)
        setattr(s, name, failing)
        with pytest.raises(expected) as err:
            s.solve()
        if expected is SolverError:
            assert err.value.reason.startswith("DIVERGED")
        else:
            assert err.value is raised
        setattr(s, name, base)  # the solver is usable again: the fault belonged to that solve
        assert s.solve().reason.startswith("CONVERGED")


def test_a_fault_on_one_rank_ends_the_solve_on_every_rank(tmp_path):
    """With two ranks, an exception in one rank's local assembly work (the material points) is raised on both, not
    left with the other waiting in the assembly's communication: an arithmetic one is a domain error on both; any
    other comes out as itself on its rank and as a RankFault naming it on the other. Both solve again after."""
    if shutil.which("mpirun") is None:
        pytest.fail("mpirun not found: the environment (env/packages.txt) installs openmpi-bin")
    script = Path(__file__).resolve().parent / "rank_fault.py"
    p = subprocess.run(["mpirun", "-n", "2", sys.executable, str(script), str(tmp_path)], capture_output=True,
                       text=True, timeout=180)  # a rank left waiting would hang: the timeout fails the test
    assert p.returncode == 0, p.stderr[-2000:]
    lines = sorted(line for r in (0, 1) for line in (tmp_path / f"rank{r}.txt").read_text().splitlines())
    assert len(lines) == 4, lines
    again = "; again CONVERGED"
    assert lines[0].startswith("rank 0 KeyError: RankFault on rank 1: KeyError: 'a fault'" + again)
    assert lines[1].startswith("rank 0 ZeroDivisionError: SolverError DIVERGED_FUNCTION_DOMAIN" + again)
    assert lines[2].startswith("rank 1 KeyError: KeyError 'a fault'" + again)
    assert lines[3].startswith("rank 1 ZeroDivisionError: SolverError DIVERGED_FUNCTION_DOMAIN" + again)


@pytest.mark.parametrize("analysis", ["quasi-static", "hybrid"])
def test_a_failed_factorisation_is_named_with_mumps_own_code(analysis, tmp_path):
    """MUMPS refusing to factorise (here: a memory limit of 1 MB, ICNTL(23)) stops the run with its error code and
    what it means, not a bare "linear solve diverged", at the first step that fails: a shorter step needs the same
    memory, so none is tried, and a hybrid analysis does not take it for a snap; the history written so far stays
    readable."""
    from skinfem.scene import load_scene
    from skinfem.simulation import RunError, run

    scene = load_scene(None, ["solver.petsc_options={mat_mumps_icntl_23 = 1}", "motion.final_depth_mm=0.01",
                              f'solver.analysis="{analysis}"', "output.render=false", "output.plots=false",
                              "output.xdmf=false"])
    with pytest.raises(RunError) as err:
        run(scene, tmp_path / "out", log=lambda m: None)
    text = str(err.value)
    assert "DIVERGED_LINEAR_SOLVE (the linear solve: DIVERGED_PCSETUP_FAILED; MUMPS error INFOG(1) = -19: the " \
           "memory it may use (mat_mumps_icntl_23) is too small)" in text, text
    assert "a shorter step would fail alike, so it was not cut back" in text, text
    assert "cutbacks" not in text and "relax" not in text, text
    with open(tmp_path / "out" / "history.csv") as f:  # the first step needs a factorisation: no row, a header
        reader = csv.DictReader(f)
        rows = list(reader)
    assert "needle_travel_mm" in (reader.fieldnames or []) and rows == []


def test_full_or_secant_takes_a_full_step_at_one_residual_and_the_secant_where_it_overshoots():
    """``line_search = 'full-or-secant'`` on a block stretched by 30 % in one Newton solve: the full Newton step
    alone (PETSc's basic search) leaves the residual's domain and fails; PETSc's secant search (l2) converges at
    three residuals an iteration; the full-or-secant search converges to the same state, taking the full step
    where Armijo's test passes (its residual evaluated once, handed to SNES as the new iterate's) and the secant's
    fitted step where it does not, so its residual count is exactly 1 + full + 3 fitted + 2 halved."""
    def solve(**kw):
        u, R, J, bcs = _block(lambda x: np.zeros((2, x.shape[1])), n=4, pulled=0.3)
        s = NonlinearSolver(R, J, u, bcs, rtol=1e-10, atol=1e-12, max_it=60, **kw)
        count, base = [0], s.assemble_residual

        def counted(x, b):
            count[0] += 1
            return base(x, b)
        s.assemble_residual = counted
        return s, s.solve(), count[0], u.x.array.copy()

    with pytest.raises(SolverError):
        solve(options={"snes_linesearch_type": "basic"})
    _, secant, secant_residuals, u_secant = solve(line_search="secant")
    s, ours, residuals, u_ours = solve(line_search="full-or-secant")
    assert secant_residuals == 1 + 3 * secant.newton
    search = s.search
    assert search is not None and search.full_steps >= 1 and search.fitted_steps >= 1
    assert search.full_steps + search.fitted_steps + search.halved_steps == ours.newton
    assert residuals == 1 + search.full_steps + 3 * search.fitted_steps + 2 * search.halved_steps
    assert residuals < secant_residuals
    assert np.allclose(u_ours, u_secant, rtol=0.0, atol=1e-9 * np.abs(u_secant).max())
