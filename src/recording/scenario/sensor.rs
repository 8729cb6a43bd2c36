//! What the recording tool makes of the movement: sample instants at a nominal rate with
//! jitter and dropped samples, Gaussian angle noise, reported velocities or none, and the
//! joints of each message in the tool's order, extra joints included.

use super::settings::ScenarioSettings;
use super::ScenarioError;
use crate::recording::timeline::Phase;
use rand::rngs::StdRng;
use rand::RngExt;
use rand_distr::{Distribution, Normal};
use serde::Serialize;

/// Noise of reported velocities per unit of angle noise (rad/s per rad): that of a
/// derivative over 0.1 s.
pub const VELOCITY_NOISE_PER_ANGLE_NOISE: f64 = 10.0;

/// A joint besides shoulder and elbow: `base + amplitude sin(2 pi t / period)`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ExtraJoint {
    pub name: String,
    pub base: f64,
    pub amplitude: f64,
    pub period: f64,
}

/// The sensor of one session.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SensorModel {
    /// Nominal rate (Hz).
    pub rate_hz: f64,
    /// Sample `k` is taken at `(k + u_k) / rate_hz`, `u_k` uniform in `+-jitter / 2`; the
    /// stamp is that instant (so stamps are irregular, never out of order).
    pub jitter: f64,
    /// Each sample is lost with this probability.
    pub drop_fraction: f64,
    /// Standard deviation of the noise on every angle (deg).
    pub noise_deg: f64,
    /// Messages carry velocities (the noise-free ones plus noise of
    /// [`VELOCITY_NOISE_PER_ANGLE_NOISE`] times the angle noise).
    pub velocities: bool,
    /// Shoulder and elbow names.
    pub joints: [String; 2],
    pub extras: Vec<ExtraJoint>,
    /// Message order: indices into `[shoulder, elbow, extras...]`.
    pub order: Vec<usize>,
    /// Stream time of the session's time 0 (s).
    pub t0: f64,
}

/// The messages of a session: times, names (one list: every message has the same), and
/// positions / velocities flattened message by message.
#[derive(Debug, Clone, PartialEq)]
pub struct Stream {
    pub names: Vec<String>,
    pub t: Vec<f64>,
    pub position: Vec<f64>,
    /// Empty when the sensor reports no velocities.
    pub velocity: Vec<f64>,
}

impl Stream {
    pub fn len(&self) -> usize {
        self.t.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    pub fn position(&self, k: usize) -> &[f64] {
        let n = self.names.len();
        &self.position[k * n..(k + 1) * n]
    }

    pub fn velocity(&self, k: usize) -> &[f64] {
        let n = self.names.len();
        if self.velocity.is_empty() {
            &[]
        } else {
            &self.velocity[k * n..(k + 1) * n]
        }
    }
}

const EXTRA_NAMES: [&str; 6] = ["wrist", "torso", "hand", "neck", "finger", "hip"];

impl SensorModel {
    /// A sensor with the given rate, noise and velocities, the two joints only, in order.
    pub fn plain(rate_hz: f64, noise_deg: f64, velocities: bool) -> Self {
        Self {
            rate_hz,
            jitter: 0.0,
            drop_fraction: 0.0,
            noise_deg,
            velocities,
            joints: ["shoulder".into(), "elbow".into()],
            extras: Vec::new(),
            order: vec![0, 1],
            t0: 0.0,
        }
    }

    /// Draws a session's sensor from the settings.
    pub fn draw(s: &ScenarioSettings, rng: &mut StdRng) -> Self {
        let pick = |rng: &mut StdRng, v: &[f64]| v[rng.random_range(0..v.len())];
        let rate_hz = pick(rng, &s.rates_hz);
        let noise_deg = pick(rng, &s.noise_deg);
        let jitter = s.jitter * rng.random::<f64>();
        let drop_fraction = if rng.random_bool(s.drop_sessions) {
            s.drop_fraction
        } else {
            0.0
        };
        let velocities = rng.random_bool(s.velocity_sessions);
        let extra_count = rng.random_range(0..=s.max_extra_joints);
        let extras = (0..extra_count)
            .map(|k| ExtraJoint {
                name: match EXTRA_NAMES.get(k) {
                    Some(n) => n.to_string(),
                    None => format!("joint_{k}"),
                },
                base: rng.random_range(-1.0..1.0),
                // Half of them move (a wrist turning does not make a pointing movement).
                amplitude: if k % 2 == 0 {
                    rng.random_range(0.1..0.5)
                } else {
                    0.0
                },
                period: rng.random_range(1.0..4.0),
            })
            .collect::<Vec<_>>();
        let mut order: Vec<usize> = (0..2 + extras.len()).collect();
        if s.permute_joints {
            for i in (1..order.len()).rev() {
                order.swap(i, rng.random_range(0..=i));
            }
        }
        Self {
            rate_hz,
            jitter,
            drop_fraction,
            noise_deg,
            velocities,
            joints: ["shoulder".into(), "elbow".into()],
            extras,
            order,
            t0: rng.random_range(0.0..10_000.0),
        }
    }

    /// Joint names in message order.
    pub fn names(&self) -> Vec<String> {
        self.order
            .iter()
            .map(|&i| match i {
                0 | 1 => self.joints[i].clone(),
                k => self.extras[k - 2].name.clone(),
            })
            .collect()
    }

    /// Samples `phases` (contiguous, from 0 to `total` s) into messages.
    pub fn sample(
        &self,
        phases: &[Phase],
        total: f64,
        rng: &mut StdRng,
    ) -> Result<Stream, ScenarioError> {
        let sigma = self.noise_deg.to_radians();
        let noise = Normal::new(0.0, sigma).map_err(|_| ScenarioError::BadSetting {
            field: "noise_deg".into(),
            reason: format!("must be finite and >= 0, got {}", self.noise_deg),
        })?;
        let v_noise = Normal::new(0.0, VELOCITY_NOISE_PER_ANGLE_NOISE * sigma).map_err(|_| {
            ScenarioError::BadSetting {
                field: "noise_deg".into(),
                reason: "velocity noise".into(),
            }
        })?;
        let names = self.names();
        let n = names.len();
        let last = (total * self.rate_hz).floor() as usize;
        let mut out = Stream {
            names,
            t: Vec::with_capacity(last + 1),
            position: Vec::with_capacity((last + 1) * n),
            velocity: Vec::new(),
        };
        let mut p = 0;
        let mut joint = vec![0.0; 2 + self.extras.len()];
        let mut speed = vec![0.0; 2 + self.extras.len()];
        for k in 0..=last {
            let u = if self.jitter > 0.0 {
                self.jitter * rng.random_range(-0.5..0.5)
            } else {
                0.0
            };
            let s = ((k as f64 + u) / self.rate_hz).clamp(0.0, total);
            if self.drop_fraction > 0.0 && rng.random_bool(self.drop_fraction) {
                continue;
            }
            while p + 1 < phases.len() && phases[p + 1].start <= s {
                p += 1;
            }
            let (q, dq) = phases[p].state(s);
            joint[..2].copy_from_slice(&q);
            speed[..2].copy_from_slice(&dq);
            for (e, x) in self.extras.iter().enumerate() {
                let w = std::f64::consts::TAU / x.period;
                joint[2 + e] = x.base + x.amplitude * (w * s).sin();
                speed[2 + e] = x.amplitude * w * (w * s).cos();
            }
            out.t.push(self.t0 + s);
            for &i in &self.order {
                out.position.push(joint[i] + noise.sample(rng));
            }
            if self.velocities {
                for &i in &self.order {
                    out.velocity.push(speed[i] + v_noise.sample(rng));
                }
            }
        }
        Ok(out)
    }
}
