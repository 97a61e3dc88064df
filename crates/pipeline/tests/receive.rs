//! The receive path against streams built with firmware-proto encoders: order, gaps, devices, garbage.

use firmware_proto::payload::{AuxPayload, ImuPayload, ImuSample, InfoPayload, Payload};
use firmware_proto::{RadioFrame, RadioPacket, RadioReception, ReceiverStatus, UsbFrame};
use pipeline::{Event, Pipeline, PipelineConfig, RecordingBuilder};

const PERIOD: f64 = 1.0 / 640.0;

fn usb(packet: &RadioPacket, rx_us: u32, out: &mut Vec<u8>) {
    let mut frame = [0u8; 64];
    let n = packet.encode_without_crc(&mut frame).unwrap();
    let rx = RadioReception {
        timestamp_us: rx_us,
        rssi_raw: -40,
        lqi_status: 0x80 | 20,
        frame: RadioFrame::parse(&frame[..n]).unwrap(),
    };
    let mut wire = [0u8; 96];
    let m = UsbFrame::Radio(rx).encode(&mut wire).unwrap();
    out.extend_from_slice(&wire[..m]);
}

fn raw_for(index: u64) -> ([i16; 3], [i16; 3]) {
    let a = (index % 1000) as i16;
    ([a, -a, 2048], [(index % 30000) as i16, 7, -7])
}

/// A device stream of `packets` IMU packets starting at sample counter `start`, with AUX every
/// 16 and INFO every 160 packets; packets whose number is in `drop` are not sent.
fn stream(address: u8, start: u16, packets: u64, drop: &[u64]) -> (Vec<u8>, Vec<u64>) {
    let mut out = Vec::new();
    let mut delivered = Vec::new();
    let mut seq: u8 = 0;
    let mut pkt_no = 0u64;
    let send = |p: Payload, rx_us: u32, out: &mut Vec<u8>, seq: &mut u8, pkt_no: &mut u64| {
        let dropped = drop.contains(pkt_no);
        if !dropped {
            usb(
                &RadioPacket {
                    address,
                    sequence: *seq,
                    payload: p,
                },
                rx_us,
                out,
            );
        }
        *seq = seq.wrapping_add(1);
        *pkt_no += 1;
        !dropped
    };
    for k in 0..packets {
        let first = u64::from(start) + 4 * k;
        let rx_us = (1_000_000.0 + (first + 3) as f64 * PERIOD * 1e6) as u32;
        if k % 160 == 0 {
            let info = InfoPayload {
                firmware_version: 3,
                accel_xyz_data_cfg: 0x01,
                gyro_dlpf_fs: 0x19,
                sample_rate_hz: 640,
                sample_clock_hz: 32768,
                sample_period_ticks_x256: 13107,
                cal_adc_15t30: 2269,
                cal_adc_15t85: 2650,
                uptime_ticks: 0,
            };
            send(Payload::Info(info), rx_us, &mut out, &mut seq, &mut pkt_no);
        }
        let mut imu = ImuPayload {
            first_counter: (first & 0xFFFF) as u16,
            ..ImuPayload::default()
        };
        for (j, s) in imu.samples.iter_mut().enumerate() {
            let (a, g) = raw_for(first + j as u64);
            *s = ImuSample::from_raw(a, g);
        }
        if send(Payload::Imu(imu), rx_us, &mut out, &mut seq, &mut pkt_no) {
            delivered.extend(first..first + 4);
        }
        if k % 16 == 15 {
            let aux = AuxPayload {
                counter: ((first + 3) & 0xFFFF) as u16,
                flags: AuxPayload::FLAG_MAG_VALID | AuxPayload::FLAG_TEMPS_VALID,
                mag: [0x01, 0x00, 0xFF, 0x00, 0x00, 0x80],
                gyro_temp: (-13200i16).to_be_bytes(),
                mcu_temp_adc: 2269,
            };
            send(Payload::Aux(aux), rx_us, &mut out, &mut seq, &mut pkt_no);
        }
    }
    (out, delivered)
}

fn run(bytes: &[u8], chunk: usize) -> (Vec<Event>, Pipeline) {
    let mut p = Pipeline::new(PipelineConfig::default());
    let mut events = Vec::new();
    for c in bytes.chunks(chunk) {
        p.push(c, 0.0, &mut |e| events.push(e));
    }
    (events, p)
}

#[test]
fn every_sample_arrives_in_order_with_counter_wraps() {
    // 40 000 packets = 160 000 samples: the 16-bit counter wraps twice.
    let (bytes, delivered) = stream(7, 65_000, 40_000, &[]);
    let (events, p) = run(&bytes, 61);
    let got: Vec<u64> = events
        .iter()
        .filter_map(|e| match e {
            Event::Imu(s) => Some(s.index),
            _ => None,
        })
        .collect();
    assert_eq!(got, delivered);
    let d = p.device(7).unwrap();
    assert_eq!(d.samples, 160_000);
    assert_eq!((d.samples_missing, d.gaps, d.packets_lost), (0, 0, 0));
    // The link quality of the last packet, as the receiver reported it (LQI 20, CRC_OK set).
    assert_eq!(d.last_lqi, Some(20));
    // Values are the datasheet conversions of the counts sent.
    let s = events.iter().find_map(|e| match e {
        Event::Imu(s) if s.index == 65_010 => Some(*s),
        _ => None,
    });
    let s = s.unwrap();
    let (a, g) = raw_for(65_010);
    assert_eq!(s.accel_lsb, a);
    assert_eq!(s.gyro_lsb, g);
    assert!(
        (s.accel_mps2[2] - 9.80665).abs() < 1e-12,
        "2048 counts = 1 g at ±4 g"
    );
    assert!((s.t_s - 10.0 * PERIOD).abs() < 1e-12);
}

#[test]
fn lost_packets_become_gaps_and_sequence_losses_and_are_never_filled() {
    // Packet numbers count INFO/IMU/AUX in send order; drop a few of each kind and a burst.
    let drop: Vec<u64> = vec![5, 6, 7, 100, 333, 334, 335, 336, 337, 338];
    let (bytes, delivered) = stream(3, 0, 2_000, &drop);
    let (events, p) = run(&bytes, 1000);
    let got: Vec<u64> = events
        .iter()
        .filter_map(|e| match e {
            Event::Imu(s) => Some(s.index),
            _ => None,
        })
        .collect();
    assert_eq!(
        got, delivered,
        "delivered exactly the samples that were sent"
    );
    let d = p.device(3).unwrap();
    assert_eq!(
        d.packets_lost,
        drop.len() as u64,
        "sequence numbers count every lost packet"
    );
    let sent = 2000 * 4;
    assert_eq!(d.samples_missing, sent - delivered.len() as u64);
    let gap_sum: u64 = events
        .iter()
        .filter_map(|e| match e {
            Event::Gap { missing, .. } => Some(*missing),
            _ => None,
        })
        .sum();
    assert_eq!(gap_sum, d.samples_missing);
}

#[test]
fn devices_are_told_apart_and_garbage_only_costs_its_frame() {
    let (a, da) = stream(1, 0, 500, &[]);
    let (b, db) = stream(2, 30_000, 500, &[]);
    // Interleave the two streams frame by frame, with line noise between some frames.
    let split =
        |v: &[u8]| -> Vec<Vec<u8>> { v.split_inclusive(|&x| x == 0).map(<[u8]>::to_vec).collect() };
    let (fa, fb) = (split(&a), split(&b));
    let mut mixed = Vec::new();
    for i in 0..fa.len().max(fb.len()) {
        if let Some(f) = fa.get(i) {
            mixed.extend_from_slice(f);
        }
        if i == 100 {
            mixed.extend_from_slice(&[0x13, 0x37, 0xFF, 0x01]); // noise joins the next frame
        }
        if let Some(f) = fb.get(i) {
            mixed.extend_from_slice(f);
        }
    }
    let (events, p) = run(&mixed, 7);
    let count = |dev: u8| {
        events
            .iter()
            .filter(|e| matches!(e, Event::Imu(s) if s.device == dev))
            .count()
    };
    assert_eq!(count(1), da.len());
    // The noise corrupted exactly device 2's frame 100; it costs 4 samples if that was IMU.
    let mut dec = firmware_proto::StreamDecoder::new();
    let mut victim = fb[100].as_slice();
    let was_imu = matches!(
        dec.feed(&mut victim),
        Some(Ok(UsbFrame::Radio(r))) if r.frame.packet_type() == firmware_proto::PacketType::Imu
    );
    assert_eq!(count(2), db.len() - if was_imu { 4 } else { 0 });
    assert_eq!(p.stats().decoder.frames_dropped(), 1);
    assert_eq!(p.device(2).unwrap().packets_lost, 1);
}

#[test]
fn recording_builder_places_mag_and_holds_temperatures() {
    let (bytes, _) = stream(9, 0, 64, &[]);
    let mut p = Pipeline::new(PipelineConfig::default());
    let mut b = RecordingBuilder::new(None);
    p.push(&bytes, 0.0, &mut |e| b.push(&e));
    let rec = b.finish(&p);
    assert_eq!(rec.len(), 256);
    assert_eq!(rec.rate_hz(), Some(640.0));
    let mx = rec.require("mx").unwrap();
    let placed: Vec<usize> = (0..mx.len()).filter(|&i| mx[i].is_finite()).collect();
    assert_eq!(
        placed,
        vec![63, 127, 191, 255],
        "one reading per 64 samples at its index"
    );
    assert!((mx[63] - 256.0 / 2048.0 * 100.0).abs() < 1e-9);
    let temp = rec.require("temp").unwrap();
    assert!(temp[62].is_nan() && (temp[63] - 30.0).abs() < 1e-9 && (temp[100] - 30.0).abs() < 1e-9);
    let tg = rec.require("temp_gyro").unwrap();
    assert!((tg[200] - 35.0).abs() < 1e-9);
}

#[test]
fn receiver_status_is_reported() {
    let status = ReceiverStatus {
        timestamp_us: 5,
        packets_forwarded: 10,
        radio_crc_failures: 2,
        radio_format_failures: 0,
        rx_fifo_overflows: 0,
    };
    let mut wire = [0u8; 64];
    let n = UsbFrame::Status(status).encode(&mut wire).unwrap();
    let (events, p) = run(&wire[..n], 3);
    assert!(events.contains(&Event::ReceiverStatus(status)));
    assert_eq!(p.stats().receiver, Some(status));
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(256))]
    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(proptest::prelude::any::<u8>(), 0..4096), chunk in 1usize..200) {
        let mut p = Pipeline::new(PipelineConfig::default());
        let mut n = 0usize;
        for c in bytes.chunks(chunk) {
            p.push(c, 0.0, &mut |_| n += 1);
        }
        proptest::prop_assert!(p.stats().decoder.bytes_received == bytes.len() as u64);
    }
}
