//! Load generator for the daemon benchmark (`benches/daemon_load.sh`): N simulated devices at
//! 640 samples/s, spread over R receivers, each receiver one TCP connection to a daemon listening
//! with `--source tcp-listen:…`.
//!
//! The firmware model's `walk` is simulated once (clean channel) and its USB frames are
//! re-addressed for every device, so that generating 1000 devices costs a copy, not 1000
//! simulations; the sender paces every device's frames by their receiver time stamps.
//!
//! Independent devices are not phase-locked: each device's packets are offset by its share of
//! one packet period (6.25 ms at 640 Hz, 4 samples per packet), so that their arrivals spread
//! over the period as those of devices switched on at different times do. `--synchronous`
//! sends every device's packet at the same instant instead (the worst case: one burst of N
//! packets every 6.25 ms).

use std::io::Write;
use std::net::TcpStream;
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
}

/// One device's frames: (send time s, encoded USB bytes).
type DeviceFrames = Vec<(f64, Vec<u8>)>;

/// One USB frame of the template device: its time offset and its decoded content.
struct Template {
    t_s: f64,
    /// `Some((timestamp, rssi, lqi, radio frame bytes))` for radio frames, `None` for status.
    radio: Option<(u32, i8, u8, Vec<u8>)>,
    encoded: Vec<u8>,
}

fn template(seconds: f64) -> Result<Vec<Template>> {
    let file = sim::scenario::ScenarioFile::resolve(
        sim::scenario::builtin("walk").context("no walk scenario")?,
        "walk",
        &["channel.loss=0".into(), "channel.ber=0".into()],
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
                r.frame.as_bytes().to_vec(),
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

/// Frames of device `address`, to be sent `phase_s` after their template time.
fn device_stream(tpl: &[Template], address: u8, first: bool, phase_s: f64) -> Result<DeviceFrames> {
    let mut out = Vec::with_capacity(tpl.len());
    let mut radio = [0u8; 96];
    let mut wire = [0u8; 128];
    for f in tpl {
        match &f.radio {
            None if first => out.push((f.t_s + phase_s, f.encoded.clone())),
            None => {}
            Some((ts, rssi, lqi, bytes)) => {
                let mut p = RadioFrame::parse(bytes)?.to_packet();
                p.address = address;
                let n = p.encode_without_crc(&mut radio)?;
                let rx = RadioReception {
                    timestamp_us: *ts,
                    rssi_raw: *rssi,
                    lqi_status: *lqi,
                    frame: RadioFrame::parse(&radio[..n])?,
                };
                let m = UsbFrame::Radio(rx).encode(&mut wire)?;
                out.push((f.t_s + phase_s, wire[..m].to_vec()));
            }
        }
    }
    Ok(out)
}

fn send(addr: &str, devices: Vec<DeviceFrames>, start: Instant) -> Result<u64> {
    let mut sock = TcpStream::connect(addr).with_context(|| format!("connecting {addr}"))?;
    sock.set_nodelay(true)?;
    let mut next = vec![0usize; devices.len()];
    let mut buf = Vec::with_capacity(1 << 16);
    let mut sent = 0u64;
    loop {
        let now = start.elapsed().as_secs_f64();
        let mut left = false;
        buf.clear();
        for (d, frames) in devices.iter().enumerate() {
            while let Some((t, bytes)) = frames.get(next[d]) {
                if *t > now {
                    break;
                }
                buf.extend_from_slice(bytes);
                next[d] += 1;
            }
            left |= next[d] < frames.len();
        }
        if !buf.is_empty() {
            sock.write_all(&buf)?;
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
    let tpl = template(a.seconds)?;
    let samples_per_device: usize = tpl.iter().filter(|f| f.radio.is_some()).count();
    let mut per_rx: Vec<Vec<DeviceFrames>> = (0..receivers).map(|_| Vec::new()).collect();
    for d in 0..a.devices {
        let (rx, k) = (d % receivers, d / receivers);
        let phase = if a.synchronous {
            0.0
        } else {
            PACKET_PERIOD_S * d as f64 / a.devices as f64
        };
        per_rx[rx].push(device_stream(&tpl, (k + 1) as u8, k == 0, phase)?);
    }
    eprintln!(
        "loadgen: {} devices on {receivers} receivers, {:.0} s each ({} radio frames per device), {}, sending to {}",
        a.devices,
        a.seconds,
        samples_per_device,
        if a.synchronous {
            "synchronous"
        } else {
            "phases spread over a packet period"
        },
        a.connect
    );
    let start = Instant::now();
    let handles: Vec<_> = per_rx
        .into_iter()
        .map(|devs| {
            let addr = a.connect.clone();
            std::thread::spawn(move || send(&addr, devs, start))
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
