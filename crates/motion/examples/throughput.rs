//! Samples every default scenario at 640 Hz through `sample_grid` and reports wall time and the
//! thread's on-CPU time (from `/proc/thread-self/schedstat`, Linux), which stays meaningful on a
//! loaded machine where criterion's wall-clock figures are inflated.
//!
//! `cargo run --release -p motion --example throughput`

use motion::{ScenarioConfig, sample_grid};
use std::hint::black_box;
use std::time::Instant;

fn cpu_ns() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    s.split_whitespace().next()?.parse().ok()
}

fn main() {
    for name in ScenarioConfig::NAMES {
        let Ok(m) = ScenarioConfig::default_for(name).and_then(|c| c.build(1)) else {
            continue;
        };
        let (wall, cpu0) = (Instant::now(), cpu_ns());
        let mut n = 0u64;
        let mut acc = 0.0;
        for s in sample_grid(m.as_ref(), 640.0) {
            acc += s.f_b.x + s.pos.z;
            n += 1;
        }
        black_box(acc);
        let wall = wall.elapsed().as_secs_f64();
        let cpu = cpu_ns().zip(cpu0).map(|(b, a)| (b - a) * 1e-9);
        println!(
            "{name:16} {n:9} samples  wall {:7.3} s ({:6.1} ns/sample)  cpu {}",
            wall,
            wall * 1e9 / n as f64,
            cpu.map_or("n/a".into(), |c| format!(
                "{c:7.3} s ({:6.1} ns/sample)",
                c * 1e9 / n as f64
            ))
        );
    }
}
