//! Byte-exact test vectors from `tests/vectors/protocol_v1.json` (written by the independent
//! Python implementation `tests/vectors/generate.py`): every vector decodes to the fields it
//! states, and every valid one re-encodes to the same bytes.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "test helpers: a panic is a test failure"
)]

use firmware_proto::radio::RadioFrame;
use firmware_proto::usb::MAX_USB_ENCODED_LEN;
use firmware_proto::{
    AuxPayload, ImuPayload, InfoPayload, Payload, RADIO_CRC, RadioPacket, StreamDecoder, USB_CRC,
    UsbFrame,
};
use serde_json::Value;

fn vectors() -> Value {
    let text = include_str!("vectors/protocol_v1.json");
    serde_json::from_str(text).unwrap()
}

fn hex(s: &Value) -> Vec<u8> {
    let s = s.as_str().unwrap();
    assert_eq!(s.len() % 2, 0);
    (0..s.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&s[i..i + 2], 16).unwrap())
        .collect()
}

fn int(v: &Value) -> i64 {
    v.as_i64().unwrap()
}

fn ints<const N: usize>(v: &Value) -> [i64; N] {
    let a = v.as_array().unwrap();
    assert_eq!(a.len(), N);
    core::array::from_fn(|i| int(&a[i]))
}

fn arr<const N: usize>(v: &Value) -> [u8; N] {
    hex(v).try_into().unwrap()
}

/// The packet a vector's JSON describes, built from its fields (not from its bytes).
fn packet_from_json(p: &Value) -> RadioPacket {
    let payload = match p["type"].as_str().unwrap() {
        "imu" => {
            let samples = p["samples"].as_array().unwrap();
            let mut imu = ImuPayload {
                first_counter: int(&p["first_counter"]) as u16,
                ..ImuPayload::default()
            };
            for (s, j) in imu.samples.iter_mut().zip(samples) {
                s.accel = arr(&j["accel_hex"]);
                s.gyro = arr(&j["gyro_hex"]);
            }
            Payload::Imu(imu)
        }
        "aux" => Payload::Aux(AuxPayload {
            counter: int(&p["counter"]) as u16,
            flags: int(&p["flags"]) as u8,
            mag: arr(&p["mag_hex"]),
            gyro_temp: arr(&p["gyro_temp_hex"]),
            mcu_temp_adc: int(&p["mcu_temp_adc"]) as u16,
        }),
        "info" => Payload::Info(InfoPayload {
            firmware_version: int(&p["firmware_version"]) as u16,
            accel_xyz_data_cfg: int(&p["accel_xyz_data_cfg"]) as u8,
            gyro_dlpf_fs: int(&p["gyro_dlpf_fs"]) as u8,
            sample_rate_hz: int(&p["sample_rate_hz"]) as u16,
            sample_clock_hz: int(&p["sample_clock_hz"]) as u32,
            sample_period_ticks_x256: int(&p["sample_period_ticks_x256"]) as u16,
            cal_adc_15t30: int(&p["cal_adc_15t30"]) as u16,
            cal_adc_15t85: int(&p["cal_adc_15t85"]) as u16,
            uptime_ticks: int(&p["uptime_ticks"]) as u32,
        }),
        other => panic!("unknown type {other}"),
    };
    RadioPacket {
        address: int(&p["address"]) as u8,
        sequence: int(&p["sequence"]) as u8,
        payload,
    }
}

/// Checks the derived values (counts, counters) the JSON states independently of the bytes.
fn check_derived(p: &Value, payload: &Payload) {
    match payload {
        Payload::Imu(imu) => {
            let records = imu.records();
            let counters: [i64; 4] = ints(&p["counters"]);
            for (k, (r, j)) in records
                .iter()
                .zip(p["samples"].as_array().unwrap())
                .enumerate()
            {
                assert_eq!(i64::from(r.counter), counters[k]);
                assert_eq!(r.accel_raw.map(i64::from), ints::<3>(&j["accel_raw"]));
                assert_eq!(r.gyro_raw.map(i64::from), ints::<3>(&j["gyro_raw"]));
            }
        }
        Payload::Aux(aux) => {
            assert_eq!(aux.mag_raw().map(i64::from), ints::<3>(&p["mag_raw"]));
            assert_eq!(i64::from(aux.gyro_temp_raw()), int(&p["gyro_temp_raw"]));
            assert!(aux.mag_valid() && aux.temps_valid());
        }
        Payload::Info(info) => {
            let period = info.sample_period_s().unwrap();
            assert!((period - 1.0 / 640.0).abs() < 1e-6, "{period}");
        }
    }
}

#[test]
fn crc_check_values_from_file() {
    let v = vectors();
    let crcs = v["crc"].as_array().unwrap();
    let input = crcs[0]["input_ascii"].as_str().unwrap().as_bytes();
    assert_eq!(i64::from(RADIO_CRC.checksum(input)), int(&crcs[0]["check"]));
    assert_eq!(i64::from(USB_CRC.checksum(input)), int(&crcs[1]["check"]));
}

#[test]
fn radio_vectors() {
    let v = vectors();
    let mut seen_errors = 0;
    for vec in v["radio"].as_array().unwrap() {
        let name = vec["name"].as_str().unwrap();
        let bytes = hex(&vec["hex"]);
        let parsed = RadioFrame::parse_with_crc(&bytes);
        if let Some(code) = vec.get("error") {
            let e = parsed.expect_err(name);
            assert_eq!(e.code(), code.as_str().unwrap(), "{name}: {e}");
            seen_errors += 1;
            continue;
        }
        let frame = parsed.unwrap_or_else(|e| panic!("{name}: {e}"));
        let expected = packet_from_json(&vec["packet"]);
        assert_eq!(frame.to_packet(), expected, "{name}");
        check_derived(&vec["packet"], &frame.payload());
        let mut out = [0u8; 64];
        let n = expected.encode(&mut out).unwrap();
        assert_eq!(out[..n], bytes[..], "{name}: encoder bytes");
    }
    assert!(seen_errors >= 8);
}

#[test]
fn usb_vectors() {
    let v = vectors();
    for vec in v["usb"].as_array().unwrap() {
        let name = vec["name"].as_str().unwrap();
        let wire = hex(&vec["encoded_hex"]);
        let mut decoder = StreamDecoder::new();
        let mut input = &wire[..];
        let result = decoder.feed(&mut input).expect(name);
        assert!(input.is_empty(), "{name}: one frame per vector");
        if let Some(code) = vec.get("error") {
            let e = result.expect_err(name);
            assert_eq!(e.code(), code.as_str().unwrap(), "{name}: {e}");
            assert_eq!(decoder.stats().frames_dropped(), 1);
            continue;
        }
        let frame = result.unwrap_or_else(|e| panic!("{name}: {e}"));
        let j = &vec["frame"];
        match (&frame, j["kind"].as_str().unwrap()) {
            (UsbFrame::Radio(rx), "radio") => {
                assert_eq!(i64::from(rx.timestamp_us), int(&j["timestamp_us"]));
                assert_eq!(i64::from(rx.rssi_raw), int(&j["rssi_raw"]));
                assert_eq!(i64::from(rx.lqi_status), int(&j["lqi_status"]));
                assert_eq!(rx.rssi_dbm(), j["rssi_dbm"].as_f64().unwrap());
                assert_eq!(rx.frame.to_packet(), packet_from_json(&j["packet"]));
            }
            (UsbFrame::Status(s), "status") => {
                assert_eq!(i64::from(s.timestamp_us), int(&j["timestamp_us"]));
                assert_eq!(i64::from(s.packets_forwarded), int(&j["packets_forwarded"]));
                assert_eq!(
                    i64::from(s.radio_crc_failures),
                    int(&j["radio_crc_failures"])
                );
                assert_eq!(
                    i64::from(s.radio_format_failures),
                    int(&j["radio_format_failures"])
                );
                assert_eq!(i64::from(s.rx_fifo_overflows), int(&j["rx_fifo_overflows"]));
            }
            (f, kind) => panic!("{name}: decoded {f:?}, expected kind {kind}"),
        }
        let mut decoded = [0u8; 80];
        let n = frame.write_decoded(&mut decoded).unwrap();
        assert_eq!(
            decoded[..n],
            hex(&vec["decoded_hex"])[..],
            "{name}: decoded bytes"
        );
        assert_eq!(UsbFrame::parse(&decoded[..n]), Ok(frame));
        let mut out = [0u8; MAX_USB_ENCODED_LEN];
        let m = frame.encode(&mut out).unwrap();
        assert_eq!(out[..m], wire[..], "{name}: wire bytes");
    }
}

#[test]
fn stream_vectors_in_every_chunk_size() {
    let v = vectors();
    for vec in v["stream"].as_array().unwrap() {
        let name = vec["name"].as_str().unwrap();
        let bytes = hex(&vec["hex"]);
        let expected: Vec<&str> = vec["results"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| r.as_str().unwrap())
            .collect();
        for chunk in 1..=bytes.len() {
            let mut decoder = StreamDecoder::new();
            let mut got = Vec::new();
            for mut piece in bytes.chunks(chunk) {
                while let Some(r) = decoder.feed(&mut piece) {
                    got.push(match r {
                        Ok(UsbFrame::Radio(_)) => "ok:radio",
                        Ok(UsbFrame::Status(_)) => "ok:status",
                        Err(e) => e.code(),
                    });
                }
            }
            assert_eq!(got, expected, "{name}, chunks of {chunk}");
            let s = decoder.stats();
            assert_eq!(
                s.bytes_received,
                s.bytes_accepted + s.bytes_discarded + decoder.pending_len() as u64
            );
        }
    }
}

#[test]
fn workspace_copy_for_python_tests_is_identical() {
    // The Python tests read the copy at the workspace root; it must not drift.
    assert_eq!(
        include_str!("../../../tests/vectors/protocol_v1.json"),
        include_str!("vectors/protocol_v1.json"),
        "run: cp crates/firmware-proto/tests/vectors/protocol_v1.json tests/vectors/"
    );
}
