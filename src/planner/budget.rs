//! How long a plan may take: a deadline and/or a stop flag another thread can raise, checked by the
//! planner's loops (once per colony iteration, every few ants, every few thousand A* expansions,
//! once per re-optimisation window) and by the no-fly rasterising before them (every few thousand
//! edge steps, see `terrain::nofly`). Pure apart from reading the clock: no threads, no I/O.
//!
//! A stopped plan is an error ([`Stopped`], as [`crate::planner::PlanError::Stopped`]), never a
//! shorter "best so far" path: the caller asked for the configured search, not a part of it.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Why a plan was stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum StopReason {
    /// The time limit passed.
    TimeLimit(Duration),
    /// The stop flag was raised (the daemon is shutting down, or gave up on the job).
    Cancelled,
}

/// A plan stopped before its end.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Stopped {
    /// Work done when it stopped, in `unit`s.
    pub(crate) done: usize,
    /// What `done` counts: "iterations" (colony), "A* expansions".
    pub(crate) unit: &'static str,
    /// Why.
    pub(crate) reason: StopReason,
}

impl std::fmt::Display for Stopped {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "stopped after {} {}: ", self.done, self.unit)?;
        match self.reason {
            StopReason::TimeLimit(d) => write!(f, "time limit {} s", d.as_secs_f64()),
            StopReason::Cancelled => write!(f, "cancelled"),
        }
    }
}

impl std::error::Error for Stopped {}

/// The planner's allowance: unlimited by default.
#[derive(Debug, Clone, Default)]
pub struct Budget {
    deadline: Option<(Instant, Duration)>,
    stop: Option<Arc<AtomicBool>>,
}

impl Budget {
    /// No limit.
    pub fn unlimited() -> Budget {
        Budget::default()
    }

    /// At most `limit` from now.
    pub fn time_limit(limit: Duration) -> Budget {
        Budget {
            deadline: Some((Instant::now() + limit, limit)),
            stop: None,
        }
    }

    /// Also stops once `flag` is true.
    pub(crate) fn with_stop(mut self, flag: Arc<AtomicBool>) -> Budget {
        self.stop = Some(flag);
        self
    }

    /// `Err` once the flag is raised or the deadline passed; `done` and `unit` say how far the
    /// planner got, for the message.
    pub(crate) fn check(&self, done: usize, unit: &'static str) -> Result<(), Stopped> {
        let stopped = |reason| Err(Stopped { done, unit, reason });
        if self
            .stop
            .as_ref()
            .is_some_and(|f| f.load(Ordering::Relaxed))
        {
            return stopped(StopReason::Cancelled);
        }
        match self.deadline {
            Some((at, limit)) if Instant::now() >= at => stopped(StopReason::TimeLimit(limit)),
            _ => Ok(()),
        }
    }
}

/// Counts work against a [`Budget`] and looks at it once every [`Meter::EVERY`] units: a loop
/// over cells or steps stays cheap, and still stops within a few thousand units of the budget.
#[derive(Debug)]
pub struct Meter<'a> {
    budget: &'a Budget,
    unit: &'static str,
    done: usize,
}

impl<'a> Meter<'a> {
    /// Units of work between two looks at the budget.
    pub const EVERY: usize = 4096;

    /// A meter of `unit`s (named in the stop's message) against `budget`.
    pub fn new(budget: &'a Budget, unit: &'static str) -> Meter<'a> {
        Meter {
            budget,
            unit,
            done: 0,
        }
    }

    /// Adds `units` of work; `Err` once the budget is spent (looked at when the count passes a
    /// multiple of [`Meter::EVERY`]).
    pub fn add(&mut self, units: usize) -> Result<(), Stopped> {
        let before = self.done / Self::EVERY;
        self.done += units;
        if self.done / Self::EVERY != before {
            self.budget.check(self.done, self.unit)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_meter_looks_at_the_budget_once_a_multiple_of_every_is_passed() {
        let spent = Budget::time_limit(Duration::ZERO);
        std::thread::sleep(Duration::from_millis(1));
        let mut m = Meter::new(&spent, "cells");
        assert!(m.add(Meter::EVERY - 1).is_ok(), "not looked at yet");
        let e = m.add(1).unwrap_err();
        assert_eq!((e.done, e.unit), (Meter::EVERY, "cells"));
        assert!(Meter::new(&Budget::unlimited(), "cells")
            .add(10 * Meter::EVERY)
            .is_ok());
    }

    #[test]
    fn unlimited_never_stops() {
        assert!(Budget::unlimited().check(1_000_000, "iterations").is_ok());
    }

    #[test]
    fn a_passed_deadline_stops_with_the_limit_in_the_message() {
        let b = Budget::time_limit(Duration::ZERO);
        let e = b.check(7, "iterations").unwrap_err();
        assert_eq!(e.reason, StopReason::TimeLimit(Duration::ZERO));
        assert_eq!(e.to_string(), "stopped after 7 iterations: time limit 0 s");
        assert!(Budget::time_limit(Duration::from_secs(3600))
            .check(7, "iterations")
            .is_ok());
    }

    fn flat(rows: usize, cols: usize) -> crate::terrain::Grid {
        let n = rows * cols;
        crate::terrain::Grid::new("flat", rows, cols, vec![10.0; n], vec![false; n], None).unwrap()
    }

    #[test]
    fn every_planner_stops_at_its_deadline_with_a_typed_error() {
        use crate::planner::{Algorithm, PlanError, PlannerConfig, Problem};
        use crate::terrain::Cell;
        let grid = flat(60, 60);
        let (start, goal) = (Cell::new(0, 0), Cell::new(59, 59));
        for algorithm in [
            Algorithm::Improved,
            Algorithm::Baseline,
            Algorithm::Refined,
            Algorithm::Astar,
        ] {
            let cfg = PlannerConfig {
                algorithm,
                ants: 20,
                iterations: 5,
                ..PlannerConfig::default()
            };
            let problem = Problem::new(&grid, start, goal, &cfg).unwrap();
            let err = problem
                .plan(&Budget::time_limit(Duration::ZERO))
                .unwrap_err();
            let PlanError::Stopped(s) = &err else {
                panic!("{algorithm:?}: {err}");
            };
            assert_eq!(
                s.reason,
                StopReason::TimeLimit(Duration::ZERO),
                "{algorithm:?}"
            );
            assert!(err.to_string().starts_with("stopped after 0 "), "{err}");
            // Unlimited, the same problem plans.
            assert!(problem.plan(&Budget::unlimited()).is_ok());
        }
    }

    #[test]
    fn the_flag_stops_it() {
        let flag = Arc::new(AtomicBool::new(false));
        let b = Budget::unlimited().with_stop(flag.clone());
        assert!(b.check(0, "iterations").is_ok());
        flag.store(true, Ordering::Relaxed);
        assert_eq!(
            b.check(3, "A* expansions").unwrap_err().to_string(),
            "stopped after 3 A* expansions: cancelled"
        );
    }
}
