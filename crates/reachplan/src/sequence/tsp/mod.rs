//! The travelling-salesman engine: closed tours and open paths with fixed ends.
//!
//! - **Input**: a [`TourProblem`]: a symmetric [`Metric`] over nodes `0..n` (2-D or 3-D points
//!   with [`Euclidean`], an explicit [`Matrix`], a callback with [`FnMetric`], or a TSPLIB
//!   [`Instance`](super::tsplib::Instance)) and its [`Ends`]: a closed tour, or an open path whose
//!   start, end, both or neither are fixed.
//! - **Output**: a [`TourResult`] from any [`TourSolver`]: the visiting order (a closed tour starts
//!   at node 0; an open path runs from its first to its last node, so a fixed start comes first
//!   and a fixed end last), its length, the iteration count, the wall time and the
//!   [`Termination`] reason.
//! - **Solvers** (interchangeable, the same tests run against each):
//!   - [`NearestNeighbour`]: greedy construction. `O(n²)` distance evaluations.
//!   - [`LocalSearch`], with one of two [`Moves`] sets:
//!     - [`LocalSearch::two_opt`] (`2opt`): nearest neighbour, then 2-opt to a local optimum.
//!     - [`LocalSearch::or_opt`] (`oropt`): the same, then 2-opt and Or-opt (moving a segment of
//!       1–3 nodes elsewhere, in either orientation) together to a local optimum.
//!   - [`IteratedLocalSearch`]: [`LocalSearch::or_opt`], then Lin–Kernighan chains (sequences
//!     of 2-opt moves from a node while the partial gain stays positive, depth ≤ 12, five tries
//!     at the first level) to a local optimum, then repeated kicks; of every eight, five a
//!     double bridge confined to a stretch of the tour (blocks of ≤ 200 nodes) around a random
//!     position, two a segment swap between three cuts near one another in the plane but
//!     anywhere in the tour, one a 3-opt move on three of the tour's 16 longest edges (how
//!     clusters of points are joined).
//!     Each kick is re-optimised by 2-opt, Or-opt and LK chains through the don't-look bits of
//!     the touched nodes only; a kicked tour is kept when it is no longer than the current one,
//!     and the best tour seen is returned.
//!   - [`HeldKarp`]: exact dynamic programme over subsets, for at most
//!     [`HeldKarp::MAX_NODES`] nodes.
//!
//!   The local searches scan, for each node, only its `k` nearest neighbours (default 10; for
//!   planar points also the 2 nearest in each quadrant around it), and keep a queue of nodes whose neighbourhood may hold an improving move (don't-look bits).
//!   The tour is an array with a position index; a move reverses the shorter side.
//! - **Guarantees**: every returned tour is a permutation of `0..n` that respects the fixed ends,
//!   and its `length` is recomputed from the metric. Local search never lengthens its starting
//!   tour ([`LocalSearch::improve`]); `2opt ≥ oropt ≥ ils` for a problem (each starts from the
//!   previous one's tour); [`HeldKarp`] is optimal. The same
//!   problem, parameters and seed give the same tour **as long as no time limit stops the
//!   solver**: only the iteration budget is reproducible; the time limit is a safety net.
//! - **Complexity**: neighbour lists `O(n²)` distance evaluations (no `n × n` matrix is stored, so
//!   tens of thousands of nodes fit); a 2-opt or Or-opt move `O(k)` to find and `O(n)` at worst to
//!   apply, an LK chain `O(k)` per level to find and `O(n)` per level to try; an ILS iteration `O(max_segment)` plus its local repair; Held–Karp `O(2ⁿ n²)` time and
//!   `O(2ⁿ n)` memory.
//! - **Parameters**: `neighbours` (`k`, count), `iterations` (ILS kicks; by default
//!   [`IteratedLocalSearch::default_iterations`], which grows with `n`), `time_limit_s` (wall
//!   seconds, counted from the call), `seed`, `max_segment` (nodes per block of a kick).
//! - **Failure**: bad parameters, a fixed end out of range, equal fixed ends, a starting tour that
//!   is no permutation, or too many nodes for [`HeldKarp`] are
//!   [`Error::InvalidParameter`]. Distances must be finite,
//!   non-negative and symmetric; others give poor tours (never a panic or an invalid
//!   permutation).
//!
//! An open path is solved as a closed tour over one or two extra "dummy" nodes whose distances
//! are 0 to the allowed ends and infinite to the others, so every solver handles every
//! [`Ends`] the same way.
//!
//! The module's files follow the pipeline of a solve: `metric` (the [`Metric`] trait and its
//! implementations), `solvers` (the front ends above), `augment` (the dummy nodes of an open
//! path), `neighbours` (the `k`-nearest lists, by a grid for planar points), `engine` (the array
//! tour, the 2-opt, Or-opt and LK moves, the kicks) and `held_karp` (the exact programme).
//!
//! ```
//! use reachplan::sequence::tsp::{FnMetric, IteratedLocalSearch, TourProblem, TourSolver};
//!
//! // Ten points on a line, visited by an open path from node 3 to node 7 (a callback metric).
//! let x: [f64; 10] = [0.0, 5.0, 1.0, 9.0, 3.0, 7.0, 2.0, 4.0, 8.0, 6.0];
//! let metric = FnMetric::new(x.len(), |i, j| (x[i] - x[j]).abs());
//! let problem = TourProblem::open(metric, Some(3), Some(7))?;
//! let r = IteratedLocalSearch::default().with_seed(1).solve(&problem)?;
//! assert_eq!((r.tour[0], r.tour[9]), (3, 7));
//! assert_eq!(r.length, 13.0); // down from 9 to 0 (skipping 4), then back up to 4
//! # Ok::<(), reachplan::Error>(())
//! ```

mod augment;
mod engine;
mod held_karp;
mod metric;
mod neighbours;
mod solvers;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

pub use metric::{Euclidean, FnMetric, Matrix, Metric, WithCandidates};
pub use solvers::{DEFAULT_NEIGHBOURS, HeldKarp, IteratedLocalSearch, LocalSearch, Moves, NearestNeighbour};

/// Which ends of the route are free.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Ends {
    /// A closed tour: the route returns to its first node.
    Closed,
    /// An open path, optionally with a fixed first and/or last node.
    Open {
        /// The fixed first node, if any.
        start: Option<usize>,
        /// The fixed last node, if any.
        end: Option<usize>,
    },
}

/// A tour problem: a metric and the kind of route.
#[derive(Debug, Clone)]
pub struct TourProblem<M> {
    metric: M,
    ends: Ends,
}

impl<M: Metric> TourProblem<M> {
    /// A closed tour over every node of `metric`.
    pub fn closed(metric: M) -> Self {
        Self { metric, ends: Ends::Closed }
    }

    /// An open path over every node of `metric`, from `start` (if given) to `end` (if given).
    ///
    /// Fails with [`Error::InvalidParameter`] if a fixed end is
    /// not a node, or if both are given and equal while there is more than one node.
    pub fn open(metric: M, start: Option<usize>, end: Option<usize>) -> Result<Self> {
        let n = metric.len();
        for (name, v) in [("start", start), ("end", end)] {
            if let Some(v) = v.filter(|&v| v >= n) {
                return Err(Error::param(name, format!("node {v}, but there are {n} nodes")));
            }
        }
        if let (Some(s), Some(e)) = (start, end)
            && s == e
            && n > 1
        {
            return Err(Error::param("end", format!("equals the start ({s}); use a closed tour")));
        }
        Ok(Self { metric, ends: Ends::Open { start, end } })
    }

    /// The metric.
    pub fn metric(&self) -> &M {
        &self.metric
    }

    /// The kind of route.
    pub fn ends(&self) -> Ends {
        self.ends
    }

    /// The number of nodes.
    pub fn len(&self) -> usize {
        self.metric.len()
    }

    /// Whether there are no nodes.
    pub fn is_empty(&self) -> bool {
        self.metric.len() == 0
    }

    /// The length of a route visiting `tour` in order (with the closing edge for a closed tour).
    pub fn tour_length(&self, tour: &[usize]) -> f64 {
        let mut s: f64 = tour.windows(2).map(|w| self.metric.dist(w[0], w[1])).sum();
        if self.ends == Ends::Closed && tour.len() > 1 {
            s += self.metric.dist(tour[tour.len() - 1], tour[0]);
        }
        s
    }

    /// Checks that `tour` is a permutation of `0..n` with the fixed ends in place.
    pub fn check_tour(&self, tour: &[usize]) -> Result<()> {
        let n = self.len();
        if tour.len() != n {
            return Err(Error::param("tour", format!("{} nodes for a problem of {n}", tour.len())));
        }
        let mut seen = vec![false; n];
        for &v in tour {
            if v >= n {
                return Err(Error::param("tour", format!("node {v} is not below {n}")));
            }
            if std::mem::replace(&mut seen[v], true) {
                return Err(Error::param("tour", format!("node {v} is visited twice")));
            }
        }
        if let Ends::Open { start, end } = self.ends {
            if let Some(s) = start.filter(|&s| tour.first() != Some(&s)) {
                return Err(Error::param("tour", format!("must start at node {s}")));
            }
            if let Some(e) = end.filter(|&e| tour.last() != Some(&e)) {
                return Err(Error::param("tour", format!("must end at node {e}")));
            }
        }
        Ok(())
    }
}

/// Why a solver stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Termination {
    /// The tour is proven optimal (Held–Karp, or a problem too small to have a choice).
    Optimal,
    /// A construction heuristic finished (nearest neighbour).
    Constructed,
    /// No move of the neighbourhood improves the tour.
    LocalOptimum,
    /// The iteration budget is spent.
    IterationLimit,
    /// The time limit stopped the solver (the result is then not reproducible).
    TimeLimit,
}

impl Termination {
    /// A short name: `optimal`, `constructed`, `local_optimum`, `iteration_limit`, `time_limit`.
    pub fn name(&self) -> &'static str {
        match self {
            Termination::Optimal => "optimal",
            Termination::Constructed => "constructed",
            Termination::LocalOptimum => "local_optimum",
            Termination::IterationLimit => "iteration_limit",
            Termination::TimeLimit => "time_limit",
        }
    }
}

/// A solver's answer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TourResult {
    /// The nodes in visiting order (see the module doc for where a route starts).
    pub tour: Vec<usize>,
    /// The route's length under the problem's metric (closing edge included for a closed tour).
    pub length: f64,
    /// Improving moves applied (2-opt, Or-opt), kicks tried (ILS), or 0.
    pub iterations: u64,
    /// Wall time, seconds.
    pub time_s: f64,
    /// Why the solver stopped.
    pub termination: Termination,
}

/// A tour solver. Every implementation returns a valid route for every valid problem.
pub trait TourSolver {
    /// The solver's short name (`nn`, `2opt`, `oropt`, `ils`, `held_karp`).
    fn name(&self) -> &'static str;

    /// Solves `problem`.
    fn solve<M: Metric>(&self, problem: &TourProblem<M>) -> Result<TourResult>;
}
