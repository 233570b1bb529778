//! Mesh building speed. Target: a standard mesh of 8-incision RK in under 0.2 s on a 2-core machine.
//! Run: cargo bench --bench mesh

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

use keratoplan_core::cornea::Eye;
use keratoplan_core::mesh::{ElementOrder, MeshOptions, Resolution, build};
use keratoplan_core::plan::Preset;

fn benches(c: &mut Criterion) {
    let eye = Eye::default_eye();
    let rk8 = Preset::Rk8.plan();
    for (label, resolution, order) in [
        ("RK8 standard quadratic", Resolution::Standard, ElementOrder::Quadratic),
        ("RK8 standard linear", Resolution::Standard, ElementOrder::Linear),
        ("RK8 preview linear", Resolution::Preview, ElementOrder::Linear),
        ("RK8 fine quadratic", Resolution::Fine, ElementOrder::Quadratic),
    ] {
        let options = MeshOptions::new(resolution, order);
        let q = build(&eye, &rk8, &options).expect("mesh").quality();
        eprintln!("{label}: {} elements, {} nodes, {} unknowns", q.elements, q.nodes, q.unknowns);
        c.bench_function(label, |b| b.iter(|| build(black_box(&eye), black_box(&rk8), &options)));
    }
}

criterion_group! {
    name = mesh;
    config = Criterion::default().sample_size(20);
    targets = benches
}
criterion_main!(mesh);
