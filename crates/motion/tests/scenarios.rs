//! Properties of the individual scenarios that calibration and tracking rely on.

use motion::{
    ClimateConfig, CubeConfig, EdgeSet, MagRotationConfig, Motion, MotionError, STANDARD_GRAVITY,
    ScenarioConfig, StaticConfig, TurntableConfig, WalkConfig, cube_pose_up_vectors, sample_grid,
};
use nalgebra::{DMatrix, Vector3};

const G: f64 = STANDARD_GRAVITY;

/// Mean specific force (m/s²) of each labelled cube pose, in pose order.
fn cube_pose_forces(m: &dyn Motion) -> Vec<(u32, Vector3<f64>, usize)> {
    let mut out: Vec<(u32, Vector3<f64>, usize)> = Vec::new();
    for s in sample_grid(m, 100.0) {
        if let Some(p) = s.label.pose {
            assert!(s.label.stationary);
            match out.last_mut() {
                Some(last) if last.0 == p => {
                    last.1 += s.f_b;
                    last.2 += 1;
                }
                _ => out.push((p, s.f_b, 1)),
            }
        } else {
            assert!(!s.label.stationary, "unlabelled rest at t={}", s.t);
        }
    }
    out.into_iter()
        .map(|(p, f, n)| (p, f / n as f64, n))
        .collect()
}

/// Jacobian (12×9) of the norm residual `‖T·K·(a − b)‖ − g` with respect to
/// `[b (3), k (3), T upper off-diagonals xy, xz, yz]` at the nominal sensor, from measured forces.
fn norm_model_jacobian(forces: &[Vector3<f64>]) -> DMatrix<f64> {
    let mut j = DMatrix::zeros(forces.len(), 9);
    for (i, a) in forces.iter().enumerate() {
        let u = a / a.norm();
        let row = [
            -u.x,
            -u.y,
            -u.z,
            a.x * u.x,
            a.y * u.y,
            a.z * u.z,
            u.x * a.y,
            u.x * a.z,
            u.y * a.z,
        ];
        for (c, v) in row.iter().enumerate() {
            j[(i, c)] = *v;
        }
    }
    j
}

/// Singular values of the column-normalised Jacobian, descending.
fn scaled_singular_values(j: &DMatrix<f64>) -> Vec<f64> {
    let mut js = j.clone();
    for mut c in js.column_iter_mut() {
        // A column that is zero up to rounding stays zero rather than being blown up to unit norm.
        let n = c.norm();
        if n > 1e-9 {
            c /= n;
        } else {
            c.fill(0.0);
        }
    }
    let mut sv: Vec<f64> = js
        .svd(false, false)
        .singular_values
        .iter()
        .copied()
        .collect();
    sv.sort_by(|a, b| b.total_cmp(a));
    sv
}

#[test]
fn cube_poses_are_the_stated_orientations() {
    let cfg = CubeConfig::default();
    let m = cfg.build(3).unwrap();
    let poses = cube_pose_forces(&m);
    let up = cube_pose_up_vectors(EdgeSet::Observable);
    assert_eq!(poses.len(), 12);
    for (i, (p, f, n)) in poses.iter().enumerate() {
        assert_eq!(*p as usize, i + 1);
        // 10 s dwell at 100 Hz, ±1 sample at the segment edges.
        assert!((*n as i64 - 1000).abs() <= 1, "pose {p}: {n} samples");
        assert!(
            (f - up[i] * G).norm() < 1e-9,
            "pose {p}: {f} vs {}",
            up[i] * G
        );
    }
    // Faces: exactly one axis carries gravity; edges: two axes at 45°.
    for u in &up[..6] {
        assert_eq!(u.iter().filter(|c| c.abs() == 1.0).count(), 1);
    }
    for u in &up[6..] {
        assert_eq!(
            u.iter()
                .filter(|c| (c.abs() - 0.5f64.sqrt()).abs() < 1e-15)
                .count(),
            2
        );
    }
    assert_eq!(m.duration_s(), 12.0 * 10.0 + 11.0 * 3.0);
}

#[test]
fn cube_jacobian_rank() {
    let observable = cube_pose_forces(&CubeConfig::default().build(1).unwrap());
    let forces: Vec<_> = observable.iter().map(|p| p.1).collect();
    let sv = scaled_singular_values(&norm_model_jacobian(&forces));
    let cond = sv[0] / sv[8];
    println!("observable edge set: singular values {sv:.3?}, condition {cond:.2}");
    assert!(sv[8] > 0.1, "all nine parameters observable: {sv:?}");
    assert!(cond < 5.0, "condition number {cond}");

    // The paper's tilts about x and y only: the x–y coupling column is identically zero.
    let paper = cube_pose_forces(
        &CubeConfig {
            edges: EdgeSet::PaperXy,
            ..Default::default()
        }
        .build(1)
        .unwrap(),
    );
    let forces: Vec<_> = paper.iter().map(|p| p.1).collect();
    let j = norm_model_jacobian(&forces);
    assert!(
        j.column(6).norm() < 1e-9,
        "x–y coupling must be unobservable with tilts about x and y"
    );
    let sv = scaled_singular_values(&j);
    assert!(sv[7] > 0.1 && sv[8] < 1e-9, "rank 8: {sv:?}");

    // Faces alone: biases and scales are fixed (two opposite faces per axis), misalignment is not.
    let j = norm_model_jacobian(&forces[..6]);
    for c in 6..9 {
        assert!(
            j.column(c).norm() < 1e-9,
            "faces only: misalignment column {c} must vanish"
        );
    }
    let sv = scaled_singular_values(&j.columns(0, 6).into_owned());
    assert!(sv[5] > 0.1, "faces only: bias and scale observable: {sv:?}");
}

#[test]
fn turntable_rates_are_exact_and_labelled() {
    let cfg = TurntableConfig::default();
    let m = cfg.build(0).unwrap();
    // Runs of constant commanded rate, in order.
    let mut runs: Vec<(Vector3<f64>, usize)> = Vec::new();
    let mut prev_some = false;
    for s in sample_grid(&m, 100.0) {
        match s.label.w_ref {
            Some(w) => {
                assert_eq!(w, s.omega_b, "t={}", s.t);
                if prev_some && runs.last().is_some_and(|r| r.0 == w) {
                    if let Some(r) = runs.last_mut() {
                        r.1 += 1;
                    }
                } else {
                    runs.push((w, 1));
                }
                prev_some = true;
            }
            None => prev_some = false,
        }
    }
    assert_eq!(runs.len(), 27);
    let axes = [Vector3::x(), Vector3::y(), Vector3::z()];
    for (k, (w, n)) in runs.iter().enumerate() {
        let rate = (-400.0 + 100.0 * (k % 9) as f64).to_radians();
        assert_eq!(*w, axes[k / 9] * rate, "segment {k}");
        assert!(
            (*n as i64 - 900).abs() <= 1,
            "segment {k}: {n} samples of constant rate"
        );
    }
    // Mounted with the rotation axis vertical: gravity stays on that body axis.
    let s = m.sample(50.5);
    assert!((s.f_b - Vector3::x() * G).norm() < 1e-9, "{}", s.f_b);
}

#[test]
fn climate_chamber_ramps_temperature() {
    let m = ClimateConfig::default().build(0).unwrap();
    assert_eq!(m.duration_s(), 4800.0);
    assert_eq!(m.sample(0.0).temp_c, 5.0);
    assert_eq!(m.sample(600.0).temp_c, 5.0);
    assert!((m.sample(600.0 + 1800.0).temp_c - 30.0).abs() < 1e-12);
    assert_eq!(m.sample(4200.0).temp_c, 55.0);
    assert_eq!(m.sample(4800.0).temp_c, 55.0);
    assert!(sample_grid(&m, 1.0).all(|s| s.label.stationary && s.vel == Vector3::zeros()));
}

#[test]
fn static_holds_the_configured_pose_for_four_hours() {
    let cfg = StaticConfig {
        roll_deg: 90.0,
        ..Default::default()
    };
    let m = cfg.build(0).unwrap();
    assert_eq!(m.duration_s(), 4.0 * 3600.0);
    let s = m.sample(7000.0);
    // Rolled 90° about x: R = Rx(90°) turns body y to the vertical, so gravity reads on +y.
    assert!(
        (s.f_b - Vector3::new(0.0, G, 0.0)).norm() < 1e-12,
        "{}",
        s.f_b
    );
    assert_eq!(s.temp_c, 25.0);
}

/// Singular values (descending, columns normalised) of the ellipsoid-fit design matrix
/// `[x², y², z², xy, xz, yz, x, y, z]` of the body-frame field directions during `m`. The constant
/// term is left out: points on a sphere make it collinear with `x² + y² + z²`.
fn ellipsoid_design_singular_values(m: &dyn Motion, field: Vector3<f64>) -> Vec<f64> {
    let rows: Vec<[f64; 9]> = sample_grid(m, 20.0)
        .map(|s| {
            let b = s.q_nb.inverse_transform_vector(&field);
            [
                b.x * b.x,
                b.y * b.y,
                b.z * b.z,
                b.x * b.y,
                b.x * b.z,
                b.y * b.z,
                b.x,
                b.y,
                b.z,
            ]
        })
        .collect();
    let j = DMatrix::from_fn(rows.len(), 9, |r, c| rows[r][c]);
    scaled_singular_values(&j)
}

#[test]
fn mag_rotation_makes_an_ellipsoid_fit_well_posed_for_any_field() {
    let m = MagRotationConfig::default().build(0).unwrap();
    assert!((m.duration_s() - 121.0).abs() < 1e-9);
    for dip_deg in [0.0f64, 30.0, 65.0, 90.0] {
        for heading_deg in [0.0f64, 45.0, 200.0] {
            let (dip, hd) = (dip_deg.to_radians(), heading_deg.to_radians());
            let field = Vector3::new(dip.cos() * hd.sin(), dip.cos() * hd.cos(), -dip.sin());
            let sv = ellipsoid_design_singular_values(&m, field);
            let cond = sv[0] / sv[8];
            println!(
                "dip {dip_deg}°, heading {heading_deg}°: ellipsoid design condition {cond:.1}"
            );
            assert!(
                cond < 15.0,
                "dip {dip_deg}°, heading {heading_deg}°: condition {cond}, {sv:?}"
            );
        }
    }
    // Turns about the body axes only cannot see the x–y term of a vertical field.
    let xyz = MagRotationConfig {
        axes: vec![[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        ..Default::default()
    };
    let sv = ellipsoid_design_singular_values(&xyz.build(0).unwrap(), Vector3::new(0.0, 0.0, -1.0));
    assert!(sv[8] < 1e-9, "{sv:?}");
}

#[test]
fn configs_have_defaults_and_reject_bad_values() {
    for name in ScenarioConfig::NAMES {
        let cfg = ScenarioConfig::default_for(name).unwrap();
        assert_eq!(cfg.name(), name);
        let json = serde_json::to_string(&cfg).unwrap();
        let back: ScenarioConfig = serde_json::from_str(&json).unwrap();
        assert_eq!(back, cfg);
    }
    let partial: ScenarioConfig = serde_json::from_str(r#"{"scenario":"walk","laps":1}"#).unwrap();
    assert_eq!(
        partial,
        ScenarioConfig::Walk(WalkConfig {
            laps: 1,
            ..Default::default()
        })
    );
    assert!(serde_json::from_str::<ScenarioConfig>(r#"{"scenario":"walk","lapz":1}"#).is_err());
    assert!(matches!(
        ScenarioConfig::default_for("jog"),
        Err(MotionError::UnknownScenario(_))
    ));

    let bad = WalkConfig {
        stride_length_m: 0.0,
        ..Default::default()
    }
    .build(0);
    assert!(
        matches!(
            bad,
            Err(MotionError::InvalidParameter {
                name: "stride_length_m",
                ..
            })
        ),
        "{bad:?}"
    );
    let huge = WalkConfig {
        loop_length_m: 1e5,
        laps: 10_000,
        ..Default::default()
    }
    .build(0);
    assert!(
        matches!(huge, Err(MotionError::TooLarge { .. })),
        "{huge:?}"
    );
    assert!(
        StaticConfig {
            duration_s: f64::NAN,
            ..Default::default()
        }
        .build(0)
        .is_err()
    );
    assert!(
        TurntableConfig {
            axes: "xq".into(),
            ..Default::default()
        }
        .build(0)
        .is_err()
    );
    assert!(
        TurntableConfig {
            ramp_s: 20.0,
            ..Default::default()
        }
        .build(0)
        .is_err()
    );
    assert!(
        MagRotationConfig {
            axes: vec![[0.0, 0.0, 0.0]],
            ..Default::default()
        }
        .build(0)
        .is_err()
    );
    let msg = CubeConfig {
        dwell_s: -1.0,
        ..Default::default()
    }
    .build(0)
    .unwrap_err()
    .to_string();
    assert!(msg.contains("dwell_s"), "{msg}");
}
