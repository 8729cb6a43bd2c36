//! Synthetic joint streams for the segmenter tests: minimum-jerk joint movements between
//! rests, sampled at a fixed rate, with ground-truth onset and offset times.
#![allow(dead_code)]

use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rand_distr::Normal;

pub const L1: f64 = 0.30;
pub const L2: f64 = 0.40;
pub const BAR_X: f64 = 0.55;

/// Elbow angle that puts the fingertip on x = `x` for shoulder angle `q1` (elbow flexed).
pub fn on_bar(q1: f64, x: f64) -> [f64; 2] {
    let c = (x - L1 * q1.cos()) / L2;
    assert!(c.abs() <= 1.0, "posture unreachable");
    [q1, c.acos() - q1]
}

pub fn fingertip_x(q: [f64; 2]) -> f64 {
    L1 * q[0].cos() + L2 * (q[0] + q[1]).cos()
}

#[derive(Debug, Clone, Copy)]
pub enum Piece {
    Rest(f64),
    Move { to: [f64; 2], duration: f64 },
}

/// A movement's true boundaries.
#[derive(Debug, Clone, Copy)]
pub struct Truth {
    pub start: f64,
    pub end: f64,
    pub to_bar: bool,
}

pub struct Stream {
    pub t: Vec<f64>,
    pub q: Vec<[f64; 2]>,
    pub dq: Vec<[f64; 2]>,
    pub truth: Vec<Truth>,
}

/// Samples `pieces` from posture `q0` at `rate` Hz starting at `t0`.
pub fn stream(q0: [f64; 2], pieces: &[Piece], rate: f64, t0: f64) -> Stream {
    let mut segs = Vec::new();
    let (mut t, mut q) = (0.0, q0);
    for p in pieces {
        match *p {
            Piece::Rest(d) => {
                segs.push((t, t + d, q, q));
                t += d;
            }
            Piece::Move { to, duration } => {
                segs.push((t, t + duration, q, to));
                t += duration;
                q = to;
            }
        }
    }
    let total = t;
    let n = (total * rate).floor() as usize;
    let mut out = Stream {
        t: Vec::new(),
        q: Vec::new(),
        dq: Vec::new(),
        truth: Vec::new(),
    };
    for &(a, b, qa, qb) in &segs {
        if qa != qb {
            out.truth.push(Truth {
                start: a + t0,
                end: b + t0,
                to_bar: (fingertip_x(qb) - BAR_X).abs() < 1e-9,
            });
        }
    }
    for i in 0..=n {
        let ti = i as f64 / rate;
        let &(a, b, qa, qb) = segs
            .iter()
            .find(|s| ti <= s.1)
            .unwrap_or(&segs[segs.len() - 1]);
        let d = b - a;
        let tau = ((ti - a) / d).clamp(0.0, 1.0);
        let s = tau.powi(3) * (10.0 - 15.0 * tau + 6.0 * tau * tau);
        let ds = 30.0 * tau * tau * (1.0 - tau) * (1.0 - tau) / d;
        out.t.push(ti + t0);
        out.q
            .push([qa[0] + s * (qb[0] - qa[0]), qa[1] + s * (qb[1] - qa[1])]);
        out.dq.push([ds * (qb[0] - qa[0]), ds * (qb[1] - qa[1])]);
    }
    out
}

/// Adds Gaussian noise of `sigma` rad to every angle, seeded.
pub fn add_noise(s: &mut Stream, sigma: f64, seed: u64) {
    let mut rng = StdRng::seed_from_u64(seed);
    let normal = Normal::new(0.0, sigma).expect("valid sigma");
    for q in &mut s.q {
        q[0] += rng.sample(normal);
        q[1] += rng.sample(normal);
    }
}

/// Three pointing movements from different start postures, each followed by a rest and the
/// return to its start; rests of 0.6-1.0 s; 1.4 s total reaching time ... at 100 Hz.
pub fn session() -> Stream {
    let starts = [[-1.4, 0.2], [-1.5, 0.6], [-1.2, 0.4]];
    let targets = [on_bar(-0.3, BAR_X), on_bar(-0.6, BAR_X), on_bar(0.1, BAR_X)];
    let mut pieces = vec![Piece::Rest(0.8)];
    for (k, (&s, &b)) in starts.iter().zip(&targets).enumerate() {
        if k > 0 {
            pieces.push(Piece::Move {
                to: s,
                duration: 0.9,
            });
            pieces.push(Piece::Rest(0.7));
        }
        pieces.push(Piece::Move {
            to: b,
            duration: 1.0 + 0.2 * k as f64,
        });
        pieces.push(Piece::Rest(0.6 + 0.2 * k as f64));
        pieces.push(Piece::Move {
            to: s,
            duration: 0.8,
        });
        pieces.push(Piece::Rest(0.7));
    }
    stream(starts[0], &pieces, 100.0, 12.5)
}

/// Feeds the samples `t`, `q` (joints "shoulder", "elbow", no velocities) to `seg`, then
/// ends the stream: every segment it emitted, in order.
pub fn feed(
    seg: &mut rioc::segment::Segmenter,
    t: &[f64],
    q: &[[f64; 2]],
) -> Vec<rioc::segment::Segment> {
    let names = ["shoulder", "elbow"];
    let mut out = Vec::new();
    for (t, q) in t.iter().zip(q) {
        let input = rioc::segment::JointInput {
            t: *t,
            names: &names,
            position: q,
            velocity: &[],
        };
        out.extend(seg.push(&input).expect("valid sample"));
    }
    out.extend(seg.finish());
    out
}
