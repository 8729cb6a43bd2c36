//! The arm model against things we did not derive the same way: fingertip positions at
//! known postures, dynamics rebuilt from link kinematics and energies (Euler-Lagrange with
//! Christoffel symbols), energy conservation and the power balance along simulated motions,
//! and every model derivative against central finite differences.

use nalgebra::{Matrix2, Vector2};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rioc::arm::{ArmConfig, ArmModel, ArmParams, Posture, TipOrder};

fn params() -> ArmParams {
    ArmConfig::default().arm
}

fn model() -> ArmModel {
    ArmModel::new(&params())
}

fn random_state(rng: &mut StdRng) -> ([f64; 2], [f64; 2], [f64; 2]) {
    let q = [rng.random_range(-1.5..3.1), rng.random_range(0.0..2.6)];
    let dq = [rng.random_range(-3.0..3.0), rng.random_range(-3.0..3.0)];
    let tau = [rng.random_range(-20.0..20.0), rng.random_range(-15.0..15.0)];
    (q, dq, tau)
}

fn step(x: f64) -> f64 {
    f64::EPSILON.cbrt() * x.abs().max(1.0)
}

/// Central-difference derivative of a planar function of 6 scalars, as 2 x 6 columns.
fn fd6(z: [f64; 6], f: impl Fn([f64; 6]) -> Vector2<f64>) -> [[f64; 2]; 6] {
    std::array::from_fn(|j| {
        let h = step(z[j]);
        let (mut zp, mut zm) = (z, z);
        zp[j] += h;
        zm[j] -= h;
        let d = (f(zp) - f(zm)) / (2.0 * h);
        [d.x, d.y]
    })
}

fn assert_close(a: f64, b: f64, rtol: f64, what: &str) {
    assert!(
        (a - b).abs() <= rtol * a.abs().max(b.abs()).max(1.0),
        "{what}: {a} vs {b}"
    );
}

#[test]
fn fingertip_at_known_postures() {
    let m = model();
    let half_pi = std::f64::consts::FRAC_PI_2;
    for (q, expected) in [
        ([0.0, 0.0], [0.7, 0.0]),
        ([half_pi, 0.0], [0.0, 0.7]),
        ([0.0, half_pi], [0.3, 0.4]),
        ([-half_pi, half_pi], [0.4, -0.3]),
        ([0.0, std::f64::consts::PI], [-0.1, 0.0]),
    ] {
        let p = m.fingertip(q);
        for k in 0..2 {
            assert!((p[k] - expected[k]).abs() < 1e-12, "P({q:?}) = {p:?}");
        }
    }
}

#[test]
fn kinematic_derivatives_match_finite_differences() {
    let m = model();
    let mut rng = StdRng::seed_from_u64(1);
    for _ in 0..20 {
        let (q, dq, _) = random_state(&mut rng);
        let j = m.jacobian(q);
        // J = dP/dq
        for k in 0..2 {
            let h = step(q[k]);
            let (mut qp, mut qm) = (q, q);
            qp[k] += h;
            qm[k] -= h;
            let d = (m.fingertip(qp) - m.fingertip(qm)) / (2.0 * h);
            for r in 0..2 {
                assert_close(j[(r, k)], d[r], 1e-8, "J");
            }
        }
        // Jdot dq = d/ds [J(q + s dq) dq] at s = 0
        let dqv = Vector2::new(dq[0], dq[1]);
        let h = 1e-5;
        let jd = (m.jacobian([q[0] + h * dq[0], q[1] + h * dq[1]]) * dqv
            - m.jacobian([q[0] - h * dq[0], q[1] - h * dq[1]]) * dqv)
            / (2.0 * h);
        let got = m.jdot_dq(q, dq);
        for r in 0..2 {
            assert_close(got[r], jd[r], 1e-7, "Jdot dq");
        }
    }
}

#[test]
fn tip_derivatives_match_finite_differences() {
    let m = model();
    let mut rng = StdRng::seed_from_u64(2);
    for order in [
        TipOrder::Position,
        TipOrder::Velocity,
        TipOrder::Acceleration,
    ] {
        for _ in 0..10 {
            let (q, dq, _) = random_state(&mut rng);
            let a = [rng.random_range(-20.0..20.0), rng.random_range(-20.0..20.0)];
            let z = [q[0], q[1], dq[0], dq[1], a[0], a[1]];
            let tip = |z: [f64; 6]| {
                m.tip(
                    &Posture::new([z[0], z[1]]),
                    order,
                    [z[2], z[3]],
                    [z[4], z[5]],
                )
            };
            let (v, jac) = m.tip_jacobian(&Posture::new(q), order, dq, a);
            assert_eq!(v, tip(z));
            for (col, d) in fd6(z, tip).iter().enumerate() {
                for r in 0..2 {
                    assert_close(jac[(r, col)], d[r], 1e-8, &format!("{order:?} jacobian"));
                }
            }
            let rho = Vector2::new(rng.random_range(-2.0..2.0), rng.random_range(-2.0..2.0));
            let hess = m.tip_weighted_hessian(&Posture::new(q), order, dq, a, rho);
            for row in 0..6 {
                // Row `row` of the Hessian is the gradient of d(rho^T tip)/dz_row.
                let grad_row = |z: [f64; 6]| {
                    let (_, j) = m.tip_jacobian(
                        &Posture::new([z[0], z[1]]),
                        order,
                        [z[2], z[3]],
                        [z[4], z[5]],
                    );
                    Vector2::new(rho.dot(&j.column(row)), 0.0)
                };
                for (col, d) in fd6(z, grad_row).iter().enumerate() {
                    assert_close(hess[(row, col)], d[0], 1e-7, &format!("{order:?} hessian"));
                }
            }
        }
    }
}

#[test]
fn forward_dynamics_derivatives_match_finite_differences() {
    let m = model();
    let mut rng = StdRng::seed_from_u64(3);
    let fd = |z: [f64; 6]| m.forward_dynamics([z[0], z[1]], [z[2], z[3]], [z[4], z[5]]);
    for _ in 0..30 {
        let (q, dq, tau) = random_state(&mut rng);
        let z = [q[0], q[1], dq[0], dq[1], tau[0], tau[1]];
        let (ddq, jac) = m.forward_dynamics_jacobian(q, dq, tau);
        assert_eq!(ddq, fd(z));
        for (col, d) in fd6(z, fd).iter().enumerate() {
            for r in 0..2 {
                assert_close(jac[(r, col)], d[r], 1e-7, "FD jacobian");
            }
        }
        let lambda = Vector2::new(rng.random_range(-2.0..2.0), rng.random_range(-2.0..2.0));
        let hess = m.forward_dynamics_hessian(q, dq, tau, lambda);
        assert!((hess - hess.transpose()).amax() <= 1e-12 * hess.amax().max(1.0));
        for row in 0..6 {
            let grad_row = |z: [f64; 6]| {
                let (_, j) = m.forward_dynamics_jacobian([z[0], z[1]], [z[2], z[3]], [z[4], z[5]]);
                Vector2::new(lambda.dot(&j.column(row)), 0.0)
            };
            for (col, d) in fd6(z, grad_row).iter().enumerate() {
                assert_close(
                    hess[(row, col)],
                    d[0],
                    1e-6,
                    &format!("FD hessian ({row}, {col})"),
                );
            }
        }
    }
}

/// Mass matrix from the link kinematics: `sum_j m_j Jc_j^T Jc_j + I_j a_j a_j^T`, with the
/// centre-of-mass Jacobians `Jc_j` and angular-velocity rows `a_1 = (1, 0)`, `a_2 = (1, 1)`.
fn mass_from_links(p: &ArmParams, q: [f64; 2]) -> Matrix2<f64> {
    let (s1, c1) = q[0].sin_cos();
    let (s12, c12) = (q[0] + q[1]).sin_cos();
    let jc1 = Matrix2::new(-p.lc1 * s1, 0.0, p.lc1 * c1, 0.0);
    let jc2 = Matrix2::new(
        -p.l1 * s1 - p.lc2 * s12,
        -p.lc2 * s12,
        p.l1 * c1 + p.lc2 * c12,
        p.lc2 * c12,
    );
    let a1 = Vector2::new(1.0, 0.0);
    let a2 = Vector2::new(1.0, 1.0);
    p.m1 * jc1.transpose() * jc1
        + p.i1 * a1 * a1.transpose()
        + p.m2 * jc2.transpose() * jc2
        + p.i2 * a2 * a2.transpose()
}

/// Potential energy of the centres of mass, gravity along -y.
fn potential(p: &ArmParams, q: [f64; 2]) -> f64 {
    let y1 = p.lc1 * q[0].sin();
    let y2 = p.l1 * q[0].sin() + p.lc2 * (q[0] + q[1]).sin();
    p.g * (p.m1 * y1 + p.m2 * y2)
}

fn energy(p: &ArmParams, q: [f64; 2], dq: [f64; 2]) -> f64 {
    let v = Vector2::new(dq[0], dq[1]);
    0.5 * v.dot(&(mass_from_links(p, q) * v)) + potential(p, q)
}

/// `tau = M ddq + C(q, dq) + G(q)` with the Coriolis terms from the Christoffel symbols
/// of the link-built mass matrix and G the gradient of the potential (both by central
/// differences of functions written here).
fn inverse_dynamics(p: &ArmParams, q: [f64; 2], dq: [f64; 2], ddq: Vector2<f64>) -> Vector2<f64> {
    let h = 1e-5;
    let dm: [Matrix2<f64>; 2] = std::array::from_fn(|k| {
        let (mut qp, mut qm) = (q, q);
        qp[k] += h;
        qm[k] -= h;
        (mass_from_links(p, qp) - mass_from_links(p, qm)) / (2.0 * h)
    });
    let grav: [f64; 2] = std::array::from_fn(|k| {
        let (mut qp, mut qm) = (q, q);
        qp[k] += h;
        qm[k] -= h;
        (potential(p, qp) - potential(p, qm)) / (2.0 * h)
    });
    let mut c = Vector2::zeros();
    for i in 0..2 {
        for j in 0..2 {
            for k in 0..2 {
                let christoffel = 0.5 * (dm[k][(i, j)] + dm[j][(i, k)] - dm[i][(j, k)]);
                c[i] += christoffel * dq[j] * dq[k];
            }
        }
    }
    mass_from_links(p, q) * ddq + c + Vector2::new(grav[0], grav[1])
}

#[test]
fn dynamics_agree_with_euler_lagrange_from_link_energies() {
    let p = params();
    let m = model();
    let mut rng = StdRng::seed_from_u64(4);
    for _ in 0..50 {
        let (q, dq, tau) = random_state(&mut rng);
        let diff = m.mass_matrix(q) - mass_from_links(&p, q);
        assert!(diff.amax() < 1e-14, "mass matrix differs by {diff}");
        let ddq = m.forward_dynamics(q, dq, tau);
        let tau_back = inverse_dynamics(&p, q, dq, ddq);
        for k in 0..2 {
            assert_close(tau_back[k], tau[k], 1e-8, "inverse dynamics");
        }
        let g = m.gravity(q);
        let c = m.coriolis(q, dq);
        let tau_model = m.mass_matrix(q) * ddq + c + g;
        for k in 0..2 {
            assert_close(tau_model[k], tau[k], 1e-12, "M ddq + c + G");
        }
    }
}

/// One RK4 step of `(q, dq, work)` under constant torque; `work' = dq . tau`.
fn rk4(m: &ArmModel, s: [f64; 5], tau: [f64; 2], h: f64) -> [f64; 5] {
    let f = |s: [f64; 5]| -> [f64; 5] {
        let a = m.forward_dynamics([s[0], s[1]], [s[2], s[3]], tau);
        [s[2], s[3], a[0], a[1], s[2] * tau[0] + s[3] * tau[1]]
    };
    let add =
        |s: [f64; 5], k: [f64; 5], c: f64| -> [f64; 5] { std::array::from_fn(|i| s[i] + c * k[i]) };
    let k1 = f(s);
    let k2 = f(add(s, k1, h / 2.0));
    let k3 = f(add(s, k2, h / 2.0));
    let k4 = f(add(s, k3, h));
    std::array::from_fn(|i| s[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
}

#[test]
fn energy_is_conserved_without_torque_and_grows_by_the_work_with_it() {
    let p = params();
    let m = model();
    let mut rng = StdRng::seed_from_u64(5);
    for &torque in &[false, true] {
        let (q, dq, tau) = random_state(&mut rng);
        let tau = if torque {
            [tau[0] * 0.2, tau[1] * 0.2]
        } else {
            [0.0; 2]
        };
        let e0 = energy(&p, q, dq);
        let mut s = [q[0], q[1], dq[0], dq[1], 0.0];
        for _ in 0..1000 {
            s = rk4(&m, s, tau, 1e-3);
        }
        let e1 = energy(&p, [s[0], s[1]], [s[2], s[3]]);
        let scale = e0.abs().max(1.0);
        assert!(
            (e1 - e0 - s[4]).abs() < 1e-8 * scale,
            "torque={torque}: energy change {} vs work {}",
            e1 - e0,
            s[4]
        );
        if torque {
            assert!(s[4].abs() > 1e-3, "the torque did work");
        }
    }
}
