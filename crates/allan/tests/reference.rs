//! The estimators against published ground truth: every Stable32 table in `tests/data/`
//! (values to Stable32's printed five significant digits, term counts exact, confidence bounds
//! within 1e-3 relative) and the NBS14 sets (NIST SP 1065 pp. 107–108, seven digits).

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic on broken fixtures

use std::path::PathBuf;

use allan::analysis::{NoiseModel, Options, analyse_factors};
use allan::{Deviation, Phase};

fn data(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(rel)
}

fn read_series(rel: &str) -> Vec<f64> {
    std::fs::read_to_string(data(rel))
        .unwrap()
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .map(|l| l.parse::<f64>().unwrap())
        .collect()
}

struct Row {
    m: usize,
    tau: f64,
    n: usize,
    alpha: i32,
    lo: f64,
    dev: f64,
    hi: f64,
}

fn read_table(rel: &str) -> Vec<Row> {
    std::fs::read_to_string(data(rel))
        .unwrap()
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .map(|l| {
            let f: Vec<&str> = l.split_whitespace().collect();
            Row {
                m: f[0].parse().unwrap(),
                tau: f[1].parse().unwrap(),
                n: f[2].parse().unwrap(),
                alpha: f[3].parse().unwrap(),
                lo: f[4].parse().unwrap(),
                dev: f[5].parse().unwrap(),
                hi: f[6].parse().unwrap(),
            }
        })
        .collect()
}

/// Half a unit in the last of `digits` significant digits of `printed`.
fn half_ulp(printed: f64, digits: i32) -> f64 {
    let e = printed.abs().log10().floor() as i32;
    0.5 * 10f64.powi(e - (digits - 1)) * (1.0 + 1e-9)
}

/// Stable32 prints its confidence factor as 0.683.
const STABLE32_CI: f64 = 0.683;

fn check_table(phase: &Phase, table: &str, dev: Deviation) -> usize {
    let rows = read_table(table);
    assert!(!rows.is_empty(), "{table}");
    let with_ci = rows.iter().any(|r| r.lo > 0.0);
    let mut checked_ci = 0;
    for r in &rows {
        let opts = Options {
            deviation: dev,
            confidence: STABLE32_CI,
            noise: if with_ci {
                NoiseModel::Fixed(r.alpha)
            } else {
                NoiseModel::None
            },
        };
        let curve = analyse_factors(phase, &[r.m], &opts, &mut |_, _| {});
        let p = curve.points[0];
        assert_eq!(p.n, r.n, "{table} m={} term count", r.m);
        assert!(
            (p.tau - r.tau).abs() <= half_ulp(r.tau, 5),
            "{table} m={} tau {} vs {}",
            r.m,
            p.tau,
            r.tau
        );
        assert!(
            (p.dev - r.dev).abs() <= half_ulp(r.dev, 5),
            "{table} m={}: {:.6e} vs Stable32 {:.4e}",
            r.m,
            p.dev,
            r.dev
        );
        if with_ci {
            let (lo, hi) = (p.lo.unwrap(), p.hi.unwrap());
            assert!(
                ((lo - r.lo) / r.lo).abs() < 1e-3,
                "{table} m={} lo {lo:.5e} vs {:.4e}",
                r.m,
                r.lo
            );
            assert!(
                ((hi - r.hi) / r.hi).abs() < 1e-3,
                "{table} m={} hi {hi:.5e} vs {:.4e}",
                r.m,
                r.hi
            );
            checked_ci += 1;
        }
    }
    checked_ci
}

fn phase_dat() -> Phase {
    Phase::from_phase(read_series("allantools_phasedat/PHASE.DAT"), 1.0).unwrap()
}

#[test]
fn phase_dat_octave_tables_with_confidence_bounds() {
    let p = phase_dat();
    assert_eq!(p.len(), 1001);
    for (table, dev) in [
        (
            "allantools_phasedat/phase_dat_adev_octave.txt",
            Deviation::Adev,
        ),
        (
            "allantools_phasedat/phase_dat_oadev_octave.txt",
            Deviation::Oadev,
        ),
        (
            "allantools_phasedat/phase_dat_mdev_octave.txt",
            Deviation::Mdev,
        ),
        (
            "allantools_phasedat/phase_dat_hdev_octave.txt",
            Deviation::Hdev,
        ),
        (
            "allantools_phasedat/phase_dat_ohdev_octave.txt",
            Deviation::Ohdev,
        ),
        (
            "allantools_phasedat/phase_dat_totdev_octave.txt",
            Deviation::Totdev,
        ),
    ] {
        assert!(check_table(&p, table, dev) >= 8, "{table}: CI rows");
    }
}

#[test]
fn phase_dat_all_tau_tables() {
    let p = phase_dat();
    for (table, dev, rows) in [
        (
            "allantools_phasedat/phase_dat_adev.txt",
            Deviation::Adev,
            125,
        ),
        (
            "allantools_phasedat/phase_dat_oadev.txt",
            Deviation::Oadev,
            139,
        ),
        (
            "allantools_phasedat/phase_dat_mdev.txt",
            Deviation::Mdev,
            139,
        ),
    ] {
        assert_eq!(read_table(table).len(), rows);
        check_table(&p, table, dev);
    }
}

#[test]
fn pink_frequency_tables() {
    let y = read_series("allantools_pink/pink_frequency.txt");
    assert_eq!(y.len(), 10_000);
    let p1 = Phase::from_rate(&y, 1.0).unwrap();
    assert_eq!(
        check_table(
            &p1,
            "allantools_pink/s32_oadev_octave.txt",
            Deviation::Oadev
        ),
        12
    );
    let p42 = Phase::from_rate(&y, 42.0).unwrap();
    check_table(&p42, "allantools_pink/oadev.txt", Deviation::Oadev);
    check_table(&p42, "allantools_pink/adev.txt", Deviation::Adev);
}

/// NBS14 to seven significant digits: within one unit of the 7th digit. Half a unit is not
/// attainable for every published value: HDEV and OHDEV at τ = 1 are the same number, yet the
/// published tables print it as 70.80608 and 70.80607.
fn nbs14_check(phase: &Phase, dev: Deviation, expected: &[(usize, f64)], digits: i32) {
    for &(m, want) in expected {
        let (var, _) = allan::estimators::variance(phase, dev, m).unwrap();
        let got = var.sqrt();
        assert!(
            (got - want).abs() <= 2.0 * half_ulp(want, digits),
            "NBS14 {} m={m}: {got:.8e} vs {want:.7e}",
            dev.name()
        );
    }
}

#[test]
fn nbs14_1000_point_to_seven_digits() {
    // Regenerate the set from its definition and check it equals the stored file.
    let mut n: u64 = 1_234_567_890;
    let mut y = Vec::with_capacity(1000);
    for _ in 0..1000 {
        y.push(n as f64 / 2_147_483_647.0);
        n = (16_807 * n) % 2_147_483_647;
    }
    let stored = read_series("nbs14/nbs14_1000_freq.txt");
    assert_eq!(stored.len(), 1000);
    for (a, b) in y.iter().zip(&stored) {
        assert!((a - b).abs() <= 1e-15 * b.abs(), "{a} {b}");
    }
    let p = Phase::from_rate(&y, 1.0).unwrap();
    use Deviation::*;
    nbs14_check(
        &p,
        Adev,
        &[(1, 2.922319e-01), (10, 9.965736e-02), (100, 3.897804e-02)],
        7,
    );
    nbs14_check(
        &p,
        Oadev,
        &[(1, 2.922319e-01), (10, 9.159953e-02), (100, 3.241343e-02)],
        7,
    );
    nbs14_check(
        &p,
        Mdev,
        &[(1, 2.922319e-01), (10, 6.172376e-02), (100, 2.170921e-02)],
        7,
    );
    nbs14_check(
        &p,
        Hdev,
        &[(1, 2.943883e-01), (10, 1.052754e-01), (100, 3.910860e-02)],
        7,
    );
    nbs14_check(
        &p,
        Ohdev,
        &[(1, 2.943883e-01), (10, 9.581083e-02), (100, 3.237638e-02)],
        7,
    );
    nbs14_check(
        &p,
        Totdev,
        &[(1, 2.922319e-01), (10, 9.134743e-02), (100, 3.406530e-02)],
        7,
    );
}

#[test]
fn nbs14_10_point_phase_and_9_point_frequency() {
    use Deviation::*;
    let x = read_series("nbs14/nbs14_10_phase.txt");
    assert_eq!(x.len(), 10);
    let y = read_series("nbs14/nbs14_9_freq.txt");
    let from_phase = Phase::from_phase(x, 1.0).unwrap();
    let from_freq = Phase::from_rate(&y, 1.0).unwrap();
    for p in [&from_phase, &from_freq] {
        nbs14_check(p, Adev, &[(1, 91.22945), (2, 115.8082)], 7);
        nbs14_check(p, Oadev, &[(1, 91.22945), (2, 85.95287)], 7);
        nbs14_check(p, Mdev, &[(1, 91.22945), (2, 74.78849)], 7);
        nbs14_check(p, Hdev, &[(1, 70.80608), (2, 116.7980)], 7);
        nbs14_check(p, Ohdev, &[(1, 70.80607), (2, 85.61487)], 7);
        nbs14_check(p, Totdev, &[(1, 91.22945), (2, 93.90379)], 7);
    }
}
