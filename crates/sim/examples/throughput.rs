//! Throughput of the whole chain (truth → sensors → firmware → channel → receiver → bytes) for a
//! static device, extrapolated to the 4 h / 640 Hz Allan run (9.2 M samples).
//!
//! `cargo run --release -p sim --example throughput -- [seconds]` (default 600 s simulated).

use std::time::Instant;

use nalgebra::Vector3;
use sim::clock::ReceiverClock;
use sim::device::{DeviceConfig, UnitParams, channel_rng, receiver_rng};
use sim::{Channel, ChannelConfig, Device, Receiver, Stimulus};

/// CPU time of this thread, s (Linux `/proc/thread-self/schedstat`), so that a loaded machine
/// does not inflate the figure; `None` elsewhere.
fn cpu_time_s() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = s.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let seconds: f64 = std::env::args()
        .nth(1)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(600.0);
    let params = UnitParams::draw(&DeviceConfig::default(), 1);
    let mut device = Device::new(&params, 1)?;
    let cfg = ChannelConfig {
        loss: 0.01,
        ber: 1e-5,
        ..ChannelConfig::default()
    };
    let mut channel = Channel::new(cfg, channel_rng(1));
    let sink = std::io::BufWriter::with_capacity(1 << 16, std::io::sink());
    let clock = ReceiverClock {
        ppm: 0.0,
        offset_us: 0.0,
    };
    let mut rx = Receiver::new(sink, clock, -60.0, 10, receiver_rng(1));
    let m = Vector3::new(0.0, 21.0, -43.0);
    let start = Instant::now();
    let cpu0 = cpu_time_s();
    let stats = sim::run::run(&mut device, &mut channel, &mut rx, seconds, |_, t| {
        Stimulus {
            t,
            m_b: m,
            ..Stimulus::default()
        }
    })?;
    let wall = start.elapsed().as_secs_f64();
    let el = match (cpu0, cpu_time_s()) {
        (Some(a), Some(b)) => b - a,
        _ => wall,
    };
    println!("wall {wall:.3} s, CPU {el:.3} s (figures below use CPU time)");
    let per = el / stats.samples as f64;
    println!(
        "{} samples ({} s simulated) in {el:.3} s: {:.1} ns/sample, {:.2} M samples/s; 4 h at 640 Hz (9.216 M) ≈ {:.2} s",
        stats.samples,
        seconds,
        per * 1e9,
        1e-6 / per,
        per * 9.216e6
    );
    println!("{:?}", stats);
    Ok(())
}
