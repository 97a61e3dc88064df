//! The base-station daemon: sources → bounded queue → per-stream pipelines → sinks.
//!
//! Reader threads (one per source, one per accepted connection) only read and hand bytes over;
//! one processing thread decodes, calibrates, tracks and collects; one recording thread encodes
//! and writes the MCAP file. Live sources never block on a full queue (they drop and count),
//! replayed and simulated sources wait (no loss).
#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used))]

pub mod correct;
pub mod engine;
pub mod feed;
pub mod live;
pub mod net;
pub mod replay;
pub mod serial;
pub mod simsource;
pub mod source;
pub mod station;
pub mod writer;
