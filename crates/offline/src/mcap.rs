//! MCAP inspection and repair as the `mcap` CLI's verbs do them (`recording::mcap` has the
//! readers); here only what guards the user's files.

use std::path::Path;

use anyhow::{Result, bail};
use recording::mcap::{self as rmcap, RecorderOptions, RecoverReport};

/// Rebuilds a valid, indexed MCAP file at `out` from whatever of `input` is readable. Refuses
/// to write over the input (which the rebuild would truncate before reading it).
pub fn recover(input: &Path, out: &Path) -> Result<RecoverReport> {
    if same_file(input, out) {
        bail!(
            "{}: --out must differ from the input (recover never overwrites its input)",
            out.display()
        );
    }
    Ok(rmcap::recover(input, out, &RecorderOptions::default())?)
}

fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => a == b,
    }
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
        assert!(e.to_string().contains("must differ"), "{e}");
        assert_eq!(std::fs::read(&p).unwrap(), b"not yet an mcap");
    }
}
