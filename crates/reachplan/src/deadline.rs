//! The wall-clock deadline shared by the iterative solvers (set cover ④, TSP ⑥).
//!
//! - **Input**: a start instant and a limit in seconds ([`Deadline::after`]), or no limit
//!   ([`Deadline::never`]); optionally a shared flag that a parallel stream sets once it has
//!   proved its answer optimal ([`Deadline::or_proved`]).
//! - **Output**: [`Deadline::passed`]: whether the limit has been reached or the flag is set.
//! - **Complexity**: `passed` reads the clock and one atomic flag, `O(1)`; the solvers call it
//!   every few hundred steps, not every step.
//! - **Failure**: none. A limit that is not finite or is at least `10⁹` s never passes; a
//!   negative limit has passed from the start.
//!
//! A solver stopped by its deadline is not reproducible (when it stops depends on the machine);
//! only iteration budgets are. A stop on the `proved` flag does not change the answer: a stream
//! that stops early cannot beat a proven optimum.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// A wall-clock deadline, optionally also passed once another stream has proved optimality.
#[derive(Debug, Clone)]
pub(crate) struct Deadline {
    end: Option<Instant>,
    /// Set by a parallel stream that has proved optimality: the others may stop early (their
    /// answer cannot beat a proven optimum, so the result does not depend on when they stop).
    proved: Option<Arc<AtomicBool>>,
}

impl Deadline {
    /// A deadline that never passes.
    pub(crate) fn never() -> Self {
        Self { end: None, proved: None }
    }

    /// The deadline `seconds` after `start` (never, if `seconds` is not finite or is at least
    /// `10⁹`; at `start` itself if `seconds` is negative).
    pub(crate) fn after(start: Instant, seconds: f64) -> Self {
        let end =
            (seconds.is_finite() && seconds < 1e9).then(|| start + Duration::from_secs_f64(seconds.max(0.0)));
        Self { end, proved: None }
    }

    /// The same deadline, also passed once `proved` is set.
    pub(crate) fn or_proved(&self, proved: Arc<AtomicBool>) -> Self {
        Self { end: self.end, proved: Some(proved) }
    }

    /// Whether the deadline has passed (or the `proved` flag, if any, is set).
    pub(crate) fn passed(&self) -> bool {
        self.end.is_some_and(|e| Instant::now() >= e)
            || self.proved.as_ref().is_some_and(|p| p.load(Ordering::Relaxed))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn never_after_and_proved() {
        let t0 = Instant::now();
        assert!(!Deadline::never().passed());
        assert!(!Deadline::after(t0, f64::INFINITY).passed());
        assert!(!Deadline::after(t0, f64::NAN).passed());
        assert!(!Deadline::after(t0, 1e9).passed());
        assert!(!Deadline::after(t0, 3600.0).passed());
        assert!(Deadline::after(t0, 0.0).passed());
        assert!(Deadline::after(t0, -1.0).passed());
        let flag = Arc::new(AtomicBool::new(false));
        let d = Deadline::after(t0, 3600.0).or_proved(flag.clone());
        assert!(!d.passed());
        flag.store(true, Ordering::Relaxed);
        assert!(d.passed());
        assert!(Deadline::never().or_proved(flag).passed());
    }
}
