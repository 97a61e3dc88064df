//! The USB receiver on a serial port, with reconnection when it is unplugged.

use std::io::{ErrorKind, Read};
use std::time::Duration;

use super::feed::Feed;

/// Longest wait between reconnection attempts.
const MAX_BACKOFF: Duration = Duration::from_secs(5);

/// What to tell a user whose port cannot be opened for lack of permission.
pub fn permission_hint(path: &str) -> String {
    format!(
        "permission denied opening {path}: add yourself to the group that owns it \
         (usually `sudo usermod -aG dialout $USER`, then log in again), or install the udev \
         rule shipped in docs/99-microimu.rules (`sudo cp docs/99-microimu.rules /etc/udev/rules.d/ \
         && sudo udevadm control --reload && sudo udevadm trigger`)"
    )
}

/// Why `path` can never be a serial port, if that is so: a directory, a regular file, or a
/// device that is not a terminal (ENOTTY) — errors no retry cures.
fn never_a_port(path: &str, e: Option<&serialport::Error>) -> Option<String> {
    match std::fs::metadata(path) {
        Ok(m) if m.is_dir() => return Some(format!("{path} is a directory, not a serial port")),
        Ok(m) if m.is_file() => {
            return Some(format!(
                "{path} is a regular file, not a serial port (replay a capture with file:{path})"
            ));
        }
        _ => {}
    }
    let text = e.map(|e| e.to_string()).unwrap_or_default();
    (text.contains("Inappropriate ioctl")
        || text.contains("Not a typewriter")
        || text.contains("ENOTTY"))
    .then(|| format!("{path} is not a serial port ({text})"))
}

/// Opens `path` once before the run starts: a port that cannot be opened fails the start
/// (with the fix for a permission problem), unless `wait` asks to retry it; a path that can
/// never be a port fails it either way.
pub fn check(path: &str, baud: u32, wait: bool) -> anyhow::Result<()> {
    if let Some(why) = never_a_port(path, None) {
        anyhow::bail!("source serial:{path}: {why}");
    }
    match serialport::new(path, baud)
        .timeout(Duration::from_millis(100))
        .open()
    {
        Ok(_) => Ok(()),
        Err(e) => {
            if let Some(why) = never_a_port(path, Some(&e)) {
                anyhow::bail!("source serial:{path}: {why}");
            }
            if wait {
                return Ok(());
            }
            let why = match e.kind {
                serialport::ErrorKind::Io(ErrorKind::PermissionDenied) => permission_hint(path),
                serialport::ErrorKind::NoDevice
                | serialport::ErrorKind::Io(ErrorKind::NotFound) => {
                    format!("{path}: no such device (receiver unplugged?)")
                }
                _ => format!("{path}: {e}"),
            };
            anyhow::bail!("source serial:{path}: {why}; --wait retries until it can be opened")
        }
    }
}

/// Reads `path` until the daemon stops; reopens with exponential backoff when the port
/// disappears or fails, reporting each attempt. A path that can never be a port ends it.
pub fn run(feed: Feed, path: String, baud: u32) {
    let mut backoff = Duration::from_millis(100);
    let mut stream = None;
    while !feed.stopping() {
        let port = serialport::new(&path, baud)
            .timeout(Duration::from_millis(100))
            .open();
        let mut port = match port {
            Ok(p) => p,
            Err(e) => {
                if let Some(why) = never_a_port(&path, Some(&e)) {
                    feed.notice(format!("{why}; not retrying"));
                    break;
                }
                let msg = match e.kind {
                    serialport::ErrorKind::Io(ErrorKind::PermissionDenied) => {
                        permission_hint(&path)
                    }
                    serialport::ErrorKind::NoDevice
                    | serialport::ErrorKind::Io(ErrorKind::NotFound) => {
                        format!(
                            "{path}: no such device (receiver unplugged?); retrying in {backoff:?}"
                        )
                    }
                    _ => format!("{path}: {e}; retrying in {backoff:?}"),
                };
                feed.notice(msg);
                std::thread::sleep(backoff);
                backoff = (backoff * 2).min(MAX_BACKOFF);
                continue;
            }
        };
        backoff = Duration::from_millis(100);
        let id = *stream.get_or_insert_with(|| feed.open(format!("serial:{path}")));
        feed.notice(format!("{path}: opened at {baud} baud"));
        let mut buf = vec![0u8; 4096];
        loop {
            if feed.stopping() {
                feed.close(id, None);
                return;
            }
            match port.read(&mut buf) {
                Ok(0) => continue,
                Ok(n) => feed.live(id, buf[..n].to_vec()),
                Err(e) if e.kind() == ErrorKind::TimedOut || e.kind() == ErrorKind::Interrupted => {
                }
                Err(e) => {
                    feed.notice(format!("{path}: read failed ({e}); reopening"));
                    break;
                }
            }
        }
    }
    if let Some(id) = stream {
        feed.close(id, None);
    }
}
