#!/usr/bin/env python3
"""Checks of the IPOPT reference itself, against things it does not share code with.

1. The spec's dynamics formulas (M, c, G) used by arm_doc_ipopt.forward_dynamics against the
   Euler-Lagrange equations of the two-link arm, derived here by CasADi's automatic
   differentiation from the kinetic and potential energy of the links.
2. The end-effector velocity and acceleration against the derivatives of the fingertip
   position P(q(t)) along a curve, by automatic differentiation.
3. The vectorised raw cost terms against a per-node loop over plain floats written from the
   spec table.
4. The default DOC (q_init (-1.4, 0.2), x_bar 0.55, tf 1, N 50, equal weights) solves, its
   constraints hold and its raw costs are the spec's scales (to 1 %).

Usage: self_check.py CONFIG.yaml. Prints one line per check; exit status 1 if any fails.
"""

import math
import os
import sys

import casadi as ca
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import arm_doc_ipopt as ref  # noqa: E402

SPEC_SCALES = (0.376, 4.02, 0.0437, 0.238, 2.72, 27.8, 7.13)


def lagrange_dynamics(arm):
    """Function (q, dq, ddq) -> tau from T - V of the two links."""
    q, dq, ddq = ca.SX.sym("q", 2), ca.SX.sym("dq", 2), ca.SX.sym("ddq", 2)
    l1, lc1, lc2 = arm["l1"], arm["lc1"], arm["lc2"]
    com1 = lc1 * ca.vertcat(ca.cos(q[0]), ca.sin(q[0]))
    com2 = l1 * ca.vertcat(ca.cos(q[0]), ca.sin(q[0])) + lc2 * ca.vertcat(
        ca.cos(q[0] + q[1]), ca.sin(q[0] + q[1])
    )
    v1, v2 = ca.jtimes(com1, q, dq), ca.jtimes(com2, q, dq)
    kinetic = 0.5 * (
        arm["m1"] * ca.dot(v1, v1)
        + arm["i1"] * dq[0] ** 2
        + arm["m2"] * ca.dot(v2, v2)
        + arm["i2"] * (dq[0] + dq[1]) ** 2
    )
    potential = arm["g"] * (arm["m1"] * com1[1] + arm["m2"] * com2[1])
    lag = kinetic - potential
    p = ca.gradient(lag, dq)  # generalised momentum
    dp_dt = ca.jtimes(p, q, dq) + ca.jtimes(p, dq, ddq)
    tau = dp_dt - ca.gradient(lag, q)
    return ca.Function("tau", [q, dq, ddq], [tau])


def check_dynamics(arm, rng):
    tau_fn = lagrange_dynamics(arm)
    worst = 0.0
    for _ in range(200):
        q = rng.uniform([-1.5, 0.0], [3.1, 2.6])
        dq = rng.uniform(-4.0, 4.0, 2)
        tau = rng.uniform(-30.0, 30.0, 2)
        ddq = np.array(ref.forward_dynamics(arm, q, dq, tau, np))
        back = np.array(tau_fn(q, dq, ddq)).ravel()
        worst = max(worst, np.max(np.abs(back - tau)) / (1.0 + np.max(np.abs(tau))))
    return worst < 1e-12, f"forward dynamics vs Euler-Lagrange: max rel err {worst:.2e}"


def check_kinematics(arm, rng):
    t = ca.SX.sym("t")
    coef = ca.SX.sym("c", 2, 3)  # q(t) = c0 + c1 t + c2 t^2
    q = coef[:, 0] + coef[:, 1] * t + coef[:, 2] * t**2
    p = ca.vertcat(*ref.fingertip(arm, (q[0], q[1]), ca))
    dp = ca.jacobian(p, t)
    ddp = ca.jacobian(dp, t)
    f = ca.Function("p", [coef, t], [q, ca.jacobian(q, t), ca.jacobian(ca.jacobian(q, t), t), dp, ddp])
    worst = 0.0
    for _ in range(100):
        c, tv = rng.normal(size=(2, 3)), rng.uniform()
        qv, dqv, ddqv, dpv, ddpv = (np.array(v).ravel() for v in f(c, tv))
        vel = np.array(ref.ee_velocity(arm, qv, dqv, np))
        acc = np.array(ref.ee_acceleration(arm, qv, dqv, ddqv, np))
        worst = max(worst, np.max(np.abs(vel - dpv)), np.max(np.abs(acc - ddpv)))
    tip = np.array(ref.fingertip(arm, (0.0, 0.0), np))
    ok_tip = np.allclose(tip, [arm["l1"] + arm["l2"], 0.0], atol=1e-15)
    tip = np.array(ref.fingertip(arm, (math.pi / 2, -math.pi / 2), np))
    ok_tip = ok_tip and np.allclose(tip, [arm["l2"], arm["l1"]], atol=1e-15)
    return worst < 1e-12 and ok_tip, f"fingertip, J dq, J a + Jdot dq vs AD: max err {worst:.2e}"


def loop_costs(arm, x, n, bar_x, dt):
    """Raw costs by a plain per-node loop (spec table)."""
    q = [(x[6 * i], x[6 * i + 1]) for i in range(n + 1)]
    dq = [(x[6 * i + 2], x[6 * i + 3]) for i in range(n + 1)]
    tau = [(x[6 * i + 4], x[6 * i + 5]) for i in range(n)]
    l1, l2 = arm["l1"], arm["l2"]
    c = [0.0] * 7
    for i in range(n + 1):
        q1, q12 = q[i][0], q[i][0] + q[i][1]
        jac = ((-l1 * math.sin(q1) - l2 * math.sin(q12), -l2 * math.sin(q12)),
               (l1 * math.cos(q1) + l2 * math.cos(q12), l2 * math.cos(q12)))
        v = [jac[r][0] * dq[i][0] + jac[r][1] * dq[i][1] for r in range(2)]
        c[0] += dq[i][0] ** 2 + dq[i][1] ** 2
        c[2] += (l1 * math.cos(q1) + l2 * math.cos(q12) - bar_x) ** 2
        c[3] += v[0] ** 2 + v[1] ** 2
        if i == n:
            continue
        a = [(dq[i + 1][j] - dq[i][j]) / dt for j in range(2)]
        w = dq[i][0] + dq[i][1]
        jd = (-l1 * math.cos(q1) * dq[i][0] ** 2 - l2 * math.cos(q12) * w**2,
              -l1 * math.sin(q1) * dq[i][0] ** 2 - l2 * math.sin(q12) * w**2)
        e = [jac[r][0] * a[0] + jac[r][1] * a[1] + jd[r] for r in range(2)]
        c[1] += a[0] ** 2 + a[1] ** 2
        c[4] += e[0] ** 2 + e[1] ** 2
        c[5] += tau[i][0] ** 2 + tau[i][1] ** 2
        c[6] += (dq[i][0] * tau[i][0]) ** 2 + (dq[i][1] * tau[i][1]) ** 2
    return [dt * v for v in c]


def check_costs(arm, rng):
    worst = 0.0
    for n in (2, 3, 7):
        x = rng.normal(size=6 * n + 4)
        dt, bar_x = 0.7 / n, 0.5
        q, dq, tau = ref.split(x, n)
        vec = ref.raw_costs(arm, q, dq, tau, bar_x, dt, np)
        sym_x = ca.SX.sym("x", 6 * n + 4)
        sq, sdq, stau = ref.split(sym_x, n)
        sym = ca.Function("c", [sym_x], [ca.vertcat(*ref.raw_costs(arm, sq, sdq, stau, bar_x, dt, ca))])
        loop = loop_costs(arm, x, n, bar_x, dt)
        for a, b, s in zip(vec, loop, np.array(sym(x)).ravel()):
            worst = max(worst, abs(a - b) / (1.0 + abs(b)), abs(s - b) / (1.0 + abs(b)))
    return worst < 1e-13, f"raw costs (numpy, casadi) vs per-node loop: max rel err {worst:.2e}"


def check_default_doc(config_path):
    w = [1.0 / 7.0] * 7
    case = {"q_init": [-1.4, 0.2], "bar_x": 0.55, "duration": 1.0, "nodes": 50, "weights": w}
    out = ref.run({"config": config_path, "cases": [case]})["cases"][0]
    rel = [abs(out["costs"][name] / s - 1.0) for name, s in zip(ref.COST_NAMES, SPEC_SCALES)]
    feas = max(out["checks"].values())
    ok = out["success"] and max(rel) < 0.01 and feas < 1e-9
    costs = ", ".join(f"{name} {out['costs'][name]:.6g}" for name in ref.COST_NAMES)
    return ok, (
        f"default DOC: {out['status']} in {out['iterations']} it, objective "
        f"{out['objective']:.10g}, max constraint residual {feas:.1e}, raw costs: {costs} "
        f"(max rel. deviation from spec scales {max(rel):.2e})"
    )


def main():
    if len(sys.argv) != 2:
        print("usage: self_check.py CONFIG.yaml", file=sys.stderr)
        return 2
    try:
        config = ref.load_config(sys.argv[1])
    except ref.InputError as e:
        print(f"self_check: {e}", file=sys.stderr)
        return 2
    rng = np.random.default_rng(20240607)
    results = [
        check_dynamics(config["arm"], rng),
        check_kinematics(config["arm"], rng),
        check_costs(config["arm"], rng),
        check_default_doc(sys.argv[1]),
    ]
    for ok, line in results:
        print(("ok    " if ok else "FAIL  ") + line)
    return 0 if all(ok for ok, _ in results) else 1


if __name__ == "__main__":
    sys.exit(main())
