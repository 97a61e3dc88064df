//! Samples per second on one core: the ESKF with SHOE detection (fixed and adaptive threshold)
//! and the paper's filter with its gyro-norm detector, on a real PyShoe trial (tests/data)
//! repeated to 25 × 4,200 = 105,000 samples (8.75 min at 200 Hz); also the default
//! configuration pushed sample by sample through the online tracker, and with the offline RTS
//! smoother. The `daemon` group is the daemon's tracking load: the same trial relabelled to
//! 640 Hz, pushed 4 samples (one radio packet) at a time through one tracker, or round-robin
//! through 1000 trackers (one per device, as the daemon at its load goal), where each
//! tracker's state has left the cache by its next packet, without and with the daemon's
//! prefetch of the next trackers.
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

/// The trial as if sampled at 640 Hz (times scaled), one `rounds`-long stretch per device.
fn at_640hz(imu: &[ImuSample], n: usize) -> Vec<ImuSample> {
    let t0 = imu[0].t;
    imu.iter()
        .take(n)
        .map(|s| ImuSample {
            t: (s.t - t0) * 200.0 / 640.0,
            ..*s
        })
        .collect()
}

fn bench_daemon(c: &mut Criterion) {
    let imu = at_640hz(&load(), usize::MAX);
    let cfg = TrackConfig::default();
    let mut g = c.benchmark_group("daemon");
    g.sample_size(10);
    // `prefetched`: as the daemon does, the next device's tracker is prefetched (and the one
    // after's head) while the current device's packet is pushed.
    for (devices, prefetched) in [(1usize, false), (1000, false), (1000, true)] {
        // Warm trackers (past their alignment and look-ahead), then one second of 640 Hz for
        // every device, packet by packet, devices interleaved.
        let mut trk: Vec<_> = (0..devices)
            .map(|_| OnlineTracker::new(&cfg, 640.0).unwrap())
            .collect();
        for t in &mut trk {
            for s in &imu[..640] {
                t.push_sample(s).unwrap();
            }
        }
        let mut next = 640;
        g.throughput(Throughput::Elements((devices * 640) as u64));
        let name = if prefetched {
            format!("online_640hz_{devices}_devices_prefetched")
        } else {
            format!("online_640hz_{devices}_devices")
        };
        g.bench_function(name, |b| {
            b.iter(|| {
                let mut stance = 0usize;
                for _ in 0..160 {
                    if next + 4 > imu.len() {
                        // Start over with a time step back in place: re-create, re-warm.
                        for t in trk.iter_mut() {
                            *t = OnlineTracker::new(&cfg, 640.0).unwrap();
                            for s in &imu[..640] {
                                t.push_sample(s).unwrap();
                            }
                        }
                        next = 640;
                    }
                    for i in 0..trk.len() {
                        if prefetched {
                            if let Some(t) = trk.get(i + 2) {
                                t.prefetch_head();
                            }
                            if let Some(t) = trk.get(i + 1) {
                                t.prefetch();
                            }
                        }
                        for s in &imu[next..next + 4] {
                            if let Some(st) = trk[i].push_sample(black_box(s)).unwrap() {
                                stance += usize::from(st.stance);
                            }
                        }
                    }
                    next += 4;
                }
                stance
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench, bench_daemon);
criterion_main!(benches);
