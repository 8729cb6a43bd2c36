//! `rioc bench segment`: the segmenter on the seeded scenario corpus
//! ([`crate::recording::scenario`]), scored against the generator's labels.
//!
//! Each session is fed sample by sample through [`Segmenter`] (with the session's joint
//! names, the configured arm and bar); detections are matched to the labelled movements by
//! overlap ([`match_session`]). The table gives recall and precision of pointing movements
//! and boundary errors, overall and stratified by noise and by rate, the confusion of
//! pointing / return / other against detected-pointing / detected-rejected / missed, the
//! recall by kind of movement, and false detections per hour in long rests at 1 deg noise
//! with 2 deg/min drift. It exits 1 (after printing and writing `--json`) when a target is
//! missed, naming it.

use crate::cli::load_setup;
use crate::recording::scenario::score::abs_percentiles;
use crate::recording::scenario::{
    match_session, Detection, Generator, LabelKind, ScenarioClass, ScenarioSettings, SensorModel,
    Session, Source, Tally,
};
use crate::segment::{JointInput, PointingTarget, Segment, Segmenter, SegmenterSettings, Verdict};
use anyhow::Context;
use serde::Serialize;
use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

mod table;
pub use table::table;

/// Options of `rioc bench segment`.
#[derive(Debug, Clone, clap::Args)]
pub struct SegmentBenchArgs {
    /// Arm configuration (the arm of the DOC movements and of the on-bar test).
    /// Without it, the built-in copy of config/arm.yaml (`rioc config print arm`).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Sessions of the corpus.
    #[arg(long, default_value_t = 200)]
    pub sessions: usize,
    /// Seed of the corpus (session k has seed `seed * 1000003 + k`).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Scenario class of the sessions (default: the full mix).
    #[arg(long, value_enum, default_value_t = ScenarioClass::Mixed)]
    pub class: ScenarioClass,
    /// Hours of rest (1 deg noise, 2 deg/min drift) for the false-detection rate, in
    /// sessions of 30 min at 30-500 Hz.
    #[arg(long, default_value_t = 3.0)]
    pub rest_hours: f64,
    /// Segmenter settings (YAML): the fields of the node's `segmenter` parameters, either
    /// alone or inside a node parameter file (`rioc: ros__parameters: segmenter:`).
    #[arg(short = 'p', long)]
    pub segmenter_params: Option<PathBuf>,
    /// Write the table as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write every session's labels, detections and matching here (JSON lines), to look
    /// into the misses.
    #[arg(long)]
    pub dump: Option<PathBuf>,
}

/// Noise at or below which recall and precision must reach the targets (deg).
pub const TARGET_NOISE_DEG: f64 = 0.3;
/// Recall and precision targets in every stratum up to [`TARGET_NOISE_DEG`].
pub const TARGET_RATE: f64 = 0.99;
/// Largest median onset / offset error (s).
pub const TARGET_BOUNDARY_S: f64 = 0.030;
/// Most false detections per hour of rest.
pub const TARGET_FALSE_PER_HOUR: f64 = 1.0;

/// One stratum of the table.
#[derive(Debug, Clone, Serialize)]
pub struct Stratum {
    pub name: String,
    /// The noise (deg) or rate (Hz) of the stratum; `None` for all sessions.
    pub value: Option<f64>,
    pub recall: Option<f64>,
    pub precision: Option<f64>,
    /// `[median, p90, max]` of |detected - true| (ms).
    pub onset_ms: Option<[f64; 3]>,
    pub offset_ms: Option<[f64; 3]>,
    pub tally: Tally,
}

impl Stratum {
    fn of(name: String, value: Option<f64>, tally: &Tally) -> Self {
        let ms = |v: &[f64]| abs_percentiles(v).map(|p| p.map(|x| 1e3 * x));
        Self {
            name,
            value,
            recall: tally.recall(),
            precision: tally.precision(),
            onset_ms: ms(&tally.onset_error_s),
            offset_ms: ms(&tally.offset_error_s),
            tally: tally.clone(),
        }
    }
}

/// Recall of pointing movements in one group of them.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Group {
    pub movements: u64,
    pub accepted: u64,
    pub rejected: u64,
}

/// The rest part: long rests, every detection a false one.
#[derive(Debug, Clone, Serialize)]
pub struct RestResult {
    pub hours: f64,
    pub detections: u64,
    pub accepted: u64,
    pub per_hour: f64,
    /// Detections per rate of the rest sessions (Hz -> count).
    pub by_rate: BTreeMap<String, u64>,
}

/// One target and whether it is met.
#[derive(Debug, Clone, Serialize)]
pub struct Target {
    pub name: String,
    /// False when the run did not measure it (`--rest-hours` below 3 for the false
    /// detections): then neither met nor missed.
    pub measured: bool,
    pub met: bool,
    pub value: String,
}

/// Everything `rioc bench segment` prints (`--json`).
#[derive(Debug, Clone, Serialize)]
pub struct SegmentBench {
    pub sessions: usize,
    pub seed: u64,
    pub class: ScenarioClass,
    pub segmenter: SegmenterSettings,
    pub dropped_samples: u64,
    /// Length of all sessions together (s).
    pub total_s: f64,
    pub all: Stratum,
    pub by_noise: Vec<Stratum>,
    /// By rate over the sessions with noise <= 0.3 deg (the target strata), then by rate
    /// over all sessions.
    pub by_rate_target_noise: Vec<Stratum>,
    pub by_rate: Vec<Stratum>,
    pub by_group: BTreeMap<String, Group>,
    pub rest: RestResult,
    pub targets: Vec<Target>,
}

/// Reads segmenter settings: a YAML mapping of its fields, or a node parameter file.
pub fn read_segmenter_params(path: &Path) -> anyhow::Result<SegmenterSettings> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read segmenter parameters {}", path.display()))?;
    let doc: serde_yaml::Value = serde_yaml::from_str(&text)
        .with_context(|| format!("segmenter parameters {}: not YAML", path.display()))?;
    let node = doc
        .get("rioc")
        .and_then(|r| r.get("ros__parameters"))
        .and_then(|p| p.get("segmenter"));
    let value = node
        .or_else(|| doc.get("segmenter"))
        .unwrap_or(&doc)
        .clone();
    let s: SegmenterSettings = serde_yaml::from_value(value)
        .with_context(|| format!("segmenter parameters {}", path.display()))?;
    s.validate()
        .with_context(|| format!("segmenter parameters {}", path.display()))?;
    Ok(s)
}

/// Feeds a session's stream through a new segmenter; returns the detections and the
/// number of samples it dropped.
pub fn detect(
    settings: &SegmenterSettings,
    target: PointingTarget,
    session: &Session,
) -> anyhow::Result<(Vec<Detection>, u64)> {
    let (d, _, dropped) = detect_with_reasons(settings, target, session)?;
    Ok((d, dropped))
}

/// [`detect`], with each detection's rejection reason (`None` when accepted).
pub fn detect_with_reasons(
    settings: &SegmenterSettings,
    target: PointingTarget,
    session: &Session,
) -> anyhow::Result<(Vec<Detection>, Vec<Option<String>>, u64)> {
    let (segments, dropped) = segments(settings, target, session)?;
    let detections = segments
        .iter()
        .map(|s| Detection {
            start: s.start,
            end: s.end,
            pointing: matches!(s.verdict, Verdict::Pointing),
        })
        .collect();
    let reasons = segments
        .iter()
        .map(|s| match &s.verdict {
            Verdict::Pointing => None,
            Verdict::Rejected(r) => Some(format!(
                "{r} [noise {:.3} {:.3} deg]",
                s.noise_deg[0], s.noise_deg[1]
            )),
        })
        .collect();
    Ok((detections, reasons, dropped))
}

/// Every segment the segmenter (`settings`, with the session's joint names) emits over the
/// session's stream, in order, and the number of samples it dropped.
pub fn segments(
    settings: &SegmenterSettings,
    target: PointingTarget,
    session: &Session,
) -> anyhow::Result<(Vec<Segment>, u64)> {
    let mut settings = settings.clone();
    settings.joint_names = session.sensor.joints.clone();
    let mut segmenter = Segmenter::new(settings, target).context("segmenter settings")?;
    let stream = &session.stream;
    let mut segments = Vec::new();
    let mut dropped = 0;
    for k in 0..stream.len() {
        let input = JointInput {
            t: stream.t[k],
            names: &stream.names,
            position: stream.position(k),
            velocity: stream.velocity(k),
        };
        match segmenter.push(&input) {
            Ok(done) => segments.extend(done),
            Err(_) => dropped += 1,
        }
    }
    segments.extend(segmenter.finish());
    Ok((segments, dropped))
}

/// One JSON line of `--dump`: a session's sensor, labels, detections and outcomes.
fn dump_session(
    w: &mut impl std::io::Write,
    session: &Session,
    detections: &[Detection],
    reasons: &[Option<String>],
    score: &crate::recording::scenario::SessionScore,
) -> anyhow::Result<()> {
    // The noise-free speed (rad/s, every 50 ms) over the pointing movements not accepted.
    let truth: Vec<Vec<(f64, f64)>> = session
        .labels
        .iter()
        .zip(&score.outcomes)
        .map(|(l, (o, _))| {
            if l.kind != LabelKind::Pointing || *o == crate::recording::scenario::Outcome::Pointing
            {
                return Vec::new();
            }
            let n = ((l.end - l.start + 0.4) / 0.05).ceil() as usize;
            (0..=n)
                .map(|i| {
                    let t = l.start - 0.2 + 0.05 * i as f64;
                    let (_, v) = session.truth_at(t);
                    (t, v[0].hypot(v[1]))
                })
                .collect()
        })
        .collect();
    let line = serde_json::json!({
        "truth": truth,
        "seed": session.seed,
        "rate_hz": session.sensor.rate_hz,
        "noise_deg": session.sensor.noise_deg,
        "drift_deg_per_min": session.drift_deg_per_min,
        "labels": session.labels,
        "detections": detections,
        "reasons": reasons,
        "outcomes": score.outcomes,
        "unmatched": score.unmatched,
    });
    writeln!(w, "{line}").context("cannot write --dump")?;
    Ok(())
}

fn key(v: f64) -> String {
    format!("{v}")
}

/// A pointing movement whose speed falls below this share of its peak over the middle of
/// its duration ([`crate::recording::scenario::Label::slowest_inside`]) has a group of its
/// own: in the noise such a slowdown reads as a stop.
const SLOW_INSIDE: f64 = 0.2;

fn group_names(l: &crate::recording::scenario::Label) -> Vec<String> {
    let travel = match l.travel_deg {
        t if t < 5.0 => "travel 2-5 deg",
        t if t < 15.0 => "travel 5-15 deg",
        _ => "travel 15-60 deg",
    };
    let duration = match l.duration() {
        d if d < 0.6 => "duration 0.3-0.6 s",
        d if d < 1.5 => "duration 0.6-1.5 s",
        _ => "duration 1.5-3 s",
    };
    let peak = match l.peak_speed {
        p if p < 0.3 => "peak speed < 0.3 rad/s",
        p if p < 1.0 => "peak speed 0.3-1 rad/s",
        _ => "peak speed >= 1 rad/s",
    };
    let start = match l.start_offset_m {
        d if d.abs() < 0.05 && d > 0.0 => "start < 5 cm beyond the bar",
        d if d.abs() < 0.05 => "start < 5 cm before the bar",
        d if d > 0.0 => "start far beyond the bar",
        _ => "start far before the bar",
    };
    let pause = if l.rest_before < 0.3 {
        "rest before < 0.3 s"
    } else {
        "rest before >= 0.3 s"
    };
    let inside = if l.slowest_inside < SLOW_INSIDE {
        "slows < 1/5 of peak inside"
    } else {
        "stays >= 1/5 of peak inside"
    };
    let source = match l.source {
        Source::Doc => "source doc",
        Source::DocOtherArm => "source doc_other_arm",
        Source::MinJerk => "source min_jerk",
    };
    [travel, duration, peak, start, pause, source, inside]
        .map(String::from)
        .to_vec()
}

/// Runs the benchmark; returns it with its targets.
pub fn bench(args: &SegmentBenchArgs) -> anyhow::Result<SegmentBench> {
    let setup = load_setup(args.config.as_deref())?;
    let (cfg, ioc) = (setup.arm, setup.ioc);
    let segmenter = match &args.segmenter_params {
        Some(p) => read_segmenter_params(p)?,
        None => SegmenterSettings::default(),
    };
    if !(args.rest_hours.is_finite() && args.rest_hours >= 0.0) {
        anyhow::bail!(
            "--rest-hours must be finite and >= 0, got {}",
            args.rest_hours
        );
    }
    let scenario = ScenarioSettings::class(args.class);
    let generator = Generator::new(&cfg, &ioc.ipm, &scenario)?;
    let target = PointingTarget {
        l1: cfg.arm.l1,
        l2: cfg.arm.l2,
        bar_x: scenario.bar_x,
    };
    let tty = std::io::stderr().is_terminal();
    let mut all = Tally::default();
    let mut by_noise: BTreeMap<u64, Tally> = BTreeMap::new();
    let mut by_rate: BTreeMap<u64, Tally> = BTreeMap::new();
    let mut by_rate_low: BTreeMap<u64, Tally> = BTreeMap::new();
    let mut by_group: BTreeMap<String, Group> = BTreeMap::new();
    let mut dropped_samples = 0;
    let mut total_s = 0.0;
    let mut dump = match &args.dump {
        Some(p) => Some(std::io::BufWriter::new(
            std::fs::File::create(p).with_context(|| format!("cannot write {}", p.display()))?,
        )),
        None => None,
    };
    for k in 0..args.sessions {
        let seed = args.seed.wrapping_mul(1_000_003).wrapping_add(k as u64);
        if tty {
            eprint!("\rsession {}/{}", k + 1, args.sessions);
        }
        let session = generator
            .session(seed)
            .with_context(|| format!("generating session {k} (seed {seed})"))?;
        let (detections, reasons, dropped) = detect_with_reasons(&segmenter, target, &session)?;
        dropped_samples += dropped;
        total_s += session.duration;
        let score = match_session(&session.labels, &detections);
        if let Some(w) = dump.as_mut() {
            dump_session(w, &session, &detections, &reasons, &score)?;
        }
        let mut t = Tally::default();
        t.add(&session.labels, &detections, &score);
        t.rest_s = session.rest_s;
        all.merge(&t);
        let (noise, rate) = (session.sensor.noise_deg, session.sensor.rate_hz);
        by_noise.entry(noise.to_bits()).or_default().merge(&t);
        by_rate.entry(rate.to_bits()).or_default().merge(&t);
        if noise <= TARGET_NOISE_DEG {
            by_rate_low.entry(rate.to_bits()).or_default().merge(&t);
        }
        for (l, (o, _)) in session.labels.iter().zip(&score.outcomes) {
            if l.kind != LabelKind::Pointing {
                continue;
            }
            for g in group_names(l) {
                let e = by_group.entry(g).or_default();
                e.movements += 1;
                match o {
                    crate::recording::scenario::Outcome::Pointing => e.accepted += 1,
                    crate::recording::scenario::Outcome::Rejected => e.rejected += 1,
                    crate::recording::scenario::Outcome::Missed => {}
                }
            }
        }
    }
    let rest = rest_part(&generator, &segmenter, target, args, tty)?;
    if tty {
        eprintln!();
    }
    let strata = |m: &BTreeMap<u64, Tally>, unit: &str, suffix: &str| -> Vec<Stratum> {
        let mut v: Vec<(f64, &Tally)> = m.iter().map(|(k, t)| (f64::from_bits(*k), t)).collect();
        v.sort_by(|a, b| a.0.total_cmp(&b.0));
        v.into_iter()
            .map(|(x, t)| Stratum::of(format!("{} {unit}{suffix}", key(x)), Some(x), t))
            .collect()
    };
    let mut out = SegmentBench {
        sessions: args.sessions,
        seed: args.seed,
        class: args.class,
        segmenter,
        dropped_samples,
        total_s,
        all: Stratum::of("all".into(), None, &all),
        by_noise: strata(&by_noise, "deg", ""),
        by_rate_target_noise: strata(&by_rate_low, "Hz", " (noise <= 0.3)"),
        by_rate: strata(&by_rate, "Hz", ""),
        by_group,
        rest,
        targets: Vec::new(),
    };
    out.targets = table::targets(&out);
    Ok(out)
}

fn rest_part(
    generator: &Generator,
    segmenter: &SegmenterSettings,
    target: PointingTarget,
    args: &SegmentBenchArgs,
    tty: bool,
) -> anyhow::Result<RestResult> {
    const RATES: [f64; 6] = [30.0, 50.0, 100.0, 200.0, 250.0, 500.0];
    const PIECE_S: f64 = 1800.0;
    let total = args.rest_hours * 3600.0;
    let pieces = (total / PIECE_S).ceil() as usize;
    let (mut detections, mut accepted, mut seconds) = (0u64, 0u64, 0.0);
    let mut by_rate = BTreeMap::new();
    for k in 0..pieces {
        if tty {
            eprint!("\rrest {}/{}        ", k + 1, pieces);
        }
        let duration = PIECE_S.min(total - k as f64 * PIECE_S);
        let rate = RATES[k % RATES.len()];
        let mut sensor = SensorModel::plain(rate, 1.0, false);
        sensor.jitter = 0.3;
        sensor.drop_fraction = 0.03;
        let seed = args.seed.wrapping_mul(7_919).wrapping_add(k as u64);
        let session = generator.rest_session(seed, duration, sensor, 2.0)?;
        let (found, _) = detect(segmenter, target, &session)?;
        detections += found.len() as u64;
        *by_rate.entry(format!("{rate} Hz")).or_insert(0) += found.len() as u64;
        accepted += found.iter().filter(|d| d.pointing).count() as u64;
        seconds += session.duration;
    }
    let hours = seconds / 3600.0;
    Ok(RestResult {
        hours,
        detections,
        accepted,
        per_hour: if hours > 0.0 {
            detections as f64 / hours
        } else {
            0.0
        },
        by_rate,
    })
}

/// Runs `rioc bench segment`: prints the table, writes `--json`, and returns whether every
/// target is met (the caller exits 1 otherwise).
pub fn run(args: &SegmentBenchArgs) -> anyhow::Result<bool> {
    let b = bench(args)?;
    print!("{}", table(&b));
    if let Some(path) = &args.json {
        let json = serde_json::to_string_pretty(&b).context("cannot serialise the table")?;
        std::fs::write(path, json + "\n")
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    let missed: Vec<&str> = b
        .targets
        .iter()
        .filter(|t| t.measured && !t.met)
        .map(|t| t.name.as_str())
        .collect();
    if !missed.is_empty() {
        eprintln!("rioc bench segment: targets missed: {}", missed.join("; "));
    }
    Ok(missed.is_empty())
}
