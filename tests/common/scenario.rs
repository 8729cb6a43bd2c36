//! The scenario corpus with the shipped configuration: its generator, seeded sessions and
//! the pointing target the segmenter tests them against.

use rioc::arm::ArmConfig;
use rioc::ipm::IpmSettings;
use rioc::recording::scenario::{Generator, ScenarioSettings, Session};
use rioc::segment::PointingTarget;

/// The arm and IPM settings of config/arm.yaml.
pub fn setup() -> (ArmConfig, IpmSettings) {
    let (cfg, ioc) = rioc::cli::load_config(&super::repo_path("config/arm.yaml")).expect("config");
    (cfg, ioc.ipm)
}

pub fn generator(settings: &ScenarioSettings) -> Generator {
    let (cfg, ipm) = setup();
    Generator::new(&cfg, &ipm, settings).expect("generator")
}

pub fn sessions(settings: &ScenarioSettings, seeds: std::ops::Range<u64>) -> Vec<Session> {
    let g = generator(settings);
    seeds
        .map(|s| g.session(s).unwrap_or_else(|e| panic!("session {s}: {e}")))
        .collect()
}

/// The bar of the default scenarios, reached by the arm of config/arm.yaml.
pub fn target() -> PointingTarget {
    let (cfg, _) = setup();
    PointingTarget {
        l1: cfg.arm.l1,
        l2: cfg.arm.l2,
        bar_x: ScenarioSettings::default().bar_x,
    }
}
