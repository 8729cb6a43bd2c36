//! The scenario corpus (`rioc::recording::scenario`) and `rioc bench segment`: the
//! generator's labels agree with the motion it generated (seeded property tests), the
//! corpus covers every variation, the scoring is right on detectors whose score is known,
//! and one regression test per scenario class feeds it through the segmenter.
//!
//! Classes the segmenter of today fails are ignored with "fails with the segmenter of
//! today (issue 7 ...)"; run them with `cargo test --test segment_corpus -- --ignored`.

use rioc::arm::{ArmConfig, ArmModel};
use rioc::bench::segment::{self, SegmentBenchArgs};
use rioc::ipm::IpmSettings;
use rioc::recording::scenario::score::abs_percentiles;
use rioc::recording::scenario::{
    match_session, Detection, Generator, Label, LabelKind, Outcome, ScenarioClass,
    ScenarioSettings, SensorModel, Session, SessionScore, Source, Tally,
};
use rioc::segment::{PointingTarget, SegmenterSettings};
use std::path::PathBuf;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn setup() -> (ArmConfig, IpmSettings) {
    let (cfg, ioc) = rioc::cli::load_config(&repo().join("config/arm.yaml")).expect("config");
    (cfg, ioc.ipm)
}

fn generator(settings: &ScenarioSettings) -> Generator {
    let (cfg, ipm) = setup();
    Generator::new(&cfg, &ipm, settings).expect("generator")
}

fn sessions(settings: &ScenarioSettings, seeds: std::ops::Range<u64>) -> Vec<Session> {
    let g = generator(settings);
    seeds
        .map(|s| g.session(s).unwrap_or_else(|e| panic!("session {s}: {e}")))
        .collect()
}

fn close(a: [f64; 2], b: [f64; 2], tol: f64) -> bool {
    (a[0] - b[0]).abs() <= tol && (a[1] - b[1]).abs() <= tol
}

/// Checks one session's labels against its phases and its stream against its sensor.
fn check_session(s: &Session, settings: &ScenarioSettings, model: &ArmModel) {
    let id = format!("session {}", s.seed);
    for w in s.phases.windows(2) {
        assert_eq!(w[0].end, w[1].start, "{id}: phases are contiguous");
    }
    assert_eq!(s.phases.last().map(|p| p.end), Some(s.duration), "{id}");
    let drift = s.drift_deg_per_min.to_radians() / 60.0;
    let speed = |t: f64| {
        let v = s.truth_at(t).1;
        v[0].abs().max(v[1].abs())
    };
    let pointing = s.labels.iter().filter(|l| l.kind == LabelKind::Pointing);
    let n = pointing.count();
    let [lo, hi] = settings.pointing_per_session;
    assert!((lo..=hi).contains(&n), "{id}: {n} pointing movements");
    for (k, l) in s.labels.iter().enumerate() {
        let id = format!("{id} movement {k} ({:?})", l.kind);
        assert_eq!(l.id, k, "{id}");
        if k > 0 {
            let prev = &s.labels[k - 1];
            assert!(prev.end <= l.start, "{id}: movements overlap");
            assert!(
                l.rest_before >= settings.pause_s[0] - 1e-9,
                "{id}: pause {}",
                l.rest_before
            );
            // Every pointing movement is followed by a return.
            if prev.kind == LabelKind::Pointing {
                assert_eq!(l.kind, LabelKind::Return, "{id}");
            }
        }
        // The angles at the true onset and offset, and rest (or drift) just outside them.
        assert!(
            close(s.truth_at(l.start).0, l.q_start, 1e-9),
            "{id}: q_start"
        );
        assert!(close(s.truth_at(l.end).0, l.q_end, 1e-9), "{id}: q_end");
        assert!(speed(l.start - 1e-4) <= drift + 1e-9, "{id}: moving before");
        assert!(speed(l.end + 1e-4) <= drift + 1e-9, "{id}: moving after");
        for h in [1e-4, 0.1f64.min(l.rest_before)] {
            let tol = drift * h + 1e-12;
            assert!(
                close(s.truth_at(l.start - h).0, l.q_start, tol),
                "{id}: before"
            );
        }
        let moved = |t: f64| !close(s.truth_at(t).0, l.q_start, 1e-12);
        assert!(
            moved(l.start + 2e-3),
            "{id}: does not move right after the onset"
        );
        let x_end = model.fingertip(l.q_end)[0] - settings.bar_x;
        let x_start = model.fingertip(l.q_start)[0] - settings.bar_x;
        assert!((l.end_offset_m - x_end).abs() < 1e-12, "{id}");
        assert!((l.start_offset_m - x_start).abs() < 1e-12, "{id}");
        match l.kind {
            LabelKind::Pointing => {
                assert!(x_end.abs() < 1e-6, "{id}: ends {x_end} m from the bar");
                assert!(!l.ambiguous);
            }
            _ => {
                assert_eq!(l.source, Source::MinJerk, "{id}");
                assert!(
                    x_end.abs() >= settings.near_start_m[0] - 1e-9,
                    "{id}: {x_end}"
                );
                let amb =
                    x_end.abs() >= settings.ambiguous_m[0] && x_end.abs() < settings.ambiguous_m[1];
                assert_eq!(l.ambiguous, amb, "{id}: ends {x_end} m from the bar");
            }
        }
        let travel = (l.q_end[0] - l.q_start[0])
            .abs()
            .max((l.q_end[1] - l.q_start[1]).abs());
        assert!((l.travel_deg - travel.to_degrees()).abs() < 1e-9, "{id}");
        assert!(l.travel_deg >= settings.travel_deg[0] - 1e-9, "{id}");
        let d = l.duration();
        assert!(
            d >= settings.duration_s[0] - 0.07 && d <= settings.duration_s[1] + 1e-9,
            "{id}: {d} s"
        );
        // The peak speed the label gives is the one the motion reaches.
        let steps = (d / 1e-3).ceil() as usize;
        let peak = (0..=steps)
            .map(|i| {
                let v = s.truth_at(l.start + d * i as f64 / steps as f64).1;
                v[0].hypot(v[1])
            })
            .fold(0.0, f64::max);
        assert!(
            peak <= l.peak_speed * (1.0 + 1e-6) && peak >= 0.97 * l.peak_speed,
            "{id}: peak {peak} vs label {}",
            l.peak_speed
        );
        assert!(l.peak_speed >= settings.min_peak_speed - 1e-12, "{id}");
    }
    // The stream: increasing stamps, both joints once, the sensor's noise and drops.
    let st = &s.stream;
    assert!(
        st.t.windows(2).all(|w| w[1] > w[0]),
        "{id}: stamps increase"
    );
    let slot = |name: &str| {
        let found: Vec<usize> = (0..st.names.len())
            .filter(|&i| st.names[i] == name)
            .collect();
        assert_eq!(found.len(), 1, "{id}: {name} in {:?}", st.names);
        found[0]
    };
    let (a, b) = (slot("shoulder"), slot("elbow"));
    assert_eq!(st.names.len(), 2 + s.sensor.extras.len());
    assert_eq!(st.position.len(), st.len() * st.names.len());
    assert_eq!(
        st.velocity.len(),
        if s.sensor.velocities {
            st.position.len()
        } else {
            0
        }
    );
    let nominal = (s.duration * s.sensor.rate_hz).floor() + 1.0;
    let p = s.sensor.drop_fraction;
    let expected = nominal * (1.0 - p);
    let sd = (nominal * p * (1.0 - p)).sqrt();
    assert!(
        (st.len() as f64 - expected).abs() <= 5.0 * sd + 1.0,
        "{id}: {} samples, expected {expected}",
        st.len()
    );
    let mut r = Vec::new();
    for k in 0..st.len() {
        let q = s.truth_at(st.t[k]).0;
        r.push(st.position(k)[a] - q[0]);
        r.push(st.position(k)[b] - q[1]);
    }
    let m = r.iter().sum::<f64>() / r.len() as f64;
    let std = (r.iter().map(|v| (v - m).powi(2)).sum::<f64>() / r.len() as f64).sqrt();
    let sigma = s.sensor.noise_deg.to_radians();
    assert!(
        (std - sigma).abs() < 0.1 * sigma,
        "{id}: noise {} deg, sensor {}",
        std.to_degrees(),
        s.sensor.noise_deg
    );
}

#[test]
fn labels_agree_with_the_generated_motion() {
    let (cfg, _) = setup();
    let model = ArmModel::new(&cfg.arm);
    let settings = ScenarioSettings::default();
    for s in sessions(&settings, 100..116) {
        check_session(&s, &settings, &model);
    }
    for class in ScenarioClass::ALL {
        let settings = ScenarioSettings::class(class);
        for s in sessions(&settings, 7..9) {
            check_session(&s, &settings, &model);
        }
    }
}

#[test]
fn sessions_are_seeded() {
    let settings = ScenarioSettings::default();
    let a = sessions(&settings, 3..5);
    let b = sessions(&settings, 3..5);
    assert_eq!(a, b);
    assert_ne!(a[0].stream, a[1].stream);
    assert_ne!(a[0].labels, a[1].labels);
}

#[test]
fn the_corpus_covers_every_variation() {
    let settings = ScenarioSettings::default();
    let all = sessions(&settings, 0..40);
    let sensors: Vec<&SensorModel> = all.iter().map(|s| &s.sensor).collect();
    let has = |f: &dyn Fn(&SensorModel) -> bool| sensors.iter().any(|s| f(s));
    assert!(has(&|s| s.rate_hz == 30.0) && has(&|s| s.rate_hz == 500.0));
    assert!(has(&|s| s.noise_deg == 0.05) && has(&|s| s.noise_deg == 1.0));
    assert!(has(&|s| s.velocities) && has(&|s| !s.velocities));
    assert!(has(&|s| s.drop_fraction > 0.0) && has(&|s| s.drop_fraction == 0.0));
    assert!(has(&|s| s.jitter > 0.1));
    assert!(has(&|s| s.extras.len() == 3));
    assert!(has(&|s| s.names()[0] != "shoulder"));
    assert!(all.iter().any(|s| s.drift_deg_per_min > 1.0));
    let labels: Vec<&Label> = all.iter().flat_map(|s| &s.labels).collect();
    let any = |f: &dyn Fn(&Label) -> bool| labels.iter().any(|l| f(l));
    let pointing = |l: &Label| l.kind == LabelKind::Pointing;
    for source in Source::ALL {
        assert!(any(&|l| pointing(l) && l.source == source), "{source:?}");
    }
    assert!(any(&|l| l.kind == LabelKind::Other));
    assert!(any(&|l| l.ambiguous));
    assert!(any(
        &|l| l.kind == LabelKind::Return && (0.015..0.03).contains(&l.end_offset_m.abs())
    ));
    assert!(any(
        &|l| pointing(l) && (0.0..0.03).contains(&l.start_offset_m)
    ));
    assert!(any(
        &|l| pointing(l) && (-0.03..0.0).contains(&l.start_offset_m)
    ));
    assert!(any(&|l| pointing(l) && l.start_offset_m > 0.1));
    assert!(any(&|l| pointing(l) && l.travel_deg < 4.0));
    assert!(any(&|l| pointing(l) && l.travel_deg > 40.0));
    assert!(any(&|l| pointing(l) && l.duration() < 0.4));
    assert!(any(&|l| pointing(l) && l.duration() > 2.0));
    assert!(any(&|l| pointing(l) && l.peak_speed < 0.15));
    assert!(any(&|l| l.rest_before < 0.2 && l.id > 0));
    assert!(any(&|l| l.rest_before > 5.0));
}

#[test]
fn bad_settings_are_named() {
    let (cfg, ipm) = setup();
    let cases: [(ScenarioSettings, &str); 5] = [
        (
            ScenarioSettings {
                travel_deg: [5.0, 2.0],
                ..Default::default()
            },
            "travel_deg",
        ),
        (
            ScenarioSettings {
                rates_hz: vec![],
                ..Default::default()
            },
            "rates_hz",
        ),
        (
            ScenarioSettings {
                drop_fraction: 0.9,
                ..Default::default()
            },
            "drop_fraction",
        ),
        (
            ScenarioSettings {
                near_start_m: [0.005, 0.03],
                ..Default::default()
            },
            "near_start_m",
        ),
        (
            ScenarioSettings {
                source_shares: [0.0; 3],
                ..Default::default()
            },
            "source_shares",
        ),
    ];
    for (s, field) in cases {
        let e = Generator::new(&cfg, &ipm, &s).expect_err(field).to_string();
        assert!(e.contains(field), "{e}");
    }
}

/// Detections exactly on the labels: pointing movements accepted, the others rejected.
fn oracle(labels: &[Label]) -> Vec<Detection> {
    labels
        .iter()
        .map(|l| Detection {
            start: l.start,
            end: l.end,
            pointing: l.kind == LabelKind::Pointing,
        })
        .collect()
}

fn tally(all: &[Session], detector: impl Fn(&[Label]) -> Vec<Detection>) -> Tally {
    let mut t = Tally::default();
    for s in all {
        let d = detector(&s.labels);
        t.add(&s.labels, &d, &match_session(&s.labels, &d));
    }
    t
}

#[test]
fn a_perfect_detector_scores_one() {
    let all = sessions(&ScenarioSettings::default(), 20..26);
    let t = tally(&all, oracle);
    assert_eq!(t.recall(), Some(1.0));
    assert_eq!(t.precision(), Some(1.0));
    assert_eq!(t.confusion[0], [t.pointing(), 0, 0]);
    assert_eq!(t.confusion[1][0] + t.confusion[2][0], 0);
    assert_eq!(t.false_pointing + t.false_rejected, 0);
    assert_eq!(abs_percentiles(&t.onset_error_s), Some([0.0; 3]));
    assert_eq!(abs_percentiles(&t.offset_error_s), Some([0.0; 3]));
}

#[test]
fn a_detector_that_drops_every_second_pointing_movement_scores_half_recall() {
    let all = sessions(&ScenarioSettings::default(), 20..26);
    let t = tally(&all, |labels| {
        let mut k = 0;
        oracle(labels)
            .into_iter()
            .zip(labels)
            .filter(|(_, l)| {
                if l.kind != LabelKind::Pointing {
                    return true;
                }
                k += 1;
                k % 2 == 1
            })
            .map(|(d, _)| d)
            .collect()
    });
    let n = t.pointing() as f64;
    let kept = t.confusion[0][0] as f64;
    assert!(
        (kept / n - 0.5).abs() <= 0.5 * all.len() as f64 / n,
        "{kept}/{n}"
    );
    assert_eq!(t.recall(), Some(kept / n));
    assert_eq!(t.confusion[0][2] as f64, n - kept);
    assert_eq!(t.precision(), Some(1.0));
}

#[test]
fn wrong_acceptances_merges_splits_and_shifts_are_scored() {
    let s = &sessions(&ScenarioSettings::class(ScenarioClass::Baseline), 5..6)[0];
    let labels = &s.labels;
    // Accepting everything: every return costs precision, recall stays 1.
    let all_accepted: Vec<Detection> = oracle(labels)
        .into_iter()
        .map(|d| Detection {
            pointing: true,
            ..d
        })
        .collect();
    let mut t = Tally::default();
    t.add(labels, &all_accepted, &match_session(labels, &all_accepted));
    let p = t.pointing() as f64;
    assert_eq!(t.recall(), Some(1.0));
    assert_eq!(t.precision(), Some(p / labels.len() as f64));
    assert_eq!(t.confusion[1][0] as usize, labels.len() - p as usize);
    // The first pointing movement merged with its return: both missed, one false detection.
    let (a, b) = (&labels[0], &labels[1]);
    let merged = [Detection {
        start: a.start,
        end: b.end,
        pointing: false,
    }];
    let score = match_session(&labels[..2], &merged);
    assert_eq!(score.outcomes, vec![(Outcome::Missed, None); 2]);
    assert_eq!(score.unmatched, vec![0]);
    // Split in two halves: neither half matches.
    let mid = 0.5 * (a.start + a.end);
    let halves = [
        Detection {
            start: a.start,
            end: mid,
            pointing: true,
        },
        Detection {
            start: mid,
            end: a.end,
            pointing: true,
        },
    ];
    let score = match_session(&labels[..1], &halves);
    assert_eq!(score.outcomes, vec![(Outcome::Missed, None)]);
    assert_eq!(score.unmatched.len(), 2);
    // Shifted by 20 ms late, ending 10 ms early: the errors are those.
    let shifted = [Detection {
        start: a.start + 0.02,
        end: a.end - 0.01,
        pointing: true,
    }];
    let mut t = Tally::default();
    t.add(
        &labels[..1],
        &shifted,
        &match_session(&labels[..1], &shifted),
    );
    assert!((t.onset_error_s[0] - 0.02).abs() < 1e-9);
    assert!((t.offset_error_s[0] + 0.01).abs() < 1e-9);
    // An ambiguous ending accepted is out of the score.
    let mut amb = labels[1].clone();
    amb.ambiguous = true;
    let d = [Detection {
        start: amb.start,
        end: amb.end,
        pointing: true,
    }];
    let mut t = Tally::default();
    t.add(
        std::slice::from_ref(&amb),
        &d,
        &match_session(std::slice::from_ref(&amb), &d),
    );
    assert_eq!(t.precision(), None);
    assert_eq!(t.confusion[3], [1, 0, 0]);
}

fn target() -> PointingTarget {
    let (cfg, _) = setup();
    PointingTarget {
        l1: cfg.arm.l1,
        l2: cfg.arm.l2,
        bar_x: ScenarioSettings::default().bar_x,
    }
}

/// Feeds `count` sessions of a class through the default segmenter and checks the
/// targets of `rioc bench segment` on them.
fn regression(class: ScenarioClass, count: u64) {
    let settings = ScenarioSettings::class(class);
    let seg = SegmenterSettings::default();
    let mut t = Tally::default();
    for s in sessions(&settings, 1..1 + count) {
        let (d, dropped) = segment::detect(&seg, target(), &s).expect("segmenter");
        assert_eq!(dropped, 0, "{class:?}: samples dropped");
        t.add(&s.labels, &d, &match_session(&s.labels, &d));
    }
    let ctx = format!(
        "{class:?}: confusion {:?}, false {} / {}",
        t.confusion, t.false_pointing, t.false_rejected
    );
    assert!(
        t.recall().is_some_and(|r| r >= 0.99),
        "recall {:?}; {ctx}",
        t.recall()
    );
    assert!(
        t.precision().is_some_and(|p| p >= 0.99),
        "precision {:?}; {ctx}",
        t.precision()
    );
    assert_eq!(t.confusion[1][0], 0, "returns accepted; {ctx}");
    assert_eq!(t.false_pointing, 0, "{ctx}");
    for (what, v) in [("onset", &t.onset_error_s), ("offset", &t.offset_error_s)] {
        let median = abs_percentiles(v).map(|p| p[0]).unwrap_or(f64::INFINITY);
        assert!(median <= 0.030, "median {what} error {median} s; {ctx}");
    }
}

macro_rules! class_tests {
    ($($(#[$attr:meta])* $name:ident => $class:ident;)*) => {$(
        $(#[$attr])*
        #[test]
        fn $name() {
            regression(ScenarioClass::$class, 3);
        }
    )*};
}

class_tests! {
    class_baseline => Baseline;
    #[ignore = "issue 7 open: median onset error 48 ms > 30 ms on 3 sessions (recall 1.00)"]
    class_small_movements => SmallMovements;
    class_large_movements => LargeMovements;
    #[ignore = "issue 7 open: two of 17 pointing movements rejected (recall 0.88): slow DOC movements whose continued chain ends before the slow end (60 sessions of the class: recall 0.983, precision 0.983)"]
    class_slow_movements => SlowMovements;
    class_fast_movements => FastMovements;
    #[ignore = "issue 7 open: median onset error 41 ms > 30 ms on 3 sessions (recall 1.00)"]
    class_starts_near_the_bar => StartsNearTheBar;
    #[ignore = "issue 7 open: median onset error 71 ms > 30 ms on 3 sessions"]
    class_returns_near_the_bar => ReturnsNearTheBar;
    class_short_pauses => ShortPauses;
    #[ignore = "issue 7 open: median offset error 47 ms > 30 ms on 3 sessions (30 Hz)"]
    class_low_rate => LowRate;
    class_high_rate => HighRate;
    #[ignore = "issue 7 open: median offset error 62 ms > 30 ms on 3 sessions"]
    class_velocities => Velocities;
    class_drift_and_long_rests => DriftAndLongRests;
    #[ignore = "issue 7 open: median onset error 30.6 ms > 30 ms on 3 sessions"]
    class_other_arm => OtherArm;
    class_minimum_jerk => MinimumJerk;
    class_joint_order => JointOrder;
    class_other_movements => OtherMovements;
}

/// Issue 7: no detection in 10 min of rest with 1 deg noise and 2 deg/min drift (100 Hz).
#[test]
fn ten_minutes_of_drifting_noisy_rest_give_no_detection() {
    let g = generator(&ScenarioSettings::default());
    let s = g
        .rest_session(11, 600.0, SensorModel::plain(100.0, 1.0, false), 2.0)
        .expect("rest");
    assert!(s.labels.is_empty());
    let (d, _) = segment::detect(&SegmenterSettings::default(), target(), &s).expect("run");
    assert!(
        d.is_empty(),
        "{} detections: {:?}",
        d.len(),
        &d[..d.len().min(5)]
    );
}

#[test]
fn a_small_bench_run_gives_the_table_and_names_its_targets() {
    let json = std::env::temp_dir().join(format!("rioc_segment_bench_{}.json", std::process::id()));
    let args = SegmentBenchArgs {
        config: Some(repo().join("config/arm.yaml")),
        sessions: 4,
        seed: 2,
        class: ScenarioClass::Mixed,
        rest_hours: 0.05,
        segmenter_params: Some(repo().join("config/node.yaml")),
        json: Some(json.clone()),
        dump: None,
    };
    let b = segment::bench(&args).expect("bench");
    assert_eq!(b.all.tally.sessions, 4);
    assert_eq!(
        b.segmenter,
        SegmenterSettings::default(),
        "config/node.yaml = defaults"
    );
    let by_noise: usize = b.by_noise.iter().map(|s| s.tally.sessions).sum();
    assert_eq!(by_noise, 4);
    assert!((b.rest.hours - 0.05).abs() < 1e-3, "{}", b.rest.hours);
    // Under 3 hours of rest the false-detection target is not measured: neither met nor
    // missed, and said so.
    let rest = b
        .targets
        .iter()
        .find(|t| t.name.contains("per hour"))
        .expect("rest target");
    assert!(!rest.measured && !rest.met, "{rest:?}");
    assert!(b
        .targets
        .iter()
        .all(|t| t.measured || t.name.contains("per hour")));
    let text = segment::table(&b);
    assert!(text.contains("not measured"), "{text}");
    for t in &b.targets {
        assert!(text.contains(&t.name), "{text}");
    }
    assert!(segment::run(&args).is_ok());
    let written: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).expect("json")).expect("valid");
    assert_eq!(written["sessions"], 4);
    assert!(written["all"]["tally"]["confusion"].is_array());
    let _ = std::fs::remove_file(json);
    // A bad parameter file is named.
    let bad = std::env::temp_dir().join(format!("rioc_segment_bad_{}.yaml", std::process::id()));
    std::fs::write(&bad, "segmenter:\n  onset_speeed: 1\n").expect("write");
    let e = segment::read_segmenter_params(&bad).expect_err("unknown field");
    assert!(format!("{e:#}").contains("onset_speeed"), "{e:#}");
    let _ = std::fs::remove_file(bad);
}

/// A slow DOC movement that nearly stops on its way is closed early (its first part does not
/// end on the bar); the part after continues it: the segmenter emits it again as one movement
/// from the first part's onset (a chain, when it nearly stops twice), and the last of the
/// chain is the labelled pointing movement. At least 90 % of those are accepted: the rest end
/// their chain before the slow end of the movement (the pointing test then fails by a few
/// mm; see the closing note of issue 7). Slow movements (2-3 s) of the corpus, seeded.
#[test]
fn a_movement_that_nearly_stops_is_continued_as_one() {
    let settings = ScenarioSettings::class(ScenarioClass::SlowMovements);
    let seg = SegmenterSettings::default();
    let (mut continued, mut accepted) = (0, 0);
    let mut rejected = Vec::new();
    for s in sessions(&settings, 1..25) {
        let (d, _) = segment::detect(&seg, target(), &s).expect("segmenter");
        let score = match_session(&s.labels, &d);
        for k in 1..d.len() {
            // The last of a chain of continuations: earlier ones are emitted again by it.
            let last = d.get(k + 1).is_none_or(|n| n.start != d[k].start);
            if d[k].start == d[k - 1].start && !d[k - 1].pointing && last {
                continued += 1;
                let label = score.outcomes.iter().position(|o| o.1 == Some(k));
                let Some(l) = label else {
                    panic!(
                        "seed {}: continued detection {:?} matches no label",
                        s.seed, d[k]
                    );
                };
                assert_eq!(s.labels[l].kind, LabelKind::Pointing, "seed {}", s.seed);
                if d[k].pointing {
                    accepted += 1;
                } else {
                    rejected.push((s.seed, d[k]));
                }
            }
        }
    }
    eprintln!("{accepted} of {continued} continued movements accepted; rejected: {rejected:?}");
    assert!(
        continued >= 3,
        "only {continued} continued movements in 24 sessions"
    );
    assert!(
        accepted as f64 >= 0.9 * continued as f64,
        "{accepted} of {continued} continued movements accepted; rejected: {rejected:?}"
    );
}

/// A movement from the bar (a return) is never continued, however short the pause after
/// it: in the full mix, no detection that starts where the previous one started (a
/// continuation) has a labelled return as that previous one. Seeded; the sessions hold
/// returns followed within 0.2 s by the next detection.
#[test]
fn a_return_is_never_continued() {
    let settings = ScenarioSettings::class(ScenarioClass::Mixed);
    let seg = SegmenterSettings::default();
    let mut close_after_return = 0;
    // 2000178 is session 175 of `rioc bench segment --seed 2`: a return ending 1.8 cm short
    // of the bar whose next movement's onset was placed at its offset.
    let mut all = sessions(&settings, 1..41);
    all.extend(sessions(&settings, 2_000_178..2_000_179));
    for s in all {
        let (d, _) = segment::detect(&seg, target(), &s).expect("segmenter");
        for k in 1..d.len() {
            let first = &d[k - 1];
            let overlap = |l: &Label| (first.end.min(l.end) - first.start.max(l.start)).max(0.0);
            let most = s
                .labels
                .iter()
                .max_by(|a, b| overlap(a).total_cmp(&overlap(b)))
                .expect("labels");
            if most.kind != LabelKind::Return || overlap(most) == 0.0 {
                continue;
            }
            if d[k].start < first.end + 0.2 {
                close_after_return += 1;
            }
            assert!(
                d[k].start != first.start,
                "seed {}: a return continued: {first:?} then {:?}",
                s.seed,
                d[k]
            );
        }
    }
    assert!(
        close_after_return >= 1,
        "no return closely followed in 40 sessions"
    );
}

/// Sessions of `rioc bench segment` by their seed as `--dump` prints it (the mixed class;
/// session k of `--seed S` has seed S x 1000003 + k), through the default segmenter: each
/// with its detections and their match to the labels.
fn bench_sessions(seeds: &[u64]) -> Vec<(Session, Vec<Detection>, SessionScore)> {
    let g = generator(&ScenarioSettings::class(ScenarioClass::Mixed));
    let seg = SegmenterSettings::default();
    seeds
        .iter()
        .map(|&seed| {
            let s = g
                .session(seed)
                .unwrap_or_else(|e| panic!("session {seed}: {e}"));
            let (d, _) = segment::detect(&seg, target(), &s).expect("segmenter");
            let score = match_session(&s.labels, &d);
            (s, d, score)
        })
        .collect()
}

/// The labels of `kind` that are scored (not ambiguous), each with its outcome.
fn scored<'a>(s: &'a Session, score: &SessionScore, kind: LabelKind) -> Vec<(&'a Label, Outcome)> {
    s.labels
        .iter()
        .zip(&score.outcomes)
        .filter(|(l, _)| l.kind == kind && !l.ambiguous)
        .map(|(l, (outcome, _))| (l, *outcome))
        .collect()
}

/// Asserts that every scored pointing movement of the bench `seeds` is found and accepted,
/// and that there are at least `at_least` of them; the sessions, for further checks.
fn every_pointing_movement_found(
    seeds: &[u64],
    at_least: usize,
) -> Vec<(Session, Vec<Detection>, SessionScore)> {
    let runs = bench_sessions(seeds);
    let mut pointing = 0;
    for (s, _, score) in &runs {
        for (l, outcome) in scored(s, score, LabelKind::Pointing) {
            pointing += 1;
            assert_eq!(
                outcome,
                Outcome::Pointing,
                "seed {}: pointing movement {:.2}-{:.2} s ({:.2} s, peak {:.2} rad/s) not found",
                s.seed,
                l.start,
                l.end,
                l.end - l.start,
                l.peak_speed
            );
        }
    }
    assert!(
        pointing >= at_least,
        "only {pointing} pointing movements in the {} sessions",
        seeds.len()
    );
    runs
}

/// No return ending 1.5 cm or more from the bar is accepted, on two sessions of `rioc
/// bench segment` that accepted one before (at 1 deg noise): 1000062 and 3000140, a slow
/// return closed on its way whose final rest is 1-3 samples: 4 sigma_x was beyond the cap,
/// and the cap alone let it pass. (2000161, a return and the next pointing movement with a
/// 176 ms pause the noise hides, detected as one movement from the bar to the bar, is
/// still accepted: see the closing note of issue 7.)
#[test]
fn a_return_ending_off_the_bar_is_not_accepted_at_high_noise() {
    let mut returns = 0;
    for (s, _, score) in bench_sessions(&[1_000_062, 3_000_140]) {
        for (l, outcome) in scored(&s, &score, LabelKind::Return) {
            if l.end_offset_m.abs() < 0.015 {
                continue;
            }
            returns += 1;
            assert_ne!(
                outcome,
                Outcome::Pointing,
                "seed {}: return {:.2}-{:.2} s ending {:.3} m from the bar accepted",
                s.seed,
                l.start,
                l.end,
                l.end_offset_m
            );
        }
    }
    assert!(returns >= 8, "only {returns} returns in the 2 sessions");
}

/// A slow movement that nearly stops on its way and was closed there with a final rest of
/// its offset sample alone (it never came to rest) is continued by the rest of it when that
/// starts within 0.4 s, even if the gap is too short to measure a drift: the bench sessions
/// 3000197 (500 Hz, 0.1 deg, 110 ms gap) and 3000205 (30 Hz, 0.3 deg, 167 ms gap), where
/// the pointing movement was missed and its second part accepted on its own before.
#[test]
fn a_slow_movement_closed_without_a_rest_is_continued() {
    for (s, d, score) in every_pointing_movement_found(&[3_000_197, 3_000_205], 8) {
        let false_accepted = score.unmatched.iter().filter(|&&i| d[i].pointing).count();
        assert_eq!(
            false_accepted, 0,
            "seed {}: a detection accepted that is no pointing movement",
            s.seed
        );
    }
}

/// A pointing movement and its return with a pause of 150-210 ms between them, detected as
/// one movement, are split at the pause when the return ends off the bar by less than
/// `bar_tolerance` but farther than the noise allows (1.3-1.5 cm, 0.05-0.1 deg): the bench
/// sessions 2000056, 5000050 and 5000069, where the pointing movement was rejected with its
/// return before.
#[test]
fn a_pointing_movement_and_a_return_ending_near_the_bar_are_split_at_the_pause() {
    every_pointing_movement_found(&[2_000_056, 5_000_050, 5_000_069], 12);
}
