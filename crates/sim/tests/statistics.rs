//! Statistics of the simulated sensors against the configured parameters, estimated
//! independently of the model code: noise density from the variance of first differences, bias
//! from the sample mean, scale factor from ± inputs. Fixed seeds; tolerances are 5 standard
//! errors derived from the sample size.

use embedded_hal::i2c::I2c;
use firmware_proto::ImuSample;
use nalgebra::Vector3;
use sim::device::{DeviceConfig, UnitParams, rng_for};
use sim::errors::InertialErrors;
use sim::sensors::itg3200::{self, Itg3200};
use sim::sensors::mma8451q::{self, Mma8451q};
use sim::sensors::{G0, Stimulus};

const FS: f64 = 640.0;
const N: usize = 100_000;

fn unit(seed: u64) -> UnitParams {
    UnitParams::draw(&DeviceConfig::default(), seed)
}

fn gyro(e: &InertialErrors, seed: u64) -> Itg3200 {
    let mut g = Itg3200::new(e.clone(), 1.0 / FS, 0.0, rng_for(seed, 100));
    g.write(itg3200::ADDRESS, &[itg3200::PWR_MGM, 0x01])
        .unwrap();
    g.write(itg3200::ADDRESS, &[itg3200::DLPF_FS, 0x19])
        .unwrap();
    g
}

fn accel(e: &InertialErrors, seed: u64) -> Mma8451q {
    let mut a = Mma8451q::new(e.clone(), 1.0 / FS, rng_for(seed, 101));
    a.write(mma8451q::ADDRESS, &[mma8451q::XYZ_DATA_CFG, 0x01])
        .unwrap();
    a.write(mma8451q::ADDRESS, &[mma8451q::CTRL_REG1, 0x05])
        .unwrap();
    a
}

/// `n` gyro samples in rad/s (nominal scale) with constant input.
fn gyro_series(g: &mut Itg3200, w: Vector3<f64>, temp_c: f64, n: usize) -> Vec<[f64; 3]> {
    (0..n)
        .map(|k| {
            g.set_stimulus(&Stimulus {
                t: k as f64 / FS,
                omega_b: w,
                temp_c,
                ..Stimulus::default()
            });
            let mut b = [0u8; 6];
            g.write_read(itg3200::ADDRESS, &[itg3200::GYRO_XOUT_H], &mut b)
                .unwrap();
            ImuSample {
                accel: [0; 6],
                gyro: b,
            }
            .gyro_raw()
            .map(firmware_proto::nominal::gyro_radps)
        })
        .collect()
}

fn accel_series(a: &mut Mma8451q, f: Vector3<f64>, n: usize) -> Vec<[f64; 3]> {
    (0..n)
        .map(|k| {
            a.set_stimulus(&Stimulus {
                t: k as f64 / FS,
                f_b: f,
                ..Stimulus::default()
            });
            let mut b = [0u8; 6];
            a.write_read(mma8451q::ADDRESS, &[mma8451q::OUT_X_MSB], &mut b)
                .unwrap();
            ImuSample {
                accel: b,
                gyro: [0; 6],
            }
            .accel_raw()
            .map(|r| firmware_proto::nominal::accel_mps2(r, 2048.0))
        })
        .collect()
}

fn mean(x: &[[f64; 3]], i: usize) -> f64 {
    x.iter().map(|v| v[i]).sum::<f64>() / x.len() as f64
}

/// White-noise density from the variance of first differences: var(Δ) = 2(σ_d² + q²/12),
/// σ_d = N·√fs; the slow bias processes contribute O(dt/Tc) and are neglected.
fn density_from_differences(x: &[[f64; 3]], i: usize, lsb: f64) -> f64 {
    let d: Vec<f64> = x.windows(2).map(|w| w[1][i] - w[0][i]).collect();
    let m = d.iter().sum::<f64>() / d.len() as f64;
    let var = d.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (d.len() - 1) as f64;
    ((var / 2.0 - lsb * lsb / 12.0) / FS).sqrt()
}

fn check_density(x: &[[f64; 3]], e: &InertialErrors, lsb: f64, what: &str) {
    // relative SE of a difference-variance estimate is √(3/n); of its square root half that
    let tol = 5.0 * 0.5 * (3.0 / x.len() as f64).sqrt();
    for i in 0..3 {
        let want = e.noise[i].white_density;
        let got = density_from_differences(x, i, lsb);
        assert!(
            (got / want - 1.0).abs() < tol,
            "{what} axis {i}: density {got:e} vs configured {want:e} (tol {tol})"
        );
    }
}

/// Standard error of a mean of `n` samples: white part plus the (slow) bias processes, whose
/// whole stationary standard deviation is taken because they barely average out.
fn mean_se(e: &InertialErrors, i: usize, n: usize) -> f64 {
    let p = &e.noise[i];
    let (_, poles) = p.pole_times();
    let white = p.white_density * FS.sqrt() / (n as f64).sqrt();
    (white * white + poles as f64 * p.pole_variance()).sqrt()
}

#[test]
fn gyro_noise_density_matches_table_iv_configuration() {
    let u = unit(11);
    let mut g = gyro(&u.gyro, 11);
    let x = gyro_series(&mut g, Vector3::zeros(), 25.0, N);
    check_density(&x, &u.gyro, (1.0 / 14.375f64).to_radians(), "gyro");
}

#[test]
fn accel_noise_density_matches_table_iv_configuration() {
    let u = unit(12);
    let mut a = accel(&u.accel, 12);
    let x = accel_series(&mut a, Vector3::new(0.0, 0.0, G0), N);
    check_density(&x, &u.accel, G0 / 2048.0, "accel");
}

#[test]
fn gyro_bias_and_temperature_drift_are_the_drawn_ones() {
    let u = unit(13);
    let n = 20_000;
    for temp in [25.0, 50.0] {
        let mut g = gyro(&u.gyro, 13);
        let x = gyro_series(&mut g, Vector3::zeros(), temp, n);
        let want = u.gyro.s_matrix() * u.gyro.offset(temp);
        for i in 0..3 {
            let tol = 5.0 * mean_se(&u.gyro, i, n) + 1e-4 * want[i].abs();
            assert!(
                (mean(&x, i) - want[i]).abs() < tol,
                "T {temp} axis {i}: {} vs {}",
                mean(&x, i),
                want[i]
            );
        }
    }
    // the drift is real: a 25 K step moves the offset by the cubic
    let d = u.gyro.offset(50.0) - u.gyro.offset(25.0);
    assert!(d.norm() > 1e-3, "{d}");
}

#[test]
fn gyro_scale_factors_and_misalignment_are_the_drawn_ones() {
    let u = unit(14);
    let n = 20_000;
    let w = 200f64.to_radians();
    for axis in 0..3 {
        let e = Vector3::from_fn(|r, _| if r == axis { w } else { 0.0 });
        let p = gyro_series(&mut gyro(&u.gyro, 14), e, 25.0, n);
        let m = gyro_series(&mut gyro(&u.gyro, 15), -e, 25.0, n);
        let s = u.gyro.s_matrix();
        for out in 0..3 {
            let got = (mean(&p, out) - mean(&m, out)) / (2.0 * w);
            let tol = 5.0 * 2f64.sqrt() * mean_se(&u.gyro, out, n) / (2.0 * w);
            assert!(
                (got - s[(out, axis)]).abs() < tol,
                "S[{out},{axis}] {got} vs {}",
                s[(out, axis)]
            );
        }
        assert!((s[(axis, axis)] - u.gyro.scale[axis]).abs() < 1e-12);
    }
}

#[test]
fn accel_bias_and_scale_are_the_drawn_ones() {
    let u = unit(16);
    let n = 20_000;
    for axis in 0..3 {
        let e = Vector3::from_fn(|r, _| if r == axis { G0 } else { 0.0 });
        let p = accel_series(&mut accel(&u.accel, 16), e, n);
        let m = accel_series(&mut accel(&u.accel, 17), -e, n);
        let s = u.accel.s_matrix();
        let sb = s * Vector3::from(u.accel.bias);
        let se = 5.0 * 2f64.sqrt() * mean_se(&u.accel, axis, n);
        let got_scale = (mean(&p, axis) - mean(&m, axis)) / (2.0 * G0);
        assert!(
            (got_scale - u.accel.scale[axis]).abs() < se / (2.0 * G0),
            "scale {axis}: {got_scale}"
        );
        let got_bias = (mean(&p, axis) + mean(&m, axis)) / 2.0;
        assert!(
            (got_bias - sb[axis]).abs() < se / 2.0,
            "bias {axis}: {got_bias} vs {}",
            sb[axis]
        );
    }
}

/// The paper's Table IV (micro-IMU column), typed in from the paper: gyroscope noise in
/// rad/s/√Hz and drift in rad/s, accelerometer noise in m/s²/√Hz and drift in m/s², x y z.
const TABLE_IV_GYRO_NOISE: [f64; 3] = [0.00012, 0.00009, 0.00008];
const TABLE_IV_GYRO_DRIFT: [f64; 3] = [0.00004, 0.00005, 0.00002];
const TABLE_IV_ACCEL_NOISE: [f64; 3] = [0.00150, 0.00110, 0.00205];
const TABLE_IV_ACCEL_DRIFT: [f64; 3] = [0.00017, 0.00014, 0.00011];

/// The density tests above compare with the configured values; this pins those to the paper,
/// for the shipped model and for every unit drawn from it (noise is not a per-unit spread).
#[test]
fn the_shipped_noise_and_drift_are_table_ivs() {
    let config = DeviceConfig::default();
    for seed in [1, 2, 3] {
        let u = UnitParams::draw(&config, seed);
        for i in 0..3 {
            assert_eq!(
                u.gyro.noise[i].white_density, TABLE_IV_GYRO_NOISE[i],
                "gyro noise {i}"
            );
            assert_eq!(
                u.gyro.noise[i].bias_instability, TABLE_IV_GYRO_DRIFT[i],
                "gyro drift {i}"
            );
            assert_eq!(
                u.accel.noise[i].white_density, TABLE_IV_ACCEL_NOISE[i],
                "accel noise {i}"
            );
            assert_eq!(
                u.accel.noise[i].bias_instability, TABLE_IV_ACCEL_DRIFT[i],
                "accel drift {i}"
            );
        }
    }
}
