"""Volumetric locking check (not a test): rigid sphere on a homogeneous block at depth R/10, force against
Sneddon's exact solution, for kappa/mu = 20 (skinfem's default), 200 and 2000, with P1, P2 (full integration)
and P2 with the volumetric energy under-integrated (skinfem's default).

    env/run python3 benchmarks/locking.py
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from conftest import half_space  # noqa: E402
from test_indentation import sneddon_sphere_force  # noqa: E402

from skinfem.run import run  # noqa: E402

R = 0.02
print("| kappa/mu | nu | element | DOFs | wall (s) | F / Sneddon at R/10 |")
print("|---|---|---|---|---|---|")
for ratio in (20, 200, 2000):
    for label, mesh in (("P1", dict(degree=1)), ("P2 full", dict(volumetric_integration="full")),
                        ("P2 reduced vol.", dict(volumetric_integration="reduced"))):
        s = half_space(depth=R / 10, h=0.001, mu=1.0, alpha=2.0, mesh=mesh)
        layers = [s.skin.layers[0].model_copy(update=dict(bulk_modulus_MPa=ratio * 1.0))]
        s = s.model_copy(update=dict(skin=s.skin.model_copy(update=dict(layers=layers))))
        t0 = time.perf_counter()
        r = run(s, None, log=lambda m: None)
        row = r.rows[-1]
        ref = sneddon_sphere_force(s.skin.layers[0], R, row["needle_depth_mm"])
        print(f"| {ratio} | {s.skin.layers[0].poisson_ratio:.4f} | {label} | {r.dofs} | "
              f"{time.perf_counter() - t0:.1f} | {row['reaction_force_N'] / ref:.4f} |", flush=True)
