//! Unit tests of the building blocks; stream and vector tests live in `tests/`.

#![allow(clippy::unwrap_used, reason = "a panic is a test failure")]

use crate::crc::{RADIO_CRC, RADIO_CRC_CHECK, USB_CRC, USB_CRC_CHECK, USB_CRC_FAST};
use crate::payload::{AUX_PAYLOAD_LEN, IMU_PAYLOAD_LEN, INFO_PAYLOAD_LEN};
use crate::radio::{MAX_RADIO_FRAME_LEN, RadioFrame};
use crate::usb::{MAX_USB_ENCODED_LEN, MAX_USB_FRAME_LEN, USB_STATUS_FRAME_LEN};
use crate::*;

const CHECK_INPUT: &[u8] = b"123456789";

#[test]
fn crc_check_values() {
    assert_eq!(RADIO_CRC.checksum(CHECK_INPUT), 0xAEE7);
    assert_eq!(RADIO_CRC_CHECK, 0xAEE7);
    assert_eq!(USB_CRC.checksum(CHECK_INPUT), 0x29B1);
    assert_eq!(USB_CRC_CHECK, 0x29B1);
    assert_eq!(USB_CRC_FAST.checksum(CHECK_INPUT), 0x29B1);
}

#[test]
fn crc_zero_residue_over_data_and_big_endian_crc() {
    for crc in [&RADIO_CRC, &USB_CRC] {
        let mut buf = [0u8; 11];
        buf[..9].copy_from_slice(CHECK_INPUT);
        let c = crc.checksum(CHECK_INPUT);
        buf[9..].copy_from_slice(&c.to_be_bytes());
        assert_eq!(crc.checksum(&buf), 0);
    }
}

#[test]
fn slice_by_16_table_agrees_with_default_table() {
    let data: [u8; 200] = core::array::from_fn(|i| (i * 37 + 11) as u8);
    for n in 0..data.len() {
        assert_eq!(
            USB_CRC_FAST.checksum(&data[..n]),
            USB_CRC.checksum(&data[..n])
        );
    }
}

#[test]
fn accel_words_are_left_justified_14_bit() {
    let s = ImuSample::from_raw([-8192, 8191, -1], [i16::MIN, i16::MAX, -1]);
    assert_eq!(s.accel, [0x80, 0x00, 0x7F, 0xFC, 0xFF, 0xFC]);
    assert_eq!(s.accel_raw(), [-8192, 8191, -1]);
    assert_eq!(s.gyro, [0x80, 0x00, 0x7F, 0xFF, 0xFF, 0xFF]);
    assert_eq!(s.gyro_raw(), [i16::MIN, i16::MAX, -1]);
    // Low two bits of OUT_x_LSB are not data: they must not leak into the counts.
    let odd = ImuSample {
        accel: [0x00, 0x07, 0xFF, 0xFF, 0x00, 0x03],
        gyro: [0; 6],
    };
    assert_eq!(odd.accel_raw(), [1, -1, 0]);
}

#[test]
fn imu_records_carry_consecutive_wrapping_counters() {
    let p = ImuPayload {
        first_counter: 65534,
        samples: [ImuSample::default(); 4],
    };
    let counters = p.records().map(|r| r.counter);
    assert_eq!(counters, [65534, 65535, 0, 1]);
}

#[test]
fn aux_from_raw_sets_register_bytes_and_flags() {
    let p = AuxPayload::from_raw(40, Some([256, 255, 2047]), Some((-13200, 2400)));
    assert_eq!(p.mag, [0x01, 0x00, 0x00, 0xFF, 0x07, 0xFF]);
    assert_eq!(p.mag_raw(), [256, 255, 2047]);
    assert_eq!(p.gyro_temp_raw(), -13200);
    assert_eq!((p.counter, p.mcu_temp_adc), (40, 2400));
    assert!(p.mag_valid() && p.temps_valid());
    let none = AuxPayload::from_raw(7, None, None);
    assert_eq!(none.flags, 0);
    assert_eq!(none.mag_raw(), [0, 0, 0]);
    let temps_only = AuxPayload::from_raw(7, None, Some((1, 2)));
    assert!(!temps_only.mag_valid() && temps_only.temps_valid());
}

fn sample_packets() -> [RadioPacket; 3] {
    [
        RadioPacket {
            address: 0x01,
            sequence: 255,
            payload: Payload::Imu(ImuPayload {
                first_counter: 0x1234,
                samples: core::array::from_fn(|k| {
                    ImuSample::from_raw([k as i16, -2048, 100], [-5, 6, k as i16 * 1000])
                }),
            }),
        },
        RadioPacket {
            address: 0xFE,
            sequence: 0,
            payload: Payload::Aux(AuxPayload {
                counter: 40,
                flags: AuxPayload::FLAG_MAG_VALID | AuxPayload::FLAG_TEMPS_VALID,
                mag: [0x01, 0x00, 0xFF, 0x00, 0x07, 0xFF],
                gyro_temp: (-13200i16).to_be_bytes(),
                mcu_temp_adc: 2400,
            }),
        },
        RadioPacket {
            address: 0x42,
            sequence: 9,
            payload: Payload::Info(InfoPayload {
                firmware_version: 0x0102,
                accel_xyz_data_cfg: 0x01,
                gyro_dlpf_fs: 0x19,
                sample_rate_hz: 640,
                sample_clock_hz: 32768,
                sample_period_ticks_x256: 13107,
                cal_adc_15t30: 2269,
                cal_adc_15t85: 2650,
                uptime_ticks: 0xDEAD_BEEF,
            }),
        },
    ]
}

#[test]
fn radio_round_trip_each_type() {
    for packet in sample_packets() {
        let mut air = [0u8; MAX_RADIO_FRAME_LEN];
        let n = packet.encode(&mut air).unwrap();
        assert_eq!(n, packet.frame_len() + 2);
        let frame = RadioFrame::parse_with_crc(&air[..n]).unwrap();
        assert_eq!(frame.to_packet(), packet);
        assert_eq!(frame.as_bytes(), &air[..n - 2]);
        let mut fwd = [0u8; MAX_RADIO_FRAME_LEN];
        let m = packet.encode_without_crc(&mut fwd).unwrap();
        assert_eq!(RadioFrame::parse(&fwd[..m]).unwrap().to_packet(), packet);
    }
}

#[test]
fn radio_crc_covers_every_byte() {
    let packet = sample_packets()[1];
    let mut air = [0u8; MAX_RADIO_FRAME_LEN];
    let n = packet.encode(&mut air).unwrap();
    for i in 1..n {
        for bit in 0..8 {
            let mut bad = air;
            bad[i] ^= 1 << bit;
            assert_eq!(
                RadioFrame::parse_with_crc(&bad[..n]),
                Err(DecodeError::BadRadioCrc),
                "byte {i} bit {bit}"
            );
        }
    }
}

#[test]
fn radio_rejections() {
    let packet = sample_packets()[2];
    let mut f = [0u8; MAX_RADIO_FRAME_LEN];
    let n = packet.encode_without_crc(&mut f).unwrap();
    let good = &f[..n];
    let mut bad = [0u8; MAX_RADIO_FRAME_LEN];
    let mut with = |i: usize, v: u8| {
        bad[..n].copy_from_slice(good);
        bad[i] = v;
        RadioFrame::parse(&bad[..n]).map(|_| ())
    };
    assert_eq!(with(1, 0x00), Err(DecodeError::BadAddress(0x00)));
    assert_eq!(with(1, 0xFF), Err(DecodeError::BadAddress(0xFF)));
    assert_eq!(with(2, 0x23), Err(DecodeError::UnknownVersion(2)));
    assert_eq!(with(2, 0x04), Err(DecodeError::UnknownVersion(0)));
    assert_eq!(with(2, 0x10), Err(DecodeError::UnknownPacketType(0)));
    assert_eq!(with(2, 0x1F), Err(DecodeError::UnknownPacketType(15)));
    // An IMU header on an INFO-sized frame.
    assert_eq!(
        with(2, 0x11),
        Err(DecodeError::BadLength {
            expected: 54,
            actual: 24
        })
    );
    assert_eq!(
        RadioFrame::parse(&good[..n - 1]),
        Err(DecodeError::BadLength {
            expected: 24,
            actual: 23
        })
    );
    assert!(matches!(
        RadioFrame::parse(&[]),
        Err(DecodeError::BadLength { actual: 0, .. })
    ));
    assert!(matches!(
        RadioFrame::parse(&[2, 1, 0x11]),
        Err(DecodeError::BadLength { actual: 3, .. })
    ));
}

#[test]
fn encoders_report_small_buffers_and_broadcast_addresses() {
    let packet = sample_packets()[0];
    let mut small = [0u8; 55];
    assert_eq!(
        packet.encode(&mut small),
        Err(EncodeError::BufferTooSmall { needed: 56 })
    );
    let broadcast = RadioPacket {
        address: 0xFF,
        ..packet
    };
    assert_eq!(
        broadcast.encode(&mut [0u8; 64]),
        Err(EncodeError::BadAddress(0xFF))
    );
    let status = UsbFrame::Status(ReceiverStatus::default());
    for len in 0..25 {
        let mut out = [0u8; 25];
        assert!(matches!(
            status.encode(&mut out[..len]),
            Err(EncodeError::BufferTooSmall { .. })
        ));
    }
    assert_eq!(status.encode(&mut [0u8; 25]), Ok(25));
}

#[test]
fn usb_status_round_trip_and_field_order() {
    let s = ReceiverStatus {
        timestamp_us: 1,
        packets_forwarded: 2,
        radio_crc_failures: 3,
        radio_format_failures: 4,
        rx_fifo_overflows: 5,
    };
    let mut dec = [0u8; USB_STATUS_FRAME_LEN];
    UsbFrame::Status(s).write_decoded(&mut dec).unwrap();
    assert_eq!(dec[..5], [2, 1, 0, 0, 0]);
    assert_eq!(dec[17..21], [5, 0, 0, 0]);
    assert_eq!(UsbFrame::parse(&dec), Ok(UsbFrame::Status(s)));
}

#[test]
fn usb_rejections() {
    let s = UsbFrame::Status(ReceiverStatus::default());
    let mut dec = [0u8; USB_STATUS_FRAME_LEN];
    s.write_decoded(&mut dec).unwrap();
    let mut bad = dec;
    bad[3] ^= 0x40;
    assert_eq!(UsbFrame::parse(&bad), Err(DecodeError::BadUsbCrc));
    // A valid CRC over an unknown kind.
    let mut unknown = dec;
    unknown[0] = 0x07;
    let crc = USB_CRC.checksum(&unknown[..21]);
    unknown[21..].copy_from_slice(&crc.to_be_bytes());
    assert_eq!(UsbFrame::parse(&unknown), Err(DecodeError::UnknownKind(7)));
    // A status frame one byte short, CRC valid.
    let mut short = [0u8; 22];
    short[..20].copy_from_slice(&dec[..20]);
    let crc = USB_CRC.checksum(&short[..20]);
    short[20..].copy_from_slice(&crc.to_be_bytes());
    assert_eq!(
        UsbFrame::parse(&short),
        Err(DecodeError::BadLength {
            expected: 23,
            actual: 22
        })
    );
    assert!(matches!(
        UsbFrame::parse(&[1, 2]),
        Err(DecodeError::BadLength { actual: 2, .. })
    ));
}

#[test]
fn reception_status_fields() {
    let packet = sample_packets()[0];
    let mut f = [0u8; 64];
    let n = packet.encode_without_crc(&mut f).unwrap();
    let rx = RadioReception {
        timestamp_us: 0,
        rssi_raw: -60,
        lqi_status: 0x80 | 0x15,
        frame: RadioFrame::parse(&f[..n]).unwrap(),
    };
    assert!(rx.crc_ok());
    assert_eq!(rx.lqi(), 0x15);
    assert_eq!(rx.rssi_dbm(), -104.0);
}

#[test]
fn plan_numbers_match_encoders() {
    const PREAMBLE_AND_SYNC: usize = 8 + 4;
    const US_PER_BYTE: usize = 16;
    let [imu, aux, info] = sample_packets();
    let mut air = [0u8; 64];
    let imu_air = imu.encode(&mut air).unwrap();
    let aux_air = aux.encode(&mut air).unwrap();
    let info_air = info.encode(&mut air).unwrap();
    assert_eq!((imu_air, aux_air, info_air), (56, 19, 26));
    assert_eq!(air[0], 23); // INFO length byte
    assert_eq!(
        (imu_air + PREAMBLE_AND_SYNC) * US_PER_BYTE,
        1088,
        "IMU µs on air"
    );
    let air_us_per_s = 160 * (imu_air + PREAMBLE_AND_SYNC) * US_PER_BYTE
        + 10 * (aux_air + PREAMBLE_AND_SYNC) * US_PER_BYTE
        + (info_air + PREAMBLE_AND_SYNC) * US_PER_BYTE;
    assert_eq!(air_us_per_s, 179_648);
    assert_eq!(
        (IMU_PAYLOAD_LEN, AUX_PAYLOAD_LEN, INFO_PAYLOAD_LEN),
        (50, 13, 20)
    );

    let mut wire = [0u8; MAX_USB_ENCODED_LEN];
    let usb_len = |p: &RadioPacket, wire: &mut [u8]| {
        let mut f = [0u8; 64];
        let n = p.encode_without_crc(&mut f).unwrap();
        let frame = RadioFrame::parse(&f[..n]).unwrap();
        UsbFrame::Radio(RadioReception {
            timestamp_us: 0x0102_0304,
            rssi_raw: 1,
            lqi_status: 0x81,
            frame,
        })
        .encode(wire)
        .unwrap()
    };
    let status = UsbFrame::Status(ReceiverStatus {
        timestamp_us: 9,
        ..ReceiverStatus::default()
    })
    .encode(&mut wire)
    .unwrap();
    let sizes = (
        usb_len(&imu, &mut wire),
        usb_len(&aux, &mut wire),
        usb_len(&info, &mut wire),
        status,
    );
    assert_eq!(sizes, (65, 28, 35, 25));
    assert_eq!(160 * 65 + 10 * 28 + 35 + 25, 10_740);
    assert_eq!((MAX_USB_FRAME_LEN, MAX_USB_ENCODED_LEN), (71, 73));
}

#[test]
fn error_display_and_codes_are_distinct() {
    use core::fmt::Write;
    struct Buf([u8; 128], usize);
    impl Write for Buf {
        fn write_str(&mut self, s: &str) -> core::fmt::Result {
            let end = self.1 + s.len();
            self.0
                .get_mut(self.1..end)
                .ok_or(core::fmt::Error)?
                .copy_from_slice(s.as_bytes());
            self.1 = end;
            Ok(())
        }
    }
    let all = [
        DecodeError::BadLength {
            expected: 1,
            actual: 2,
        },
        DecodeError::BadAddress(0),
        DecodeError::UnknownVersion(2),
        DecodeError::UnknownPacketType(9),
        DecodeError::UnknownKind(3),
        DecodeError::BadRadioCrc,
        DecodeError::BadUsbCrc,
        DecodeError::BadCobs,
        DecodeError::FrameTooLong,
    ];
    for (i, a) in all.iter().enumerate() {
        let mut s = Buf([0; 128], 0);
        write!(s, "{a}").unwrap();
        assert!(s.1 > 10, "{a:?} has a message");
        for b in &all[i + 1..] {
            assert_ne!(a.code(), b.code());
        }
    }
}
