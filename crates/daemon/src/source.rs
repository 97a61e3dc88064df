//! Where bytes come from: one syntax for every source, as `--source KIND:ADDRESS`.

use std::fmt;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::str::FromStr;

use anyhow::{Context, Result, anyhow, bail};

/// Default serial speed of the USB receiver (CDC-ACM ignores it; real UARTs do not).
pub const DEFAULT_BAUD: u32 = 921_600;

/// A byte source of the base station.
#[derive(Debug, Clone, PartialEq)]
pub enum SourceSpec {
    /// `serial:/dev/ttyACM0[,BAUD]`: the USB receiver.
    Serial {
        /// Device path.
        path: String,
        /// Baud rate.
        baud: u32,
    },
    /// `tcp:HOST:PORT`: connect to a network receiver that streams the USB bytes.
    TcpConnect(String),
    /// `tcp-listen:[ADDR:]PORT`: accept receivers connecting to us (default address 127.0.0.1);
    /// every connection is its own stream.
    TcpListen(SocketAddr),
    /// `udp:[ADDR:]PORT`: datagrams of USB bytes (default address 127.0.0.1); every sender is
    /// its own stream.
    Udp(SocketAddr),
    /// `file:REC.bin` (raw USB byte stream) or `file:REC.mcap` (its raw channel): replay.
    File(PathBuf),
    /// `sim:SCENARIO[,key=value…]`: the built-in firmware model.
    Sim {
        /// Scenario name (`basestation simulate --list`).
        scenario: String,
        /// Scenario settings as `key=value`.
        sets: Vec<String>,
    },
}

fn listen_addr(s: &str) -> Result<SocketAddr> {
    if let Ok(port) = s.parse::<u16>() {
        return Ok(SocketAddr::from(([127, 0, 0, 1], port)));
    }
    s.parse::<SocketAddr>()
        .with_context(|| format!("{s:?} is neither PORT nor ADDR:PORT"))
}

impl FromStr for SourceSpec {
    type Err = anyhow::Error;

    fn from_str(s: &str) -> Result<Self> {
        let (kind, rest) = s.split_once(':').ok_or_else(|| {
            anyhow!("source {s:?} has no kind; use serial:, tcp:, tcp-listen:, udp:, file: or sim:")
        })?;
        if rest.is_empty() {
            bail!("source {s:?} names no {kind} address");
        }
        Ok(match kind {
            "serial" => {
                let (path, baud) = match rest.rsplit_once(',') {
                    Some((p, b)) => (
                        p.to_string(),
                        b.parse()
                            .with_context(|| format!("baud rate {b:?} in {s:?}"))?,
                    ),
                    None => (rest.to_string(), DEFAULT_BAUD),
                };
                SourceSpec::Serial { path, baud }
            }
            "tcp" => {
                if !rest.contains(':') {
                    bail!("tcp source {s:?} needs HOST:PORT (to listen, use tcp-listen:PORT)");
                }
                SourceSpec::TcpConnect(rest.to_string())
            }
            "tcp-listen" => SourceSpec::TcpListen(listen_addr(rest)?),
            "udp" => SourceSpec::Udp(listen_addr(rest)?),
            "file" => SourceSpec::File(PathBuf::from(rest)),
            "sim" => {
                let mut parts = rest.split(',');
                let scenario = parts.next().unwrap_or_default().to_string();
                SourceSpec::Sim {
                    scenario,
                    sets: parts.map(str::to_string).collect(),
                }
            }
            other => bail!(
                "unknown source kind {other:?} in {s:?}; use serial:, tcp:, tcp-listen:, udp:, file: or sim:"
            ),
        })
    }
}

impl fmt::Display for SourceSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SourceSpec::Serial { path, baud } => write!(f, "serial:{path},{baud}"),
            SourceSpec::TcpConnect(a) => write!(f, "tcp:{a}"),
            SourceSpec::TcpListen(a) => write!(f, "tcp-listen:{a}"),
            SourceSpec::Udp(a) => write!(f, "udp:{a}"),
            SourceSpec::File(p) => write!(f, "file:{}", p.display()),
            SourceSpec::Sim { scenario, sets } => {
                write!(f, "sim:{scenario}")?;
                for s in sets {
                    write!(f, ",{s}")?;
                }
                Ok(())
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_every_kind() {
        assert_eq!(
            "serial:/dev/ttyACM0".parse::<SourceSpec>().unwrap(),
            SourceSpec::Serial {
                path: "/dev/ttyACM0".into(),
                baud: DEFAULT_BAUD
            }
        );
        assert_eq!(
            "serial:/dev/ttyUSB1,115200".parse::<SourceSpec>().unwrap(),
            SourceSpec::Serial {
                path: "/dev/ttyUSB1".into(),
                baud: 115_200
            }
        );
        assert_eq!(
            "tcp-listen:9000".parse::<SourceSpec>().unwrap(),
            SourceSpec::TcpListen("127.0.0.1:9000".parse().unwrap())
        );
        assert_eq!(
            "udp:0.0.0.0:9001".parse::<SourceSpec>().unwrap(),
            SourceSpec::Udp("0.0.0.0:9001".parse().unwrap())
        );
        assert_eq!(
            "sim:walk,seed=3".parse::<SourceSpec>().unwrap(),
            SourceSpec::Sim {
                scenario: "walk".into(),
                sets: vec!["seed=3".into()]
            }
        );
        assert!(matches!(
            "file:rec.mcap".parse::<SourceSpec>().unwrap(),
            SourceSpec::File(_)
        ));
    }

    #[test]
    fn bad_sources_say_what_is_wrong() {
        for bad in [
            "ttyACM0",
            "serial:",
            "tcp:9000",
            "pigeon:coop",
            "serial:/dev/x,fast",
        ] {
            let e = bad.parse::<SourceSpec>().unwrap_err().to_string();
            assert!(!e.is_empty(), "{bad}");
        }
        assert!(
            "tcp:9000"
                .parse::<SourceSpec>()
                .unwrap_err()
                .to_string()
                .contains("tcp-listen")
        );
    }
}
