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

/// `tcp:HOST:PORT`: one connection to a network receiver.
pub fn connect(feed: Feed, addr: String) {
    match TcpStream::connect(&addr) {
        Ok(conn) => read_tcp(&feed, conn, feed.open(format!("tcp:{addr}"))),
        Err(e) => feed.notice(format!("tcp:{addr}: cannot connect: {e}")),
    }
}

/// `tcp-listen:ADDR`: accepts connections until the daemon stops; each gets its own thread
/// and stream, numbered in the order they were accepted.
pub fn listen(feed: Feed, addr: SocketAddr) {
    let listener = match TcpListener::bind(addr) {
        Ok(l) => l,
        Err(e) => {
            feed.notice(format!("tcp-listen:{addr}: cannot bind: {e}"));
            return;
        }
    };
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
pub fn udp(feed: Feed, addr: SocketAddr) {
    let socket = match UdpSocket::bind(addr) {
        Ok(s) => s,
        Err(e) => {
            feed.notice(format!("udp:{addr}: cannot bind: {e}"));
            return;
        }
    };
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
