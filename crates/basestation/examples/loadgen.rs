//! Load generator for the daemon benchmark (`benches/daemon_load.sh`): N simulated devices at
//! 640 samples/s, spread over R receivers, each receiver one TCP connection to a daemon listening
//! with `--source tcp-listen:…`, or with `--udp` one UDP socket sending datagrams of whole USB
//! frames to a daemon on `--source udp:…` (UDP drops what a full socket buffer cannot take; the
//! daemon then reports the missing samples as gaps, and the benchmark as loss).
//!
//! The firmware model's `walk` is simulated once (clean channel) and its USB frames are
//! re-addressed for every device as they are sent, so that generating 1000 devices costs an
//! encode per frame, not 1000 simulations; the sender paces every device's frames by their
//! receiver time stamps. Frames are not stored per device: a generator that streamed 1000
//! devices' precomputed frames (≈ 100 MB for 10 s) through the shared L3 cache evicted the
//! daemon's state on the other core, which a real USB receiver does not.
//!
//! Independent devices are not phase-locked: each device's packets are offset by its share of
//! one packet period (6.25 ms at 640 Hz, 4 samples per packet), so that their arrivals spread
//! over the period as those of devices switched on at different times do. `--synchronous`
//! sends every device's packet at the same instant instead (the worst case: one burst of N
//! packets every 6.25 ms).
//!
//! Nor do independent pedestrians walk in step. With one template every device would be in
//! stance at the same moment, and the daemon's load would swing with the gait: a ZUPT update on
//! every device's every sample for 0.44 s, then none for 0.66 s. So `--gaits K` (default 16)
//! simulates K walks that start moving at times spread over one stride (initial rest 2 s plus
//! k/K of a stride) with cadences spread over ±5 %, each with its own seed, and deals them to
//! the devices in turn. `--gaits 1` is the lock-step worst case.

use std::io::Write;
use std::net::{TcpStream, UdpSocket};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::Parser;
use firmware_proto::{RadioFrame, RadioReception, StreamDecoder, UsbFrame};

#[derive(Parser)]
struct Args {
    /// Devices in total.
    #[arg(long)]
    devices: usize,
    /// Receivers (TCP connections); devices are dealt round-robin, at most 254 per receiver.
    #[arg(long, default_value_t = 0)]
    receivers: usize,
    /// Daemon address (`basestation run --source tcp-listen:ADDR`).
    #[arg(long, default_value = "127.0.0.1:7700")]
    connect: String,
    /// Seconds of data per device (the walk is 67 s long).
    #[arg(long, default_value_t = 20.0)]
    seconds: f64,
    /// All devices send in the same instant (no phase spread).
    #[arg(long)]
    synchronous: bool,
    /// Distinct walks (start time within a stride, cadence, seed) dealt to the devices in
    /// turn; 1: every device walks in step.
    #[arg(long, default_value_t = 16)]
    gaits: usize,
    /// Send UDP datagrams (one socket per receiver) instead of TCP.
    #[arg(long)]
    udp: bool,
}

/// Largest datagram sent (bytes), below the 65 507 of UDP over IPv4.
const MAX_DATAGRAM: usize = 60_000;

/// Where one receiver's bytes go.
enum Link {
    Tcp(TcpStream),
    /// Each datagram holds whole frames, as a network receiver would send them.
    Udp(UdpSocket),
}

impl Link {
    fn open(addr: &str, udp: bool) -> Result<Self> {
        if udp {
            let s = UdpSocket::bind("127.0.0.1:0")?;
            s.connect(addr).with_context(|| format!("UDP to {addr}"))?;
            Ok(Link::Udp(s))
        } else {
            let s = TcpStream::connect(addr).with_context(|| format!("connecting {addr}"))?;
            s.set_nodelay(true)?;
            Ok(Link::Tcp(s))
        }
    }

    fn send(&mut self, buf: &[u8]) -> Result<()> {
        match self {
            Link::Tcp(s) => s.write_all(buf)?,
            Link::Udp(s) => {
                let mut rest = buf;
                while !rest.is_empty() {
                    // Cut after the last frame delimiter (0) that fits.
                    let cut = if rest.len() <= MAX_DATAGRAM {
                        rest.len()
                    } else {
                        rest[..MAX_DATAGRAM]
                            .iter()
                            .rposition(|&b| b == 0)
                            .map_or(MAX_DATAGRAM, |i| i + 1)
                    };
                    s.send(&rest[..cut])?;
                    rest = &rest[cut..];
                }
            }
        }
        Ok(())
    }
}

/// The walk scenario's stride period (s), around which the gaits' cadences are spread.
const STRIDE_PERIOD_S: f64 = 1.1;

/// One USB frame of the template device: its time offset and its decoded content.
struct Template {
    t_s: f64,
    /// `Some((timestamp, rssi, lqi, packet))` for radio frames, `None` for status.
    radio: Option<(u32, i8, u8, firmware_proto::RadioPacket)>,
    encoded: Vec<u8>,
}

/// Gait `k` of `gaits`: its walk's frames up to `seconds`.
fn template(seconds: f64, k: usize, gaits: usize) -> Result<Vec<Template>> {
    let share = if gaits > 1 {
        k as f64 / (gaits - 1) as f64
    } else {
        0.5
    };
    let start_rest = 2.0 + STRIDE_PERIOD_S * k as f64 / gaits as f64;
    let period = STRIDE_PERIOD_S * (0.95 + 0.1 * share);
    let file = sim::scenario::ScenarioFile::resolve(
        sim::scenario::builtin("walk").context("no walk scenario")?,
        "walk",
        &[
            "channel.loss=0".into(),
            "channel.ber=0".into(),
            format!("seed={}", 1 + k),
            format!("motion.start_rest_s={start_rest}"),
            format!("motion.stride_period_s={period}"),
        ],
    )?;
    let exp = sim::scenario::Experiment::new(file, "walk")?;
    let (_, bytes) = exp.run(Vec::new(), |_, _| {})?;
    let mut out = Vec::new();
    let mut dec = StreamDecoder::new();
    let mut t0 = None;
    let mut wire = [0u8; 128];
    dec.feed_all(&bytes, |f| {
        let Ok(frame) = f else { return };
        let ts = match &frame {
            UsbFrame::Radio(r) => r.timestamp_us,
            UsbFrame::Status(s) => s.timestamp_us,
        };
        let t = f64::from(ts.wrapping_sub(*t0.get_or_insert(ts))) * 1e-6;
        if t > seconds {
            return;
        }
        let Ok(n) = frame.encode(&mut wire) else {
            return;
        };
        let radio = match &frame {
            UsbFrame::Radio(r) => Some((
                r.timestamp_us,
                r.rssi_raw,
                r.lqi_status,
                r.frame.to_packet(),
            )),
            UsbFrame::Status(_) => None,
        };
        out.push(Template {
            t_s: t,
            radio,
            encoded: wire[..n].to_vec(),
        });
    });
    Ok(out)
}

/// The template's frames re-addressed to `address`: (send time, encoded bytes) per frame;
/// status frames only for the receiver's first device.
/// One packet period at 640 Hz with 4 samples per packet, s.
const PACKET_PERIOD_S: f64 = 4.0 / 640.0;

/// One device of a receiver: its address, its phase (s) and whether it also carries the
/// receiver's own status frames.
struct Device {
    address: u8,
    phase_s: f64,
    first: bool,
    /// Which walk this device sends.
    gait: usize,
}

/// Appends template frame `f` as sent for device `d` (nothing for another device's share of
/// the receiver status frames).
fn encode_for(f: &Template, d: &Device, out: &mut Vec<u8>) -> Result<()> {
    let mut radio = [0u8; 96];
    let mut wire = [0u8; 128];
    match &f.radio {
        None if d.first => out.extend_from_slice(&f.encoded),
        None => {}
        Some((ts, rssi, lqi, packet)) => {
            let mut p = *packet;
            p.address = d.address;
            let n = p.encode_without_crc(&mut radio)?;
            let rx = RadioReception {
                timestamp_us: *ts,
                rssi_raw: *rssi,
                lqi_status: *lqi,
                frame: RadioFrame::parse(&radio[..n])?,
            };
            let m = UsbFrame::Radio(rx).encode(&mut wire)?;
            out.extend_from_slice(&wire[..m]);
        }
    }
    Ok(())
}

fn send(
    mut sock: Link,
    tpls: &[Vec<Template>],
    devices: Vec<Device>,
    start: Instant,
) -> Result<u64> {
    let mut next = vec![0usize; devices.len()];
    let mut buf = Vec::with_capacity(1 << 16);
    let mut sent = 0u64;
    loop {
        let now = start.elapsed().as_secs_f64();
        let mut left = false;
        buf.clear();
        for (i, d) in devices.iter().enumerate() {
            let tpl = &tpls[d.gait];
            while let Some(f) = tpl.get(next[i]) {
                if f.t_s + d.phase_s > now {
                    break;
                }
                encode_for(f, d, &mut buf)?;
                next[i] += 1;
            }
            left |= next[i] < tpl.len();
        }
        if !buf.is_empty() {
            sock.send(&buf)?;
            sent += buf.len() as u64;
        }
        if !left {
            return Ok(sent);
        }
        std::thread::sleep(Duration::from_millis(1));
    }
}

fn main() -> Result<()> {
    let a = Args::parse();
    let receivers = if a.receivers == 0 {
        a.devices.div_ceil(200).max(1)
    } else {
        a.receivers
    };
    if a.devices.div_ceil(receivers) > 254 {
        bail!("at most 254 devices per receiver (addresses 1–254): use more --receivers");
    }
    if a.gaits == 0 {
        bail!("--gaits must be at least 1");
    }
    let tpls = (0..a.gaits)
        .map(|k| template(a.seconds, k, a.gaits))
        .collect::<Result<Vec<_>>>()?;
    let frames_per_device: usize = tpls[0].iter().filter(|f| f.radio.is_some()).count();
    if let Some(t) = tpls
        .iter()
        .find(|t| t.iter().filter(|f| f.radio.is_some()).count() != frames_per_device)
    {
        bail!(
            "the gaits' walks differ in frames ({} vs {frames_per_device}): is --seconds longer than the walk?",
            t.iter().filter(|f| f.radio.is_some()).count()
        );
    }
    let mut per_rx: Vec<Vec<Device>> = (0..receivers).map(|_| Vec::new()).collect();
    for d in 0..a.devices {
        let (rx, k) = (d % receivers, d / receivers);
        let phase = if a.synchronous {
            0.0
        } else {
            PACKET_PERIOD_S * d as f64 / a.devices as f64
        };
        per_rx[rx].push(Device {
            address: (k + 1) as u8,
            phase_s: phase,
            first: k == 0,
            gait: d % a.gaits,
        });
    }
    eprintln!(
        "loadgen: {} devices on {receivers} receivers, {:.0} s each ({} radio frames per device), {} gaits, {}, sending to {}",
        a.devices,
        a.seconds,
        frames_per_device,
        a.gaits,
        if a.synchronous {
            "synchronous"
        } else {
            "phases spread over a packet period"
        },
        a.connect
    );
    if a.udp {
        eprintln!("loadgen: over UDP, {MAX_DATAGRAM} B datagrams at most");
    }
    let tpl = std::sync::Arc::new(tpls);
    // Every link is open before the clock starts, so that no receiver starts late.
    let links = (0..receivers)
        .map(|_| Link::open(&a.connect, a.udp))
        .collect::<Result<Vec<_>>>()?;
    let start = Instant::now();
    let handles: Vec<_> = per_rx
        .into_iter()
        .zip(links)
        .map(|(devs, link)| {
            let tpl = tpl.clone();
            std::thread::spawn(move || send(link, &tpl, devs, start))
        })
        .collect();
    let mut total = 0;
    for h in handles {
        match h.join() {
            Ok(r) => total += r?,
            Err(_) => bail!("a sender thread panicked"),
        }
    }
    eprintln!(
        "loadgen: sent {total} bytes in {:.1} s",
        start.elapsed().as_secs_f64()
    );
    Ok(())
}
