//! The filter of the line search: pairs (constraint violation theta, barrier objective
//! phi) that a trial point must improve on in at least one coordinate.

/// Filter entries are stored already shifted by the margins
/// (`(1 - gamma_theta) theta`, `phi - gamma_phi theta`).
pub(super) struct Filter {
    entries: Vec<(f64, f64)>,
}

impl Filter {
    pub fn with_capacity(cap: usize) -> Self {
        Self {
            entries: Vec::with_capacity(cap),
        }
    }

    /// Empties the filter (start of a solve, new barrier parameter).
    pub fn clear(&mut self) {
        self.entries.clear();
    }

    /// Whether `(theta, phi)` is acceptable: strictly better than every entry in theta or
    /// in phi.
    pub fn acceptable(&self, theta: f64, phi: f64) -> bool {
        self.entries.iter().all(|&(t, p)| theta < t || phi < p)
    }

    /// Adds `(theta_k, phi_k)` with margins; entries it dominates are dropped.
    pub fn augment(&mut self, theta: f64, phi: f64, gamma_theta: f64, gamma_phi: f64) {
        let t = (1.0 - gamma_theta) * theta;
        let p = phi - gamma_phi * theta;
        self.entries.retain(|&(et, ep)| et < t || ep < p);
        self.entries.push((t, p));
    }

    #[cfg(test)]
    pub fn len(&self) -> usize {
        self.entries.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dominance_and_margins() {
        let mut f = Filter::with_capacity(4);
        assert!(f.acceptable(1e9, 1e9));
        f.augment(1.0, 0.0, 0.1, 0.1);
        // Stored as (0.9, -0.1).
        assert!(!f.acceptable(0.95, 0.0));
        assert!(f.acceptable(0.89, 5.0));
        assert!(f.acceptable(5.0, -0.2));
        assert!(!f.acceptable(0.9, -0.1));
        // A dominating entry replaces the old one.
        f.augment(0.5, -1.0, 0.0, 0.0);
        assert_eq!(f.len(), 1);
        assert!(!f.acceptable(0.6, -0.5));
        f.augment(2.0, -5.0, 0.0, 0.0);
        assert_eq!(f.len(), 2);
        f.clear();
        assert!(f.acceptable(100.0, 100.0));
    }
}
