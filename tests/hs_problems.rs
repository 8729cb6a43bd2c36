//! The IPM on Hock-Schittkowski problems against their published optima, infeasible
//! problems, warm starts and settings validation.

use rioc::ipm::{IpmError, IpmSettings, Solution, SolveStatus, WarmStart, Workspace};
use rioc::nlp::Nlp;
use rioc::problems::{self, hs, DenseNlp};

fn solve(p: &DenseNlp, settings: &IpmSettings, warm: Option<&WarmStart>) -> Solution {
    let mut ws = Workspace::new(p, settings).expect("workspace");
    ws.solve(p, warm)
}

/// Residual of the KKT conditions of the original problem at a solution, computed from
/// the problem's own derivatives (independent of the solver's bookkeeping).
fn kkt_residual(p: &DenseNlp, s: &Solution) -> f64 {
    let (n, m) = (p.num_variables(), p.num_constraints());
    let mut g = vec![0.0; n];
    p.eval_gradient(&s.x, &mut g);
    let mut jac = vec![0.0; n * m];
    p.eval_jacobian(&s.x, &mut jac);
    let mut r = 0.0f64;
    for i in 0..n {
        let mut d = g[i] - s.z_lower[i] + s.z_upper[i];
        for j in 0..m {
            d += jac[j * n + i] * s.lambda[j];
        }
        r = r.max(d.abs());
    }
    let mut c = vec![0.0; m];
    p.eval_constraints(&s.x, &mut c);
    c.iter().fold(r, |a, v| a.max(v.abs()))
}

#[test]
fn hock_schittkowski_optima() {
    let settings = IpmSettings::default();
    for tp in problems::feasible() {
        let p = &tp.problem;
        let opt = tp.optimum.as_ref().unwrap();
        let s = solve(p, &settings, None);
        assert_eq!(
            s.status,
            SolveStatus::Solved,
            "{}: {:?} {}",
            p.name,
            s.status,
            s.stats.message
        );
        let f_err = (s.stats.objective - opt.objective).abs();
        assert!(
            f_err <= 1e-6 * opt.objective.abs().max(1.0),
            "{}: f = {} vs {}",
            p.name,
            s.stats.objective,
            opt.objective
        );
        for (k, (&xs, &xo)) in s.x.iter().zip(&opt.x).enumerate() {
            assert!(
                (xs - xo).abs() <= 1e-6 * xo.abs().max(1.0),
                "{}: x[{k}] = {xs} vs {xo}",
                p.name
            );
        }
        assert!(
            kkt_residual(p, &s) <= 1e-7,
            "{}: KKT residual {}",
            p.name,
            kkt_residual(p, &s)
        );
        assert!(
            s.stats.iterations < 100,
            "{}: {} iterations",
            p.name,
            s.stats.iterations
        );
        // Bound multipliers are nonnegative and vanish at infinite bounds.
        for i in 0..p.n {
            assert!(s.z_lower[i] >= 0.0 && s.z_upper[i] >= 0.0);
            if p.lower[i] == f64::NEG_INFINITY {
                assert_eq!(s.z_lower[i], 0.0);
            }
            if p.upper[i] == f64::INFINITY {
                assert_eq!(s.z_upper[i], 0.0);
            }
        }
    }
}

#[test]
fn hs071_multipliers_and_statistics() {
    let p = hs::hs071();
    let s = solve(&p, &IpmSettings::default(), None);
    assert_eq!(s.status, SolveStatus::Solved);
    // x1 sits at its lower bound with a positive multiplier; the others are inactive.
    assert!(s.z_lower[0] > 0.1, "z_l[0] = {}", s.z_lower[0]);
    assert!(s.z_lower[1] < 1e-6 && s.z_upper[1] < 1e-6);
    assert!(s.stats.kkt_error <= 1e-8);
    assert!(s.stats.factorizations >= s.stats.iterations);
    assert!(s.stats.solve_time_s > 0.0);
    assert!(s.stats.message.is_empty());
}

#[test]
fn infeasible_problems_are_reported() {
    for p in problems::infeasible() {
        let s = solve(&p, &IpmSettings::default(), None);
        assert_eq!(
            s.status,
            SolveStatus::Infeasible,
            "{}: {:?} ({}) after {} iterations",
            p.name,
            s.status,
            s.stats.message,
            s.stats.iterations
        );
        assert!(s.stats.primal_infeasibility > 0.1, "{}", p.name);
        assert!(s.stats.restoration_iterations > 0);
    }
}

#[test]
fn warm_start_from_nearby_solution_is_fast() {
    let settings = IpmSettings::default();
    let base = hs::hs071();
    let s0 = solve(&base, &settings, None);
    assert_eq!(s0.status, SolveStatus::Solved);
    let perturbed = hs::hs071_with_radius(40.2);
    let cold = solve(&perturbed, &settings, None);
    assert_eq!(cold.status, SolveStatus::Solved);
    let warm = WarmStart::from_solution(&s0, Some(1e-6));
    let hot = solve(&perturbed, &settings, Some(&warm));
    assert_eq!(hot.status, SolveStatus::Solved, "{}", hot.stats.message);
    assert!((hot.stats.objective - cold.stats.objective).abs() < 1e-7);
    for (a, b) in hot.x.iter().zip(&cold.x) {
        assert!((a - b).abs() < 1e-6);
    }
    assert!(
        2 * hot.stats.iterations <= cold.stats.iterations,
        "warm {} vs cold {} iterations",
        hot.stats.iterations,
        cold.stats.iterations
    );
    // A primal-only warm start still solves.
    let primal = WarmStart::primal(s0.x.clone());
    let s = solve(&perturbed, &settings, Some(&primal));
    assert_eq!(s.status, SolveStatus::Solved);
}

#[test]
fn workspace_is_reusable() {
    let p = hs::hs071();
    let mut ws = Workspace::new(&p, &IpmSettings::default()).unwrap();
    let a = ws.solve(&p, None);
    let b = ws.solve(&p, None);
    assert_eq!(a.x, b.x);
    assert_eq!(a.stats.iterations, b.stats.iterations);
}

#[test]
fn limits_give_statuses() {
    let p = hs::hs071();
    let settings = IpmSettings {
        max_iter: 2,
        ..IpmSettings::default()
    };
    assert_eq!(
        solve(&p, &settings, None).status,
        SolveStatus::MaxIterations
    );
    let settings = IpmSettings {
        max_wall_time_s: 1e-12,
        ..IpmSettings::default()
    };
    assert_eq!(solve(&p, &settings, None).status, SolveStatus::TimeLimit);
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let p = hs::hs071();
    let mut ws = Workspace::new(&p, &IpmSettings::default()).unwrap();
    let short = WarmStart::primal(vec![1.0; 3]);
    assert!(matches!(
        ws.try_solve(&p, Some(&short)),
        Err(IpmError::DimensionMismatch {
            what: "warm start x",
            got: 3,
            expected: 5
        })
    ));
    let s = ws.solve(&p, Some(&short));
    assert_eq!(s.status, SolveStatus::NumericalFailure);
    assert!(
        s.stats.message.contains("warm start x"),
        "{}",
        s.stats.message
    );
    let nan = WarmStart::primal(vec![1.0, f64::NAN, 1.0, 1.0, 30.0]);
    assert!(matches!(
        ws.try_solve(&p, Some(&nan)),
        Err(IpmError::NonFinite { index: 1, .. })
    ));
    // A different problem structure.
    assert!(matches!(
        ws.try_solve(&hs::hs006(), None),
        Err(IpmError::DimensionMismatch { .. })
    ));
    // Crossed bounds.
    let mut crossed = hs::hs004();
    crossed.upper[0] = 0.0;
    let mut ws = Workspace::new(&crossed, &IpmSettings::default()).unwrap();
    assert!(matches!(
        ws.try_solve(&crossed, None),
        Err(IpmError::InconsistentBounds { index: 0, .. })
    ));
}

#[test]
fn non_finite_evaluations_do_not_panic() {
    // ln(x) objective evaluated left of its domain by the start point.
    let mut p = hs::hs004();
    p.objective = Box::new(|x| {
        if x[0] > 50.0 {
            f64::NAN
        } else {
            (x[0] + 1.0).powi(3) / 3.0 + x[1]
        }
    });
    p.start = vec![60.0, 1.0];
    let s = solve(&p, &IpmSettings::default(), None);
    assert_eq!(s.status, SolveStatus::NumericalFailure);
    // NaN only away from the path: the line search cuts the step.
    let mut p = hs::hs004();
    p.objective = Box::new(|x| {
        if x[1] > 3.0 {
            f64::NAN
        } else {
            (x[0] + 1.0).powi(3) / 3.0 + x[1]
        }
    });
    p.start = vec![2.0, 2.9];
    let s = solve(&p, &IpmSettings::default(), None);
    assert_eq!(s.status, SolveStatus::Solved);
}

#[test]
fn settings_validation_names_the_field() {
    let cases: Vec<(&str, IpmSettings)> = vec![
        (
            "tol",
            IpmSettings {
                tol: 0.0,
                ..Default::default()
            },
        ),
        (
            "tol",
            IpmSettings {
                tol: f64::NAN,
                ..Default::default()
            },
        ),
        (
            "mu_init",
            IpmSettings {
                mu_init: -1.0,
                ..Default::default()
            },
        ),
        (
            "kappa_mu",
            IpmSettings {
                kappa_mu: 1.5,
                ..Default::default()
            },
        ),
        (
            "theta_mu",
            IpmSettings {
                theta_mu: 2.5,
                ..Default::default()
            },
        ),
        (
            "tau_min",
            IpmSettings {
                tau_min: 1.0,
                ..Default::default()
            },
        ),
        (
            "max_iter",
            IpmSettings {
                max_iter: 0,
                ..Default::default()
            },
        ),
        (
            "acceptable_tol",
            IpmSettings {
                acceptable_tol: 1e-10,
                ..Default::default()
            },
        ),
        (
            "max_wall_time_s",
            IpmSettings {
                max_wall_time_s: f64::INFINITY,
                ..Default::default()
            },
        ),
        (
            "delta_w_first",
            IpmSettings {
                delta_w_first: 1e50,
                ..Default::default()
            },
        ),
    ];
    for (field, s) in cases {
        match s.validate() {
            Err(IpmError::InvalidSetting { field: f, .. }) => assert_eq!(f, field),
            other => panic!("{field}: expected an error, got {other:?}"),
        }
        let p = hs::hs006();
        assert!(Workspace::new(&p, &s).is_err());
    }
    IpmSettings::default().validate().unwrap();
    // serde: defaults fill missing fields, unknown fields are rejected.
    let s: IpmSettings = serde_yaml::from_str("tol: 1.0e-10\nprint_level: 0\n").unwrap();
    assert_eq!(s.tol, 1e-10);
    assert_eq!(s.max_iter, IpmSettings::default().max_iter);
    assert!(serde_yaml::from_str::<IpmSettings>("toll: 1.0\n").is_err());
    let s: IpmSettings = serde_yaml::from_str("kkt_backend: faer_ldlt\n").unwrap();
    assert_eq!(s.kkt_backend, rioc::kkt::KktBackend::FaerLdlt);
}

#[test]
fn status_serialises_snake_case() {
    let v = serde_json::to_string(&SolveStatus::NumericalFailure).unwrap();
    assert_eq!(v, "\"numerical_failure\"");
    let v = serde_json::to_string(&SolveStatus::MaxIterations).unwrap();
    assert_eq!(v, "\"max_iterations\"");
}
