//! Resampling an observed movement onto the DOC grid.
//!
//! The movement is the whole observation: `tf = t_last - t_first`, node `i` sits at
//! `t_first + i tf / N`, and the joint angles there are linearly interpolated between the
//! neighbouring samples (exact at the first and last sample).

use super::{IocError, Observation};

/// Fewest samples accepted for one movement.
pub const MIN_SAMPLES: usize = 2;

/// Checks `obs`: matching lengths, at least [`MIN_SAMPLES`], finite values, strictly
/// increasing times. The error names the first offending sample.
pub fn validate(obs: &Observation) -> Result<(), IocError> {
    let bad = |s: String| Err(IocError::BadObservation(s));
    if obs.t.len() != obs.q.len() {
        return bad(format!(
            "{} times but {} joint-angle samples",
            obs.t.len(),
            obs.q.len()
        ));
    }
    if obs.t.len() < MIN_SAMPLES {
        return bad(format!(
            "{} samples, at least {MIN_SAMPLES} are needed",
            obs.t.len()
        ));
    }
    for (i, (t, q)) in obs.t.iter().zip(&obs.q).enumerate() {
        if !t.is_finite() {
            return bad(format!("sample {i}: time {t} is not finite"));
        }
        if let Some(j) = q.iter().position(|v| !v.is_finite()) {
            let joint = ["shoulder", "elbow"][j];
            return bad(format!("sample {i}: {joint} angle {} is not finite", q[j]));
        }
        if i > 0 && obs.t[i] <= obs.t[i - 1] {
            return bad(format!(
                "sample {i}: time {} does not increase (previous {})",
                obs.t[i],
                obs.t[i - 1]
            ));
        }
    }
    Ok(())
}

/// The joint angles on the `nodes + 1` grid nodes and the duration `tf`.
pub fn resample(obs: &Observation, nodes: usize) -> Result<(Vec<[f64; 2]>, f64), IocError> {
    validate(obs)?;
    if nodes < 1 {
        return Err(IocError::BadSetting {
            field: "nodes",
            reason: "must be >= 1".into(),
        });
    }
    let t0 = obs.t[0];
    let last = obs.t.len() - 1;
    let tf = obs.t[last] - t0;
    let mut out = Vec::with_capacity(nodes + 1);
    let mut k = 0; // obs.t[k] <= t < obs.t[k + 1]
    for i in 0..=nodes {
        if i == nodes {
            out.push(obs.q[last]);
            break;
        }
        let t = t0 + tf * i as f64 / nodes as f64;
        while k + 1 < last && obs.t[k + 1] <= t {
            k += 1;
        }
        let (ta, tb) = (obs.t[k], obs.t[k + 1]);
        let s = ((t - ta) / (tb - ta)).clamp(0.0, 1.0);
        let (qa, qb) = (obs.q[k], obs.q[k + 1]);
        out.push([qa[0] + s * (qb[0] - qa[0]), qa[1] + s * (qb[1] - qa[1])]);
    }
    Ok((out, tf))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn obs(t: Vec<f64>, q: Vec<[f64; 2]>) -> Observation {
        Observation { t, q }
    }

    #[test]
    fn interpolates_a_linear_signal_exactly() {
        // q = (1 + 2 t, -t) sampled irregularly; any grid reproduces it.
        let t = vec![0.5, 0.57, 0.8, 0.81, 1.3, 1.5];
        let q = t.iter().map(|&s| [1.0 + 2.0 * s, -s]).collect();
        let (g, tf) = resample(&obs(t, q), 7).unwrap();
        assert!((tf - 1.0).abs() < 1e-15);
        assert_eq!(g.len(), 8);
        for (i, qi) in g.iter().enumerate() {
            let s = 0.5 + i as f64 / 7.0;
            assert!((qi[0] - (1.0 + 2.0 * s)).abs() < 1e-14 && (qi[1] + s).abs() < 1e-14);
        }
    }

    #[test]
    fn grid_samples_are_reproduced_and_endpoints_kept() {
        let t: Vec<f64> = (0..=10).map(|i| 2.0 + 0.1 * i as f64).collect();
        let q: Vec<[f64; 2]> = (0..=10)
            .map(|i| [(i * i) as f64, (i as f64).sin()])
            .collect();
        let (g, _) = resample(&obs(t, q.clone()), 10).unwrap();
        for (a, b) in g.iter().zip(&q) {
            assert!((a[0] - b[0]).abs() < 1e-12 && (a[1] - b[1]).abs() < 1e-12);
        }
        assert_eq!(g[0], q[0]);
        assert_eq!(g[10], q[10]);
    }

    #[test]
    fn bad_observations_are_named() {
        let msg = |o: Observation| resample(&o, 10).unwrap_err().to_string();
        assert!(msg(obs(vec![0.0], vec![[0.0; 2]])).contains("at least"));
        assert!(msg(obs(vec![0.0, 1.0], vec![[0.0; 2]])).contains("2 times but 1"));
        let m = msg(obs(vec![0.0, 1.0, 1.0], vec![[0.0; 2]; 3]));
        assert!(
            m.contains("sample 2") && m.contains("does not increase"),
            "{m}"
        );
        let m = msg(obs(vec![0.0, 1.0], vec![[0.0, 0.0], [0.0, f64::NAN]]));
        assert!(m.contains("sample 1") && m.contains("elbow"), "{m}");
        let m = msg(obs(vec![0.0, f64::INFINITY], vec![[0.0; 2]; 2]));
        assert!(m.contains("not finite"), "{m}");
    }
}
