//! Benchmarks: ellipsoid fit on 1 M samples, accelerometer fit on a 30-minute 640 Hz recording.
//! Run briefly: `cargo bench -p calib --bench fits -- --warm-up-time 1 --measurement-time 3`.

use calib::accel::{self, AccelOptions};
use calib::mag;
use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Matrix3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal, StandardNormal};

fn unit(r: &mut ChaCha8Rng) -> Vector3<f64> {
    Vector3::new(
        r.sample::<f64, _>(StandardNormal),
        r.sample(StandardNormal),
        r.sample(StandardNormal),
    )
    .normalize()
}

fn mag_cloud(n: usize) -> Vec<[f64; 3]> {
    let mut r = ChaCha8Rng::seed_from_u64(1);
    let s = Matrix3::new(1.1, 0.02, -0.01, 0.02, 0.95, 0.03, -0.01, 0.03, 1.02);
    let b = Vector3::new(20.0, -10.0, 35.0);
    let noise = Normal::new(0.0, 0.3).unwrap_or_else(|_| unreachable!());
    (0..n)
        .map(|_| {
            let m = s * (unit(&mut r) * 48.0 + b);
            [
                m.x + noise.sample(&mut r),
                m.y + noise.sample(&mut r),
                m.z + noise.sample(&mut r),
            ]
        })
        .collect()
}

/// 30 min at 640 Hz: 60 static poses of 20 s joined by 10 s of motion.
fn accel_recording() -> Vec<[f64; 3]> {
    let rate = 640.0;
    let mut r = ChaCha8Rng::seed_from_u64(2);
    let s = Matrix3::new(1.02, 0.0, 0.0, 0.01, 0.98, 0.0, -0.005, 0.008, 1.01);
    let b = Vector3::new(0.2, -0.1, 0.3);
    let noise = Normal::new(0.0, 0.01).unwrap_or_else(|_| unreachable!());
    let mut out = Vec::with_capacity(1_152_000);
    let mut dir = unit(&mut r);
    for _ in 0..60 {
        for _ in 0..(20.0 * rate) as usize {
            let m = s * (dir * 9.81 + b);
            out.push([
                m.x + noise.sample(&mut r),
                m.y + noise.sample(&mut r),
                m.z + noise.sample(&mut r),
            ]);
        }
        let next = unit(&mut r);
        for i in 0..(10.0 * rate) as usize {
            let u = i as f64 / (10.0 * rate);
            let d = (dir * (1.0 - u) + next * u).normalize() * 9.81
                + Vector3::new((30.0 * u).sin(), (40.0 * u).cos(), 0.0);
            let m = s * (d + b);
            out.push([
                m.x + noise.sample(&mut r),
                m.y + noise.sample(&mut r),
                m.z + noise.sample(&mut r),
            ]);
        }
        dir = next;
    }
    out
}

fn benches(c: &mut Criterion) {
    let cloud = mag_cloud(1_000_000);
    c.bench_function("mag fit_svd 1M samples", |b| {
        b.iter(|| mag::fit_svd(&cloud, None))
    });
    let small = mag_cloud(30_000);
    c.bench_function("mag fit_robust 30k samples", |b| {
        b.iter(|| mag::fit_robust(&small, None))
    });
    let acc = accel_recording();
    let opt = AccelOptions {
        gravity: 9.81,
        ..Default::default()
    };
    c.bench_function("accel calibrate 30 min @ 640 Hz", |b| {
        b.iter(|| accel::calibrate(&acc, 640.0, None, &opt))
    });
}

criterion_group! {
    name = fits;
    config = Criterion::default().sample_size(10);
    targets = benches
}
criterion_main!(fits);
