//! The `pool:` settings of the person's estimate.

use super::PoolError;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// What an inconsistent movement does to the estimate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ChangePolicy {
    /// Leave it out (with the statistic as the reason); the estimate goes on.
    Exclude,
    /// A change of person or strategy: start a new estimate (`estimate_id` increments)
    /// from this movement.
    Restart,
}

/// Settings of the pooled estimate (defaults are those of `config/`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PoolSettings {
    /// Most movements in one pooled fit (the most recent consistent ones); bounds the cost.
    pub window: usize,
    /// What an inconsistent movement does.
    pub policy: ChangePolicy,
    /// Significance level of the consistency F test (p below it: inconsistent). 0.01 keeps
    /// false alarms at about one movement in a hundred.
    pub significance: f64,
    /// Optional JSON file the estimate is saved to after each update and loaded from at
    /// start.
    pub state_file: Option<PathBuf>,
    /// Segment id of the first movement expected after start: updates are applied in
    /// segment-id order from here.
    pub first_segment_id: u32,
    /// Movements the estimate must hold before a new movement is tested against it; until
    /// then movements are pooled untested (a change of person among the first ones goes
    /// unnoticed). With 2-3 movements the reference's linearised covariance underestimates
    /// its error on DOC movements (ill-conditioned, simplex-clipped estimates), and a test
    /// against it is anti-conservative: `rioc bench pool` measured 9.6 % false alarms per
    /// movement at significance 0.01 with tests from the second movement on. A window
    /// smaller than this tests once the window is full.
    pub min_reference: usize,
    /// Measured joint-angle noise (deg) flooring the covariance scale; `None`: the spread
    /// of the rest samples before onset, when the movements carry them.
    pub noise_std_deg: Option<f64>,
}

impl Default for PoolSettings {
    fn default() -> Self {
        Self {
            window: 10,
            policy: ChangePolicy::Restart,
            significance: 0.01,
            state_file: None,
            first_segment_id: 0,
            min_reference: 4,
            noise_std_deg: None,
        }
    }
}

impl PoolSettings {
    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), PoolError> {
        let bad =
            |field: &'static str, reason: String| Err(PoolError::BadSetting { field, reason });
        if self.window == 0 {
            return bad("window", "must be >= 1 movement".into());
        }
        if !(self.significance > 0.0 && self.significance < 1.0) {
            return bad(
                "significance",
                format!("must be in (0, 1), got {}", self.significance),
            );
        }
        if self.min_reference == 0 {
            return bad("min_reference", "must be >= 1 movement".into());
        }
        if let Some(s) = self.noise_std_deg {
            if !(s.is_finite() && s >= 0.0) {
                return bad("noise_std_deg", format!("must be finite and >= 0, got {s}"));
            }
        }
        Ok(())
    }
}
