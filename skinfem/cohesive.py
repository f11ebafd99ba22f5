"""Cohesive zone: bilinear (linear softening) traction-separation law with Benzeggagh-Kenane (BK) mixed mode.

Opening jump (mm): normal dn (> 0 opening) and tangential dt (a vector, or its norm). With one initial stiffness K
(N/mm^3) in every mode:

    onset   d0n = Tn/K, d0t = Tt/K;  final  dfn = 2 Gn/Tn, dft = 2 Gt/Tt
    mode mix  B = dt^2 / (<dn>^2 + dt^2)
    BK (Camanho-Davila 2002):  d0 = sqrt(d0n^2 + (d0t^2 - d0n^2) B^eta),  df = (d0n dfn + (d0t dft - d0n dfn) B^eta)/d0
    effective opening lam = sqrt(<dn>^2 + dt^2), history kappa = max over the past of lam
    damage  D = df (m - d0) / (m (df - d0)) clipped to [0, 1], m = max(kappa, lam)
    traction  tn = (1 - D) K <dn> + K min(dn, 0)  (no damage and no interpenetration in compression),  tt = (1 - D) K dt

so the work of separation in a fixed mode mix is Gc(B) = Gn + (Gt - Gn) B^eta, and unloading follows the secant to
the origin (no healing). Tc and Gc are the physics; K is the numerical stiffness of this intrinsic law. Units: MPa,
N/mm (1 N/mm = 1000 J/m^2), mm.

Not yet wired into a run: the puncture work puts this law on the tagged crack facets.
"""

from __future__ import annotations

from dataclasses import dataclass

import ufl

from .needle import NUMPY, UFL


@dataclass(frozen=True)
class BilinearBK:
    Tn: float  # mode I strength (MPa)
    Gn: float  # mode I toughness (N/mm)
    Tt: float  # mode II/III strength (MPa)
    Gt: float  # mode II/III toughness (N/mm)
    K: float  # initial stiffness (N/mm^3)
    eta: float = 1.0  # BK exponent

    def __post_init__(self):
        for name in ("Tn", "Gn", "Tt", "Gt", "K", "eta"):
            if not getattr(self, name) > 0:
                raise ValueError(f"cohesive law: {name} = {getattr(self, name)} must be > 0")
        for mode, T, G in (("mode I", self.Tn, self.Gn), ("mode II", self.Tt, self.Gt)):
            if 2 * G / T <= T / self.K:
                raise ValueError(f"cohesive law, {mode}: final opening 2G/T = {2 * G / T:.4g} mm must exceed the "
                                 f"onset T/K = {T / self.K:.4g} mm (raise K)")

    @classmethod
    def paper(cls, K: float) -> "BilinearBK":
        """The reference paper's Table 2 (Lin & Lan 2019): Tn = 0.7333 MPa, Gn = 37.405 J/m^2, Tt = 0.440 MPa,
        Gt = 33.664 J/m^2, eta = 1."""
        return cls(Tn=0.7333, Gn=37.405e-3, Tt=0.440, Gt=33.664e-3, K=K, eta=1.0)

    def toughness(self, B):
        """Gc(B) = Gn + (Gt - Gn) B^eta (N/mm)."""
        return self.Gn + (self.Gt - self.Gn) * B**self.eta

    def onset_final(self, B):
        d0n, d0t = self.Tn / self.K, self.Tt / self.K
        dfn, dft = 2 * self.Gn / self.Tn, 2 * self.Gt / self.Tt
        Be = B**self.eta
        d0 = (d0n**2 + (d0t**2 - d0n**2) * Be) ** 0.5
        return d0, (d0n * dfn + (d0t * dft - d0n * dfn) * Be) / d0

    def effective_opening(self, dn, dt2, ops=NUMPY, eps2: float = 0.0):
        """lam = sqrt(<dn>^2 + |dt|^2 + eps2) (mm): the history variable's argument (``eps2`` keeps its
        derivative finite at zero opening inside forms)."""
        pos = ops.max(dn, 0.0)
        return ops.sqrt(pos * pos + dt2 + eps2)

    def traction(self, dn, dt, kappa, ops=UFL):
        """(tn, tt) in MPa for normal opening dn, tangential opening dt (scalar, or a UFL vector) and history kappa."""
        dt2 = ufl.inner(dt, dt) if ops is UFL else dt * dt
        pos = ops.max(dn, 0.0)
        lam = self.effective_opening(dn, dt2, ops, eps2=1e-30)
        d0, df = self.onset_final(dt2 / (lam * lam))  # mode mix B
        m = ops.max(kappa, lam)
        D = ops.max(0.0, ops.min(1.0, df * (m - d0) / (m * (df - d0))))
        return (1.0 - D) * self.K * pos + self.K * (dn - pos), (1.0 - D) * self.K * dt

