//! Samples per second on one core: the ESKF with SHOE detection (fixed and adaptive threshold)
//! and the paper's filter with its gyro-norm detector, on a real PyShoe trial (tests/data)
//! repeated to 25 × 4,200 = 105,000 samples (8.75 min at 200 Hz); also the default
//! configuration pushed sample by sample through the online tracker, and with the offline RTS
//! smoother.
//!
//! `cargo bench -p ekf --bench throughput -- --warm-up-time 1 --measurement-time 3`

#![allow(clippy::unwrap_used)]

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use ekf::ImuSample;
use ekf::detect::Detector;
use ekf::track::{self, OnlineTracker, TrackConfig};
use nalgebra::Vector3;
use std::hint::black_box;

fn load() -> Vec<ImuSample> {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/2017-12-15-18-00-13.csv"
    );
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let mut one = Vec::new();
    for l in text.lines().filter(|l| !l.starts_with('#')).skip(1) {
        let v: Vec<f64> = l.split(',').filter_map(|c| c.parse().ok()).collect();
        if v.len() >= 7 {
            one.push(ImuSample::new(
                v[0],
                Vector3::new(v[1], v[2], v[3]),
                Vector3::new(v[4], v[5], v[6]),
            ));
        }
    }
    let span = one.last().map_or(0.0, |s| s.t) + 0.005;
    (0..25)
        .flat_map(|r| {
            one.iter().map(move |s| ImuSample {
                t: s.t + r as f64 * span,
                ..*s
            })
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let imu = load();
    assert!(!imu.is_empty(), "benchmark data missing");
    let mut g = c.benchmark_group("track");
    g.throughput(Throughput::Elements(imu.len() as u64));
    g.sample_size(10);
    let eskf_shoe = TrackConfig {
        detector: Detector::shoe_default(),
        ..TrackConfig::default()
    };
    g.bench_function("eskf_shoe_fixed", |b| {
        b.iter(|| track::track(black_box(&imu), &eskf_shoe).map(|t| t.states.len()))
    });
    let eskf_adaptive = TrackConfig::default();
    g.bench_function("eskf_shoe_adaptive_default", |b| {
        b.iter(|| track::track(black_box(&imu), &eskf_adaptive).map(|t| t.states.len()))
    });
    let paper = TrackConfig::paper();
    g.bench_function("paper_gyro_norm", |b| {
        b.iter(|| track::track(black_box(&imu), &paper).map(|t| t.states.len()))
    });
    g.bench_function("online_eskf_adaptive_default", |b| {
        b.iter(|| {
            let mut trk = OnlineTracker::new(&eskf_adaptive, 200.0).unwrap();
            let mut stance = 0usize;
            for s in black_box(&imu) {
                if let Some(st) = trk.push_sample(s).unwrap() {
                    stance += usize::from(st.stance);
                }
            }
            while let Some(st) = trk.finish().unwrap() {
                stance += usize::from(st.stance);
            }
            stance
        })
    });
    g.bench_function("eskf_adaptive_rts_smoothed", |b| {
        b.iter(|| track::track_smoothed(black_box(&imu), &eskf_adaptive).map(|t| t.states.len()))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
