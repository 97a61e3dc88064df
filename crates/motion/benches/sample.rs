//! Cost of one `sample(t)` per scenario (the simulator calls it 9.2 M times for 4 h at 640 Hz).

use criterion::{Criterion, criterion_group, criterion_main};
use motion::ScenarioConfig;
use std::hint::black_box;

fn bench_sample(c: &mut Criterion) {
    let mut group = c.benchmark_group("sample");
    for name in ScenarioConfig::NAMES {
        let Ok(cfg) = ScenarioConfig::default_for(name) else {
            continue;
        };
        let Ok(m) = cfg.build(1) else { continue };
        let dt = 1.0 / 640.0;
        let n = (m.duration_s() / dt) as u64;
        let mut i = 0u64;
        group.bench_function(name, |b| {
            b.iter(|| {
                // Walk through the whole scenario so that every segment kind is measured.
                i = (i + 7919) % n.max(1);
                black_box(m.sample(black_box(i as f64 * dt)))
            })
        });
    }
    group.finish();
}

criterion_group! {
    name = benches;
    // No HTML plots: criterion's plotters backend needs system fonts, which CI machines may lack.
    config = Criterion::default().without_plots();
    targets = bench_sample
}
criterion_main!(benches);
