//! Segmentation of synthetic joint streams: exact segment counts and boundaries.

mod segment_support;

use rioc::segment::{
    DropKind, DropReason, JointInput, PointingTarget, Segment, Segmenter, SegmenterSettings,
    Verdict,
};
use segment_support::*;

fn target() -> PointingTarget {
    PointingTarget {
        l1: L1,
        l2: L2,
        bar_x: BAR_X,
    }
}

fn segmenter() -> Segmenter {
    Segmenter::new(SegmenterSettings::default(), target()).expect("default settings are valid")
}

/// Runs a stream through a fresh segmenter with the given joint layout per sample.
fn run_with<F>(s: &Stream, mut layout: F) -> (Vec<Segment>, Segmenter)
where
    F: FnMut(usize, f64, [f64; 2], [f64; 2]) -> (Vec<String>, Vec<f64>, Vec<f64>),
{
    let mut seg = segmenter();
    let mut out = Vec::new();
    for i in 0..s.t.len() {
        let (names, pos, vel) = layout(i, s.t[i], s.q[i], s.dq[i]);
        let input = JointInput {
            t: s.t[i],
            names: &names,
            position: &pos,
            velocity: &vel,
        };
        out.extend(seg.push(&input).expect("valid sample"));
    }
    out.extend(seg.finish());
    (out, seg)
}

fn plain(_: usize, _: f64, q: [f64; 2], _: [f64; 2]) -> (Vec<String>, Vec<f64>, Vec<f64>) {
    (
        vec!["shoulder".into(), "elbow".into()],
        vec![q[0], q[1]],
        vec![],
    )
}

fn run(s: &Stream) -> Vec<Segment> {
    run_with(s, plain).0
}

/// Asserts one segment per true movement, pointing exactly for those ending on the bar,
/// with both boundaries within `tol` seconds.
fn check(segs: &[Segment], s: &Stream, tol: f64) {
    for seg in segs {
        eprintln!(
            "seg {} [{:.3}, {:.3}] peak {:.2} x_end {:.3} {:?}",
            seg.id, seg.start, seg.end, seg.peak_speed, seg.x_end, seg.verdict
        );
    }
    for tr in &s.truth {
        eprintln!(
            "truth [{:.3}, {:.3}] to_bar {}",
            tr.start, tr.end, tr.to_bar
        );
    }
    assert_eq!(segs.len(), s.truth.len(), "segment count");
    for (k, (seg, tr)) in segs.iter().zip(&s.truth).enumerate() {
        assert_eq!(seg.id, k as u32);
        assert_eq!(
            seg.verdict == Verdict::Pointing,
            tr.to_bar,
            "segment {k}: {:?}",
            seg.verdict
        );
        if !tr.to_bar {
            let Verdict::Rejected(reason) = &seg.verdict else {
                unreachable!()
            };
            assert!(reason.contains("from the bar"), "{reason}");
        }
        assert!(
            (seg.start - tr.start).abs() <= tol,
            "segment {k} start {} vs {}",
            seg.start,
            tr.start
        );
        assert!(
            (seg.end - tr.end).abs() <= tol,
            "segment {k} end {} vs {}",
            seg.end,
            tr.end
        );
        assert_eq!(seg.t.len(), seg.q.len());
        // The fits' times, within half a sampling interval (100 Hz) of the first and last
        // samples.
        let last = seg.t[seg.t.len() - 1];
        assert!(
            (seg.start - seg.t[0]).abs() <= 0.005 + 1e-9 && (seg.end - last).abs() <= 0.005 + 1e-9,
            "segment {k}: [{}, {}] against samples [{}, {last}]",
            seg.start,
            seg.end,
            seg.t[0]
        );
        assert!(seg.t.windows(2).all(|w| w[1] > w[0]));
    }
}

#[test]
fn clean_session_gives_exact_segments() {
    let s = session();
    let segs = run(&s);
    check(&segs, &s, 0.0101);
    assert_eq!(
        segs.iter()
            .filter(|g| g.verdict == Verdict::Pointing)
            .count(),
        3
    );
}

#[test]
fn noisy_sessions_give_the_same_segments() {
    // 0.5 deg of angle noise, several seeds: same counts and verdicts, boundaries within
    // 0.15 s (the noise-free bound is 0.04 s): at 0.5 deg the scenario corpus of `rioc
    // bench segment` (seed 1) has 90th percentiles of 105 ms (onset) and 147 ms (offset).
    for seed in 1..=6 {
        let mut s = session();
        add_noise(&mut s, 0.5f64.to_radians(), seed);
        let segs = run(&s);
        check(&segs, &s, 0.15);
    }
}

#[test]
fn joint_order_and_extra_joints_do_not_matter() {
    let s = session();
    let reference = run(&s);
    let (shuffled, seg) = run_with(&s, |i, _, q, _| {
        if i % 2 == 0 {
            (
                vec![
                    "wrist".into(),
                    "elbow".into(),
                    "torso".into(),
                    "shoulder".into(),
                ],
                vec![0.3, q[1], -1.0, q[0]],
                vec![],
            )
        } else {
            (
                vec!["elbow".into(), "shoulder".into()],
                vec![q[1], q[0]],
                vec![],
            )
        }
    });
    assert_eq!(shuffled, reference);
    assert_eq!(seg.stats().dropped_total(), 0);
    assert_eq!(seg.stats().accepted, s.t.len() as u64);
}

#[test]
fn reported_velocities_are_used() {
    let s = session();
    let (segs, _) = run_with(&s, |_, _, q, dq| {
        (
            vec!["shoulder".into(), "elbow".into()],
            vec![q[0], q[1]],
            vec![dq[0], dq[1]],
        )
    });
    check(&segs, &s, 0.0101);
    // Detection is on the angles (in units of their measured noise), so reported
    // velocities do not change the segments; they must really be read, though: the peak
    // speed is theirs (zero velocities give a zero peak on the same segments).
    // (Before the noise-relative detection, zero velocities meant no segment at all.)
    let (zero, seg) = run_with(&s, |_, _, q, _| {
        (
            vec!["shoulder".into(), "elbow".into()],
            vec![q[0], q[1]],
            vec![0.0, 0.0],
        )
    });
    check(&zero, &s, 0.0101);
    assert!(zero.iter().all(|g| g.peak_speed == 0.0));
    assert!(segs.iter().all(|g| g.peak_speed > 0.5));
    assert_eq!(seg.stats().segments, s.truth.len() as u32);
}

#[test]
fn bad_samples_are_dropped_with_reasons_and_change_nothing() {
    let s = session();
    let reference = run(&s);
    let mut seg = segmenter();
    let mut out = Vec::new();
    let names = vec!["shoulder".to_string(), "elbow".to_string()];
    let mut reasons = Vec::new();
    let mut push = |seg: &mut Segmenter,
                    t: f64,
                    names: &[String],
                    pos: &[f64],
                    vel: &[f64],
                    out: &mut Vec<Segment>| {
        let input = JointInput {
            t,
            names,
            position: pos,
            velocity: vel,
        };
        match seg.push(&input) {
            Ok(v) => out.extend(v),
            Err(r) => reasons.push(r),
        }
    };
    for i in 0..s.t.len() {
        let (t, q) = (s.t[i], s.q[i]);
        push(&mut seg, t, &names, &q, &[], &mut out);
        if i % 50 == 7 {
            push(
                &mut seg,
                t + 0.001,
                &names,
                &[f64::NAN, q[1]],
                &[],
                &mut out,
            );
            push(&mut seg, t + 0.002, &names, &[q[0]], &[], &mut out);
            push(&mut seg, t + 0.003, &names, &q, &[0.1], &mut out);
            let other = vec!["hip".to_string(), "knee".to_string()];
            push(&mut seg, t + 0.004, &other, &q, &[], &mut out);
            push(&mut seg, t - 0.5, &names, &q, &[], &mut out);
            push(&mut seg, t, &names, &q, &[], &mut out);
            push(&mut seg, f64::INFINITY, &names, &q, &[], &mut out);
            push(
                &mut seg,
                t + 0.005,
                &names,
                &[q[0], f64::INFINITY],
                &[],
                &mut out,
            );
            let twice = vec!["elbow".to_string(), "shoulder".to_string(), "elbow".into()];
            push(&mut seg, t + 0.006, &twice, &[1.0, 2.0, 3.0], &[], &mut out);
        }
    }
    out.extend(seg.finish());
    assert_eq!(out, reference);
    let bursts = s.t.iter().enumerate().filter(|(i, _)| i % 50 == 7).count() as u64;
    let stats = seg.stats();
    assert_eq!(stats.dropped[&DropKind::NonFinite], 2 * bursts);
    assert_eq!(stats.dropped[&DropKind::LengthMismatch], 2 * bursts);
    assert_eq!(stats.dropped[&DropKind::MissingJoint], bursts);
    assert_eq!(stats.dropped[&DropKind::TimeNotIncreasing], 2 * bursts);
    assert_eq!(stats.dropped[&DropKind::BadTime], bursts);
    assert_eq!(stats.dropped[&DropKind::DuplicateJoint], bursts);
    assert_eq!(stats.dropped_total(), 9 * bursts);
    assert_eq!(stats.accepted, s.t.len() as u64);
    let text: Vec<String> = reasons[..9].iter().map(|r| r.to_string()).collect();
    assert!(
        text[0].contains("position of joint 'shoulder' is NaN"),
        "{}",
        text[0]
    );
    assert!(
        text[1].contains("1 position values for 2 joint names"),
        "{}",
        text[1]
    );
    assert!(
        text[2].contains("1 velocity values for 2 joint names"),
        "{}",
        text[2]
    );
    assert!(
        text[3].contains("joint 'shoulder' is missing (message has: hip, knee)"),
        "{}",
        text[3]
    );
    assert!(
        text[4].contains("is not after the previous sample's"),
        "{}",
        text[4]
    );
    assert!(matches!(reasons[5], DropReason::TimeNotIncreasing { .. }));
    assert!(text[6].contains("not a finite number"), "{}", text[6]);
    assert!(
        text[7].contains("position of joint 'elbow' is inf"),
        "{}",
        text[7]
    );
    assert!(
        text[8].contains("joint 'elbow' appears more than once"),
        "{}",
        text[8]
    );
}

fn reason(seg: &Segment) -> &str {
    match &seg.verdict {
        Verdict::Rejected(r) => r,
        Verdict::Pointing => panic!("segment {} is pointing", seg.id),
    }
}

#[test]
fn short_unrested_long_and_unfinished_movements_are_rejected() {
    let start = [-1.4, 0.2];
    let bar = on_bar(-0.3, BAR_X);
    let mid = [-1.0, 0.5];
    let pieces = [
        Piece::Rest(0.8),
        // A twitch: too short to be a movement worth identifying.
        Piece::Move {
            to: [-1.28, 0.2],
            duration: 0.12,
        },
        Piece::Rest(0.8),
        // Two movements with a short rest between them (min_rest is 0.6 s here): the first
        // neither starts nor ends on the bar, so the second continues it.
        Piece::Move {
            to: mid,
            duration: 0.7,
        },
        Piece::Rest(0.3),
        Piece::Move {
            to: bar,
            duration: 0.7,
        },
        Piece::Rest(1.0),
        // Too slow and long (max_duration 4 s).
        Piece::Move {
            to: start,
            duration: 6.0,
        },
        Piece::Rest(1.0),
        // A pointing movement cut off by the end of the stream.
        Piece::Move {
            to: bar,
            duration: 1.0,
        },
    ];
    let mut s = stream(start, &pieces, 100.0, 0.0);
    let cut = s.t.iter().position(|&t| t > 12.5).unwrap_or(s.t.len());
    s.t.truncate(cut);
    s.q.truncate(cut);
    let settings = SegmenterSettings {
        min_rest: 0.6,
        ..SegmenterSettings::default()
    };
    let mut seg = Segmenter::new(settings, target()).expect("valid");
    let segs = feed(&mut seg, &s.t, &s.q);
    for g in &segs {
        eprintln!("{} [{:.2}, {:.2}] {:?}", g.id, g.start, g.end, g.verdict);
    }
    // The slow movement is not given up open at max_duration (only at twice that): it
    // closes at its end, as one segment, and the duration test rejects it.
    assert_eq!(segs.len(), 5);
    assert!(
        reason(&segs[0]).contains("below min_duration"),
        "{}",
        reason(&segs[0])
    );
    assert!(
        reason(&segs[1]).contains("from the bar"),
        "{}",
        reason(&segs[1])
    );
    // Less than min_rest after a movement that neither started nor ended on the bar: the
    // two are one movement, emitted again from the first one's onset, and it ends on the
    // bar.
    assert_eq!(segs[2].start, segs[1].start);
    assert_eq!(segs[2].verdict, Verdict::Pointing, "{:?}", segs[2].verdict);
    assert!(segs[2].end > segs[1].end + 0.5);
    assert!(
        reason(&segs[3]).contains("longer than max_duration"),
        "{}",
        reason(&segs[3])
    );
    assert!(segs[3].end - segs[3].start > 5.5, "{:?}", segs[3]);
    assert!(
        reason(&segs[4]).contains("stream ended"),
        "{}",
        reason(&segs[4])
    );
    assert!((segs[4].end - s.t[cut - 1]).abs() < 1e-12);
    assert_eq!(seg.stats().rejected, 4);
    assert_eq!(seg.stats().pointing, 1);
}

#[test]
fn a_movement_still_going_after_twice_max_duration_is_given_up_open() {
    let start = [-1.4, 0.2];
    let pieces = [
        Piece::Rest(1.0),
        Piece::Move {
            to: on_bar(-0.3, BAR_X),
            duration: 10.0,
        },
        Piece::Rest(1.0),
    ];
    let s = stream(start, &pieces, 100.0, 0.0);
    let segs = run(&s);
    let first = segs.first().expect("a segment");
    assert!(
        reason(first).contains("still going after 8.0")
            && reason(first).contains("2 x max_duration 4.00 s"),
        "{}",
        reason(first)
    );
    // Given up while it moves, about 8 s after its detection.
    assert!(first.end < 1.0 + 9.0, "{:?}", (first.start, first.end));
}

#[test]
fn sub_movements_without_a_stop_stay_one_segment() {
    // A 0.05 s pause does not end a movement (offset_hold): the whole reach is one segment.
    let start = [-1.4, 0.2];
    let pieces = [
        Piece::Rest(0.8),
        Piece::Move {
            to: [-1.0, 0.5],
            duration: 0.6,
        },
        Piece::Rest(0.05),
        Piece::Move {
            to: on_bar(-0.3, BAR_X),
            duration: 0.6,
        },
        Piece::Rest(1.0),
    ];
    let s = stream(start, &pieces, 100.0, 0.0);
    let segs = run(&s);
    assert_eq!(segs.len(), 1, "{segs:?}");
    assert_eq!(segs[0].verdict, Verdict::Pointing);
    assert!((segs[0].start - 0.8).abs() <= 0.04, "{}", segs[0].start);
    assert!((segs[0].end - 2.05).abs() <= 0.04, "{}", segs[0].end);
}

#[test]
fn a_gap_restarts_the_segmenter() {
    let start = [-1.4, 0.2];
    let bar = on_bar(-0.3, BAR_X);
    let pieces = [
        Piece::Rest(0.8),
        Piece::Move {
            to: bar,
            duration: 1.0,
        },
        Piece::Rest(1.0),
        Piece::Move {
            to: start,
            duration: 1.0,
        },
        Piece::Rest(1.0),
    ];
    let mut s = stream(start, &pieces, 100.0, 0.0);
    // Remove 0.4 s in the middle of the first movement.
    let keep: Vec<usize> = (0..s.t.len())
        .filter(|&i| !(1.2..1.6).contains(&s.t[i]))
        .collect();
    s.t = keep.iter().map(|&i| s.t[i]).collect();
    s.q = keep.iter().map(|&i| s.q[i]).collect();
    let (segs, seg) = run_with(&s, plain);
    assert_eq!(seg.stats().gaps, 1);
    assert_eq!(segs.len(), 3, "{segs:?}");
    assert!(
        reason(&segs[0]).contains("stream gap of 0.4"),
        "{}",
        reason(&segs[0])
    );
    // After the gap the arm decelerates onto the bar with no rest seen before: rejected,
    // not identified; the return is detected normally.
    assert!(
        reason(&segs[1]).contains("of rest before the onset"),
        "{}",
        reason(&segs[1])
    );
    assert!((segs[1].x_end - BAR_X).abs() < 1e-9);
    assert!(
        reason(&segs[2]).contains("from the bar"),
        "{}",
        reason(&segs[2])
    );
}

#[test]
fn settings_validate_and_name_the_field() {
    let ok = SegmenterSettings::default();
    assert!(ok.validate().is_ok());
    let cases: Vec<(SegmenterSettings, &str)> = vec![
        (
            SegmenterSettings {
                offset_speed: 2.5,
                ..ok.clone()
            },
            "offset_speed",
        ),
        (
            SegmenterSettings {
                speed_window: f64::NAN,
                ..ok.clone()
            },
            "speed_window",
        ),
        (
            SegmenterSettings {
                min_rest: -1.0,
                ..ok.clone()
            },
            "min_rest",
        ),
        (
            SegmenterSettings {
                rest_fraction: 1.5,
                ..ok.clone()
            },
            "rest_fraction",
        ),
        (
            SegmenterSettings {
                min_duration: 5.0,
                ..ok.clone()
            },
            "min_duration",
        ),
        (
            SegmenterSettings {
                joint_names: ["a".into(), "a".into()],
                ..ok.clone()
            },
            "joint_names",
        ),
        (
            SegmenterSettings {
                rest_speed: 1.0,
                ..ok.clone()
            },
            "rest_speed",
        ),
    ];
    for (settings, field) in cases {
        let err = settings.validate().expect_err(field);
        assert_eq!(err.field, field);
        assert!(err.to_string().contains(field), "{err}");
        assert!(Segmenter::new(settings, target()).is_err());
    }
    let bad_arm = PointingTarget {
        l1: -0.3,
        ..target()
    };
    let err = Segmenter::new(ok, bad_arm).expect_err("negative link");
    assert!(err.to_string().contains("arm.l1"), "{err}");
}

#[test]
fn settings_parse_with_defaults_and_reject_unknown_fields() {
    let s: SegmenterSettings =
        serde_yaml::from_str("onset_speed: 0.5\njoint_names: [j1, j2]\n").expect("parses");
    assert_eq!(s.onset_speed, 0.5);
    assert_eq!(s.joint_names, ["j1".to_string(), "j2".to_string()]);
    assert_eq!(s.offset_speed, SegmenterSettings::default().offset_speed);
    let err = serde_yaml::from_str::<SegmenterSettings>("onset_sped: 0.5\n").expect_err("typo");
    assert!(err.to_string().contains("onset_sped"), "{err}");
}

#[test]
fn other_sampling_rates_and_time_origins() {
    // 50 Hz and 250 Hz streams with a large absolute time origin (epoch seconds).
    let starts = [-1.4, 0.2];
    let bar = on_bar(-0.4, BAR_X);
    let pieces = [
        Piece::Rest(1.0),
        Piece::Move {
            to: bar,
            duration: 1.1,
        },
        Piece::Rest(1.0),
        Piece::Move {
            to: starts,
            duration: 0.9,
        },
        Piece::Rest(1.0),
    ];
    for rate in [50.0, 250.0] {
        let s = stream(starts, &pieces, rate, 1.7e9);
        let segs = run(&s);
        check(&segs, &s, 0.0101);
    }
}
