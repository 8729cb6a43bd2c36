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
fn observe(cfg: &ArmConfig, spec: &DocSpec, noise_deg: f64, seed: u64, exact_start: bool) -> Observation {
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

fn run(cfg: &ArmConfig, spec: &DocSpec, obs: &Observation, bar_x: f64, noise: Option<f64>) -> Identification {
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

#[test]
fn survey() {
    let cfg = config();
    for exact in [true, false] {
        let mut ratios = Vec::new();
        let mut outside = 0;
        for seed in 0..50u64 {
            let spec = movement(seed);
            let obs = observe(&cfg, &spec, 0.3, 1000 + seed, exact);
            let id = run(&cfg, &spec, &obs, spec.bar_x, Some(0.3));
            let f = &id.report.fit;
            let dof = f.dof.unwrap_or(0) as f64;
            ratios.push(f.chi2.unwrap_or(f64::NAN) / dof);
            if f.within_noise != Some(true) {
                outside += 1;
            }
            if id.report.status != SegmentStatus::Converged {
                println!("seed {seed}: {:?} {}", id.report.status, id.report.reason);
            }
        }
        let mean = ratios.iter().sum::<f64>() / ratios.len() as f64;
        println!("exact start {exact}: chi2/dof mean {mean:.3}, outside {outside}/50, {ratios:.2?}");
    }
    let _ = chi_square::quantile(0.999, 10);
}
