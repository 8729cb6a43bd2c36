//! The production [`SegmentIdentifier`]: RIOC (or the bilevel baseline) from `crate::ioc`.

use super::stream::{Identified, Reconstructed, SegmentIdentifier};
use crate::arm::ArmConfig;
use crate::ioc::{self, FitSettings, IocSettings, Observation};
use crate::report::{Method, SegmentReport, SegmentSpan, SegmentStatus};
use crate::segment::{PointingTarget, Segment};
use std::panic::{catch_unwind, AssertUnwindSafe};

/// Identifies segments with [`crate::ioc::identify`] on the arm of `config`.
#[derive(Debug, Clone)]
pub struct IocIdentifier {
    config: ArmConfig,
    settings: IocSettings,
    fit: FitSettings,
    bar_x: f64,
    method: Method,
}

impl IocIdentifier {
    pub fn new(config: ArmConfig, settings: IocSettings, bar_x: f64, method: Method) -> Self {
        Self {
            config,
            settings,
            fit: FitSettings::default(),
            bar_x,
            method,
        }
    }

    /// The same with these fit-verdict settings (default: `FitSettings::default()`).
    pub fn with_fit(mut self, fit: FitSettings) -> Self {
        self.fit = fit;
        self
    }

    /// Where pointing movements end, for the segmenter: this arm's links and the bar.
    pub fn target(&self) -> PointingTarget {
        PointingTarget {
            l1: self.config.arm.l1,
            l2: self.config.arm.l2,
            bar_x: self.bar_x,
        }
    }
}

impl SegmentIdentifier for IocIdentifier {
    fn method(&self) -> Method {
        self.method
    }

    fn identify(&self, segment: &Segment, span: SegmentSpan) -> Identified {
        let obs = Observation {
            t: segment.t.clone(),
            q: segment.q.clone(),
        };
        // `identify` reports failures as statuses; a panic would be a bug, and must not
        // take the node or the replay down with it.
        let run = catch_unwind(AssertUnwindSafe(|| {
            // The same start-posture model as the pooled estimate: q_0 fitted with the rest
            // before onset as its prior.
            let prior = super::subject::prior_from_rest(segment.rest_before, segment.noise_deg);
            ioc::identify_with_prior(
                &self.config,
                &self.settings,
                &self.fit,
                &obs,
                self.bar_x,
                self.method,
                measured_noise(segment),
                span,
                prior.as_ref(),
            )
        }));
        match run {
            Ok(id) => Identified {
                report: id.report,
                reconstruction: id.reconstruction.map(|r| Reconstructed {
                    t: r.t,
                    q: r.q,
                    dq: r.dq,
                }),
            },
            Err(panic) => {
                let what = panic
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| panic.downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "unknown panic".to_string());
                Identified {
                    report: SegmentReport::unidentified(
                        span,
                        self.method,
                        SegmentStatus::Failed,
                        format!("identification crashed: {what}"),
                    ),
                    reconstruction: None,
                }
            }
        }
    }
}

/// The segmenter's noise estimate of `segment` (deg per joint), when it measured one.
fn measured_noise(segment: &Segment) -> Option<[f64; 2]> {
    let n = segment.noise_deg;
    n.iter().all(|v| v.is_finite() && *v > 0.0).then_some(n)
}
