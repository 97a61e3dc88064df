//! Every input format reads to the same recording: the CSV written from a decoded run, the MCAP
//! recording of its raw USB stream and the raw stream itself; columns are selected by name.

mod common;

use common::{quiet, sim, write_mcap};
use offline::input::{self, Format, InputOptions, Source};

#[test]
fn csv_mcap_and_raw_stream_give_the_same_samples() {
    let dir = tempfile::tempdir().unwrap();
    let (_, all) = sim("static", 4, &["duration_s=4", "channel.loss=0.02"]);
    let decoded = &all.simulated.recording;
    assert!(
        decoded
            .meta("packets_lost")
            .unwrap()
            .parse::<u64>()
            .unwrap()
            > 0
    );
    let csv = dir.path().join("s.csv");
    decoded.write_csv(&csv).unwrap();
    let bin = dir.path().join("s.bin");
    std::fs::write(&bin, &all.raw).unwrap();
    let mcap = dir.path().join("s.MCAP");
    write_mcap(&mcap, &all.raw);
    assert_eq!(Format::of(&csv), Format::Csv);
    assert_eq!(Format::of(&bin), Format::Bin);
    assert_eq!(Format::of(&mcap), Format::Mcap);
    let o = InputOptions::default();
    for path in [&csv, &bin, &mcap] {
        let rec = input::read(path, &o, &mut quiet()).unwrap();
        assert_eq!(rec.len(), decoded.len(), "{}", path.display());
        for name in ["t", "ax", "ay", "az", "gx", "gy", "gz", "mx", "temp"] {
            let (a, b) = (rec.column(name).unwrap(), decoded.column(name).unwrap());
            // Bit for bit, empty cells (NaN) included.
            assert!(
                a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()),
                "{name} of {}",
                path.display()
            );
        }
    }
}

#[test]
fn units_are_converted_on_csv_import_only() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("g.csv");
    std::fs::write(
        &csv,
        "t,ax,ay,az,gx,gy,gz\n0,0,0,1,0,0,90\n0.01,0,0,1,0,0,90\n",
    )
    .unwrap();
    let o = InputOptions {
        units: Some("g,deg/s".into()),
        ..Default::default()
    };
    let rec = input::read(&csv, &o, &mut quiet()).unwrap();
    assert_eq!(rec.column("az").unwrap()[0], 9.80665);
    assert!((rec.column("gz").unwrap()[1] - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
    let bad = InputOptions {
        units: Some("furlong".into()),
        ..Default::default()
    };
    let e = input::read(&csv, &bad, &mut quiet()).unwrap_err();
    assert!(format!("{e:#}").contains("furlong"), "{e:#}");
    let mcap = dir.path().join("x.mcap");
    let e = input::read(&mcap, &o, &mut quiet()).unwrap_err();
    assert!(
        e.to_string().contains("--units applies to CSV files"),
        "{e}"
    );
}

#[test]
fn columns_are_selected_by_name_in_any_order_from_every_format() {
    let dir = tempfile::tempdir().unwrap();
    let (_, all) = sim("static", 5, &["duration_s=1"]);
    let decoded = &all.simulated.recording;
    let csv = dir.path().join("s.csv");
    decoded.write_csv(&csv).unwrap();
    let mcap = dir.path().join("s.mcap");
    write_mcap(&mcap, &all.raw);
    for path in [&csv, &mcap] {
        let src = Source::open(path, &InputOptions::default(), &mut quiet()).unwrap();
        assert!(src.names().iter().any(|n| n == "gz"));
        assert_eq!(src.meta("rate_hz"), Some("640"));
        let mut rows = src.select(&["gz", "t", "gz"]).unwrap();
        let mut row = [0.0; 3];
        let mut n = 0;
        while rows.next_row(&mut row).unwrap() {
            assert_eq!(row[0].to_bits(), decoded.column("gz").unwrap()[n].to_bits());
            assert_eq!(row[1], decoded.column("t").unwrap()[n]);
            assert_eq!(row[2].to_bits(), row[0].to_bits());
            n += 1;
        }
        assert_eq!(n, decoded.len());
        let src = Source::open(path, &InputOptions::default(), &mut quiet()).unwrap();
        let e = src.select(&["gx", "wz_ref"]).err().unwrap();
        assert!(e.to_string().contains("wz_ref"), "{e}");
    }
}

#[test]
fn a_damaged_mcap_is_read_as_far_as_possible_with_a_warning() {
    let dir = tempfile::tempdir().unwrap();
    let (_, all) = sim("static", 6, &["duration_s=20"]);
    let full = dir.path().join("full.mcap");
    write_mcap(&full, &all.raw);
    let bytes = std::fs::read(&full).unwrap();
    let cut = dir.path().join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let mut notices = Vec::new();
    let rec = input::read(&cut, &InputOptions::default(), &mut |n| notices.push(n)).unwrap();
    assert!(!rec.is_empty() && rec.len() < all.simulated.recording.len());
    assert!(!notices.is_empty());
    assert!(
        notices
            .iter()
            .all(|n| n.level == offline::notice::Level::Warning && n.text.contains("cut.mcap")),
        "{notices:?}"
    );
    let e = input::read_mcap(&full, 2, None, &mut quiet()).unwrap_err();
    assert!(e.to_string().contains("no receiver 2"), "{e}");
}

/// A file in g, °/s and milliseconds reads to the SI recording with `--units g,deg/s,ms`; read
/// without, it gets a warning per quantity that names the fix.
#[test]
fn foreign_units_convert_on_import_and_are_detected_when_not_given() {
    let dir = tempfile::tempdir().unwrap();
    let (_, all) = sim("static", 5, &["duration_s=2", "channel.loss=0"]);
    let si = &all.simulated.recording;
    let mut foreign = recording::Recording::new();
    for (k, v) in si.meta_pairs() {
        foreign.set_meta(k, v.as_str());
    }
    let scale = |name: &str| match name {
        "t" => 1e3,
        "ax" | "ay" | "az" => 1.0 / 9.80665,
        "gx" | "gy" | "gz" => 180.0 / std::f64::consts::PI,
        _ => 1.0,
    };
    let names = ["t", "ax", "ay", "az", "gx", "gy", "gz"];
    for name in names {
        let v = si
            .column(name)
            .unwrap()
            .iter()
            .map(|x| x * scale(name))
            .collect();
        foreign.push_column(name, v).unwrap();
    }
    let path = dir.path().join("foreign.csv");
    foreign.write_csv(&path).unwrap();
    let opts = InputOptions {
        units: Some("g,deg/s,ms".into()),
        ..Default::default()
    };
    let mut notices = Vec::new();
    let back = input::read(&path, &opts, &mut |n| notices.push(n.to_string())).unwrap();
    assert!(notices.is_empty(), "{notices:?}");
    for name in names {
        for (a, b) in back
            .column(name)
            .unwrap()
            .iter()
            .zip(si.column(name).unwrap())
        {
            assert!(
                (a - b).abs() <= 1e-12 * b.abs().max(1.0),
                "{name}: {a} vs {b}"
            );
        }
    }
    input::read(&path, &InputOptions::default(), &mut |n| {
        notices.push(n.to_string())
    })
    .unwrap();
    let all = notices.join("\n");
    assert!(all.contains("--units g"), "{all}");
    assert!(all.contains("milliseconds"), "{all}");
    // Rates in °/s during motion exceed any gyroscope's range in rad/s.
    let mut spun = foreign.clone();
    let gz: Vec<f64> = spun
        .remove_column("gz")
        .unwrap()
        .iter()
        .map(|_| 300.0)
        .collect();
    spun.push_column("gz", gz).unwrap();
    let hints = input::unit_hints(&spun);
    assert!(
        hints.iter().any(|h| h.contains("--units deg/s")),
        "{hints:?}"
    );
    assert!(
        input::unit_hints(si).is_empty(),
        "{:?}",
        input::unit_hints(si)
    );
}
