//! Errors of the IPM layer: bad input, never numerical outcomes (those are statuses).

use crate::kkt::KktError;

#[derive(Debug, thiserror::Error)]
pub enum IpmError {
    #[error("invalid IPM setting `{field}` = {value}: {reason}")]
    InvalidSetting {
        field: &'static str,
        value: f64,
        reason: &'static str,
    },
    #[error("{what} has length {got}, expected {expected}")]
    DimensionMismatch {
        what: &'static str,
        got: usize,
        expected: usize,
    },
    #[error("{what}[{index}] = {value} is not finite")]
    NonFinite {
        what: &'static str,
        index: usize,
        value: f64,
    },
    #[error("variable {index} has lower bound {lower} above its upper bound {upper}")]
    InconsistentBounds {
        index: usize,
        lower: f64,
        upper: f64,
    },
    #[error("{what} entry {entry} is ({row}, {col}), outside the {nrows} x {ncols} matrix")]
    PatternOutOfRange {
        what: &'static str,
        entry: usize,
        row: usize,
        col: usize,
        nrows: usize,
        ncols: usize,
    },
    #[error("KKT analysis failed: {0}")]
    Kkt(#[from] KktError),
}

impl IpmError {
    pub(crate) fn setting(field: &'static str, value: f64, reason: &'static str) -> Self {
        IpmError::InvalidSetting {
            field,
            value,
            reason,
        }
    }
}
