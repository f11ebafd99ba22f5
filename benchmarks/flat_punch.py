"""Flat punch convergence (not a test): rigid flat punch of radius a = 20 um on a neo-Hookean block at d = a/20,
force against Boussinesq/Sneddon F = 2 E* a d, for h = 2, 1, 0.5 um (the punch edge is singular).

    env/run python3 benchmarks/flat_punch.py
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from conftest import flat_punch_force, half_space  # noqa: E402

from skinfem.run import run  # noqa: E402

A = 0.02
print("| h (um) | DOFs | wall (s) | F / (2 E* a d) at d = a/20 |")
print("|---|---|---|---|")
for h in (0.002, 0.001, 0.0005):
    s = half_space(shape="frustum", depth=A / 20, h=h, mu=1.0, alpha=2.0)
    t0 = time.perf_counter()
    r = run(s, None, log=lambda m: None)
    row = r.rows[-1]
    ratio = row["reaction_force_N"] / flat_punch_force(s.skin.layers[0], A, row["needle_depth_mm"])
    print(f"| {h * 1e3:.1f} | {r.dofs} | {time.perf_counter() - t0:.1f} | {ratio:.4f} |", flush=True)
