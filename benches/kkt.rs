//! KKT factor + solve at the stage shape of the arm DOC (6 variables and 4 dynamics rows
//! per stage), N = 25 .. 400, for the envelope LDL^T in the stage ordering and in RCM
//! order. Run with `cargo bench --bench kkt`; the numbers are only comparable within one
//! run on one machine.

#[path = "common/stage_kkt.rs"]
mod stage_kkt;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use rioc::kkt::{BandedLdlt, KktMatrix, KktSolver};
use std::hint::black_box;
use std::time::Duration;

const STAGES: [usize; 5] = [25, 50, 100, 200, 400];

fn factor_solve(solver: &mut dyn KktSolver, k: &KktMatrix, rhs: &mut [f64]) {
    let inertia = solver.factor(k).expect("factor");
    assert_eq!(inertia.zero, 0);
    solver.solve_in_place(rhs, 1).expect("solve");
}

fn bench_backend(
    c: &mut Criterion,
    group_name: &str,
    make: fn() -> Box<dyn KktSolver>,
    use_stage_order: bool,
) {
    let mut group = c.benchmark_group(group_name);
    group
        .sample_size(30)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(1));
    for &n in &STAGES {
        let (k, ord) = stage_kkt::stage_kkt(n, 42, 1e-8);
        let mut solver = make();
        solver
            .analyze(&k, use_stage_order.then_some(ord.as_slice()))
            .expect("analyze");
        let rhs0: Vec<f64> = (0..k.dim()).map(|i| (i as f64 * 0.37).sin()).collect();
        let mut rhs = rhs0.clone();
        group.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| {
                rhs.copy_from_slice(&rhs0);
                factor_solve(solver.as_mut(), black_box(&k), &mut rhs);
                black_box(&rhs);
            })
        });
    }
    group.finish();
}

fn kkt(c: &mut Criterion) {
    bench_backend(
        c,
        "banded_stage_order",
        || Box::new(BandedLdlt::new()),
        true,
    );
    bench_backend(c, "banded_rcm", || Box::new(BandedLdlt::new()), false);
}

criterion_group!(benches, kkt);
criterion_main!(benches);
