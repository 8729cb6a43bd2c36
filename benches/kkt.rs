//! KKT factor + solve of the arm DOC at N = 25 .. 400 (values from a perturbed initial
//! point, random multipliers and barrier diagonal, delta_c = 1e-8), for faer's LDL^T with
//! AMD, faer in the problem's stage ordering, and the envelope LDL^T in that ordering;
//! plus the envelope LDL^T on the synthetic stage KKT of `common/stage_kkt.rs`.
//! Run with `cargo bench --bench kkt`; the numbers are only comparable within one run.

#[path = "common/stage_kkt.rs"]
mod stage_kkt;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rioc::arm::{ArmConfig, ArmDoc, DocSpec};
use rioc::kkt::{BandedLdlt, FaerLdlt, KktMatrix, KktSolver};
use rioc::nlp::Nlp;
use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

const NODES: [usize; 5] = [25, 50, 100, 200, 400];

/// The arm DOC's KKT matrix at a perturbed initial point, with its stage ordering.
fn arm_kkt(nodes: usize) -> (KktMatrix, Vec<usize>) {
    let cfg = ArmConfig::load(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/config/arm.yaml"
    )))
    .expect("config/arm.yaml");
    let spec = DocSpec {
        nodes,
        ..DocSpec::default()
    };
    let doc = ArmDoc::new(&cfg, &spec).expect("default DOC");
    let (n, m) = (doc.num_variables(), doc.num_constraints());
    let (hp, jp) = (doc.hessian_pattern(), doc.jacobian_pattern());
    let mut rng = StdRng::seed_from_u64(nodes as u64);
    let mut x = vec![0.0; n];
    doc.initial_point(&mut x);
    x.iter_mut().for_each(|v| *v += rng.random_range(-0.1..0.1));
    let lambda: Vec<f64> = (0..m).map(|_| rng.random_range(-1.0..1.0)).collect();
    let mut hv = vec![0.0; hp.nnz()];
    doc.eval_hessian(&x, 1.0, &lambda, &mut hv);
    let mut jv = vec![0.0; jp.nnz()];
    doc.eval_jacobian(&x, &mut jv);
    let sigma: Vec<f64> = (0..n)
        .map(|_| 10f64.powf(rng.random_range(-2.0..4.0)))
        .collect();
    let mut k = KktMatrix::new(&hp, &jp);
    k.fill(&hv, &jv, &sigma, 1e-8);
    (k, doc.kkt_ordering().expect("stage ordering"))
}

fn bench_case(
    c: &mut Criterion,
    group_name: &str,
    make: fn() -> Box<dyn KktSolver>,
    use_order: bool,
    build: fn(usize) -> (KktMatrix, Vec<usize>),
) {
    let mut group = c.benchmark_group(group_name);
    group
        .sample_size(30)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(1));
    for &nodes in &NODES {
        let (k, ord) = build(nodes);
        let mut solver = make();
        solver
            .analyze(&k, use_order.then_some(ord.as_slice()))
            .expect("analyze");
        let rhs0: Vec<f64> = (0..k.dim()).map(|i| (i as f64 * 0.37).sin()).collect();
        let mut rhs = rhs0.clone();
        group.bench_with_input(BenchmarkId::from_parameter(nodes), &nodes, |b, _| {
            b.iter(|| {
                rhs.copy_from_slice(&rhs0);
                let inertia = solver.factor(black_box(&k)).expect("factor");
                assert_eq!(inertia.zero, 0);
                solver.solve_in_place(&mut rhs, 1).expect("solve");
                black_box(&rhs);
            })
        });
    }
    group.finish();
}

fn kkt(c: &mut Criterion) {
    let synthetic = |n| stage_kkt::stage_kkt(n, 42, 1e-8);
    bench_case(
        c,
        "arm/banded_stage",
        || Box::new(BandedLdlt::new()),
        true,
        arm_kkt,
    );
    bench_case(
        c,
        "arm/faer_stage",
        || Box::new(FaerLdlt::new()),
        true,
        arm_kkt,
    );
    bench_case(
        c,
        "arm/faer_amd",
        || Box::new(FaerLdlt::new()),
        false,
        arm_kkt,
    );
    bench_case(
        c,
        "synthetic/banded_stage",
        || Box::new(BandedLdlt::new()),
        true,
        synthetic,
    );
}

criterion_group!(benches, kkt);
criterion_main!(benches);
