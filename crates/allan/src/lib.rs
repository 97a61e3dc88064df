//! Allan variance and noise characterisation (paper sections IV-C..E, IEEE Std 952).
//!
//! Owns: deviation estimators, tau grids, confidence intervals, noise-parameter extraction.
//! Must not know: sensors, files, plots.
