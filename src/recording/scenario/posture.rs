//! Postures of a session: on the bar, and start postures at a chosen joint travel from one,
//! with the fingertip before or beyond the bar, near it or far from it.

use crate::arm::{ArmConfig, ArmModel};
use rand::rngs::StdRng;
use rand::RngExt;

/// Where a start posture's fingertip lies, relative to the bar.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StartWant {
    /// Exactly `distance` m from the bar, on the side `beyond` (x > bar) or before it.
    Near { distance: f64, beyond: bool },
    /// At least `distance` m from the bar, on the given side.
    Far { distance: f64, beyond: bool },
}

/// The reachable postures: the arm's kinematics and joint limits, with a margin.
#[derive(Debug, Clone)]
pub struct Reach {
    model: ArmModel,
    q_min: [f64; 2],
    q_max: [f64; 2],
    pub bar_x: f64,
}

/// Distance kept from the joint limits (rad): the DOC wants start postures strictly inside.
const LIMIT_MARGIN: f64 = 0.1;

impl Reach {
    pub fn new(cfg: &ArmConfig, bar_x: f64) -> Self {
        Self {
            model: ArmModel::new(&cfg.arm),
            q_min: cfg.limits.q_min,
            q_max: cfg.limits.q_max,
            bar_x,
        }
    }

    /// Fingertip x (m).
    pub fn tip_x(&self, q: [f64; 2]) -> f64 {
        self.model.fingertip(q)[0]
    }

    /// Signed fingertip distance from the bar (m), > 0 beyond it.
    pub fn offset(&self, q: [f64; 2]) -> f64 {
        self.tip_x(q) - self.bar_x
    }

    /// Inside the joint limits by the margin.
    pub fn inside(&self, q: [f64; 2]) -> bool {
        (0..2).all(|j| q[j] > self.q_min[j] + LIMIT_MARGIN && q[j] < self.q_max[j] - LIMIT_MARGIN)
    }

    /// A posture with the fingertip on the bar at a random height, elbow flexed (the
    /// `q2 > 0` branch of the inverse kinematics), or `None` when the drawn height is not
    /// reachable inside the limits.
    pub fn on_bar(&self, rng: &mut StdRng) -> Option<[f64; 2]> {
        let p = self.model.params();
        let (l1, l2) = (p.l1, p.l2);
        let x = self.bar_x;
        let reach = l1 + l2;
        if x >= 0.97 * reach {
            return None;
        }
        let y_max = ((0.97 * reach).powi(2) - x * x).sqrt();
        let y = rng.random_range(-y_max..y_max);
        let r2 = x * x + y * y;
        let c2 = (r2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2);
        if !(-1.0..=1.0).contains(&c2) {
            return None;
        }
        let q2 = c2.acos();
        let q1 = y.atan2(x) - (l2 * q2.sin()).atan2(l1 + l2 * q2.cos());
        let q = [q1, q2];
        self.inside(q).then_some(q)
    }

    /// A start posture whose largest joint differs from `q_bar` by exactly `travel` rad,
    /// placed as `want` says, or `None` when no direction gives it. Directions are drawn at
    /// random (far) or found by bisection on the direction angle (near).
    pub fn start(
        &self,
        q_bar: [f64; 2],
        travel: f64,
        want: StartWant,
        rng: &mut StdRng,
    ) -> Option<[f64; 2]> {
        // Points of the square of half-side `travel` around q_bar (max-norm sphere).
        let at = |phi: f64| {
            let (s, c) = phi.sin_cos();
            let k = travel / c.abs().max(s.abs());
            [q_bar[0] + k * c, q_bar[1] + k * s]
        };
        match want {
            StartWant::Far { distance, beyond } => {
                for _ in 0..64 {
                    let q = at(rng.random_range(0.0..std::f64::consts::TAU));
                    let d = self.offset(q);
                    if self.inside(q) && d.abs() >= distance && (d > 0.0) == beyond {
                        return Some(q);
                    }
                }
                None
            }
            StartWant::Near { distance, beyond } => {
                let goal = if beyond { distance } else { -distance };
                let g = |phi: f64| self.offset(at(phi)) - goal;
                const STEPS: usize = 720;
                let step = std::f64::consts::TAU / STEPS as f64;
                let mut roots = Vec::new();
                for k in 0..STEPS {
                    let (mut a, mut b) = (k as f64 * step, (k + 1) as f64 * step);
                    let (mut ga, gb) = (g(a), g(b));
                    if ga == 0.0 || ga.signum() == gb.signum() {
                        continue;
                    }
                    for _ in 0..60 {
                        let m = 0.5 * (a + b);
                        let gm = g(m);
                        if gm.signum() == ga.signum() {
                            a = m;
                            ga = gm;
                        } else {
                            b = m;
                        }
                    }
                    let q = at(0.5 * (a + b));
                    if self.inside(q) {
                        roots.push(q);
                    }
                }
                if roots.is_empty() {
                    None
                } else {
                    Some(roots[rng.random_range(0..roots.len())])
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn postures_are_where_they_are_asked_to_be() {
        let cfg = ArmConfig::default();
        let reach = Reach::new(&cfg, 0.55);
        let mut rng = StdRng::seed_from_u64(3);
        let mut found = 0;
        for _ in 0..200 {
            let Some(q_bar) = reach.on_bar(&mut rng) else {
                continue;
            };
            assert!(reach.offset(q_bar).abs() < 1e-12, "{q_bar:?}");
            let travel = 5f64.to_radians();
            for want in [
                StartWant::Near {
                    distance: 0.015,
                    beyond: true,
                },
                StartWant::Far {
                    distance: 0.05,
                    beyond: false,
                },
            ] {
                if let Some(q) = reach.start(q_bar, travel, want, &mut rng) {
                    found += 1;
                    let dq = (q[0] - q_bar[0]).abs().max((q[1] - q_bar[1]).abs());
                    assert!((dq - travel).abs() < 1e-12, "{dq}");
                    let d = reach.offset(q);
                    match want {
                        StartWant::Near { .. } => assert!((d - 0.015).abs() < 1e-9, "{d}"),
                        StartWant::Far { .. } => assert!(d <= -0.05, "{d}"),
                    }
                    assert!(reach.inside(q));
                }
            }
        }
        assert!(found > 100, "{found}");
    }
}
