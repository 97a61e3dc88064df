//! Assembling one device's events into a [`Recording`] (the CSV format of docs/FORMATS.md).

use recording::Recording;

use crate::Pipeline;
use crate::event::Event;

/// Collects one device's samples into columns `t, ax, ay, az, gx, gy, gz, mx, my, mz, temp,
/// temp_gyro, saturated`.
///
/// Rows are IMU samples; missing samples stay missing (the `t` column jumps). Magnetometer cells
/// are filled only on the row whose index the reading belongs to (10 Hz, empty elsewhere);
/// temperatures, slow by nature, are held from one 10 Hz reading to the next and empty before
/// the first.
pub struct RecordingBuilder {
    address: Option<u8>,
    index: Vec<u64>,
    cols: [Vec<f64>; 13],
    temp: [f64; 2],
    mag_unplaced: u64,
}

const NAMES: [&str; 13] = [
    "t",
    "ax",
    "ay",
    "az",
    "gx",
    "gy",
    "gz",
    "mx",
    "my",
    "mz",
    "temp",
    "temp_gyro",
    "saturated",
];

impl RecordingBuilder {
    /// Collects device `address`, or the first device heard when `None`.
    pub fn new(address: Option<u8>) -> Self {
        Self {
            address,
            index: Vec::new(),
            cols: Default::default(),
            temp: [f64::NAN; 2],
            mag_unplaced: 0,
        }
    }

    /// Takes one event; events of other devices are ignored.
    pub fn push(&mut self, ev: &Event) {
        match ev {
            Event::Imu(s) => {
                if *self.address.get_or_insert(s.device) != s.device {
                    return;
                }
                self.index.push(s.index);
                let row = [
                    s.t_s,
                    s.accel_mps2[0],
                    s.accel_mps2[1],
                    s.accel_mps2[2],
                    s.gyro_radps[0],
                    s.gyro_radps[1],
                    s.gyro_radps[2],
                    f64::NAN,
                    f64::NAN,
                    f64::NAN,
                    self.temp[0],
                    self.temp[1],
                    f64::from(u8::from(s.saturated)),
                ];
                for (c, v) in self.cols.iter_mut().zip(row) {
                    c.push(v);
                }
            }
            Event::Aux(a) => {
                if self.address != Some(a.device) {
                    return;
                }
                if let Some(t) = a.temp_mcu_c {
                    self.temp[0] = t;
                }
                if let Some(t) = a.temp_gyro_c {
                    self.temp[1] = t;
                }
                // The reading belongs to an IMU row at or before the newest one.
                let Ok(row) = self.index.binary_search(&a.index) else {
                    if a.mag_ut.is_some() {
                        self.mag_unplaced += 1;
                    }
                    return;
                };
                if let Some(m) = a.mag_ut {
                    for (col, v) in self.cols[7..10].iter_mut().zip(m) {
                        col[row] = v;
                    }
                }
                // Temperatures hold from their reading's row onwards.
                for k in 0..2 {
                    let v = self.temp[k];
                    if v.is_finite() {
                        for x in &mut self.cols[10 + k][row..] {
                            *x = v;
                        }
                    }
                }
            }
            _ => {}
        }
    }

    /// Magnetometer readings whose sample row was lost (dropped, counted).
    pub fn mag_unplaced(&self) -> u64 {
        self.mag_unplaced
    }

    /// The recording, with metadata describing the device and the link counters.
    pub fn finish(self, pipeline: &Pipeline) -> Recording {
        let mut rec = Recording::new();
        let dev = self.address.and_then(|a| pipeline.device(a));
        let period = dev.map_or(1.0 / 640.0, |d| d.sample_period_s);
        rec.set_meta("rate_hz", format!("{}", 1.0 / period));
        if let Some(d) = dev {
            rec.set_meta("device", d.address.to_string());
            rec.set_meta("samples", d.samples.to_string());
            rec.set_meta("samples_missing", d.samples_missing.to_string());
            rec.set_meta("packets_lost", d.packets_lost.to_string());
            if let Some(ppm) = d.drift_ppm {
                rec.set_meta("clock_drift_ppm", format!("{ppm:.2}"));
            }
        }
        rec.set_meta("mag_unplaced", self.mag_unplaced.to_string());
        rec.set_meta(
            "units",
            "t s; a m/s^2; g rad/s; m uT; temp degC (CC430 diode); temp_gyro degC; nominal datasheet scales, uncalibrated",
        );
        for (name, col) in NAMES.iter().zip(self.cols) {
            // Columns of one builder always have equal length.
            let _ = rec.push_column(name, col);
        }
        rec
    }
}
