//! Streaming decode throughput over a realistic USB byte stream, and the CRC table choice.
//!
//! The stream repeats one second of receiver output (160 IMU, 10 AUX, 1 INFO and 1 status
//! frame, ≈ 10.7 kB) to ≈ 4 MB and is fed in 64-byte chunks, as a CDC-ACM port delivers it.
//! Every frame is COBS-decoded, CRC-checked and parsed. Run:
//!
//! ```text
//! cargo bench -p firmware-proto --bench decode -- --warm-up-time 1 --measurement-time 3
//! ```

use std::hint::black_box;
use std::time::{Duration, Instant};

use crc::{CRC_16_IBM_3740, Crc, NoTable, Table};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use firmware_proto::radio::RadioFrame;
use firmware_proto::usb::MAX_USB_ENCODED_LEN;
use firmware_proto::{
    AuxPayload, ImuPayload, ImuSample, InfoPayload, Payload, RadioPacket, RadioReception,
    ReceiverStatus, StreamDecoder, UsbFrame,
};

const CHUNK: usize = 64;
const TARGET_BYTES: usize = 4 << 20;

fn radio(seq: u32, payload: Payload, out: &mut Vec<u8>) {
    let packet = RadioPacket {
        address: 0x01,
        sequence: seq as u8,
        payload,
    };
    let mut f = [0u8; 64];
    let Ok(n) = packet.encode_without_crc(&mut f) else {
        return;
    };
    let Ok(frame) = RadioFrame::parse(&f[..n]) else {
        return;
    };
    let usb = UsbFrame::Radio(RadioReception {
        timestamp_us: seq.wrapping_mul(6250),
        rssi_raw: -40 - (seq % 20) as i8,
        lqi_status: 0x80 | (seq % 40) as u8,
        frame,
    });
    let mut w = [0u8; MAX_USB_ENCODED_LEN];
    if let Ok(m) = usb.encode(&mut w) {
        out.extend_from_slice(&w[..m]);
    }
}

/// About 4 MB of receiver output and the number of frames in it.
fn stream() -> (Vec<u8>, u64) {
    let mut out = Vec::with_capacity(TARGET_BYTES + 20_000);
    let mut seq = 0u32;
    let mut frames = 0u64;
    let mut second = 0u32;
    while out.len() < TARGET_BYTES {
        for i in 0..160u32 {
            let counter = (second * 640 + i * 4) as u16;
            let samples = core::array::from_fn(|k| {
                let c = counter.wrapping_add(k as u16) as i16;
                ImuSample::from_raw([c % 300, -(c % 200), 2048 + c % 7], [c % 50, 3, -(c % 11)])
            });
            radio(
                seq,
                Payload::Imu(ImuPayload {
                    first_counter: counter,
                    samples,
                }),
                &mut out,
            );
            seq += 1;
            frames += 1;
            if i % 16 == 0 {
                radio(
                    seq,
                    Payload::Aux(AuxPayload {
                        counter,
                        flags: 3,
                        mag: [0x00, 0x80, 0xFF, 0x10, 0x01, 0x20],
                        gyro_temp: (-13200i16).to_be_bytes(),
                        mcu_temp_adc: 2400,
                    }),
                    &mut out,
                );
                seq += 1;
                frames += 1;
            }
        }
        radio(
            seq,
            Payload::Info(InfoPayload {
                firmware_version: 1,
                accel_xyz_data_cfg: 1,
                gyro_dlpf_fs: 0x19,
                sample_rate_hz: 640,
                sample_clock_hz: 32768,
                sample_period_ticks_x256: 13107,
                cal_adc_15t30: 2269,
                cal_adc_15t85: 2650,
                uptime_ticks: second * 32768,
            }),
            &mut out,
        );
        seq += 1;
        let mut w = [0u8; MAX_USB_ENCODED_LEN];
        let status = UsbFrame::Status(ReceiverStatus {
            timestamp_us: second * 1_000_000,
            packets_forwarded: seq,
            ..ReceiverStatus::default()
        });
        if let Ok(m) = status.encode(&mut w) {
            out.extend_from_slice(&w[..m]);
        }
        frames += 2;
        second += 1;
    }
    (out, frames)
}

fn decode_all(bytes: &[u8]) -> u64 {
    let mut decoder = StreamDecoder::new();
    let mut sum = 0u64;
    for mut chunk in bytes.chunks(CHUNK) {
        while let Some(r) = decoder.feed(&mut chunk) {
            // Typed payload decoding is part of the work; what the caller does with it is not.
            if let Ok(UsbFrame::Radio(rx)) = r
                && let Payload::Imu(imu) = rx.frame.payload()
            {
                sum += u64::from(imu.samples[3].gyro[5]);
            }
        }
    }
    assert_eq!(decoder.stats().frames_dropped(), 0);
    sum
}

/// CPU time this thread has run (`CLOCK_THREAD_CPUTIME_ID`); `None` off Linux.
fn thread_cpu_time() -> Option<Duration> {
    #[cfg(target_os = "linux")]
    {
        use nix::time::{ClockId, clock_gettime};
        let t = clock_gettime(ClockId::CLOCK_THREAD_CPUTIME_ID).ok()?;
        Some(Duration::new(
            u64::try_from(t.tv_sec()).ok()?,
            u32::try_from(t.tv_nsec()).ok()?,
        ))
    }
    #[cfg(not(target_os = "linux"))]
    None
}

/// Times `iters` runs in CPU time of this thread, so that other processes sharing the cores
/// do not count against the decoder; wall time where that is unavailable.
fn cpu_timed(iters: u64, mut f: impl FnMut()) -> Duration {
    let wall = Instant::now();
    let cpu = thread_cpu_time();
    for _ in 0..iters {
        f();
    }
    match (cpu, thread_cpu_time()) {
        (Some(a), Some(b)) => b.saturating_sub(a),
        _ => wall.elapsed(),
    }
}

fn bench_decode(c: &mut Criterion) {
    let (bytes, frames) = stream();
    let mut g = c.benchmark_group("stream_decode_64B_chunks");
    g.throughput(Throughput::Bytes(bytes.len() as u64));
    g.bench_function("wall_time_bytes", |b| {
        b.iter(|| decode_all(black_box(&bytes)))
    });
    g.bench_function("cpu_time_bytes", |b| {
        b.iter_custom(|iters| {
            cpu_timed(iters, || {
                black_box(decode_all(black_box(&bytes)));
            })
        })
    });
    g.throughput(Throughput::Elements(frames));
    g.bench_function("cpu_time_frames", |b| {
        b.iter_custom(|iters| {
            cpu_timed(iters, || {
                black_box(decode_all(black_box(&bytes)));
            })
        })
    });
    g.finish();
}

fn bench_crc(c: &mut Criterion) {
    // The decoded IMU USB frame without its CRC: 61 bytes.
    let frame: Vec<u8> = (0..61u8).map(|i| i.wrapping_mul(37) | 1).collect();
    let frames = 4096;
    let data: Vec<u8> = frame.iter().copied().cycle().take(61 * frames).collect();
    let no_table = Crc::<u16, NoTable>::new(&CRC_16_IBM_3740);
    let table1 = Crc::<u16, Table<1>>::new(&CRC_16_IBM_3740);
    let table16 = Crc::<u16, Table<16>>::new(&CRC_16_IBM_3740);
    let mut g = c.benchmark_group("usb_crc_61B_frames");
    g.throughput(Throughput::Bytes(data.len() as u64));
    let run = |iters, crc: &dyn Fn(&[u8]) -> u16| {
        cpu_timed(iters, || {
            black_box(data.chunks(61).fold(0u16, |a, f| a ^ crc(black_box(f))));
        })
    };
    g.bench_function("cpu_time_NoTable", |b| {
        b.iter_custom(|iters| run(iters, &|f| no_table.checksum(f)))
    });
    g.bench_function("cpu_time_Table<1>", |b| {
        b.iter_custom(|iters| run(iters, &|f| table1.checksum(f)))
    });
    g.bench_function("cpu_time_Table<16>", |b| {
        b.iter_custom(|iters| run(iters, &|f| table16.checksum(f)))
    });
    g.finish();
}

criterion_group!(benches, bench_decode, bench_crc);
criterion_main!(benches);
