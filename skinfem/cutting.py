"""Steady cutting: what a run's history says about a needle (or blade) cutting its way, and the wedge estimate.

A crack that a needle drives ahead of itself runs in steady state when the front moves down with the tip: the cut
rate (advance of the crack front per unit needle travel) is 1 and the lead (front below the tip) stays constant.
The needle's work per unit travel then goes into the new crack (Gc per unit crack area), friction, the change of
stored energy, and, when the front advances in jumps, the kinetic energy of each jump that damping takes.

The wedge estimate (plane strain, linear elastic, incompressible): a blade of thickness 2R in a semi-infinite
crack is a climb dislocation of Burgers vector 2R at the wedge's end, whose stress intensity at a front a distance
l ahead is K = 2 mu (2R) / sqrt(2 pi l) (Tada's handbook: the crack opened by a wedge; E' = 4 mu). G = K^2/(4 mu)
= Gc gives

    l / R = 2 / (pi Gc / (mu R))

so the front leads the wedge by about R when Gc/(mu R) is near 2/pi and sits at the blade's round edge when the
ratio is several times that: there the edge presses on the front and the blade carries the material until the
strength is reached. Spagnoli et al. (2022) give the needle's counterpart, Gc/(mu R) <= pi for the cross-section of
a cylindrical needle of radius R wedging a planar crack.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def law_for(ratio: float, mu: float, R: float, cohesive_length: float | None = None) -> tuple[float, float]:
    """(Gc (J/m^2), Tn (MPa)) of the mode I law with Gc/(mu R) = ``ratio`` and the cohesive length
    4 mu Gc / Tn^2 (the incompressible plane-strain E' Gc / Tn^2) equal to ``cohesive_length`` (mm; default R):
    holding that length to a fixed fraction of R keeps the strength out of the comparison with the (LEFM) wedge
    estimate. ``mu`` in MPa, ``R`` in mm."""
    Gc = ratio * mu * R  # N/mm
    ell = R if cohesive_length is None else cohesive_length
    return 1e3 * Gc, float(np.sqrt(4.0 * mu * Gc / ell))


def wedge_lead(ratio: float) -> float:
    """The front's lead ahead of a parallel wedge of thickness 2R, in units of R, for Gc/(mu R) = ``ratio``."""
    return 2.0 / (np.pi * ratio)


@dataclass(frozen=True)
class Cutting:
    """Measures of a run's cutting (lengths mm, forces N per the model's unit, energies mJ per mm of travel).

    ``nucleation_travel``: needle travel when the front first left the notch (by more than ``tolerance``; nan: never);
    ``peak_force``: the largest force before that (or over the run); over the steady window (the last ``window``
    of the travel): ``cut_rate`` (front advance / travel, a fitted slope), ``lead`` (mean front depth below the
    tip's apex), ``force`` (mean), ``area_rate`` (new traction-free crack area per unit travel, mm, a fitted slope),
    and the energy rates: ``work``, ``fracture`` (cohesive dissipation), ``stored`` (elastic, contact and cohesive
    stored), ``dynamic`` (kinetic energy and the damping's dissipation), ``friction``, ``residual``."""

    nucleation_travel: float
    peak_force: float
    travel: tuple[float, float]
    cut_rate: float
    lead: float
    force: float
    area_rate: float
    work: float
    fracture: float
    stored: float
    dynamic: float
    friction: float
    residual: float

    @property
    def regime(self) -> str:
        """'cuts' (the front runs with the needle ahead of the tip), 'carries' (it does not move), or 'intermittent'."""
        if self.cut_rate >= 0.7 and self.lead > 0.0:
            return "cuts"
        if self.cut_rate <= 0.2:
            return "carries"
        return "intermittent"

    @property
    def balance_error(self) -> float:
        """|work - (fracture + stored + dynamic + friction)| / work over the steady window."""
        return abs(self.residual) / max(abs(self.work), 1e-300)


def measure(rows: list[dict], notch: float, tolerance: float, window: float = 0.4) -> Cutting:
    """The cutting measures of a history (rows as :attr:`skinfem.simulation.RunResult.rows`): ``notch`` the initial
    cut's depth (mm), ``tolerance`` (mm) how far past it the front must go to count as started (about an element),
    ``window`` the fraction of the travel, from the end, taken as steady."""
    travel = np.array([r["needle_travel_mm"] for r in rows])
    force = np.array([r["reaction_force_N"] for r in rows])
    front = np.array([r["crack_damaged_depth_mm"] for r in rows])
    started = np.flatnonzero(front > max(notch, front[0]) + tolerance)
    n0 = int(started[0]) if started.size else len(rows)
    nucleation = float(travel[n0]) if started.size else float("nan")
    peak = float(force[: max(n0, 1)].max())
    lo = travel[-1] - window * (travel[-1] - travel[0])
    k = int(np.searchsorted(travel, lo))
    a, b = rows[k], rows[-1]
    d = max(b["needle_travel_mm"] - a["needle_travel_mm"], 1e-300)

    def rate(*keys: str) -> float:
        return sum(float(b[key]) - float(a[key]) for key in keys) / d

    def slope(values: np.ndarray) -> float:
        """Least-squares slope against travel over the window: a count that grows a node at a time (the front, the
        failed area) averaged over its steps, not read at the window's two ends."""
        return float(np.polyfit(travel[k:], values[k:], 1)[0]) if travel.size - k > 2 else float("nan")

    area = np.array([r["crack_area_mm2"] for r in rows])
    lead = np.array([r["crack_lead_mm"] for r in rows[k:]], dtype=float)
    seg = travel[k:]
    mean_force = float(np.trapezoid(force[k:], seg) / d) if seg.size > 1 else float(force[-1])
    work, fracture = rate("external_work_mJ"), rate("cohesive_dissipation_mJ")
    stored = rate("elastic_energy_mJ", "contact_energy_mJ", "cohesive_stored_mJ")
    dynamic = rate("kinetic_energy_mJ", "damping_dissipation_mJ", "relaxed_kinetic_mJ")
    friction = rate("friction_dissipation_mJ")
    return Cutting(nucleation_travel=nucleation, peak_force=peak, travel=(float(travel[k]), float(travel[-1])),
                   cut_rate=slope(front),
                   lead=float(np.nanmean(lead)) if np.isfinite(lead).any() else float("nan"), force=mean_force,
                   area_rate=slope(area),
                   work=work, fracture=fracture, stored=stored, dynamic=dynamic, friction=friction,
                   residual=work - fracture - stored - dynamic - friction)
