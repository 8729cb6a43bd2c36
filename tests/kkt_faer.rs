//! The faer LDL^T back end and `KktMatrix`, checked against dense nalgebra computations on
//! seeded random KKT matrices.

use nalgebra::{DMatrix, DVector, SymmetricEigen};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rioc::kkt::{FaerLdlt, Inertia, KktError, KktMatrix, KktSolver};
use rioc::nlp::SparsityPattern;

/// A random KKT instance: patterns, values and the dense K they define.
struct Instance {
    hess: SparsityPattern,
    hess_values: Vec<f64>,
    jac: SparsityPattern,
    jac_values: Vec<f64>,
    diag_x: Vec<f64>,
    delta_c: f64,
}

impl Instance {
    /// `density` of the strict lower Hessian triangle and of J; `shift` added to the
    /// Gershgorin bound of the Hessian block (negative values make it indefinite).
    fn random(rng: &mut StdRng, n: usize, m: usize, density: f64, shift: f64) -> Self {
        let mut hess = SparsityPattern::new(n, n);
        let mut hess_values = Vec::new();
        let mut row_abs = vec![0.0; n];
        for j in 0..n {
            for i in j..n {
                if i == j || rng.random_range(0.0..1.0) < density {
                    let v: f64 = rng.random_range(-1.0..1.0);
                    // Store some entries in the upper triangle and some twice (split), to
                    // exercise mirroring and summation of duplicates.
                    match rng.random_range(0..3) {
                        0 => {
                            hess.push(i, j);
                            hess_values.push(v);
                        }
                        1 => {
                            hess.push(j, i);
                            hess_values.push(v);
                        }
                        _ => {
                            hess.push(i, j);
                            hess_values.push(0.25 * v);
                            hess.push(i, j);
                            hess_values.push(0.75 * v);
                        }
                    }
                    row_abs[i] += v.abs();
                    if i != j {
                        row_abs[j] += v.abs();
                    }
                }
            }
        }
        let mut jac = SparsityPattern::new(m, n);
        let mut jac_values = Vec::new();
        for r in 0..m {
            // One guaranteed entry per row keeps J of full row rank with high probability.
            let c0 = (r * 7 + 3) % n;
            jac.push(r, c0);
            jac_values.push(rng.random_range(0.5..2.0));
            for c in 0..n {
                if c != c0 && rng.random_range(0.0..1.0) < density {
                    jac.push(r, c);
                    jac_values.push(rng.random_range(-1.0..1.0));
                }
            }
        }
        let diag_x = row_abs
            .iter()
            .map(|a| a + shift + rng.random_range(0.0..1.0))
            .collect();
        let delta_c = 10f64.powf(rng.random_range(-9.0..0.0));
        Self {
            hess,
            hess_values,
            jac,
            jac_values,
            diag_x,
            delta_c,
        }
    }

    fn kkt(&self) -> KktMatrix {
        let mut k = KktMatrix::new(&self.hess, &self.jac);
        k.fill(
            &self.hess_values,
            &self.jac_values,
            &self.diag_x,
            self.delta_c,
        );
        k
    }

    /// The full symmetric K built directly from the triplets.
    fn dense(&self, with_delta_c: bool) -> DMatrix<f64> {
        let (n, m) = (self.hess.nrows, self.jac.nrows);
        let mut d = DMatrix::zeros(n + m, n + m);
        for ((&r, &c), &v) in self
            .hess
            .rows
            .iter()
            .zip(&self.hess.cols)
            .zip(&self.hess_values)
        {
            d[(r, c)] += v;
            if r != c {
                d[(c, r)] += v;
            }
        }
        for ((&r, &c), &v) in self
            .jac
            .rows
            .iter()
            .zip(&self.jac.cols)
            .zip(&self.jac_values)
        {
            d[(n + r, c)] += v;
            d[(c, n + r)] += v;
        }
        for i in 0..n {
            d[(i, i)] += self.diag_x[i];
        }
        if with_delta_c {
            for i in n..n + m {
                d[(i, i)] -= self.delta_c;
            }
        }
        d
    }
}

fn dense_inertia(d: &DMatrix<f64>) -> Inertia {
    let eig = SymmetricEigen::new(d.clone()).eigenvalues;
    let scale = eig.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let mut inertia = Inertia::default();
    for &e in eig.iter() {
        if e.abs() <= 1e-12 * scale {
            inertia.zero += 1;
        } else if e > 0.0 {
            inertia.positive += 1;
        } else {
            inertia.negative += 1;
        }
    }
    inertia
}

fn random_permutation(rng: &mut StdRng, dim: usize) -> Vec<usize> {
    let mut p: Vec<usize> = (0..dim).collect();
    for i in (1..dim).rev() {
        let j = rng.random_range(0..=i);
        p.swap(i, j);
    }
    p
}

/// Factors, checks the inertia and solves three right-hand sides against a dense LU solve.
/// `tol` bounds the relative error; without pivoting, indefinite matrices lose accuracy
/// with element growth, so they get a looser one.
fn check_instance(inst: &Instance, ordering: Option<&[usize]>, rng: &mut StdRng, tol: f64) -> bool {
    let (n, m) = (inst.hess.nrows, inst.jac.nrows);
    let dim = n + m;
    let k = inst.kkt();
    let dense = inst.dense(true);
    let mut solver = FaerLdlt::new();
    solver.analyze(&k, ordering).expect("analysis");
    let inertia = solver.factor(&k).expect("factor");
    assert_eq!(inertia, dense_inertia(&dense), "inertia n={n} m={m}");
    let nrhs = 3;
    let b: Vec<f64> = (0..nrhs * dim)
        .map(|_| rng.random_range(-1.0..1.0))
        .collect();
    let mut x = b.clone();
    solver.solve_in_place(&mut x, nrhs).expect("solve");
    let lu = dense.clone().lu();
    for c in 0..nrhs {
        let bc = DVector::from_column_slice(&b[c * dim..(c + 1) * dim]);
        let xd = lu.solve(&bc).expect("dense matrix is nonsingular");
        let xc = DVector::from_column_slice(&x[c * dim..(c + 1) * dim]);
        let err = (&xc - &xd).norm() / xd.norm().max(1e-300);
        assert!(err < tol, "n={n} m={m} rhs {c}: relative error {err:e}");
        // The residual through KktMatrix::multiply agrees with the dense product.
        let mut y = vec![0.0; dim];
        k.multiply(&x[c * dim..(c + 1) * dim], &mut y, true);
        let res = (DVector::from_vec(y) - &bc).norm() / bc.norm();
        assert!(res < tol, "n={n} m={m}: residual {res:e}");
    }
    solver.is_supernodal().expect("analysed")
}

#[test]
fn quasi_definite_matches_dense_over_sizes_and_orderings() {
    let mut rng = StdRng::seed_from_u64(20240611);
    let mut saw_supernodal = false;
    let mut saw_simplicial = false;
    for &(n, m, density) in &[
        (1, 0, 0.0),
        (1, 1, 0.0),
        (2, 1, 0.5),
        (5, 3, 0.3),
        (17, 9, 0.2),
        (40, 25, 0.1),
        (60, 30, 0.9),
        (120, 70, 0.03),
        (150, 40, 0.6),
    ] {
        let inst = Instance::random(&mut rng, n, m, density, 0.1);
        let supernodal = check_instance(&inst, None, &mut rng, 1e-10);
        let perm = random_permutation(&mut rng, n + m);
        check_instance(&inst, Some(&perm), &mut rng, 1e-10);
        let identity: Vec<usize> = (0..n + m).collect();
        check_instance(&inst, Some(&identity), &mut rng, 1e-10);
        saw_supernodal |= supernodal;
        saw_simplicial |= !supernodal;
    }
    // Both ways faer stores D were exercised.
    assert!(saw_supernodal && saw_simplicial);
}

#[test]
fn indefinite_hessian_block_gives_dense_inertia() {
    let mut rng = StdRng::seed_from_u64(7);
    let mut wrong = 0;
    for &(n, m) in &[(6, 2), (12, 5), (30, 10), (50, 20)] {
        // A diagonal without the Gershgorin bound makes H + D_x indefinite, so K has
        // more than m negative pivots.
        let mut inst = Instance::random(&mut rng, n, m, 0.2, 0.0);
        for d in inst.diag_x.iter_mut() {
            *d = rng.random_range(-2.0..2.0);
        }
        check_instance(&inst, None, &mut rng, 1e-6);
        let inertia = {
            let k = inst.kkt();
            let mut s = FaerLdlt::new();
            s.analyze(&k, None).unwrap();
            s.factor(&k).unwrap()
        };
        if inertia.negative > m {
            wrong += 1;
        }
    }
    assert!(
        wrong >= 3,
        "the test did not produce indefinite Hessian blocks"
    );
}

#[test]
fn exactly_singular_matrix_reports_zero_inertia() {
    // H = diag(1, 0, 1), J = [[1, 0, 0], [0, 0, 0]], delta_c = 0: variable 1 and
    // constraint 1 are exactly singular directions.
    let mut hess = SparsityPattern::new(3, 3);
    hess.push(0, 0);
    hess.push(2, 2);
    let mut jac = SparsityPattern::new(2, 3);
    jac.push(0, 0);
    jac.push(1, 2);
    let mut k = KktMatrix::new(&hess, &jac);
    k.fill(&[1.0, 1.0], &[1.0, 0.0], &[0.0, 0.0, 0.0], 0.0);
    let mut solver = FaerLdlt::new();
    solver.analyze(&k, None).unwrap();
    let inertia = solver.factor(&k).unwrap();
    assert!(inertia.zero > 0, "{inertia:?}");
    let mut rhs = vec![1.0; 5];
    assert!(matches!(
        solver.solve_in_place(&mut rhs, 1),
        Err(KktError::NotFactored)
    ));
    // Regularised, the same pattern factors with inertia (n, m, 0).
    k.fill(&[1.0, 1.0], &[1.0, 0.0], &[0.0, 1e-4, 0.0], 1e-8);
    let inertia = solver.factor(&k).unwrap();
    assert_eq!(
        inertia,
        Inertia {
            positive: 3,
            negative: 2,
            zero: 0
        }
    );
    // Non-finite values never panic and give zero inertia.
    k.fill(&[f64::NAN, 1.0], &[1.0, 0.0], &[0.0, 1e-4, 0.0], 1e-8);
    assert!(solver.factor(&k).unwrap().zero > 0);
}

#[test]
fn misuse_is_an_error() {
    let mut rng = StdRng::seed_from_u64(3);
    let inst = Instance::random(&mut rng, 4, 2, 0.5, 0.1);
    let k = inst.kkt();
    let mut solver = FaerLdlt::new();
    assert!(matches!(solver.factor(&k), Err(KktError::NotAnalyzed)));
    assert!(matches!(
        solver.analyze(&k, Some(&[0, 1, 2])),
        Err(KktError::BadOrdering {
            got: 3,
            expected: 6
        })
    ));
    assert!(matches!(
        solver.analyze(&k, Some(&[0, 1, 2, 3, 4, 4])),
        Err(KktError::BadOrdering { .. })
    ));
    solver.analyze(&k, None).unwrap();
    solver.factor(&k).unwrap();
    let mut rhs = vec![0.0; 5];
    assert!(matches!(
        solver.solve_in_place(&mut rhs, 1),
        Err(KktError::RhsLength { .. })
    ));
    let other = Instance::random(&mut rng, 5, 2, 0.5, 0.1).kkt();
    assert!(matches!(
        solver.factor(&other),
        Err(KktError::PatternMismatch { .. })
    ));
    // More right-hand sides than the scratch was sized for.
    let mut many = vec![1.0; 6 * 7];
    solver.solve_in_place(&mut many, 7).unwrap();
}

#[test]
fn kkt_matrix_assembly_and_multiply_match_dense() {
    let mut rng = StdRng::seed_from_u64(11);
    for &(n, m) in &[(1, 0), (3, 1), (10, 4), (25, 12)] {
        let inst = Instance::random(&mut rng, n, m, 0.3, 0.1);
        let k = inst.kkt();
        let dim = n + m;
        // Pattern invariants: sorted columns starting with the diagonal, lower triangle.
        for j in 0..dim {
            let rows = &k.row_idx[k.col_ptr[j]..k.col_ptr[j + 1]];
            assert_eq!(rows[0], j);
            assert!(rows.windows(2).all(|w| w[0] < w[1]));
            assert_eq!(k.diag_slot(j), k.col_ptr[j]);
        }
        // Lower triangle of the stored values equals the dense K.
        let dense = inst.dense(true);
        let mut from_k = DMatrix::zeros(dim, dim);
        for j in 0..dim {
            for p in k.col_ptr[j]..k.col_ptr[j + 1] {
                from_k[(k.row_idx[p], j)] = k.values[p];
            }
        }
        for j in 0..dim {
            for i in j..dim {
                assert!((from_k[(i, j)] - dense[(i, j)]).abs() < 1e-14);
            }
        }
        let x: Vec<f64> = (0..dim).map(|_| rng.random_range(-1.0..1.0)).collect();
        let xv = DVector::from_column_slice(&x);
        for with_dc in [true, false] {
            let mut y = vec![0.0; dim];
            k.multiply(&x, &mut y, with_dc);
            let yd = inst.dense(with_dc) * &xv;
            for i in 0..dim {
                assert!((y[i] - yd[i]).abs() < 1e-12, "with_dc={with_dc} row {i}");
            }
        }
    }
}
