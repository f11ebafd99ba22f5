"""The layers' isochoric Ogden energy evaluated at the quadrature points, outside the form compiler.

UFL can only differentiate the closed-form (trigonometric) eigenvalues of C_bar, and the second derivative of that
chain makes the Jacobian kernel several times costlier than a neo-Hookean one. Here the energy W, the first
Piola-Kirchhoff stress P and the tangent A = dP/dF are computed at every quadrature point by a spectral
decomposition (:func:`skinfem.ogden.isochoric_response`, a compiled loop over the points) and enter the forms as
data, through the energy's second-order Taylor model about the point of evaluation F_q:

    W_q + P_q : (F - F_q) + 1/2 (F - F_q) : A_q : (F - F_q).

At F = F_q its value, gradient and Hessian are the exact ones, so energies, residuals and Jacobians assembled from
it are those of the symbolic path (to roundoff), provided F_q is the current F. That is kept true by
:func:`refresh`, which every assembly in skinfem calls first (:mod:`skinfem.assembly`): a state that the form reads
and whose inputs (the Functions and Constants of its deformation-gradient expression) changed since its last
evaluation is evaluated again: W and P for any form, the tangent only for a Jacobian (the tangent is then taken
from the stress's spectral decomposition). A residual or an energy is compiled without the terms that vanish at
F = F_q (:func:`reduced`), so it reads neither A nor, for an energy, P. The volumetric energy stays symbolic (it is
cheap).
"""

from __future__ import annotations

import weakref
from collections.abc import Sequence

import basix.ufl
import dolfinx
import numpy as np
import ufl
from petsc4py import PETSc

from . import ogden

_OUTPUTS: weakref.WeakValueDictionary = weakref.WeakValueDictionary()  # id of a state's W_q/P_q/A_q -> the state
_NEEDED: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()  # compiled form -> the states it reads
_EVENT = PETSc.Log.Event("skinfem:MaterialPoints")  # in PETSc's log (-log_view, benchmarks/profile.py)


def refresh(form) -> None:
    """Bring the material-point states that the compiled dolfinx ``form`` reads up to date (local work only: no
    communication)."""
    states = _NEEDED.get(form)
    if states is None:  # the form holds its states: they live (and are refreshed) as long as a form reads them
        found = (_OUTPUTS.get(id(c)) for c in form._cpp_object.coefficients)
        states = _NEEDED[form] = list(dict.fromkeys(s for s in found if s is not None))
    for state in states:
        state.refresh(tangent=form.rank == 2)


def reduced(form):
    """The UFL ``form`` without the Taylor model's terms that vanish at F = F_q, by its rank: an energy reads W_q
    only, a residual W_q's gradient P_q only (A_q : (F - F_q) = 0), a Jacobian all of it. Every assembly evaluates
    its states at the current F first (:func:`refresh`), so the values are the same; a residual then neither packs
    nor contracts the 81 tangent components of each point."""
    rank = len(form.arguments())
    if rank >= 2:
        return form
    states = {id(s): s for c in form.coefficients() if (s := _OUTPUTS.get(id(c._cpp_object))) is not None}
    mapping: dict = {}
    for state in states.values():
        mapping[state.A_q] = ufl.classes.Zero(state.A_q.ufl_shape)
        if rank == 0:
            mapping[state.P_q] = ufl.classes.Zero(state.P_q.ufl_shape)
    return ufl.replace(form, mapping) if mapping else form


class _State:
    """W, P, A and F at the quadrature points for one deformation-gradient expression."""

    def __init__(self, points: MaterialPoints, F):
        self.points = points
        sp = points.spaces
        self.F_q, self.W_q = dolfinx.fem.Function(sp[(3, 3)]), dolfinx.fem.Function(sp[()])
        self.P_q, self.A_q = dolfinx.fem.Function(sp[(3, 3)]), dolfinx.fem.Function(sp[(3, 3, 3, 3)])
        self._expr = dolfinx.fem.Expression(F, sp[(3, 3)].element.interpolation_points())
        inputs = ufl.algorithms.extract_coefficients(F)
        self._functions = [f for f in inputs if isinstance(f, dolfinx.fem.Function)]
        self._constants = list(ufl.algorithms.analysis.extract_type(F, ufl.Constant))
        self._seen: list[np.ndarray] | None = None
        self._D = self._V = np.empty(0)  # the decomposition of the last stress evaluation (ogden.isochoric_stress)
        self._tangent_current, self._tangent_finite = False, True  # A is of the current inputs; A has no NaN
        dF = F - self.F_q
        i, j, k, m = ufl.indices(4)
        self.density = (self.W_q + ufl.inner(self.P_q, dF)
                        + 0.5 * ufl.as_ufl(dF[i, j] * self.A_q[i, j, k, m] * dF[k, m]))
        for f in (self.W_q, self.P_q, self.A_q):
            _OUTPUTS[id(f._cpp_object)] = self

    def _inputs(self) -> list[np.ndarray]:
        return [f.x.array for f in self._functions] + [np.asarray(c.value) for c in self._constants]

    def refresh(self, tangent: bool) -> None:
        """W and P at the current inputs; A too if ``tangent`` (a Jacobian's assembly). A residual or an energy
        does not read A (it is compiled without it, :func:`reduced`), so A may lag behind them until a Jacobian
        needs it, computed then from the decomposition the stress left (explicit dynamic relaxation assembles only
        residuals)."""
        now = self._inputs()
        if self._seen is None or not all(np.array_equal(a, b) for a, b in zip(now, self._seen)):
            _EVENT.begin()
            self.F_q.interpolate(self._expr)
            F = self.F_q.x.array.reshape(-1, 3, 3)
            W, P, self._D, self._V = ogden.isochoric_stress(F, self.points.mu, self.points.alpha)
            self.W_q.x.array[:] = W
            self.P_q.x.array[:] = P.reshape(-1)
            if not self._tangent_finite:  # a lagging A must not be NaN: NaN * 0 would poison the residual
                self.A_q.x.array[:] = 0.0
                self._tangent_finite = True
            self._tangent_current = False
            self._seen = [a.copy() for a in now]
            _EVENT.end()
        if tangent and not self._tangent_current:
            _EVENT.begin()
            A = ogden.isochoric_tangent(self.F_q.x.array.reshape(-1, 3, 3), self.points.mu, self.points.alpha,
                                        self._D, self._V)
            self.A_q.x.array[:] = A.reshape(-1)
            self._tangent_finite = bool(np.isfinite(A).all())
            self._tangent_current = True
            _EVENT.end()


class MaterialPoints:
    """The isochoric Ogden energy of every layer at the quadrature points of degree ``degree``.

    ``layer_of_cell`` (one entry per local cell, ghosts included) gives the index into ``layers`` (objects with
    ``law``, ``mu_MPa`` and ``alpha`` lists, Abaqus convention) of the layer a cell belongs to. A layer whose law is
    not Ogden gets zero here (its energy is symbolic, :meth:`skinfem.problem.Problem.isochoric_energy`)."""

    def __init__(self, msh: dolfinx.mesh.Mesh, layer_of_cell: np.ndarray, layers: Sequence, degree: int):
        cell = msh.basix_cell()
        self.spaces = {shape: dolfinx.fem.functionspace(msh, basix.ufl.quadrature_element(
            cell, value_shape=shape, degree=degree)) for shape in ((), (3, 3), (3, 3, 3, 3))}
        Q = self.spaces[()]
        dofs = Q.dofmap.list  # (cells, points)
        m = max(len(layer.mu_MPa) for layer in layers)
        mu = np.zeros((len(layers), m))
        alpha = np.full((len(layers), m), 2.0)  # an absent term: mu = 0
        for i, layer in enumerate(layers):
            if layer.law != "ogden":
                continue
            mu[i, : len(layer.mu_MPa)] = layer.mu_MPa
            alpha[i, : len(layer.alpha)] = layer.alpha
        layer_of_dof = np.zeros(Q.dofmap.index_map.size_local + Q.dofmap.index_map.num_ghosts, dtype=np.int64)
        layer_of_dof[dofs] = np.asarray(layer_of_cell)[: dofs.shape[0], None]
        self.mu, self.alpha = mu[layer_of_dof], alpha[layer_of_dof]
        self._states: dict = {}  # deformation-gradient expression -> its state

    def density(self, F):
        """Isochoric energy per reference volume (MPa) at the 3x3 deformation-gradient expression F, as the Taylor
        model above (one state per expression; its inputs must be dolfinx Functions and Constants)."""
        state = self._states.get(F)
        if state is None:
            state = self._states[F] = _State(self, F)
        return state.density
