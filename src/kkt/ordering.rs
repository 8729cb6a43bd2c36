//! Fill-reducing orderings for the envelope (profile) LDL^T of [`super::banded`].
//!
//! The banded back end stores each row of the permuted K from its first nonzero column
//! to the diagonal, so what matters is the *profile* `sum_i (i - first(i))`, not the fill
//! of a general sparse factor. Reverse Cuthill-McKee (RCM) is the classical profile
//! reducer: a breadth-first search from a pseudo-peripheral vertex, visiting neighbours by
//! increasing degree, then reversed (George & Liu, "Computer Solution of Large Sparse
//! Positive Definite Systems", 1981, ch. 4). The problem's own stage-wise order
//! ([`crate::nlp::Nlp::kkt_ordering`]) is usually better; RCM is the fallback.
//!
//! An ordering is an elimination order: `order[k]` is the original row/column eliminated
//! k-th.

use super::KktMatrix;
use std::collections::VecDeque;

/// The symmetric adjacency graph of K (diagonal left out), in compressed form.
#[derive(Debug, Clone)]
pub struct Adjacency {
    ptr: Vec<usize>,
    adj: Vec<usize>,
}

impl Adjacency {
    /// Builds the graph from the lower-triangular pattern of `k`.
    pub fn of(k: &KktMatrix) -> Self {
        let dim = k.dim();
        let mut degree = vec![0usize; dim];
        for j in 0..dim {
            for &i in &k.row_idx[k.col_ptr[j]..k.col_ptr[j + 1]] {
                if i != j {
                    degree[i] += 1;
                    degree[j] += 1;
                }
            }
        }
        let mut ptr = vec![0usize; dim + 1];
        for v in 0..dim {
            ptr[v + 1] = ptr[v] + degree[v];
        }
        let mut next = ptr[..dim].to_vec();
        let mut adj = vec![0usize; ptr[dim]];
        for j in 0..dim {
            for &i in &k.row_idx[k.col_ptr[j]..k.col_ptr[j + 1]] {
                if i != j {
                    adj[next[i]] = j;
                    next[i] += 1;
                    adj[next[j]] = i;
                    next[j] += 1;
                }
            }
        }
        Self { ptr, adj }
    }

    /// Number of vertices.
    pub fn len(&self) -> usize {
        self.ptr.len() - 1
    }

    /// Whether the graph has no vertices.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Neighbours of `v` (possibly with repeats if the pattern had duplicates).
    pub fn neighbours(&self, v: usize) -> &[usize] {
        &self.adj[self.ptr[v]..self.ptr[v + 1]]
    }

    fn degree(&self, v: usize) -> usize {
        self.ptr[v + 1] - self.ptr[v]
    }
}

/// Breadth-first level structure from `root` inside the unvisited part of the graph:
/// returns the vertices in visiting order (neighbours by increasing degree) and the
/// number of levels. `mark` holds `stamp` for the vertices reached.
fn bfs(
    g: &Adjacency,
    root: usize,
    mark: &mut [usize],
    stamp: usize,
    blocked: &[bool],
) -> (Vec<usize>, usize, usize) {
    let mut order = vec![root];
    let mut level = vec![(root, 0usize)];
    mark[root] = stamp;
    let mut queue = VecDeque::from([(root, 0usize)]);
    let mut scratch = Vec::new();
    let mut depth = 0;
    while let Some((v, d)) = queue.pop_front() {
        depth = depth.max(d);
        scratch.clear();
        scratch.extend(
            g.neighbours(v)
                .iter()
                .copied()
                .filter(|&u| !blocked[u] && mark[u] != stamp),
        );
        scratch.sort_unstable_by_key(|&u| (g.degree(u), u));
        scratch.dedup();
        for &u in &scratch {
            if mark[u] != stamp {
                mark[u] = stamp;
                order.push(u);
                level.push((u, d + 1));
                queue.push_back((u, d + 1));
            }
        }
    }
    // Among the last level, the vertex of least degree seeds the next peripheral search.
    let last = level
        .iter()
        .filter(|&&(_, d)| d == depth)
        .map(|&(u, _)| u)
        .min_by_key(|&u| (g.degree(u), u))
        .unwrap_or(root);
    (order, depth, last)
}

/// Reverse Cuthill-McKee elimination order of K's graph; every connected component is
/// started from a pseudo-peripheral vertex (George-Liu iteration).
pub fn reverse_cuthill_mckee(k: &KktMatrix) -> Vec<usize> {
    let g = Adjacency::of(k);
    let dim = g.len();
    let mut placed = vec![false; dim];
    let mut mark = vec![usize::MAX; dim];
    let mut stamp = 0usize;
    let mut order = Vec::with_capacity(dim);
    // Components are started in order of their lowest-degree unplaced vertex.
    let mut by_degree: Vec<usize> = (0..dim).collect();
    by_degree.sort_by_key(|&v| (g.degree(v), v));
    for &seed in &by_degree {
        if placed[seed] {
            continue;
        }
        let mut root = seed;
        stamp += 1;
        let (mut visit, mut depth, mut far) = bfs(&g, root, &mut mark, stamp, &placed);
        // Move to a farther vertex while that increases the eccentricity.
        for _ in 0..dim {
            stamp += 1;
            let (v2, d2, f2) = bfs(&g, far, &mut mark, stamp, &placed);
            if d2 <= depth {
                break;
            }
            root = far;
            (visit, depth, far) = (v2, d2, f2);
        }
        debug_assert_eq!(visit[0], root);
        for &v in &visit {
            placed[v] = true;
        }
        order.extend(visit);
    }
    order.reverse();
    order
}

/// Sum over rows of `row - first column` of the lower triangle of K permuted by `order`
/// (the number of off-diagonal entries an envelope factor stores), and the half-bandwidth.
pub fn profile(k: &KktMatrix, order: &[usize]) -> (usize, usize) {
    let first = envelope_first(k, &inverse(order));
    let profile = first.iter().enumerate().map(|(i, &f)| i - f).sum();
    let band = first.iter().enumerate().map(|(i, &f)| i - f).max();
    (profile, band.unwrap_or(0))
}

/// `inv[order[k]] = k`. `order` must be a permutation of `0..order.len()`.
pub fn inverse(order: &[usize]) -> Vec<usize> {
    let mut inv = vec![0; order.len()];
    for (k, &i) in order.iter().enumerate() {
        inv[i] = k;
    }
    inv
}

/// For the permuted matrix `P K P^T` (`inv[i]` = new position of original index i), the
/// first nonzero column of each new row of its lower triangle (the diagonal if none).
pub fn envelope_first(k: &KktMatrix, inv: &[usize]) -> Vec<usize> {
    let dim = k.dim();
    let mut first: Vec<usize> = (0..dim).collect();
    for j in 0..dim {
        for &i in &k.row_idx[k.col_ptr[j]..k.col_ptr[j + 1]] {
            let (a, b) = (inv[i], inv[j]);
            let (r, c) = if a >= b { (a, b) } else { (b, a) };
            if c < first[r] {
                first[r] = c;
            }
        }
    }
    first
}

/// Makes an elimination order safe for LDL^T without pivoting on a quasi-definite K with
/// a tiny `delta_c`: every constraint row is moved (if needed) to just after an eliminated
/// variable of its own that no earlier constraint row has claimed.
///
/// Why: when the constraint rows eliminated so far have dependent restrictions to the
/// variables eliminated so far, the next constraint pivot is `-delta_c` plus cancellation
/// noise (its sign is then unreliable when the barrier terms are large), and the later
/// pivots carry `1/delta_c` (the solve loses about `eps / delta_c`). A multiple-shooting
/// order "stage i variables, then the dynamics rows of interval i" does exactly that: the
/// position rows `q_{i+1} - q_i - dt dq_i` only touch states that earlier rows already fix.
/// Claiming one structurally nonzero variable per row (greedy, in the given order, the
/// candidate fewest other pending rows touch) keeps every prefix structurally of full row
/// rank; rows that find none stay in their relative
/// order at the end. Variables keep their relative order; `n` is the number of variables
/// (indices `>= n` are constraint rows).
pub fn defer_constraints(k: &KktMatrix, order: &[usize]) -> Vec<usize> {
    let n = k.n;
    let g = Adjacency::of(k);
    let dim = g.len();
    // 1 + position in the output of each eliminated index, 0 if not yet eliminated.
    let mut eliminated = vec![0usize; dim];
    let mut claimed = vec![false; n];
    let mut waiting: Vec<usize> = Vec::new();
    let mut out = Vec::with_capacity(dim);
    // Constraint rows not yet placed that touch each variable: a row claims the free
    // variable that the fewest other rows still need (ties: the latest eliminated).
    let mut pending: Vec<usize> = (0..n)
        .map(|v| g.neighbours(v).iter().filter(|&&r| r >= n).count())
        .collect();
    let mut try_claim = |r: usize, eliminated: &[usize], claimed: &mut [bool]| -> bool {
        let best = g
            .neighbours(r)
            .iter()
            .copied()
            .filter(|&v| v < n && eliminated[v] > 0 && !claimed[v])
            .min_by_key(|&v| (pending[v], usize::MAX - eliminated[v]));
        let placed = match best {
            Some(v) => {
                claimed[v] = true;
                true
            }
            None => false,
        };
        if placed {
            for &v in g.neighbours(r) {
                if v < n {
                    pending[v] = pending[v].saturating_sub(1);
                }
            }
        }
        placed
    };
    for &v in order {
        if v >= n {
            if try_claim(v, &eliminated, &mut claimed) {
                out.push(v);
                eliminated[v] = out.len();
            } else {
                waiting.push(v);
            }
            continue;
        }
        out.push(v);
        eliminated[v] = out.len();
        // The new variable may release waiting rows (oldest first).
        let mut w = 0;
        while w < waiting.len() {
            let r = waiting[w];
            if try_claim(r, &eliminated, &mut claimed) {
                out.push(r);
                eliminated[r] = out.len();
                waiting.remove(w);
            } else {
                w += 1;
            }
        }
    }
    out.extend(waiting);
    out
}
