//! The pointing DOC as a problem object: one movement (start posture, bar, duration, grid)
//! and cost weights on top of an [`ArmConfig`]. The [`crate::nlp::Nlp`] implementation is in
//! `transcription.rs`; this file holds construction, the cost evaluations the inverse
//! problem needs and the decoding of a solution vector.

use serde::{Deserialize, Serialize};

use super::config::{ArmConfig, ConfigError};
use super::cost::{CostContext, CostTerm, Local, LocalGrad, LOCAL, NUM_COSTS};
use super::layout::Layout;
use super::model::{ArmModel, Posture};
use crate::nlp::SparsityPattern;

/// One pointing movement to optimise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DocSpec {
    /// Initial joint angles (rad); must lie strictly inside the joint limits.
    pub q_init: [f64; 2],
    /// x coordinate of the vertical bar the fingertip ends on (m).
    pub bar_x: f64,
    /// Movement duration tf (s).
    pub duration: f64,
    /// Number of intervals N of the grid (N + 1 nodes), at least 2.
    pub nodes: usize,
    /// Cost weights, indexed like [`CostTerm::ALL`]; nonnegative (the sum is the caller's).
    pub weights: [f64; NUM_COSTS],
    /// Whether `dq_N = 0` is imposed.
    pub final_rest: bool,
}

impl Default for DocSpec {
    /// The spec's reference movement with equal weights.
    fn default() -> Self {
        DocSpec {
            q_init: [-1.4, 0.2],
            bar_x: 0.55,
            duration: 1.0,
            nodes: 50,
            weights: [1.0 / NUM_COSTS as f64; NUM_COSTS],
            final_rest: true,
        }
    }
}

/// Invalid DOC specifications.
#[derive(Debug, thiserror::Error)]
pub enum DocError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error("DOC nodes must be at least 2 (number of intervals N), got {0}")]
    TooFewNodes(usize),
    #[error("DOC {field} must be finite, got {value}")]
    NonFinite { field: String, value: f64 },
    #[error("DOC duration must be positive, got {0} s")]
    NonPositiveDuration(f64),
    #[error("DOC weight of `{name}` must be nonnegative and finite, got {value}")]
    BadWeight { name: &'static str, value: f64 },
    #[error(
        "DOC q_init[{joint}] = {value} rad is not strictly inside the joint limits [{min}, {max}]"
    )]
    QInitOutsideLimits {
        joint: usize,
        value: f64,
        min: f64,
        max: f64,
    },
}

/// A DOC solution decoded per node: `q`, `dq` at the N + 1 nodes, `tau` on the N intervals.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Trajectory {
    pub q: Vec<[f64; 2]>,
    pub dq: Vec<[f64; 2]>,
    pub tau: Vec<[f64; 2]>,
    /// Grid step tf / N (s).
    pub dt: f64,
}

/// The multiple-shooting pointing DOC: immutable data and precomputed sparsity patterns.
/// Only the weights change after construction ([`ArmDoc::set_weights`]).
#[derive(Debug, Clone)]
pub struct ArmDoc {
    pub(crate) config: ArmConfig,
    pub(crate) model: ArmModel,
    pub(crate) spec: DocSpec,
    pub(crate) layout: Layout,
    pub(crate) ctx: CostContext,
    /// Objective coefficient of each term's `|r|^2`: `w_k dt / scale_k`.
    pub(crate) coef: [f64; NUM_COSTS],
    pub(crate) jac_pattern: SparsityPattern,
    pub(crate) hess_pattern: SparsityPattern,
}

fn finite(field: &str, value: f64) -> Result<(), DocError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(DocError::NonFinite {
            field: field.to_string(),
            value,
        })
    }
}

fn check_weights(w: &[f64; NUM_COSTS]) -> Result<(), DocError> {
    for k in CostTerm::ALL {
        let value = w[k.index()];
        if !(value.is_finite() && value >= 0.0) {
            return Err(DocError::BadWeight {
                name: k.name(),
                value,
            });
        }
    }
    Ok(())
}

impl ArmDoc {
    /// Validates the configuration and the movement and builds the problem.
    pub fn new(config: &ArmConfig, spec: &DocSpec) -> Result<ArmDoc, DocError> {
        config.validate()?;
        if spec.nodes < 2 {
            return Err(DocError::TooFewNodes(spec.nodes));
        }
        finite("q_init[0]", spec.q_init[0])?;
        finite("q_init[1]", spec.q_init[1])?;
        finite("bar_x", spec.bar_x)?;
        finite("duration", spec.duration)?;
        if spec.duration <= 0.0 {
            return Err(DocError::NonPositiveDuration(spec.duration));
        }
        check_weights(&spec.weights)?;
        let lim = &config.limits;
        for joint in 0..2 {
            let (value, min, max) = (spec.q_init[joint], lim.q_min[joint], lim.q_max[joint]);
            if !(value > min && value < max) {
                return Err(DocError::QInitOutsideLimits {
                    joint,
                    value,
                    min,
                    max,
                });
            }
        }
        let layout = Layout {
            intervals: spec.nodes,
            final_rest: spec.final_rest,
        };
        let mut doc = ArmDoc {
            config: *config,
            model: ArmModel::new(&config.arm),
            spec: spec.clone(),
            layout,
            ctx: CostContext {
                dt: spec.duration / spec.nodes as f64,
                x_bar: spec.bar_x,
            },
            coef: [0.0; NUM_COSTS],
            jac_pattern: layout.jacobian_pattern(),
            hess_pattern: layout.hessian_pattern(),
        };
        doc.set_weights(spec.weights);
        Ok(doc)
    }

    /// Replaces the cost weights (no allocation). They must be nonnegative and finite,
    /// as [`ArmDoc::new`] checks; this hot-path setter only asserts it in debug builds.
    pub fn set_weights(&mut self, w: [f64; NUM_COSTS]) {
        debug_assert!(check_weights(&w).is_ok(), "invalid weights {w:?}");
        self.spec.weights = w;
        for k in CostTerm::ALL {
            self.coef[k.index()] = w[k.index()] * self.ctx.dt / self.config.costs.get(k);
        }
    }

    /// Replaces the start posture `q_init` (the right-hand side of the constraint
    /// `q_0 = q_init`), e.g. when it is estimated with the weights. It must be finite and
    /// strictly inside the joint limits, as [`ArmDoc::new`] requires.
    pub fn set_q_init(&mut self, q_init: [f64; 2]) -> Result<(), DocError> {
        let lim = &self.config.limits;
        for (joint, &value) in q_init.iter().enumerate() {
            finite(&format!("q_init[{joint}]"), value)?;
            let (min, max) = (lim.q_min[joint], lim.q_max[joint]);
            if !(value > min && value < max) {
                return Err(DocError::QInitOutsideLimits {
                    joint,
                    value,
                    min,
                    max,
                });
            }
        }
        self.spec.q_init = q_init;
        Ok(())
    }

    pub fn weights(&self) -> [f64; NUM_COSTS] {
        self.spec.weights
    }

    pub fn spec(&self) -> &DocSpec {
        &self.spec
    }

    pub fn config(&self) -> &ArmConfig {
        &self.config
    }

    pub fn model(&self) -> &ArmModel {
        &self.model
    }

    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// Grid step tf / N.
    pub fn dt(&self) -> f64 {
        self.ctx.dt
    }

    /// Position of `q_i` (i = 0..=N) in x.
    pub fn q_index(&self, i: usize) -> usize {
        self.layout.q(i)
    }

    /// Position of `dq_i` (i = 0..=N) in x.
    pub fn dq_index(&self, i: usize) -> usize {
        self.layout.dq(i)
    }

    /// Position of `tau_i` (i = 0..N-1) in x.
    pub fn tau_index(&self, i: usize) -> usize {
        self.layout.tau(i)
    }

    fn pair(x: &[f64], at: usize) -> [f64; 2] {
        [x[at], x[at + 1]]
    }

    /// Local variables of interval i < N, or of the final node for i = N.
    pub(crate) fn local(&self, x: &[f64], i: usize) -> Local {
        let l = &self.layout;
        let q = Self::pair(x, l.q(i));
        let (tau, dq_next) = if i < l.intervals {
            (Self::pair(x, l.tau(i)), Self::pair(x, l.dq(i + 1)))
        } else {
            ([0.0; 2], [0.0; 2])
        };
        Local {
            q,
            dq: Self::pair(x, l.dq(i)),
            tau,
            dq_next,
            pose: Posture::new(q),
        }
    }

    /// Global index of local variable `l` of interval i (or of the final node, i = N).
    pub(crate) fn global(&self, i: usize, l: usize) -> usize {
        if i < self.layout.intervals {
            self.layout.local(i, l)
        } else {
            self.layout.local_final(l)
        }
    }

    /// Terms evaluated at block i: node terms at every block, interval terms for i < N.
    pub(crate) fn terms_at(&self, i: usize) -> impl Iterator<Item = CostTerm> {
        let interval = i < self.layout.intervals;
        CostTerm::ALL
            .into_iter()
            .filter(move |k| interval || k.per_node())
    }

    /// Raw (unscaled, unweighted) cost terms `C_k(x)` of the spec's table.
    pub fn raw_costs(&self, x: &[f64]) -> [f64; NUM_COSTS] {
        let mut c = [0.0; NUM_COSTS];
        for i in 0..=self.layout.intervals {
            let loc = self.local(x, i);
            for k in self.terms_at(i) {
                c[k.index()] += k.value(&self.model, &loc, &self.ctx);
            }
        }
        c.map(|v| v * self.ctx.dt)
    }

    /// `grad += factor * dC_k/dx` for the raw cost `C_k`.
    pub fn add_cost_gradient(&self, k: CostTerm, x: &[f64], factor: f64, grad: &mut [f64]) {
        let coef = factor * self.ctx.dt;
        for i in 0..=self.layout.intervals {
            if i == self.layout.intervals && !k.per_node() {
                continue;
            }
            let loc = self.local(x, i);
            let mut g: LocalGrad = [0.0; LOCAL];
            k.add_derivatives(&self.model, &loc, &self.ctx, coef, &mut g, None);
            self.scatter_gradient(i, &g, grad);
        }
    }

    /// Adds a local gradient of block i into the global one.
    pub(crate) fn scatter_gradient(&self, i: usize, g: &LocalGrad, grad: &mut [f64]) {
        let width = if i < self.layout.intervals { LOCAL } else { 4 };
        for (l, &v) in g.iter().enumerate().take(width) {
            grad[self.global(i, l)] += v;
        }
    }

    /// Decodes x into per-node arrays.
    pub fn trajectory(&self, x: &[f64]) -> Trajectory {
        let l = &self.layout;
        Trajectory {
            q: (0..=l.intervals).map(|i| Self::pair(x, l.q(i))).collect(),
            dq: (0..=l.intervals).map(|i| Self::pair(x, l.dq(i))).collect(),
            tau: (0..l.intervals).map(|i| Self::pair(x, l.tau(i))).collect(),
            dt: self.ctx.dt,
        }
    }
}
