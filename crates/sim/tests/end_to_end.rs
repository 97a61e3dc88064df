//! Bytes end to end: firmware → channel → receiver → firmware-proto StreamDecoder reproduces
//! every frame that was neither lost nor corrupted, bit-exactly and in order, and the counts of
//! lost and CRC-rejected packets equal what the channel injected.

use firmware_proto::radio::RADIO_CRC_LEN;
use firmware_proto::{Payload, StreamDecoder, UsbFrame};
use nalgebra::Vector3;
use sim::channel::Fate;
use sim::clock::ReceiverClock;
use sim::device::{DeviceConfig, UnitParams, channel_rng, receiver_rng};
use sim::{Channel, ChannelConfig, Device, Receiver, Stimulus};

fn run(channel: ChannelConfig, seconds: f64) -> (Vec<Vec<u8>>, Vec<u8>, sim::run::RunStats, usize) {
    let seed = 21;
    let params = UnitParams::draw(&DeviceConfig::default(), seed);
    let mut device = Device::new(&params, 0x01).unwrap();
    let mut ch = Channel::new(channel, channel_rng(seed));
    let clock = ReceiverClock {
        ppm: -15.0,
        offset_us: 4_294_000_000.0,
    }; // wraps within the run
    let mut rx = Receiver::new(Vec::new(), clock, -60.0, 10, receiver_rng(seed));
    let mut intact = Vec::new();
    let mut corrupted_seen = 0usize;
    let stim = |_k: u64, t: f64| Stimulus {
        t,
        omega_b: Vector3::new(0.3 * t.sin(), 0.0, 0.1),
        m_b: Vector3::new(20.0, 0.0, -40.0),
        ..Stimulus::default()
    };
    let stats = sim::run::run_with_tap(
        &mut device,
        &mut ch,
        &mut rx,
        seconds,
        stim,
        |sent, fate| match fate {
            Fate::Delivered { bit_errors: 0 } => {
                intact.push(sent[..sent.len() - RADIO_CRC_LEN].to_vec())
            }
            Fate::Delivered { .. } => corrupted_seen += 1,
            Fate::Lost => {}
        },
    )
    .unwrap();
    (intact, rx.into_inner(), stats, corrupted_seen)
}

#[test]
fn every_intact_frame_arrives_bit_exact_and_counts_match_the_channel() {
    let cfg = ChannelConfig {
        loss: 0.02,
        ge_p_good_bad: 0.005,
        ge_p_bad_good: 0.2,
        ge_loss_bad: 0.9,
        ber: 2e-4,
    };
    let seconds = 30.0;
    let (intact, usb, stats, corrupted) = run(cfg, seconds);
    let mut dec = StreamDecoder::new();
    let mut input = &usb[..];
    let mut got = Vec::new();
    let mut last_status = None;
    while let Some(r) = dec.feed(&mut input) {
        match r.unwrap() {
            UsbFrame::Radio(rx) => {
                assert!(rx.crc_ok());
                got.push(rx.frame.as_bytes().to_vec());
            }
            UsbFrame::Status(s) => last_status = Some(s),
        }
    }
    assert_eq!(dec.stats().frames_dropped(), 0);
    let c = stats.channel;
    assert!(
        c.lost > 50 && c.lost_burst > 10 && c.corrupted > 50,
        "channel injected too little: {c:?}"
    );
    assert_eq!(c.corrupted as usize, corrupted);
    // every rejected packet is one the channel corrupted, and every corrupted one was rejected
    assert_eq!(
        stats.receiver.crc_failures + stats.receiver.format_failures,
        c.corrupted
    );
    assert_eq!(stats.receiver.forwarded, c.sent - c.lost - c.corrupted);
    assert_eq!(got.len(), intact.len());
    assert!(got == intact, "decoded frames differ from the frames sent");
    // 1 Hz status frames carrying the receiver's counters
    assert_eq!(stats.receiver.status_frames, seconds as u64);
    let s = last_status.unwrap();
    assert!(u64::from(s.packets_forwarded) <= stats.receiver.forwarded);
    assert!(u64::from(s.radio_crc_failures) <= stats.receiver.crc_failures);
    // packet mix: 160 IMU + 10 AUX + 1 INFO per second at 640 Hz
    // the crystal runs 20 ppm fast (default), so true 30 s hold a few more samples
    let n = stats.samples;
    assert_eq!(n, (seconds * 640.0 * (1.0 + 20e-6)).ceil() as u64);
    let aux = (0..n).filter(|k| k % 64 == 1).count() as u64;
    let info = (0..n).filter(|k| k % 640 == 0).count() as u64;
    assert_eq!(c.sent, n / 4 + aux + info);
}

#[test]
fn clean_channel_delivers_every_sample_with_consecutive_counters() {
    let (intact, usb, stats, _) = run(ChannelConfig::default(), 5.0);
    assert_eq!(stats.channel.lost + stats.channel.corrupted, 0);
    let mut dec = StreamDecoder::new();
    let mut input = &usb[..];
    let mut next = 0u16;
    let mut n = 0;
    while let Some(r) = dec.feed(&mut input) {
        if let Ok(UsbFrame::Radio(rx)) = r
            && let Payload::Imu(p) = rx.frame.payload()
        {
            assert_eq!(p.first_counter, next);
            next = next.wrapping_add(4);
            n += 4;
        }
    }
    assert_eq!(n as u64, stats.samples / 4 * 4);
    assert_eq!(intact.len() as u64, stats.channel.sent);
}
