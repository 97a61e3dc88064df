//! CSV recording reader and writer: round trips, unit import, and an error for each kind of bad input.

use std::path::PathBuf;

use recording::{CsvStream, ErrorKind, ReadOptions, Recording, Units};

fn write(dir: &tempfile::TempDir, name: &str, text: &str) -> PathBuf {
    let p = dir.path().join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn read(text: &str) -> Result<Recording, recording::Error> {
    let dir = tempfile::tempdir().unwrap();
    let p = write(&dir, "rec.csv", text);
    Recording::read_csv(&p, &ReadOptions::default())
}

#[test]
fn reads_columns_in_any_order_with_metadata_and_empty_cells() {
    let rec = read("# rate_hz=640\n# device=7\ngx,t,mx\n0.5,0.0,\n-1e-3,0.0015625,42\n").unwrap();
    assert_eq!(rec.len(), 2);
    assert_eq!(rec.names(), ["gx", "t", "mx"]);
    assert_eq!(rec.meta("device"), Some("7"));
    assert_eq!(rec.rate_hz(), Some(640.0));
    assert_eq!(rec.require("gx").unwrap(), [0.5, -1e-3]);
    let mx = rec.require("mx").unwrap();
    assert!(mx[0].is_nan(), "empty cell is no sample");
    assert_eq!(mx[1], 42.0);
}

#[test]
fn rate_falls_back_to_median_time_step_and_repeated_stamps_are_allowed() {
    let rec = read("t,ax\n0,1\n0.01,1\n0.01,1\n0.02,1\n0.5,1\n").unwrap();
    let r = rec.rate_hz().unwrap();
    assert!((r - 100.0).abs() < 1e-9, "{r}");
}

#[test]
fn round_trip_preserves_every_value_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let mut rec = Recording::new();
    rec.set_meta("rate_hz", "640");
    let t: Vec<f64> = (0..1000).map(|i| i as f64 / 640.0).collect();
    let g: Vec<f64> = (0..1000)
        .map(|i| ((i as f64) * 0.731).sin() * 1e-3 + 1e-17)
        .collect();
    let m: Vec<f64> = (0..1000)
        .map(|i| {
            if i % 64 == 0 {
                21.5 + i as f64
            } else {
                f64::NAN
            }
        })
        .collect();
    let pose: Vec<f64> = (0..1000).map(|i| (i / 100) as f64).collect();
    rec.push_column("t", t.clone()).unwrap();
    rec.push_column("gx", g.clone()).unwrap();
    rec.push_column("mx", m.clone()).unwrap();
    rec.push_column("pose", pose.clone()).unwrap();
    let p = dir.path().join("out.csv");
    rec.write_csv(&p).unwrap();
    let back = Recording::read_csv(&p, &ReadOptions::default()).unwrap();
    assert_eq!(back.meta("rate_hz"), Some("640"));
    assert_eq!(back.require("t").unwrap(), t.as_slice());
    assert_eq!(back.require("gx").unwrap(), g.as_slice());
    assert_eq!(back.require("pose").unwrap(), pose.as_slice());
    let bm = back.require("mx").unwrap();
    for (a, b) in bm.iter().zip(&m) {
        assert!(a == b || (a.is_nan() && b.is_nan()));
    }
}

#[test]
fn units_are_converted_on_import() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(&dir, "foreign.csv", "t,ax,gz,mx,temp\n0,1,180,500,21\n");
    let opts = ReadOptions {
        units: Units::parse("g,deg/s,mG").unwrap(),
    };
    let rec = Recording::read_csv(&p, &opts).unwrap();
    assert!((rec.require("ax").unwrap()[0] - 9.80665).abs() < 1e-12);
    assert!((rec.require("gz").unwrap()[0] - std::f64::consts::PI).abs() < 1e-12);
    assert!((rec.require("mx").unwrap()[0] - 50.0).abs() < 1e-12);
    assert_eq!(
        rec.require("temp").unwrap()[0],
        21.0,
        "temperature is never converted"
    );
}

fn expect_err(text: &str) -> recording::Error {
    match read(text) {
        Ok(r) => panic!("expected an error, read {} rows", r.len()),
        Err(e) => e,
    }
}

#[test]
fn not_a_number_names_file_line_and_column() {
    let e = expect_err("# c\nt,ax,ay\n0,1,2\n0.1,1,abc\n");
    assert!(
        matches!(e.kind, ErrorKind::NotANumber(ref s) if s == "abc"),
        "{e:?}"
    );
    assert_eq!(e.line, Some(4));
    assert_eq!(e.column.as_deref(), Some("ay"));
    let msg = e.to_string();
    assert!(
        msg.contains("rec.csv:4") && msg.contains("'ay'") && msg.contains("abc"),
        "{msg}"
    );
}

#[test]
fn written_non_finite_numbers_are_rejected() {
    for bad in ["nan", "NaN", "inf", "-inf", "1e999"] {
        let e = expect_err(&format!("t,ax\n0,{bad}\n"));
        assert!(matches!(e.kind, ErrorKind::NotANumber(_)), "{bad}: {e:?}");
    }
}

#[test]
fn decreasing_time_is_an_error_at_its_line() {
    let e = expect_err("t,ax\n0,1\n1,1\n# a comment in the middle\n0.5,1\n");
    assert!(
        matches!(e.kind, ErrorKind::DecreasingTime { previous, current } if previous == 1.0 && current == 0.5),
        "{e:?}"
    );
    assert_eq!(e.line, Some(5), "comment lines count: {e}");
}

#[test]
fn missing_time_stamp_is_an_error() {
    let e = expect_err("t,ax\n0,1\n,1\n");
    assert_eq!(e.line, Some(3));
    assert_eq!(e.column.as_deref(), Some("t"));
}

#[test]
fn ragged_rows_are_errors_both_ways() {
    let e = expect_err("t,ax,ay\n0,1,2\n0.1,1\n");
    assert!(
        matches!(
            e.kind,
            ErrorKind::Ragged {
                expected: 3,
                found: 2
            }
        ),
        "{e:?}"
    );
    assert_eq!(e.line, Some(3));
    let e = expect_err("t,ax\n0,1,2\n");
    assert!(
        matches!(
            e.kind,
            ErrorKind::Ragged {
                expected: 2,
                found: 3
            }
        ),
        "{e:?}"
    );
}

#[test]
fn missing_required_column_names_it() {
    let rec = read("t,ax\n0,1\n").unwrap();
    let e = rec.require("gz").unwrap_err();
    assert!(matches!(e.kind, ErrorKind::MissingColumn(ref c) if c == "gz"));
    assert!(e.to_string().contains("rec.csv") && e.to_string().contains("gz"));
}

#[test]
fn bad_headers_are_errors() {
    assert!(matches!(expect_err("").kind, ErrorKind::MissingHeader));
    assert!(matches!(
        expect_err("# only comments\n").kind,
        ErrorKind::MissingHeader
    ));
    assert!(matches!(
        expect_err("t,,ax\n").kind,
        ErrorKind::BadHeader(_)
    ));
    assert!(matches!(
        expect_err("t,ax,ax\n").kind,
        ErrorKind::BadHeader(_)
    ));
}

#[test]
fn binary_garbage_is_an_error_not_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("garbage.csv");
    let bytes: Vec<u8> = (0..200_000u32)
        .map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8)
        .collect();
    std::fs::write(&p, bytes).unwrap();
    assert!(Recording::read_csv(&p, &ReadOptions::default()).is_err());
}

#[test]
fn missing_file_is_an_io_error_naming_it() {
    let e = Recording::read_csv(
        std::path::Path::new("/nonexistent/x.csv"),
        &ReadOptions::default(),
    )
    .unwrap_err();
    assert!(matches!(e.kind, ErrorKind::Io(_)));
    assert!(e.to_string().contains("/nonexistent/x.csv"));
}

#[test]
fn stream_reads_selected_columns_in_requested_order() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(&dir, "s.csv", "# rate_hz=340\nt,gx,gy\n0,1,2\n0.1,3,\n");
    let mut s = CsvStream::open(&p, &ReadOptions::default(), &["gy", "gx"]).unwrap();
    assert_eq!(s.meta("rate_hz"), Some("340"));
    let mut row = [0.0; 2];
    assert!(s.next_row(&mut row).unwrap());
    assert_eq!(row, [2.0, 1.0]);
    assert!(s.next_row(&mut row).unwrap());
    assert!(row[0].is_nan() && row[1] == 3.0);
    assert!(!s.next_row(&mut row).unwrap());
    assert_eq!(s.rows_read(), 2);
    assert!(CsvStream::open(&p, &ReadOptions::default(), &["gz"]).is_err());
}

#[test]
fn stream_checks_time_too() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(&dir, "s.csv", "t,gx\n0,1\n-1,2\n");
    let mut s = CsvStream::open(&p, &ReadOptions::default(), &["gx"]).unwrap();
    let mut row = [0.0; 1];
    assert!(s.next_row(&mut row).unwrap());
    assert!(matches!(
        s.next_row(&mut row).unwrap_err().kind,
        ErrorKind::DecreasingTime { .. }
    ));
}

#[test]
fn writer_refuses_mismatched_columns_and_infinite_values() {
    let mut rec = Recording::new();
    rec.push_column("t", vec![0.0, 1.0]).unwrap();
    assert!(rec.push_column("ax", vec![1.0]).is_err());
    rec.push_column("ax", vec![1.0, f64::INFINITY]).unwrap();
    let dir = tempfile::tempdir().unwrap();
    assert!(rec.write_csv(&dir.path().join("x.csv")).is_err());
}

#[test]
fn blanks_around_cells_comments_and_blank_lines_are_tolerated() {
    let rec = read("t, gx ,gy\n 0.0 , 1.5,\t2\n  # a comment\n   \n0.5,  , -3 \n").unwrap();
    assert_eq!(rec.require("t").unwrap(), &[0.0, 0.5]);
    assert_eq!(rec.require("gx").unwrap()[0], 1.5);
    assert!(
        rec.require("gx").unwrap()[1].is_nan(),
        "blank cell = no sample"
    );
    assert_eq!(rec.require("gy").unwrap(), &[2.0, -3.0]);
}

#[test]
fn a_file_whose_first_line_is_numeric_has_no_header() {
    // As NBS14 and Stable32 data are published: a comment, then one value per line.
    let rec = read("# NBS14, tau0 = 1 s\n8.9e-1\n-1.5e-1\n\n3.0e-1\n").unwrap();
    assert_eq!(rec.names(), [recording::HEADERLESS_SINGLE]);
    assert_eq!(rec.require("value").unwrap(), [0.89, -0.15, 0.3]);
    let rec = read("0,1.5,2\n0.1,2.5,3\n").unwrap();
    assert_eq!(rec.names(), ["c1", "c2", "c3"]);
    assert_eq!(rec.require("c1").unwrap(), [0.0, 0.1]);
    // Errors still name the file's own line numbers.
    let e = read("# c\n1.0\n2.0\nx\n").unwrap_err();
    assert_eq!(e.line, Some(4), "{e}");
    // A header that merely contains a number is still a header.
    let rec = read("t,1\n0,2\n").unwrap();
    assert_eq!(rec.names(), ["t", "1"]);
}

#[test]
fn the_streaming_reader_reads_headerless_files_too() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(&dir, "x.txt", "5\n6\n7\n");
    let mut s = CsvStream::open(&p, &ReadOptions::default(), &["value"]).unwrap();
    let mut row = [0.0];
    let mut got = Vec::new();
    while s.next_row(&mut row).unwrap() {
        got.push(row[0]);
    }
    assert_eq!(got, [5.0, 6.0, 7.0]);
}
