#!/usr/bin/env python3
"""Peer comparison: the two shipped McPherson right-hand sides built with CasADi and sympy.

The models are those of generated/models/mcpherson_paper.mech and mcpherson_exact.mech, rebuilt here
from the declarations' equations (docs/mcpherson.md#the-paper-model and docs/mcpherson.md#the-exact-model) without using any mechgen code:

* paper: Eq. (3)-(11) solved by sympy with exact rational constants, so the 0/0 of the printed
  formulas at Zs = 0 cancels (docs/mcpherson.md#cancelling-the-removable-singularity) and the mass matrix is constant; then the
  Lagrange equations of Eq. (27)-(29) (velocity products dropped: with a constant mass matrix there
  are none). sympy derives it; CasADi SX receives the sympy expressions.
* exact: the pose (YC, beta) from the two constraints of section 11 by 3 unrolled Newton steps from
  a quadratic Taylor start in (zs, zu), then the full Euler-Lagrange equations with the implicit-
  function Jacobian J = -Phi_x^-1 Phi_q and the bias -Phi_x^-1 [z'^T Hess(Phi) z']. The derivation
  is written once against a tiny backend (sin, cos, sqrt, d/dv) and run in CasADi SX (for C code)
  and in sympy (for lambdify).

CasADi's C (gcc -O3 -march=native) and sympy.lambdify are timed per call over 4096 fixed states and
compared value by value with `mechgen eval`, then set beside `mechgen bench --json`.
Run through run.sh, which sets up the venv; see README.md.
"""

import argparse
import csv
import datetime
import json
import math
import os
import platform
import re
import subprocess
import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np
import sympy as sp

N_STATES = 4096
STATE_COLS = ["zs", "zu", "zs_dot", "zu_dot", "zr", "zr_dot"]
# Table II, in the order of the `parameter` lines of both declarations.
PARAM_NAMES = ["ms", "mu", "ks", "bs", "kt", "ktl", "bt", "R", "IC"]
TABLE2 = ["439.4", "42.3", "38404", "3593.4", "310000", "190000", "3100", "0.3", "1.0"]
# Relative tolerance of the value check, with the denominator floored at REL_FLOOR * max|column|.
REL_TOL = 1e-9
REL_FLOOR = 1e-6
MODELS = {"paper": "mcpherson-paper", "exact": "mcpherson-exact"}


# --------------------------------------------------------------------------------------------------
# States: the splitmix64 sequence of benches/paper.rs (seed 0x5eed), so the set is the one mechgen's
# own bench uses: 0.001 <= |zs| <= 0.08, zu in +-0.08 m, velocities in +-1 m/s, zr in +-0.05 m.


def make_states(n=N_STATES):
    mask = (1 << 64) - 1
    s = 0x5EED

    def nxt():
        nonlocal s
        s = (s + 0x9E3779B97F4A7C15) & mask
        z = s
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & mask
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & mask
        return ((z ^ (z >> 31)) >> 11) / float(1 << 53)

    rows = []
    for _ in range(n):
        zs = 0.001 + 0.079 * nxt()
        sign = -1.0 if nxt() < 0.5 else 1.0
        rows.append([sign * zs, 0.16 * nxt() - 0.08, 2.0 * nxt() - 1.0, 2.0 * nxt() - 1.0,
                     0.1 * nxt() - 0.05, 2.0 * nxt() - 1.0])
    return rows


def write_csv(path, header, rows):
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for r in rows:
            w.writerow([repr(float(v)) for v in r])


def read_csv(path):
    """The numeric columns of a CSV by bare name; `mechgen eval`'s `status` column must say `ok`."""
    with open(path, newline="") as fh:
        rd = csv.reader(fh)
        header = next(rd)
        keep = [i for i, name in enumerate(header) if name != "status"]
        rows = []
        for r in rd:
            if "status" in header and r[header.index("status")] != "ok":
                raise SystemExit(f"{path}: a row's status is {r[header.index('status')]!r}")
            rows.append([float(r[i]) for i in keep])
    # `mechgen eval` writes each column's unit after its name: `zs_ddot [m/s^2]`.
    return [header[i].split(" [")[0] for i in keep], rows


# --------------------------------------------------------------------------------------------------
# The paper model in sympy (exact rationals), Eq. (3)-(11), (23), (27)-(33).


def paper_sympy(params):
    """Returns (q, qd, u, ud) symbols and [zs_ddot, zu_ddot]; `params` maps names to sympy values."""
    R = sp.Rational
    zs, zu, zsd, zud, zr, zrd = sp.symbols("zs zu zs_dot zu_dot zr zr_dot", real=True)
    YC0, ZC0, YN0, ZN0 = R("0.4279"), R("0.0388"), R("0.2341"), R("0.1803")
    YP0, ZP0, YT0, ZT0 = R("0.2490"), R("-0.0608"), R("0.2179"), R("0.3782")
    YM0, ZM0 = R("0.2049"), R("0.5249")
    a, b, c, d = YN0 - YC0, ZN0 - ZC0, YT0 - YC0, ZT0 - ZC0
    e, f = YP0 - YC0, ZP0 - ZC0
    n = YP0**2 + ZP0**2
    L1 = sp.sqrt(n)
    theta0 = sp.atan2(ZP0, YP0)
    L = sp.nsimplify(sp.simplify(L1 * sp.sin(theta0)))
    m = sp.nsimplify(sp.simplify(-L1 * sp.cos(theta0)))
    # Section 3: L = ZP0 and m = -YP0 exactly, hence a' = L YP0 + m ZP0 = 0 (section 8).
    assert L == ZP0 and m == -YP0, (L, m)
    k = 2 * (YP0 * ZM0 - ZP0 * YM0)
    L03 = sp.sqrt((YP0 - YM0) ** 2 + (ZP0 - ZM0) ** 2)

    YN, ZN, YT, ZT, YP, ZP, YC, beta, th = sp.symbols("YN ZN YT ZT YP ZP YC beta theta_ccw")
    eqs = [
        sp.Eq(YN - YC - b * beta, a),  # (3)
        sp.Eq(ZN + a * beta, ZN0 + zu),  # (4)
        sp.Eq(YT - YC - d * beta, c),  # (5)
        sp.Eq(ZT + c * beta, ZT0 + zu),  # (6)
        sp.Eq(YP - YC - f * beta, e),  # (7)
        sp.Eq(ZP + e * beta, ZP0 + zu),  # (8)
        sp.Eq(YP0 * YP + (ZP0 - 2 * zs) * ZP, n - ZP0 * zs),  # (9)
        sp.Eq(YP + L * th, -m),  # (10)
        sp.Eq(ZP + m * th, L + zs),  # (11)
    ]
    sol = sp.solve(eqs, [YN, ZN, YT, ZT, YP, ZP, YC, beta, th], dict=True)
    assert len(sol) == 1
    sol = {kk: sp.cancel(v) for kk, v in sol[0].items()}
    for kk, v in sol.items():
        # The removable 0/0 has cancelled: every dependent is a polynomial in (zs, zu).
        assert sp.denom(sp.together(v)).free_symbols == set(), (kk, v)
    yc, bet, theta = sol[YC], sol[beta], -sol[th]

    p = params
    B = L03**2 + k * theta  # (31)-(32)
    l = sp.sqrt(B) - L03  # (30)
    Zt = zu - zr  # (33)
    Ytl = yc - p["R"] * bet - YC0  # (23)
    q, qd = [zs, zu], [zsd, zud]

    def dot(expr):
        return sum(sp.diff(expr, qi) * qdi for qi, qdi in zip(q, qd))

    T = (p["ms"] * zsd**2 + p["mu"] * (dot(yc) ** 2 + zud**2) + p["IC"] * dot(bet) ** 2) / 2  # (27)
    V = (p["ks"] * l**2 + p["kt"] * Zt**2 + p["ktl"] * Ytl**2) / 2  # (28)
    D = (p["bs"] * dot(l) ** 2 + p["bt"] * (zud - zrd) ** 2) / 2  # (29)
    M = [[sp.expand(sp.diff(T, a_, b_)) for b_ in qd] for a_ in qd]
    # The mass matrix is constant (section 8), so dropping velocity products changes nothing.
    assert all(not (M[i][j].free_symbols & {zs, zu}) for i in range(2) for j in range(2))
    h = [sp.diff(V, qi) + sp.diff(D, qdi) for qi, qdi in zip(q, qd)]
    det = M[0][0] * M[1][1] - M[0][1] * M[1][0]
    qdd = [-(M[1][1] * h[0] - M[0][1] * h[1]) / det, -(M[0][0] * h[1] - M[1][0] * h[0]) / det]
    return [zs, zu, zsd, zud, zr, zrd], qdd


def sympy_to_casadi(exprs, symbol_map):
    """Converts sympy expressions to CasADi SX, sharing each distinct subexpression once."""
    memo = {}

    def power(base, n):
        if n < 0:
            return 1 / power(base, -n)
        if n == 1:
            return base
        if n == 2:
            return base * base
        half = power(base, n // 2)
        return half * half * (base if n % 2 else 1)

    def conv(ex):
        if ex in memo:
            return memo[ex]
        if ex.is_Symbol:
            r = symbol_map[ex]
        elif ex.is_Number:
            r = float(ex)
        elif ex.is_Add:
            args = [conv(x) for x in ex.args]
            r = args[0]
            for x in args[1:]:
                r = r + x
        elif ex.is_Mul:
            args = [conv(x) for x in ex.args]
            r = args[0]
            for x in args[1:]:
                r = r * x
        elif ex.is_Pow:
            base, expo = conv(ex.args[0]), ex.args[1]
            if expo.is_Integer:
                r = power(base, int(expo))
            elif expo.is_Rational and expo.q == 2:
                r = power(ca.sqrt(base), int(expo.p))
            else:
                r = base ** float(expo)
        elif isinstance(ex, (sp.sin, sp.cos, sp.atan2)):
            fn = {sp.sin: ca.sin, sp.cos: ca.cos, sp.atan2: ca.atan2}[ex.func]
            r = fn(*[conv(x) for x in ex.args])
        else:
            raise TypeError(f"cannot convert {ex.func}: {ex}")
        memo[ex] = r
        return r

    return [conv(e) for e in exprs]


# --------------------------------------------------------------------------------------------------
# The exact model (docs/mcpherson.md#the-exact-model), written once for both backends.


class CasadiBackend:
    sin, cos, sqrt = staticmethod(ca.sin), staticmethod(ca.cos), staticmethod(ca.sqrt)

    @staticmethod
    def const(text):
        return float(text)

    @staticmethod
    def d(expr, var):
        return ca.jacobian(expr, var)


class SympyBackend:
    sin, cos, sqrt = staticmethod(sp.sin), staticmethod(sp.cos), staticmethod(sp.sqrt)

    @staticmethod
    def const(text):
        return sp.Rational(text)

    @staticmethod
    def d(expr, var):
        return sp.diff(expr, var)


def solve2(A, rhs):
    """A^-1 rhs for a 2x2 A by Cramer's rule (the same in both backends)."""
    det = A[0][0] * A[1][1] - A[0][1] * A[1][0]
    return [(A[1][1] * rhs[0] - A[0][1] * rhs[1]) / det, (A[0][0] * rhs[1] - A[1][0] * rhs[0]) / det]


def exact_geometry(be, x, q, u, p):
    """Constraints Phi(x, q), strut deflection l, tyre deflections, as in mcpherson_exact.mech."""
    c = be.const
    YC0, ZC0, YP0, ZP0 = c("0.4279"), c("0.0388"), c("0.2490"), c("-0.0608")
    YT0, ZT0, YM0, ZM0 = c("0.2179"), c("0.3782"), c("0.2049"), c("0.5249")
    PY, PZ, TY, TZ = YP0 - YC0, ZP0 - ZC0, YT0 - YC0, ZT0 - ZC0
    L1sq = YP0**2 + ZP0**2
    LTM = be.sqrt((YM0 - YT0) ** 2 + (ZM0 - ZT0) ** 2)
    U0Y, U0Z = (YM0 - YT0) / LTM, (ZM0 - ZT0) / LTM
    (YC, beta), (zs, zu) = x, q
    cb, sb = be.cos(beta), be.sin(beta)
    # Body points X = C + Rot(beta) (X0 - C0), Rot(b) = [[cos b, sin b], [-sin b, cos b]] (section 1).
    ZC = ZC0 + zu
    YP, ZP = YC + cb * PY + sb * PZ, ZC - sb * PY + cb * PZ
    YT, ZT = YC + cb * TY + sb * TZ, ZC - sb * TY + cb * TZ
    UY, UZ = cb * U0Y + sb * U0Z, -sb * U0Y + cb * U0Z
    ZM = ZM0 + zs
    phi = [YP**2 + (ZP - zs) ** 2 - L1sq, UY * (ZM - ZT) - UZ * (YM0 - YT)]
    l = be.sqrt((YM0 - YT) ** 2 + (ZM - ZT) ** 2) - LTM
    Ytl = YC - p["R"] * sb - YC0
    Zt = zu - u[0]
    return phi, l, Ytl, Zt


def exact_newton_step(be, x, q, p):
    phi = exact_geometry(be, x, q, [0], p)[0]
    Px = [[be.d(phi[i], x[j]) for j in range(2)] for i in range(2)]
    dx = solve2(Px, phi)
    return [x[0] - dx[0], x[1] - dx[1]]


def exact_kinematics(be, x, q, qd, p):
    """J = -Phi_x^-1 Phi_q and the bias x'' - J q'' = -Phi_x^-1 [z'^T Hess(Phi) z'], z = (x, q)."""
    phi = exact_geometry(be, x, q, [0], p)[0]
    Px = [[be.d(phi[i], x[j]) for j in range(2)] for i in range(2)]
    Pq = [[be.d(phi[i], q[j]) for j in range(2)] for i in range(2)]
    cols = [solve2(Px, [Pq[0][j], Pq[1][j]]) for j in range(2)]
    J = [[-cols[j][i] for j in range(2)] for i in range(2)]
    z = list(x) + list(q)
    zd = [J[0][0] * qd[0] + J[0][1] * qd[1], J[1][0] * qd[0] + J[1][1] * qd[1]] + list(qd)
    w = []
    for i in range(2):
        grad = [be.d(phi[i], v) for v in z]
        w.append(sum(zd[a] * zd[b] * be.d(grad[a], z[b]) for a in range(4) for b in range(4)))
    bias = [-v for v in solve2(Px, w)]
    return J, bias


def exact_rhs_at_pose(be, x, q, qd, u, ud, p):
    """[zs_ddot, zu_ddot] from M q'' + mu gYC bias_YC + IC gb bias_b + grad V + dD/dq' = 0."""
    _, l, Ytl, Zt = exact_geometry(be, x, q, u, p)
    J, bias = exact_kinematics(be, x, q, qd, p)
    gyc, gb = J[0], J[1]

    def total(expr):  # d expr / dq through the implicit pose
        return [be.d(expr, q[j]) + gyc[j] * be.d(expr, x[0]) + gb[j] * be.d(expr, x[1]) for j in range(2)]

    ms, mu, IC = p["ms"], p["mu"], p["IC"]
    M = [[mu * gyc[i] * gyc[j] + IC * gb[i] * gb[j] for j in range(2)] for i in range(2)]
    M[0][0] = M[0][0] + ms
    M[1][1] = M[1][1] + mu
    V = (p["ks"] * l**2 + p["kt"] * Zt**2 + p["ktl"] * Ytl**2) / 2
    gV = total(V)
    dl = total(l)
    l_dot = dl[0] * qd[0] + dl[1] * qd[1]
    Zt_dot = qd[1] - ud[0]
    h = [mu * gyc[j] * bias[0] + IC * gb[j] * bias[1] + gV[j] + p["bs"] * l_dot * dl[j] for j in range(2)]
    h[1] = h[1] + p["bt"] * Zt_dot
    a = solve2(M, h)
    return [-a[0], -a[1]]


def exact_taylor(p):
    """Pose Taylor start x0 + J0 q + q^T H q / 2 at the design point: returns (x0, J0, H[k])."""
    be = CasadiBackend
    x, q, dq = ca.SX.sym("x", 2), ca.SX.sym("q", 2), ca.SX.sym("dq", 2)
    xs, qs, dqs = [x[0], x[1]], [q[0], q[1]], [dq[0], dq[1]]
    J, bias = exact_kinematics(be, xs, qs, dqs, p)
    # bias(dq) is the second derivative of the implicit pose along dq, dq^T H_k dq.
    f = ca.Function("taylor", [x, q, dq], [ca.vertcat(*[J[i][j] for i in range(2) for j in range(2)]),
                                           ca.vertcat(*bias)])
    x0 = [0.4279, 0.0]
    jac, b1 = f(x0, [0, 0], [1, 0])
    _, b2 = f(x0, [0, 0], [0, 1])
    _, b12 = f(x0, [0, 0], [1, 1])
    jac, b1, b2, b12 = (np.array(v).ravel() for v in (jac, b1, b2, b12))
    # Check the start point really is the design pose.
    phi0 = exact_geometry(be, x0, [0.0, 0.0], [0.0], p)[0]
    assert max(abs(float(v)) for v in phi0) < 1e-15
    # Plain floats, so the lambdified Python path does not compute in numpy scalars.
    H = [[[float(b1[k]), float(b12[k] - b1[k] - b2[k]) / 2], [float(b12[k] - b1[k] - b2[k]) / 2, float(b2[k])]]
         for k in range(2)]
    return x0, jac.reshape(2, 2).tolist(), H


def taylor_start(taylor, zs, zu):
    x0, J0, H = taylor
    return [x0[k] + J0[k][0] * zs + J0[k][1] * zu
            + 0.5 * (H[k][0][0] * zs * zs + 2 * H[k][0][1] * zs * zu + H[k][1][1] * zu * zu) for k in range(2)]


# --------------------------------------------------------------------------------------------------
# CasADi functions and their C code.


def casadi_params(baked):
    if baked:
        return None, {n: float(v) for n, v in zip(PARAM_NAMES, TABLE2)}
    psym = ca.SX.sym("p", len(PARAM_NAMES))
    return psym, {n: psym[i] for i, n in enumerate(PARAM_NAMES)}


def casadi_paper(name, baked):
    psym, p = casadi_params(baked)
    sym_params = {n: sp.Rational(v) for n, v in zip(PARAM_NAMES, TABLE2)} if baked else \
        {n: sp.Symbol(n, positive=True) for n in PARAM_NAMES}
    syms, qdd = paper_sympy(sym_params)
    s = ca.SX.sym("s", 6)
    mapping = {sy: s[i] for i, sy in enumerate(syms)}
    if not baked:
        mapping.update({sym_params[n]: p[n] for n in PARAM_NAMES})
    out = ca.vertcat(*sympy_to_casadi(qdd, mapping))
    ins = [s] if baked else [s, psym]
    return ca.Function(name, ins, [out], ["s"] + ([] if baked else ["p"]), ["qdd"], {"cse": True})


def casadi_exact(name, baked, taylor):
    be = CasadiBackend
    psym, p = casadi_params(baked)
    s = ca.SX.sym("s", 6)
    zs, zu, zsd, zud, zr, zrd = (s[i] for i in range(6))
    xv, qv = ca.SX.sym("x", 2), ca.SX.sym("q", 2)
    step_ins = [xv, qv] + ([] if baked else [psym])
    step = ca.Function("newton", step_ins, [ca.vertcat(*exact_newton_step(be, [xv[0], xv[1]],
                                                                        [qv[0], qv[1]], p))])
    # Derivatives are taken at a symbolic pose; the Newton result is substituted by calling the
    # SX function on it (which inlines it into one expression graph).
    at_pose = ca.Function("at_pose", [xv, s] + ([] if baked else [psym]), [ca.vertcat(*exact_rhs_at_pose(
        be, [xv[0], xv[1]], [zs, zu], [zsd, zud], [zr], [zrd], p))])
    pose = ca.vertcat(*taylor_start(taylor, zs, zu))
    for _ in range(3):
        pose = step(*([pose, ca.vertcat(zs, zu)] + ([] if baked else [psym])))
    qdd = at_pose(*([pose, s] + ([] if baked else [psym])))
    qdd = [qdd[0], qdd[1]]
    ins = [s] if baked else [s, psym]
    names = ["s"] + ([] if baked else ["p"])
    f = ca.Function(name, ins, [ca.vertcat(*qdd)], names, ["qdd"], {"cse": True})
    fpose = ca.Function(name + "_pose", ins, [pose], names, ["pose"], {"cse": True})
    return f, fpose


# --------------------------------------------------------------------------------------------------
# sympy.lambdify: the same expressions as plain Python (math) and numpy.


def lambdify_paper(module):
    params = {n: sp.Rational(v) for n, v in zip(PARAM_NAMES, TABLE2)}
    syms, qdd = paper_sympy(params)
    return sp.lambdify(syms, qdd, modules=module, cse=True)


class LambdifiedExact:
    """The exact model as lambdified pieces: Taylor start, Newton step, rhs at the pose."""

    def __init__(self, module, taylor):
        be = SympyBackend
        p = {n: sp.Rational(v) for n, v in zip(PARAM_NAMES, TABLE2)}
        zs, zu, zsd, zud, zr, zrd, YC, beta = sp.symbols("zs zu zs_dot zu_dot zr zr_dot YC beta", real=True)
        x, q = [YC, beta], [zs, zu]
        self.taylor = taylor
        self.step = sp.lambdify([YC, beta, zs, zu], exact_newton_step(be, x, q, p), modules=module, cse=True)
        qdd = exact_rhs_at_pose(be, x, q, [zsd, zud], [zr], [zrd], p)
        self.at_pose = sp.lambdify([YC, beta, zs, zu, zsd, zud, zr, zrd], qdd, modules=module, cse=True)

    def __call__(self, zs, zu, zsd, zud, zr, zrd):
        yc, beta = taylor_start(self.taylor, zs, zu)
        for _ in range(3):
            yc, beta = self.step(yc, beta, zs, zu)
        return self.at_pose(yc, beta, zs, zu, zsd, zud, zr, zrd)


def time_per_call(fn, states, reps):
    best = math.inf
    sink = 0.0
    for _ in range(reps):
        t0 = time.perf_counter()
        for st in states:
            r = fn(*st)
            sink += r[0] + r[1]
        best = min(best, time.perf_counter() - t0)
    return best / len(states) * 1e9, sink


def time_vectorised(fn, columns, reps):
    best = math.inf
    for _ in range(reps):
        t0 = time.perf_counter()
        r = fn(*columns)
        best = min(best, time.perf_counter() - t0)
    return best / len(columns[0]) * 1e9, r


# --------------------------------------------------------------------------------------------------
# The C harness.

HARNESS = r"""
/* Times CasADi-generated functions over a fixed set of states; generated by benches/peers/peers.py. */
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "peers_casadi.c" /* one translation unit, so gcc may inline */

static volatile double sink;
static const casadi_real PARAMS[9] = {PARAMS_INIT};

static int cmp_double(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

/* One function: write its results for every state, then time whole passes over the states and keep
   the fastest. The function is called directly (same translation unit), so gcc may inline it. */
#define RUN(NAME)                                                                                  \
  static void run_##NAME(const double *S, long n, const char *out_path, double budget) {         \
    casadi_int sz_arg, sz_res, sz_iw, sz_w;                                                        \
    NAME##_work(&sz_arg, &sz_res, &sz_iw, &sz_w);                                                  \
    const casadi_real **arg = malloc((sz_arg + 1) * sizeof *arg);                                  \
    casadi_real **res = malloc((sz_res + 1) * sizeof *res);                                        \
    casadi_int *iw = malloc((sz_iw + 1) * sizeof *iw);                                             \
    casadi_real *w = malloc((sz_w + 1) * sizeof *w);                                               \
    casadi_real out[2];                                                                            \
    if (NAME##_n_in() > 1) arg[1] = PARAMS;                                                        \
    res[0] = out;                                                                                  \
    FILE *fh = fopen(out_path, "w");                                                               \
    fprintf(fh, "zs_ddot,zu_ddot\n");                                                              \
    for (long i = 0; i < n; i++) {                                                                 \
      arg[0] = S + 6 * i;                                                                          \
      NAME(arg, res, iw, w, 0);                                                                    \
      fprintf(fh, "%.17g,%.17g\n", out[0], out[1]);                                                \
    }                                                                                              \
    fclose(fh);                                                                                    \
    double best = 1e300, total = 0.0;                                                              \
    long passes = 0, cap = 1024;                                                                   \
    double *times = malloc(cap * sizeof *times);                                                   \
    while (passes < 20 || total < budget) {                                                        \
      double acc = 0.0, t0 = now();                                                                \
      for (long i = 0; i < n; i++) {                                                               \
        arg[0] = S + 6 * i;                                                                        \
        NAME(arg, res, iw, w, 0);                                                                  \
        acc += out[0] + out[1];                                                                    \
      }                                                                                            \
      double dt = now() - t0;                                                                      \
      sink = acc;                                                                                  \
      if (dt < best) best = dt;                                                                    \
      total += dt;                                                                                 \
      if (passes == cap) times = realloc(times, (cap *= 2) * sizeof *times);                       \
      times[passes++] = dt;                                                                        \
    }                                                                                              \
    qsort(times, passes, sizeof *times, cmp_double);                                               \
    printf("{\"name\": \"%s\", \"ns\": %.4f, \"median_ns\": %.4f, \"passes\": %ld}\n", #NAME,          \
           best / n * 1e9, times[passes / 2] / n * 1e9, passes);                                   \
    free(arg); free(res); free(iw); free(w); free(times);                                          \
  }

FUNCTIONS_RUN

int main(int argc, char **argv) {
  if (argc != 4) {
    fprintf(stderr, "usage: %s STATES.txt OUT_DIR BUDGET_S\n", argv[0]);
    return 2;
  }
  FILE *fh = fopen(argv[1], "r");
  if (!fh) { perror(argv[1]); return 2; }
  long n;
  if (fscanf(fh, "%ld", &n) != 1) return 2;
  double *S = malloc(6 * n * sizeof *S);
  for (long i = 0; i < 6 * n; i++)
    if (fscanf(fh, "%lf", &S[i]) != 1) { fprintf(stderr, "bad states file\n"); return 2; }
  fclose(fh);
  double budget = atof(argv[3]);
  char path[4096];
FUNCTIONS_CALL
  return 0;
}
"""


def build_harness(functions, cdir, cflags):
    cg = ca.CodeGenerator("peers_casadi.c", {"with_header": True})
    for f in functions:
        cg.add(f)
    cg.generate(str(cdir) + os.sep)
    runs = "\n".join(f"RUN({f.name()})" for f in functions)
    calls = "\n".join(
        f'  snprintf(path, sizeof path, "%s/casadi_{f.name()}.csv", argv[2]);\n'
        f"  run_{f.name()}(S, n, path, budget);" for f in functions)
    src = (HARNESS.replace("PARAMS_INIT", ", ".join(TABLE2))
           .replace("FUNCTIONS_RUN", runs).replace("FUNCTIONS_CALL", calls))
    (cdir / "harness.c").write_text(src)
    exe = cdir / "harness"
    cmd = ["gcc", *cflags, "-o", str(exe), str(cdir / "harness.c"), "-lm"]
    subprocess.run(cmd, check=True)
    return exe, " ".join(cmd[:1 + len(cflags)])


# --------------------------------------------------------------------------------------------------
# mechgen.


def cargo(root, args, timeout):
    return subprocess.run(["cargo", "run", "--release", "-q", "--", *args], cwd=root, capture_output=True,
                          text=True, timeout=timeout)


def mechgen_eval(root, model, states_csv, out_csv):
    r = cargo(root, ["eval", "--model", model, "--states", str(states_csv), "-o", str(out_csv)], 600)
    if r.returncode != 0:
        sys.exit(f"mechgen eval --model {model} failed ({r.returncode}):\n{r.stderr}")
    header, rows = read_csv(out_csv)
    return {name: np.array([row[i] for row in rows]) for i, name in enumerate(header)}


def mechgen_bench(root, model, timeout):
    """`mechgen bench --model NAME --json`: one JSON object, or None when the command is not there."""
    try:
        r = cargo(root, ["bench", "--model", model, "--json"], timeout)
    except subprocess.TimeoutExpired:
        print(f"  mechgen bench --model {model}: timed out after {timeout} s", file=sys.stderr)
        return None
    if r.returncode != 0:
        print(f"  mechgen bench --model {model}: exit {r.returncode}: {r.stderr.strip()[:200]}", file=sys.stderr)
        return None
    try:
        obj = json.loads(r.stdout.strip())
    except json.JSONDecodeError:
        print(f"  mechgen bench --model {model}: not one JSON object: {r.stdout[:200]!r}", file=sys.stderr)
        return None
    if not isinstance(obj, dict) or "rhs_ns" not in obj:
        print(f"  mechgen bench --model {model}: no rhs_ns in {obj!r}", file=sys.stderr)
        return None
    return obj


# --------------------------------------------------------------------------------------------------


def max_rel(got, ref):
    """Largest |got - ref| / max(|ref|, REL_FLOOR * max|ref|) over both columns, where, and the
    largest absolute difference."""
    worst, where, worst_abs = 0.0, None, 0.0
    for col, (g, r) in enumerate(zip(got, ref)):
        g, r = np.asarray(g, dtype=float), np.asarray(r, dtype=float)
        if not np.all(np.isfinite(g)):
            return math.inf, (col, int(np.argmax(~np.isfinite(g)))), math.inf
        den = np.maximum(np.abs(r), REL_FLOOR * np.max(np.abs(r)))
        rel = np.abs(g - r) / den
        i = int(np.argmax(rel))
        worst_abs = max(worst_abs, float(np.max(np.abs(g - r))))
        if rel[i] > worst:
            worst, where = float(rel[i]), (col, i)
    return worst, where, worst_abs


def op_counts(f):
    """The instructions of an SX function, grouped like mechgen's RHS_OPS."""
    names = {getattr(ca, n): n[3:] for n in dir(ca) if n.startswith("OP_") and isinstance(getattr(ca, n), int)}
    groups = {"add": {"ADD", "SUB", "NEG"}, "mul": {"MUL", "SQ", "TWICE"}, "div": {"DIV", "INV"},
              "sqrt": {"SQRT"}, "trig": {"SIN", "COS", "TAN", "ATAN2", "ASIN", "ACOS", "ATAN"}}
    count = {g: 0 for g in groups}
    other = 0
    for k in range(f.n_instructions()):
        op = names.get(f.instruction_id(k), "?")
        if op in {"CONST", "INPUT", "OUTPUT", "PARAMETER"}:
            continue
        for g, members in groups.items():
            if op in members:
                count[g] += 1
                break
        else:
            other += 1
    return ", ".join(f"{v} {g}" for g, v in count.items()) + f", {other} other"


def fmt_ns(v):
    if v is None:
        return "n/a"
    return f"{v:.1f}" if v >= 10 else f"{v:.2f}"


def machine_info():
    model = "unknown"
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
        m = re.search(r"Model name:\s*(.+)", out)
        model = m.group(1).strip() if m else model
    except OSError:
        pass
    gcc = subprocess.run(["gcc", "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    return model, gcc


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", type=Path, default=Path(__file__).resolve().parents[2])
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--budget", type=float, default=1.0, help="seconds of timing per C function")
    ap.add_argument("--sympy-reps", type=int, default=3, help="passes over the states per sympy timing")
    ap.add_argument("--bench-timeout", type=float, default=120, help="seconds allowed for one mechgen bench")
    args = ap.parse_args()
    root = args.root.resolve()
    out = (args.out or root / "target" / "peers").resolve()
    cdir = out / "c"
    cdir.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()

    states = make_states()
    states_csv = out / "states.csv"
    write_csv(states_csv, STATE_COLS, states)
    (cdir / "states.txt").write_text(f"{len(states)}\n" + "\n".join(" ".join(repr(v) for v in r) for r in states)
                                     + "\n")
    cols = [np.array([r[i] for r in states]) for i in range(6)]
    params = {n: float(v) for n, v in zip(PARAM_NAMES, TABLE2)}

    print("building the models (sympy, CasADi) ...", file=sys.stderr)
    t0 = time.perf_counter()
    taylor = exact_taylor(params)
    f_paper = casadi_paper("paper_rhs", baked=True)
    f_paper_p = casadi_paper("paper_rhs_p", baked=False)
    f_exact, f_exact_pose = casadi_exact("exact_rhs", True, taylor)
    f_exact_p, _ = casadi_exact("exact_rhs_p", False, taylor)
    functions = [f_paper, f_paper_p, f_exact, f_exact_p]
    t_build = time.perf_counter() - t0

    phases = {}
    t_phase = time.perf_counter()

    def phase(name):
        nonlocal t_phase
        now = time.perf_counter()
        phases[name] = now - t_phase
        t_phase = now

    print("generating C and compiling ...", file=sys.stderr)
    cflags = ["-O3", "-march=native"]
    exe, cc_line = build_harness(functions, cdir, cflags)

    phase("C generation and gcc")
    print("timing CasADi C ...", file=sys.stderr)
    r = subprocess.run([str(exe), str(cdir / "states.txt"), str(cdir), str(args.budget)], check=True,
                       capture_output=True, text=True)
    casadi_ns, casadi_median = {}, {}
    for line in r.stdout.splitlines():
        obj = json.loads(line)
        casadi_ns[obj["name"]] = obj["ns"]
        casadi_median[obj["name"]] = obj["median_ns"]
    casadi_vals = {}
    for f in functions:
        _, rows = read_csv(cdir / f"casadi_{f.name()}.csv")
        casadi_vals[f.name()] = [np.array([row[0] for row in rows]), np.array([row[1] for row in rows])]

    phase("CasADi C timing")
    print("building and timing sympy.lambdify ...", file=sys.stderr)
    t0 = time.perf_counter()
    lam = {
        ("paper", "math"): lambdify_paper("math"),
        ("paper", "numpy"): lambdify_paper("numpy"),
        ("exact", "math"): LambdifiedExact("math", taylor),
        ("exact", "numpy"): LambdifiedExact("numpy", taylor),
    }
    t_lambdify = time.perf_counter() - t0
    sympy_ns, sympy_vals = {}, {}
    for model in MODELS:
        fn = lam[(model, "math")]
        ns, _ = time_per_call(fn, states, args.sympy_reps)
        sympy_ns[(model, "math")] = ns
        vals = [fn(*st) for st in states]
        sympy_vals[(model, "math")] = [np.array([v[0] for v in vals]), np.array([v[1] for v in vals])]
        ns, res = time_vectorised(lam[(model, "numpy")], cols, 20)
        sympy_ns[(model, "numpy")] = ns
        sympy_vals[(model, "numpy")] = [np.asarray(res[0]), np.asarray(res[1])]

    phase("sympy lambdify and timing")
    print("mechgen eval ...", file=sys.stderr)
    ref = {m: mechgen_eval(root, name, states_csv, out / f"mechgen_{m}.csv") for m, name in MODELS.items()}

    # Value check against mechgen.
    checks = []
    for model in MODELS:
        want = [ref[model]["zs_ddot"], ref[model]["zu_ddot"]]
        peers = [(f"CasADi C `{model}_rhs` (Table II baked in)", casadi_vals[f"{model}_rhs"]),
                 (f"CasADi C `{model}_rhs_p` (parameters as input)", casadi_vals[f"{model}_rhs_p"]),
                 ("sympy.lambdify (math)", sympy_vals[(model, "math")]),
                 ("sympy.lambdify (numpy)", sympy_vals[(model, "numpy")])]
        for label, got in peers:
            rel, where, dabs = max_rel(got, want)
            checks.append((model, label, "zs_ddot, zu_ddot", rel, where, dabs))
    # The pose itself (a diagnostic for the exact model): CasADi's Newton result against mechgen's.
    pose = np.array(f_exact_pose.map(N_STATES)(np.array(states).T))
    rel, where, dabs = max_rel([pose[0], pose[1]], [ref["exact"]["YC"], ref["exact"]["beta"]])
    checks.append(("exact", "CasADi pose (Python eval)", "YC, beta", rel, where, dabs))

    # The derivations against the independent reference states (CasADi's VM).
    ref_csv = root / "tests" / "data" / "reference_states.csv"
    ref_note = f"{ref_csv} not found: not checked"
    if ref_csv.exists():
        worst = 0.0
        count = 0
        with open(ref_csv, newline="") as fh:
            for row in csv.DictReader(fh):
                model = {v: k for k, v in MODELS.items()}.get(row["model"])
                if model is None:
                    continue
                st = [float(row[c]) for c in STATE_COLS]
                got = np.array({"paper": f_paper, "exact": f_exact}[model](st)).ravel()
                for g, c in zip(got, ["zs_ddot", "zu_ddot"]):
                    want = float(row[c])
                    # docs/mcpherson.md#verification: about 1e-9 relative, 1e-12 absolute near zero.
                    worst = max(worst, abs(g - want) / (1e-9 * abs(want) + 1e-12))
                count += 1
        ref_note = (f"CasADi functions (evaluated by CasADi) against `{ref_csv.name}` ({count} states): "
                    f"worst |diff| / (1e-9 |ref| + 1e-12) = {worst:.3f}")
        if not worst <= 1.0:
            sys.exit("REFERENCE CHECK FAILED: " + ref_note)

    phase("mechgen eval and value checks")
    print("mechgen bench --json ...", file=sys.stderr)
    bench = {m: mechgen_bench(root, name, args.bench_timeout) for m, name in MODELS.items()}
    phase("mechgen bench")

    # Report.
    cpu, gcc = machine_info()
    lines = []
    lines.append(f"Peer comparison, {datetime.datetime.now().strftime('%Y-%m-%d %H:%M')}, "
                 f"{N_STATES} states (splitmix64 seed 0x5eed, as benches/paper.rs)")
    lines.append("")
    lines.append(f"- machine: {cpu}, {os.cpu_count()} logical CPUs; {platform.platform()}")
    lines.append(f"- C compiler: {gcc}; flags `{cc_line}`")
    lines.append(f"- casadi {ca.__version__}, sympy {sp.__version__}, numpy {np.__version__}, "
                 f"Python {platform.python_version()}")
    lines.append("")
    lines.append("ns per call of the right-hand side (minimum over passes of 4096 calls):")
    lines.append("")
    lines.append("| model | CasADi C, Table II baked in | CasADi C, params as input | "
                 "sympy lambdify (math), per call | sympy lambdify (numpy), per state of 4096 | "
                 "mechgen `rhs_ns` | mechgen / CasADi (baked, params) |")
    lines.append("|---|---|---|---|---|---|---|")
    ratios = []
    for model in MODELS:
        c1, c2 = casadi_ns[f"{model}_rhs"], casadi_ns[f"{model}_rhs_p"]
        mg = bench[model]["rhs_ns"] if bench[model] else None
        ratio = f"{mg / c1:.2f}, {mg / c2:.2f}" if mg is not None else "n/a"
        ratios.append(f"ratio mechgen/CasADi, {MODELS[model]}: " +
                      (f"{mg / c1:.3f} (CasADi Table II baked in), {mg / c2:.3f} (CasADi params as input)"
                       if mg is not None else "n/a (mechgen bench not available)"))
        lines.append(f"| {MODELS[model]} | {fmt_ns(c1)} | {fmt_ns(c2)} | {fmt_ns(sympy_ns[(model, 'math')])} | "
                     f"{fmt_ns(sympy_ns[(model, 'numpy')])} | {fmt_ns(mg)} | {ratio} |")
    lines.append("")
    lines.extend(ratios)
    lines.append("")
    lines.append("mechgen `bench --json` in full: " + ", ".join(
        f"{MODELS[m]}: {json.dumps(bench[m]) if bench[m] else 'n/a'}" for m in MODELS))
    lines.append("")
    lines.append("CasADi C, median over passes (ns): " + ", ".join(
        f"`{f.name()}` {fmt_ns(casadi_median[f.name()])}" for f in functions))
    lines.append("")
    lines.append("CasADi operations per call (SX instructions after CSE, whole function):")
    lines.append("")
    for f in functions:
        lines.append(f"- `{f.name()}`: {op_counts(f)}")
    lines.append("")
    lines.append(f"Value check against `mechgen eval` (relative, denominator floored at "
                 f"{REL_FLOOR:g} x max|column|; tolerance {REL_TOL:g}):")
    lines.append("")
    lines.append("| model | peer | columns | max rel. difference | where | max abs. difference |")
    lines.append("|---|---|---|---|---|---|")
    failed = []
    for model, label, what, rel, where, dabs in checks:
        at = f"{what.split(', ')[where[0]]}, state {where[1]}" if where else "-"
        lines.append(f"| {MODELS[model]} | {label} | {what} | {rel:.2e} | {at} | {dabs:.1e} |")
        if not rel <= REL_TOL:
            failed.append(f"{MODELS[model]} {label}: {rel:.3e}")
    lines.append("")
    lines.append(ref_note + ".")
    lines.append("")
    lines.append(f"Time: model build {t_build:.1f} s (lambdify {t_lambdify:.1f} s), " +
                 ", ".join(f"{k} {v:.0f} s" for k, v in phases.items()) +
                 f"; whole run {time.perf_counter() - t_start:.0f} s.")
    text = "\n".join(lines) + "\n"
    print(text)
    (out / "results.md").write_text(text)
    if failed:
        sys.exit("VALUE CHECK FAILED (> %g relative): %s" % (REL_TOL, "; ".join(failed)))


if __name__ == "__main__":
    main()
