//! Orientation Kalman filter and zero-velocity-aided pedestrian navigation (paper section V).
//!
//! Owns: strapdown mechanisation, the filters, stance detectors, trajectory metrics.
//! Must not know: radio packets, files, calibration fitting.
