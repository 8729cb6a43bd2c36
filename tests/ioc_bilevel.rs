//! The bilevel baseline on synthetic movements made by our DOC: it reduces the objective
//! from its start (the simplex centre), recovers the weights roughly, respects the budgets,
//! and RIOC's final objective is never worse than its own on the same input.

use rioc::arm::{ArmConfig, CostTerm, DocSpec, NUM_COSTS};
use rioc::ioc::{
    identify, synth, DocEvaluator, FitSettings, Identification, IocSettings, Method, Observation,
};
use rioc::report::SegmentStatus;
use std::path::Path;

fn config() -> ArmConfig {
    ArmConfig::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("config/arm.yaml")).expect("config")
}

/// N = 25 on 100 Hz samples: the grid nodes are samples, so a noise-free movement is
/// reproduced exactly by its own weights. The DOC-solve budget is large enough for the
/// derivative-free baseline to stop on its own convergence test.
fn settings() -> IocSettings {
    IocSettings {
        nodes: 25,
        max_doc_solves: 20_000,
        max_wall_time_s: 300.0,
        ..IocSettings::default()
    }
}

struct Case {
    q_init: [f64; 2],
    duration: f64,
    weights: [f64; NUM_COSTS],
    noise_deg: f64,
    seed: u64,
}

const CASES: [Case; 3] = [
    Case {
        q_init: [-1.4, 0.2],
        duration: 1.0,
        weights: [0.05, 0.30, 0.05, 0.10, 0.10, 0.30, 0.10],
        noise_deg: 0.0,
        seed: 0,
    },
    Case {
        q_init: [-1.5, 1.0],
        duration: 0.9,
        weights: [0.20, 0.10, 0.10, 0.05, 0.25, 0.20, 0.10],
        noise_deg: 0.5,
        seed: 11,
    },
    Case {
        q_init: [-0.8, 2.2],
        duration: 1.1,
        weights: [0.10, 0.15, 0.20, 0.15, 0.05, 0.25, 0.10],
        noise_deg: 0.5,
        seed: 12,
    },
];

fn observation(cfg: &ArmConfig, s: &IocSettings, c: &Case) -> Observation {
    let spec = DocSpec {
        q_init: c.q_init,
        bar_x: 0.55,
        duration: c.duration,
        nodes: s.nodes,
        weights: c.weights,
        final_rest: true,
    };
    synth::observation(cfg, &spec, &s.ipm, 100.0, c.noise_deg.to_radians(), c.seed)
        .expect("synthetic movement")
}

fn weight_error(id: &Identification, truth: &[f64; NUM_COSTS]) -> f64 {
    CostTerm::ALL
        .iter()
        .zip(truth)
        .map(|(k, t)| (id.report.weights[k.name()] - t).abs())
        .sum()
}

/// Objective at the simplex centre, where the bilevel search starts.
fn centre_objective(cfg: &ArmConfig, s: &IocSettings, obs: &Observation) -> f64 {
    let mut ev = DocEvaluator::from_observation(cfg, s, obs, 0.55).expect("evaluator");
    ev.solve(&[1.0 / 7.0; 6]).expect("DOC at the centre");
    ev.last_objective()
}

#[test]
fn bilevel_reduces_the_objective_and_recovers_weights_roughly() {
    let cfg = config();
    let s = settings();
    let c = &CASES[0];
    let obs = observation(&cfg, &s, c);
    let start = centre_objective(&cfg, &s, &obs);
    let id = identify(
        &cfg,
        &s,
        &FitSettings::default(),
        &obs,
        0.55,
        Method::Bilevel,
        None,
    );
    let err = weight_error(&id, &c.weights);
    println!(
        "bilevel: {:?} ({}), objective {:.3e} from {start:.3e}, {} DOC solves, {:.3} s, |dw|_1 = {err:.4}, rmse {:?} deg",
        id.report.status, id.report.reason, id.objective, id.report.doc_solves, id.report.solve_time_s, id.report.rmse_deg
    );
    assert_eq!(id.report.method, Method::Bilevel);
    assert_ne!(
        id.report.status,
        SegmentStatus::Failed,
        "{}",
        id.report.reason
    );
    assert!(
        id.objective < 1e-3 * start,
        "objective {} vs start {start}",
        id.objective
    );
    assert!(err < 0.1, "|w - w_true|_1 = {err}");
    assert!(id.report.doc_solves as usize <= s.max_doc_solves + 1);
    assert!(id.reconstruction.is_some());
    assert!((id.report.weights.values().sum::<f64>() - 1.0).abs() < 1e-9);
}

#[test]
fn bilevel_respects_the_doc_solve_budget() {
    let cfg = config();
    let s = IocSettings {
        max_doc_solves: 15,
        ..settings()
    };
    let obs = observation(&cfg, &s, &CASES[1]);
    let id = identify(
        &cfg,
        &s,
        &FitSettings::default(),
        &obs,
        0.55,
        Method::Bilevel,
        None,
    );
    assert_eq!(
        id.report.status,
        SegmentStatus::MaxIterations,
        "{}",
        id.report.reason
    );
    assert!(id.report.reason.contains("budget"), "{}", id.report.reason);
    // The budget, plus the re-solve at the best point for the report.
    assert!(id.report.doc_solves <= 15 + 1, "{}", id.report.doc_solves);
}

#[test]
fn rioc_is_never_worse_than_bilevel() {
    let cfg = config();
    let s = settings();
    for (k, c) in CASES.iter().enumerate() {
        let obs = observation(&cfg, &s, c);
        let rioc = identify(
            &cfg,
            &s,
            &FitSettings::default(),
            &obs,
            0.55,
            Method::Rioc,
            None,
        );
        let bilevel = identify(
            &cfg,
            &s,
            &FitSettings::default(),
            &obs,
            0.55,
            Method::Bilevel,
            None,
        );
        println!(
            "case {k}: RIOC {:.6e} ({} solves, {:.3} s) vs bilevel {:.6e} ({} solves, {:.3} s)",
            rioc.objective,
            rioc.report.doc_solves,
            rioc.report.solve_time_s,
            bilevel.objective,
            bilevel.report.doc_solves,
            bilevel.report.solve_time_s
        );
        assert_ne!(
            rioc.report.status,
            SegmentStatus::Failed,
            "{}",
            rioc.report.reason
        );
        assert!(
            rioc.objective <= bilevel.objective * (1.0 + 1e-6) + 1e-12,
            "case {k}: RIOC {} > bilevel {}",
            rioc.objective,
            bilevel.objective
        );
    }
}
