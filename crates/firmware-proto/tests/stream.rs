//! Streaming decoder properties: round trips in any chunking, arbitrary bytes never panic and
//! always make progress, damage costs exactly the damaged frames.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "test helpers: a panic is a test failure"
)]

use firmware_proto::radio::RadioFrame;
use firmware_proto::stream::STREAM_BUFFER_LEN;
use firmware_proto::usb::MAX_USB_ENCODED_LEN;
use firmware_proto::{
    AuxPayload, DecodeError, ImuPayload, ImuSample, InfoPayload, Payload, RadioPacket,
    RadioReception, ReceiverStatus, StreamDecoder, UsbFrame,
};
use proptest::prelude::*;

/// One USB frame in owned form, so decoded frames can be collected and compared.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Owned {
    Radio {
        timestamp_us: u32,
        rssi_raw: i8,
        lqi_status: u8,
        packet: RadioPacket,
    },
    Status(ReceiverStatus),
}

impl Owned {
    fn from_frame(f: &UsbFrame<'_>) -> Self {
        match f {
            UsbFrame::Radio(rx) => Self::Radio {
                timestamp_us: rx.timestamp_us,
                rssi_raw: rx.rssi_raw,
                lqi_status: rx.lqi_status,
                packet: rx.frame.to_packet(),
            },
            UsbFrame::Status(s) => Self::Status(*s),
        }
    }

    fn encode(&self) -> Vec<u8> {
        let mut out = [0u8; MAX_USB_ENCODED_LEN];
        let n = match self {
            Self::Radio {
                timestamp_us,
                rssi_raw,
                lqi_status,
                packet,
            } => {
                let mut f = [0u8; 64];
                let m = packet.encode_without_crc(&mut f).unwrap();
                UsbFrame::Radio(RadioReception {
                    timestamp_us: *timestamp_us,
                    rssi_raw: *rssi_raw,
                    lqi_status: *lqi_status,
                    frame: RadioFrame::parse(&f[..m]).unwrap(),
                })
                .encode(&mut out)
                .unwrap()
            }
            Self::Status(s) => UsbFrame::Status(*s).encode(&mut out).unwrap(),
        };
        out[..n].to_vec()
    }
}

fn sample() -> impl Strategy<Value = ImuSample> {
    (any::<[u8; 6]>(), any::<[u8; 6]>()).prop_map(|(accel, gyro)| ImuSample { accel, gyro })
}

fn payload() -> impl Strategy<Value = Payload> {
    prop_oneof![
        (any::<u16>(), prop::array::uniform4(sample())).prop_map(|(first_counter, samples)| {
            Payload::Imu(ImuPayload {
                first_counter,
                samples,
            })
        }),
        (any::<(u16, u8, [u8; 6], [u8; 2], u16)>()).prop_map(
            |(counter, flags, mag, gyro_temp, mcu_temp_adc)| Payload::Aux(AuxPayload {
                counter,
                flags,
                mag,
                gyro_temp,
                mcu_temp_adc,
            })
        ),
        (
            any::<(u16, u8, u8, u16, u32)>(),
            any::<(u16, u16, u16, u32)>()
        )
            .prop_map(|((fw, acc, gyr, rate, clock), (period, c30, c85, up))| {
                Payload::Info(InfoPayload {
                    firmware_version: fw,
                    accel_xyz_data_cfg: acc,
                    gyro_dlpf_fs: gyr,
                    sample_rate_hz: rate,
                    sample_clock_hz: clock,
                    sample_period_ticks_x256: period,
                    cal_adc_15t30: c30,
                    cal_adc_15t85: c85,
                    uptime_ticks: up,
                })
            }),
    ]
}

fn owned_frame() -> impl Strategy<Value = Owned> {
    prop_oneof![
        8 => (any::<u32>(), any::<i8>(), any::<u8>(), 1u8..=254, any::<u8>(), payload()).prop_map(
            |(timestamp_us, rssi_raw, lqi_status, address, sequence, payload)| Owned::Radio {
                timestamp_us,
                rssi_raw,
                lqi_status,
                packet: RadioPacket { address, sequence, payload },
            }
        ),
        1 => any::<[u32; 5]>().prop_map(|w| Owned::Status(ReceiverStatus {
            timestamp_us: w[0],
            packets_forwarded: w[1],
            radio_crc_failures: w[2],
            radio_format_failures: w[3],
            rx_fifo_overflows: w[4],
        })),
    ]
}

/// Splits `bytes` at the given cut points (taken modulo the length) and decodes it.
fn decode_chunked(
    bytes: &[u8],
    cuts: &[usize],
) -> (Vec<Result<Owned, DecodeError>>, StreamDecoder) {
    let mut points: Vec<usize> = cuts.iter().map(|c| c % (bytes.len() + 1)).collect();
    points.push(0);
    points.push(bytes.len());
    points.sort_unstable();
    let mut decoder = StreamDecoder::new();
    let mut out = Vec::new();
    for w in points.windows(2) {
        let mut input = &bytes[w[0]..w[1]];
        while let Some(r) = decoder.feed(&mut input) {
            out.push(r.map(|f| Owned::from_frame(&f)));
        }
        assert!(input.is_empty());
    }
    (out, decoder)
}

fn assert_accounting(d: &StreamDecoder) {
    let s = d.stats();
    assert_eq!(
        s.bytes_received,
        s.bytes_accepted + s.bytes_discarded + d.pending_len() as u64,
        "{s:?}"
    );
    assert!(d.pending_len() <= STREAM_BUFFER_LEN);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// The decoder's own COBS decoding agrees with the `cobs` crate on any run of bytes:
    /// same validity, and a valid run yields what parsing the crate's output yields.
    #[test]
    fn cobs_decoding_matches_the_cobs_crate(
        run in prop::collection::vec(1u8..=255, 1..STREAM_BUFFER_LEN),
        frame in owned_frame(),
        damage in any::<(usize, u8)>(),
    ) {
        // Arbitrary runs are almost never valid frames, so also try a damaged valid one.
        let mut near = frame.encode();
        near.pop();
        let at = damage.0 % near.len();
        near[at] = damage.1.max(1);
        for run in [run, near] {
            let mut copy = run.clone();
            let oracle = cobs::decode_in_place_report(&mut copy)
                .map(|r| UsbFrame::parse(&copy[..r.frame_size()]).map(|f| Owned::from_frame(&f)));
            let mut d = StreamDecoder::new();
            let mut input = &run[..];
            prop_assert!(d.feed(&mut input).is_none());
            let got = d.feed(&mut &[0u8][..]).map(|r| r.map(|f| Owned::from_frame(&f)));
            match oracle {
                Err(_) => prop_assert_eq!(got, Some(Err(DecodeError::BadCobs))),
                Ok(parsed) => prop_assert_eq!(got, Some(parsed)),
            }
        }
    }

    #[test]
    fn round_trip_in_random_chunks(
        frames in prop::collection::vec(owned_frame(), 1..40),
        cuts in prop::collection::vec(any::<usize>(), 0..60),
    ) {
        let stream: Vec<u8> = frames.iter().flat_map(Owned::encode).collect();
        let (got, decoder) = decode_chunked(&stream, &cuts);
        let expected: Vec<Result<Owned, DecodeError>> = frames.iter().copied().map(Ok).collect();
        prop_assert_eq!(got, expected);
        prop_assert_eq!(decoder.stats().bytes_accepted, stream.len() as u64);
        prop_assert_eq!(decoder.stats().frames_dropped(), 0);
        assert_accounting(&decoder);
    }

    #[test]
    fn arbitrary_bytes_never_panic_and_always_progress(
        bytes in prop::collection::vec(any::<u8>(), 0..2000),
        cuts in prop::collection::vec(any::<usize>(), 0..20),
    ) {
        let mut decoder = StreamDecoder::new();
        let mut input = &bytes[..];
        let mut calls = 0usize;
        loop {
            let before = input.len();
            let r = decoder.feed(&mut input);
            calls += 1;
            match r {
                None => { prop_assert!(input.is_empty()); break; }
                Some(_) => prop_assert!(input.len() < before, "no progress"),
            }
            prop_assert!(calls <= bytes.len() + 1);
        }
        assert_accounting(&decoder);
        let (_, chunked) = decode_chunked(&bytes, &cuts);
        // Chunking never changes what is decoded or counted.
        prop_assert_eq!(chunked.stats(), decoder.stats());
    }

    #[test]
    fn garbage_costs_at_most_the_next_frame(
        garbage in prop::collection::vec(any::<u8>(), 0..300),
        frames in prop::collection::vec(owned_frame(), 2..10),
    ) {
        let mut stream = garbage.clone();
        for f in &frames {
            stream.extend(f.encode());
        }
        let (got, decoder) = decode_chunked(&stream, &[]);
        let ok: Vec<Owned> = got.iter().filter_map(|r| r.ok()).collect();
        // Garbage without a 0x00 merges with the first frame; all later ones survive.
        prop_assert!(ok.len() + 1 >= frames.len(), "{} of {}", ok.len(), frames.len());
        prop_assert_eq!(&ok[ok.len() - (frames.len() - 1)..], &frames[1..]);
        assert_accounting(&decoder);
    }
}

/// 100 frames; one flipped byte, six deleted bytes and three injected bytes, each inside
/// one frame, lose exactly those three frames.
#[test]
fn damage_loses_exactly_the_affected_frames() {
    let frames: Vec<Owned> = (0..100u32)
        .map(|i| Owned::Radio {
            timestamp_us: i * 6250,
            rssi_raw: -30,
            lqi_status: 0x80 | 20,
            packet: RadioPacket {
                address: 0x01,
                sequence: i as u8,
                payload: Payload::Imu(ImuPayload {
                    first_counter: (4 * i) as u16,
                    samples: core::array::from_fn(|k| {
                        let c = (i * 4 + k as u32) as i16;
                        ImuSample::from_raw([c, -c, 2048], [3 * c, 7, -c])
                    }),
                }),
            },
        })
        .collect();
    let encoded: Vec<Vec<u8>> = frames.iter().map(Owned::encode).collect();
    for chunk in [1, 7, 64, 4096] {
        let mut stream = Vec::new();
        for (i, e) in encoded.iter().enumerate() {
            let mut e = e.clone();
            match i {
                10 => e[20] ^= 0x5A,
                40 => {
                    e.drain(30..36);
                }
                70 => {
                    e.splice(12..12, [0x13, 0x37, 0x42]);
                }
                _ => {}
            }
            stream.extend(e);
        }
        let cuts: Vec<usize> = (chunk..stream.len()).step_by(chunk).collect();
        let (got, decoder) = decode_chunked(&stream, &cuts);
        let ok: Vec<Owned> = got.iter().filter_map(|r| r.ok()).collect();
        let expected: Vec<Owned> = frames
            .iter()
            .enumerate()
            .filter(|(i, _)| ![10, 40, 70].contains(i))
            .map(|(_, f)| *f)
            .collect();
        assert_eq!(ok, expected, "chunks of {chunk}");
        let s = decoder.stats();
        assert_eq!((s.frames_ok, s.frames_dropped()), (97, 3), "{s:?}");
        assert_eq!(s.bytes_accepted, 97 * 65);
        assert_eq!(s.bytes_discarded, (65 + 59 + 68) as u64);
        assert_accounting(&decoder);
    }
}

/// A run longer than any frame is dropped up to the next 0x00 and the frame after it decodes.
#[test]
fn overlong_run_is_discarded_to_the_next_delimiter() {
    let good = Owned::Status(ReceiverStatus {
        timestamp_us: 5,
        ..ReceiverStatus::default()
    });
    let mut stream = vec![0x11; 10_000];
    stream.push(0);
    stream.extend(good.encode());
    for chunk in [1, 3, 100, 20_000] {
        let cuts: Vec<usize> = (chunk..stream.len()).step_by(chunk).collect();
        let (got, decoder) = decode_chunked(&stream, &cuts);
        assert_eq!(got, vec![Err(DecodeError::FrameTooLong), Ok(good)]);
        assert_eq!(decoder.stats().bytes_discarded, 10_001);
        assert_eq!(decoder.stats().frames_too_long, 1);
    }
}

#[test]
fn reset_drops_the_partial_frame() {
    let good = Owned::Status(ReceiverStatus::default()).encode();
    let mut d = StreamDecoder::new();
    let mut half = &good[..10];
    assert!(d.feed(&mut half).is_none());
    assert_eq!(d.pending_len(), 10);
    d.reset();
    assert_eq!(d.pending_len(), 0);
    let mut all = &good[..];
    assert!(matches!(d.feed(&mut all), Some(Ok(UsbFrame::Status(_)))));
    assert_accounting(&d);
}
