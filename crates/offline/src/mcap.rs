//! MCAP inspection and repair as the `mcap` CLI's verbs do them (`recording::mcap` has the
//! readers); here only what guards the user's files.

use std::path::Path;

use anyhow::Result;
use recording::mcap::{self as rmcap, RecorderOptions, RecoverReport};

/// Rebuilds a valid, indexed MCAP file at `out` from whatever of `input` is readable. Refuses
/// to write over the input (which the rebuild would truncate before reading it).
pub fn recover(input: &Path, out: &Path) -> Result<RecoverReport> {
    recording::output::check_outputs(&[input], &[out])?;
    Ok(rmcap::recover(input, out, &RecorderOptions::default())?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recover_refuses_its_own_input() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.mcap");
        std::fs::write(&p, b"not yet an mcap").unwrap();
        let same = dir.path().join(".").join("a.mcap");
        let e = recover(&p, &same).unwrap_err();
        assert!(e.to_string().contains("same file as the input"), "{e}");
        assert_eq!(std::fs::read(&p).unwrap(), b"not yet an mcap");
        // A hard link is the same file too.
        let link = dir.path().join("b.mcap");
        std::fs::hard_link(&p, &link).unwrap();
        assert!(recover(&p, &link).is_err());
        assert_eq!(std::fs::read(&p).unwrap(), b"not yet an mcap");
    }
}
