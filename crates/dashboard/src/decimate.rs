//! Min/max decimation per pixel column, for drawing: a 60 s window at 640 Hz is 38,400 points a
//! curve, a plot is a thousand pixels wide. Each column keeps its lowest and its highest point
//! (in time order), so every spike and every extreme of the data is still drawn.

/// How a time span is cut into columns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Columns {
    /// Start of the span (included), s.
    pub t0: f64,
    /// End of the span (excluded), s.
    pub t1: f64,
    /// Columns (pixels) across it.
    pub count: usize,
    /// Subtracted from every time on output (the plot's x is `t - origin`), s.
    pub origin: f64,
}

impl Columns {
    fn index(&self, t: f64) -> Option<usize> {
        if !(t >= self.t0 && t < self.t1) || self.count == 0 {
            return None;
        }
        let i = ((t - self.t0) / (self.t1 - self.t0) * self.count as f64) as usize;
        Some(i.min(self.count - 1))
    }
}

#[derive(Clone, Copy)]
struct Extremes {
    column: usize,
    min: (f64, f64),
    max: (f64, f64),
}

impl Extremes {
    fn flush(&self, origin: f64, out: &mut Vec<[f64; 2]>) {
        let (first, second) = if self.min.0 <= self.max.0 {
            (self.min, self.max)
        } else {
            (self.max, self.min)
        };
        out.push([first.0 - origin, first.1]);
        if second.0 != first.0 {
            out.push([second.0 - origin, second.1]);
        }
    }
}

/// Decimates `N` curves sampled at the same times in one pass: `points` are `(t, [y; N])` in
/// ascending `t`; curve `k`'s points go to `out[k]` (appended) as `[t - origin, y]`, at most two
/// per column, in time order. Points outside the span and non-finite values are left out.
pub fn min_max<const N: usize>(
    points: impl IntoIterator<Item = (f64, [f64; N])>,
    columns: Columns,
    out: &mut [Vec<[f64; 2]>; N],
) {
    let mut current: [Option<Extremes>; N] = [None; N];
    for (t, ys) in points {
        let Some(column) = columns.index(t) else {
            continue;
        };
        for (k, &y) in ys.iter().enumerate() {
            if !y.is_finite() {
                continue;
            }
            match &mut current[k] {
                Some(e) if e.column == column => {
                    if y < e.min.1 {
                        e.min = (t, y);
                    }
                    if y > e.max.1 {
                        e.max = (t, y);
                    }
                }
                slot => {
                    if let Some(e) = slot {
                        e.flush(columns.origin, &mut out[k]);
                    }
                    *slot = Some(Extremes {
                        column,
                        min: (t, y),
                        max: (t, y),
                    });
                }
            }
        }
    }
    for (k, e) in current.iter().enumerate() {
        if let Some(e) = e {
            e.flush(columns.origin, &mut out[k]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn noisy(n: usize) -> Vec<(f64, [f64; 2])> {
        // A deterministic, non-periodic signal with spikes.
        (0..n)
            .map(|i| {
                let t = i as f64 / 640.0;
                let mut y = (t * 7.3).sin() + 0.3 * (t * 131.0).cos();
                if i % 997 == 0 {
                    y += 25.0;
                }
                if i % 1601 == 0 {
                    y -= 40.0;
                }
                (t, [y, -y])
            })
            .collect()
    }

    #[test]
    fn every_column_keeps_its_extremes_and_at_most_two_points() {
        let pts = noisy(38_400);
        let cols = Columns {
            t0: 0.0,
            t1: 60.0,
            count: 640,
            origin: 60.0,
        };
        let mut out = [Vec::new(), Vec::new()];
        min_max(pts.iter().copied(), cols, &mut out);
        for (k, curve) in out.iter().enumerate() {
            assert!(curve.len() <= 2 * cols.count);
            assert!(curve.windows(2).all(|w| w[0][0] < w[1][0]), "time order");
            for c in 0..cols.count {
                let in_col = |t: f64| cols.index(t) == Some(c);
                let orig: Vec<f64> = pts.iter().filter(|p| in_col(p.0)).map(|p| p.1[k]).collect();
                let kept: Vec<f64> = curve
                    .iter()
                    .filter(|p| in_col(p[0] + 60.0))
                    .map(|p| p[1])
                    .collect();
                let max = |v: &[f64]| v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                let min = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
                assert_eq!(max(&orig), max(&kept), "column {c} max");
                assert_eq!(min(&orig), min(&kept), "column {c} min");
            }
        }
        // The spikes are there.
        assert!(out[0].iter().any(|p| p[1] > 24.0));
        assert!(out[0].iter().any(|p| p[1] < -39.0));
    }

    #[test]
    fn sparse_points_pass_unchanged() {
        let pts: Vec<(f64, [f64; 1])> = (0..50)
            .map(|i| (f64::from(i), [f64::from(i % 7)]))
            .collect();
        let mut out = [Vec::new()];
        let cols = Columns {
            t0: 0.0,
            t1: 50.0,
            count: 500,
            origin: 0.0,
        };
        min_max(pts.iter().copied(), cols, &mut out);
        let back: Vec<(f64, [f64; 1])> = out[0].iter().map(|p| (p[0], [p[1]])).collect();
        assert_eq!(back, pts);
    }

    #[test]
    fn outside_the_span_and_non_finite_values_are_left_out() {
        let pts = [
            (-1.0, [5.0]),
            (0.5, [f64::NAN]),
            (1.0, [1.0]),
            (2.0, [f64::INFINITY]),
            (10.0, [7.0]),
        ];
        let mut out = [Vec::new()];
        let cols = Columns {
            t0: 0.0,
            t1: 10.0,
            count: 10,
            origin: 0.0,
        };
        min_max(pts, cols, &mut out);
        assert_eq!(out[0], vec![[1.0, 1.0]]);
    }
}
