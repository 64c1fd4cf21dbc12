//! The open-path augmentation: an open path as a closed tour over one or two "dummy" nodes.
//!
//! - **Input**: a [`TourProblem`] (its metric over `n` nodes and its [`Ends`]).
//! - **Output**: [`Aug`], the metric over the `big_n = n + 0, 1 or 2` nodes of the closed tour
//!   (a dummy is at distance 0 from the nodes allowed next to it and infinitely far from the
//!   others), and the maps between a user route and a cycle over all `big_n` nodes.
//! - **Complexity**: a distance `O(1)` on top of the metric's; a map `O(n)`.
//! - **Failure**: none (the problem is checked when it is built).
//!
//! The shapes: a closed tour has no dummy; fixed start and end: one dummy joined to both; no
//! fixed end: one dummy joined to every node; one fixed end: two dummies, the first joined to
//! the fixed end and to the second, the second to every other node (a fixed end alone is solved
//! as a fixed start of the reversed path).

use super::{Ends, Metric, TourProblem};

/// How an open path maps onto a closed tour over dummy nodes.
#[derive(Debug, Clone, Copy)]
pub(super) enum Shape {
    /// No dummy.
    Closed,
    /// One dummy `n` joined (at 0) to `s` and `e` only.
    Both { s: u32, e: u32 },
    /// Dummies `n` (joined to `s` and `n + 1`) and `n + 1` (joined to everything but `s`); the
    /// user's path is reversed if `reversed` (a fixed end only).
    Start { s: u32, reversed: bool },
    /// One dummy `n` joined to every node.
    Free,
}

/// The problem's metric over the real nodes plus dummies.
pub(super) struct Aug<'m, M> {
    pub(super) m: &'m M,
    pub(super) n: usize,
    pub(super) big_n: usize,
    pub(super) shape: Shape,
}

impl<'m, M: Metric> Aug<'m, M> {
    pub(super) fn new(p: &'m TourProblem<M>) -> Self {
        let n = p.metric.len();
        let (shape, dummies) = match p.ends {
            Ends::Closed => (Shape::Closed, 0),
            Ends::Open { start: Some(s), end: Some(e) } => (Shape::Both { s: s as u32, e: e as u32 }, 1),
            Ends::Open { start: Some(s), end: None } => (Shape::Start { s: s as u32, reversed: false }, 2),
            Ends::Open { start: None, end: Some(e) } => (Shape::Start { s: e as u32, reversed: true }, 2),
            Ends::Open { start: None, end: None } => (Shape::Free, 1),
        };
        Self { m: &p.metric, n, big_n: n + dummies, shape }
    }

    #[inline(always)]
    pub(super) fn d(&self, i: u32, j: u32) -> f64 {
        let (i, j) = (i as usize, j as usize);
        if i < self.n && j < self.n { self.m.dist(i, j) } else { self.dummy(i, j) }
    }

    #[inline(never)]
    fn dummy(&self, i: usize, j: usize) -> f64 {
        let n = self.n;
        let (lo, hi) = (i.min(j), i.max(j));
        if lo == hi {
            return 0.0;
        }
        let ok = match self.shape {
            Shape::Closed => false,
            Shape::Free => true,
            Shape::Both { s, e } => lo == s as usize || lo == e as usize,
            Shape::Start { s, .. } => {
                if lo >= n {
                    true // the two dummies
                } else if hi == n {
                    lo == s as usize
                } else {
                    lo != s as usize
                }
            }
        };
        if ok { 0.0 } else { f64::INFINITY }
    }

    /// A user route (checked) as a cycle over all `big_n` nodes.
    pub(super) fn route_to_cycle(&self, tour: &[usize]) -> Vec<u32> {
        let n = self.n as u32;
        let mut t: Vec<u32> = Vec::with_capacity(self.big_n);
        match self.shape {
            Shape::Closed => {}
            Shape::Both { .. } | Shape::Free | Shape::Start { .. } => t.push(n),
        }
        match self.shape {
            Shape::Start { reversed: true, .. } => t.extend(tour.iter().rev().map(|&v| v as u32)),
            _ => t.extend(tour.iter().map(|&v| v as u32)),
        }
        if let Shape::Start { .. } = self.shape {
            t.push(n + 1);
        }
        t
    }

    /// A cycle over all `big_n` nodes as a user route.
    pub(super) fn cycle_to_route(&self, cycle: &[u32]) -> Vec<usize> {
        let big = cycle.len();
        let anchor = if let Shape::Closed = self.shape { 0 } else { self.n as u32 };
        let at = cycle.iter().position(|&v| v == anchor).unwrap_or(0);
        let mut t: Vec<usize> = (0..big).map(|k| cycle[(at + k) % big] as usize).collect();
        match self.shape {
            Shape::Closed => t,
            Shape::Both { s, .. } => {
                t.remove(0);
                if t[0] != s as usize {
                    t.reverse();
                }
                t
            }
            Shape::Free => {
                t.remove(0);
                if t[0] > t[t.len() - 1] {
                    t.reverse();
                }
                t
            }
            Shape::Start { reversed, .. } => {
                // D1 first; its other neighbour must be D2 last.
                if t[1] == self.n + 1 {
                    t[1..].reverse();
                }
                t.remove(0);
                t.pop();
                if reversed {
                    t.reverse();
                }
                t
            }
        }
    }
}
