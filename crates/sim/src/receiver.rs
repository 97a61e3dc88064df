//! The USB receiver: a CC1101 in RX that checks the radio CRC, deletes invalid packets (counting
//! them) and forwards valid ones as COBS USB frames, plus a status frame once per second of its
//! own clock, to any `std::io::Write`.

use std::io::{self, Write};

use firmware_proto::radio::{MAX_LENGTH_BYTE, RADIO_CRC_LEN};
use firmware_proto::usb::MAX_USB_ENCODED_LEN;
use firmware_proto::{DecodeError, RadioFrame, RadioReception, ReceiverStatus, UsbFrame};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::clock::ReceiverClock;

/// What the receiver counted, plus bytes written.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ReceiverCounts {
    /// Status counters as sent in status frames (wrapping u32 on the wire; exact here).
    pub forwarded: u64,
    /// Packets dropped for a failed radio CRC.
    pub crc_failures: u64,
    /// Packets dropped for a bad length byte or format.
    pub format_failures: u64,
    /// Status frames sent.
    pub status_frames: u64,
    /// Bytes written to the USB stream.
    pub bytes_written: u64,
}

/// The receiver.
pub struct Receiver<W: Write> {
    out: W,
    clock: ReceiverClock,
    rssi_raw: i8,
    lqi: u8,
    rng: ChaCha8Rng,
    counts: ReceiverCounts,
    next_status_s: f64,
    rx: [u8; 1 + MAX_LENGTH_BYTE as usize + RADIO_CRC_LEN],
}

impl<W: Write> Receiver<W> {
    /// A receiver writing to `out`; `rssi_dbm` is reported for every packet (CC1101:
    /// raw = 2·(dBm + 74)), `lqi` likewise (0..=127).
    pub fn new(out: W, clock: ReceiverClock, rssi_dbm: f64, lqi: u8, rng: ChaCha8Rng) -> Self {
        let rssi_raw = (2.0 * (rssi_dbm + 74.0)).round().clamp(-128.0, 127.0) as i8;
        Self {
            out,
            clock,
            rssi_raw,
            lqi: lqi & 0x7F,
            rng,
            counts: ReceiverCounts::default(),
            next_status_s: 1.0,
            rx: [0; 1 + MAX_LENGTH_BYTE as usize + RADIO_CRC_LEN],
        }
    }

    /// Counters so far.
    pub fn counts(&self) -> &ReceiverCounts {
        &self.counts
    }

    /// The output, e.g. to flush it.
    pub fn get_mut(&mut self) -> &mut W {
        &mut self.out
    }

    /// Consume the receiver, returning the output.
    pub fn into_inner(self) -> W {
        self.out
    }

    fn write_frame(&mut self, frame: &UsbFrame<'_>) -> io::Result<()> {
        let mut wire = [0u8; MAX_USB_ENCODED_LEN];
        let n = frame
            .encode(&mut wire)
            .map_err(|e| io::Error::other(format!("USB frame encoding failed: {e}")))?;
        self.out.write_all(&wire[..n])?;
        self.counts.bytes_written += n as u64;
        Ok(())
    }

    /// Emit the status frames due up to true time `t` (one per second of receiver time).
    pub fn advance_to(&mut self, t: f64) -> io::Result<()> {
        while t >= self.next_status_s {
            let ts = self.clock.timestamp_us(self.next_status_s);
            let c = self.counts;
            let status = ReceiverStatus {
                timestamp_us: ts,
                packets_forwarded: c.forwarded as u32,
                radio_crc_failures: c.crc_failures as u32,
                radio_format_failures: c.format_failures as u32,
                rx_fifo_overflows: 0,
            };
            self.write_frame(&UsbFrame::Status(status))?;
            self.counts.status_frames += 1;
            self.next_status_s += 1.0;
        }
        Ok(())
    }

    /// A packet whose last bit arrived at true time `t_end` with the over-air bytes `air`
    /// (length byte .. CRC, possibly corrupted by the channel).
    pub fn receive(&mut self, t_end: f64, air: &[u8]) -> io::Result<()> {
        self.advance_to(t_end)?;
        let Some(&len) = air.first() else {
            self.counts.format_failures += 1;
            return Ok(());
        };
        if !(3..=MAX_LENGTH_BYTE).contains(&len) {
            // the packet handler rejects lengths beyond PKTLEN; too short for address+header+seq
            self.counts.format_failures += 1;
            return Ok(());
        }
        // the radio reads as many bytes as the (possibly corrupted) length byte says; bytes
        // beyond what was sent are channel noise
        let n = 1 + len as usize + RADIO_CRC_LEN;
        let copy = n.min(air.len());
        self.rx[..copy].copy_from_slice(&air[..copy]);
        for b in &mut self.rx[copy..n] {
            *b = self.rng.random();
        }
        let rx = self.rx;
        match RadioFrame::parse_with_crc(&rx[..n]) {
            Ok(frame) => {
                let reception = RadioReception {
                    timestamp_us: self.clock.timestamp_us(t_end),
                    rssi_raw: self.rssi_raw,
                    lqi_status: 0x80 | self.lqi,
                    frame,
                };
                self.write_frame(&UsbFrame::Radio(reception))?;
                self.counts.forwarded += 1;
            }
            Err(DecodeError::BadRadioCrc) => self.counts.crc_failures += 1,
            Err(_) => self.counts.format_failures += 1,
        }
        Ok(())
    }
}
