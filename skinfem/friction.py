"""Coulomb friction of the skin on the rigid needle, regularised, on the surfaces the needle touches.

Over a step the skin point at x (current position, mm) slips relative to the needle by
s = (x - x_n) - (z_tip - z_tip,n) e_z projected on the needle's tangent plane (normal n = grad g of the signed
distance g), x_n and z_tip,n the last accepted state. The friction traction on the skin (MPa, per reference area) is

    t = -mu p s / sqrt(|s|^2 + eps^2),   p  the contact pressure (:mod:`skinfem.contact`),

Coulomb's law |t| <= mu p with the slip opposite to t, regularised over the slip eps (mm): a point that slips less
than eps in a step sticks elastically (stiffness mu p / eps), one that slips much more carries mu p. It is a
backward-Euler (incremental) law in the slip, so the friction is rate-independent. The elastic stick is not carried
from one step to the next (each step's slip starts from the accepted state): a point that sticks while carrying a
traction T creeps by about eps T / (mu p) in every step, so the stick weakens as the steps shorten or eps grows
(docs/findings/deep.md). It is not the gradient of an energy: it enters the residual as a virtual work, and its
Jacobian is not symmetric.

Reported: the axial force of friction on the needle (N, + resisting insertion) and the work dissipated, summed
over the accepted steps as the traction's work on the step's slip, t.s (mJ; exact for the backward-Euler law).
"""

from __future__ import annotations

import dolfinx
import ufl

from .assembly import assemble_scalar, compile_form
from .contact import PenaltyContact


class CoulombFriction:
    """``coefficient`` mu (-), ``slip_mm`` eps (mm); ``position(w)`` the current position of the displacement
    expression w (:meth:`skinfem.kinematics.Kinematics.position`), ``surface(density)`` the integral over the
    contact surfaces of a density per reference area (:meth:`skinfem.problem.Problem.on_surface`)."""

    def __init__(self, contact: PenaltyContact, coefficient: float, slip_mm: float, V, position, surface,
                 axis: int):
        self.contact, self.position, self.surface, self.axis = contact, position, surface, axis
        msh = V.mesh
        # mu and eps as Constants: scenes that differ only in them share compiled kernels
        self.mu, self.eps = dolfinx.fem.Constant(msh, float(coefficient)), dolfinx.fem.Constant(msh, float(slip_mm))
        self.u_n = dolfinx.fem.Function(V, name="friction_u_n")  # displacement of the last accepted state
        self.tip_n = dolfinx.fem.Constant(msh, float(contact.tip_height.value))  # its tip height (mm)
        self._next: tuple | None = None  # the accepted state, committed when the next step starts
        self.dissipated = 0.0  # mJ, of the modelled part of the skin
        self._forms: dict = {}

    def slip(self, w):
        """(tangential slip of the step s (mm, a vector), contact pressure p (MPa)) at the points of w."""
        x = ufl.variable(self.position(w))
        g = self.contact.gap(x)
        n = ufl.diff(g, x)
        e = ufl.unit_vector(self.axis, len(x))
        d = x - self.position(self.u_n) - (self.contact.tip_height - self.tip_n) * e
        s = d - ufl.dot(d, n) * n
        return s, self.contact.pressure(x)

    def _scaled_slip(self, w):
        """mu p s / |s|_eps (MPa): minus the friction traction on the skin."""
        s, p = self.slip(w)
        return self.mu * p / ufl.sqrt(ufl.dot(s, s) + self.eps**2) * s

    def virtual_work(self, w, v):
        """The friction's part of the residual: minus the virtual work of the traction on the skin (N mm per unit v)."""
        return self.surface(ufl.dot(self._scaled_slip(w), v))

    def needle_force_density(self, w):
        """Axial force of friction on the needle per reference area (MPa, + = resisting insertion)."""
        return self._scaled_slip(w)[self.axis]

    def _form(self, key: str, w):
        if (key, id(w)) not in self._forms:
            density = {"force": self.needle_force_density(w),
                       "dissipation": ufl.dot(self._scaled_slip(w), self.slip(w)[0])}[key]
            self._forms[key, id(w)] = (compile_form(self.surface(density)), w)  # w kept: its id stays its own
        return self._forms[key, id(w)][0]

    def force(self, w) -> float:
        """Axial friction force on the needle (N) of the modelled part at the state w."""
        return assemble_scalar(self._form("force", w))

    def update(self, w: dolfinx.fem.Function) -> None:
        """Accept the converged state w: add the step's frictional work; w becomes the reference of the next slip
        when the next step starts (:meth:`start_step`), so the accepted state's friction stays readable until then."""
        self.start_step()
        self.dissipated += assemble_scalar(self._form("dissipation", w))
        self._next = (w.x.array.copy(), float(self.contact.tip_height.value))

    def start_step(self) -> None:
        """Make the last accepted state the reference of the slip (called before the needle moves)."""
        if self._next is not None:
            self.u_n.x.array[:], self.tip_n.value = self._next
            self._next = None

    def state(self) -> dict:
        """The reference of the next step's slip (the last accepted state) and the work dissipated so far."""
        u_n = self.u_n.copy()
        tip_n = float(self.tip_n.value)
        if self._next is not None:
            u_n.x.array[:], tip_n = self._next
        return {"u_n": u_n, "tip_n": tip_n, "dissipated": self.dissipated}

    def load_state(self, state: dict) -> None:
        self.u_n.x.array[:] = state["u_n"].x.array
        self.tip_n.value = state["tip_n"]
        self.dissipated = float(state["dissipated"])
        self._next = None
