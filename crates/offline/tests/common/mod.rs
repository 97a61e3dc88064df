//! Shared helpers: runs of the device model, and recordings written in each input format.
#![allow(dead_code)]

use std::path::Path;

use offline::simulate::{self, Scenario, SimulatedAll};
use recording::mcap::{Recorder, RecorderOptions, SessionInfo};

/// Runs built-in `scenario` with `sets`, everything kept in memory.
pub fn sim(scenario: &str, seed: u64, sets: &[&str]) -> (Scenario, SimulatedAll) {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let sc = simulate::scenario(scenario, Some(seed), &sets).unwrap();
    let all = simulate::simulate(&sc).unwrap();
    (sc, all)
}

/// Records `raw` as the `/usb/raw` channel of an MCAP file, in USB-read-sized pieces 20 ms of
/// log time apart (so a few seconds of data make several chunks).
pub fn write_mcap(path: &Path, raw: &[u8]) {
    let session = SessionInfo::now("offline tests", "sim");
    let mut rec = Recorder::create(path, &session, RecorderOptions::default()).unwrap();
    for (k, piece) in raw.chunks(509).enumerate() {
        rec.write_raw(1_700_000_000_000_000_000 + k as u64 * 20_000_000, piece)
            .unwrap();
    }
    rec.finish().unwrap();
}

/// Ignores notices.
pub fn quiet() -> impl FnMut(offline::Notice) {
    |_| {}
}

/// The columns `names` of a recording as triples.
pub fn triples(rec: &recording::Recording, names: [&str; 3]) -> Vec<[f64; 3]> {
    let [x, y, z] = rec.require3(names).unwrap();
    (0..x.len()).map(|i| [x[i], y[i], z[i]]).collect()
}
