//! Sensor columns as samples, with the checks a fit needs (complete rows, no saturation).

use std::path::Path;

use anyhow::{Result, bail};
use recording::Recording;

/// Three columns as samples; an empty cell is an error naming the row.
pub fn triples(rec: &Recording, names: [&str; 3], input: &Path) -> Result<Vec<[f64; 3]>> {
    let [a, b, c] = rec.require3(names)?;
    let v: Vec<[f64; 3]> = (0..a.len()).map(|i| [a[i], b[i], c[i]]).collect();
    if let Some(i) = v.iter().position(|s| s.iter().any(|x| !x.is_finite())) {
        bail!(
            "{}: data row {} has an empty or non-finite {}/{}/{} value; calibration needs complete samples",
            input.display(),
            i + 1,
            names[0],
            names[1],
            names[2]
        );
    }
    Ok(v)
}

/// Three columns as samples, skipping rows where all three are empty ("no sample": the
/// magnetometer runs at 10 Hz beside a 640 Hz IMU); a partly empty row is an error.
pub fn present_triples(rec: &Recording, names: [&str; 3], input: &Path) -> Result<Vec<[f64; 3]>> {
    let [a, b, c] = rec.require3(names)?;
    let mut v = Vec::new();
    for i in 0..a.len() {
        let s = [a[i], b[i], c[i]];
        match s.iter().filter(|x| x.is_nan()).count() {
            0 => v.push(s),
            3 => {}
            _ => bail!(
                "{}: data row {} has only some of {}/{}/{}; a sample needs all three or none",
                input.display(),
                i + 1,
                names[0],
                names[1],
                names[2]
            ),
        }
    }
    Ok(v)
}

pub(super) fn check_full_scale(v: &[[f64; 3]], fs: f64, what: &str) -> Result<()> {
    let lim = 0.995 * fs;
    if let Some(i) = v.iter().position(|s| s.iter().any(|x| x.abs() >= lim)) {
        bail!(
            "saturated {what} at data row {} (|value| ≥ {lim:.4}, full scale {fs}); re-record within range",
            i + 1
        );
    }
    Ok(())
}
