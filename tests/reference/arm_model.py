"""The planar two-link arm of the pointing DOC, as written in shared/spec/arm-doc.md.

Fingertip position P(q), end-effector velocity J(q) dq and acceleration J(q) a + Jdot(q, dq) dq,
forward dynamics M(q)^-1 (tau - c(q, dq) - G(q)). Used by arm_doc_ipopt.py for CasADi
expressions and numpy checks alike; self_check.py tests it against Euler-Lagrange and AD.
"""

# Every function takes joint quantities as pairs of rows (q1, q2), each a scalar or a row over
# the nodes (numpy arrays or CasADi 1xK matrices), and `lib` (numpy or casadi) for sin/cos.


def fingertip(arm, q, lib):
    """P(q)."""
    c1, s1 = lib.cos(q[0]), lib.sin(q[0])
    c12, s12 = lib.cos(q[0] + q[1]), lib.sin(q[0] + q[1])
    return (arm["l1"] * c1 + arm["l2"] * c12, arm["l1"] * s1 + arm["l2"] * s12)


def ee_velocity(arm, q, dq, lib):
    """J(q) dq."""
    s1, c1 = lib.sin(q[0]), lib.cos(q[0])
    s12, c12 = lib.sin(q[0] + q[1]), lib.cos(q[0] + q[1])
    l1, l2 = arm["l1"], arm["l2"]
    vx = (-l1 * s1 - l2 * s12) * dq[0] - l2 * s12 * dq[1]
    vy = (l1 * c1 + l2 * c12) * dq[0] + l2 * c12 * dq[1]
    return (vx, vy)


def ee_acceleration(arm, q, dq, a, lib):
    """J(q) a + Jdot(q, dq) dq."""
    jx, jy = ee_velocity(arm, q, a, lib)
    l1, l2 = arm["l1"], arm["l2"]
    w12 = dq[0] + dq[1]
    jdx = -l1 * lib.cos(q[0]) * dq[0] ** 2 - l2 * lib.cos(q[0] + q[1]) * w12**2
    jdy = -l1 * lib.sin(q[0]) * dq[0] ** 2 - l2 * lib.sin(q[0] + q[1]) * w12**2
    return (jx + jdx, jy + jdy)


def forward_dynamics(arm, q, dq, tau, lib):
    """ddq = M(q)^-1 (tau - c(q, dq) - G(q)), M inverted in closed form (2x2)."""
    l1, lc1, lc2 = arm["l1"], arm["lc1"], arm["lc2"]
    m1, m2, i1, i2, g = arm["m1"], arm["m2"], arm["i1"], arm["i2"], arm["g"]
    cos2 = lib.cos(q[1])
    m11 = i1 + i2 + m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2.0 * l1 * lc2 * cos2)
    m12 = i2 + m2 * (lc2**2 + l1 * lc2 * cos2)
    m22 = i2 + m2 * lc2**2
    h = m2 * l1 * lc2 * lib.sin(q[1])
    c_1 = -h * dq[1] * (2.0 * dq[0] + dq[1])
    c_2 = h * dq[0] ** 2
    cos12 = lib.cos(q[0] + q[1])
    g_1 = (m1 * lc1 + m2 * l1) * g * lib.cos(q[0]) + m2 * lc2 * g * cos12
    g_2 = m2 * lc2 * g * cos12
    b1 = tau[0] - c_1 - g_1
    b2 = tau[1] - c_2 - g_2
    det = m11 * m22 - m12 * m12
    return ((m22 * b1 - m12 * b2) / det, (m11 * b2 - m12 * b1) / det)
