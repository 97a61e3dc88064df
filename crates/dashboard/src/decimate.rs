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

/// One column's extremes of one curve: (t, y) of its lowest and highest point, `None`: no
/// finite value in it.
type ColumnExtremes = Option<((f64, f64), (f64, f64))>;

/// Min/max decimation kept from frame to frame: columns are fixed in time (column `k` covers
/// `[k·dt, (k+1)·dt)`), so a frame adds only the samples that came since the last one and drops
/// the columns that left the window, instead of reading the whole window again. Its output is
/// what [`min_max`] gives on the same columns (tested).
#[derive(Debug, Clone)]
pub struct Incremental<const N: usize> {
    dt: f64,
    epoch: u64,
    first: i64,
    columns: std::collections::VecDeque<[ColumnExtremes; N]>,
    last_t: f64,
}

impl<const N: usize> Default for Incremental<N> {
    fn default() -> Self {
        Self {
            dt: 0.0,
            epoch: u64::MAX,
            first: 0,
            columns: std::collections::VecDeque::new(),
            last_t: f64::NEG_INFINITY,
        }
    }
}

impl<const N: usize> Incremental<N> {
    /// Brings the columns of width `dt` (s) up to date with the source's points newer than
    /// the last taken (`newer_than(t)` yields them, ascending), keeping columns from `t0` on.
    /// `epoch` identifies the source's contents: a different one (the source was cleared or
    /// replaced) starts over, as does a different `dt`.
    pub fn update<I>(&mut self, dt: f64, epoch: u64, t0: f64, newer_than: impl FnOnce(f64) -> I)
    where
        I: Iterator<Item = (f64, [f64; N])>,
    {
        if !(dt > 0.0 && dt.is_finite()) {
            return;
        }
        if dt != self.dt || epoch != self.epoch {
            *self = Self {
                dt,
                epoch,
                ..Self::default()
            };
        }
        let from = self.last_t.max(t0);
        for (t, ys) in newer_than(from) {
            if t <= self.last_t || t < t0 {
                continue;
            }
            self.last_t = t;
            let k = (t / dt).floor() as i64;
            if self.columns.is_empty() {
                self.first = k;
            }
            let Some(idx) = k.checked_sub(self.first) else {
                continue;
            };
            if idx < 0 {
                continue;
            }
            while self.columns.len() as i64 <= idx {
                self.columns.push_back([None; N]);
            }
            let col = &mut self.columns[idx as usize];
            for (c, &y) in col.iter_mut().zip(&ys) {
                if !y.is_finite() {
                    continue;
                }
                match c {
                    Some((min, max)) => {
                        if y < min.1 {
                            *min = (t, y);
                        }
                        if y > max.1 {
                            *max = (t, y);
                        }
                    }
                    None => *c = Some(((t, y), (t, y))),
                }
            }
        }
        // Columns wholly before the window go.
        let k0 = (t0 / dt).floor() as i64;
        while self.first < k0 && !self.columns.is_empty() {
            self.columns.pop_front();
            self.first += 1;
        }
    }

    /// Appends each curve's points of the columns from `t0` on, as `[t - origin, y]`, at most
    /// two per column, in time order.
    pub fn output(&self, t0: f64, origin: f64, out: &mut [Vec<[f64; 2]>; N]) {
        let k0 = (t0 / self.dt).floor() as i64;
        let skip = usize::try_from(k0 - self.first).unwrap_or(0);
        for col in self.columns.iter().skip(skip) {
            for (c, o) in col.iter().zip(out.iter_mut()) {
                if let Some((min, max)) = c {
                    Extremes {
                        column: 0,
                        min: *min,
                        max: *max,
                    }
                    .flush(origin, o);
                }
            }
        }
    }

    /// Columns held.
    pub fn len(&self) -> usize {
        self.columns.len()
    }

    /// Whether it holds no column.
    pub fn is_empty(&self) -> bool {
        self.columns.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn incremental_decimation_equals_decimating_the_whole_window_each_frame() {
        let pts = noisy(38_400 * 2);
        let dt = 60.0 / 997.0;
        let mut inc = Incremental::<2>::default();
        // Frames take 26 samples at a time (a tap update at 640 Hz) while the window slides.
        let mut taken = 0;
        let mut frames = 0;
        while taken < pts.len() {
            taken = (taken + 26 + frames % 7).min(pts.len());
            frames += 1;
            let newest = pts[taken - 1].0;
            let t0 = newest - 60.0;
            let avail = &pts[..taken];
            inc.update(dt, 1, t0, |from| {
                let start = avail.partition_point(|p| p.0 < from);
                avail[start..].iter().copied()
            });
            if frames % 50 != 0 && taken < pts.len() {
                continue;
            }
            let mut got = [Vec::new(), Vec::new()];
            inc.output(t0, newest, &mut got);
            // The oracle: every point read again, binned by floor(t / dt), whole columns from
            // the one holding t0, each column's lowest then highest point in time order.
            let k0 = (t0 / dt).floor() as i64;
            let mut want = [Vec::new(), Vec::new()];
            for (c, curve) in want.iter_mut().enumerate() {
                type Point = (f64, f64);
                let mut cols: Vec<(i64, Point, Point)> = Vec::new();
                for &(t, ys) in avail {
                    let k = (t / dt).floor() as i64;
                    if k < k0 {
                        continue;
                    }
                    let y = ys[c];
                    match cols.last_mut() {
                        Some((kk, lo, hi)) if *kk == k => {
                            if y < lo.1 {
                                *lo = (t, y);
                            }
                            if y > hi.1 {
                                *hi = (t, y);
                            }
                        }
                        _ => cols.push((k, (t, y), (t, y))),
                    }
                }
                for (_, lo, hi) in cols {
                    let (a, b) = if lo.0 <= hi.0 { (lo, hi) } else { (hi, lo) };
                    curve.push([a.0 - newest, a.1]);
                    if b.0 != a.0 {
                        curve.push([b.0 - newest, b.1]);
                    }
                }
            }
            assert!(
                got == want,
                "frame {frames}: {} vs {} points",
                got[0].len(),
                want[0].len()
            );
            let count = ((newest / dt).floor() as i64 - k0 + 1) as usize;
            assert!(inc.len() <= count);
        }
        assert!(frames > 2000);
        // A new epoch (the history was cleared) starts over.
        inc.update(dt, 2, 0.0, |_| std::iter::empty());
        assert!(inc.is_empty());
    }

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
