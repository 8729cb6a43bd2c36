//! Noise-relative segmentation over many seeded synthetic sessions: minimum-jerk pointing
//! movements of 2-30 deg joint travel, 0.3-3 s, peak speeds >= 0.1 rad/s, returns to the
//! start posture, pauses down to 150 ms, timestamp jitter and 3 % dropped samples.

mod segment_support;

use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rand_distr::Normal;
use rioc::segment::{JointInput, PointingTarget, Segment, Segmenter, SegmenterSettings, Verdict};
use segment_support::{feed, fingertip_x, on_bar, BAR_X, L1, L2};

/// One movement of a session: times (s), postures, whether it ends on the bar.
#[derive(Debug, Clone, Copy)]
struct Move {
    start: f64,
    end: f64,
    from: [f64; 2],
    to: [f64; 2],
}

struct Session {
    moves: Vec<Move>,
    t: Vec<f64>,
    q: Vec<[f64; 2]>,
}

fn min_jerk(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * x * (10.0 + x * (6.0 * x - 15.0))
}

fn posture(moves: &[Move], q0: [f64; 2], t: f64) -> [f64; 2] {
    let mut q = q0;
    for m in moves {
        if t < m.start {
            return q;
        }
        let s = min_jerk((t - m.start) / (m.end - m.start));
        q = [
            m.from[0] + s * (m.to[0] - m.from[0]),
            m.from[1] + s * (m.to[1] - m.from[1]),
        ];
    }
    q
}

/// A seeded session of `n` pointing movements and their returns at `rate` Hz with
/// `noise_deg` noise, jitter of +-20 % of a sample period and 3 % dropped samples.
fn session(seed: u64, n: usize, rate: f64, noise_deg: f64) -> Session {
    let mut rng = StdRng::seed_from_u64(seed);
    let mut moves = Vec::new();
    let mut t = 1.0;
    let mut q0 = None;
    for _ in 0..n {
        let bar = on_bar(rng.random_range(-0.8..0.1), BAR_X);
        // Travel of the largest joint 2-30 deg, the other a random fraction of it, either
        // sign (so some movements start with the fingertip beyond the bar).
        let travel = rng.random_range(2.0f64..30.0).to_radians();
        let other = travel * rng.random_range(-1.0..1.0);
        let sign = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
        let delta = if rng.random_bool(0.5) {
            [sign * travel, other]
        } else {
            [other, sign * travel]
        };
        let start = [bar[0] - delta[0], bar[1] - delta[1]];
        // Duration 0.3-3 s with a peak speed of the largest joint >= 0.1 rad/s.
        let longest = (1.875 * travel / 0.1).min(3.0);
        let duration = rng.random_range(0.3..longest.max(0.31));
        let from = *q0.get_or_insert(start);
        if from != start {
            // Move to this start first (not scored).
            let d = rng.random_range(0.5..1.0);
            moves.push(Move {
                start: t,
                end: t + d,
                from,
                to: start,
            });
            t += d + rng.random_range(0.15..0.8);
        }
        moves.push(Move {
            start: t,
            end: t + duration,
            from: start,
            to: bar,
        });
        t += duration + rng.random_range(0.15..1.0);
        let back = rng.random_range(0.4..1.2);
        moves.push(Move {
            start: t,
            end: t + back,
            from: bar,
            to: start,
        });
        t += back + rng.random_range(0.15..1.0);
        q0 = Some(start);
    }
    let total = t + 1.0;
    let q_first = moves[0].from;
    let unit = Normal::new(0.0, 1.0).expect("valid");
    let sigma = noise_deg.to_radians();
    let (mut ts, mut qs) = (Vec::new(), Vec::new());
    let count = (total * rate) as usize;
    for i in 0..count {
        if rng.random_bool(0.03) {
            continue;
        }
        let ti = (i as f64 + rng.random_range(-0.2..0.2)) / rate;
        let q = posture(&moves, q_first, ti);
        ts.push(ti);
        qs.push([
            q[0] + sigma * rng.sample(unit),
            q[1] + sigma * rng.sample(unit),
        ]);
    }
    Session {
        moves,
        t: ts,
        q: qs,
    }
}

fn run(s: &Session, settings: &SegmenterSettings) -> Vec<Segment> {
    let target = PointingTarget {
        l1: L1,
        l2: L2,
        bar_x: BAR_X,
    };
    let mut seg = Segmenter::new(settings.clone(), target).expect("valid settings");
    feed(&mut seg, &s.t, &s.q)
}

#[derive(Debug, Default)]
struct Score {
    pointing: usize,
    found: usize,
    false_pointing: usize,
    far_returns: usize,
    far_returns_accepted: usize,
    onset_err: Vec<f64>,
    offset_err: Vec<f64>,
}

/// A movement to the bar whose fingertip starts nearer the bar than this (m) is not scored:
/// the random joint-space starts put a few within millimetres of it (a movement along the
/// bar). The corpus of `rioc bench segment` starts pointing movements at least 1 cm away.
const START_OFF_BAR: f64 = 0.01;

fn score(s: &Session, segs: &[Segment], sc: &mut Score) {
    let overlap = |m: &Move, g: &Segment| g.start < m.end && g.end > m.start;
    for m in &s.moves {
        let to_bar = (fingertip_x(m.to) - BAR_X).abs() < 1e-9;
        let hits: Vec<&Segment> = segs.iter().filter(|g| overlap(m, g)).collect();
        if to_bar && (fingertip_x(m.from) - BAR_X).abs() < START_OFF_BAR {
            // Starts (nearly) on the bar: a movement along it, not scored (the segmenter's
            // start test rejects one starting within the tolerance of the bar).
            continue;
        }
        if to_bar {
            sc.pointing += 1;
            if let [g] = hits[..] {
                if g.verdict == Verdict::Pointing {
                    sc.found += 1;
                    sc.onset_err.push((g.start - m.start).abs());
                    sc.offset_err.push((g.end - m.end).abs());
                } else {
                    eprintln!("missed {m:?}: {:?}", g.verdict);
                }
            } else {
                eprintln!("missed {m:?}: {} overlapping segments", hits.len());
            }
        } else if (fingertip_x(m.to) - BAR_X).abs() >= 0.015 {
            sc.far_returns += 1;
            if hits.iter().any(|g| g.verdict == Verdict::Pointing) {
                sc.far_returns_accepted += 1;
            }
        }
    }
    for g in segs.iter().filter(|g| g.verdict == Verdict::Pointing) {
        // Movements ending within 1.5 cm of the bar (small returns) are ambiguous.
        // So are movements along the bar.
        let real = s.moves.iter().any(|m| {
            overlap(m, g)
                && ((fingertip_x(m.to) - BAR_X).abs() < 0.015
                    || (fingertip_x(m.from) - BAR_X).abs() < START_OFF_BAR)
        });
        if !real {
            sc.false_pointing += 1;
        }
    }
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

#[test]
fn required_ranges_at_100_hz_and_0_3_deg() {
    let settings = SegmenterSettings::default();
    let mut sc = Score::default();
    for seed in 0..40 {
        let s = session(seed, 5, 100.0, 0.3);
        let segs = run(&s, &settings);
        score(&s, &segs, &mut sc);
        for g in &segs {
            let n = g.noise_deg;
            if !((0.25..0.35).contains(&n[0]) && (0.25..0.35).contains(&n[1])) {
                eprintln!("seed {seed} segment {} noise {n:?}", g.id);
            }
        }
    }
    let (on, off) = (median(&mut sc.onset_err), median(&mut sc.offset_err));
    eprintln!(
        "pointing {} found {} false {} far returns {} accepted {} median onset {on:.4} s offset {off:.4} s",
        sc.pointing, sc.found, sc.false_pointing, sc.far_returns, sc.far_returns_accepted
    );
    assert!(sc.found as f64 >= 0.99 * sc.pointing as f64, "{sc:?}");
    assert_eq!(sc.false_pointing, 0);
    assert_eq!(sc.far_returns_accepted, 0);
    assert!(on <= 0.03 && off <= 0.03, "onset {on} offset {off}");
}

#[test]
fn other_rates_with_jitter_and_drops() {
    let settings = SegmenterSettings::default();
    let mut failures = Vec::new();
    for rate in [30.0, 50.0, 250.0, 500.0] {
        let mut sc = Score::default();
        for seed in 100..112 {
            let s = session(seed, 4, rate, 0.3);
            score(&s, &run(&s, &settings), &mut sc);
        }
        let (on, off) = (median(&mut sc.onset_err), median(&mut sc.offset_err));
        eprintln!(
            "{rate} Hz: pointing {} found {} false {} far returns {} accepted {} median onset \
             {on:.4} s offset {off:.4} s",
            sc.pointing, sc.found, sc.false_pointing, sc.far_returns, sc.far_returns_accepted
        );
        // 30 Hz: the smoothing window (7 samples, 0.2 s) is longer than the shortest
        // pauses, so a return and the next movement may merge; only recall is held there.
        let recall = if rate < 40.0 { 0.9 } else { 0.95 };
        if (sc.found as f64) < recall * sc.pointing as f64
            || (rate >= 40.0 && (sc.far_returns_accepted > 0 || sc.false_pointing > 0))
            || on > 0.05
            || off > 0.05
        {
            failures.push(rate);
        }
    }
    assert!(failures.is_empty(), "rates {failures:?}");
}

#[test]
fn boundaries_fall_between_samples_at_30_hz() {
    // At 30 Hz a sample is 33 ms: the published onset and offset are the boundary fits'
    // times, within half a sampling interval of the first and last samples, and closer to
    // the true boundaries than those samples' times.
    let settings = SegmenterSettings::default();
    let (mut fitted, mut snapped) = (Vec::new(), Vec::new());
    let mut between = 0;
    for seed in 200..230 {
        let s = session(seed, 4, 30.0, 0.3);
        for g in run(&s, &settings) {
            let (first, last) = (g.t[0], g.t[g.t.len() - 1]);
            // Within half the interval to the stream's sample on that side.
            let i = s.t.partition_point(|&x| x < first);
            let k = s.t.partition_point(|&x| x < last);
            let within = |x: f64, at: usize| {
                let side = if x < s.t[at] {
                    at.checked_sub(1)
                } else {
                    Some(at + 1)
                };
                let half = side
                    .and_then(|j| s.t.get(j))
                    .map_or(0.0, |&n| 0.5 * (n - s.t[at]).abs());
                (x - s.t[at]).abs() <= half + 1e-12
            };
            assert!(
                within(g.start, i) && within(g.end, k),
                "seed {seed} segment {}: [{}, {}] against samples [{first}, {last}]",
                g.id,
                g.start,
                g.end
            );
            between += usize::from(g.start != first) + usize::from(g.end != last);
            if g.verdict != Verdict::Pointing {
                continue;
            }
            let Some(m) = s.moves.iter().find(|m| g.start < m.end && g.end > m.start) else {
                continue;
            };
            fitted.extend([(g.start - m.start).abs(), (g.end - m.end).abs()]);
            snapped.extend([(first - m.start).abs(), (last - m.end).abs()]);
        }
    }
    assert!(fitted.len() >= 100, "{} boundaries", fitted.len());
    assert!(
        between * 2 >= fitted.len(),
        "{between} of {} between samples",
        fitted.len()
    );
    let (f, n) = (median(&mut fitted), median(&mut snapped));
    eprintln!("median boundary error: fitted {f:.4} s, on the samples {n:.4} s");
    assert!(f < n, "fitted {f} s, on the samples {n} s");
}

#[test]
fn ten_minutes_of_drifting_rest_give_no_detection() {
    let settings = SegmenterSettings::default();
    let target = PointingTarget {
        l1: L1,
        l2: L2,
        bar_x: BAR_X,
    };
    let names = ["shoulder", "elbow"];
    let drift = (2.0f64 / 60.0).to_radians();
    let sigma = 1.0f64.to_radians();
    for seed in 0..3u64 {
        let mut rng = StdRng::seed_from_u64(seed);
        let unit = Normal::new(0.0, 1.0).expect("valid");
        let mut seg = Segmenter::new(settings.clone(), target).expect("valid");
        let mut segs = Vec::new();
        for i in 0..60_000 {
            let t = i as f64 * 0.01;
            let q = [
                -1.2 + drift * t + sigma * rng.sample(unit),
                0.5 - 0.5 * drift * t + sigma * rng.sample(unit),
            ];
            let input = JointInput {
                t,
                names: &names,
                position: &q,
                velocity: &[],
            };
            segs.extend(seg.push(&input).expect("valid"));
        }
        segs.extend(seg.finish());
        assert!(
            segs.is_empty(),
            "seed {seed}: {:?}",
            segs.iter().map(|g| (g.start, g.end)).collect::<Vec<_>>()
        );
        let n = seg.noise_deg().expect("measured");
        assert!(
            (n[0] - 1.0).abs() < 0.15 && (n[1] - 1.0).abs() < 0.15,
            "{n:?}"
        );
    }
}
