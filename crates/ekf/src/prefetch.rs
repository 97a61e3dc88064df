//! Cache-line prefetch hints for per-device state ([`crate::online::OnlineTracker::prefetch`]).
//!
//! A hint never changes a result and never faults; on targets without one it does nothing.
//! `safe_arch` wraps the x86 instruction in a safe function, so this crate stays free of
//! `unsafe`.

/// Asks the CPU to bring the cache line holding `x` into every cache level.
#[inline(always)]
pub(crate) fn line<T>(x: &T) {
    #[cfg(target_arch = "x86_64")]
    safe_arch::prefetch_t0(x);
    #[cfg(not(target_arch = "x86_64"))]
    let _ = x;
}

/// Every cache line of `s` (64-byte lines).
#[inline]
pub(crate) fn slice<T>(s: &[T]) {
    let step = (64 / std::mem::size_of::<T>().max(1)).max(1);
    for x in s.iter().step_by(step) {
        line(x);
    }
    if let Some(x) = s.last() {
        line(x);
    }
}
