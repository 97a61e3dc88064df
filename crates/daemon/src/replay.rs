//! Replay sources: a raw USB byte capture (`.bin`) or the raw channel of an MCAP recording.

use std::io::Read;
use std::path::Path;

use super::feed::Feed;

/// Chunk size for replaying a `.bin` capture, bytes (what a serial read might deliver).
const CHUNK: usize = 4096;

/// The 8 bytes every MCAP file starts with.
const MCAP_MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// Checks before the run starts that `path` can be replayed: a readable regular file and, for
/// `.mcap`, one that starts as an MCAP file does (a damaged or foreign header fails the start
/// instead of replaying nothing).
pub fn check(path: &Path) -> anyhow::Result<()> {
    let label = format!("source file:{}", path.display());
    let meta = std::fs::metadata(path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => anyhow::anyhow!("{label}: no such file"),
        _ => anyhow::anyhow!("{label}: {e}"),
    })?;
    if meta.is_dir() {
        anyhow::bail!("{label}: is a directory (give a .bin capture or an .mcap recording)");
    }
    let mut file = std::fs::File::open(path).map_err(|e| anyhow::anyhow!("{label}: {e}"))?;
    if is_mcap(path) {
        let mut magic = [0u8; 8];
        if file.read_exact(&mut magic).is_err() || &magic != MCAP_MAGIC {
            anyhow::bail!(
                "{label}: not an MCAP file (its first bytes are not the MCAP magic); give a recording of `basestation run --record`, or rename a raw capture to .bin"
            );
        }
    }
    Ok(())
}

fn is_mcap(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("mcap"))
}

/// Replays `path`; `.mcap` files replay their raw USB channel with its original host times.
pub fn run(feed: Feed, path: &Path) {
    let label = format!("file:{}", path.display());
    if is_mcap(path) {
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
    // One stream per recorded receiver, opened in the order their bytes first appear, which is
    // the order the live daemon numbered them: the replay keeps every receiver's devices apart.
    let mut streams: std::collections::BTreeMap<u32, super::feed::StreamId> = Default::default();
    let result = recording::mcap::for_each_raw_by_receiver(
        path,
        |receiver, log_time_ns, bytes| {
            if feed.stopping() {
                return;
            }
            let id = *streams.entry(receiver).or_insert_with(|| {
                feed.open(if receiver == 0 {
                    label.clone()
                } else {
                    format!("{label} receiver {receiver}")
                })
            });
            feed.replay(id, log_time_ns as f64 * 1e-9, bytes.to_vec());
        },
        |_name, _meta| {},
    );
    let reason = result.err().map(|e| format!("{e}"));
    if streams.is_empty() {
        // Still announce the file, so that an empty recording shows up as a stream that ended.
        streams.insert(0, feed.open(label));
    }
    let mut ids: Vec<_> = streams.into_values().collect();
    let last = ids.pop();
    for id in ids {
        feed.close(id, None);
    }
    if let Some(id) = last {
        feed.close(id, reason);
    }
}
