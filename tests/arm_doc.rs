//! The DOC's values against the spec's formulas written out again here (raw costs,
//! constraints, bounds, the initial point), the decoding of x, and the validation of a
//! movement specification.

// The spec's joint limits are the truncated decimals 1.5708 and 3.1416, not pi/2 and pi.
#![allow(clippy::approx_constant)]

use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rioc::arm::{ArmConfig, ArmDoc, CostTerm, DocError, DocSpec, NUM_COSTS};
use rioc::nlp::Nlp;

/// The spec's arm numbers.
const L1: f64 = 0.30;
const L2: f64 = 0.40;
const M1: f64 = 2.0;
const M2: f64 = 1.6;
const LC1: f64 = 0.13;
const LC2: f64 = 0.19;
const I1: f64 = 0.0188;
const I2: f64 = 0.0235;
const G: f64 = 9.81;

fn px(q: [f64; 2]) -> f64 {
    L1 * q[0].cos() + L2 * (q[0] + q[1]).cos()
}

fn jac(q: [f64; 2]) -> [[f64; 2]; 2] {
    let (s1, c1, s12, c12) = (
        q[0].sin(),
        q[0].cos(),
        (q[0] + q[1]).sin(),
        (q[0] + q[1]).cos(),
    );
    [
        [-L1 * s1 - L2 * s12, -L2 * s12],
        [L1 * c1 + L2 * c12, L2 * c12],
    ]
}

fn jdot_dq(q: [f64; 2], dq: [f64; 2]) -> [f64; 2] {
    let w = dq[0] + dq[1];
    [
        -L1 * q[0].cos() * dq[0] * dq[0] - L2 * (q[0] + q[1]).cos() * w * w,
        -L1 * q[0].sin() * dq[0] * dq[0] - L2 * (q[0] + q[1]).sin() * w * w,
    ]
}

fn matvec(a: [[f64; 2]; 2], v: [f64; 2]) -> [f64; 2] {
    [
        a[0][0] * v[0] + a[0][1] * v[1],
        a[1][0] * v[0] + a[1][1] * v[1],
    ]
}

fn sq(v: [f64; 2]) -> f64 {
    v[0] * v[0] + v[1] * v[1]
}

/// `M^-1 (tau - c - G)` from the spec's formulas.
fn forward_dynamics(q: [f64; 2], dq: [f64; 2], tau: [f64; 2]) -> [f64; 2] {
    let c2 = q[1].cos();
    let m11 = I1 + I2 + M1 * LC1 * LC1 + M2 * (L1 * L1 + LC2 * LC2 + 2.0 * L1 * LC2 * c2);
    let m12 = I2 + M2 * (LC2 * LC2 + L1 * LC2 * c2);
    let m22 = I2 + M2 * LC2 * LC2;
    let h = M2 * L1 * LC2 * q[1].sin();
    let c = [-h * dq[1] * (2.0 * dq[0] + dq[1]), h * dq[0] * dq[0]];
    let c12 = (q[0] + q[1]).cos();
    let g = [
        (M1 * LC1 + M2 * L1) * G * q[0].cos() + M2 * LC2 * G * c12,
        M2 * LC2 * G * c12,
    ];
    let b = [tau[0] - c[0] - g[0], tau[1] - c[1] - g[1]];
    let det = m11 * m22 - m12 * m12;
    [
        (m22 * b[0] - m12 * b[1]) / det,
        (-m12 * b[0] + m11 * b[1]) / det,
    ]
}

/// x laid out as the spec says: `[q_0, dq_0, tau_0, ..., q_N, dq_N]`.
struct Decoded {
    q: Vec<[f64; 2]>,
    dq: Vec<[f64; 2]>,
    tau: Vec<[f64; 2]>,
}

fn decode(x: &[f64], n: usize) -> Decoded {
    assert_eq!(x.len(), 6 * n + 4);
    Decoded {
        q: (0..=n).map(|i| [x[6 * i], x[6 * i + 1]]).collect(),
        dq: (0..=n).map(|i| [x[6 * i + 2], x[6 * i + 3]]).collect(),
        tau: (0..n).map(|i| [x[6 * i + 4], x[6 * i + 5]]).collect(),
    }
}

fn spec(n: usize) -> DocSpec {
    DocSpec {
        q_init: [-1.2, 0.4],
        bar_x: 0.5,
        duration: 0.9,
        nodes: n,
        weights: [1.0 / 7.0; NUM_COSTS],
        final_rest: true,
    }
}

fn random_x(n: usize, rng: &mut StdRng) -> Vec<f64> {
    (0..6 * n + 4)
        .map(|_| rng.random_range(-1.5..1.5))
        .collect()
}

#[test]
fn raw_costs_match_the_spec_table() {
    let mut rng = StdRng::seed_from_u64(31);
    for n in [2, 5, 13] {
        let doc = ArmDoc::new(&ArmConfig::default(), &spec(n)).expect("valid");
        let x = random_x(n, &mut rng);
        let d = decode(&x, n);
        let dt = 0.9 / n as f64;
        let acc = |i: usize| {
            [
                (d.dq[i + 1][0] - d.dq[i][0]) / dt,
                (d.dq[i + 1][1] - d.dq[i][1]) / dt,
            ]
        };
        let nodes = 0..=n;
        let expected = [
            dt * nodes.clone().map(|i| sq(d.dq[i])).sum::<f64>(),
            dt * (0..n).map(|i| sq(acc(i))).sum::<f64>(),
            dt * nodes
                .clone()
                .map(|i| (px(d.q[i]) - 0.5).powi(2))
                .sum::<f64>(),
            dt * nodes.map(|i| sq(matvec(jac(d.q[i]), d.dq[i]))).sum::<f64>(),
            dt * (0..n)
                .map(|i| {
                    let ja = matvec(jac(d.q[i]), acc(i));
                    let jd = jdot_dq(d.q[i], d.dq[i]);
                    sq([ja[0] + jd[0], ja[1] + jd[1]])
                })
                .sum::<f64>(),
            dt * (0..n).map(|i| sq(d.tau[i])).sum::<f64>(),
            dt * (0..n)
                .map(|i| sq([d.dq[i][0] * d.tau[i][0], d.dq[i][1] * d.tau[i][1]]))
                .sum::<f64>(),
        ];
        let got = doc.raw_costs(&x);
        for k in CostTerm::ALL {
            let (g, e) = (got[k.index()], expected[k.index()]);
            assert!(
                (g - e).abs() <= 1e-12 * e.abs().max(1e-300),
                "{k}: {g} vs {e}"
            );
        }
    }
}

#[test]
fn constraints_match_the_spec() {
    let mut rng = StdRng::seed_from_u64(32);
    for rest in [true, false] {
        let n = 4;
        let s = DocSpec {
            final_rest: rest,
            ..spec(n)
        };
        let doc = ArmDoc::new(&ArmConfig::default(), &s).expect("valid");
        let x = random_x(n, &mut rng);
        let d = decode(&x, n);
        let dt = 0.9 / n as f64;
        let mut expected = vec![
            d.q[0][0] - s.q_init[0],
            d.q[0][1] - s.q_init[1],
            d.dq[0][0],
            d.dq[0][1],
        ];
        for i in 0..n {
            let a = forward_dynamics(d.q[i], d.dq[i], d.tau[i]);
            for k in 0..2 {
                expected.push(d.q[i + 1][k] - d.q[i][k] - dt * d.dq[i][k]);
            }
            for (k, ak) in a.iter().enumerate() {
                expected.push(d.dq[i + 1][k] - d.dq[i][k] - dt * ak);
            }
        }
        if rest {
            expected.extend(d.dq[n]);
        }
        expected.push(px(d.q[n]) - s.bar_x);
        assert_eq!(doc.num_constraints(), expected.len());
        let mut c = vec![0.0; expected.len()];
        doc.eval_constraints(&x, &mut c);
        for (r, (&g, &e)) in c.iter().zip(&expected).enumerate() {
            assert!(
                (g - e).abs() <= 1e-12 * e.abs().max(1.0),
                "row {r}: {g} vs {e}"
            );
        }
    }
}

#[test]
fn bounds_initial_point_and_decoding() {
    let n = 3;
    let doc = ArmDoc::new(&ArmConfig::default(), &spec(n)).expect("valid");
    let nv = doc.num_variables();
    assert_eq!(nv, 6 * n + 4);
    let (mut lo, mut hi) = (vec![0.0; nv], vec![0.0; nv]);
    doc.bounds(&mut lo, &mut hi);
    let mut x0 = vec![f64::NAN; nv];
    doc.initial_point(&mut x0);
    for i in 0..=n {
        assert_eq!(doc.q_index(i), 6 * i);
        assert_eq!(doc.dq_index(i), 6 * i + 2);
        let (q, dq) = (doc.q_index(i), doc.dq_index(i));
        assert_eq!(
            [lo[q], lo[q + 1], hi[q], hi[q + 1]],
            [-1.5708, 0.0, 3.1416, 2.618]
        );
        assert!(lo[dq..dq + 2].iter().all(|v| *v == f64::NEG_INFINITY));
        assert!(hi[dq..dq + 2].iter().all(|v| *v == f64::INFINITY));
        assert_eq!(&x0[q..q + 2], &[-1.2, 0.4]);
        assert_eq!(&x0[dq..dq + 2], &[0.0, 0.0]);
        if i < n {
            let t = doc.tau_index(i);
            assert_eq!(t, 6 * i + 4);
            assert_eq!(
                [lo[t], lo[t + 1], hi[t], hi[t + 1]],
                [-30.0, -20.0, 30.0, 20.0]
            );
            assert_eq!(&x0[t..t + 2], &[0.0, 0.0]);
        }
    }
    let x: Vec<f64> = (0..nv).map(|j| j as f64).collect();
    let tr = doc.trajectory(&x);
    assert_eq!((tr.q.len(), tr.dq.len(), tr.tau.len()), (n + 1, n + 1, n));
    assert_eq!(tr.q[1], [6.0, 7.0]);
    assert_eq!(tr.dq[n], [6.0 * n as f64 + 2.0, 6.0 * n as f64 + 3.0]);
    assert_eq!(tr.tau[2], [16.0, 17.0]);
    assert!((tr.dt - 0.3).abs() < 1e-15);
}

fn error_of(s: DocSpec) -> String {
    match ArmDoc::new(&ArmConfig::default(), &s) {
        Ok(_) => panic!("accepted invalid spec {s:?}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn invalid_specs_are_rejected_with_a_clear_message() {
    let e = error_of(DocSpec {
        nodes: 1,
        ..spec(5)
    });
    assert!(e.contains("nodes") && e.contains('1'), "{e}");
    let e = error_of(DocSpec {
        duration: 0.0,
        ..spec(5)
    });
    assert!(e.contains("duration"), "{e}");
    let e = error_of(DocSpec {
        duration: f64::NAN,
        ..spec(5)
    });
    assert!(e.contains("duration") && e.contains("finite"), "{e}");
    let e = error_of(DocSpec {
        bar_x: f64::INFINITY,
        ..spec(5)
    });
    assert!(e.contains("bar_x"), "{e}");
    let e = error_of(DocSpec {
        q_init: [0.0, f64::NAN],
        ..spec(5)
    });
    assert!(e.contains("q_init[1]"), "{e}");
    let e = error_of(DocSpec {
        q_init: [-2.0, 0.5],
        ..spec(5)
    });
    assert!(e.contains("q_init[0]") && e.contains("limits"), "{e}");
    let mut w = [0.1; NUM_COSTS];
    w[CostTerm::Power.index()] = -0.1;
    let e = error_of(DocSpec {
        weights: w,
        ..spec(5)
    });
    assert!(e.contains("power") && e.contains("-0.1"), "{e}");
    w[CostTerm::Power.index()] = f64::NAN;
    let e = error_of(DocSpec {
        weights: w,
        ..spec(5)
    });
    assert!(e.contains("power"), "{e}");
    let mut config = ArmConfig::default();
    config.arm.m2 = -1.0;
    let e = ArmDoc::new(&config, &spec(5)).map(|_| ()).unwrap_err();
    assert!(
        matches!(e, DocError::Config(_)) && e.to_string().contains("arm.m2"),
        "{e}"
    );
}

#[test]
fn doc_spec_reads_from_yaml_with_defaults() {
    let s: DocSpec = serde_yaml::from_str("nodes: 30\nbar_x: 0.6\n").expect("parses");
    assert_eq!((s.nodes, s.bar_x, s.final_rest), (30, 0.6, true));
    assert_eq!(s.q_init, DocSpec::default().q_init);
    assert!(serde_yaml::from_str::<DocSpec>("nodez: 30\n").is_err());
}
