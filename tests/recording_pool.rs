//! The bundled recording is one person (issue 8 item 5): its five pointing movements pooled
//! on their true windows (the rest before each as the start-posture prior, as the node
//! does) recover the generating weights to within the reported uncertainty.
//!
//! The bound: for a Gaussian error with per-weight standard deviations `s_i`,
//! `E |dw|_1 = sqrt(2/pi) sum s_i = 0.80 sum s_i`; `bench pool` measures the reported std
//! calibrated (95 % coverage 0.93-0.95). The test requires `|dw|_1 <= 2 sum s_i`, 2.5 times
//! the expectation (even fully correlated errors exceed it with probability 4.6 %).
//! Measured on the bundled bag (seed 1, 0.5 deg): |dw|_1 0.039, sum of std 0.108 (bound
//! 0.216), condition 90.
//!
//! tests/recording_replay.rs pools them as the node does, on the segmenter's windows: the
//! difference between the two is what the segment boundaries cost (printed there).

use rioc::arm::{CostTerm, NUM_COSTS};
use rioc::ioc::pool::{fit_pooled, PoolMember, PoolMovement, RestPrior};
use rioc::ioc::{IocSettings, Observation, NUM_GAMMA};
use rioc::recording::{build, MovementKind, Truth};
use std::path::PathBuf;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn pooling_the_true_windows_recovers_the_person() {
    let truth: Truth = serde_json::from_str(
        &std::fs::read_to_string(repo().join("bags/truth.json")).expect("truth"),
    )
    .expect("truth parses");
    let person = truth
        .person_weights
        .clone()
        .expect("the bundled bag is one person");
    let w_true: [f64; NUM_COSTS] = std::array::from_fn(|i| person[CostTerm::ALL[i].name()]);
    let (cfg, ioc) = rioc::cli::load_config(&repo().join("config/arm.yaml")).expect("config");
    let rec = build(&cfg, &ioc.ipm, &truth.scenario).expect("regenerate");
    let settings = IocSettings::default();
    let rest = truth.scenario.rest_before;
    let mut members = Vec::new();
    for m in truth
        .movements
        .iter()
        .filter(|m| m.kind == MovementKind::Pointing)
    {
        let pick = |a: f64, b: f64| -> Vec<usize> {
            (0..rec.t.len())
                .filter(|&k| rec.t[k] >= a - 1e-9 && rec.t[k] <= b + 1e-9)
                .collect()
        };
        let idx = pick(m.start, m.end);
        let obs = Observation {
            t: idx.iter().map(|&k| rec.t[k]).collect(),
            q: idx.iter().map(|&k| rec.q[k]).collect(),
        };
        let rest_q: Vec<[f64; 2]> = pick(m.start - rest, m.start - 1e-6)
            .iter()
            .map(|&k| rec.q[k])
            .collect();
        let prior = RestPrior::from_samples(&rest_q).expect("rest prior");
        let mv =
            PoolMovement::from_observation(m.id, &obs, truth.bar_x, Some(prior), settings.nodes)
                .expect("movement");
        members.push(PoolMember::new(&cfg, &settings, mv).expect("member"));
    }
    let centre = [1.0 / NUM_COSTS as f64; NUM_GAMMA];
    let sigma2 = truth.noise_deg.to_radians().powi(2);
    let fit = fit_pooled(
        &mut members,
        &settings,
        &[(centre, "centre".into())],
        Some(sigma2),
    );
    let l1: f64 = fit
        .weights
        .iter()
        .zip(&w_true)
        .map(|(a, b)| (a - b).abs())
        .sum();
    let std_sum: f64 = fit.uncertainty.weight_std.iter().sum();
    assert!(
        matches!(fit.status, rioc::ioc::pool::PoolStatus::Converged),
        "{:?} {}",
        fit.status,
        fit.reason
    );
    assert_eq!(members.len(), 5);
    println!(
        "true windows: {:?} {}\n  w_true {w_true:.3?}\n  w_hat  {:.3?}\n  std    {:.3?}\n  \
         |dw|_1 {l1:.3}, sum of std {std_sum:.3}, condition {:.3e}, rmse {:.3?} deg",
        fit.status,
        fit.reason,
        fit.weights,
        fit.uncertainty.weight_std,
        fit.uncertainty.condition,
        fit.rmse_deg
    );
    assert!(
        l1 <= 2.0 * std_sum,
        "|dw|_1 {l1} > 2 x sum of the weight std {std_sum}"
    );
    // The fit is at the noise level on every movement.
    assert!(
        fit.rmse_deg.iter().all(|&r| r < 1.5 * truth.noise_deg),
        "{:?}",
        fit.rmse_deg
    );
}
