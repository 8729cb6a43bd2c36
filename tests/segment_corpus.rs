//! The scenario corpus (`rioc::recording::scenario`): the generator's labels agree with
//! the motion it generated (seeded property tests), the corpus covers every variation, and
//! the scoring is right on detectors whose score is known. The segmenter on the corpus is
//! tests/segment_regression.rs.

mod common;

use common::scenario::{sessions, setup};
use rioc::arm::ArmModel;
use rioc::recording::scenario::score::abs_percentiles;
use rioc::recording::scenario::{
    match_session, Detection, Generator, Label, LabelKind, Outcome, ScenarioClass,
    ScenarioSettings, SensorModel, Session, Source, Tally,
};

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
        // The slowest speed inside, against an independent sampling of the truth (every
        // 0.1 ms over the middle 70 %; the label samples every millisecond): a minimum-jerk
        // profile is slowest at 15 % and 85 % of its duration, 30 x^2 (1 - x)^2 / 1.875.
        let (a, b) = (l.start + 0.15 * l.duration(), l.end - 0.15 * l.duration());
        let n = ((b - a) / 1e-4).ceil() as usize;
        let slowest = (0..=n)
            .map(|i| {
                let v = s.truth_at(a + (b - a) * i as f64 / n as f64).1;
                v[0].hypot(v[1])
            })
            .fold(f64::INFINITY, f64::min)
            / l.peak_speed;
        assert!(
            (0.0..=1.0).contains(&l.slowest_inside) && (l.slowest_inside - slowest).abs() < 0.01,
            "{id}: slowest inside {} vs {slowest}",
            l.slowest_inside
        );
        if l.source == Source::MinJerk {
            let mj = 30.0 * 0.15f64.powi(2) * 0.85f64.powi(2) / 1.875;
            assert!(
                (l.slowest_inside - mj).abs() < 1e-3,
                "{id}: {}",
                l.slowest_inside
            );
        }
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
    assert!(any(&|l| pointing(l) && l.slowest_inside < 0.2));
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
