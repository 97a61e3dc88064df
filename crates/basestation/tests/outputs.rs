//! No command destroys its input: an output that is the same file as an input (spelled another
//! way, hard-linked or symlinked) is refused before any work with a non-zero exit, and the input
//! is left byte for byte as it was; a device node is written to, never replaced by a file; two
//! outputs naming one file and an output in a missing directory fail before the work.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_basestation"))
}

const CAL: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/data/model_calibration.toml"
);

fn run(args: &[&std::ffi::OsStr]) -> Output {
    bin().args(args).output().unwrap()
}

fn os<P: AsRef<std::ffi::OsStr> + ?Sized>(p: &P) -> &std::ffi::OsStr {
    p.as_ref()
}

/// A small recording made by the tool itself (a CSV, and the raw stream beside it).
fn fixture(dir: &Path) -> (PathBuf, PathBuf) {
    let csv = dir.join("rec.csv");
    let raw = dir.join("rec.bin");
    let out = bin()
        .args([
            "simulate",
            "static",
            "--quiet",
            "--set",
            "duration_s=2",
            "--out",
        ])
        .arg(&csv)
        .arg("--raw")
        .arg(&raw)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    (csv, raw)
}

/// The ways of naming `input` again: another spelling, a hard link, a symlink.
fn aliases(dir: &Path, input: &Path) -> Vec<PathBuf> {
    let name = input.file_name().unwrap();
    let spelled = dir.join(".").join(name);
    let hard = dir.join(format!("hard-{}", name.to_string_lossy()));
    let _ = std::fs::remove_file(&hard);
    std::fs::hard_link(input, &hard).unwrap();
    let mut v = vec![spelled, hard];
    #[cfg(unix)]
    {
        let soft = dir.join(format!("soft-{}", name.to_string_lossy()));
        let _ = std::fs::remove_file(&soft);
        std::os::unix::fs::symlink(input, &soft).unwrap();
        v.push(soft);
    }
    v
}

fn assert_refused(what: &str, out: &Output, input: &Path, before: &[u8]) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{what}: exit 0\n{err}");
    assert!(err.contains("same file as the input"), "{what}: {err}");
    assert_eq!(
        std::fs::read(input).unwrap(),
        before,
        "{what}: the input changed"
    );
}

#[test]
fn every_command_refuses_to_write_over_its_input() {
    let dir = tempfile::tempdir().unwrap();
    let (csv, raw) = fixture(dir.path());
    let csv_bytes = std::fs::read(&csv).unwrap();
    let raw_bytes = std::fs::read(&raw).unwrap();
    let table = dir.path().join("table.csv");
    for alias in aliases(dir.path(), &csv) {
        let a = os(&alias);
        let cases: Vec<(&str, Vec<&std::ffi::OsStr>)> = vec![
            (
                "apply",
                vec![os("apply"), os(CAL), os(&csv), os("--out"), a],
            ),
            ("track", vec![os("track"), os(&csv), os("--out"), a]),
            ("allan", vec![os("allan"), os(&csv), os("--out"), a]),
            (
                "allan --plot",
                vec![
                    os("allan"),
                    os(&csv),
                    os("--out"),
                    os(&table),
                    os("--plot"),
                    a,
                ],
            ),
            (
                "calibrate",
                vec![os("calibrate"), os("accel"), os(&csv), os("--out"), a],
            ),
        ];
        for (what, args) in cases {
            let out = run(&args);
            assert_refused(
                &format!("{what} → {}", alias.display()),
                &out,
                &csv,
                &csv_bytes,
            );
        }
    }
    for alias in aliases(dir.path(), &raw) {
        let a = os(&alias);
        let src = format!("file:{}", raw.display());
        let cases: Vec<(&str, Vec<&std::ffi::OsStr>)> = vec![
            ("export", vec![os("export"), os(&raw), os("--out"), a]),
            (
                "mcap recover",
                vec![os("mcap"), os("recover"), os(&raw), os("--out"), a],
            ),
            (
                "run --record",
                vec![
                    os("run"),
                    os("--quiet"),
                    os("--source"),
                    os(&src),
                    os("--record"),
                    a,
                ],
            ),
        ];
        for (what, args) in cases {
            let out = run(&args);
            assert_refused(
                &format!("{what} → {}", alias.display()),
                &out,
                &raw,
                &raw_bytes,
            );
        }
    }
    // The calibration file `apply` reads is an input too.
    let cal = dir.path().join("cal.toml");
    std::fs::copy(CAL, &cal).unwrap();
    let cal_bytes = std::fs::read(&cal).unwrap();
    let out = run(&[os("apply"), os(&cal), os(&csv), os("--out"), os(&cal)]);
    assert_refused("apply → its calibration", &out, &cal, &cal_bytes);
}

#[test]
fn two_outputs_on_one_file_and_a_missing_directory_fail_before_the_work() {
    let dir = tempfile::tempdir().unwrap();
    let (csv, _) = fixture(dir.path());
    let t = dir.path().join("track.csv");
    let out = run(&[
        os("track"),
        os(&csv),
        os("--out"),
        os(&t),
        os("--plot"),
        os(&t),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("two outputs"),
        "{err}"
    );
    assert!(!t.exists(), "the trajectory was written before the refusal");
    let nowhere = dir.path().join("missing/dir/plot.png");
    let out = run(&[
        os("allan"),
        os(&csv),
        os("--out"),
        os(&t),
        os("--plot"),
        os(&nowhere),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("does not exist"),
        "{err}"
    );
    assert!(
        !t.exists(),
        "the table was written before the plot path was checked"
    );
}

/// `--out /dev/full`: the device is written to (and the write fails loudly: the disk is full),
/// never replaced by a regular file, which renaming a temporary file over it would do as root.
#[cfg(target_os = "linux")]
#[test]
fn a_device_output_is_written_to_not_replaced() {
    use std::os::unix::fs::FileTypeExt;
    let full = Path::new("/dev/full");
    if !std::fs::metadata(full).is_ok_and(|m| m.file_type().is_char_device()) {
        panic!("/dev/full is missing: this test needs a Linux /dev");
    }
    let dir = tempfile::tempdir().unwrap();
    let (csv, _) = fixture(dir.path());
    for args in [
        vec![os("apply"), os(CAL), os(&csv), os("--out"), os(full)],
        vec![os("allan"), os(&csv), os("--out"), os(full)],
    ] {
        let out = run(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success(),
            "exit 0 writing to a full device: {err}"
        );
        assert!(
            std::fs::metadata(full)
                .unwrap()
                .file_type()
                .is_char_device(),
            "/dev/full was replaced"
        );
    }
}
