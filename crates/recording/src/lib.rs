//! microimu recording formats (see `docs/FORMATS.md`): the CSV recording reader and writer.
//!
//! Owns: parsing and writing columns with their units. Must not know: sensors, calibration, filters.
