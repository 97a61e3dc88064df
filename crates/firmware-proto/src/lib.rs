//! The microimu wire protocol v1, shared by the firmware model, the receiver model and the
//! base station.
//!
//! Owns: the radio frame layout and its packet types ([`radio`], [`payload`]), the two
//! CRC-16 definitions ([`crc`]), the COBS-framed USB frames of the receiver ([`usb`]), the
//! streaming decoder of the USB byte stream ([`stream`]), the datasheet scale factors from
//! raw counts to SI units ([`nominal`]) and the packet plan ([`plan`]).
//!
//! Must not know: calibration, time reconstruction, sensor simulation, I/O. It is `no_std`
//! without allocation; encoders write into caller buffers, decoders borrow their input.
//! No input makes a decoder panic, loop or allocate.
//!
//! ```
//! use firmware_proto::{ImuPayload, ImuSample, Payload, RadioPacket, RadioReception,
//!     StreamDecoder, UsbFrame, radio::RadioFrame};
//!
//! // Firmware: four samples into one radio packet, CRC appended as the CC1101 does.
//! let imu = ImuPayload {
//!     first_counter: 1000,
//!     samples: [ImuSample::from_raw([0, 0, 2048], [10, -10, 0]); 4],
//! };
//! let packet = RadioPacket { address: 0x01, sequence: 7, payload: Payload::Imu(imu) };
//! let mut air = [0u8; 64];
//! let n = packet.encode(&mut air)?;
//!
//! // Receiver: check the radio CRC, forward with its own fields over USB.
//! let frame = RadioFrame::parse_with_crc(&air[..n])?;
//! let usb = UsbFrame::Radio(RadioReception {
//!     timestamp_us: 123_456, rssi_raw: -40, lqi_status: 0x80 | 12, frame,
//! });
//! let mut wire = [0u8; firmware_proto::usb::MAX_USB_ENCODED_LEN];
//! let m = usb.encode(&mut wire)?;
//!
//! // Base station: decode the byte stream, any chunking.
//! let mut decoder = StreamDecoder::new();
//! let mut input = &wire[..m];
//! let Some(Ok(UsbFrame::Radio(rx))) = decoder.feed(&mut input) else { panic!() };
//! assert_eq!(rx.frame.to_packet(), packet);
//! assert_eq!(rx.timestamp_us, 123_456);
//! # Ok::<(), Box<dyn core::error::Error>>(())
//! ```
//!
//! Wire format summary (see the crate README for the field tables): radio frame
//! `len | addr | ver<<4|type | seq | payload | CRC-16/CMS BE`; USB frame
//! `COBS(kind | timestamp_us u32 LE | rssi | lqi | radio frame without CRC | CRC-16/IBM-3740 BE) 00`.
#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used))]
#![no_std]
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod crc;
pub mod error;
pub mod nominal;
pub mod payload;
pub mod plan;
pub mod radio;
pub mod stream;
pub mod usb;

pub use crate::crc::{RADIO_CRC, USB_CRC};
pub use crate::error::{DecodeError, EncodeError};
pub use crate::payload::{
    AuxPayload, ImuPayload, ImuRecord, ImuSample, InfoPayload, PacketType, Payload,
};
pub use crate::radio::{RadioFrame, RadioPacket};
pub use crate::stream::{DecoderStats, StreamDecoder};
pub use crate::usb::{RadioReception, ReceiverStatus, UsbFrame};

#[cfg(test)]
mod tests;
