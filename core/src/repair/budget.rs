//! What a repair may spend: one deadline and one cancellation flag, made
//! once from the options' timeout and passed down to every engine. The
//! engines ask it, not the clock: each stops at its next look once the
//! budget is spent, with the best verified values it has (SPEC §4.1).

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

#[derive(Clone, Copy, Debug)]
pub(crate) struct Budget<'a> {
    started: Instant,
    deadline: Instant,
    cancel: Option<&'a AtomicBool>,
    /// For tests, a clock of looks instead of time: the budget is spent
    /// from the look that brings the count to the limit on.
    #[cfg(test)]
    looks: Option<&'a Looks>,
}

/// How many times a test's budget was asked whether it is spent, and from
/// which ask on it is.
#[cfg(test)]
#[derive(Debug, Default)]
pub(crate) struct Looks {
    pub(crate) count: std::sync::atomic::AtomicU64,
    pub(crate) limit: u64,
}

#[allow(
    clippy::disallowed_methods,
    reason = "the budget is the one reader of the clock in core"
)]
impl<'a> Budget<'a> {
    /// `timeout` from now, and spent early once `cancel` is set.
    pub(crate) fn new(timeout: Duration, cancel: Option<&'a AtomicBool>) -> Budget<'a> {
        let started = Instant::now();
        // A timeout the clock cannot count to is no deadline at all: a
        // century stands for it (and an instant a century ahead exists).
        let century = Duration::from_secs(100 * 365 * 24 * 3600);
        Budget {
            started,
            deadline: started.checked_add(timeout.min(century)).unwrap_or(started),
            cancel,
            #[cfg(test)]
            looks: None,
        }
    }

    /// A budget with no deadline that is spent from its `limit`-th look on
    /// (counted in `looks`): what a stage does after the budget runs out,
    /// counted instead of timed.
    #[cfg(test)]
    pub(crate) fn after_looks(looks: &'a Looks) -> Budget<'a> {
        Budget {
            looks: Some(looks),
            ..Budget::new(Duration::from_secs(3600), None)
        }
    }

    /// Whether the caller has cancelled: cheap enough to ask at every step.
    pub(crate) fn cancelled(&self) -> bool {
        self.cancel.is_some_and(|c| c.load(Ordering::Relaxed))
    }

    /// Whether the time is up or the caller has cancelled.
    pub(crate) fn spent(&self) -> bool {
        #[cfg(test)]
        if let Some(looks) = self.looks {
            let seen = looks.count.fetch_add(1, Ordering::Relaxed) + 1;
            return seen >= looks.limit;
        }
        self.cancelled() || Instant::now() >= self.deadline
    }

    /// The time left (zero once the deadline has passed).
    pub(crate) fn remaining(&self) -> Duration {
        self.deadline.saturating_duration_since(Instant::now())
    }

    /// A part of what is left: `fraction` of the remaining time, with the
    /// same cancellation, for a step that must leave time to the rest.
    pub(crate) fn share(&self, fraction: f64) -> Budget<'a> {
        let now = Instant::now();
        Budget {
            deadline: now + self.remaining().mul_f64(fraction.clamp(0.0, 1.0)),
            ..*self
        }
    }

    /// The same budget ending `reserve` earlier (but not before now), for
    /// a step that must leave `reserve` to the steps after it.
    pub(crate) fn reserve(&self, reserve: Duration) -> Budget<'a> {
        let now = Instant::now();
        Budget {
            deadline: self.deadline.checked_sub(reserve).unwrap_or(now).max(now),
            ..*self
        }
    }

    /// The time since the budget was made.
    pub(crate) fn elapsed(&self) -> Duration {
        self.started.elapsed()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_budget_is_spent_by_its_deadline_or_its_flag() {
        let budget = Budget::new(Duration::from_secs(60), None);
        assert!(!budget.spent() && !budget.cancelled());
        assert!(budget.remaining() > Duration::from_secs(59));
        assert!(Budget::new(Duration::ZERO, None).spent());
        let flag = AtomicBool::new(false);
        let budget = Budget::new(Duration::from_secs(60), Some(&flag));
        assert!(!budget.spent());
        let part = budget.share(0.5);
        assert!(part.remaining() <= Duration::from_secs(30));
        flag.store(true, Ordering::Relaxed);
        assert!(budget.spent() && budget.cancelled());
        assert!(part.spent(), "a share is cancelled with its budget");
        let early = Budget::new(Duration::from_secs(60), None).reserve(Duration::from_secs(20));
        assert!(early.remaining() <= Duration::from_secs(40));
        assert!(
            Budget::new(Duration::from_secs(1), None)
                .reserve(Duration::from_secs(5))
                .spent()
        );
    }
}
