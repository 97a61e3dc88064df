//! Sensor initialisation sequences (protocol-facts §5b).

use embedded_hal::delay::DelayNs;
use embedded_hal::i2c::I2c;

use crate::hw::TemperatureAdc;
use crate::regs::{hmc6343, itg3200, mma8451q};

/// Which step of the initialisation failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InitError<E, A> {
    /// An I2C transfer failed; `step` names it.
    I2c {
        /// The sequence step.
        step: &'static str,
        /// The bus error.
        error: E,
    },
    /// A WHO_AM_I check read an unexpected value.
    WrongDevice {
        /// The device.
        device: &'static str,
        /// The value read.
        who_am_i: u8,
    },
    /// The accelerometer did not leave reset.
    ResetTimeout,
    /// The temperature ADC could not be enabled.
    Adc(A),
}

fn i2c<T, E, A>(step: &'static str, r: Result<T, E>) -> Result<T, InitError<E, A>> {
    r.map_err(|error| InitError::I2c { step, error })
}

/// MMA8451Q: reset, ±4 g, high-resolution oversampling, 800 Hz ODR with LNOISE, active.
/// Returns the XYZ_DATA_CFG value written.
pub fn mma8451q<I: I2c, D: DelayNs, A>(
    i2c_bus: &mut I,
    delay: &mut D,
) -> Result<u8, InitError<I::Error, A>> {
    use mma8451q::*;
    let mut who = [0u8];
    i2c(
        "mma8451q who_am_i",
        i2c_bus.write_read(ADDRESS, &[WHO_AM_I], &mut who),
    )?;
    if who[0] != WHO_AM_I_VALUE {
        return Err(InitError::WrongDevice {
            device: "MMA8451Q",
            who_am_i: who[0],
        });
    }
    i2c(
        "mma8451q reset",
        i2c_bus.write(ADDRESS, &[CTRL_REG2, CTRL_REG2_RST]),
    )?;
    let mut ctrl2 = [CTRL_REG2_RST];
    let mut tries = 0;
    while ctrl2[0] & CTRL_REG2_RST != 0 {
        if tries == 100 {
            return Err(InitError::ResetTimeout);
        }
        delay.delay_us(100);
        i2c(
            "mma8451q reset poll",
            i2c_bus.write_read(ADDRESS, &[CTRL_REG2], &mut ctrl2),
        )?;
        tries += 1;
    }
    // configuration registers are writable only in standby, which reset leaves us in
    i2c(
        "mma8451q range",
        i2c_bus.write(ADDRESS, &[XYZ_DATA_CFG, FS_4G]),
    )?;
    i2c(
        "mma8451q mode",
        i2c_bus.write(ADDRESS, &[CTRL_REG2, MODS_HIGH_RES]),
    )?;
    i2c(
        "mma8451q active",
        i2c_bus.write(ADDRESS, &[CTRL_REG1, CTRL1_800HZ_LNOISE_ACTIVE]),
    )?;
    Ok(FS_4G)
}

/// ITG-3200: reset, PLL on the X gyro, ±2000 °/s with the 188 Hz DLPF (1 kHz internal rate),
/// no sample-rate division (the firmware polls on its own timer). Returns DLPF_FS as written.
pub fn itg3200<I: I2c, D: DelayNs, A>(
    i2c_bus: &mut I,
    delay: &mut D,
) -> Result<u8, InitError<I::Error, A>> {
    use itg3200::*;
    let mut who = [0u8];
    i2c(
        "itg3200 who_am_i",
        i2c_bus.write_read(ADDRESS, &[WHO_AM_I], &mut who),
    )?;
    if (who[0] >> 1) & 0x3F != 0x34 {
        return Err(InitError::WrongDevice {
            device: "ITG-3200",
            who_am_i: who[0],
        });
    }
    i2c("itg3200 reset", i2c_bus.write(ADDRESS, &[PWR_MGM, H_RESET]))?;
    delay.delay_us(1500); // PLL settles in ~1 ms
    i2c(
        "itg3200 clock",
        i2c_bus.write(ADDRESS, &[PWR_MGM, CLK_PLL_X]),
    )?;
    i2c(
        "itg3200 dlpf",
        i2c_bus.write(ADDRESS, &[DLPF_FS, FS_2000_DLPF_188]),
    )?;
    i2c("itg3200 smplrt", i2c_bus.write(ADDRESS, &[SMPLRT_DIV, 0]))?;
    delay.delay_ms(50); // zero-rate output settles
    Ok(FS_2000_DLPF_188)
}

/// HMC6343: wait for power-up, set 10 Hz in EEPROM OM2.
pub fn hmc6343<I: I2c, D: DelayNs, A>(
    i2c_bus: &mut I,
    delay: &mut D,
) -> Result<(), InitError<I::Error, A>> {
    use hmc6343::*;
    delay.delay_ms(500);
    i2c(
        "hmc6343 rate",
        i2c_bus.write(ADDRESS, &[WRITE_EEPROM, EEPROM_OM2, OM2_10HZ]),
    )?;
    delay.delay_ms(10);
    Ok(())
}

/// CC430 ADC12 temperature channel.
pub fn temperature_adc<T: TemperatureAdc, E>(adc: &mut T) -> Result<(), InitError<E, T::Error>> {
    adc.enable().map_err(InitError::Adc)
}
