"""The material-point path (the isochoric Ogden stress and tangent computed at the quadrature points in numpy,
:mod:`skinfem.material_points`) against the symbolic one (UFL differentiating the closed-form eigenvalues): the
same scene gives the same history to roundoff, through a crack in dynamics, a Prony layer under an impact, the
axisymmetric eroding core and the 3D quarter model. And the invariant that makes it safe: every assembly goes
through :mod:`skinfem.assembly`, which refreshes the material points first."""

from __future__ import annotations

import re
from pathlib import Path
from types import SimpleNamespace

import pytest
from test_parallel import CASES

from skinfem.scene import load_scene
from skinfem.simulation import run

COMMON = ["output.render=false", "output.plots=false", "output.xdmf=false"]
COLUMNS = ["reaction_force_N", "elastic_energy_mJ", "needle_travel_mm"]


@pytest.mark.parametrize("kind", ["crack", "impact-viscoelastic", "erosion", "quarter"])
def test_pointwise_equals_symbolic(kind):
    rows = {}
    for ev in ("pointwise", "symbolic"):
        scene = load_scene(None, [*CASES[kind], *COMMON, f"mesh.ogden_evaluation={ev}"])
        rows[ev] = run(scene, None, log=lambda m: None).rows
    a, b = rows["pointwise"], rows["symbolic"]
    assert len(a) == len(b) > 3
    for col in COLUMNS:
        scale = max(abs(r[col]) for r in b)
        assert scale > 0
        worst = max(abs(x[col] - y[col]) for x, y in zip(a, b))
        assert worst <= 1e-8 * scale, (col, worst / scale)


def test_every_assembly_goes_through_the_assembly_module():
    """A form assembled past :mod:`skinfem.assembly` could read material points of another displacement; a form
    compiled past it (:func:`skinfem.assembly.compile_form`) would keep the terms that vanish where it is read."""
    pkg = Path(__file__).resolve().parent.parent / "skinfem"
    direct = re.compile(r"dolfinx\.fem\.(petsc\.)?assemble_(scalar|vector|matrix)|dolfinx\.fem\.form\(")
    offenders = [p.name for p in pkg.glob("*.py") if p.name != "assembly.py" and direct.search(p.read_text())]
    assert offenders == []


def test_the_tangent_lags_only_until_a_jacobian_needs_it():
    """A residual evaluates the stress alone (the tangent enters it as A : (F - F_q) = 0); a Jacobian assembled after
    residuals of other displacements gets the tangent of its own displacement, and a residual after a Jacobian of an
    inverted state (NaN tangent) is finite: each equals the one of a fresh state at that displacement."""
    import gc

    import dolfinx
    import numpy as np
    import ufl
    from mpi4py import MPI

    from skinfem import assembly
    from skinfem.material_points import MaterialPoints

    msh = dolfinx.mesh.create_unit_cube(MPI.COMM_SELF, 2, 2, 2)
    V = dolfinx.fem.functionspace(msh, ("Lagrange", 1, (3,)))
    layer = SimpleNamespace(law="ogden", mu_MPa=[0.1, 0.02], alpha=[5.0, -3.0])
    cells = msh.topology.index_map(3).size_local

    def forms():
        u = dolfinx.fem.Function(V)
        points = MaterialPoints(msh, np.zeros(cells, dtype=np.int32), [layer], 2)
        energy = points.density(ufl.Identity(3) + ufl.grad(u)) * ufl.dx(metadata={"quadrature_degree": 2})
        R = ufl.derivative(energy, u, ufl.TestFunction(V))
        J = ufl.derivative(R, u, ufl.TrialFunction(V))
        return u, dolfinx.fem.form(R), dolfinx.fem.form(J), points  # the points held, as a Problem holds them

    def residual(R):
        b = dolfinx.fem.petsc.create_vector(R)
        return assembly.assemble_vector(b, R).array.copy()

    def jacobian(J):
        A = dolfinx.fem.petsc.create_matrix(J)
        return assembly.assemble_matrix(A, J).getValuesCSR()[2].copy()

    x = V.tabulate_dof_coordinates()
    shapes = {"one": lambda: np.c_[0.1 * x[:, 1], -0.05 * x[:, 0] ** 2, 0.2 * x[:, 2] * x[:, 0]],
              "two": lambda: np.c_[-0.15 * x[:, 2] ** 2, 0.1 * x[:, 0] * x[:, 1], 0.05 * x[:, 1]],
              "inverted": lambda: np.c_[0 * x[:, 0], 0 * x[:, 1], -3.0 * x[:, 2]]}
    u, R, J, points = forms()
    gc.collect()

    def at(name):
        u.x.array[:] = shapes[name]().reshape(-1)

    def fresh(name):
        v, Rf, Jf, held = forms()  # noqa: F841  (held: the points live while their forms are assembled)
        v.x.array[:] = shapes[name]().reshape(-1)
        return residual(Rf), jacobian(Jf)

    at("one")
    jacobian(J)
    at("two")
    r2 = residual(R)  # the tangent is the last displacement's
    ref_r, ref_j = fresh("two")
    assert abs(ref_r).max() > 0.0 and abs(ref_j).max() > 0.0  # the states were evaluated
    assert np.allclose(r2, ref_r, rtol=1e-12, atol=1e-14 * abs(ref_r).max())
    assert np.allclose(jacobian(J), ref_j, rtol=1e-12, atol=1e-14 * abs(ref_j).max())
    at("inverted")
    assert not np.isfinite(jacobian(J)).all()  # det F < 0: outside the energy's domain
    at("one")
    ref_r, _ = fresh("one")
    r1 = residual(R)
    assert np.isfinite(r1).all() and np.allclose(r1, ref_r, rtol=1e-12, atol=1e-14 * abs(ref_r).max())


def test_residuals_and_energies_are_compiled_without_the_terms_that_vanish():
    """A residual reads the stress P_q alone (A_q : (F - F_q) = 0 where it is evaluated), an energy W_q alone:
    compiled that way (:func:`skinfem.assembly.compile_form`) they hold fewer coefficients and give the values
    of the whole Taylor model; a Jacobian keeps the tangent."""
    import dolfinx
    import dolfinx.fem.petsc
    import numpy as np
    import ufl
    from mpi4py import MPI

    from skinfem import assembly
    from skinfem.material_points import MaterialPoints

    msh = dolfinx.mesh.create_unit_cube(MPI.COMM_SELF, 2, 2, 2)
    V = dolfinx.fem.functionspace(msh, ("Lagrange", 2, (3,)))
    layer = SimpleNamespace(law="ogden", mu_MPa=[0.1, 0.02], alpha=[5.0, -3.0])
    points = MaterialPoints(msh, np.zeros(msh.topology.index_map(3).size_local, dtype=np.int32), [layer], 2)
    u = dolfinx.fem.Function(V)
    x = V.tabulate_dof_coordinates()
    u.x.array[:] = np.c_[0.1 * x[:, 1], -0.05 * x[:, 0] ** 2, 0.2 * x[:, 2] * x[:, 0]].reshape(-1)
    energy = points.density(ufl.Identity(3) + ufl.grad(u)) * ufl.dx(metadata={"quadrature_degree": 2})
    R = ufl.derivative(energy, u, ufl.TestFunction(V))
    J = ufl.derivative(R, u, ufl.TrialFunction(V))
    state = next(iter(points._states.values()))
    W, P, A = (id(f._cpp_object) for f in (state.W_q, state.P_q, state.A_q))

    def held(form) -> set[int]:
        return {id(c) for c in form._cpp_object.coefficients}

    full, compiled = dolfinx.fem.form(energy), assembly.compile_form(energy)
    assert W in held(compiled) and not {P, A} & held(compiled)
    a, b = assembly.assemble_scalar(full), assembly.assemble_scalar(compiled)
    assert a != 0.0 and b == pytest.approx(a, rel=1e-13)

    full, compiled = dolfinx.fem.form(R), assembly.compile_form(R)
    assert P in held(compiled) and A not in held(compiled)
    ra = assembly.assemble_vector(dolfinx.fem.petsc.create_vector(full), full).array
    rb = assembly.assemble_vector(dolfinx.fem.petsc.create_vector(compiled), compiled).array
    assert abs(ra).max() > 0.0 and np.allclose(rb, ra, rtol=1e-13, atol=1e-15 * abs(ra).max())

    assert A in held(assembly.compile_form(J))
