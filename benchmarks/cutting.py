"""Wedge cutting on a homogeneous block: the blade's round edge R against the skin's Gc/(mu R).

Plane strain, a neo-Hookean block (mu = 0.1 MPa), a parallel-sided blade with a round edge (R = 20 um, the
rounded-cone with base radius = tip radius), a notch of depth R on the symmetry line, the mode I cohesive law with
the cohesive length 4 mu Gc / Tn^2 held at R (so Tn = 2 mu sqrt(ratio)), no friction, damped implicit dynamics
(generalized-alpha, rho_inf = 0, Rayleigh mass damping) to cross the snaps. For each Gc/(mu R): the travel and
force at which the crack leaves the notch, and over the last 40 % of the travel the cut rate, the front's lead, the
mean force and the energy rates (mJ per mm of travel and per mm of blade, printed as mN/mm). The lead is measured
from the blade's apex; the wedge estimate (skinfem.cutting) from where the blade reaches its full thickness, R above
the apex.

    env/run python3 benchmarks/cutting.py [--quick] [ratio ...]     # the sweep (writes output/cutting.md)
    env/run python3 benchmarks/cutting.py meshes [ratio]            # one ratio on three meshes (cutting_meshes.md)
    env/run python3 benchmarks/cutting.py friction [ratio]          # friction 0, 0.1, 0.3, 0.5 (cutting_friction.md)

``--quick``: the coarse mesh of the test (tests/test_cutting.py).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from skinfem.cutting import law_for, measure, wedge_lead
from skinfem.scene import load_scene
from skinfem.simulation import run

SCENE = Path(__file__).resolve().parent.parent / "demos" / "wedge_cutting.toml"
RATIOS = (0.3, 1.0, 3.0, 10.0, 30.0, 80.0)
QUIET = ["output.render=false", "output.xdmf=false", "output.plots=false"]


def overrides(ratio: float, h: float | None = None) -> list[str]:
    """The scene's cohesive law for Gc/(mu R) = ratio, with the cohesive length 4 mu Gc/Tn^2 = R."""
    scene = load_scene(SCENE)
    Gc, Tn = law_for(ratio, scene.skin.layers[0].shear_modulus, scene.needle.tip_radius_mm)
    out = QUIET + [f"cohesive.normal_toughness_J_per_m2={Gc:.6g}", f"cohesive.normal_strength_MPa={Tn:.6g}"]
    return out + ([f"mesh.size_path_mm={h}"] if h is not None else [])


HEAD = ["| case | leaves the notch at (um) | peak force (mN/mm) | cut rate | lead / R | steady force (mN/mm) | "
        "friction part (mN/mm) | fracture / work | balance error | regime | steps | wall (s) |", "|" + "---|" * 12]


def cases(kind: str, ratio: float) -> None:
    """One ratio over meshes (size along the path) or friction coefficients."""
    variants = ([(f"h = {1e3 * h:g} um", [f"mesh.size_path_mm={h}"]) for h in (0.008, 0.0057, 0.004)]
                if kind == "meshes" else
                [(f"friction {f:g}", [f"contact.friction_coefficient={f}"]) for f in (0.0, 0.1, 0.3, 0.5)])
    lines = [f"Gc/(mu R) = {ratio:g}", ""] + HEAD
    print("\n".join(lines), flush=True)
    for label, extra in variants:
        t0 = time.perf_counter()
        scene = load_scene(SCENE, overrides(ratio) + extra)
        result = run(scene, None, log=lambda m: None)
        m = measure(result.rows, scene.cohesive.notch_depth_mm, 2.0 * scene.mesh.h_path)
        rows = result.rows[next(i for i, r in enumerate(result.rows) if r["needle_travel_mm"] >= m.travel[0]):]
        fric = sum(r["friction_force_N"] for r in rows) / len(rows)
        line = (f"| {label} | {1e3 * m.nucleation_travel:.1f} | {1e3 * m.peak_force:.4g} | {m.cut_rate:.3f} | "
                f"{m.lead / scene.needle.tip_radius_mm:.3f} | {1e3 * m.force:.4g} | {1e3 * fric:.3g} | "
                f"{m.fracture / m.work:.3f} | {m.balance_error:.1e} | {m.regime} | {len(result.rows)} | "
                f"{time.perf_counter() - t0:.0f} |")
        lines.append(line)
        print(line, flush=True)
    out = Path(__file__).resolve().parent / "output" / f"cutting_{kind}.md"
    out.write_text(f"# benchmarks/cutting.py {kind} {ratio:g}\n\n" + "\n".join(lines) + "\n")


def main(argv: list[str]) -> None:
    if argv and argv[0] in ("meshes", "friction"):
        cases(argv[0], float(argv[1]) if len(argv) > 1 else 0.3)
        return
    quick = "--quick" in argv
    ratios = [float(a) for a in argv if not a.startswith("--")] or list(RATIOS)
    h = 0.008 if quick else None
    lines = ["| Gc/(mu R) | Tn/mu | wedge estimate l/R | leaves the notch at (um) | peak force (mN/mm) | "
             "cut rate | lead / R | (lead + R) / R | steady force (mN/mm) | rates (mN/mm): work | fracture | stored | "
             "dynamic | residual | regime | steps | wall (s) |", "|" + "---|" * 17]
    print("\n".join(lines), flush=True)
    for ratio in ratios:
        t0 = time.perf_counter()
        scene = load_scene(SCENE, overrides(ratio, h))
        result = run(scene, None, log=lambda m: None)
        R = scene.needle.tip_radius_mm
        m = measure(result.rows, scene.cohesive.notch_depth_mm, 2.0 * scene.mesh.h_path)
        line = (f"| {ratio:g} | {2 * ratio**0.5:.3g} | {wedge_lead(ratio):.3g} | {1e3 * m.nucleation_travel:.1f} | "
                f"{1e3 * m.peak_force:.3g} | {m.cut_rate:.2f} | {m.lead / R:.2f} | {m.lead / R + 1:.2f} | "
                f"{1e3 * m.force:.3g} | "
                f"{1e3 * m.work:.3g} | {1e3 * m.fracture:.3g} | {1e3 * m.stored:.3g} | {1e3 * m.dynamic:.3g} | "
                f"{1e3 * m.residual:.2g} | "
                f"{m.regime} | {len(result.rows)} | {time.perf_counter() - t0:.0f} |")
        lines.append(line)
        print(line, flush=True)
    out = Path(__file__).resolve().parent / "output" / "cutting.md"
    out.write_text(f"# benchmarks/cutting.py{' --quick' if quick else ''}\n\n" + "\n".join(lines) + "\n")


if __name__ == "__main__":
    main(sys.argv[1:])
