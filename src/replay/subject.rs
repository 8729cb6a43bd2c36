//! Text of the person's pooled estimate: one line per update (`rioc replay`, multi-input
//! `rioc identify`) and the final weights with their standard deviations.

use crate::arm::CostTerm;
use crate::pipeline::SubjectUpdate;

/// Short names of the cost terms (`joint_velocity` -> `jv`), as in the segment table.
fn short_names() -> Vec<String> {
    CostTerm::ALL
        .iter()
        .map(|c| {
            c.name()
                .split('_')
                .map(|p| &p[..1.min(p.len())])
                .collect::<String>()
        })
        .collect()
}

/// One line per update: the movement that triggered it, the estimate, the movements in it,
/// the pooled weights, the condition of the stacked Jacobian and the consistency test.
pub fn subject_table(updates: &[SubjectUpdate]) -> String {
    let mut out = String::from("pooled estimate after each movement:\n");
    out.push_str(&format!(
        "{:>3} {:>4} {:>4} {:>8}",
        "id", "est", "used", "cond"
    ));
    for s in short_names() {
        out.push_str(&format!(" {s:>6}"));
    }
    out.push_str(&format!(" {:>9} {:>9}  note\n", "F", "p"));
    for u in updates {
        out.push_str(&format!(
            "{:>3} {:>4} {:>4} {:>8}",
            u.last_segment_id,
            u.estimate_id,
            u.movements_used,
            u.condition.map_or("-".to_string(), |c| format!("{c:.3e}")),
        ));
        for k in 0..CostTerm::ALL.len() {
            match u.weights.get(k) {
                Some(w) => out.push_str(&format!(" {w:>6.3}")),
                None => out.push_str(&format!(" {:>6}", "-")),
            }
        }
        let (f, p) = match u.last_consistency.as_ref() {
            Some(c) => (
                c.statistic.map_or("-".into(), |v| format!("{v:.3}")),
                c.p_value.map_or("-".into(), |v| format!("{v:.2e}")),
            ),
            None => ("-".to_string(), "-".to_string()),
        };
        out.push_str(&format!(" {f:>9} {p:>9}  {}\n", u.reason));
    }
    out
}

/// The final estimate: weights with their standard deviations, or why there is none.
pub fn subject_summary(last: Option<&SubjectUpdate>) -> String {
    let Some(u) = last.filter(|u| u.has_estimate()) else {
        return "pooled weights: none (no movement was pooled)\n".to_string();
    };
    let mut s = format!(
        "pooled weights (estimate {}, {} movements: {:?}; condition {}):\n",
        u.estimate_id,
        u.movements_used,
        u.used_segment_ids,
        u.condition.map_or("-".to_string(), |c| format!("{c:.3e}"))
    );
    for (k, term) in CostTerm::ALL.iter().enumerate() {
        let w = u.weights.get(k).copied().unwrap_or(f64::NAN);
        let sd = u.weight_std.get(k).copied().unwrap_or(f64::NAN);
        s.push_str(&format!("  {:<20} {w:.4} +/- {sd:.4}\n", term.name()));
    }
    if !u.excluded.is_empty() {
        s.push_str("excluded:\n");
        for e in &u.excluded {
            s.push_str(&format!("  {}: {}\n", e.id, e.reason));
        }
    }
    s
}
