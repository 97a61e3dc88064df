//! The two CRC-16 algorithms of the link, as `crc` catalogue constants.
//!
//! Both are unreflected with xorout 0, so the CRC computed over `data || crc` (CRC big-endian,
//! as sent) is 0: [`RADIO_CRC`] and [`USB_CRC`] can check a frame including its CRC against 0.

use crc::{CRC_16_CMS, CRC_16_IBM_3740, Crc, Table};

/// CRC-16/CMS (poly 0x8005, init 0xFFFF, MSB first, xorout 0; check 0xAEE7 over `"123456789"`).
///
/// This is the CRC the CC1101/CC430 packet handler computes over length byte, address and
/// data and sends MSB first; the catalogue has no "CRC-16/CC1101" entry.
pub const RADIO_CRC: Crc<u16> = Crc::<u16>::new(&CRC_16_CMS);

/// CRC-16/IBM-3740 (CCITT-FALSE: poly 0x1021, init 0xFFFF, xorout 0; check 0x29B1).
///
/// This is what the CC430 CRC16 module gives when seeded with 0xFFFF and fed through
/// `CRCDIRB`; the receiver protects each USB frame with it.
pub const USB_CRC: Crc<u16> = Crc::<u16>::new(&CRC_16_IBM_3740);

/// [`USB_CRC`] with the slice-by-16 table: same algorithm and results, faster on a host.
///
/// The streaming decoder uses this one (see `benches/decode.rs` for the measured difference);
/// a 16 × 256-entry table (8 KiB) is too large to be worth it on the receiver MCU.
pub(crate) const USB_CRC_FAST: Crc<u16, Table<16>> = Crc::<u16, Table<16>>::new(&CRC_16_IBM_3740);

/// The algorithm check value of [`RADIO_CRC`]: CRC-16/CMS of ASCII `"123456789"`.
pub const RADIO_CRC_CHECK: u16 = 0xAEE7;

/// The algorithm check value of [`USB_CRC`]: CRC-16/IBM-3740 of ASCII `"123456789"`.
pub const USB_CRC_CHECK: u16 = 0x29B1;
