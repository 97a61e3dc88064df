//! MCAP → CSV: the recording's raw USB channel re-decoded through the same receive path as the
//! live daemon, written in the CSV recording format (docs/FORMATS.md).

use std::path::Path;

use anyhow::Result;
use recording::Recording;

use crate::notice::Notify;

/// Decodes device `device` (or the only one) of receiver `receiver` (0 = the first) of the MCAP
/// recording `input` and writes it to `out` as CSV; returns the decoded recording. Problems of a
/// damaged file go to `notify`; the readable part is exported.
pub fn export(
    input: &Path,
    out: &Path,
    receiver: u32,
    device: Option<u8>,
    notify: Notify,
) -> Result<Recording> {
    recording::output::check_outputs(&[input], &[out])?;
    let rec = crate::input::read_mcap(input, receiver, device, notify)?;
    rec.write_csv(out)?;
    Ok(rec)
}
