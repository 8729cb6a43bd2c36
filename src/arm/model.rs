//! Kinematics and rigid-body dynamics of the planar two-link arm, with exact first and
//! second derivatives.
//!
//! Fingertip `P(q) = l1 e(q1) + l2 e(q1 + q2)` with `e(t) = (cos t, sin t)`. Its velocity
//! `J dq` and acceleration `J a + Jdot dq` share one form: a sum over the links of
//! `l_j R(theta_j) w_j(omega_j, alpha_j)` where `theta_j, omega_j, alpha_j` are the absolute
//! angle, angular velocity and acceleration of link j and `w` is `(1, 0)`, `(0, omega)` or
//! `(-omega^2, alpha)`. [`ArmModel::tip_jacobian`] and [`ArmModel::tip_weighted_hessian`]
//! differentiate that form once for all three.
//!
//! Forward dynamics `FD = M(q)^-1 b` with `b = tau - c(q, dq) - G(q)`; `M` depends on `q2`
//! only, which keeps the Hessian of `lambda^T FD` short (see
//! [`ArmModel::forward_dynamics_hessian`]).

use nalgebra::{Matrix2, Matrix6, SMatrix, Vector2, Vector6};

use super::config::ArmParams;

/// 2 x 6 matrix: derivative of a planar quantity with respect to `(q, dq, tau)` or `(q, dq, a)`.
pub type Matrix2x6 = SMatrix<f64, 2, 6>;

/// Sines and cosines of a joint configuration, computed once per node.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Posture {
    pub s1: f64,
    pub c1: f64,
    pub s2: f64,
    pub c2: f64,
    pub s12: f64,
    pub c12: f64,
}

impl Posture {
    pub fn new(q: [f64; 2]) -> Self {
        let (s1, c1) = q[0].sin_cos();
        let (s2, c2) = q[1].sin_cos();
        // Angle addition instead of a third sin_cos (the evaluations are dominated by them).
        let (s12, c12) = (s1 * c2 + c1 * s2, c1 * c2 - s1 * s2);
        Posture {
            s1,
            c1,
            s2,
            c2,
            s12,
            c12,
        }
    }
}

/// Which time derivative of the fingertip position a tip quantity is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TipOrder {
    /// `P(q)`.
    Position,
    /// `J(q) dq`.
    Velocity,
    /// `J(q) a + Jdot(q, dq) dq`.
    Acceleration,
}

impl TipOrder {
    /// Number of variable types `(q, dq, a)` the quantity depends on.
    fn derivative_types(self) -> usize {
        match self {
            TipOrder::Position => 1,
            TipOrder::Velocity => 2,
            TipOrder::Acceleration => 3,
        }
    }
}

/// Fingertip x (m) of the planar arm with links `l1`, `l2` (m) at joint angles `q` (rad):
/// `l1 cos q1 + l2 cos(q1 + q2)` (the first row of [`ArmModel::fingertip`]).
pub fn fingertip_x(l1: f64, l2: f64, q: [f64; 2]) -> f64 {
    l1 * q[0].cos() + l2 * (q[0] + q[1]).cos()
}

/// Gradient of [`fingertip_x`] with respect to `q` (m/rad): the first row of the fingertip
/// Jacobian, `[-l1 sin q1 - l2 sin(q1 + q2), -l2 sin(q1 + q2)]`.
pub fn fingertip_x_gradient(l1: f64, l2: f64, q: [f64; 2]) -> [f64; 2] {
    let s12 = (q[0] + q[1]).sin();
    [-l1 * q[0].sin() - l2 * s12, -l2 * s12]
}

// The link forms w are (1, 0), (0, omega) and (-omega^2, alpha); with `S` the +90 degree
// rotation (`dR/dtheta = R S`) the derivatives below are `l R S w`, `l R dw/domega`,
// `l R dw/dalpha`, written out so that no work goes into the structural zeros.

/// The arm as an immutable model: the parameters folded into the constants of `M`, `c`, `G`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmModel {
    params: ArmParams,
    /// `M11 = a + 2 b cos q2`, `M12 = d + b cos q2`, `M22 = d`, `h = b sin q2`.
    a: f64,
    b: f64,
    d: f64,
    /// `G1 = g1 cos q1 + g2 cos(q1 + q2)`, `G2 = g2 cos(q1 + q2)`.
    g1: f64,
    g2: f64,
}

impl ArmModel {
    pub fn new(p: &ArmParams) -> Self {
        ArmModel {
            params: *p,
            a: p.i1 + p.i2 + p.m1 * p.lc1 * p.lc1 + p.m2 * (p.l1 * p.l1 + p.lc2 * p.lc2),
            b: p.m2 * p.l1 * p.lc2,
            d: p.i2 + p.m2 * p.lc2 * p.lc2,
            g1: (p.m1 * p.lc1 + p.m2 * p.l1) * p.g,
            g2: p.m2 * p.lc2 * p.g,
        }
    }

    pub fn params(&self) -> &ArmParams {
        &self.params
    }

    /// Fingertip position `P(q)`.
    pub fn fingertip(&self, q: [f64; 2]) -> Vector2<f64> {
        let p = Posture::new(q);
        let (l1, l2) = (self.params.l1, self.params.l2);
        Vector2::new(fingertip_x(l1, l2, q), l1 * p.s1 + l2 * p.s12)
    }

    /// Fingertip Jacobian `J(q) = dP/dq`.
    pub fn jacobian(&self, q: [f64; 2]) -> Matrix2<f64> {
        let p = Posture::new(q);
        let (l1, l2) = (self.params.l1, self.params.l2);
        let dx = fingertip_x_gradient(l1, l2, q);
        Matrix2::new(dx[0], dx[1], l1 * p.c1 + l2 * p.c12, l2 * p.c12)
    }

    /// `Jdot(q, dq) dq`, the velocity-product part of the fingertip acceleration.
    pub fn jdot_dq(&self, q: [f64; 2], dq: [f64; 2]) -> Vector2<f64> {
        self.tip(&Posture::new(q), TipOrder::Acceleration, dq, [0.0; 2])
    }

    /// A tip quantity (position, velocity or acceleration) at a posture.
    #[inline(always)]
    pub fn tip(&self, p: &Posture, order: TipOrder, dq: [f64; 2], a: [f64; 2]) -> Vector2<f64> {
        let omega = [dq[0], dq[0] + dq[1]];
        let alpha = [a[0], a[0] + a[1]];
        let links = [(p.c1, p.s1, self.params.l1), (p.c12, p.s12, self.params.l2)];
        let mut v = Vector2::zeros();
        for (j, &(c, s, l)) in links.iter().enumerate() {
            v += l * match order {
                TipOrder::Position => Vector2::new(c, s),
                TipOrder::Velocity => Vector2::new(-(s * omega[j]), c * omega[j]),
                TipOrder::Acceleration => {
                    let wx = -omega[j] * omega[j];
                    Vector2::new(c * wx - s * alpha[j], s * wx + c * alpha[j])
                }
            };
        }
        v
    }

    /// A tip quantity and its 2 x 6 Jacobian with respect to `z = (q, dq, a)`.
    ///
    /// Written out per order so that no work is spent on the structural zeros of the link
    /// forms; the nonzero entries are computed with exactly the operations of the generic
    /// form `l R(theta) w` (see the module documentation).
    #[inline(always)]
    pub fn tip_jacobian(
        &self,
        p: &Posture,
        order: TipOrder,
        dq: [f64; 2],
        a: [f64; 2],
    ) -> (Vector2<f64>, Matrix2x6) {
        let omega = [dq[0], dq[0] + dq[1]];
        let alpha = [a[0], a[0] + a[1]];
        let links = [(p.c1, p.s1, self.params.l1), (p.c12, p.s12, self.params.l2)];
        // Per link: the value and its derivatives in (theta_j, omega_j, alpha_j).
        let mut d = [[Vector2::zeros(); 4]; 2];
        for (j, &(c, s, l)) in links.iter().enumerate() {
            d[j] = match order {
                TipOrder::Position => [
                    l * Vector2::new(c, s),
                    l * Vector2::new(-s, c),
                    Vector2::zeros(),
                    Vector2::zeros(),
                ],
                TipOrder::Velocity => {
                    let o = omega[j];
                    [
                        l * Vector2::new(-(s * o), c * o),
                        l * Vector2::new(c * (-o), s * (-o)),
                        l * Vector2::new(-s, c),
                        Vector2::zeros(),
                    ]
                }
                TipOrder::Acceleration => {
                    let (o, al) = (omega[j], alpha[j]);
                    let wx = -o * o;
                    let wo = -2.0 * o;
                    [
                        l * Vector2::new(c * wx - s * al, s * wx + c * al),
                        l * Vector2::new(c * (-al) - s * wx, s * (-al) + c * wx),
                        l * Vector2::new(c * wo, s * wo),
                        l * Vector2::new(-s, c),
                    ]
                }
            };
        }
        let types = order.derivative_types();
        let mut jac = Matrix2x6::zeros();
        // theta_j = sum_{k <= j} q_k (and likewise omega, alpha): link 1 feeds the column
        // of joint 1, link 2 those of both joints.
        for t in 0..types {
            jac.set_column(2 * t, &(d[0][t + 1] + d[1][t + 1]));
            jac.set_column(2 * t + 1, &d[1][t + 1]);
        }
        (d[0][0] + d[1][0], jac)
    }

    /// Hessian (6 x 6, in `z = (q, dq, a)`) of `rho^T tip(z)` for a fixed 2-vector `rho`.
    /// Only the blocks of the variables the order depends on are nonzero.
    #[inline(always)]
    pub fn tip_weighted_hessian(
        &self,
        p: &Posture,
        order: TipOrder,
        dq: [f64; 2],
        a: [f64; 2],
        rho: Vector2<f64>,
    ) -> Matrix6<f64> {
        let omega = [dq[0], dq[0] + dq[1]];
        let alpha = [a[0], a[0] + a[1]];
        let links = [(p.c1, p.s1, self.params.l1), (p.c12, p.s12, self.params.l2)];
        // (theta, omega, alpha) link Hessians; omega-alpha and alpha-alpha vanish.
        let mut link = [[[0.0; 3]; 3]; 2];
        for (j, &(c, s, l)) in links.iter().enumerate() {
            // rho in the link frame: rho^T R w = u^T w.
            let u = Vector2::new(c * rho.x + s * rho.y, -s * rho.x + c * rho.y);
            link[j] = match order {
                TipOrder::Position => [[-l * u.x, 0.0, 0.0], [0.0; 3], [0.0; 3]],
                TipOrder::Velocity => {
                    let tt = -l * (u.y * omega[j]);
                    let to = l * (-u.x);
                    [[tt, to, 0.0], [to, 0.0, 0.0], [0.0; 3]]
                }
                TipOrder::Acceleration => {
                    let o = omega[j];
                    let tt = -l * (u.x * (-o * o) + u.y * alpha[j]);
                    let to = l * (u.y * (-2.0 * o));
                    let ta = l * (-u.x);
                    let oo = l * (u.x * -2.0);
                    [[tt, to, ta], [to, oo, 0.0], [ta, 0.0, 0.0]]
                }
            };
        }
        let types = order.derivative_types();
        let mut h = Matrix6::zeros();
        // Link 1 feeds joint 1 only; link 2 feeds both joints of every type.
        for t1 in 0..types {
            for t2 in 0..types {
                let v2 = link[1][t1][t2];
                h[(2 * t1, 2 * t2)] = link[0][t1][t2] + v2;
                h[(2 * t1 + 1, 2 * t2)] = v2;
                h[(2 * t1, 2 * t2 + 1)] = v2;
                h[(2 * t1 + 1, 2 * t2 + 1)] = v2;
            }
        }
        h
    }

    /// Mass matrix `M(q)` (depends on `q2` only).
    pub fn mass_matrix(&self, q: [f64; 2]) -> Matrix2<f64> {
        self.mass_at(q[1].cos())
    }

    fn mass_at(&self, c2: f64) -> Matrix2<f64> {
        let m12 = self.d + self.b * c2;
        Matrix2::new(self.a + 2.0 * self.b * c2, m12, m12, self.d)
    }

    /// Coriolis and centrifugal torques `c(q, dq)`.
    pub fn coriolis(&self, q: [f64; 2], dq: [f64; 2]) -> Vector2<f64> {
        let h = self.b * q[1].sin();
        Vector2::new(-h * dq[1] * (2.0 * dq[0] + dq[1]), h * dq[0] * dq[0])
    }

    /// Gravity torques `G(q)`.
    pub fn gravity(&self, q: [f64; 2]) -> Vector2<f64> {
        self.gravity_at(&Posture::new(q))
    }

    fn gravity_at(&self, p: &Posture) -> Vector2<f64> {
        Vector2::new(self.g1 * p.c1 + self.g2 * p.c12, self.g2 * p.c12)
    }

    /// `b = tau - c - G`.
    fn bias_at(&self, p: &Posture, dq: [f64; 2], tau: [f64; 2]) -> Vector2<f64> {
        let h = self.b * p.s2;
        let c = Vector2::new(-h * dq[1] * (2.0 * dq[0] + dq[1]), h * dq[0] * dq[0]);
        Vector2::new(tau[0], tau[1]) - c - self.gravity_at(p)
    }

    /// Forward dynamics `ddq = M^-1 (tau - c - G)`.
    pub fn forward_dynamics(&self, q: [f64; 2], dq: [f64; 2], tau: [f64; 2]) -> Vector2<f64> {
        self.forward_dynamics_at(&Posture::new(q), dq, tau)
    }

    pub fn forward_dynamics_at(&self, p: &Posture, dq: [f64; 2], tau: [f64; 2]) -> Vector2<f64> {
        solve2(&self.mass_at(p.c2), self.bias_at(p, dq, tau))
    }

    /// Jacobian (2 x 6) of `b = tau - c - G` with respect to `z = (q, dq, tau)`.
    fn bias_jacobian(&self, p: &Posture, dq: [f64; 2]) -> Matrix2x6 {
        let (h, hp) = (self.b * p.s2, self.b * p.c2);
        let g12 = self.g2 * p.s12;
        let mut jb = Matrix2x6::zeros();
        // -dG/dq1, -dG/dq2 - dc/dq2
        jb[(0, 0)] = self.g1 * p.s1 + g12;
        jb[(1, 0)] = g12;
        jb[(0, 1)] = g12 + hp * dq[1] * (2.0 * dq[0] + dq[1]);
        jb[(1, 1)] = g12 - hp * dq[0] * dq[0];
        // -dc/ddq
        jb[(0, 2)] = 2.0 * h * dq[1];
        jb[(1, 2)] = -2.0 * h * dq[0];
        jb[(0, 3)] = 2.0 * h * (dq[0] + dq[1]);
        jb[(1, 3)] = 0.0;
        jb[(0, 4)] = 1.0;
        jb[(1, 5)] = 1.0;
        jb
    }

    /// `FD(q, dq, tau)` and its 2 x 6 Jacobian with respect to `(q, dq, tau)`.
    pub fn forward_dynamics_jacobian(
        &self,
        q: [f64; 2],
        dq: [f64; 2],
        tau: [f64; 2],
    ) -> (Vector2<f64>, Matrix2x6) {
        self.forward_dynamics_jacobian_at(&Posture::new(q), dq, tau)
    }

    pub fn forward_dynamics_jacobian_at(
        &self,
        p: &Posture,
        dq: [f64; 2],
        tau: [f64; 2],
    ) -> (Vector2<f64>, Matrix2x6) {
        let m = self.mass_at(p.c2);
        let ddq = solve2(&m, self.bias_at(p, dq, tau));
        let mut rhs = self.bias_jacobian(p, dq);
        // dFD/dq2 = M^-1 (db/dq2 - M' ddq)
        let mp = self.mass_derivative(p.s2);
        let col = rhs.column(1) - mp * ddq;
        rhs.set_column(1, &col);
        let minv = inverse2(&m);
        (ddq, minv * rhs)
    }

    fn mass_derivative(&self, s2: f64) -> Matrix2<f64> {
        let bs = self.b * s2;
        Matrix2::new(-2.0 * bs, -bs, -bs, 0.0)
    }

    /// Hessian (6 x 6 in `(q, dq, tau)`) of `lambda^T FD(q, dq, tau)`.
    ///
    /// With `mu = M^-1 lambda` (a function of `q2`), `lambda^T FD = mu^T b`, so
    /// `H = mu^T b_zz + e2 (b_z^T mu')^T + (b_z^T mu') e2^T + e2 e2^T mu''^T b` where e2
    /// selects `q2`, `mu' = -M^-1 M' mu` and `mu'' = -M^-1 (M'' mu + 2 M' mu')`.
    pub fn forward_dynamics_hessian(
        &self,
        q: [f64; 2],
        dq: [f64; 2],
        tau: [f64; 2],
        lambda: Vector2<f64>,
    ) -> Matrix6<f64> {
        self.forward_dynamics_hessian_at(&Posture::new(q), dq, tau, lambda)
    }

    pub fn forward_dynamics_hessian_at(
        &self,
        p: &Posture,
        dq: [f64; 2],
        tau: [f64; 2],
        lambda: Vector2<f64>,
    ) -> Matrix6<f64> {
        let minv = inverse2(&self.mass_at(p.c2));
        let mp = self.mass_derivative(p.s2);
        let bc = self.b * p.c2;
        let mpp = Matrix2::new(-2.0 * bc, -bc, -bc, 0.0);
        let mu = minv * lambda;
        let mu1 = -(minv * (mp * mu));
        let mu2 = -(minv * (mpp * mu + 2.0 * (mp * mu1)));

        let mut h = Matrix6::zeros();
        // mu^T b_zz = -(hess of phi_c + phi_G), phi_c = mu^T c = h(q2) p(dq),
        // phi_G = mu^T G = A cos q1 + B cos(q1 + q2) with mu frozen.
        let (hh, hp, hpp) = (self.b * p.s2, bc, -self.b * p.s2);
        let pv = -mu.x * dq[1] * (2.0 * dq[0] + dq[1]) + mu.y * dq[0] * dq[0];
        let p1 = 2.0 * mu.y * dq[0] - 2.0 * mu.x * dq[1];
        let p2 = -2.0 * mu.x * (dq[0] + dq[1]);
        let big_a = mu.x * self.g1;
        let big_b = (mu.x + mu.y) * self.g2;
        let sym = |h: &mut Matrix6<f64>, i: usize, j: usize, v: f64| {
            h[(i, j)] += v;
            if i != j {
                h[(j, i)] += v;
            }
        };
        sym(&mut h, 1, 1, -hpp * pv);
        sym(&mut h, 1, 2, -hp * p1);
        sym(&mut h, 1, 3, -hp * p2);
        sym(&mut h, 2, 2, -hh * 2.0 * mu.y);
        sym(&mut h, 2, 3, hh * 2.0 * mu.x);
        sym(&mut h, 3, 3, hh * 2.0 * mu.x);
        sym(&mut h, 0, 0, big_a * p.c1 + big_b * p.c12);
        sym(&mut h, 0, 1, big_b * p.c12);
        sym(&mut h, 1, 1, big_b * p.c12);

        let jb = self.bias_jacobian(p, dq);
        let r: Vector6<f64> = jb.transpose() * mu1;
        for k in 0..6 {
            sym(&mut h, 1, k, r[k]);
        }
        // The loop adds r_1 to (1, 1) once; the formula has it twice (e2 r^T + r e2^T).
        h[(1, 1)] += r[1] + mu2.dot(&self.bias_at(p, dq, tau));
        h
    }
}

/// Inverse of a 2 x 2 matrix; `M` is symmetric positive definite for validated parameters.
fn inverse2(m: &Matrix2<f64>) -> Matrix2<f64> {
    let det = m[(0, 0)] * m[(1, 1)] - m[(0, 1)] * m[(1, 0)];
    Matrix2::new(m[(1, 1)], -m[(0, 1)], -m[(1, 0)], m[(0, 0)]) / det
}

fn solve2(m: &Matrix2<f64>, v: Vector2<f64>) -> Vector2<f64> {
    inverse2(m) * v
}
