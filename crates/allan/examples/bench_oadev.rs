//! Benchmark driver for `benches/allan_vs_allantools.sh`: reads N little-endian f64 rate samples
//! from a raw file, computes overlapping ADEV on the octave grid (m = 2^k up to N/4, as allantools'
//! `taus="octave"` within Stable32's stop ratio) and prints one JSON object with the wall time of
//! the computation (phase conversion included, file reading excluded) and the results.
//!
//! `--baseline` restricts the kernels to baseline x86-64 codegen (SSE2), i.e. what a CPU without
//! AVX2/FMA runs; by default the fastest supported kernels are picked at run time.
//!
//! Usage: `bench_oadev FILE.f64 RATE_HZ [REPEATS] [--m 1,2,4,...] [--baseline]`

use std::io::Read;
use std::time::Instant;

use allan::{Deviation, Phase, Simd};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 3 {
        return Err("usage: bench_oadev FILE.f64 RATE_HZ [REPEATS] [--m 1,2,4]".into());
    }
    let path = &args[1];
    let rate: f64 = args[2].parse()?;
    let repeats: usize = args.get(3).map_or(Ok(1), |s| s.parse())?;
    let explicit: Option<Vec<usize>> = args
        .iter()
        .position(|a| a == "--m")
        .and_then(|i| args.get(i + 1))
        .map(|s| s.split(',').map(str::parse).collect::<Result<_, _>>())
        .transpose()?;
    let simd = if args.iter().any(|a| a == "--baseline") {
        Simd::Baseline
    } else {
        Simd::Auto
    };
    let mut best = f64::INFINITY;
    let mut out = Vec::new();
    let mut phase_seconds = f64::INFINITY;
    for _ in 0..repeats {
        // Each repeat reads the file again (not timed) instead of cloning, so that the peak
        // memory is one input array.
        let y = read_f64(path)?;
        let t = Instant::now();
        let phase = Phase::from_rate_vec(y, 1.0 / rate)?;
        let t_phase = t.elapsed().as_secs_f64();
        let ms: Vec<usize> = explicit.clone().unwrap_or_else(|| {
            std::iter::successors(Some(1usize), |m| Some(m * 2))
                .take_while(|&m| m <= (phase.len() - 1) / 4)
                .collect()
        });
        out = allan::analysis::deviations_with(&phase, Deviation::Oadev, &ms, simd);
        let total = t.elapsed().as_secs_f64();
        if total < best {
            best = total;
            phase_seconds = t_phase;
        }
    }
    let taus: Vec<String> = out
        .iter()
        .map(|(m, _, _)| format!("{}", *m as f64 / rate))
        .collect();
    let ns: Vec<String> = out.iter().map(|(_, n, _)| n.to_string()).collect();
    let devs: Vec<String> = out.iter().map(|(_, _, d)| format!("{d:.17e}")).collect();
    println!(
        "{{\"seconds\": {best}, \"phase_seconds\": {phase_seconds}, \"simd\": \"{}\", \"taus\": [{}], \"ns\": [{}], \"devs\": [{}]}}",
        simd.resolved_name(),
        taus.join(","),
        ns.join(","),
        devs.join(",")
    );
    Ok(())
}

/// Reads little-endian f64 values straight into a buffer of capacity N + 1 (the phase needs one
/// more point), without an intermediate byte copy of the whole file.
fn read_f64(path: &str) -> Result<Vec<f64>, Box<dyn std::error::Error>> {
    let mut file = std::fs::File::open(path)?;
    let len = file.metadata()?.len() as usize / 8;
    let mut y: Vec<f64> = Vec::with_capacity(len + 1);
    let mut buf = vec![0u8; 1 << 16];
    let mut carry = Vec::new();
    loop {
        let n = file.read(&mut buf)?;
        if n == 0 {
            break;
        }
        carry.extend_from_slice(&buf[..n]);
        let whole = carry.len() / 8 * 8;
        for c in carry[..whole].chunks_exact(8) {
            y.push(f64::from_le_bytes(c.try_into()?));
        }
        carry.drain(..whole);
    }
    Ok(y)
}
