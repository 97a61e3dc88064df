//! Throughput of the MCAP recorder: the daemon's per-device load (160 raw USB reads + 640 ROS 2
//! `Imu` messages per second, mag/temperature at 10 Hz) written to a real file in a temporary
//! directory with the default options (128 KiB zstd chunks, flush every second of log time).
//!
//! The `thousand_devices_1s` case is the daemon's load goal: one second of 1000 devices
//! interleaved packet by packet (5 receivers, a raw read per receiver and millisecond, IMU
//! messages encoded from values as the daemon does, every 10th sample a pose).
//!
//! `cargo bench -p recording --bench mcap_write -- --warm-up-time 1 --measurement-time 3`
//! Criterion reports elements/s = messages/s.

use std::collections::BTreeMap;
use std::hint::black_box;
use std::time::{Duration, SystemTime};

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use recording::mcap::{Recorder, RecorderOptions, SessionInfo, TempSensor, ros2};

const T0: u64 = 1_700_000_000_000_000_000;
/// One second of one device: 160 raw + 640 IMU + 10 mag + 10 temperature.
const PER_SECOND: u64 = 160 + 640 + 10 + 10;

fn session() -> SessionInfo {
    SessionInfo {
        start: SystemTime::UNIX_EPOCH + Duration::from_nanos(T0),
        host: "bench".into(),
        software: "bench".into(),
        source: "bench".into(),
        extra: BTreeMap::new(),
    }
}

/// Writes `seconds` of one device's traffic; returns messages written.
fn write_seconds(path: &std::path::Path, seconds: u64) -> u64 {
    let mut rec = Recorder::create(path, &session(), RecorderOptions::default()).unwrap();
    let raw = [0x55u8; 60];
    for k in 0..seconds * 160 {
        let t = T0 + k * 6_250_000;
        rec.write_raw(t, &raw).unwrap();
        for j in 0..4u64 {
            let i = 4 * k + j;
            let h = ros2::Header {
                stamp: ros2::Time::from_ns(T0 + i * 1_562_500),
                frame_id: "imu_1".into(),
            };
            let g = 0.001 * (i % 1000) as f64;
            let msg = ros2::Imu::without_orientation(h, [g, -g, 0.01], [0.1, -0.2, 9.81]);
            rec.write_imu(1, t, (k % 256) as u32, &msg).unwrap();
        }
        if k % 16 == 0 {
            let h = ros2::Header {
                stamp: ros2::Time::from_ns(t),
                frame_id: "imu_1".into(),
            };
            rec.write_mag(
                1,
                t,
                0,
                &ros2::MagneticField {
                    header: h.clone(),
                    magnetic_field: [20e-6, 1e-6, -40e-6].into(),
                    magnetic_field_covariance: [0.0; 9],
                },
            )
            .unwrap();
            rec.write_temperature(
                1,
                TempSensor::Mcu,
                t,
                0,
                &ros2::Temperature {
                    header: h,
                    temperature: 25.0,
                    variance: 0.0,
                },
            )
            .unwrap();
        }
    }
    let (_, stats) = rec.finish().unwrap();
    stats.messages
}

/// One second of 1000 devices as the daemon writes it; returns messages written.
fn write_thousand(path: &std::path::Path) -> u64 {
    let mut rec = Recorder::create(path, &session(), RecorderOptions::default()).unwrap();
    let raw = [0x55u8; 2000];
    let mut n = 0;
    for ms in 0..1000u64 {
        let t = T0 + ms * 1_000_000;
        for receiver in 0..5 {
            rec.write_raw_from(receiver, t, &raw).unwrap();
            n += 1;
        }
        // A packet period is 6.25 ms: each millisecond 1/6.25 of the devices send.
        for d in (0..1000u32).filter(|d| (u64::from(*d) + ms * 160) % 1000 < 160) {
            let dev = recording::mcap::DeviceId {
                receiver: d % 5,
                address: (d / 5 + 1) as u8,
            };
            for j in 0..4u64 {
                let g = 0.001 * ((ms + j) % 1000) as f64;
                let v = ros2::ImuValues {
                    stamp: ros2::Time::from_ns(t + j * 1_562_500),
                    frame_id: "imu",
                    gyro_radps: [g, -g, 0.01],
                    accel_mps2: [0.1, -0.2, 9.81],
                };
                rec.write_imu_values(dev, t, ms as u32, &v).unwrap();
                n += 1;
            }
            if ms % 5 == 0 {
                let h = ros2::Header {
                    stamp: ros2::Time::from_ns(t),
                    frame_id: "nav".into(),
                };
                let p = ros2::PoseStamped {
                    header: h,
                    pose: ros2::Pose {
                        position: ros2::Point {
                            x: g_of(ms),
                            y: 0.0,
                            z: 0.0,
                        },
                        orientation: ros2::Quaternion {
                            x: 0.0,
                            y: 0.0,
                            z: 0.0,
                            w: 1.0,
                        },
                    },
                };
                rec.write_pose(dev, t, ms as u32, &p).unwrap();
                n += 1;
            }
        }
    }
    rec.finish().unwrap();
    n
}

fn g_of(ms: u64) -> f64 {
    ms as f64 * 1e-3
}

fn bench(c: &mut Criterion) {
    {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("thousand.mcap");
        let n = write_thousand(&path);
        let mut g = c.benchmark_group("mcap_recorder");
        g.throughput(Throughput::Elements(n));
        g.sample_size(10);
        g.bench_function("thousand_devices_1s", |b| {
            b.iter(|| black_box(write_thousand(&path)))
        });
        g.finish();
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bench.mcap");
    let seconds = 10;
    let mut g = c.benchmark_group("mcap_recorder");
    g.throughput(Throughput::Elements(seconds * PER_SECOND));
    g.sample_size(10);
    g.bench_function("one_device_10s_to_file", |b| {
        b.iter(|| black_box(write_seconds(&path, seconds)))
    });
    g.finish();
    let n = write_seconds(&path, seconds);
    let size = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
    assert_eq!(n, seconds * PER_SECOND);
    eprintln!(
        "file: {n} messages, {size} bytes ({:.1} bytes/message, {:.1} KiB per device-second)",
        size as f64 / n as f64,
        size as f64 / seconds as f64 / 1024.0
    );
}

criterion_group!(benches, bench);
criterion_main!(benches);
