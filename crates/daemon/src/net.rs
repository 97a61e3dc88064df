//! Network receivers: TCP (connect or listen) and UDP.

use std::collections::HashMap;
use std::io::{ErrorKind, Read};
use std::net::{SocketAddr, TcpListener, TcpStream, UdpSocket};
use std::time::Duration;

use super::feed::{Feed, StreamId};

/// Reads one TCP connection, stream `id`, until it closes.
fn read_tcp(feed: &Feed, mut conn: TcpStream, id: StreamId) {
    let _ = conn.set_read_timeout(Some(Duration::from_millis(200)));
    let mut buf = vec![0u8; 16 * 1024];
    let reason = loop {
        if feed.stopping() {
            break None;
        }
        match conn.read(&mut buf) {
            Ok(0) => break None,
            Ok(n) => feed.live(id, buf[..n].to_vec()),
            Err(e)
                if matches!(
                    e.kind(),
                    ErrorKind::WouldBlock | ErrorKind::TimedOut | ErrorKind::Interrupted
                ) => {}
            Err(e) => break Some(e.to_string()),
        }
    };
    feed.close(id, reason);
}

/// Longest wait between two connection attempts.
const MAX_BACKOFF: Duration = Duration::from_secs(5);

/// The first connection of a `tcp:` source, made before the run starts so that a refused one
/// fails the start; with `wait`, a failure is left to [`connect`]'s retries.
pub fn connect_first(addr: &str, wait: bool) -> anyhow::Result<Option<TcpStream>> {
    match TcpStream::connect(addr) {
        Ok(c) => Ok(Some(c)),
        Err(_) if wait => Ok(None),
        Err(e) => anyhow::bail!(
            "source tcp:{addr}: cannot connect: {e} (is the receiver's server running at that address? --wait retries until it is)"
        ),
    }
}

/// `tcp:HOST:PORT`: a connection to a network receiver, made again with backoff whenever it
/// fails or drops, until the daemon stops; each connection is a stream of its own.
pub fn connect(feed: Feed, addr: String, first: Option<TcpStream>) {
    let mut next = first;
    let mut backoff = Duration::from_millis(100);
    while !feed.stopping() {
        let conn = match next.take() {
            Some(c) => c,
            None => match TcpStream::connect(&addr) {
                Ok(c) => c,
                Err(e) => {
                    feed.notice(format!(
                        "tcp:{addr}: cannot connect: {e}; retrying in {backoff:?}"
                    ));
                    sleep_unless_stopping(&feed, backoff);
                    backoff = (backoff * 2).min(MAX_BACKOFF);
                    continue;
                }
            },
        };
        backoff = Duration::from_millis(100);
        read_tcp(&feed, conn, feed.open(format!("tcp:{addr}")));
        if !feed.stopping() {
            feed.notice(format!("tcp:{addr}: connection closed; reconnecting"));
        }
    }
}

/// Sleeps `d`, waking early when the daemon stops.
fn sleep_unless_stopping(feed: &Feed, d: Duration) {
    let end = std::time::Instant::now() + d;
    while !feed.stopping() && std::time::Instant::now() < end {
        std::thread::sleep(Duration::from_millis(20).min(d));
    }
}

/// Binds a `tcp-listen:` source's address before the run starts (an address that cannot be
/// bound fails the start).
pub fn bind_tcp(addr: SocketAddr) -> anyhow::Result<TcpListener> {
    TcpListener::bind(addr).map_err(|e| {
        anyhow::anyhow!(
            "source tcp-listen:{addr}: cannot bind: {e} (another program on that port, or an address of another machine?)"
        )
    })
}

/// Binds a `udp:` source's address before the run starts.
pub fn bind_udp(addr: SocketAddr) -> anyhow::Result<UdpSocket> {
    UdpSocket::bind(addr).map_err(|e| {
        anyhow::anyhow!(
            "source udp:{addr}: cannot bind: {e} (another program on that port, or an address of another machine?)"
        )
    })
}

/// `tcp-listen:ADDR`: accepts connections until the daemon stops; each gets its own thread
/// and stream, numbered in the order they were accepted.
pub fn listen(feed: Feed, addr: SocketAddr, listener: TcpListener) {
    let _ = listener.set_nonblocking(true);
    feed.notice(format!("listening on tcp {addr}"));
    while !feed.stopping() {
        match listener.accept() {
            Ok((conn, peer)) => {
                let _ = conn.set_nonblocking(false);
                let _ = conn.set_nodelay(true);
                // Opened here, not in the reader thread, so that streams are numbered in
                // accept order rather than in the order their threads happen to start.
                let id = feed.open(format!("tcp {peer}"));
                let f = feed.clone();
                std::thread::spawn(move || read_tcp(&f, conn, id));
            }
            Err(e) if e.kind() == ErrorKind::WouldBlock => {
                std::thread::sleep(Duration::from_millis(20));
            }
            Err(e) => feed.notice(format!("tcp-listen:{addr}: accept failed: {e}")),
        }
    }
}

/// `udp:ADDR`: every datagram is a chunk of the sender's USB byte stream.
pub fn udp(feed: Feed, addr: SocketAddr, socket: UdpSocket) {
    let _ = socket.set_read_timeout(Some(Duration::from_millis(200)));
    feed.notice(format!("listening on udp {addr}"));
    // Bounded: a flood of spoofed senders cannot grow this without limit.
    const MAX_SENDERS: usize = 4096;
    let mut streams: HashMap<SocketAddr, u32> = HashMap::new();
    let mut buf = vec![0u8; 65_536];
    while !feed.stopping() {
        match socket.recv_from(&mut buf) {
            Ok((n, peer)) => {
                let id = match streams.get(&peer) {
                    Some(id) => *id,
                    None if streams.len() < MAX_SENDERS => {
                        let id = feed.open(format!("udp {peer}"));
                        streams.insert(peer, id);
                        id
                    }
                    None => continue,
                };
                feed.live(id, buf[..n].to_vec());
            }
            Err(e)
                if matches!(
                    e.kind(),
                    ErrorKind::WouldBlock | ErrorKind::TimedOut | ErrorKind::Interrupted
                ) => {}
            Err(e) => {
                feed.notice(format!("udp:{addr}: {e}"));
                break;
            }
        }
    }
    for id in streams.into_values() {
        feed.close(id, None);
    }
}
