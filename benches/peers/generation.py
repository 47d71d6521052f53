#!/usr/bin/env python3
"""Generation time of the two declaration families of benches/generation.rs in SymPy.

The same systems as `mechgen::codegen::testing::families` (a ring of N masses and springs with
dampers, closed; an N-link pendulum in absolute angles with point masses), derived the way a
practitioner would with SymPy: `sympy.physics.mechanics.LagrangesMethod` for the Lagrange equations
(the ring's Rayleigh dissipation added to the forcing as -dD/dq'), the accelerations by
`mass_matrix.LUsolve(forcing)`, then `lambdify(..., cse=True)`. Less work than mechgen's generation,
which also derives the exact Jacobians and emits Rust.

Each case runs in a fresh interpreter (`--case FAMILY N`) with a time limit; the figure is the wall
time of derivation and lambdify (SymPy's import excluded) and the child's peak resident memory.
Prints a markdown table. Run by hand:

    python3 benches/peers/generation.py [--timeout S]
"""

import argparse
import json
import resource
import subprocess
import sys
import time


def ring_case(n):
    import sympy as sp
    from sympy.physics.mechanics import LagrangesMethod, dynamicsymbols

    m, k, c = sp.symbols("m k c", positive=True)
    x = dynamicsymbols(f"x0:{n}")
    t = dynamicsymbols._t
    xd = [sp.diff(xi, t) for xi in x]
    kinetic = sum(sp.Rational(1, 2) * m * v**2 for v in xd)
    potential = sum(sp.Rational(1, 2) * k * (x[(i + 1) % n] - x[i]) ** 2 for i in range(n))
    dissipation = sum(sp.Rational(1, 2) * c * (xd[(i + 1) % n] - xd[i]) ** 2 for i in range(n))
    lm = LagrangesMethod(kinetic - potential, x)
    lm.form_lagranges_equations()
    forcing = lm.forcing - sp.Matrix([sp.diff(dissipation, v) for v in xd])
    return lm.mass_matrix, forcing, x, xd, [m, k, c]


def pendulum_case(n):
    import sympy as sp
    from sympy.physics.mechanics import LagrangesMethod, dynamicsymbols

    m, l, g = sp.symbols("m l g", positive=True)
    th = dynamicsymbols(f"th0:{n}")
    t = dynamicsymbols._t
    thd = [sp.diff(a, t) for a in th]
    kinetic, potential = 0, 0
    px, py, vx, vy = 0, 0, 0, 0
    for j in range(n):
        px, py = px + l * sp.sin(th[j]), py - l * sp.cos(th[j])
        vx, vy = vx + l * sp.cos(th[j]) * thd[j], vy + l * sp.sin(th[j]) * thd[j]
        kinetic += sp.Rational(1, 2) * m * (vx**2 + vy**2)
        potential += m * g * py
    lm = LagrangesMethod(kinetic - potential, th)
    lm.form_lagranges_equations()
    return lm.mass_matrix, lm.forcing, th, thd, [m, l, g]


def run_case(family, n):
    import sympy as sp

    start = time.perf_counter()
    mass, forcing, q, qd, params = (ring_case if family == "ring" else pendulum_case)(n)
    qdd = mass.LUsolve(forcing)
    qs = sp.symbols(f"q0:{n}")
    vs = sp.symbols(f"v0:{n}")
    # Velocities first: replacing q(t) first would turn q'(t) into a derivative of a plain symbol.
    plain = qdd.subs(dict(zip(qd, vs))).subs(dict(zip(q, qs)))
    sp.lambdify([qs, vs, params], plain, cse=True)
    seconds = time.perf_counter() - start
    peak_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    print(json.dumps({"seconds": seconds, "peak_mb": peak_kb / 1024}))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--timeout", type=float, default=300.0, help="seconds per case (default 300)")
    ap.add_argument("--case", nargs=2, metavar=("FAMILY", "N"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.case:
        run_case(args.case[0], int(args.case[1]))
        return
    import sympy

    print(f"SymPy {sympy.__version__}, Python {sys.version.split()[0]}, time limit {args.timeout:.0f} s per case")
    print()
    print("| family | N | SymPy time (s) | SymPy peak memory (MB) |")
    print("|---|---|---|---|")
    cases = [("pendulum", n) for n in range(1, 11)] + [("ring", n) for n in (10, 25, 50, 100, 200, 400)]
    stopped = set()
    for family, n in cases:
        if family in stopped:
            print(f"| {family} | {n} | not run (a smaller case exceeded the limit) | |", flush=True)
            continue
        cmd = [sys.executable, __file__, "--case", family, str(n)]
        try:
            out = subprocess.run(cmd, capture_output=True, text=True, timeout=args.timeout, check=True)
            r = json.loads(out.stdout.strip().splitlines()[-1])
            print(f"| {family} | {n} | {r['seconds']:.2f} | {r['peak_mb']:.0f} |", flush=True)
        except subprocess.TimeoutExpired:
            stopped.add(family)
            print(f"| {family} | {n} | > {args.timeout:.0f} (stopped) | |", flush=True)


if __name__ == "__main__":
    main()
