//! Where the time of an overlapping ADEV over 4.9 M samples (4 h at 340 Hz, octave grid) goes:
//! the rate → phase conversion, and the all-τ pass with the runtime-selected kernels and with
//! baseline (SSE2) kernels. The side-by-side comparison with allantools is
//! `benches/allan_vs_allantools.sh`.
//!
//! `cargo bench -p allan --bench oadev -- --warm-up-time 1 --measurement-time 3`

use allan::estimators::oadev_variances_with;
use allan::{Phase, Simd};
use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};

const N: usize = 4_896_000;
const RATE: f64 = 340.0;

/// White rate noise plus a rate random walk, as in the script's data set.
fn rate_series() -> Vec<f64> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let mut walk = 0.0;
    let mut y = Vec::with_capacity(N + 1);
    for _ in 0..N {
        let w: f64 = StandardNormal.sample(&mut rng);
        let r: f64 = StandardNormal.sample(&mut rng);
        walk += 1e-6 * (1.0 / RATE).sqrt() * r;
        y.push(0.01 + 1.2e-4 * RATE.sqrt() * w + walk);
    }
    y
}

fn bench(c: &mut Criterion) {
    let y = rate_series();
    let mut g = c.benchmark_group("oadev_4.9M");
    g.sample_size(10);
    g.bench_function("phase_from_rate", |b| {
        b.iter_batched(
            || {
                let mut v = Vec::with_capacity(N + 1);
                v.extend_from_slice(&y);
                v
            },
            |v| Phase::from_rate_vec(v, 1.0 / RATE),
            BatchSize::LargeInput,
        )
    });
    let phase = match Phase::from_rate_vec(y, 1.0 / RATE) {
        Ok(p) => p,
        Err(e) => panic!("{e}"),
    };
    let octave: Vec<usize> = std::iter::successors(Some(1usize), |m| Some(m * 2))
        .take_while(|&m| m <= (phase.len() - 1) / 4)
        .collect();
    for simd in [Simd::Auto, Simd::Baseline] {
        g.bench_function(format!("octave_{}", simd.resolved_name()), |b| {
            b.iter(|| oadev_variances_with(&phase, &octave, simd, &mut |_, _| {}))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
