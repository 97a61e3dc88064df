//! Compare the simulated gyro's Allan deviation with the configured noise model (white +
//! flicker-approximated bias instability + quantisation), using a plain non-overlapping Allan
//! estimator written here (independent of the `allan` crate and of the model code).
//!
//! `cargo run --release -p sim --example allan_check -- [hours]` (default 2 h at 640 Hz).

use embedded_hal::i2c::I2c;
use firmware_proto::ImuSample;
use sim::device::{DeviceConfig, UnitParams, rng_for};
use sim::sensors::Stimulus;
use sim::sensors::itg3200::{self, Itg3200};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let hours: f64 = std::env::args()
        .nth(1)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(2.0);
    let fs = 640.0;
    let n = (hours * 3600.0 * fs) as usize;
    let u = UnitParams::draw(&DeviceConfig::default(), 3);
    let mut g = Itg3200::new(u.gyro.clone(), 1.0 / fs, 0.0, rng_for(3, 200));
    g.write(itg3200::ADDRESS, &[itg3200::PWR_MGM, 0x01])?;
    let mut x = [
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    ];
    for k in 0..n {
        g.set_stimulus(&Stimulus {
            t: k as f64 / fs,
            ..Stimulus::default()
        });
        let mut b = [0u8; 6];
        g.write_read(itg3200::ADDRESS, &[itg3200::GYRO_XOUT_H], &mut b)?;
        let w = ImuSample {
            accel: [0; 6],
            gyro: b,
        }
        .gyro_raw()
        .map(firmware_proto::nominal::gyro_radps);
        for i in 0..3 {
            x[i].push(w[i]);
        }
    }
    let q = (1.0f64 / 14.375).to_radians();
    println!("tau_s  axis  simulated_adev  model_adev  ratio");
    for &tau in &[0.01, 0.1, 1.0, 10.0, 100.0, 300.0, 1000.0] {
        let m = (tau * fs) as usize;
        for (i, xi) in x.iter().enumerate() {
            let avg: Vec<f64> = xi
                .chunks_exact(m)
                .map(|c| c.iter().sum::<f64>() / m as f64)
                .collect();
            if avg.len() < 8 {
                continue;
            }
            let av = avg.windows(2).map(|w| (w[1] - w[0]).powi(2)).sum::<f64>()
                / (2.0 * (avg.len() - 1) as f64);
            // quantisation of a well-dithered signal: white with variance q²/12 per sample
            let model = u.gyro.noise[i].allan_variance(tau) + q * q / 12.0 / (tau * fs);
            let (a, b) = (av.sqrt(), model.sqrt());
            println!(
                "{tau:>7} {i} {a:.3e} {b:.3e} {:.3}  (clusters {})",
                a / b,
                avg.len()
            );
        }
    }
    Ok(())
}
