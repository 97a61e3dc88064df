//! Scenario files: TOML with defaults (`crates/sim/scenarios/*.toml`), `key=value` overrides, and
//! the experiment they describe (motion + field + device + channel + receiver), deterministic from
//! a seed.
//!
//! Resolution: the full default configuration of the file's motion type is serialised to a TOML
//! table, the file is merged onto it, then each override; every key must already exist, so a typo
//! is an error naming the key rather than a silently ignored setting. Aliases: `rate_hz` =
//! `device.rate_hz`; `duration_s` (top level) truncates or, for `static`, sets the run length.

use std::io::Write;

use motion::{Motion, ScenarioConfig, TruthSample};
use nalgebra::{UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use toml::{Table, Value};

use crate::channel::{Channel, ChannelConfig};
use crate::clock::ReceiverClock;
use crate::device::{Device, DeviceConfig, UnitParams, channel_rng, receiver_rng};
use crate::receiver::Receiver;
use crate::run::{RunError, RunStats, run};
use crate::sensors::Stimulus;

/// The built-in scenario files, by name.
pub const BUILTIN: [(&str, &str); 6] = [
    ("static", include_str!("../scenarios/static.toml")),
    ("cube", include_str!("../scenarios/cube.toml")),
    ("turntable", include_str!("../scenarios/turntable.toml")),
    (
        "mag-rotation",
        include_str!("../scenarios/mag-rotation.toml"),
    ),
    (
        "climate-chamber",
        include_str!("../scenarios/climate-chamber.toml"),
    ),
    ("walk", include_str!("../scenarios/walk.toml")),
];

/// Text of a built-in scenario.
pub fn builtin(name: &str) -> Option<&'static str> {
    BUILTIN.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}

/// The Earth field at the experiment site.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FieldConfig {
    /// Total intensity, µT.
    pub strength_ut: f64,
    /// Inclination (dip) below the horizontal, degrees (positive: field points down).
    pub dip_deg: f64,
    /// Declination east of the navigation frame's +y axis (north), degrees.
    pub declination_deg: f64,
}

impl Default for FieldConfig {
    fn default() -> Self {
        // central Germany (the paper's lab), WMM-scale values: ≈ 49 µT, 65° dip, 3° E
        Self {
            strength_ut: 49.0,
            dip_deg: 65.0,
            declination_deg: 3.0,
        }
    }
}

impl FieldConfig {
    /// Field in the navigation frame (x east, y north, z up), µT.
    pub fn field_n(&self) -> Vector3<f64> {
        let (si, ci) = self.dip_deg.to_radians().sin_cos();
        let (sd, cd) = self.declination_deg.to_radians().sin_cos();
        self.strength_ut * Vector3::new(ci * sd, ci * cd, -si)
    }
}

/// The receiver's settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReceiverConfig {
    /// Receiver crystal error, ppm.
    pub clock_ppm: f64,
    /// Receiver clock at true time 0, µs.
    pub clock_offset_us: f64,
    /// Reported RSSI, dBm.
    pub rssi_dbm: f64,
    /// Reported LQI (0..=127).
    pub lqi: u8,
}

impl Default for ReceiverConfig {
    fn default() -> Self {
        Self {
            clock_ppm: -10.0,
            clock_offset_us: 0.0,
            rssi_dbm: -60.0,
            lqi: 10,
        }
    }
}

/// A scenario file, resolved.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// One line saying what the experiment is.
    pub description: String,
    /// Seed of every random draw (unit parameters, noise, channel, motion variation).
    pub seed: u64,
    /// Run length, s; 0 = the whole motion.
    pub duration_s: f64,
    /// The kinematic ground truth (crate `motion`), tagged by `scenario = "<name>"`.
    pub motion: ScenarioConfig,
    /// Magnetic field.
    pub field: FieldConfig,
    /// The unit: error spreads, clock, rate.
    pub device: DeviceConfig,
    /// Radio channel.
    pub channel: ChannelConfig,
    /// USB receiver.
    pub receiver: ReceiverConfig,
}

/// Why a scenario could not be built.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// Not valid TOML.
    #[error("{file}: {msg}")]
    Toml {
        /// File name for the message.
        file: String,
        /// Parser message (with line and column).
        msg: String,
    },
    /// A key that no scenario setting has.
    #[error("{file}: unknown key `{key}` (see `basestation simulate --list`)")]
    UnknownKey {
        /// File name.
        file: String,
        /// The dotted key.
        key: String,
    },
    /// A `--set` argument without `=`.
    #[error("override `{0}` is not of the form key=value")]
    BadOverride(String),
    /// The motion crate rejected the configuration.
    #[error("{file}: {msg}")]
    Motion {
        /// File name.
        file: String,
        /// Its message.
        msg: String,
    },
    /// The device could not be built.
    #[error("{0}")]
    Device(#[from] crate::device::DeviceError),
}

fn defaults_for(name: &str) -> Option<ScenarioFile> {
    Some(ScenarioFile {
        description: String::new(),
        seed: 1,
        duration_s: 0.0,
        motion: ScenarioConfig::default_for(name).ok()?,
        field: FieldConfig::default(),
        device: DeviceConfig::default(),
        channel: ChannelConfig::default(),
        receiver: ReceiverConfig::default(),
    })
}

fn merge(base: &mut Table, over: &Table, prefix: &str, file: &str) -> Result<(), ScenarioError> {
    for (k, v) in over {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match (base.get_mut(k), v) {
            (Some(Value::Table(b)), Value::Table(o)) => merge(b, o, &key, file)?,
            (Some(slot), v) => *slot = v.clone(),
            (None, _) => {
                return Err(ScenarioError::UnknownKey {
                    file: file.to_owned(),
                    key,
                });
            }
        }
    }
    Ok(())
}

fn parse_value(text: &str) -> Value {
    // a TOML literal if it parses as one (numbers, booleans, arrays, quoted strings), else a bare string
    match format!("v = {text}").parse::<Table>() {
        Ok(mut t) => t
            .remove("v")
            .unwrap_or_else(|| Value::String(text.to_owned())),
        Err(_) => Value::String(text.to_owned()),
    }
}

fn set_path(base: &mut Table, key: &str, value: Value, file: &str) -> Result<(), ScenarioError> {
    let unknown = || ScenarioError::UnknownKey {
        file: file.to_owned(),
        key: key.to_owned(),
    };
    let parts: Vec<&str> = key.split('.').collect();
    let (last, path) = parts.split_last().ok_or_else(unknown)?;
    let mut cur: &mut Value = base.get_mut(parts[0]).ok_or_else(unknown)?;
    if path.is_empty() {
        *cur = value;
        return Ok(());
    }
    for p in &path[1..] {
        cur = step(cur, p).ok_or_else(unknown)?;
    }
    let slot = step(cur, last).ok_or_else(unknown)?;
    *slot = value;
    Ok(())
}

fn step<'a>(v: &'a mut Value, p: &str) -> Option<&'a mut Value> {
    match v {
        Value::Table(t) => t.get_mut(p),
        Value::Array(a) => a.get_mut(p.parse::<usize>().ok()?),
        _ => None,
    }
}

fn flatten(prefix: &str, v: &Value, out: &mut Vec<(String, String)>) {
    match v {
        Value::Table(t) => {
            for (k, v) in t {
                let key = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                flatten(&key, v, out);
            }
        }
        Value::Array(a) if a.iter().all(|x| matches!(x, Value::Table(_))) && !a.is_empty() => {
            for (i, x) in a.iter().enumerate() {
                flatten(&format!("{prefix}.{i}"), x, out);
            }
        }
        other => out.push((prefix.to_owned(), other.to_string())),
    }
}

impl ScenarioFile {
    /// Resolve scenario text (named `file` in messages) with `overrides` (`key=value`).
    pub fn resolve(text: &str, file: &str, overrides: &[String]) -> Result<Self, ScenarioError> {
        let toml_err = |e: &dyn std::fmt::Display| ScenarioError::Toml {
            file: file.to_owned(),
            msg: e.to_string(),
        };
        let user: Table = text.parse().map_err(|e: toml::de::Error| toml_err(&e))?;
        let name = user
            .get("motion")
            .and_then(|m| m.get("scenario"))
            .and_then(Value::as_str)
            .ok_or_else(|| toml_err(&"missing `[motion] scenario = \"<name>\"`"))?;
        let defaults = defaults_for(name).ok_or_else(|| {
            toml_err(&format!(
                "unknown motion scenario `{name}` (one of {:?})",
                ScenarioConfig::NAMES
            ))
        })?;
        let mut base = Table::try_from(&defaults).map_err(|e| toml_err(&e))?;
        merge(&mut base, &user, "", file)?;
        for o in overrides {
            let (k, v) = o
                .split_once('=')
                .ok_or_else(|| ScenarioError::BadOverride(o.clone()))?;
            let k = k.trim();
            let k = if k == "rate_hz" { "device.rate_hz" } else { k };
            set_path(&mut base, k, parse_value(v.trim()), file)?;
        }
        let mut s: ScenarioFile = base.try_into().map_err(|e: toml::de::Error| toml_err(&e))?;
        if let ScenarioConfig::Static(c) = &mut s.motion
            && s.duration_s > 0.0
        {
            c.duration_s = s.duration_s;
        }
        Ok(s)
    }

    /// Every key with its resolved value, dotted, for `--list`.
    pub fn keys(&self) -> Vec<(String, String)> {
        let mut out = Vec::new();
        if let Ok(t) = Table::try_from(self) {
            flatten("", &Value::Table(t), &mut out);
        }
        out
    }
}

/// A scenario ready to run.
pub struct Experiment {
    /// The resolved file.
    pub file: ScenarioFile,
    /// Its motion.
    pub motion: Box<dyn Motion>,
    /// The unit's true parameters.
    pub params: UnitParams,
    /// Simulated length, s.
    pub duration_s: f64,
}

impl Experiment {
    /// Build from a resolved file.
    pub fn new(file: ScenarioFile, name: &str) -> Result<Self, ScenarioError> {
        let motion = file
            .motion
            .build(file.seed)
            .map_err(|e| ScenarioError::Motion {
                file: name.to_owned(),
                msg: e.to_string(),
            })?;
        let duration_s = if file.duration_s > 0.0 {
            file.duration_s
        } else {
            motion.duration_s()
        };
        let params = UnitParams::draw(&file.device, file.seed);
        Ok(Self {
            file,
            motion,
            params,
            duration_s,
        })
    }

    /// Stimulus of the sensors for a truth sample.
    pub fn stimulus(field_n: &Vector3<f64>, s: &TruthSample) -> Stimulus {
        let q: &UnitQuaternion<f64> = &s.q_nb;
        Stimulus {
            t: s.t,
            f_b: s.f_b,
            omega_b: s.omega_b,
            m_b: q.inverse_transform_vector(field_n),
            temp_c: s.temp_c,
        }
    }

    /// Run the whole experiment, writing the receiver's USB stream to `out`; `on_truth` sees the
    /// ground truth at every sample instant, in order.
    pub fn run<W: Write>(
        &self,
        out: W,
        mut on_truth: impl FnMut(u64, &TruthSample),
    ) -> Result<(RunStats, W), RunError> {
        let seed = self.file.seed;
        let mut device = Device::new(&self.params, self.file.device.address)?;
        let mut channel = Channel::new(self.file.channel.clone(), channel_rng(seed));
        let r = &self.file.receiver;
        let clock = ReceiverClock {
            ppm: r.clock_ppm,
            offset_us: r.clock_offset_us,
        };
        let mut receiver = Receiver::new(out, clock, r.rssi_dbm, r.lqi, receiver_rng(seed));
        let field_n = self.file.field.field_n();
        let stats = run(
            &mut device,
            &mut channel,
            &mut receiver,
            self.duration_s,
            |k, t| {
                let s = self.motion.sample(t);
                on_truth(k, &s);
                Self::stimulus(&field_n, &s)
            },
        )?;
        Ok((stats, receiver.into_inner()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_builtin_resolves_and_builds() {
        for (name, text) in BUILTIN {
            let f = ScenarioFile::resolve(text, name, &[]).unwrap();
            assert_eq!(f.motion.name(), name);
            let e = Experiment::new(f, name).unwrap();
            assert!(e.duration_s > 0.0, "{name}");
        }
    }

    #[test]
    fn overrides_reach_nested_keys_and_typos_are_errors() {
        let text = builtin("static").unwrap();
        let sets = [
            "duration_s=12.5",
            "rate_hz=340",
            "device.gyro.noise.2.white_density=1e-4",
            "channel.ber=1e-5",
        ]
        .map(String::from);
        let f = ScenarioFile::resolve(text, "static", &sets).unwrap();
        assert_eq!(f.device.rate_hz, 340);
        assert_eq!(f.device.gyro.noise[2].white_density, 1e-4);
        assert_eq!(f.channel.ber, 1e-5);
        let ScenarioConfig::Static(c) = &f.motion else {
            panic!()
        };
        assert_eq!(c.duration_s, 12.5);
        let e = ScenarioFile::resolve(text, "static", &["channel.bre=1".into()]).unwrap_err();
        assert!(e.to_string().contains("channel.bre"), "{e}");
        assert!(ScenarioFile::resolve(text, "static", &["nokey".into()]).is_err());
    }

    #[test]
    fn same_seed_same_bytes_other_seed_other_bytes() {
        let text = builtin("static").unwrap();
        let run = |seed: &str| {
            let f = ScenarioFile::resolve(
                text,
                "static",
                &["duration_s=2".into(), format!("seed={seed}")],
            )
            .unwrap();
            Experiment::new(f, "static")
                .unwrap()
                .run(Vec::new(), |_, _| {})
                .unwrap()
                .1
        };
        assert_eq!(run("3"), run("3"));
        assert_ne!(run("3"), run("4"));
    }

    #[test]
    fn field_has_configured_strength_and_dip() {
        let f = FieldConfig {
            strength_ut: 50.0,
            dip_deg: 60.0,
            declination_deg: 0.0,
        };
        let m = f.field_n();
        assert!((m.norm() - 50.0).abs() < 1e-12);
        assert!((m.z / m.norm() + 60f64.to_radians().sin()).abs() < 1e-12);
    }
}
