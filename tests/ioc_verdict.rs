//! Fit verdicts on synthetic movements (seeded): noise-free and noisy DOC movements are
//! converged and within noise; movements the model cannot make (cut off halfway, played
//! backwards, the wrong bar) are poor fits; a run of rejected steps is stalled.

use rand::{RngExt, SeedableRng};
use rioc::arm::{ArmConfig, DocSpec, NUM_COSTS};
use rioc::ioc::{chi_square, identify, synth, FitSettings, Identification, IocSettings};
use rioc::ioc::{Method, Observation};
use rioc::ipm::IpmSettings;
use rioc::report::{NoiseSource, SegmentStatus};
use std::path::Path;

const RATE: f64 = 100.0;

fn config() -> ArmConfig {
    ArmConfig::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("config/arm.yaml")).expect("config")
}

/// A seeded varied movement: start posture, bar, weights (Dirichlet(1)) and a duration of
/// 0.8-1.2 s in 20 ms steps, on a grid with one node every 20 ms (every other sample at
/// 100 Hz, so that resampling does not average the noise away).
fn movement(seed: u64) -> DocSpec {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let e: [f64; NUM_COSTS] = std::array::from_fn(|_| -(1.0 - rng.random::<f64>()).ln());
    let s: f64 = e.iter().sum();
    let nodes = 40 + rng.random_range(0..=20usize);
    DocSpec {
        q_init: [
            -1.4 + 0.6 * rng.random::<f64>(),
            0.3 + 1.0 * rng.random::<f64>(),
        ],
        bar_x: 0.5 + 0.1 * rng.random::<f64>(),
        duration: nodes as f64 * 0.02,
        nodes,
        weights: e.map(|v| v / s),
        final_rest: true,
    }
}

fn ipm() -> IpmSettings {
    IpmSettings {
        tol: 1e-10,
        ..IpmSettings::default()
    }
}

/// The movement sampled at 100 Hz with `noise_deg` of seeded noise; with `exact_start`
/// the first sample is the true start posture (as when it is averaged over a rest).
fn observe(
    cfg: &ArmConfig,
    spec: &DocSpec,
    noise_deg: f64,
    seed: u64,
    exact_start: bool,
) -> Observation {
    let mut obs = synth::observation(cfg, spec, &ipm(), RATE, noise_deg.to_radians(), seed)
        .expect("synthetic movement");
    if exact_start {
        obs.q[0] = spec.q_init;
    }
    obs
}

fn settings(nodes: usize) -> IocSettings {
    IocSettings {
        nodes,
        ..IocSettings::default()
    }
}

fn run(
    cfg: &ArmConfig,
    spec: &DocSpec,
    obs: &Observation,
    bar_x: f64,
    noise: Option<f64>,
) -> Identification {
    identify(
        cfg,
        &settings(spec.nodes),
        &FitSettings::default(),
        obs,
        bar_x,
        Method::Rioc,
        noise.map(|n| [n; 2]),
    )
}

fn within_count(ids: &[Identification]) -> usize {
    ids.iter()
        .filter(|id| id.report.fit.within_noise == Some(true))
        .count()
}

#[test]
fn noise_free_movements_are_converged_and_within_noise() {
    let cfg = config();
    for seed in 0..3u64 {
        let spec = movement(seed);
        let obs = observe(&cfg, &spec, 0.0, 0, false);
        let id = run(&cfg, &spec, &obs, spec.bar_x, Some(0.0));
        let r = &id.report;
        assert_eq!(
            r.status,
            SegmentStatus::Converged,
            "seed {seed}: {}",
            r.reason
        );
        assert_eq!(r.fit.within_noise, Some(true), "seed {seed}: {}", r.reason);
        // The noise floor (0.01 deg) is what the test compares with.
        assert_eq!(r.fit.noise_deg, vec![0.01, 0.01]);
        assert!(
            r.fit.fit_ratio.unwrap_or(f64::NAN) < 0.1,
            "seed {seed}: {:?}",
            r.fit
        );
        assert_eq!(
            r.fit.dof,
            Some(2 * spec.nodes - 8),
            "6 weights + 2 start angles"
        );
        assert!(r.reason.contains("within noise: chi2"), "{}", r.reason);
    }
}

/// 50 varied movements with 0.3 deg of noise, the start posture a noisy sample: at the
/// 0.999 level about 0.05 of them are expected outside; more than 2 has probability
/// < 2e-5. The mean of chi2 / dof estimates 1 to +-0.03 (one standard error at dof ~ 90).
/// Measured: mean 1.007, 0 of 50 outside (with the start posture's effect not projected
/// out: mean 1.25 and 10 of 50 outside).
#[test]
fn noisy_movements_are_within_noise_at_the_chi2_level() {
    let cfg = config();
    let mut ids = Vec::new();
    let mut ratio_sum = 0.0;
    for seed in 0..50u64 {
        let spec = movement(seed);
        let obs = observe(&cfg, &spec, 0.3, 1000 + seed, false);
        let id = run(&cfg, &spec, &obs, spec.bar_x, Some(0.3));
        let f = &id.report.fit;
        let dof = f.dof.expect("dof") as f64;
        ratio_sum += f.chi2.expect("chi2") / dof;
        assert!(
            (f.chi2_bound.expect("bound") - chi_square::quantile(0.999, dof as usize)).abs() < 1e-9
        );
        assert!(
            matches!(
                id.report.status,
                SegmentStatus::Converged | SegmentStatus::MaxIterations
            ),
            "seed {seed}: {:?} {}",
            id.report.status,
            id.report.reason
        );
        let ratio = f.fit_ratio.expect("fit ratio");
        assert!(ratio > 0.7 && ratio < 1.4, "seed {seed}: fit ratio {ratio}");
        ids.push(id);
    }
    let mean = ratio_sum / 50.0;
    let outside = 50 - within_count(&ids);
    let converged = ids
        .iter()
        .filter(|id| id.report.status == SegmentStatus::Converged)
        .count();
    println!("chi2/dof mean {mean:.3}, {outside} of 50 outside, {converged} converged");
    assert!(outside <= 2, "{outside} of 50 not within noise");
    assert!((mean - 1.0).abs() < 0.1, "mean chi2/dof {mean}");
    assert!(converged >= 47, "{converged} of 50 converged");
}

/// Movements the model cannot make, at 0.3 deg of measured noise. Measured RMSE (6 seeds):
/// cut off halfway 0.64-2.30 deg, played backwards 1.41-3.28 deg, bar 8 cm off 3.63-7.45 deg.
/// All are far outside the noise (fit ratio 2.2-25); only those above the default model
/// tolerance (5 deg, the real-data model error of the seed paper) are `poor_fit` with the
/// default settings: the others are caught by the end-on-the-bar-at-rest test (not a
/// pointing movement, `rejected`) or by a person's tighter pooled tolerance, as below.
#[test]
fn movements_the_model_cannot_make_are_not_within_noise() {
    let cfg = config();
    let tight = FitSettings {
        model_tolerance_deg: 0.5,
        ..FitSettings::default()
    };
    let mut rmse = Vec::new();
    for seed in 0..6u64 {
        let spec = movement(100 + seed);
        let obs = observe(&cfg, &spec, 0.3, 2000 + seed, false);
        let half = obs.t.len() / 2;
        let cut = Observation {
            t: obs.t[..=half].to_vec(),
            q: obs.q[..=half].to_vec(),
        };
        let half_spec = DocSpec {
            nodes: spec.nodes / 2,
            ..spec.clone()
        };
        let back = Observation {
            t: obs.t.clone(),
            q: obs.q.iter().rev().copied().collect(),
        };
        for (name, o, s, bar) in [
            ("cut off halfway", &cut, &half_spec, spec.bar_x),
            ("played backwards", &back, &spec, spec.bar_x),
            ("bar 8 cm short", &obs, &spec, spec.bar_x - 0.08),
            ("bar 8 cm beyond", &obs, &spec, spec.bar_x + 0.08),
        ] {
            let id = run(&cfg, s, o, bar, Some(0.3));
            let r = &id.report;
            let e = r.rmse_deg.expect("rmse");
            let v = id.verdict.as_ref().expect("verdict");
            rmse.push(e);
            assert_eq!(
                r.fit.within_noise,
                Some(false),
                "seed {seed} {name}: {}",
                r.reason
            );
            assert!(
                r.fit.fit_ratio.unwrap_or(0.0) > 2.0,
                "seed {seed} {name}: {:?}",
                r.fit
            );
            assert_eq!(
                v.poor_fit,
                v.rmse_deg > 5.0,
                "seed {seed} {name}: {}",
                r.reason
            );
            if v.poor_fit {
                assert_eq!(r.status, SegmentStatus::PoorFit);
                assert!(r
                    .reason
                    .starts_with("the model does not explain this movement: RMSE"));
            } else {
                assert_ne!(r.status, SegmentStatus::PoorFit);
            }
            let tight_id = identify(
                &cfg,
                &settings(s.nodes),
                &tight,
                o,
                bar,
                Method::Rioc,
                Some([0.3; 2]),
            );
            assert_eq!(
                tight_id.report.status,
                SegmentStatus::PoorFit,
                "seed {seed} {name} at 0.5 deg: {}",
                tight_id.report.reason
            );
        }
    }
    let (lo, hi) = rmse
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &v| (a.min(v), b.max(v)));
    println!("RMSE of unmakeable movements: {lo:.2}-{hi:.2} deg");
}

#[test]
fn a_run_of_rejected_steps_is_stalled() {
    let cfg = config();
    let spec = movement(7);
    let obs = observe(&cfg, &spec, 0.0, 0, false);
    // Convergence tests that cannot hold and a huge initial damping: the steps are too
    // short to change F beyond the DOC's accuracy, so they are rejected until the loop
    // gives up.
    let s = IocSettings {
        nodes: spec.nodes,
        step_tol: 1e-300,
        reduction_tol: 1e-300,
        initial_damping: 1e30,
        max_iterations: 1000,
        max_doc_solves: 5000,
        ..IocSettings::default()
    };
    let id = identify(
        &cfg,
        &s,
        &FitSettings::default(),
        &obs,
        spec.bar_x,
        Method::Rioc,
        Some([0.0; 2]),
    );
    let r = &id.report;
    assert_eq!(r.status, SegmentStatus::Stalled, "{}", r.reason);
    let runs = format!(
        "{} rejected steps in a row",
        rioc::ioc::rioc::MAX_REJECTIONS
    );
    assert!(r.reason.contains(&runs), "{}", r.reason);
    assert!(
        r.reason.contains("convergence test not met"),
        "{}",
        r.reason
    );
    // Stalled still carries the weights and the verdict.
    assert_eq!(r.weights.len(), NUM_COSTS);
    assert_eq!(r.fit.within_noise, Some(true));
}

#[test]
fn without_measured_noise_the_reason_warns_and_the_test_is_not_applied() {
    let cfg = config();
    let spec = movement(3);
    let obs = observe(&cfg, &spec, 0.3, 5, false);
    let id = run(&cfg, &spec, &obs, spec.bar_x, None);
    let r = &id.report;
    assert_eq!(r.status, SegmentStatus::Converged, "{}", r.reason);
    assert!(
        r.reason.contains("warning: no measured noise"),
        "{}",
        r.reason
    );
    assert_eq!(r.fit.noise_source, Some(NoiseSource::FitResidual));
    assert_eq!((r.fit.within_noise, r.fit.fit_ratio), (None, None));
    // The residual's estimate is near the true 0.3 deg.
    for n in &r.fit.noise_deg {
        assert!((n - 0.3).abs() < 0.1, "{:?}", r.fit.noise_deg);
    }
    // Bad measured noise is a failed identification naming it.
    let id = run(&cfg, &spec, &obs, spec.bar_x, Some(f64::NAN));
    assert_eq!(id.report.status, SegmentStatus::Failed);
    assert!(
        id.report.reason.contains("measured noise of the shoulder"),
        "{}",
        id.report.reason
    );
}
