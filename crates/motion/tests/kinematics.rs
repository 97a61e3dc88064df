//! Every scenario is one smooth trajectory: analytic derivatives match finite differences,
//! integrating the body rates and specific forces reproduces pose, and rest is exact rest.

mod common;

use common::{diff_errors, strapdown};
use motion::{
    ClimateConfig, CubeConfig, MagRotationConfig, Motion, STANDARD_GRAVITY, ScenarioConfig,
    StaticConfig, TurntableConfig, WalkConfig, sample_grid,
};
use nalgebra::Vector3;

fn short_scenarios() -> Vec<(&'static str, Box<dyn Motion>)> {
    // The static and climate scenarios are hours long but trivially static; shorten them so that
    // strapdown over the whole scenario stays fast.
    let st = StaticConfig {
        duration_s: 60.0,
        roll_deg: 10.0,
        pitch_deg: -20.0,
        yaw_deg: 30.0,
        ..Default::default()
    };
    let cl = ClimateConfig {
        hold_start_s: 10.0,
        ramp_s: 30.0,
        hold_end_s: 10.0,
        ..Default::default()
    };
    vec![
        ("static", Box::new(st.build(1).unwrap())),
        ("cube", Box::new(CubeConfig::default().build(2).unwrap())),
        (
            "turntable",
            Box::new(TurntableConfig::default().build(3).unwrap()),
        ),
        (
            "mag-rotation",
            Box::new(MagRotationConfig::default().build(4).unwrap()),
        ),
        ("climate-chamber", Box::new(cl.build(5).unwrap())),
        ("walk", Box::new(WalkConfig::default().build(6).unwrap())),
    ]
}

#[test]
fn derivatives_match_finite_differences_in_every_scenario() {
    for name in ScenarioConfig::NAMES {
        let m = ScenarioConfig::default_for(name)
            .unwrap()
            .build(11)
            .unwrap();
        let e = diff_errors(m.as_ref(), STANDARD_GRAVITY, 3000, 42);
        println!("{name}: {e:?}");
        assert!(e.vel < 1e-6, "{name}: velocity vs d(pos)/dt: {e:?}");
        assert!(e.f_b < 2e-3, "{name}: specific force vs d(vel)/dt: {e:?}");
        assert!(e.omega < 1e-6, "{name}: body rate vs attitude: {e:?}");
    }
}

#[test]
fn strapdown_reproduces_pose_in_every_scenario() {
    for (name, m) in short_scenarios() {
        let e = strapdown(m.as_ref(), 640.0, STANDARD_GRAVITY);
        println!(
            "{name}: {} samples, max position error {:.3e} m, attitude {:.3e}°",
            e.samples,
            e.pos,
            e.att.to_degrees()
        );
        assert!(e.pos < 0.01, "{name}: position error {} m", e.pos);
        assert!(
            e.att.to_degrees() < 0.1,
            "{name}: attitude error {}°",
            e.att.to_degrees()
        );
    }
}

#[test]
fn rest_is_exact_and_specific_force_is_gravity_at_rest() {
    for (name, m) in short_scenarios() {
        let mut rest = 0usize;
        for s in sample_grid(m.as_ref(), 200.0) {
            if s.label.stationary {
                rest += 1;
                assert_eq!(s.vel, Vector3::zeros(), "{name} t={}", s.t);
                assert_eq!(s.omega_b, Vector3::zeros(), "{name} t={}", s.t);
                let expect =
                    s.q_nb
                        .inverse_transform_vector(&Vector3::new(0.0, 0.0, STANDARD_GRAVITY));
                // Nothing but gravity: only the rotation's rounding separates the two.
                assert!((s.f_b - expect).norm() < 1e-12, "{name} t={}", s.t);
            }
        }
        assert!(rest > 0, "{name} never rests");
    }
}

#[test]
fn every_scenario_starts_at_the_origin_at_rest_and_clamps_time() {
    for (name, m) in short_scenarios() {
        let s0 = m.sample(0.0);
        assert_eq!(s0.pos, Vector3::zeros(), "{name}");
        assert_eq!(s0.vel, Vector3::zeros(), "{name}");
        assert_eq!(m.sample(-5.0), s0, "{name}");
        assert_eq!(m.sample(f64::NAN), s0, "{name}");
        let end = m.sample(m.duration_s());
        assert_eq!(m.sample(m.duration_s() + 100.0).pos, end.pos, "{name}");
        assert_eq!(end.vel, Vector3::zeros(), "{name}");
    }
}

#[test]
fn sampling_is_deterministic_in_the_seed() {
    for name in ScenarioConfig::NAMES {
        let cfg = ScenarioConfig::default_for(name).unwrap();
        let (a, b) = (cfg.build(7).unwrap(), cfg.build(7).unwrap());
        let t = a.duration_s() * 0.37;
        assert_eq!(a.sample(t), b.sample(t), "{name}");
    }
    let (a, b) = (
        WalkConfig::default().build(1).unwrap(),
        WalkConfig::default().build(2).unwrap(),
    );
    assert_ne!(
        a.sample(20.0).pos,
        b.sample(20.0).pos,
        "the seed must vary the walk"
    );
}

#[test]
fn sample_grid_uses_exact_times() {
    let m = StaticConfig {
        duration_s: 1.0,
        ..Default::default()
    }
    .build(0)
    .unwrap();
    let t: Vec<f64> = sample_grid(&m, 640.0).map(|s| s.t).collect();
    assert_eq!(t.len(), 641);
    assert_eq!(t[640], 1.0);
    assert_eq!(t[3], 3.0 / 640.0);
    assert_eq!(sample_grid(&m, 0.0).count(), 0);
    assert_eq!(sample_grid(&m, f64::NAN).count(), 0);
    assert_eq!(sample_grid(&m, -1.0).count(), 0);
}
