//! Register level: known physical input → the bytes the datasheets specify, including
//! saturation at full scale and sign extension, read through `embedded_hal::i2c::I2c`.

use embedded_hal::i2c::I2c;
use firmware::TemperatureAdc;
use firmware_proto::ImuSample;
use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use sim::errors::InertialErrors;
use sim::sensors::cc430_temp::{Cc430TempAdc, DiodeSpread};
use sim::sensors::hmc6343::{self, Hmc6343, MagErrors};
use sim::sensors::itg3200::{self, Itg3200};
use sim::sensors::mma8451q::{self, Mma8451q};
use sim::sensors::{G0, Stimulus};

fn rng() -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(0)
}

fn accel_4g() -> Mma8451q {
    let mut a = Mma8451q::new(InertialErrors::ideal(), 1.0 / 640.0, rng());
    a.write(mma8451q::ADDRESS, &[mma8451q::XYZ_DATA_CFG, 0x01])
        .unwrap();
    a.write(mma8451q::ADDRESS, &[mma8451q::CTRL_REG1, 0x05])
        .unwrap();
    a
}

fn read_accel(a: &mut Mma8451q, f_g: [f64; 3]) -> [u8; 6] {
    a.set_stimulus(&Stimulus {
        f_b: Vector3::from(f_g) * G0,
        ..Stimulus::default()
    });
    let mut b = [0u8; 6];
    a.write_read(mma8451q::ADDRESS, &[mma8451q::OUT_X_MSB], &mut b)
        .unwrap();
    b
}

#[test]
fn mma8451q_14_bit_left_justified_big_endian_at_4g() {
    let mut a = accel_4g();
    // ±4 g: 2048 counts/g; 1 g = 2048 = 0x0800 → << 2 = 0x2000
    assert_eq!(
        read_accel(&mut a, [1.0, -1.0, 0.5]),
        [0x20, 0x00, 0xE0, 0x00, 0x10, 0x00]
    );
    // one count below zero: −1 → 0xFFFC (bits 1:0 always 0)
    let one = -1.0 / 2048.0;
    assert_eq!(read_accel(&mut a, [one, 0.0, 0.0])[..2], [0xFF, 0xFC]);
    // saturation at +8191 / −8192
    let b = read_accel(&mut a, [5.0, -5.0, 3.9995]);
    assert_eq!(b, [0x7F, 0xFC, 0x80, 0x00, 0x7F, 0xFC]);
    // sign extension as the base station does it
    let s = ImuSample {
        accel: b,
        gyro: [0; 6],
    };
    assert_eq!(s.accel_raw(), [8191, -8192, 8191]);
}

#[test]
fn mma8451q_range_and_standby_rules() {
    let mut a = Mma8451q::new(InertialErrors::ideal(), 1.0 / 640.0, rng());
    let mut who = [0u8];
    a.write_read(mma8451q::ADDRESS, &[mma8451q::WHO_AM_I], &mut who)
        .unwrap();
    assert_eq!(who[0], 0x1A);
    // standby: output registers never update
    assert_eq!(read_accel(&mut a, [1.0, 0.0, 0.0]), [0; 6]);
    // ±2 g: 4096 counts/g
    a.write(mma8451q::ADDRESS, &[mma8451q::CTRL_REG1, 0x01])
        .unwrap();
    assert_eq!(read_accel(&mut a, [1.0, 0.0, 0.0])[..2], [0x40, 0x00]);
    // range change while active is ignored (datasheet: standby only)
    a.write(mma8451q::ADDRESS, &[mma8451q::XYZ_DATA_CFG, 0x02])
        .unwrap();
    assert_eq!(a.register(mma8451q::XYZ_DATA_CFG), 0x00);
    // wrong address NACKs
    assert!(a.write(0x1D, &[0x2A, 0x00]).is_err());
}

#[test]
fn itg3200_words_temperature_and_saturation() {
    let mut g = Itg3200::new(InertialErrors::ideal(), 1.0 / 640.0, 0.0, rng());
    g.write(itg3200::ADDRESS, &[itg3200::DLPF_FS, 0x19])
        .unwrap();
    let dps = core::f64::consts::PI / 180.0;
    g.set_stimulus(&Stimulus {
        omega_b: Vector3::new(100.0 * dps, -0.5 / 14.375 * dps * 2.0, 3000.0 * dps),
        temp_c: 35.0,
        ..Stimulus::default()
    });
    let mut b = [0u8; 8];
    g.write_read(itg3200::ADDRESS, &[itg3200::TEMP_OUT_H], &mut b)
        .unwrap();
    // 35 °C → −13200 = 0xCC70; 100 °/s → 1437.5 → 1438 = 0x059E; −1 → 0xFFFF; saturated 32767
    assert_eq!(b, [0xCC, 0x70, 0x05, 0x9E, 0xFF, 0xFF, 0x7F, 0xFF]);
    g.set_stimulus(&Stimulus {
        omega_b: Vector3::new(-3000.0 * dps, 0.0, 0.0),
        ..Stimulus::default()
    });
    let mut w = [0u8; 2];
    g.write_read(itg3200::ADDRESS, &[itg3200::GYRO_XOUT_H], &mut w)
        .unwrap();
    assert_eq!(w, [0x80, 0x00]);
    let mut who = [0u8];
    g.write_read(itg3200::ADDRESS, &[itg3200::WHO_AM_I], &mut who)
        .unwrap();
    assert_eq!((who[0] >> 1) & 0x3F, 0x34);
    // the base station's conversion recovers the temperature
    assert!((firmware_proto::nominal::gyro_temp_c(-13200) - 35.0).abs() < 1e-12);
}

#[test]
fn hmc6343_post_mag_answers_after_1_ms_with_12_bit_saturation() {
    let mut m = Hmc6343::new(MagErrors::ideal(), rng());
    let stim = |t: f64, b: [f64; 3]| Stimulus {
        t,
        m_b: Vector3::from(b),
        ..Stimulus::default()
    };
    m.set_stimulus(&stim(0.0, [10.0, -20.0, 48.0]));
    m.write(hmc6343::ADDRESS, &[hmc6343::CMD_POST_MAG]).unwrap();
    let mut b = [0u8; 6];
    m.read(hmc6343::ADDRESS, &mut b).unwrap();
    assert_eq!(b, [0; 6], "answer before 1 ms is the previous (none)");
    m.set_stimulus(&stim(1.5e-3, [0.0; 3]));
    m.read(hmc6343::ADDRESS, &mut b).unwrap();
    // 2048 LSB/Gs = 20.48 LSB/µT: 204.8 → 205, −409.6 → −410 (0xFE66), 983.04 → 983 (0x03D7)
    assert_eq!(b, [0x00, 0xCD, 0xFE, 0x66, 0x03, 0xD7]);
    m.set_stimulus(&stim(1.0, [150.0, -150.0, 0.0]));
    m.write(hmc6343::ADDRESS, &[hmc6343::CMD_POST_MAG]).unwrap();
    m.set_stimulus(&stim(1.002, [0.0; 3]));
    m.read(hmc6343::ADDRESS, &mut b).unwrap();
    assert_eq!(b, [0x07, 0xFF, 0xF8, 0x00, 0x00, 0x00]);
    // EEPROM rate register
    m.write(
        hmc6343::ADDRESS,
        &[hmc6343::CMD_WRITE_EEPROM, hmc6343::EEPROM_OM2, 0x02],
    )
    .unwrap();
    assert_eq!(m.rate_hz(), 10.0);
    assert!(
        m.write(hmc6343::ADDRESS, &[0x99]).is_err(),
        "unknown command NACKs"
    );
}

#[test]
fn cc430_diode_with_tlv_formula_gives_temperature() {
    let spread = DiodeSpread {
        tlv_error_sigma: 0.0,
        noise_codes: 0.0,
        ..DiodeSpread::default()
    };
    let mut adc = Cc430TempAdc::new(spread.draw(&mut rng()), rng());
    assert!(adc.read_raw().is_err(), "reference off before enable");
    adc.enable().unwrap();
    let cal = adc.calibration();
    for t in [5.0, 25.0, 55.0] {
        adc.set_stimulus(&Stimulus {
            temp_c: t,
            ..Stimulus::default()
        });
        let raw = f64::from(adc.read_raw().unwrap());
        let est = (raw - f64::from(cal.cal_15t30)) * 55.0
            / f64::from(cal.cal_15t85 - cal.cal_15t30)
            + 30.0;
        // codes are ≈ 7/°C, TLV rounded to integers: within one code of each constant
        assert!((est - t).abs() < 0.5, "{t}: {est}");
    }
}
