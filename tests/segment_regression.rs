//! The segmenter on the scenario corpus: one regression test per scenario class, the
//! drifting rest, a small `rioc bench segment` run, and the bench sessions each rule of
//! `src/segment` was made for.
//!
//! Targets the segmenter of today misses are ignored with "issue 7 open: ..." (a class that
//! misses only its boundary medians keeps its detection targets in the test run, and the
//! medians go to an ignored `_boundaries` test); run them with
//! `cargo test --test segment_regression -- --ignored`.

mod common;

use common::scenario::{generator, sessions, target};
use rioc::bench::segment::{self, SegmentBenchArgs};
use rioc::recording::scenario::score::abs_percentiles;
use rioc::recording::scenario::{
    match_session, Detection, Label, LabelKind, Outcome, ScenarioClass, ScenarioSettings,
    SensorModel, Session, SessionScore, Tally,
};
use rioc::segment::{BoundaryShape, SegmenterSettings, Verdict};

/// Which targets of `rioc bench segment` a class test checks.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Targets {
    /// Recall, precision, no return and no unmatched detection accepted, and median
    /// onset / offset errors of at most 30 ms.
    All,
    /// All but the boundary medians.
    Detection,
    /// The boundary medians only.
    Boundaries,
}

/// Feeds `count` sessions of a class through the default segmenter and checks `targets`
/// on them.
fn regression(class: ScenarioClass, count: u64, targets: Targets) {
    regression_of(
        &SegmenterSettings::default(),
        &format!("{class:?}"),
        &ScenarioSettings::class(class),
        count,
        targets,
    );
}

/// [`regression`] with the segmenter settings `seg` on sessions of `settings`, named
/// `class` in the messages.
fn regression_of(
    seg: &SegmenterSettings,
    class: &str,
    settings: &ScenarioSettings,
    count: u64,
    targets: Targets,
) {
    let mut t = Tally::default();
    for s in sessions(settings, 1..1 + count) {
        let (d, dropped) = segment::detect(seg, target(), &s).expect("segmenter");
        assert_eq!(dropped, 0, "{class}: samples dropped");
        t.add(&s.labels, &d, &match_session(&s.labels, &d));
    }
    let ctx = format!(
        "{class}: confusion {:?}, false {} / {}",
        t.confusion, t.false_pointing, t.false_rejected
    );
    let medians = [&t.onset_error_s, &t.offset_error_s]
        .map(|v| abs_percentiles(v).map(|p| p[0]).unwrap_or(f64::INFINITY));
    eprintln!(
        "{class}: recall {:?} precision {:?} median onset / offset error {:.4} / {:.4} s",
        t.recall(),
        t.precision(),
        medians[0],
        medians[1]
    );
    if targets != Targets::Boundaries {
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
    }
    if targets != Targets::Detection {
        for (what, median) in ["onset", "offset"].into_iter().zip(medians) {
            assert!(median <= 0.030, "median {what} error {median} s; {ctx}");
        }
    }
}

/// Sessions per class test: about 200 pointing movements, as the class runs of `rioc bench
/// segment --class C --sessions 40`. Three sessions (15-17 movements) left the median
/// boundary error to a few movements: the velocities class read 38 ms on sessions 1-3 and
/// 19.6 ms on the 40 of the bench.
const CLASS_SESSIONS: u64 = 40;

macro_rules! class_tests {
    ($($(#[$attr:meta])* $name:ident => $class:ident, $targets:ident;)*) => {$(
        $(#[$attr])*
        #[test]
        fn $name() {
            regression(ScenarioClass::$class, CLASS_SESSIONS, Targets::$targets);
        }
    )*};
}

// Where a class misses only its boundary medians, its detection targets run here and the
// medians in an ignored `_boundaries` test, so that the recall and precision of that
// class stay guarded.
class_tests! {
    class_baseline => Baseline, All;
    class_small_movements => SmallMovements, Detection;
    #[ignore = "issue 7 open: median onset / offset error 45 / 51 ms > 30 ms over 40 sessions; \
                the noise hides where a small DOC optimum starts (boundary.rs: \
                small_doc_movements_are_not_told_from_longer_minimum_jerk_ones_at_0_3_deg)"]
    class_small_movements_boundaries => SmallMovements, Boundaries;
    class_large_movements => LargeMovements, All;
    class_slow_movements => SlowMovements, Detection;
    #[ignore = "issue 7 open: median offset error 41 ms > 30 ms over 40 sessions"]
    class_slow_movements_boundaries => SlowMovements, Boundaries;
    class_fast_movements => FastMovements, All;
    class_starts_near_the_bar => StartsNearTheBar, Detection;
    #[ignore = "issue 7 open: median onset / offset error 58 / 59 ms > 30 ms over 40 sessions; \
                the noise hides where a small DOC optimum starts (boundary.rs: \
                small_doc_movements_are_not_told_from_longer_minimum_jerk_ones_at_0_3_deg)"]
    class_starts_near_the_bar_boundaries => StartsNearTheBar, Boundaries;
    #[ignore = "issue 7 open: 2 of 210 pointing movements missed, 2 false acceptances, median onset / \
                offset error 65 / 58 ms > 30 ms over 40 sessions (the small DOC optima of \
                class_small_movements)"]
    class_returns_near_the_bar => ReturnsNearTheBar, All;
    class_short_pauses => ShortPauses, All;
    class_low_rate => LowRate, All;
    class_high_rate => HighRate, All;
    class_velocities => Velocities, All;
    class_drift_and_long_rests => DriftAndLongRests, All;
    class_other_arm => OtherArm, All;
    class_minimum_jerk => MinimumJerk, All;
    class_joint_order => JointOrder, All;
    class_other_movements => OtherMovements, All;
}

/// With `boundary_shape: doc` the small DOC movements meet every target, boundaries
/// included (median onset / offset 18 / 19 ms against 45 / 51 ms with the default
/// minimum-jerk preference): the noise cannot tell their shape, and the prior decides.
#[test]
fn small_doc_movements_meet_every_target_with_the_doc_boundary_shape() {
    let seg = SegmenterSettings {
        boundary_shape: BoundaryShape::Doc,
        ..SegmenterSettings::default()
    };
    regression_of(
        &seg,
        "SmallMovements, doc boundary shape",
        &ScenarioSettings::class(ScenarioClass::SmallMovements),
        CLASS_SESSIONS,
        Targets::All,
    );
}

/// The movements of the small-movement and starts-near-the-bar classes, made as joint-space
/// minimum-jerk profiles instead of DOC optima, meet every target, boundaries included
/// (medians 15 / 19 and 16 / 18 ms): what those two classes miss is the boundaries of DOC
/// optima, whose start and end the noise hides
/// (`small_doc_movements_are_not_told_from_longer_minimum_jerk_ones_at_0_3_deg` in
/// `src/segment/boundary.rs`).
#[test]
fn small_and_near_minimum_jerk_movements_meet_every_target() {
    for class in [
        ScenarioClass::SmallMovements,
        ScenarioClass::StartsNearTheBar,
    ] {
        let settings = ScenarioSettings {
            source_shares: [0.0, 0.0, 1.0],
            ..ScenarioSettings::class(class)
        };
        regression_of(
            &SegmenterSettings::default(),
            &format!("{class:?}, minimum jerk"),
            &settings,
            CLASS_SESSIONS,
            Targets::All,
        );
    }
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
        config: Some(common::repo_path("config/arm.yaml")),
        sessions: 4,
        seed: 2,
        class: ScenarioClass::Mixed,
        rest_hours: 0.05,
        segmenter_params: Some(common::repo_path("config/node.yaml")),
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

/// A continued movement's segment names the one it continues (`continues`, the
/// `continues_previous` of its `CostWeights`): the segment emitted just before it,
/// rejected, from the same onset; no other segment names one.
#[test]
fn a_continued_movement_names_the_segment_it_continues() {
    let settings = ScenarioSettings::class(ScenarioClass::SlowMovements);
    let mut named = 0;
    for s in sessions(&settings, 1..25) {
        let (out, _) =
            segment::segments(&SegmenterSettings::default(), target(), &s).expect("segmenter");
        for k in 1..out.len() {
            let (before, this) = (&out[k - 1], &out[k]);
            let again = this.start == before.start && before.verdict != Verdict::Pointing;
            assert_eq!(
                this.continues,
                again.then_some(before.id),
                "seed {}: segment {} [{}, {}] after {} [{}, {}]",
                s.seed,
                this.id,
                this.start,
                this.end,
                before.id,
                before.start,
                before.end
            );
            named += usize::from(again);
        }
        assert_eq!(out.first().and_then(|g| g.continues), None);
    }
    assert!(
        named >= 3,
        "only {named} continued movements in 24 sessions"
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

/// No return ending 1.5 cm or more from the bar is accepted, on three sessions of `rioc
/// bench segment` that accepted one before (at 1 deg noise): 1000062 and 3000140, a slow
/// return closed on its way whose final rest is 1-3 samples: 4 sigma_x was beyond the cap,
/// and the cap alone let it pass; 2000161 and 12000131 (50 Hz), a return and the next
/// pointing movement with a 176 / 192 ms pause the noise hides from the speed, detected as
/// one movement from the bar to the bar: it is split where the arm was still off the bar
/// (5.4 / 11.8 cm; in 12000131 the pointing movement first swings farther out, fast).
#[test]
fn a_return_ending_off_the_bar_is_not_accepted_at_high_noise() {
    let runs = bench_sessions(&[1_000_062, 2_000_161, 3_000_140, 12_000_131]);
    let returns = no_return_accepted(&runs, 0.015);
    assert!(returns >= 16, "only {returns} returns in the 4 sessions");
}

/// Asserts that no scored return of `runs` ending at least `from_bar` (m) from the bar is
/// accepted; the number of such returns.
fn no_return_accepted(runs: &[(Session, Vec<Detection>, SessionScore)], from_bar: f64) -> usize {
    let mut returns = 0;
    for (s, _, score) in runs {
        for (l, outcome) in scored(s, score, LabelKind::Return) {
            if l.end_offset_m.abs() < from_bar {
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
    returns
}

/// A slow movement that nearly stops on its way and was closed there with a final rest of
/// its offset sample alone (it never came to rest) is continued by the rest of it when that
/// starts within 0.4 s, even if the gap is too short to measure a drift: the bench sessions
/// 3000197 (500 Hz, 0.1 deg, 110 ms gap) and 3000205 (30 Hz, 0.3 deg, 167 ms gap), where
/// the pointing movement was missed and its second part accepted on its own before.
#[test]
fn a_slow_movement_closed_without_a_rest_is_continued() {
    nothing_else_accepted(&every_pointing_movement_found(&[3_000_197, 3_000_205], 8));
}

/// A slow movement whose slow end the still test took for rest is continued by the rest of
/// it when the posture moved in the gap (the drift test) and that starts within 0.5 s: the
/// bench sessions 7000162 (100 Hz, 0.3 deg, a DOC movement creeping to the bar at
/// 0.05-0.07 rad/s, 0.42 s gap) and 10000226 (50 Hz, 0.3 deg, 0.44 s gap), where the
/// pointing movement was rejected in two parts before (the gap was over 0.4 s).
#[test]
fn a_slow_movement_that_crept_across_a_long_gap_is_continued() {
    nothing_else_accepted(&every_pointing_movement_found(&[7_000_162, 10_000_226], 10));
}

/// Early in the still run of a movement fast for the noise, samples whose slopes are within
/// 1.5 x `still_sigmas` stay in the run: the bench sessions 5000124 (100 Hz, 0.1 deg),
/// 28000239 (500 Hz, 0.05 deg), 30000252 (250 Hz, 0.1 deg) and 30000263 (30 Hz, 0.05 deg),
/// where the 0.16-0.27 s pause after a fast movement broke into still runs too short to
/// close, and the movements on both sides were one detection: a pointing movement missed
/// (merged with the "other" movement before it, or with two returns), and in 30000263 a
/// return accepted.
#[test]
fn a_pause_after_a_fast_movement_outlasts_a_few_noisy_samples() {
    let runs = every_pointing_movement_found(&[5_000_124, 28_000_239, 30_000_252, 30_000_263], 24);
    nothing_else_accepted(&runs);
    no_return_accepted(&runs, 0.0);
}

/// Asserts that no detection of `runs` is accepted that matches no pointing movement.
fn nothing_else_accepted(runs: &[(Session, Vec<Detection>, SessionScore)]) {
    for (s, d, score) in runs {
        if let Some(&i) = score.unmatched.iter().find(|&&i| d[i].pointing) {
            panic!(
                "seed {}: detection {:.3}-{:.3} accepted, and it is no pointing movement",
                s.seed, d[i].start, d[i].end
            );
        }
    }
}

/// A slow movement that comes to rest short of the bar on its way there (the slow DOC
/// fingertip slides along the vertical bar, 0.3-1.5 cm short of it, at 0.01-0.02 rad/s)
/// is not closed at that stop: the motion after it is the same movement. Bench sessions
/// 7000054 (50 Hz, 0.2 deg), 10000046 (50 Hz, 0.2 deg), 11000066 (30 Hz, 0.3 deg) and
/// 12000190 (30 Hz, 0.1 deg), where the pointing movement was cut at the stop and rejected
/// before (its rest detected alone, or not at all).
#[test]
fn a_slow_movement_stopping_short_of_the_bar_is_one_movement() {
    let runs = every_pointing_movement_found(&[7_000_054, 10_000_046, 11_000_066, 12_000_190], 20);
    nothing_else_accepted(&runs);
}

/// A slow movement that crosses the bar, overshoots by a few mm and comes back is one
/// movement: its slow passage through the bar is no pause there. Bench sessions 11000190
/// (50 Hz, 0.2 deg: through the bar at 0.1 rad/s, 5.9 mm beyond, back at under 0.04 rad/s),
/// 13000100 (100 Hz, 0.3 deg) and 21000242 (50 Hz, 0.3 deg), where the pointing movement was
/// closed at its overshoot and rejected before (the way back detected alone, or not at all).
/// A pointing movement that rests on the bar before a return ending beyond it, which the
/// speed does not separate, is still split from it there (2000056, 30 Hz, 0.05 deg).
#[test]
fn a_slow_movement_overshooting_the_bar_is_one_movement() {
    let seeds = [11_000_190, 13_000_100, 21_000_242, 2_000_056];
    let runs = every_pointing_movement_found(&seeds, 21);
    nothing_else_accepted(&runs);
}

/// A movement that was fast for the noise (peak speed more than `STOP_RESOLUTION` times the
/// speed the still test resolves) and was seen still has stopped: the next movement does
/// not continue it, even when its refined onset lands in the pause. Bench sessions 12000184
/// (30 Hz, 0.05 deg), 13000198 (30 Hz, 0.3 deg), 17000197 (100 Hz, 0.05 deg) and 24000179
/// (500 Hz, 0.05 deg): an "other" movement and the pointing movement 0.14-0.41 s after it
/// were emitted as one before, and the pointing movement was missed.
#[test]
fn a_movement_fast_for_the_noise_that_stopped_is_not_continued() {
    let seeds = [12_000_184, 13_000_198, 17_000_197, 24_000_179];
    nothing_else_accepted(&every_pointing_movement_found(&seeds, 21));
}

/// The still run of a movement fast for the noise holds one sampling interval longer than
/// its samples' span (the time they stand for), so that at 30 Hz three still samples close
/// it: a 150-200 ms pause shows no more. Bench sessions 10000194, 11000093 and 20000070
/// (30 Hz, 0.05 deg) and 7000059 (200 Hz, 0.1 deg): an "other" movement (or a return) and
/// the pointing movement 0.16-0.28 s after it were one detection before, and the pointing
/// movement was missed.
#[test]
fn a_fast_movement_closes_at_a_pause_of_three_samples() {
    let seeds = [10_000_194, 11_000_093, 20_000_070, 7_000_059];
    nothing_else_accepted(&every_pointing_movement_found(&seeds, 21));
}

/// A return that ends 1.3-1.4 cm from the bar (ambiguous, within `bar_tolerance`) and the
/// pointing movement 165-180 ms after it, detected as one movement from the bar to the bar,
/// are split at the pause the speed resolves: it fails the pointing test, so it is off the
/// bar. Bench sessions 12000178 (200 Hz, 0.05 deg) and 19000254 (30 Hz, 0.1 deg), where
/// the two were one detection, rejected by the start test, and the pointing movement was
/// missed.
#[test]
fn a_return_ending_near_the_bar_is_split_from_the_next_pointing_movement() {
    let runs = every_pointing_movement_found(&[12_000_178, 19_000_254], 12);
    nothing_else_accepted(&runs);
}

/// A movement that starts with the fingertip already on the bar and ends on it is an
/// adjustment on the bar (or the slow end of a pointing movement detected on its own), not
/// a pointing movement. Bench sessions 7000072 (200 Hz, 0.1 deg), 10000197 (200 Hz,
/// 0.2 deg) and 12000080 (50 Hz, 0.1 deg), where such a piece was accepted before.
#[test]
fn a_movement_starting_on_the_bar_is_not_accepted() {
    let runs = every_pointing_movement_found(&[7_000_072, 10_000_197, 12_000_080], 15);
    nothing_else_accepted(&runs);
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

/// The split of a movement from the bar to the bar where it was off the bar needs the arm
/// to be still there: a single movement from the bar whose fingertip bulges away from it on
/// its way is not cut at the bulge. Bench session 6000132 (250 Hz, 0.1 deg): a joint-space
/// return from the bar to 1.2 cm from it passes 4.9 cm from the bar at full speed; no
/// detection may end inside the middle half of any of its movements.
#[test]
fn a_movement_bulging_off_the_bar_is_not_split_at_the_bulge() {
    let runs = bench_sessions(&[6_000_132]);
    let (s, d, _) = &runs[0];
    let bulging = s
        .labels
        .iter()
        .filter(|l| l.kind == LabelKind::Return && (l.start - 50.946).abs() < 0.01)
        .count();
    assert_eq!(bulging, 1, "the bulging return of session 6000132 changed");
    for l in &s.labels {
        let quarter = (l.end - l.start) / 4.0;
        for x in d {
            assert!(
                x.end <= l.start + quarter || x.end >= l.end - quarter,
                "detection {:.3}-{:.3} ends inside {:?} {:.3}-{:.3}",
                x.start,
                x.end,
                l.kind,
                l.start,
                l.end
            );
        }
    }
}

/// A pointing movement and its return detected as one, whose onset refined over both skips
/// the small first movement and lands after the pause, are still split at the pause: the
/// pause is searched from the detection, not from the refined onset. Bench sessions 8000035
/// (30 Hz, 0.3 deg, 2.8 deg), 8000095 (30 Hz, 0.1 deg, 4.6 deg) and 9000079 (200 Hz,
/// 0.05 deg, 9.2 deg), where the pointing movement was not detected at all before.
#[test]
fn a_small_pointing_movement_skipped_by_the_onset_is_split_from_its_return() {
    every_pointing_movement_found(&[8_000_035, 8_000_095, 9_000_079], 12);
}

/// One non-still sample in the still run of a movement fast for the noise (the still test
/// is a 3-sigma test on every sample, so a pause lets some through) does not end the run
/// before it has held `offset_hold`. Bench sessions 7000098 (30 Hz, 0.05 deg), 12000128
/// (50 Hz, 0.2 deg) and 22000148 (200 Hz, 0.05 deg): an "other" movement (or a return) and
/// the pointing movement 0.16-0.19 s after it were one detection before, and the pointing
/// movement was missed.
#[test]
fn a_fast_movement_s_still_run_outlasts_one_non_still_sample() {
    let seeds = [7_000_098, 12_000_128, 22_000_148];
    nothing_else_accepted(&every_pointing_movement_found(&seeds, 17));
}

/// A movement slow for the noise came to a stop when the rest before the next one (the gap
/// to that one's refined onset, or how long it was seen still, if longer) is long for how
/// slow it was: that rest times its peak-to-resolution ratio is at least 1.22 s. It is not
/// continued by the next one. Bench sessions 15000078 (30 Hz, 0.2 deg) and 20000121 (30 Hz,
/// 0.3 deg): an "other" movement seen still 0.4-0.5 s, then a pointing movement whose
/// refined onset landed at (or 66 ms after) its offset; 22000258 (100 Hz, 0.3 deg),
/// 23000161 (500 Hz, 0.1 deg) and 23000241 (200 Hz, 0.3 deg): an "other" movement, then a
/// pointing movement 0.37-0.38 s after its offset. The two were continued as one, and the
/// pointing movement was missed.
#[test]
fn a_movement_that_rested_long_for_its_speed_is_not_continued() {
    let seeds = [15_000_078, 20_000_121, 22_000_258, 23_000_161, 23_000_241];
    nothing_else_accepted(&every_pointing_movement_found(&seeds, 25));
}

/// A pointing movement whose path first swings the other way (a DOC optimum that draws back
/// before reaching out) starts where that first swing leaves rest, not where the path
/// crosses back through the rest posture: bench sessions 10000069 (200 Hz, 0.1 deg),
/// 12000079 (100 Hz, 0.1 deg) and 18000250 (500 Hz, 0.05 deg), whose onsets came out
/// 0.65-1.08 s late before, and the pointing movement was missed.
#[test]
fn a_movement_that_first_swings_back_starts_with_its_swing() {
    let runs = every_pointing_movement_found(&[10_000_069, 12_000_079, 18_000_250], 13);
    nothing_else_accepted(&runs);
    for (s, d, score) in &runs {
        for (l, (_, j)) in s.labels.iter().zip(&score.outcomes) {
            if let (LabelKind::Pointing, Some(j)) = (l.kind, j) {
                let error = (d[*j].start - l.start).abs();
                assert!(error < 0.1, "seed {}: onset off by {error:.3} s", s.seed);
            }
        }
    }
}

/// A return and the pointing movement after it, detected as one and split at the pause,
/// end where the pointing movement reaches its rest: seen back from the final rest, the
/// posture turns back at the pause (the return's start on the bar is farther in joint
/// space), and the fit runs to that turn. Bench session 16000170 (30 Hz, 0.3 deg), whose
/// offset fell to the slowest sample of the final rest, 0.65 s late, before, and the
/// pointing movement was missed.
#[test]
fn a_pointing_movement_split_from_the_return_before_it_ends_at_its_rest() {
    nothing_else_accepted(&every_pointing_movement_found(&[16_000_170], 4));
}

/// A slow pointing movement and the movement after a pause the still test does not resolve
/// are not given up at `max_duration` while still open: they close as one and are split at
/// the pause (16000206, 250 Hz, 0.2 deg: a 2.5 s pointing movement and its return after
/// 0.16 s). A movement continued from the one before is never longer than `max_duration`
/// together with it (22000166, 30 Hz, 0.3 deg, and 27000206, 100 Hz, 0.2 deg: a slow
/// movement between two postures off the bar, then a slow pointing movement 0.2 s later,
/// were continued as one of 4.3-4.4 s). The pointing movement was rejected by the duration
/// test before, in each.
#[test]
fn slow_movements_in_a_row_are_not_lost_to_the_duration_cap() {
    let runs = every_pointing_movement_found(&[16_000_206, 22_000_166, 27_000_206], 18);
    nothing_else_accepted(&runs);
}
