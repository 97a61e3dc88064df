//! The ESKF's grouped covariance steps (`EskfConfig::cov_step_max_s`, default 1/160 s: four
//! samples at a time during swing at 640 Hz) and its spaced stance updates
//! (`EskfConfig::zupt_min_interval_s`, default 1/320 s: every other stance sample at 640 Hz) on
//! the firmware model's walk with the sensors' systematic errors set to zero (what calibration
//! gives): the trajectory must be the one of propagating the covariance and updating every
//! sample, to well below the walk's own errors. (With the
//! calibrated default run the two differed by 0.15 mm at most over 61.5 m. On uncalibrated
//! data, whose velocity error reaches m/s before each ZUPT, they differ by decimetres, within a
//! trajectory that is off by metres either way: docs/tracking.md.)

use ekf::ImuSample;
use ekf::eskf::EskfConfig;
use ekf::track::{Filter, TrackConfig, track};
use nalgebra::Vector3;
use sim::scenario::{Experiment, ScenarioFile, builtin};

fn walk() -> Vec<ImuSample> {
    let mut sets = ["channel.loss=0", "channel.ber=0"]
        .map(String::from)
        .to_vec();
    for k in [
        "accel.scale_sigma",
        "gyro.scale_sigma",
        "mag.scale_sigma",
        "accel.bias_sigma",
        "gyro.bias_sigma",
        "accel.misalignment_sigma_deg",
        "gyro.misalignment_sigma_deg",
        "gyro_temp_error_sigma_c",
        "mag.cross_sigma",
        "mag.hard_iron_sigma_ut",
    ] {
        sets.push(format!("device.{k}=0"));
    }
    let file = ScenarioFile::resolve(builtin("walk").unwrap(), "walk", &sets).unwrap();
    let exp = Experiment::new(file, "walk").unwrap();
    let (_, bytes) = exp.run(Vec::new(), |_, _| {}).unwrap();
    let rec = pipeline::decode_to_recording(&bytes, None).0;
    let t = rec.require("t").unwrap();
    let [ax, ay, az] = rec.require3(recording::columns::ACCEL).unwrap();
    let [gx, gy, gz] = rec.require3(recording::columns::GYRO).unwrap();
    (0..t.len())
        .map(|i| {
            ImuSample::new(
                t[i],
                Vector3::new(ax[i], ay[i], az[i]),
                Vector3::new(gx[i], gy[i], gz[i]),
            )
        })
        .collect()
}

fn with(cov_step_max_s: f64, zupt_min_interval_s: f64) -> TrackConfig {
    TrackConfig {
        filter: Filter::Eskf(EskfConfig {
            cov_step_max_s,
            zupt_min_interval_s,
            ..EskfConfig::default()
        }),
        ..TrackConfig::default()
    }
}

fn with_cov_step(cov_step_max_s: f64) -> TrackConfig {
    with(cov_step_max_s, EskfConfig::default().zupt_min_interval_s)
}

/// The largest distance between two tracks' positions, m.
fn worst(a: &ekf::track::Track, b: &ekf::track::Track) -> f64 {
    a.states
        .iter()
        .zip(&b.states)
        .map(|(x, y)| (x.pos - y.pos).norm())
        .fold(0.0, f64::max)
}

#[test]
fn grouped_covariance_steps_leave_the_walk_where_per_sample_steps_put_it() {
    let imu = walk();
    assert!(imu.len() > 30_000, "{} samples", imu.len());
    let grouped = track(&imu, &TrackConfig::default()).unwrap();
    let each = track(&imu, &with_cov_step(0.0)).unwrap();
    let swing = 1.0 - grouped.report.stance_fraction;
    assert!(swing > 0.3, "the walk must have swing to group: {swing}");
    let path: f64 = each
        .states
        .windows(2)
        .map(|w| (w[1].pos - w[0].pos).xy().norm())
        .sum();
    assert!(path > 50.0, "walked {path} m");
    let w = worst(&grouped, &each);
    // 0.14 mm when measured; a quarter of this walk's ARMSE-2D (2 mm). Groups of 0.05 s
    // (32 samples) differ by 1.4 mm.
    assert!(
        w < 0.5e-3,
        "positions differ by up to {w} m over {path:.1} m"
    );
    assert_eq!(grouped.stance, each.stance, "the detector does not see P");
}

#[test]
fn zupts_on_every_other_stance_sample_leave_the_walk_where_every_sample_puts_them() {
    // The default at 640 Hz: a ZUPT at most every 1/320 s (every other stance sample), and
    // grouped covariance steps; against both on every sample. 1.4 mm when measured, which is
    // below the calibrated walk's own ARMSE-2D (5 mm, benches/tracking_eval.sh sim, unchanged
    // by either); a ZUPT on every fourth stance sample differs by 4.1 mm.
    let imu = walk();
    let default = track(&imu, &TrackConfig::default()).unwrap();
    let every = track(&imu, &with(0.0, 0.0)).unwrap();
    let w = worst(&default, &every);
    assert!(w < 2.5e-3, "positions differ by up to {w} m");
    assert_eq!(
        default.stance, every.stance,
        "the detector does not see the filter"
    );
}
