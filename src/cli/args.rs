//! Parsing helpers for comma-separated numeric command-line values.

/// Parses `"a,b,c"` into exactly `expected` finite numbers; the error names the option.
pub fn parse_list(option: &str, text: &str, expected: usize) -> anyhow::Result<Vec<f64>> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != expected {
        anyhow::bail!(
            "{option}: expected {expected} comma-separated numbers, got {} ({text:?})",
            parts.len()
        );
    }
    parts
        .iter()
        .enumerate()
        .map(|(i, p)| parse_number(&format!("{option} (item {})", i + 1), p))
        .collect()
}

/// Parses one finite number; the error names the option.
pub fn parse_number(option: &str, text: &str) -> anyhow::Result<f64> {
    let v: f64 = text
        .trim()
        .parse()
        .map_err(|_| anyhow::anyhow!("{option}: {text:?} is not a number"))?;
    if !v.is_finite() {
        anyhow::bail!("{option}: {text:?} is not a finite number");
    }
    Ok(v)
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
    fn lists_are_checked() {
        assert_eq!(parse_list("--q", "1, 2", 2).unwrap(), vec![1.0, 2.0]);
        let e = parse_list("--q", "1,2,3", 2).unwrap_err().to_string();
        assert!(e.contains("--q") && e.contains("got 3"), "{e}");
        let e = parse_list("--q", "1,x", 2).unwrap_err().to_string();
        assert!(e.contains("item 2") && e.contains("not a number"), "{e}");
        let e = parse_list("--q", "1,NaN", 2).unwrap_err().to_string();
        assert!(e.contains("not a finite number"), "{e}");
        let e = parse_list("--q", "inf,1", 2).unwrap_err().to_string();
        assert!(e.contains("not a finite number"), "{e}");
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
