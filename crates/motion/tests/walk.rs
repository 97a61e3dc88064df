//! The walk's ground truth: a realistic, closed, exactly consistent foot trajectory.

mod common;

use motion::{Motion, STANDARD_GRAVITY, WalkConfig, sample_grid};
use nalgebra::Vector3;

/// Toe-up foot pitch (°) from the attitude: the elevation of the body x axis.
fn toe_up_pitch_deg(s: &motion::TruthSample) -> f64 {
    let x = s.q_nb * Vector3::x();
    x.z.atan2(x.xy().norm()).to_degrees()
}

#[test]
fn integrating_rates_and_specific_force_at_640_hz_reproduces_the_walk() {
    let m = WalkConfig::default().build(2024).unwrap();
    let e = common::strapdown(&m, 640.0, STANDARD_GRAVITY);
    println!(
        "walk strapdown at 640 Hz over {:.1} s: position {:.3e} m, attitude {:.3e}°",
        m.duration_s(),
        e.pos,
        e.att.to_degrees()
    );
    assert!(e.pos < 0.01, "position error {} m", e.pos);
    assert!(
        e.att.to_degrees() < 0.1,
        "attitude error {}°",
        e.att.to_degrees()
    );
}

#[test]
fn stance_is_exact_rest_and_covers_the_configured_fraction() {
    let cfg = WalkConfig::default();
    let m = cfg.build(5).unwrap();
    let mut moving = 0usize;
    let mut total = 0usize;
    for s in sample_grid(&m, 640.0) {
        total += 1;
        if s.label.stationary {
            assert_eq!(s.vel, Vector3::zeros());
            assert_eq!(s.omega_b, Vector3::zeros());
            assert_eq!(s.pos.z, 0.0, "flat floor");
        } else {
            moving += 1;
        }
    }
    // Rest at both ends plus the stance fraction of every cycle.
    let walking = m.duration_s() - cfg.start_rest_s - cfg.end_rest_s;
    let moving_s = moving as f64 / 640.0;
    let expected = m.stride_count() as f64 * cfg.stride_period_s * (1.0 - cfg.stance_fraction);
    println!(
        "moving {moving_s:.2} s of {walking:.2} s walking, {} strides",
        m.stride_count()
    );
    // Stride periods vary (uniform, 3 % std) but their mean over ~60 strides is within ~1 %.
    assert!(
        (moving_s - expected).abs() < 0.015 * expected,
        "{moving_s} vs {expected}"
    );
    assert!(total > 0);
}

#[test]
fn walk_is_three_closed_round_trips_of_about_sixty_metres() {
    let cfg = WalkConfig::default();
    let m = cfg.build(9).unwrap();
    assert_eq!(cfg.nominal_distance_m(), 60.0);
    let d = m.path_length_m();
    println!(
        "foot path {d:.2} m over {} strides, {:.1} s",
        m.stride_count(),
        m.duration_s()
    );
    // Turns in place on the outside of the line add a few decimetres.
    assert!(d > 60.0 && d < 62.0, "{d}");
    let fp = m.footprints();
    // Back at the start facing the other way: the right foot is on the other side of the line.
    let end = fp[fp.len() - 1];
    assert!(
        (end.pos - Vector3::new(0.0, 2.0 * cfg.foot_offset_m, 0.0)).norm() < 1e-9,
        "{}",
        end.pos
    );
    assert!((end.yaw - 5.0 * std::f64::consts::PI).abs() < 1e-12);
    // Never further than the loop from the start.
    assert!(
        fp.iter()
            .all(|f| f.pos.x > -0.3 && f.pos.x < 10.3 && f.pos.y.abs() < 0.35)
    );
    let s = m.sample(m.duration_s());
    assert_eq!(s.pos, end.pos);
}

#[test]
fn gait_is_realistic() {
    let cfg = WalkConfig::default();
    let m = cfg.build(17).unwrap();
    let (mut max_h, mut min_pitch, mut max_pitch, mut max_speed, mut max_rate, mut max_f) =
        (0f64, 0f64, 0f64, 0f64, 0f64, 0f64);
    let mut lowest_sole = f64::INFINITY;
    let toe = Vector3::new(cfg.imu_to_toe_m, 0.0, -cfg.imu_height_m);
    let heel = Vector3::new(-cfg.imu_to_heel_m, 0.0, -cfg.imu_height_m);
    for s in sample_grid(&m, 640.0) {
        max_h = max_h.max(s.pos.z);
        let p = toe_up_pitch_deg(&s);
        min_pitch = min_pitch.min(p);
        max_pitch = max_pitch.max(p);
        max_speed = max_speed.max(s.vel.norm());
        max_rate = max_rate.max(s.omega_b.norm());
        max_f = max_f.max(s.f_b.amax());
        // Sole height above the floor (the floor is at −imu_height).
        for c in [toe, heel] {
            lowest_sole = lowest_sole.min((s.pos + s.q_nb * c).z + cfg.imu_height_m);
        }
    }
    println!(
        "max sensor height {max_h:.3} m, pitch {min_pitch:.1}…{max_pitch:.1}°, speed {max_speed:.2} m/s, \
         rate {:.0}°/s, |f| per axis {:.1} m/s² ({:.2} g), lowest sole point {lowest_sole:.4} m",
        max_rate.to_degrees(),
        max_f,
        max_f / STANDARD_GRAVITY
    );
    // Foot clearance ~0.1 m; toe-off −30…−60°, heel strike ~+20° (±3σ of the variation).
    assert!((0.08..0.25).contains(&max_h), "{max_h}");
    assert!((-60.0..-30.0).contains(&min_pitch), "{min_pitch}");
    assert!((15.0..30.0).contains(&max_pitch), "{max_pitch}");
    // Foot speed peaks at 3–4 × walking speed; rates within the ITG3200's ±2000 °/s.
    assert!((3.0..7.0).contains(&max_speed), "{max_speed}");
    assert!(max_rate.to_degrees() < 2000.0);
    // The sole never goes through the floor (toe and heel pivots keep it on or above it).
    assert!(lowest_sole > -1e-3, "{lowest_sole}");
}
