//! (module under construction; temporary shim on branch `ident` until the `ioc` branch lands)

pub mod bilevel;
pub mod csv;

/// One observed movement: sample times (s) and joint angles (rad, shoulder then elbow).
#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    pub t: Vec<f64>,
    pub q: Vec<[f64; 2]>,
}
