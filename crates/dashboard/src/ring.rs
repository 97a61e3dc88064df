//! A bounded ring of time-stamped points: the dashboard's only history, so that its memory stays
//! bounded however long it runs.

use std::collections::VecDeque;

/// Something with a time stamp, s (ascending in a ring).
pub trait Timed {
    /// Its time, s.
    fn t(&self) -> f64;
}

/// The newest `capacity` points pushed; pushing into a full ring drops the oldest.
#[derive(Debug, Clone)]
pub struct Ring<T> {
    items: VecDeque<T>,
    capacity: usize,
}

impl<T> Ring<T> {
    /// An empty ring keeping at most `capacity` points (at least 1). Memory for them is taken
    /// as they come, not up front.
    pub fn new(capacity: usize) -> Self {
        Self {
            items: VecDeque::new(),
            capacity: capacity.max(1),
        }
    }

    /// Adds `item` as the newest, dropping the oldest when full.
    pub fn push(&mut self, item: T) {
        if self.items.len() == self.capacity {
            self.items.pop_front();
        }
        self.items.push_back(item);
    }

    /// Points held.
    pub fn len(&self) -> usize {
        self.items.len()
    }

    /// Whether it holds nothing.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// Most points it keeps.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Oldest first.
    pub fn iter(&self) -> impl DoubleEndedIterator<Item = &T> + ExactSizeIterator + '_ {
        self.items.iter()
    }

    /// The newest point.
    pub fn last(&self) -> Option<&T> {
        self.items.back()
    }

    /// Drops every point.
    pub fn clear(&mut self) {
        self.items.clear();
    }
}

impl<T: Timed> Ring<T> {
    /// The points with `t >= t0`, oldest first (found by bisection: the ring is in time order).
    pub fn since(&self, t0: f64) -> impl DoubleEndedIterator<Item = &T> + ExactSizeIterator + '_ {
        let start = self.items.partition_point(|p| p.t() < t0);
        self.items.range(start..)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    impl Timed for (f64, f64) {
        fn t(&self) -> f64 {
            self.0
        }
    }

    #[test]
    fn a_full_ring_keeps_the_newest_and_never_grows() {
        let mut r = Ring::new(100);
        for i in 0..10_000 {
            r.push((f64::from(i), 0.0));
            assert!(r.len() <= 100);
        }
        assert_eq!(r.len(), 100);
        assert_eq!(r.iter().next().map(|p| p.0), Some(9_900.0));
        assert_eq!(r.last().map(|p| p.0), Some(9_999.0));
    }

    #[test]
    fn since_returns_exactly_the_points_at_or_after_the_time() {
        let mut r = Ring::new(50);
        for i in 0..80 {
            r.push((f64::from(i) * 0.5, 0.0));
        }
        // The ring holds t = 15.0 … 39.5.
        let ts: Vec<f64> = r.since(20.0).map(|p| p.0).collect();
        assert_eq!(ts.first(), Some(&20.0));
        assert_eq!(ts.len(), 40);
        assert_eq!(r.since(0.0).len(), 50);
        assert_eq!(r.since(100.0).len(), 0);
    }

    #[test]
    fn a_zero_capacity_keeps_one() {
        let mut r = Ring::new(0);
        r.push((1.0, 0.0));
        r.push((2.0, 0.0));
        assert_eq!(r.len(), 1);
        assert_eq!(r.capacity(), 1);
    }
}
