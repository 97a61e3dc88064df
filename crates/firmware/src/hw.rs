//! Hardware seams beyond embedded-hal: the CC1101 radio core, the ACLK sample timer and the
//! ADC12 temperature channel. On the CC430 these are thin register wrappers; the host model
//! implements them in the `sim` crate.

/// The CC1101 radio core in TX: the packet handler adds preamble, sync word and CRC-16.
pub trait Radio {
    /// Transmission error (e.g. TX FIFO underflow).
    type Error: core::fmt::Debug;
    /// Send one frame: length byte, address, header, payload (bytes 0..end), *without* the CRC,
    /// which the radio appends in hardware.
    fn transmit(&mut self, frame: &[u8]) -> Result<(), Self::Error>;
}

/// Timer_A on the 32768 Hz ACLK crystal.
pub trait SampleTimer {
    /// Free-running tick count (wraps at 2^32 ticks ≈ 36.4 h).
    fn now_ticks(&self) -> u32;
    /// Sleep (LPM3) until the counter reaches `tick` (compare interrupt).
    fn wait_until(&mut self, tick: u32);
}

/// Factory calibration of the temperature diode from the TLV area (1.5 V reference).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TempCalibration {
    /// ADC code at 30 °C (`CAL_ADC_15T30`, TLV 0x1A1A).
    pub cal_15t30: u16,
    /// ADC code at 85 °C (`CAL_ADC_15T85`, TLV 0x1A1C).
    pub cal_15t85: u16,
}

/// ADC12_A channel INCH_10 (temperature diode) with the internal 1.5 V reference.
pub trait TemperatureAdc {
    /// Conversion error.
    type Error: core::fmt::Debug;
    /// Switch on the reference and configure the channel (sample time ≥ 30 µs).
    fn enable(&mut self) -> Result<(), Self::Error>;
    /// One conversion, 12-bit code (0..=4095).
    fn read_raw(&mut self) -> Result<u16, Self::Error>;
    /// The TLV calibration constants.
    fn calibration(&self) -> TempCalibration;
}
