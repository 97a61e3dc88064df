//! Replay sources: a raw USB byte capture (`.bin`) or the raw channel of an MCAP recording.

use std::io::Read;
use std::path::Path;

use super::feed::Feed;

/// Chunk size for replaying a `.bin` capture, bytes (what a serial read might deliver).
const CHUNK: usize = 4096;

/// Replays `path`; `.mcap` files replay their raw USB channel with its original host times.
pub fn run(feed: Feed, path: &Path) {
    let is_mcap = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("mcap"));
    let label = format!("file:{}", path.display());
    if is_mcap {
        replay_mcap(&feed, path, label);
    } else {
        replay_bin(&feed, path, label);
    }
}

fn replay_bin(feed: &Feed, path: &Path, label: String) {
    let mut file = match std::fs::File::open(path) {
        Ok(f) => f,
        Err(e) => {
            feed.notice(format!("{label}: cannot open: {e}"));
            return;
        }
    };
    let id = feed.open(label);
    let mut buf = vec![0u8; CHUNK];
    let mut reason = None;
    let mut offset = 0u64;
    loop {
        match file.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => {
                // A capture has no host clock; byte offsets at the nominal USB rate would be
                // invented times, so replayed bytes carry the replay clock.
                if !feed.replay(id, feed.now_s(), buf[..n].to_vec()) || feed.stopping() {
                    break;
                }
                offset += n as u64;
            }
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => {
                reason = Some(format!("read failed after {offset} bytes: {e}"));
                break;
            }
        }
    }
    feed.close(id, reason);
}

fn replay_mcap(feed: &Feed, path: &Path, label: String) {
    let id = feed.open(label.clone());
    let result = recording::mcap::for_each_raw(
        path,
        |log_time_ns, bytes| {
            if !feed.stopping() {
                feed.replay(id, log_time_ns as f64 * 1e-9, bytes.to_vec());
            }
        },
        |_name, _meta| {},
    );
    let reason = result.err().map(|e| format!("{e}"));
    feed.close(id, reason);
}
