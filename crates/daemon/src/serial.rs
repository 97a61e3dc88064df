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

/// Reads `path` until the daemon stops; reopens with exponential backoff when the port
/// disappears or fails, reporting each attempt.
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
