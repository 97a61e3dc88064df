//! Online sliding minimum and maximum of a statistic (the adaptive detector's quietest and
//! busiest sample around each one), by van Herk / Gil–Werman blocks.
//!
//! The indices are cut into blocks of the window's length `B`. A window of at most `B`
//! consecutive indices then lies in one block or spans two: its extremes are those of a suffix
//! of the first block and a prefix of the second. Prefix extremes are kept as the values are
//! pushed, suffix extremes are computed once per block when it is complete. Unlike the monotone
//! deques this replaces, no step depends on comparisons whose outcome the branch predictor
//! cannot guess (those were about a third of `OnlineTracker::process`'s own time at a thousand
//! devices).
//! The extremes are the same values (a minimum is exact), so the threshold is bit for bit the
//! batch detector's.

/// Sliding (minimum, maximum) over windows of at most `block` indices; see the
/// [module docs](self).
#[derive(Debug, Clone)]
pub(crate) struct SlidingExtremes {
    block: usize,
    /// Suffix (min, max) of the last complete block at `i & mask`.
    suf: Vec<[f64; 2]>,
    mask: usize,
    /// (min, max) from the start of the open block to the last index pushed.
    pre: [f64; 2],
    /// Indices `0..n` have been pushed.
    n: usize,
    /// Once the input has ended ([`seal`](Self::seal)): suffix (min, max) of the open block,
    /// from index `tail_start` to `n − 1`, for the windows that the end clips.
    tail: Vec<[f64; 2]>,
    tail_start: usize,
    sealed_at: Option<usize>,
}

impl SlidingExtremes {
    /// For windows of at most `block` (≥ 1) indices.
    pub(crate) fn new(block: usize) -> Self {
        let block = block.max(1);
        let len = block.next_power_of_two();
        Self {
            block,
            suf: vec![[0.0; 2]; len],
            mask: len - 1,
            pre: [0.0; 2],
            n: 0,
            tail: Vec::new(),
            tail_start: 0,
            sealed_at: None,
        }
    }

    /// Indices pushed so far.
    pub(crate) fn len(&self) -> usize {
        self.n
    }

    /// Pushes the value of index [`len`](Self::len); `value(i)` must return the value of any of
    /// the last `block` indices (the completed block's, for its suffixes).
    pub(crate) fn push(&mut self, v: f64, value: impl Fn(usize) -> f64) {
        let j = self.n;
        self.pre = if j.is_multiple_of(self.block) {
            [v, v]
        } else {
            [self.pre[0].min(v), self.pre[1].max(v)]
        };
        self.n += 1;
        if self.n.is_multiple_of(self.block) {
            let start = self.n - self.block;
            let mut acc = [v, v];
            self.suf[j & self.mask] = acc;
            for i in (start..j).rev() {
                let x = value(i);
                acc = [acc[0].min(x), acc[1].max(x)];
                self.suf[i & self.mask] = acc;
            }
        }
    }

    /// The input has ended at the last index pushed: computes the open block's suffix extremes
    /// once (≤ `block` values), so that the windows the end clips, which lie inside that block,
    /// are answered without a scan each. Scanning them cost a thousand-device daemon seconds of
    /// CPU at shutdown. Nothing may be pushed after this.
    pub(crate) fn seal(&mut self, value: impl Fn(usize) -> f64) {
        if self.sealed_at == Some(self.n) || self.n == 0 {
            return;
        }
        let last = self.n - 1;
        self.tail_start = last - last % self.block;
        self.tail.clear();
        self.tail.resize(self.n - self.tail_start, [0.0; 2]);
        let mut acc = [f64::INFINITY, f64::NEG_INFINITY];
        for i in (self.tail_start..self.n).rev() {
            let x = value(i);
            acc = [acc[0].min(x), acc[1].max(x)];
            self.tail[i - self.tail_start] = acc;
        }
        self.sealed_at = Some(self.n);
    }

    /// (min, max) over indices `a..=b`, with `b` the last index pushed and `b − a < block`.
    /// `value` as for [`push`](Self::push).
    pub(crate) fn extremes(&self, a: usize, b: usize, value: impl Fn(usize) -> f64) -> [f64; 2] {
        debug_assert!(a <= b && b + 1 == self.n && b - a < self.block);
        let (ba, bb) = (a / self.block, b / self.block);
        if ba != bb {
            let s = self.suf[a & self.mask];
            [s[0].min(self.pre[0]), s[1].max(self.pre[1])]
        } else if a.is_multiple_of(self.block) {
            self.pre
        } else if self.sealed_at == Some(self.n) && a >= self.tail_start {
            self.tail[a - self.tail_start]
        } else {
            // A window inside one block that does not start it: only a window clipped by the
            // end of the recording, which `seal` answers; scanned if it was not called.
            (a..=b).fold([f64::INFINITY, f64::NEG_INFINITY], |acc, i| {
                let x = value(i);
                [acc[0].min(x), acc[1].max(x)]
            })
        }
    }

    /// Prefetch hint for what the window starting at `a` will read.
    pub(crate) fn prefetch(&self, a: usize) {
        crate::prefetch::line(&self.suf[a & self.mask]);
        crate::prefetch::line(&self.pre);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn extremes_are_the_brute_force_ones() {
        // Ties, plateaus and long monotone runs, for several window lengths.
        let v: Vec<f64> = (0..700)
            .map(|i| match i / 100 {
                0 => ((i * 37) % 17) as f64,
                1 => 5.0,
                2 => i as f64,
                3 => -(i as f64),
                _ => ((i * i * 13) % 101) as f64 * 0.5,
            })
            .collect();
        // Once without sealing (the clipped end scanned), once sealed (the end's suffixes).
        for (half, seal) in [0usize, 1, 2, 7, 63, 203]
            .into_iter()
            .flat_map(|h| [(h, false), (h, true)])
        {
            let block = 2 * half + 1;
            let mut e = SlidingExtremes::new(block);
            let value = |i: usize| v[i];
            for k in 0..v.len() {
                // Windows [k − half, k + half], clipped at both ends as the detector clips them.
                let b = (k + half).min(v.len() - 1);
                while e.len() <= b {
                    e.push(v[e.len()], value);
                }
                if seal && b == v.len() - 1 {
                    e.seal(value);
                }
                let a = k.saturating_sub(half);
                let got = e.extremes(a, b, value);
                let w = &v[a..=b];
                let lo = w.iter().copied().fold(f64::INFINITY, f64::min);
                let hi = w.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                assert_eq!(got, [lo, hi], "half {half}, sealed {seal}, k {k}");
            }
        }
    }
}
