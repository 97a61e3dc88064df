//! Known-answer tests on series generated here with fixed seeds: numerical precision against a
//! direct computation, noise identification, confidence-interval coverage, and recovery of the
//! IEEE 952 parameters N, B, K within the statistical uncertainty the record length allows.
//!
//! Model (rate units u, e.g. rad/s): white rate noise of density N (per-sample σ = N·√fs),
//! rate random walk K (bias increments K·√Δt), and bias instability B realised as a sum of
//! first-order Gauss–Markov processes with log-spaced correlation times (two per octave), each of
//! variance h·B²/π with h = ln √2, which sums to a two-sided PSD B²/(2πf) inside the band and so to
//! an ADEV floor of 0.6643·B. The exact AVAR of the model is known in closed form (white N²/τ,
//! RRW K²τ/3, Gauss–Markov with variance q² and time constant T:
//! (2q²T/τ)[1 − T/(2τ)(3 − 4e^{−τ/T} + e^{−2τ/T})]), so every statistical tolerance below is
//! derived from the EDF of the points used, never tuned.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic on broken fixtures

use allan::analysis::{Curve, NoiseModel, Options, Point, analyse};
use allan::{Deviation, Phase, TauGrid, estimators, noise_id, params};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

struct Model {
    fs: f64,
    n: f64,
    k: f64,
    b: f64,
    /// Gauss–Markov (time constant s, variance u²) pairs realising B.
    gm: Vec<(f64, f64)>,
}

impl Model {
    fn new(fs: f64, n: f64, b: f64, k: f64) -> Self {
        let h = std::f64::consts::SQRT_2.ln();
        let gm = if b > 0.0 {
            (0..)
                .map(|i| 0.25 * 2f64.powf(i as f64 * 0.5))
                .take_while(|&t| t <= 4000.0)
                .map(|t| (t, h * b * b / std::f64::consts::PI))
                .collect()
        } else {
            Vec::new()
        };
        Self { fs, n, k, b, gm }
    }

    fn generate(&self, len: usize, seed: u64) -> Vec<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let dt = 1.0 / self.fs;
        let mut g = || -> f64 { StandardNormal.sample(&mut rng) };
        let mut bias = 0.0;
        let coeffs: Vec<(f64, f64)> = self
            .gm
            .iter()
            .map(|&(t, q2)| {
                let phi = (-dt / t).exp();
                (phi, (q2 * (1.0 - phi * phi)).sqrt())
            })
            .collect();
        let mut states: Vec<f64> = self.gm.iter().map(|&(_, q2)| q2.sqrt()).collect();
        for s in states.iter_mut() {
            *s *= g();
        }
        let sw = self.n * self.fs.sqrt();
        let sk = self.k * dt.sqrt();
        (0..len)
            .map(|_| {
                let mut v = 0.3 + sw * g() + bias;
                bias += sk * g();
                for (s, &(phi, c)) in states.iter_mut().zip(&coeffs) {
                    *s = phi * *s + c * g();
                    v += *s;
                }
                v
            })
            .collect()
    }

    fn avar(&self, tau: f64) -> f64 {
        let gm: f64 = self
            .gm
            .iter()
            .map(|&(t, q2)| {
                let x = tau / t;
                2.0 * q2 * t / tau * (1.0 - (3.0 - 4.0 * (-x).exp() + (-2.0 * x).exp()) / (2.0 * x))
            })
            .sum();
        self.n * self.n / tau + self.k * self.k * tau / 3.0 + gm
    }
}

/// 1-σ relative uncertainty of a deviation with `edf` degrees of freedom.
fn rel_sigma(edf: f64) -> f64 {
    1.0 / (2.0 * edf).sqrt()
}

fn point_at(curve: &Curve, tau: f64) -> Point {
    *curve
        .points
        .iter()
        .min_by(|a, b| {
            (a.tau / tau)
                .ln()
                .abs()
                .total_cmp(&(b.tau / tau).ln().abs())
        })
        .unwrap()
}

/// The same curve with the exact model deviation in place of the estimate.
fn theory_curve(curve: &Curve, model: &Model) -> Curve {
    let mut c = curve.clone();
    for p in &mut c.points {
        p.dev = model.avar(p.tau).sqrt();
    }
    c
}

#[test]
fn phase_route_matches_direct_computation_to_1e_12() {
    // Large offset (0.3 u) and white noise: the case where a naive cumulative sum loses digits.
    let model = Model::new(340.0, 1e-3, 0.0, 1e-5);
    let y = model.generate(100_000, 7);
    let phase = Phase::from_rate(&y, 1.0 / 340.0).unwrap();
    let offset = y[0];
    let mean = |a: usize, m: usize| -> f64 {
        // Direct window mean of the rate samples, offset removed first, compensated.
        let mut s = 0.0f64;
        let mut c = 0.0f64;
        for &v in &y[a..a + m] {
            let v = v - offset;
            let t = s + v;
            c += if s.abs() >= v.abs() {
                (s - t) + v
            } else {
                (v - t) + s
            };
            s = t;
        }
        (s + c) / m as f64
    };
    for m in [1usize, 2, 5, 17, 64] {
        let nrate = y.len();
        let d: Vec<f64> = (0..=nrate - 2 * m)
            .map(|i| mean(i + m, m) - mean(i, m))
            .collect();
        let oavar = d.iter().map(|v| v * v).sum::<f64>() / (2.0 * d.len() as f64);
        let (got, n) = estimators::variance(&phase, Deviation::Oadev, m).unwrap();
        assert_eq!(n, d.len());
        assert!(
            ((got - oavar) / oavar).abs() < 1e-12,
            "oadev m={m}: {got:e} vs {oavar:e}"
        );
        // Non-overlapping: every m-th term.
        let nd: Vec<f64> = d.iter().step_by(m).copied().collect();
        let avar = nd.iter().map(|v| v * v).sum::<f64>() / (2.0 * nd.len() as f64);
        let (got, n) = estimators::variance(&phase, Deviation::Adev, m).unwrap();
        assert_eq!(n, nd.len());
        assert!(((got - avar) / avar).abs() < 1e-12, "adev m={m}");
        // Modified: window sums of m consecutive d terms.
        let nm = d.len() + 1 - m;
        let mvar = (0..nm)
            .map(|i| {
                let s: f64 = d[i..i + m].iter().sum();
                s * s
            })
            .sum::<f64>()
            / (2.0 * (m * m) as f64 * nm as f64);
        let (got, n) = estimators::variance(&phase, Deviation::Mdev, m).unwrap();
        assert_eq!(n, nm);
        assert!(
            ((got - mvar) / mvar).abs() < 1e-12,
            "mdev m={m}: {got:e} vs {mvar:e}"
        );
    }
}

#[test]
fn noise_identification_on_pure_power_laws() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut g = || -> f64 { StandardNormal.sample(&mut rng) };
    let n = 50_000;
    let white: Vec<f64> = (0..n).map(|_| g()).collect();
    let mut acc = 0.0;
    let walk: Vec<f64> = white
        .iter()
        .map(|w| {
            acc += w;
            acc
        })
        .collect();
    // Rate = first difference of white noise: white phase (α = +2).
    let wpm: Vec<f64> = white.windows(2).map(|w| w[1] - w[0]).collect();
    for (y, alpha) in [(&white, 0), (&walk, -2), (&wpm, 2)] {
        let p = Phase::from_rate(y, 1.0).unwrap();
        for m in [1, 4, 32, 256] {
            let id = noise_id::identify(&p, m, 2).unwrap();
            assert_eq!(id.alpha, alpha, "m={m}: {id:?}");
        }
    }
    // Flicker FM inside the Gauss–Markov band. The method's expected α for m-sample averages of
    // flicker FM is not −1 but −2(δ + 1) with δ = r₁/(1 + r₁), r₁ = (9 ln 3 − 8 ln 2)/(8 ln 2) − 1
    // the lag-1 autocorrelation of their first differences (from the flicker-FM structure
    // function s² ln s): α ≈ −1.45, which rounds to −1 but sits near the rounding edge, so single
    // estimates flip to −2. Check the mean α against that value with σ(α) ≈ 3.1/√n per estimate
    // (Bartlett variance of r₁ propagated through δ).
    let r1 = (9.0 * 3f64.ln() - 8.0 * 2f64.ln()) / (8.0 * 2f64.ln()) - 1.0;
    let expected = -2.0 * (r1 / (1.0 + r1) + 1.0);
    assert_eq!(expected.round() as i32, -1);
    let model = Model::new(10.0, 0.0, 1e-3, 0.0);
    let (mut wsum, mut sum) = (0.0, 0.0);
    for seed in [5, 6, 7] {
        let y = model.generate(200_000, seed);
        let p = Phase::from_rate(&y, 0.1).unwrap();
        for m in [100, 300, 1000] {
            let id = noise_id::identify(&p, m, 2).unwrap();
            assert!(id.alpha == -1 || id.alpha == -2, "flicker m={m}: {id:?}");
            let n = (y.len() / m) as f64;
            let w = n / (3.1f64 * 3.1);
            wsum += w;
            sum += w * id.alpha_float;
        }
    }
    let mean = sum / wsum;
    let sigma = 1.0 / wsum.sqrt();
    assert!(
        (mean - expected).abs() < 3.0 * sigma,
        "flicker mean α {mean} vs {expected} ± {sigma}"
    );
    // Too few points for the method.
    let p = Phase::from_rate(&white[..100], 1.0).unwrap();
    assert!(noise_id::identify(&p, 4, 2).is_none());
}

#[test]
fn confidence_intervals_cover_the_true_deviation() {
    // Octave points of 3 seeds × white + flicker + RRW: the 1-σ interval (68.3 %) should contain
    // the exact model deviation about 68 % of the time; with ~45 nearly independent points the
    // binomial 3-σ band is 68 % ± 21 %.
    let model = Model::new(50.0, 2e-3, 2e-4, 2e-5);
    let mut inside = 0;
    let mut total = 0;
    for seed in 1..=3 {
        let y = model.generate(400_000, seed);
        let phase = Phase::from_rate_vec(y, 1.0 / model.fs).unwrap();
        let curve = analyse(
            &phase,
            &TauGrid::Octave,
            &Options::default(),
            &mut |_, _| {},
        );
        for p in &curve.points {
            let truth = model.avar(p.tau).sqrt();
            // The closed form is for continuous time; skip τ within 4 samples of τ₀.
            if p.m < 4 {
                continue;
            }
            total += 1;
            if p.lo.unwrap() <= truth && truth <= p.hi.unwrap() {
                inside += 1;
            }
        }
    }
    let frac = inside as f64 / total as f64;
    let band = 3.0 * (0.683 * 0.317 / total as f64).sqrt();
    assert!(
        (frac - 0.683).abs() < band,
        "coverage {frac} over {total} points (±{band})"
    );
}

/// Checks the extraction on one realisation against the truth: each parameter must be within
/// (the method's bias on the exact curve) + 3.5 σ (statistical, from the EDF at the τ read).
fn check_recovery(model: &Model, seconds: f64, seed: u64) {
    let len = (seconds * model.fs) as usize;
    let y = model.generate(len, seed);
    let phase = Phase::from_rate_vec(y, 1.0 / model.fs).unwrap();
    let opts = Options {
        deviation: Deviation::Oadev,
        noise: NoiseModel::Identify,
        ..Options::default()
    };
    let curve = analyse(&phase, &TauGrid::PerDecade(10), &opts, &mut |_, _| {});
    let est = params::extract(&curve).unwrap();
    let th = params::extract(&theory_curve(&curve, model)).unwrap();
    let within = |name: &str, got: f64, theory: f64, truth: f64, sigma_rel: f64| {
        let bias = (theory - truth).abs();
        let tol = bias + 3.5 * sigma_rel * truth;
        assert!(
            (got - truth).abs() <= tol,
            "seed {seed} {name}: got {got:.4e}, truth {truth:.4e}, method on exact curve {theory:.4e}, tol {tol:.3e}"
        );
    };
    // N: the −½ line at τ = 1 s.
    let w = est.white.unwrap();
    let s_n = rel_sigma(point_at(&curve, w.tau_point).edf.unwrap());
    within(
        "N (−½ line)",
        w.value,
        th.white.unwrap().value,
        model.n,
        s_n,
    );
    // The paper's reading: ADEV at τ = 1 s.
    let s1 = rel_sigma(point_at(&curve, 1.0).edf.unwrap());
    within(
        "ADEV(1 s)",
        est.adev_1s.unwrap(),
        th.adev_1s.unwrap(),
        model.n,
        s1,
    );
    // K: the +½ line at τ = 3 s.
    if model.k > 0.0 {
        let rw = est.random_walk.unwrap();
        let s_k = rel_sigma(point_at(&curve, rw.tau_point).edf.unwrap());
        let th_k = th.random_walk.map_or(model.k, |l| l.value);
        within("K (+½ line)", rw.value, th_k, model.k, s_k);
    }
    // B: raw minimum / 0.6643.
    if model.b > 0.0 {
        let s_b = rel_sigma(point_at(&curve, est.tau_min).edf.unwrap());
        within(
            "B (min/0.664)",
            est.bias_instability,
            th.bias_instability,
            model.b,
            s_b,
        );
    }
    // Weighted NNLS fit, on octave points (nearly independent, so its covariance is honest).
    let oct = analyse(&phase, &TauGrid::Octave, &opts, &mut |_, _| {});
    let fit = params::fit_model(&oct).unwrap();
    let thf = params::fit_model(&theory_curve(&oct, model)).unwrap();
    let fit_within = |name: &str, got: params::Estimate, theory: f64, truth: f64| {
        let tol = (theory - truth).abs() + 3.5 * got.sigma;
        assert!(
            (got.value - truth).abs() <= tol,
            "seed {seed} fit {name}: got {:.4e} ± {:.2e}, truth {truth:.4e}, fit on exact curve {theory:.4e}",
            got.value,
            got.sigma
        );
    };
    fit_within("N", fit.n, thf.n.value, model.n);
    if model.k > 0.0 {
        fit_within("K", fit.k, thf.k.value, model.k);
    }
    if model.b > 0.0 {
        fit_within("B", fit.b, thf.b.value, model.b);
    }
}

#[test]
fn recovers_white_noise_and_rate_random_walk() {
    // 2 h at 100 Hz; crossover τ = √3 N/K ≈ 170 s.
    let model = Model::new(100.0, 1e-3, 0.0, 1e-5);
    for seed in [1, 2, 3] {
        check_recovery(&model, 7200.0, seed);
    }
}

#[test]
fn recovers_white_flicker_and_random_walk() {
    // Table IV-like gyro proportions (N 1.2e-4, ADEV floor 0.664·B = 4e-5) with a random walk
    // strong enough (K 1e-5, crossover with the floor at ≈ 50 s) that its +½ branch spans more
    // than a decade of a 4 h record at 20 Hz.
    let model = Model::new(20.0, 1.2e-4, 6e-5, 1e-5);
    for seed in [4, 5, 6] {
        check_recovery(&model, 4.0 * 3600.0, seed);
    }
}

#[test]
fn exact_model_curve_reads_back_the_truth() {
    // On the exact curve the slope-line readings recover N and K closely when the terms are well
    // separated; this pins the reading rules themselves (no noise involved).
    let model = Model::new(100.0, 1e-3, 0.0, 1e-5);
    let taus: Vec<Point> = (0..60)
        .map(|j| {
            let tau = 0.01 * 10f64.powf(j as f64 / 10.0);
            Point {
                m: (tau * 100.0) as usize,
                tau,
                n: 1000,
                dev: model.avar(tau).sqrt(),
                alpha: None,
                alpha_inferred: false,
                edf: Some(1000.0),
                lo: None,
                hi: None,
            }
        })
        .collect();
    let curve = Curve {
        deviation: Deviation::Oadev,
        tau0: 0.01,
        n_phase: 1_000_000,
        points: taus,
    };
    let p = params::extract(&curve).unwrap();
    assert!((p.white.unwrap().value / model.n - 1.0).abs() < 0.01);
    assert!((p.random_walk.unwrap().value / model.k - 1.0).abs() < 0.05);
    let fit = params::fit_model(&curve).unwrap();
    assert!((fit.n.value / model.n - 1.0).abs() < 1e-6);
    assert!((fit.k.value / model.k - 1.0).abs() < 1e-6);
    assert!(fit.b.value < 1e-3 * model.n);
    let _ = model.b;
}
