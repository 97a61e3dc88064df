//! CC430 ADC12_A temperature diode (protocol-facts §4.5).
//!
//! The unit's true diode response is linear through `(30 °C, code30)` and `(85 °C, code85)`;
//! the TLV constants stored at the factory are these codes plus a small measurement error, so
//! converting with the TLV formula `T = (ADC − CAL30)·55/(CAL85 − CAL30) + 30` leaves a residual
//! offset/gain error that calibration against the climate chamber can remove.

use firmware::{TempCalibration, TemperatureAdc};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

use super::{Stimulus, quantise};

/// True parameters of one unit's diode and its TLV record.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DiodeParams {
    /// True ADC code at 30 °C (fractional).
    pub code30: f64,
    /// True ADC code at 85 °C (fractional).
    pub code85: f64,
    /// TLV CAL_ADC_15T30 as stored.
    pub cal_15t30: u16,
    /// TLV CAL_ADC_15T85 as stored.
    pub cal_15t85: u16,
    /// Conversion noise, codes (1σ).
    pub noise_codes: f64,
}

/// Per-unit spread of the diode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DiodeSpread {
    /// Nominal code at 30 °C (TI E2E CC430F5137 part: 2269).
    pub code30: f64,
    /// Nominal code at 85 °C (same part: 2650).
    pub code85: f64,
    /// 1σ unit-to-unit spread of both codes, codes.
    pub code_sigma: f64,
    /// 1σ error of the stored TLV values against the true codes, codes.
    pub tlv_error_sigma: f64,
    /// Conversion noise, codes (1σ).
    pub noise_codes: f64,
}

impl Default for DiodeSpread {
    fn default() -> Self {
        Self {
            code30: 2269.0,
            code85: 2650.0,
            code_sigma: 20.0,
            tlv_error_sigma: 2.0,
            noise_codes: 1.0,
        }
    }
}

impl DiodeSpread {
    /// Draw one unit.
    pub fn draw<R: Rng>(&self, rng: &mut R) -> DiodeParams {
        let mut n = || rng.sample::<f64, _>(StandardNormal);
        let shift = self.code_sigma * n();
        let code30 = self.code30 + shift;
        let code85 = self.code85 + shift + 0.25 * self.code_sigma * n();
        let cal_15t30 = quantise(code30 + self.tlv_error_sigma * n(), 0, 4095) as u16;
        let cal_15t85 = quantise(code85 + self.tlv_error_sigma * n(), 0, 4095) as u16;
        DiodeParams {
            code30,
            code85,
            cal_15t30,
            cal_15t85,
            noise_codes: self.noise_codes,
        }
    }
}

/// The simulated ADC channel.
#[derive(Clone, Debug)]
pub struct Cc430TempAdc {
    params: DiodeParams,
    rng: ChaCha8Rng,
    temp_c: f64,
    enabled: bool,
}

/// ADC used before `enable` (the reference is off).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct AdcNotEnabled;

impl Cc430TempAdc {
    /// The unit's ADC.
    pub fn new(params: DiodeParams, rng: ChaCha8Rng) -> Self {
        Self {
            params,
            rng,
            temp_c: 25.0,
            enabled: false,
        }
    }

    /// Set the true die temperature.
    pub fn set_stimulus(&mut self, s: &Stimulus) {
        self.temp_c = s.temp_c;
    }

    /// True parameters.
    pub fn params(&self) -> &DiodeParams {
        &self.params
    }

    /// Noise-free code for a temperature, °C (fractional).
    pub fn true_code(&self, t_c: f64) -> f64 {
        let p = &self.params;
        p.code30 + (t_c - 30.0) * (p.code85 - p.code30) / 55.0
    }
}

impl TemperatureAdc for Cc430TempAdc {
    type Error = AdcNotEnabled;

    fn enable(&mut self) -> Result<(), AdcNotEnabled> {
        self.enabled = true;
        Ok(())
    }

    fn read_raw(&mut self) -> Result<u16, AdcNotEnabled> {
        if !self.enabled {
            return Err(AdcNotEnabled);
        }
        let v = self.true_code(self.temp_c)
            + self.params.noise_codes * self.rng.sample::<f64, _>(StandardNormal);
        Ok(quantise(v, 0, 4095) as u16)
    }

    fn calibration(&self) -> TempCalibration {
        TempCalibration {
            cal_15t30: self.params.cal_15t30,
            cal_15t85: self.params.cal_15t85,
        }
    }
}
