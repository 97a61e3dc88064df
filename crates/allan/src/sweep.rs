//! Traversal order of the all-τ overlapping pass: which terms x[i+2m] − 2x[i+m] + x[i] are summed
//! when, so that the phase array (39 MB for 4.9 M samples, larger than the caches) is read from
//! memory as few times as possible.
//!
//! * Small factors (2m below [`LINEAR_MAX_OFFSET`]) share one linear sweep in blocks of
//!   [`BLOCK`] terms: every segment a block touches was touched a block or two earlier, so the
//!   array streams from memory once for all of them.
//! * Large factors whose greatest common divisor L is large are tiled: the array is viewed as
//!   rows of L points, and each column strip of [`STRIP`] points is walked down the rows. Every
//!   term of factor m = kL reads the rows q, q + k, q + 2k of the strip, so the strips of the last
//!   2k_max + 1 rows (≤ 1 MiB) hold everything the group needs and the array again
//!   streams from memory once per group. In a single linear sweep each large factor would add
//!   two streams that are too far apart to share the cache (about 12 array reads for an octave
//!   grid on 4.9 M points instead of 4).
//! * Large factors with no usable common divisor (e.g. log-spaced grids) join the linear sweep,
//!   which is correct for any factor, just slower.
//!
//! Must not know: what the sums mean (normalisation, term counts come from the caller).

use crate::kernels::{Kernels, WithKernels};

/// Terms per block of the linear sweep (segments of 32 KiB, ≈ 2 per factor, stay in L2).
const BLOCK: usize = 4096;
/// Factors with 2m up to this many points join the linear sweep (its blocks then overlap).
pub(crate) const LINEAR_MAX_OFFSET: usize = 4096;
/// Column strip width of a tiled group, in points (32 KiB contiguous per row: long enough for
/// the hardware prefetcher, short enough that the row window fits in L2). 1024…8192 measured
/// alike within the noise of a shared machine; see docs/allan.md.
const STRIP: usize = 4096;
/// Most rows a tiled group may keep live: (2 k_max + 1) · [`STRIP`] · 8 bytes ≤ 33 · 32 KiB ≈ L2
/// of one core (1 MiB on Zen 4; the window is walked in order, so L3 catches the overflow on
/// smaller L2s). 33 rows admit five octaves per group.
const MAX_ROWS: usize = 33;

/// One traversal over the phase and the factors (indices into the caller's list) it serves.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Pass {
    /// Blocks of consecutive terms.
    Linear(Vec<usize>),
    /// Rows of `row` points, column strips walked down the rows; every factor is a multiple of
    /// `row`.
    Tiled { row: usize, members: Vec<usize> },
}

/// Open groups the planner tries per factor: keeps planning O(factors) for dense grids (`all`),
/// which have no long common rows anyway.
const MAX_GROUPS: usize = 64;

fn gcd(mut a: usize, mut b: usize) -> usize {
    while b != 0 {
        (a, b) = (b, a % b);
    }
    a
}

/// Splits the factors into passes (see the module doc). Factors with no terms are left out.
fn plan(factors: &[usize], counts: &[usize]) -> Vec<Pass> {
    let mut linear = Vec::new();
    let mut large: Vec<usize> = Vec::new();
    for (j, (&m, &n)) in factors.iter().zip(counts).enumerate() {
        if n == 0 {
            continue;
        }
        if 2 * m <= LINEAR_MAX_OFFSET {
            linear.push(j);
        } else {
            large.push(j);
        }
    }
    large.sort_by_key(|&j| factors[j]);
    // Greedy over ascending m: join the open group that keeps the longest common row (so that
    // interleaved families such as 2^k and 5000·2^k each form their own group), else open one.
    struct Group {
        row: usize,
        members: Vec<usize>,
    }
    let mut groups: Vec<Group> = Vec::new();
    for j in large {
        let m = factors[j];
        let full = groups.len() >= MAX_GROUPS;
        let best = groups
            .iter_mut()
            .map(|g| (gcd(g.row, m), g))
            .filter(|(row, _)| *row >= STRIP && 2 * (m / row) < MAX_ROWS)
            .max_by_key(|(row, _)| *row);
        match best {
            Some((row, g)) => {
                g.row = row;
                g.members.push(j);
            }
            None if !full => groups.push(Group {
                row: m,
                members: vec![j],
            }),
            None => linear.push(j),
        }
    }
    let mut passes = Vec::new();
    for g in groups {
        // A lone factor has nothing to share with.
        if g.members.len() >= 2 {
            passes.push(Pass::Tiled {
                row: g.row,
                members: g.members,
            });
        } else {
            linear.extend(g.members);
        }
    }
    if !linear.is_empty() {
        linear.sort_unstable();
        passes.insert(0, Pass::Linear(linear));
    }
    passes
}

/// Σ over all terms of each factor, in the traversal order of [`plan`]; `progress(done, total)`
/// gets the number of terms summed so far.
pub(crate) struct OadevSums<'a> {
    pub x: &'a [f64],
    pub factors: &'a [usize],
    /// Terms per factor (len − 2m, or 0).
    pub counts: &'a [usize],
    pub progress: &'a mut dyn FnMut(u64, u64),
}

impl WithKernels for OadevSums<'_> {
    type Output = Vec<f64>;

    #[inline(always)]
    fn run<K: Kernels>(self, k: K) -> Vec<f64> {
        let Self {
            x,
            factors,
            counts,
            progress,
        } = self;
        let total: u64 = counts.iter().map(|&n| n as u64).sum();
        let mut done = 0u64;
        let mut sums = vec![0.0f64; factors.len()];
        for pass in plan(factors, counts) {
            match pass {
                Pass::Linear(members) => {
                    let max_n = members.iter().map(|&j| counts[j]).max().unwrap_or(0);
                    let mut start = 0;
                    while start < max_n {
                        let end = (start + BLOCK).min(max_n);
                        for &j in &members {
                            let n = counts[j];
                            if start < n {
                                sums[j] += block(k, x, factors[j], start, end.min(n) - start);
                                done += (end.min(n) - start) as u64;
                            }
                        }
                        start = end;
                        if start % (BLOCK * 64) == 0 {
                            progress(done, total);
                        }
                    }
                }
                Pass::Tiled { row, members } => {
                    let max_n = members.iter().map(|&j| counts[j]).max().unwrap_or(0);
                    for col in (0..row).step_by(STRIP) {
                        let width = STRIP.min(row - col);
                        let mut start = col;
                        while start < max_n {
                            for &j in &members {
                                let n = counts[j];
                                if start < n {
                                    let len = width.min(n - start);
                                    sums[j] += block(k, x, factors[j], start, len);
                                    done += len as u64;
                                }
                            }
                            start += row;
                        }
                        progress(done, total);
                    }
                }
            }
        }
        progress(done, total);
        sums
    }
}

/// Σ of the terms [start, start + len) of factor m. Inlined (as everything between the dispatch
/// and the kernel) so that it is compiled inside the AVX2 context: an out-of-line call there
/// would turn every vector operation into a function call.
#[inline(always)]
fn block<K: Kernels>(k: K, x: &[f64], m: usize, start: usize, len: usize) -> f64 {
    k.second_diff_sq_sum(
        &x[start..start + len],
        &x[start + m..start + m + len],
        &x[start + 2 * m..start + 2 * m + len],
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn counts(len: usize, factors: &[usize]) -> Vec<usize> {
        factors.iter().map(|&m| len.saturating_sub(2 * m)).collect()
    }

    #[test]
    fn octave_grid_is_tiled_in_groups_of_five() {
        let ms: Vec<usize> = (0..22).map(|k| 1usize << k).collect();
        let p = plan(&ms, &counts(4_896_001, &ms));
        let linear: Vec<usize> = (0..12).collect();
        assert_eq!(p[0], Pass::Linear(linear));
        assert_eq!(
            p[1..],
            [
                Pass::Tiled {
                    row: 1 << 12,
                    members: (12..17).collect()
                },
                Pass::Tiled {
                    row: 1 << 17,
                    members: (17..22).collect()
                },
            ]
        );
    }

    #[test]
    fn factors_without_common_row_go_linear() {
        // 10 per decade around m = 340: no large common divisor.
        let ms = [2720usize, 3400, 4281, 5389, 6784];
        let p = plan(&ms, &counts(1_000_000, &ms));
        assert_eq!(p, vec![Pass::Linear(vec![0, 1, 2, 3, 4])]);
        // Decade grid: 5000, 10⁴, 2·10⁴, 5·10⁴, 10⁵ share the row 5000.
        let ms = [5000usize, 10_000, 20_000, 50_000, 100_000, 200_000];
        let p = plan(&ms, &counts(1_000_000, &ms));
        assert_eq!(
            p,
            vec![
                Pass::Tiled {
                    row: 5000,
                    members: vec![0, 1, 2, 3]
                },
                Pass::Tiled {
                    row: 100_000,
                    members: vec![4, 5]
                },
            ]
        );
    }

    /// The tiled and linear orders sum exactly the same terms: they agree with a per-factor
    /// reference to the rounding of n positive terms, and count every term once.
    #[test]
    fn every_order_sums_every_term_once() {
        let len = 300_001;
        let x = crate::testdata::random_walk(len, 12345);
        let ms: Vec<usize> = (0..16)
            .map(|k| 1usize << k)
            .chain([5000, 10_000, 20_000, 40_000, 12_345, 70_000])
            .collect();
        let cs = counts(len, &ms);
        // Linear small factors plus 12 345 and 70 000; 2^12…2^15 and 5000·2^k tiled.
        let p = plan(&ms, &cs);
        assert_eq!(p.len(), 3, "{p:?}");
        let mut last = (0, 0);
        let sums = crate::kernels::dispatch(
            crate::kernels::Simd::Auto,
            OadevSums {
                x: &x,
                factors: &ms,
                counts: &cs,
                progress: &mut |d, t| last = (d, t),
            },
        );
        let total: u64 = cs.iter().map(|&n| n as u64).sum();
        assert_eq!(last, (total, total));
        for ((&m, &n), &got) in ms.iter().zip(&cs).zip(&sums) {
            let want: f64 = (0..n)
                .map(|i| (x[i + 2 * m] - 2.0 * x[i + m] + x[i]).powi(2))
                .sum();
            let rel = (got - want).abs() / want;
            assert!(rel <= n as f64 * f64::EPSILON, "m {m}: {got} vs {want}");
        }
    }
}
