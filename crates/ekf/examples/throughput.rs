//! Runs one tracker configuration over a PyShoe trial (tests/data) repeated to ≈ 1 M samples,
//! for profiling and for CPU-time throughput on a loaded machine:
//!
//! ```text
//! cargo build --release -p ekf --example throughput
//! perf stat -e task-clock target/release/examples/throughput eskf-shoe   # samples / task-clock
//! ```
//! An optional second argument sets the repetitions (default 250 × 4,200 samples).
//! Configurations: `eskf-shoe`, `eskf-adaptive`, `paper`, `online` (default ESKF + adaptive,
//! pushed sample by sample), `online-640` (the same on the trial's samples taken as 640 Hz, the
//! daemon's rate), `online-640-every` (that with the covariance propagated every sample,
//! `cov_step_max_s` 0), `smooth` (ESKF + adaptive + RTS smoother). For instruction counts that
//! do not depend on the machine's load: `valgrind --tool=callgrind … online-640 20`.

#![allow(clippy::unwrap_used)]

use ekf::ImuSample;
use ekf::detect::Detector;
use ekf::track::{self, OnlineTracker, TrackConfig};
use nalgebra::Vector3;
use std::hint::black_box;

fn load(reps: usize) -> Vec<ImuSample> {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/2017-12-15-18-00-13.csv"
    );
    let text = std::fs::read_to_string(path).unwrap();
    let mut one = Vec::new();
    for l in text.lines().filter(|l| !l.starts_with('#')).skip(1) {
        let v: Vec<f64> = l.split(',').filter_map(|c| c.parse().ok()).collect();
        one.push(ImuSample::new(
            v[0],
            Vector3::new(v[1], v[2], v[3]),
            Vector3::new(v[4], v[5], v[6]),
        ));
    }
    let span = one.last().map_or(0.0, |s| s.t) + 0.005;
    (0..reps)
        .flat_map(|r| {
            one.iter().map(move |s| ImuSample {
                t: s.t + r as f64 * span,
                ..*s
            })
        })
        .collect()
}

fn main() {
    let which = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "eskf-shoe".into());
    let reps = std::env::args()
        .nth(2)
        .and_then(|r| r.parse().ok())
        .unwrap_or(250);
    let imu = load(reps);
    let cfg = match which.as_str() {
        "eskf-shoe" => TrackConfig {
            detector: Detector::shoe_default(),
            ..TrackConfig::default()
        },
        "paper" => TrackConfig::paper(),
        "online-640-every" => TrackConfig {
            filter: ekf::track::Filter::Eskf(ekf::eskf::EskfConfig {
                cov_step_max_s: 0.0,
                ..ekf::eskf::EskfConfig::default()
            }),
            ..TrackConfig::default()
        },
        _ => TrackConfig::default(),
    };
    let rate = if which.starts_with("online-640") {
        640.0
    } else {
        200.0
    };
    // Times scaled so that the trial's samples come at `rate`.
    let imu: Vec<ImuSample> = imu
        .iter()
        .map(|s| ImuSample {
            t: s.t * 200.0 / rate,
            ..*s
        })
        .collect();
    let t0 = std::time::Instant::now();
    let n = match which.as_str() {
        "online" | "online-640" | "online-640-every" => {
            let mut trk = OnlineTracker::new(&cfg, rate).unwrap();
            let mut n = 0usize;
            for s in &imu {
                if let Some(st) = trk.push_sample(black_box(s)).unwrap() {
                    n += usize::from(black_box(st).stance);
                }
            }
            while trk.finish().unwrap().is_some() {}
            n
        }
        "smooth" => track::track_smoothed(&imu[..imu.len() / 10], &cfg)
            .unwrap()
            .states
            .len(),
        _ => track::track(black_box(&imu), &cfg).unwrap().states.len(),
    };
    let el = t0.elapsed().as_secs_f64();
    let samples = if which == "smooth" {
        imu.len() / 10
    } else {
        imu.len()
    };
    println!(
        "{which}: {samples} samples in {el:.3} s wall = {:.0} samples/s ({n})",
        samples as f64 / el
    );
}
