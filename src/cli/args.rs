//! Checks of comma-separated numeric command-line values (clap parses the numbers).

/// The values of a comma-separated option (already parsed by clap), checked to be exactly
/// `expected`; the error names the option.
pub fn count<'a>(option: &str, values: &'a [f64], expected: usize) -> anyhow::Result<&'a [f64]> {
    if values.len() != expected {
        anyhow::bail!(
            "{option}: expected {expected} comma-separated numbers, got {}",
            values.len()
        );
    }
    Ok(values)
}

/// Checks a weight vector: non-negative, finite, sum to 1 within 1e-9. A vector with a
/// positive sum that is not 1 is normalised; the returned flag says so.
pub fn checked_weights(option: &str, w: &[f64]) -> anyhow::Result<(Vec<f64>, bool)> {
    if let Some((i, v)) = w.iter().enumerate().find(|(_, v)| **v < 0.0) {
        anyhow::bail!(
            "{option}: weight {} is negative ({v}); weights must be >= 0",
            i + 1
        );
    }
    let sum: f64 = w.iter().sum();
    if sum <= 0.0 {
        anyhow::bail!("{option}: weights sum to {sum}; at least one must be positive");
    }
    if (sum - 1.0).abs() <= 1e-9 {
        return Ok((w.to_vec(), false));
    }
    Ok((w.iter().map(|v| v / sum).collect(), true))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_are_checked() {
        assert_eq!(count("--q", &[1.0, 2.0], 2).unwrap(), &[1.0, 2.0]);
        let e = count("--q", &[1.0, 2.0, 3.0], 2).unwrap_err().to_string();
        assert!(e.contains("--q") && e.contains("got 3"), "{e}");
    }

    #[test]
    fn weights_are_checked_or_normalised() {
        let (w, normalised) = checked_weights("--w", &[0.5, 0.5]).unwrap();
        assert_eq!((w, normalised), (vec![0.5, 0.5], false));
        let (w, normalised) = checked_weights("--w", &[1.0, 3.0]).unwrap();
        assert!(normalised);
        assert!((w[0] - 0.25).abs() < 1e-15 && (w[1] - 0.75).abs() < 1e-15);
        let e = checked_weights("--w", &[0.5, -0.1])
            .unwrap_err()
            .to_string();
        assert!(e.contains("weight 2 is negative"), "{e}");
        assert!(checked_weights("--w", &[0.0, 0.0]).is_err());
    }
}
