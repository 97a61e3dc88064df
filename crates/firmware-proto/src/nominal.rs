//! Datasheet (nominal, uncalibrated) conversions from raw counts to SI units.
//!
//! These are the scale factors the sensor datasheets state; a calibrated unit differs by
//! a few percent (calibration belongs to the `calib` crate, not here). Arithmetic is in
//! `f64` with `core` only.

/// Standard gravity, m/s² (the accelerometer's "g").
pub const STANDARD_GRAVITY: f64 = 9.80665;

/// ITG-3200 sensitivity at FS_SEL = 3 (±2000 °/s), LSB per °/s.
pub const GYRO_LSB_PER_DPS: f64 = 14.375;

/// ITG-3200 temperature sensitivity, LSB per °C.
pub const GYRO_TEMP_LSB_PER_C: f64 = 280.0;

/// ITG-3200 temperature offset: T = (raw + offset) / 280 °C (−13200 LSB at 35 °C).
pub const GYRO_TEMP_OFFSET_LSB: f64 = 23000.0;

/// HMC6343 magnetometer scale used here, LSB per gauss: ±1 Gs over −2048..=2047 (paper).
pub const MAG_LSB_PER_GAUSS: f64 = 2048.0;

/// Microtesla per gauss.
pub const MICROTESLA_PER_GAUSS: f64 = 100.0;

/// MMA8451Q sensitivity in 14-bit counts per g for an XYZ_DATA_CFG value (FS bits 1..0:
/// ±2 g 4096, ±4 g 2048, ±8 g 1024); `None` for the reserved FS = 11.
pub const fn accel_counts_per_g(xyz_data_cfg: u8) -> Option<f64> {
    match xyz_data_cfg & 0x03 {
        0 => Some(4096.0),
        1 => Some(2048.0),
        2 => Some(1024.0),
        _ => None,
    }
}

/// Acceleration, m/s², of 14-bit counts at a sensitivity from [`accel_counts_per_g`].
pub fn accel_mps2(raw: i16, counts_per_g: f64) -> f64 {
    f64::from(raw) / counts_per_g * STANDARD_GRAVITY
}

/// ITG-3200 sensitivity, LSB per °/s, for a DLPF_FS value; `None` unless FS_SEL (bits 4..3)
/// is 3, the only setting the datasheet specifies.
pub const fn gyro_lsb_per_dps(dlpf_fs: u8) -> Option<f64> {
    if (dlpf_fs >> 3) & 0x03 == 3 {
        Some(GYRO_LSB_PER_DPS)
    } else {
        None
    }
}

/// Angular rate, rad/s, of ITG-3200 counts at 14.375 LSB/(°/s).
pub fn gyro_radps(raw: i16) -> f64 {
    f64::from(raw) / GYRO_LSB_PER_DPS * (core::f64::consts::PI / 180.0)
}

/// ITG-3200 die temperature, °C: (raw + 23000) / 280.
pub fn gyro_temp_c(raw: i16) -> f64 {
    (f64::from(raw) + GYRO_TEMP_OFFSET_LSB) / GYRO_TEMP_LSB_PER_C
}

/// Magnetic flux density, µT, of HMC6343 counts (2048 LSB per gauss, 1 Gs = 100 µT).
pub fn mag_ut(raw: i16) -> f64 {
    f64::from(raw) / MAG_LSB_PER_GAUSS * MICROTESLA_PER_GAUSS
}

/// CC430 temperature, °C, from the ADC12 reading and the two TLV calibration points (1.5 V
/// reference): T = (ADC − CAL30) · 55 / (CAL85 − CAL30) + 30. `None` if CAL85 = CAL30.
pub fn mcu_temp_c(adc: u16, cal_adc_15t30: u16, cal_adc_15t85: u16) -> Option<f64> {
    let span = f64::from(cal_adc_15t85) - f64::from(cal_adc_15t30);
    if span == 0.0 {
        return None;
    }
    Some((f64::from(adc) - f64::from(cal_adc_15t30)) * 55.0 / span + 30.0)
}

/// CC1101 RSSI, dBm, of the raw status byte: raw / 2 − 74.
pub fn rssi_dbm(raw: i8) -> f64 {
    f64::from(raw) / 2.0 - 74.0
}

#[cfg(test)]
#[allow(clippy::unwrap_used, reason = "a panic is a test failure")]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-9 * b.abs().max(1.0)
    }

    #[test]
    fn accel_full_scale_settings() {
        assert_eq!(accel_counts_per_g(0x00), Some(4096.0));
        assert_eq!(accel_counts_per_g(0x01), Some(2048.0));
        assert_eq!(accel_counts_per_g(0x12), Some(1024.0)); // HPF_OUT bit ignored
        assert_eq!(accel_counts_per_g(0x03), None);
        assert!(close(accel_mps2(2048, 2048.0), STANDARD_GRAVITY));
        assert!(close(accel_mps2(-8192, 2048.0), -4.0 * STANDARD_GRAVITY));
    }

    #[test]
    fn gyro_scale_matches_linux_driver() {
        // Linux itg3200: 1214142 nrad/s per LSB.
        assert!((gyro_radps(1) - 1.214142e-3).abs() < 1e-9);
        assert_eq!(gyro_lsb_per_dps(0x19), Some(14.375));
        assert_eq!(gyro_lsb_per_dps(0x01), None);
    }

    #[test]
    fn gyro_temperature_points() {
        assert!(close(gyro_temp_c(-13200), 35.0));
        assert!(close(gyro_temp_c(0), 23000.0 / 280.0));
    }

    #[test]
    fn mag_full_scale_is_one_gauss() {
        assert!(close(mag_ut(2048), 100.0));
        assert!(close(mag_ut(-1024), -50.0));
    }

    #[test]
    fn mcu_temperature_hits_both_calibration_points() {
        // TI E2E CC430F5137 example part: CAL30 = 2269, CAL85 = 2650.
        assert!(close(mcu_temp_c(2269, 2269, 2650).unwrap(), 30.0));
        assert!(close(mcu_temp_c(2650, 2269, 2650).unwrap(), 85.0));
        assert_eq!(mcu_temp_c(2000, 2269, 2269), None);
    }

    #[test]
    fn rssi_formula() {
        assert!(close(rssi_dbm(0), -74.0));
        assert!(close(rssi_dbm(-20), -84.0));
    }
}
