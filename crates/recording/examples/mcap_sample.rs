//! Writes a small MCAP recording with known content, for readers outside Rust to check
//! (`tests/python/test_mcap_read.py` reads it with the PyPI `mcap` + `mcap-ros2-support`).
//!
//! Usage: `cargo run -p recording --example mcap_sample -- OUT.mcap [--kill]`
//! With `--kill` the writer is abandoned without `finish()` after a flush, as after `kill -9`.
//!
//! Content (device 7, 10 s from t0 = 1.7e9 s): 1600 `/usb/raw` messages at 160 Hz, message k
//! holds bytes `[k mod 256, (k / 256) mod 256, 0xA5]`; 6400 `/imu/7/imu` at 640 Hz, sample i has
//! angular_velocity = (0.001 i, -0.5, 0.25) rad/s and linear_acceleration = (0, 0, 9.81) m/s²,
//! sequence = (i / 4) mod 256; 100 `/imu/7/mag` at 10 Hz, field (20, 0, -40) µT in tesla; 100
//! `/imu/7/temperature` (25 + 0.01 j °C); 40 `/imu/7/pose` at 4 Hz, x = 0.1 j m; 10
//! `/link/stats` JSON at 1 Hz.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::{Duration, SystemTime};

use recording::mcap::{Recorder, RecorderOptions, SessionInfo, TempSensor, ros2};

const T0: u64 = 1_700_000_000_000_000_000;

fn header(t: u64) -> ros2::Header {
    ros2::Header {
        stamp: ros2::Time::from_ns(t),
        frame_id: "imu_7".into(),
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let out = PathBuf::from(args.next().ok_or("usage: mcap_sample OUT.mcap [--kill]")?);
    let kill = args.next().as_deref() == Some("--kill");
    let session = SessionInfo {
        start: SystemTime::UNIX_EPOCH + Duration::from_nanos(T0),
        host: "sample".into(),
        software: format!("mcap_sample {}", env!("CARGO_PKG_VERSION")),
        source: "example".into(),
        extra: BTreeMap::new(),
    };
    let mut rec = Recorder::create(&out, &session, RecorderOptions::default())?;
    rec.write_device_info(7, BTreeMap::from([("firmware_version".into(), "1".into())]))?;
    rec.write_calibration("# sample\n[gyro]\nbias_radps = [0.0, 0.0, 0.0]\n", None)?;
    for k in 0..1600u64 {
        let t = T0 + k * 6_250_000;
        rec.write_raw(t, &[(k % 256) as u8, ((k / 256) % 256) as u8, 0xA5])?;
        for j in 0..4u64 {
            let i = 4 * k + j;
            let ts = T0 + i * 1_562_500;
            let msg = ros2::Imu::without_orientation(
                header(ts),
                [0.001 * i as f64, -0.5, 0.25],
                [0.0, 0.0, 9.81],
            );
            rec.write_imu(7, t, (k % 256) as u32, &msg)?;
        }
        if k % 16 == 0 {
            let j = k / 16;
            rec.write_mag(
                7,
                t,
                (k % 256) as u32,
                &ros2::MagneticField {
                    header: header(t),
                    magnetic_field: [20e-6, 0.0, -40e-6].into(),
                    magnetic_field_covariance: [0.0; 9],
                },
            )?;
            rec.write_temperature(
                7,
                TempSensor::Mcu,
                t,
                (k % 256) as u32,
                &ros2::Temperature {
                    header: header(t),
                    temperature: 25.0 + 0.01 * j as f64,
                    variance: 0.0,
                },
            )?;
        }
        if k % 40 == 0 {
            let j = k / 40;
            rec.write_pose(
                7,
                t,
                j as u32,
                &ros2::PoseStamped {
                    header: ros2::Header {
                        stamp: ros2::Time::from_ns(t),
                        frame_id: "world".into(),
                    },
                    pose: ros2::Pose {
                        position: ros2::Point {
                            x: 0.1 * j as f64,
                            y: 0.0,
                            z: 0.0,
                        },
                        orientation: ros2::Quaternion::default(),
                    },
                },
            )?;
        }
        if k % 160 == 0 {
            rec.write_link_stats(
                t,
                &BTreeMap::from([("packets_received", k), ("packets_lost", 0)]),
            )?;
        }
    }
    if kill {
        rec.flush()?;
        std::mem::forget(rec);
    } else {
        rec.finish()?;
    }
    Ok(())
}
