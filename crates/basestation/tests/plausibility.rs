//! Options no computation can use are refused before any work, naming the option: never a NaN
//! trajectory or an absurd calibration written with exit status 0.

use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_basestation"))
}

#[test]
fn nan_zero_and_negative_options_fail_naming_the_option() {
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("rec.csv");
    let made = bin()
        .args([
            "simulate",
            "static",
            "--quiet",
            "--set",
            "duration_s=2",
            "--out",
        ])
        .arg(&rec)
        .output()
        .unwrap();
    assert!(
        made.status.success(),
        "{}",
        String::from_utf8_lossy(&made.stderr)
    );
    let out = dir.path().join("out");
    let cases: [(&[&str], &[&str], &str); 6] = [
        (&["track"], &["--zaru", "nan"], "--zaru"),
        (
            &["track"],
            &["--detector", "shoe", "--threshold=-1"],
            "--threshold",
        ),
        (&["calibrate", "accel"], &["--gravity", "0"], "--gravity"),
        (&["calibrate", "accel"], &["--gravity", "1"], "not in g"),
        (&["calibrate", "mag"], &["--field-ut", "nan"], "--field-ut"),
        (&["allan"], &["--rate=-640"], "--rate"),
    ];
    for (cmd, opts, want) in cases {
        let o = bin()
            .args(cmd)
            .arg(&rec)
            .args(opts)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{cmd:?} {opts:?}: {err}");
        assert!(err.contains(want), "{cmd:?} {opts:?}: {err}");
        assert!(!out.exists(), "{cmd:?} {opts:?} wrote its output");
    }
    let o = bin()
        .args(["run", "--source", "sim:static", "--duration=-1"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("above 0"));
}
