//! The microimu wire protocol, shared by the firmware model and the base station.
//!
//! Owns: radio packet layout, CRC-16 definitions, COBS USB framing, the streaming decoder.
//! Must not know: sensors' physical units, calibration, time reconstruction, I/O.
#![no_std]
