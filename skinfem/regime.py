"""Does inertia matter? The choice between quasi-static and dynamic analysis, from estimates a mechanician would make.

Two numbers decide it for a needle driven at speed v into a layer stack of depth H:

- the needle Mach number v / c_s against the slowest shear wave speed c_s = sqrt(mu / rho) of the layers: the
  skin ahead of the needle is loaded by waves only if it is not small (a stiff tip pushes a material region whose
  kinetic energy scales with (v / c_s)^2 of its strain energy);
- the loading time t_load against the skin's lowest period T_1 = 4 sum(h_i / c_i) (the quarter-wave shear mode of
  the stack, free top and fixed base): a load applied over t_load >> T_1 excites no vibration. t_load is the
  velocity ramp time if there is one, otherwise the time to travel one tip radius.

Quasi-static is chosen when v / c_s < 1e-3 and t_load > 10 T_1 and nothing else needs more: an impact is dynamic
by definition (the needle moves under its own inertia), and so is a fast needle. A slow needle with a crack gets the
hybrid analysis (:mod:`skinfem.hybrid`): quasi-static steps, and only a step quasi-static Newton cannot take (the
puncture is a snap-through: in plane strain quasi-static stepping stops at the snap, 156 um) crossed by
``solver.snap``, dynamic relaxation by default. Measured (the README's Puncture section): in plane strain it equals
the dynamic puncture (force and dissipation within 1 %) in half its wall time (h = 8 um, to 200 um: 22 s against
42 s); in 3D dynamics throughout needs 1e-8 s steps through the snap (hours), the relaxation crosses it in minutes;
the axisymmetric consumed core and Griffith's criterion are built on its settling passes.
"""

from __future__ import annotations

from dataclasses import dataclass

MACH_LIMIT = 1e-3
PERIODS_LIMIT = 10.0


@dataclass(frozen=True)
class Regime:
    analysis: str  # the analysis used: "quasi-static", "dynamic" or "hybrid"
    requested: str  # solver.analysis of the scene ("auto", or the override)
    reason: str
    speed_mm_per_s: float
    shear_wave_speed_mm_per_s: float  # slowest layer
    mach: float
    lowest_period_s: float
    loading_time_s: float

    def describe(self) -> str:
        how = "chosen automatically" if self.requested == "auto" else "requested by the scene"
        return (f"analysis: {self.analysis} ({how}): {self.reason}\n"
                f"  needle speed {self.speed_mm_per_s:.4g} mm/s, slowest shear wave speed "
                f"{self.shear_wave_speed_mm_per_s:.4g} mm/s: v/c_s = {self.mach:.3g} "
                f"(quasi-static needs < {MACH_LIMIT:g})\n"
                f"  loading time {self.loading_time_s:.4g} s, lowest skin period {self.lowest_period_s:.4g} s: "
                f"ratio {self.loading_time_s / self.lowest_period_s:.3g} (quasi-static needs > {PERIODS_LIMIT:g})\n")


def estimate(scene) -> Regime:
    """The inertia estimates of ``scene`` and the analysis it gets."""
    layers, m = scene.skin.layers, scene.motion
    c_s = min(layer.shear_wave_speed for layer in layers)
    T1 = 4.0 * sum(layer.thickness_mm / layer.shear_wave_speed for layer in layers)
    v = m.speed
    t_tip = scene.needle.tip_radius_mm / v if v > 0 else float("inf")
    t_load = m.ramp_time_s if (m.drive == "velocity" and m.ramp_time_s > 0) else t_tip
    mach = v / c_s
    slow = mach < MACH_LIMIT and t_load > PERIODS_LIMIT * T1
    if m.drive == "impact":
        choice, reason = "dynamic", "an impact: the needle moves under its own inertia"
    elif scene.cohesive.enabled and scene.consumes_core and scene.cohesive.core_criterion == "griffith":
        choice, reason = "hybrid", ("a consumed core eroded by Griffith's criterion: its trial erosions are static "
                                    "energy balances, quasi-static steps with the snaps crossed")
    elif not slow:
        choice, reason = "dynamic", "inertia matters: fast needle or loading time near the skin's periods"
    elif scene.cohesive.enabled:
        choice, reason = "hybrid", ("cracks in slow loading: quasi-static steps, and a step quasi-static Newton "
                                    f"cannot take (crack growth can snap through) crossed by {scene.solver.snap}")
    else:
        choice, reason = "quasi-static", "slow loading: inertia forces are negligible"
    requested = scene.solver.analysis
    if requested != "auto":
        if requested != choice:
            reason = f"override of the automatic choice ({choice}: {reason})"
        choice = requested
    return Regime(choice, requested, reason, v, c_s, mach, T1, t_load)
