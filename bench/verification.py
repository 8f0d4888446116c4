"""Prints the 3D model against its independent answers:
  1. straight twisted fiber vs the exact layered cylinder: ΔT = 5 °C (linear regime) for several
     α_f / partitions / samplings, and 23 → 122 °C (nonlinear: the 3D model's large-rotation
     kinematics and Green thermal strain vs the linear solution), untwist and blocked torque;
  2. the coil's axial stiffness vs the classical open-coiled spring formula.

    python bench/verification.py
"""

from __future__ import annotations

import math
import os

from tcpa.verification import fiber_vs_analytic, spring_vs_formula


def main() -> None:
    print(f"cores: {os.cpu_count()}")
    print("\n## Straight fiber (d = 1 mm, L = 40 r_f) vs layered cylinder")
    print(f"{'T_end':>6} {'α_f':>5} {'n':>3} {'sampling':>10} {'end':>5} {'ε 3D':>12} {'ε exact':>12} "
          f"{'κ 3D rad/mm':>13} {'κ exact':>13} {'Δκ %':>7} {'M 3D N·mm':>10} {'M exact':>10} {'DOF':>6}")
    cases = [(28.0, a, n, smp, "free") for a in (0.0, 31.0, 42.0, 60.0)
             for n, smp in ((5, "mean"), (20, "mean"), (5, "continuous"))]
    cases += [(28.0, 31.0, 5, "outer", "free"), (28.0, 31.0, 5, "mean", "fixed"),
              (122.0, 31.0, 5, "mean", "free"), (122.0, 31.0, 5, "mean", "fixed"),
              (122.0, 42.0, 5, "mean", "free")]
    for T_end, a, n, smp, end in cases:
        c = fiber_vs_analytic(a, n, smp, T_end=T_end, end_rotation=end)
        dk = 100 * c.twist_error if c.exact_twist_rate else math.nan
        print(f"{T_end:6.0f} {a:5.0f} {n:3d} {smp:>10} {end:>5} {c.axial_strain:12.5e} "
              f"{c.exact_axial_strain:12.5e} {c.twist_rate:13.6e} {c.exact_twist_rate:13.6e} {dk:7.2f} "
              f"{c.torque:10.4e} {c.exact_torque:10.4e} {c.dof:6d}", flush=True)
        if T_end == 122.0 and end == "free":
            print(f"       untwist at 122 °C: {c.twist_rate * 1000 / (2 * math.pi):.3f} turns/m (3D), "
                  f"{c.exact_twist_rate * 1000 / (2 * math.pi):.3f} turns/m (exact, linear)")
    print("\n## Coil axial stiffness vs open-coiled spring formula (α_f = 0, guided end, E11, G12 at 23 °C)")
    print(f"{'D':>6} {'d':>4} {'p':>6} {'N':>3} {'D/d':>5} {'δ 3D mm':>11} {'δ formula':>11} {'diff %':>7}")
    for D, d, p, N in [(10.0, 1.0, 2.0, 6), (8.0, 1.0, 2.0, 6), (4.35, 1.0, 4.57, 5), (3.36, 1.0, 2.0, 5)]:
        s = spring_vs_formula(D, d, p, N)
        print(f"{D:6.2f} {d:4.1f} {p:6.2f} {N:3d} {D / d:5.2f} {s.deflection:11.5e} {s.formula:11.5e} "
              f"{100 * s.error:7.2f}", flush=True)


if __name__ == "__main__":
    main()
