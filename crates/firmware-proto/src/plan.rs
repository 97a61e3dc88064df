//! The packet plan: why 640 samples/s fit the 500 kbaud link with margin (documentation only).
//!
//! # Framing choice
//!
//! The CC1101 packet handler is used directly: variable length, one address byte checked in
//! hardware, CRC-16/CMS appended by the radio. SimpliciTI would add 8 address bytes and a
//! 3-byte NWK header (port, device info, transaction id); protocol v1 replaces those 11 bytes
//! with 3 (address, version/type header, sequence), saving 8 bytes = 128 µs per packet
//! while keeping what they carried that we need: the packet type (SimpliciTI's port) and a
//! per-packet counter for loss detection (its transaction id).
//!
//! # On-air sizes (500 kbaud 2-FSK: 16 µs per byte)
//!
//! Every packet carries 12 bytes of preamble (8, the CC1101 recommendation at 500 kbaud)
//! and sync word (4) before the FIFO bytes.
//!
//! | type | rate | payload B | length byte | FIFO + CRC B | on air B | µs/packet | air ms/s |
//! |---|---|---|---|---|---|---|---|
//! | IMU (4 samples) | 160 /s | 50 | 53 | 56 | 68 | 1088 | 174.08 |
//! | AUX | 10 /s | 13 | 16 | 19 | 31 | 496 | 4.96 |
//! | INFO | 1 /s | 20 | 23 | 26 | 38 | 608 | 0.61 |
//! | **total** | 171 /s | | | | | | **179.65 (18.0 %)** |
//!
//! Turning the radio around costs IDLE→TX 75.2 µs per packet (CC1101 Table 34): 171 × 75.2 µs
//! = 12.86 ms/s, total 192.5 ms/s = **19.3 %** of the channel. Even with a frequency
//! synthesizer calibration before every packet (799 µs instead of 75.2 µs) the total is
//! 316.3 ms/s = 31.6 %.
//!
//! Headroom: IMU packets alone could run at 1 s / (1088 + 75.2) µs = 859.7 packets/s =
//! 3439 samples/s, **5.4 × the 640 samples/s** the sensors deliver; the sample rate is bounded
//! by the sensors and the I²C bus (≈ 30 % busy at 400 kHz), not by the radio. Sensor bytes
//! (48 per IMU packet) are 70.6 % of the IMU packet's air time.
//!
//! A naive plan with one sample per packet (14-byte payload, 32 B on air, 512 µs + 75.2 µs)
//! would need 640 × 587.2 µs = 375.8 ms/s, 37.6 % of the channel, before AUX and INFO.
//!
//! # USB load
//!
//! A decoded USB radio frame is 7 + radio frame without CRC + 2 bytes; COBS adds 1 byte (frames
//! are shorter than 254 B) and the delimiter 1 more: IMU 65 B, AUX 28 B, INFO 35 B, status
//! 25 B, so 160 × 65 + 10 × 28 + 35 + 25 = 10 740 B/s, about 1 % of a full-speed USB CDC-ACM
//! link. The test `plan_numbers_match_encoders` checks every size in this section against the
//! encoders.
