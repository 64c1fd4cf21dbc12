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
//!   - [`TwoOpt`]: nearest neighbour, then 2-opt to a local optimum.
//!   - [`OrOpt`]: [`TwoOpt`], then 2-opt and Or-opt (moving a segment of 1–3 nodes elsewhere, in
//!     either orientation) together to a local optimum.
//!   - [`IteratedLocalSearch`]: [`OrOpt`], then repeated kicks, each a double bridge confined to a
//!     short stretch of the tour around a random position, re-optimised through the
//!     don't-look bits of the touched nodes only; a kicked tour is kept when it is no longer
//!     than the current one, and the best tour seen is returned.
//!   - [`HeldKarp`]: exact dynamic programme over subsets, for at most
//!     [`HeldKarp::MAX_NODES`] nodes.
//!
//!   The local searches scan, for each node, only its `k` nearest neighbours (default 10), and
//!   keep a queue of nodes whose neighbourhood may hold an improving move (don't-look bits).
//!   The tour is an array with a position index; a move reverses the shorter side.
//! - **Guarantees**: every returned tour is a permutation of `0..n` that respects the fixed ends,
//!   and its `length` is recomputed from the metric. Local search never lengthens its starting
//!   tour ([`TwoOpt::improve`], [`OrOpt::improve`]); `TwoOpt ≥ OrOpt ≥ IteratedLocalSearch` for a
//!   problem (each starts from the previous one's tour); [`HeldKarp`] is optimal. The same
//!   problem, parameters and seed give the same tour **as long as no time limit stops the
//!   solver**: only the iteration budget is reproducible; the time limit is a safety net.
//! - **Complexity**: neighbour lists `O(n²)` distance evaluations (no `n × n` matrix is stored, so
//!   tens of thousands of nodes fit); a 2-opt or Or-opt move `O(k)` to find and `O(n)` at worst to
//!   apply; an ILS iteration `O(max_segment)` plus its local repair; Held–Karp `O(2ⁿ n²)` time and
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

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use std::fmt;
use std::time::Instant;

use crate::deadline::Deadline;
use crate::error::{Error, Result};

/// A symmetric distance between nodes `0..len()`.
///
/// Distances must be finite, non-negative and symmetric (`dist(i, j) == dist(j, i)`); the
/// diagonal is never asked for. The engine calls `dist` many times: keep it cheap.
pub trait Metric {
    /// The number of nodes.
    fn len(&self) -> usize;

    /// Whether there are no nodes.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The distance between nodes `i` and `j` (both `< len()`).
    fn dist(&self, i: usize, j: usize) -> f64;

    /// Planar coordinates of the nodes, if `dist` is a non-decreasing function of the Euclidean
    /// distance between them (as for [`Euclidean<2>`] and TSPLIB's rounded rules). The engine
    /// then finds neighbour lists with a grid in about `O(n k)` instead of `O(n²)` (ties between
    /// equal rounded distances may then be broken differently). Default: `None`.
    fn planar_points(&self) -> Option<Vec<[f64; 2]>> {
        None
    }
}

impl<M: Metric + ?Sized> Metric for &M {
    fn len(&self) -> usize {
        (**self).len()
    }
    fn dist(&self, i: usize, j: usize) -> f64 {
        (**self).dist(i, j)
    }
    fn planar_points(&self) -> Option<Vec<[f64; 2]>> {
        (**self).planar_points()
    }
}

/// Euclidean distance between points in `D` dimensions (`Euclidean<2>`, `Euclidean<3>`).
#[derive(Debug, Clone, PartialEq)]
pub struct Euclidean<const D: usize> {
    /// The points, one per node.
    pub points: Vec<[f64; D]>,
}

impl<const D: usize> Euclidean<D> {
    /// The metric of `points`; node `i` is `points[i]`.
    pub fn new(points: Vec<[f64; D]>) -> Self {
        Self { points }
    }
}

impl<const D: usize> Metric for Euclidean<D> {
    fn len(&self) -> usize {
        self.points.len()
    }
    #[inline]
    fn dist(&self, i: usize, j: usize) -> f64 {
        let (a, b) = (&self.points[i], &self.points[j]);
        let mut s = 0.0;
        for k in 0..D {
            let d = a[k] - b[k];
            s += d * d;
        }
        s.sqrt()
    }
    fn planar_points(&self) -> Option<Vec<[f64; 2]>> {
        (D == 2).then(|| self.points.iter().map(|p| [p[0], p[1]]).collect())
    }
}

/// An explicit symmetric `n × n` distance matrix, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct Matrix {
    n: usize,
    d: Vec<f64>,
}

impl Matrix {
    /// A matrix from `n × n` row-major entries.
    ///
    /// Fails with [`Error::InvalidParameter`] unless there are
    /// `n²` entries, each finite and non-negative, and the matrix is symmetric (to `1e-9`
    /// relative). The diagonal is not used.
    pub fn new(n: usize, d: Vec<f64>) -> Result<Self> {
        if n.checked_mul(n) != Some(d.len()) {
            return Err(Error::param("matrix", format!("{} entries for {n} nodes (need n²)", d.len())));
        }
        for i in 0..n {
            for j in 0..n {
                let v = d[i * n + j];
                if i != j && (!v.is_finite() || v < 0.0) {
                    return Err(Error::param("matrix", format!("d({i}, {j}) = {v}: must be finite and ≥ 0")));
                }
                let w = d[j * n + i];
                if j > i && (v - w).abs() > 1e-9 * v.abs().max(w.abs()).max(1.0) {
                    return Err(Error::param("matrix", format!("d({i}, {j}) = {v} but d({j}, {i}) = {w}")));
                }
            }
        }
        Ok(Self { n, d })
    }

    /// A matrix from rows (each of length `rows.len()`); fails as [`Matrix::new`].
    pub fn from_rows(rows: &[Vec<f64>]) -> Result<Self> {
        let n = rows.len();
        if let Some((i, r)) = rows.iter().enumerate().find(|(_, r)| r.len() != n) {
            return Err(Error::param("matrix", format!("row {i} has {} entries for {n} nodes", r.len())));
        }
        Self::new(n, rows.concat())
    }

    /// The matrix of any metric (`n²` evaluations).
    pub fn from_metric<M: Metric + ?Sized>(m: &M) -> Self {
        let n = m.len();
        let mut d = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                if i != j {
                    d[i * n + j] = m.dist(i, j);
                }
            }
        }
        Self { n, d }
    }
}

impl Metric for Matrix {
    fn len(&self) -> usize {
        self.n
    }
    #[inline]
    fn dist(&self, i: usize, j: usize) -> f64 {
        self.d[i * self.n + j]
    }
}

/// A metric given by a callback `f(i, j)` over nodes `0..n`.
#[derive(Clone)]
pub struct FnMetric<F> {
    n: usize,
    f: F,
}

impl<F: Fn(usize, usize) -> f64> FnMetric<F> {
    /// The metric `f` over `n` nodes.
    pub fn new(n: usize, f: F) -> Self {
        Self { n, f }
    }
}

impl<F> fmt::Debug for FnMetric<F> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("FnMetric").field("n", &self.n).finish_non_exhaustive()
    }
}

impl<F: Fn(usize, usize) -> f64> Metric for FnMetric<F> {
    fn len(&self) -> usize {
        self.n
    }
    #[inline]
    fn dist(&self, i: usize, j: usize) -> f64 {
        (self.f)(i, j)
    }
}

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

/// Nearest-neighbour construction: from the fixed start (or node 0), always to the nearest
/// unvisited node (ties: the lowest index), keeping a fixed end for last.
#[derive(Debug, Clone, Copy, Default)]
pub struct NearestNeighbour;

impl TourSolver for NearestNeighbour {
    fn name(&self) -> &'static str {
        "nn"
    }
    fn solve<M: Metric>(&self, problem: &TourProblem<M>) -> Result<TourResult> {
        let t0 = Instant::now();
        if let Some(r) = trivial(problem, t0)? {
            return Ok(r);
        }
        let aug = Aug::new(problem);
        let tour = nearest_neighbour(&aug, None);
        Ok(finish(problem, tour, 0, t0, Termination::Constructed))
    }
}

fn check_neighbours(k: usize) -> Result<usize> {
    if k == 0 {
        return Err(Error::param("neighbours", "must be ≥ 1"));
    }
    Ok(k)
}

/// Nearest neighbour, then 2-opt with neighbour lists and don't-look bits to a local optimum.
#[derive(Debug, Clone, Copy)]
pub struct TwoOpt {
    neighbours: usize,
}

impl Default for TwoOpt {
    fn default() -> Self {
        Self { neighbours: DEFAULT_NEIGHBOURS }
    }
}

/// The default neighbour-list size `k`.
pub const DEFAULT_NEIGHBOURS: usize = 10;

impl TwoOpt {
    /// The same solver scanning the `k` nearest neighbours of each node; fails for `k = 0`.
    pub fn with_neighbours(mut self, k: usize) -> Result<Self> {
        self.neighbours = check_neighbours(k)?;
        Ok(self)
    }

    /// 2-opt from the route `start` (checked by [`TourProblem::check_tour`]); never longer than
    /// `start`.
    pub fn improve<M: Metric>(&self, problem: &TourProblem<M>, start: &[usize]) -> Result<TourResult> {
        improve(problem, start, self.neighbours, false)
    }
}

impl TourSolver for TwoOpt {
    fn name(&self) -> &'static str {
        "2opt"
    }
    fn solve<M: Metric>(&self, problem: &TourProblem<M>) -> Result<TourResult> {
        let t0 = Instant::now();
        if let Some(r) = trivial(problem, t0)? {
            return Ok(r);
        }
        let aug = Aug::new(problem);
        let nb = Neighbours::new(&aug, self.neighbours);
        let start = nearest_neighbour(&aug, Some(&nb));
        let mut e = Engine::new(&aug, &nb, aug.route_to_cycle(&start));
        let (moves, _) = e.run(&Deadline::never());
        Ok(finish(problem, aug.cycle_to_route(&e.tour.t), moves, t0, Termination::LocalOptimum))
    }
}

/// [`TwoOpt`], then 2-opt and Or-opt (segments of 1–3 nodes moved next to a near neighbour, in
/// either orientation) together to a local optimum.
#[derive(Debug, Clone, Copy)]
pub struct OrOpt {
    neighbours: usize,
}

impl Default for OrOpt {
    fn default() -> Self {
        Self { neighbours: DEFAULT_NEIGHBOURS }
    }
}

impl OrOpt {
    /// The same solver scanning the `k` nearest neighbours of each node; fails for `k = 0`.
    pub fn with_neighbours(mut self, k: usize) -> Result<Self> {
        self.neighbours = check_neighbours(k)?;
        Ok(self)
    }

    /// 2-opt + Or-opt from the route `start` (checked by [`TourProblem::check_tour`]); never
    /// longer than `start`.
    pub fn improve<M: Metric>(&self, problem: &TourProblem<M>, start: &[usize]) -> Result<TourResult> {
        improve(problem, start, self.neighbours, true)
    }
}

impl TourSolver for OrOpt {
    fn name(&self) -> &'static str {
        "oropt"
    }
    fn solve<M: Metric>(&self, problem: &TourProblem<M>) -> Result<TourResult> {
        let t0 = Instant::now();
        if let Some(r) = trivial(problem, t0)? {
            return Ok(r);
        }
        let aug = Aug::new(problem);
        let nb = Neighbours::new(&aug, self.neighbours);
        let (e, moves, _) = descend(&aug, &nb, &Deadline::never());
        Ok(finish(problem, aug.cycle_to_route(&e.tour.t), moves, t0, Termination::LocalOptimum))
    }
}

/// Iterated local search: [`OrOpt`], then localized double-bridge kicks, each repaired by 2-opt +
/// Or-opt on the touched nodes only, under an iteration budget (reproducible) and a time limit
/// (a safety net).
#[derive(Debug, Clone, Copy)]
pub struct IteratedLocalSearch {
    neighbours: usize,
    iterations: Option<u64>,
    time_limit_s: f64,
    seed: u64,
    max_segment: usize,
}

impl Default for IteratedLocalSearch {
    /// `k = 10`, the default iteration budget, a 10 s time limit, seed 0, blocks of ≤ 50 nodes.
    fn default() -> Self {
        Self {
            neighbours: DEFAULT_NEIGHBOURS,
            iterations: None,
            time_limit_s: 10.0,
            seed: 0,
            max_segment: 30,
        }
    }
}

impl IteratedLocalSearch {
    /// The default iteration budget for `n` nodes: `20 n`, at least 10 000 (about 0.15 s at
    /// 1000 nodes on one core of the development machine).
    pub fn default_iterations(n: usize) -> u64 {
        (20 * n as u64).max(10_000)
    }

    /// The same solver scanning the `k` nearest neighbours of each node; fails for `k = 0`.
    pub fn with_neighbours(mut self, k: usize) -> Result<Self> {
        self.neighbours = check_neighbours(k)?;
        Ok(self)
    }

    /// The same solver with a budget of `n` kicks (0: stop at the Or-opt local optimum).
    pub fn with_iterations(mut self, n: u64) -> Self {
        self.iterations = Some(n);
        self
    }

    /// The same solver with a wall-clock limit, seconds; fails unless `s > 0`.
    pub fn with_time_limit_s(mut self, s: f64) -> Result<Self> {
        if s.is_nan() || s <= 0.0 {
            return Err(Error::param("time_limit_s", format!("{s}: must be > 0")));
        }
        self.time_limit_s = s;
        Ok(self)
    }

    /// The same solver with another seed.
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// The same solver with kicks of blocks of at most `l` nodes; fails for `l = 0`.
    pub fn with_max_segment(mut self, l: usize) -> Result<Self> {
        if l == 0 {
            return Err(Error::param("max_segment", "must be ≥ 1"));
        }
        self.max_segment = l;
        Ok(self)
    }

    /// The iteration budget for a problem of `n` nodes.
    pub fn iterations_for(&self, n: usize) -> u64 {
        self.iterations.unwrap_or_else(|| Self::default_iterations(n))
    }
}

impl TourSolver for IteratedLocalSearch {
    fn name(&self) -> &'static str {
        "ils"
    }
    fn solve<M: Metric>(&self, problem: &TourProblem<M>) -> Result<TourResult> {
        let t0 = Instant::now();
        if let Some(r) = trivial(problem, t0)? {
            return Ok(r);
        }
        let deadline = Deadline::after(t0, self.time_limit_s);
        let aug = Aug::new(problem);
        let nb = Neighbours::new(&aug, self.neighbours);
        let (mut e, _, timed_out) = descend(&aug, &nb, &deadline);
        if timed_out {
            return Ok(finish(problem, aug.cycle_to_route(&e.tour.t), 0, t0, Termination::TimeLimit));
        }
        let budget = self.iterations_for(problem.len());
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let mut cur = e.len;
        let mut best = e.tour.t.clone();
        let mut best_len = cur;
        let mut termination = Termination::IterationLimit;
        let mut it = 0u64;
        while it < budget {
            if deadline.passed() {
                termination = Termination::TimeLimit;
                break;
            }
            it += 1;
            e.tour.journal.clear();
            e.tour.record = true;
            if !e.kick(&mut rng, self.max_segment) {
                e.undo();
                e.len = cur;
                continue;
            }
            let (_, timed_out) = e.run(&deadline);
            if e.len <= cur + e.tol {
                cur = e.len;
                if cur < best_len - e.tol {
                    best_len = cur;
                    best.copy_from_slice(&e.tour.t);
                }
            } else {
                e.undo();
                e.len = cur;
            }
            if timed_out {
                termination = Termination::TimeLimit;
                break;
            }
        }
        Ok(finish(problem, aug.cycle_to_route(&best), it, t0, termination))
    }
}

/// Exact Held–Karp dynamic programme: `O(2ⁿ n²)` time, `O(2ⁿ n)` memory; at most
/// [`HeldKarp::MAX_NODES`] nodes.
#[derive(Debug, Clone, Copy, Default)]
pub struct HeldKarp;

impl HeldKarp {
    /// The most nodes [`HeldKarp`] accepts (about 40 MB and a fraction of a second at the limit).
    pub const MAX_NODES: usize = 16;
}

impl TourSolver for HeldKarp {
    fn name(&self) -> &'static str {
        "held_karp"
    }
    fn solve<M: Metric>(&self, problem: &TourProblem<M>) -> Result<TourResult> {
        let t0 = Instant::now();
        let n = problem.len();
        if n > Self::MAX_NODES {
            return Err(Error::param(
                "nodes",
                format!("{n} nodes: Held–Karp takes at most {}", Self::MAX_NODES),
            ));
        }
        if let Some(r) = trivial(problem, t0)? {
            return Ok(r);
        }
        let aug = Aug::new(problem);
        let cycle = held_karp(&aug);
        let states = 1u64 << (aug.big_n - 1);
        Ok(finish(problem, aug.cycle_to_route(&cycle), states, t0, Termination::Optimal))
    }
}

// ---------------------------------------------------------------------------------------------
// Internals.

/// Routes of 0–2 nodes have no choice; also checks the size limit.
fn trivial<M: Metric>(problem: &TourProblem<M>, t0: Instant) -> Result<Option<TourResult>> {
    let n = problem.len();
    if n >= (u32::MAX / 2) as usize {
        return Err(Error::param("nodes", format!("{n} nodes: at most 2³¹ − 1")));
    }
    if n > 2 {
        return Ok(None);
    }
    let mut tour: Vec<usize> = (0..n).collect();
    if let Ends::Open { start, end } = problem.ends
        && (start == Some(1) || end == Some(0))
    {
        tour.reverse();
    }
    Ok(Some(finish(problem, tour, 0, t0, Termination::Optimal)))
}

fn finish<M: Metric>(
    problem: &TourProblem<M>,
    tour: Vec<usize>,
    iterations: u64,
    t0: Instant,
    termination: Termination,
) -> TourResult {
    debug_assert!(problem.check_tour(&tour).is_ok());
    TourResult {
        length: problem.tour_length(&tour),
        tour,
        iterations,
        time_s: t0.elapsed().as_secs_f64(),
        termination,
    }
}

fn improve<M: Metric>(
    problem: &TourProblem<M>,
    start: &[usize],
    k: usize,
    or_opt: bool,
) -> Result<TourResult> {
    let t0 = Instant::now();
    problem.check_tour(start)?;
    if problem.len() <= 2 {
        return Ok(finish(problem, start.to_vec(), 0, t0, Termination::Optimal));
    }
    let aug = Aug::new(problem);
    let nb = Neighbours::new(&aug, k);
    let mut e = Engine::new(&aug, &nb, aug.route_to_cycle(start));
    let (mut moves, _) = e.run(&Deadline::never());
    if or_opt {
        e.or_opt = true;
        e.push_all();
        moves += e.run(&Deadline::never()).0;
    }
    Ok(finish(problem, aug.cycle_to_route(&e.tour.t), moves, t0, Termination::LocalOptimum))
}

/// Nearest neighbour → 2-opt → 2-opt + Or-opt. Returns the engine (Or-opt on), the move count,
/// and whether the deadline passed.
fn descend<'a, M: Metric>(
    aug: &'a Aug<'a, M>,
    nb: &'a Neighbours,
    deadline: &Deadline,
) -> (Engine<'a, M>, u64, bool) {
    let start = nearest_neighbour(aug, Some(nb));
    let mut e = Engine::new(aug, nb, aug.route_to_cycle(&start));
    let (mut moves, timed_out) = e.run(deadline);
    e.or_opt = true;
    if timed_out {
        return (e, moves, true);
    }
    e.push_all();
    let (m2, timed_out) = e.run(deadline);
    moves += m2;
    (e, moves, timed_out)
}

/// How an open path maps onto a closed tour over dummy nodes.
#[derive(Debug, Clone, Copy)]
enum Shape {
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
struct Aug<'m, M> {
    m: &'m M,
    n: usize,
    big_n: usize,
    shape: Shape,
}

impl<'m, M: Metric> Aug<'m, M> {
    fn new(p: &'m TourProblem<M>) -> Self {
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
    fn d(&self, i: u32, j: u32) -> f64 {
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
    fn route_to_cycle(&self, tour: &[usize]) -> Vec<u32> {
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
    fn cycle_to_route(&self, cycle: &[u32]) -> Vec<usize> {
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

/// The `k` nearest nodes of every node (finite distances only), nearest first.
struct Neighbours {
    start: Vec<u32>,
    node: Vec<u32>,
    dist: Vec<f64>,
}

impl Neighbours {
    fn new<M: Metric>(aug: &Aug<M>, k: usize) -> Self {
        let big = aug.big_n;
        let k = k.min(big.saturating_sub(1));
        let grid = aug.m.planar_points().filter(|p| p.len() == aug.n && p.len() > 64).map(|p| Grid::new(&p));
        let mut start = Vec::with_capacity(big + 1);
        let mut node = Vec::with_capacity(big * k);
        let mut dist = Vec::with_capacity(big * k);
        // The k best so far, sorted by (distance, index); candidates come in index order, so a
        // tie never displaces an earlier node.
        let mut top: Vec<(f64, u32)> = Vec::with_capacity(k + 1);
        let offer = |top: &mut Vec<(f64, u32)>, dj: f64, j: u32| {
            if !dj.is_finite() || (top.len() == k && dj >= top[k - 1].0) {
                return;
            }
            let at = top.partition_point(|x| x.0 <= dj);
            if top.len() == k {
                top.pop();
            }
            top.insert(at, (dj, j));
        };
        let mut near = Vec::with_capacity(k);
        start.push(0);
        for i in 0..big as u32 {
            top.clear();
            if k > 0 {
                match &grid {
                    Some(g) if (i as usize) < aug.n => {
                        g.nearest(i, k, &mut near);
                        for &j in &near {
                            offer(&mut top, aug.d(i, j), j);
                        }
                        for j in aug.n as u32..big as u32 {
                            offer(&mut top, aug.d(i, j), j);
                        }
                    }
                    _ => {
                        for j in (0..big as u32).filter(|&j| j != i) {
                            offer(&mut top, aug.d(i, j), j);
                        }
                    }
                }
            }
            node.extend(top.iter().map(|x| x.1));
            dist.extend(top.iter().map(|x| x.0));
            start.push(node.len() as u32);
        }
        Self { start, node, dist }
    }

    #[inline]
    fn of(&self, v: u32) -> (&[u32], &[f64]) {
        let (a, b) = (self.start[v as usize] as usize, self.start[v as usize + 1] as usize);
        (&self.node[a..b], &self.dist[a..b])
    }
}

/// A uniform grid over planar points, about two points per cell, for k-nearest queries.
struct Grid {
    pts: Vec<[f64; 2]>,
    lo: [f64; 2],
    cell: f64,
    side: [usize; 2],
    start: Vec<u32>,
    items: Vec<u32>,
}

impl Grid {
    fn new(pts: &[[f64; 2]]) -> Self {
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for p in pts {
            for a in 0..2 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
        let (w, h) = ((hi[0] - lo[0]).max(0.0), (hi[1] - lo[1]).max(0.0));
        let cells = (pts.len() as f64 / 2.0).max(1.0);
        let mut cell = ((w * h) / cells).sqrt();
        if !(cell.is_finite() && cell > 0.0) {
            cell = (w.max(h) / cells).max(1e-300);
        }
        let side = [((w / cell) as usize + 1).min(1 << 15), ((h / cell) as usize + 1).min(1 << 15)];
        let cell = cell.max(w / side[0] as f64).max(h / side[1] as f64);
        let mut g = Self { pts: pts.to_vec(), lo, cell, side, start: Vec::new(), items: Vec::new() };
        let mut count = vec![0u32; side[0] * side[1] + 1];
        let cells_of: Vec<usize> = pts.iter().map(|p| g.cell_of(p)).collect();
        for &c in &cells_of {
            count[c + 1] += 1;
        }
        for c in 0..side[0] * side[1] {
            count[c + 1] += count[c];
        }
        let mut fill = count.clone();
        g.items = vec![0; pts.len()];
        for (i, &c) in cells_of.iter().enumerate() {
            g.items[fill[c] as usize] = i as u32;
            fill[c] += 1;
        }
        g.start = count;
        g
    }

    fn coord(&self, p: &[f64; 2], a: usize) -> usize {
        (((p[a] - self.lo[a]) / self.cell) as usize).min(self.side[a] - 1)
    }

    fn cell_of(&self, p: &[f64; 2]) -> usize {
        self.coord(p, 1) * self.side[0] + self.coord(p, 0)
    }

    /// The `k` nearest other points of point `i` by Euclidean distance (ties: lower index), in
    /// `out`, nearest first.
    fn nearest(&self, i: u32, k: usize, out: &mut Vec<u32>) {
        let p = self.pts[i as usize];
        let (cx, cy) = (self.coord(&p, 0) as isize, self.coord(&p, 1) as isize);
        let mut top: Vec<(f64, u32)> = Vec::with_capacity(k + 1);
        let max_r = self.side[0].max(self.side[1]) as isize;
        for r in 0..=max_r {
            // Every point in ring r is at least (r − 1) cells away.
            if top.len() == k {
                let reach = (r - 1).max(0) as f64 * self.cell;
                if reach * reach > top[k - 1].0 {
                    break;
                }
            }
            for y in cy - r..=cy + r {
                if y < 0 || y >= self.side[1] as isize {
                    continue;
                }
                let ring_row = y == cy - r || y == cy + r;
                let step = if ring_row || r == 0 { 1 } else { 2 * r };
                let mut x = cx - r;
                while x <= cx + r {
                    if x >= 0 && x < self.side[0] as isize {
                        let c = y as usize * self.side[0] + x as usize;
                        for &j in &self.items[self.start[c] as usize..self.start[c + 1] as usize] {
                            if j == i {
                                continue;
                            }
                            let q = self.pts[j as usize];
                            let d2 = (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2);
                            if top.len() == k && (d2, j) >= top[k - 1] {
                                continue;
                            }
                            let at = top.partition_point(|&x| x < (d2, j));
                            if top.len() == k {
                                top.pop();
                            }
                            top.insert(at, (d2, j));
                        }
                    }
                    x += step;
                }
            }
        }
        out.clear();
        out.extend(top.iter().map(|x| x.1));
    }
}

/// Nearest-neighbour route over the real nodes, respecting the fixed ends (a user route).
fn nearest_neighbour<M: Metric>(aug: &Aug<M>, nb: Option<&Neighbours>) -> Vec<usize> {
    let n = aug.n;
    let (first, last, reversed) = match aug.shape {
        Shape::Closed | Shape::Free => (0, None, false),
        Shape::Both { s, e } => (s, Some(e), false),
        Shape::Start { s, reversed } => (s, None, reversed),
    };
    let mut visited = vec![false; n];
    let mut tour = Vec::with_capacity(n);
    visited[first as usize] = true;
    tour.push(first as usize);
    if let Some(e) = last {
        visited[e as usize] = true;
    }
    let mut cur = first;
    let steps = n - 1 - last.is_some() as usize;
    for _ in 0..steps {
        let from_list = nb.and_then(|nb| {
            let (ns, _) = nb.of(cur);
            ns.iter().copied().find(|&j| (j as usize) < n && !visited[j as usize])
        });
        let next = from_list.unwrap_or_else(|| {
            let mut best = (f64::INFINITY, u32::MAX);
            for j in 0..n as u32 {
                if !visited[j as usize] {
                    let d = aug.d(cur, j);
                    if best.1 == u32::MAX || d < best.0 {
                        best = (d, j);
                    }
                }
            }
            best.1
        });
        visited[next as usize] = true;
        tour.push(next as usize);
        cur = next;
    }
    if let Some(e) = last {
        tour.push(e as usize);
    }
    if reversed {
        tour.reverse();
    }
    tour
}

/// A cyclic tour as an array plus positions; every change is a reversal, optionally journaled
/// so that it can be undone.
struct ArrayTour {
    t: Vec<u32>,
    pos: Vec<u32>,
    journal: Vec<(u32, u32)>,
    record: bool,
}

impl ArrayTour {
    fn new(t: Vec<u32>) -> Self {
        let mut pos = vec![0u32; t.len()];
        for (k, &v) in t.iter().enumerate() {
            pos[v as usize] = k as u32;
        }
        Self { t, pos, journal: Vec::new(), record: false }
    }

    #[inline(always)]
    fn n(&self) -> usize {
        self.t.len()
    }

    #[inline(always)]
    fn succ(&self, v: u32) -> u32 {
        let p = self.pos[v as usize] as usize + 1;
        self.t[if p == self.t.len() { 0 } else { p }]
    }

    #[inline(always)]
    fn pred(&self, v: u32) -> u32 {
        let p = self.pos[v as usize] as usize;
        self.t[if p == 0 { self.t.len() - 1 } else { p - 1 }]
    }

    #[inline(always)]
    fn next(&self, v: u32, forward: bool) -> u32 {
        if forward { self.succ(v) } else { self.pred(v) }
    }

    /// Reverses the `len` entries from position `start`, cyclically.
    fn reverse_positions(&mut self, start: usize, len: usize) {
        if len < 2 {
            return;
        }
        if self.record {
            self.journal.push((start as u32, len as u32));
        }
        let n = self.t.len();
        let mut i = start % n;
        let mut j = (start + len - 1) % n;
        for _ in 0..len / 2 {
            self.t.swap(i, j);
            self.pos[self.t[i] as usize] = i as u32;
            self.pos[self.t[j] as usize] = j as u32;
            i = if i + 1 == n { 0 } else { i + 1 };
            j = if j == 0 { n - 1 } else { j - 1 };
        }
    }

    /// Reverses the path `from → … → to` (forward), or its complement if that is shorter (the
    /// same cycle).
    fn reverse_path(&mut self, from: u32, to: u32) {
        let n = self.t.len();
        let (i, j) = (self.pos[from as usize] as usize, self.pos[to as usize] as usize);
        let len = (j + n - i) % n + 1;
        if 2 * len > n {
            self.reverse_positions(j + 1, n - len);
        } else {
            self.reverse_positions(i, len);
        }
    }

    /// The 2-opt move removing edges `(x, y)` and `(z, w)` and adding `(x, z)` and `(y, w)`,
    /// where `y` follows `x` in the same direction as `w` follows `z`.
    fn move2(&mut self, x: u32, y: u32, z: u32, w: u32) {
        if self.succ(x) == y {
            debug_assert!(self.succ(z) == w || y == z);
            self.reverse_path(y, z);
        } else {
            debug_assert!(self.succ(y) == x && (self.succ(w) == z || x == w));
            self.reverse_path(x, w);
        }
    }
}

#[derive(Debug, Clone, Copy)]
enum Move {
    /// Remove `(x, y)`, `(z, w)`; add `(x, z)`, `(y, w)`.
    Two { x: u32, y: u32, z: u32, w: u32 },
    /// Move the segment `a … b` (between `p` and `q`) between `c` and `d`, `c` next to `a`.
    Or { p: u32, a: u32, b: u32, q: u32, c: u32, d: u32 },
}

/// Local search state: the tour, its tracked length and the queue of active nodes.
struct Engine<'a, M> {
    aug: &'a Aug<'a, M>,
    nb: &'a Neighbours,
    tour: ArrayTour,
    queue: VecDeque<u32>,
    queued: Vec<bool>,
    or_opt: bool,
    len: f64,
    tol: f64,
}

impl<'a, M: Metric> Engine<'a, M> {
    fn new(aug: &'a Aug<'a, M>, nb: &'a Neighbours, cycle: Vec<u32>) -> Self {
        let big = cycle.len();
        let len: f64 = (0..big).map(|k| aug.d(cycle[k], cycle[(k + 1) % big])).sum();
        let tol = 1e-10 * (len / big as f64).max(f64::MIN_POSITIVE);
        let mut e = Self {
            aug,
            nb,
            tour: ArrayTour::new(cycle),
            queue: VecDeque::with_capacity(big),
            queued: vec![false; big],
            or_opt: false,
            len,
            tol,
        };
        e.push_all();
        e
    }

    fn push(&mut self, v: u32) {
        if !std::mem::replace(&mut self.queued[v as usize], true) {
            self.queue.push_back(v);
        }
    }

    fn push_all(&mut self) {
        for k in 0..self.tour.n() {
            self.push(self.tour.t[k]);
        }
    }

    /// Runs the queue dry (or until the deadline); returns (moves, deadline passed).
    fn run(&mut self, deadline: &Deadline) -> (u64, bool) {
        if self.tour.n() < 5 {
            self.queue.clear();
            self.queued.fill(false);
            return (0, false);
        }
        let mut moves = 0;
        let mut count = 0u32;
        while let Some(a) = self.queue.pop_front() {
            self.queued[a as usize] = false;
            count = count.wrapping_add(1);
            if count.is_multiple_of(256) && deadline.passed() {
                self.push(a);
                return (moves, true);
            }
            if let Some((m, delta)) = self.best_move(a) {
                self.apply(m);
                self.len += delta;
                moves += 1;
            }
        }
        (moves, false)
    }

    /// The best improving 2-opt or Or-opt move that adds an edge from `a` to one of its
    /// neighbours.
    fn best_move(&self, a: u32) -> Option<(Move, f64)> {
        let t = &self.tour;
        let n = t.n();
        let d = |i: u32, j: u32| self.aug.d(i, j);
        let (ns, nd) = self.nb.of(a);
        let mut best = -self.tol;
        let mut mv = None;
        for fwd in [true, false] {
            let a2 = t.next(a, fwd);
            let d12 = d(a, a2);
            for (&c, &dac) in ns.iter().zip(nd) {
                if d12 - dac <= self.tol {
                    break;
                }
                if c == a2 {
                    continue;
                }
                let c2 = t.next(c, fwd);
                if c2 == a {
                    continue;
                }
                let delta = dac + d(a2, c2) - d12 - d(c, c2);
                if delta < best {
                    best = delta;
                    mv = Some(if fwd {
                        Move::Two { x: a, y: a2, z: c, w: c2 }
                    } else {
                        Move::Two { x: a2, y: a, z: c2, w: c }
                    });
                }
            }
        }
        if !self.or_opt {
            return mv.map(|m| (m, best));
        }
        for fwd in [true, false] {
            let p = t.next(a, !fwd);
            let pa = t.pos[a as usize] as usize;
            let mut b = a;
            for l in 1..=3usize {
                if l > 1 {
                    b = t.next(b, fwd);
                } else if !fwd {
                    continue; // a single node is the same segment both ways
                }
                if l + 3 > n {
                    break;
                }
                let q = t.next(b, fwd);
                let g = d(p, a) + d(b, q) - d(p, q);
                if g <= self.tol {
                    continue;
                }
                let in_seg = |x: u32| {
                    let px = t.pos[x as usize] as usize;
                    let off = if fwd { (px + n - pa) % n } else { (pa + n - px) % n };
                    off < l
                };
                for (&c, &dca) in ns.iter().zip(nd) {
                    if dca >= g - self.tol {
                        break;
                    }
                    if c == p || in_seg(c) {
                        continue;
                    }
                    for dd in [t.succ(c), t.pred(c)] {
                        if in_seg(dd) || (c == q && dd == p) {
                            continue;
                        }
                        let delta = dca + d(b, dd) - d(c, dd) - g;
                        if delta < best {
                            best = delta;
                            mv = Some(Move::Or { p, a, b, q, c, d: dd });
                        }
                    }
                }
            }
        }
        mv.map(|m| (m, best))
    }

    fn apply(&mut self, m: Move) {
        match m {
            Move::Two { x, y, z, w } => {
                self.tour.move2(x, y, z, w);
                for v in [x, y, z, w] {
                    self.push(v);
                }
            }
            Move::Or { p, a, b, q, c, d } => {
                let t = &mut self.tour;
                let fwd = t.succ(p) == a;
                let same_way = if fwd { t.succ(c) == d } else { t.succ(d) == c };
                if same_way {
                    t.move2(p, a, c, d);
                    t.move2(p, c, q, b);
                    t.move2(c, b, a, d);
                } else {
                    t.move2(p, a, d, c);
                    t.move2(p, d, q, b);
                }
                for v in [p, a, b, q, c, d] {
                    self.push(v);
                }
            }
        }
    }

    /// A double bridge on three consecutive blocks of 1..=`max_segment` nodes after a random
    /// position: `R B1 B2 B3 → R B3 B2 B1`. Returns false (having changed nothing, or only
    /// journaled reversals) when the tour is too short or the kick would use a forbidden edge.
    fn kick(&mut self, rng: &mut ChaCha8Rng, max_segment: usize) -> bool {
        let n = self.tour.n();
        if n < 8 {
            return false;
        }
        let lmax = max_segment.min((n - 2) / 3).max(1);
        let p = rng.random_range(0..n);
        let l1 = rng.random_range(1..=lmax);
        let l2 = rng.random_range(1..=lmax);
        let l3 = rng.random_range(1..=lmax);
        let s = p + 1;
        let w = l1 + l2 + l3;
        let at = |k: usize| self.tour.t[k % n];
        let (r, b1s, b1e, b2s, b2e, b3s, b3e, r2) = (
            at(p),
            at(s),
            at(s + l1 - 1),
            at(s + l1),
            at(s + l1 + l2 - 1),
            at(s + l1 + l2),
            at(s + w - 1),
            at(s + w),
        );
        let d = |i: u32, j: u32| self.aug.d(i, j);
        let delta = d(r, b3s) + d(b3e, b2s) + d(b2e, b1s) + d(b1e, r2)
            - d(r, b1s)
            - d(b1e, b2s)
            - d(b2e, b3s)
            - d(b3e, r2);
        if !delta.is_finite() {
            return false;
        }
        self.tour.reverse_positions(s, w);
        self.tour.reverse_positions(s, l3);
        self.tour.reverse_positions(s + l3, l2);
        self.tour.reverse_positions(s + l3 + l2, l1);
        self.len += delta;
        for v in [r, b1s, b1e, b2s, b2e, b3s, b3e, r2] {
            self.push(v);
        }
        true
    }

    /// Undoes every journaled reversal and stops journaling.
    fn undo(&mut self) {
        self.tour.record = false;
        while let Some((s, l)) = self.tour.journal.pop() {
            self.tour.reverse_positions(s as usize, l as usize);
        }
    }
}

/// Held–Karp over the cycle of all `big_n` nodes, node 0 fixed first.
fn held_karp<M: Metric>(aug: &Aug<M>) -> Vec<u32> {
    let big = aug.big_n;
    let m = big - 1;
    let dm: Vec<f64> = (0..big * big).map(|k| aug.d((k / big) as u32, (k % big) as u32)).collect();
    let dd = |i: usize, j: usize| dm[i * big + j];
    let full = (1usize << m) - 1;
    let mut dp = vec![f64::INFINITY; (full + 1) * m];
    let mut parent = vec![u8::MAX; (full + 1) * m];
    for j in 0..m {
        dp[(1 << j) * m + j] = dd(0, j + 1);
    }
    for mask in 1..=full {
        for j in 0..m {
            if mask & (1 << j) == 0 {
                continue;
            }
            let v = dp[mask * m + j];
            if !v.is_finite() {
                continue;
            }
            for k in 0..m {
                if mask & (1 << k) != 0 {
                    continue;
                }
                let nm = mask | (1 << k);
                let c = v + dd(j + 1, k + 1);
                if c < dp[nm * m + k] {
                    dp[nm * m + k] = c;
                    parent[nm * m + k] = j as u8;
                }
            }
        }
    }
    let mut last = 0;
    let mut best = f64::INFINITY;
    for j in 0..m {
        let c = dp[full * m + j] + dd(j + 1, 0);
        if c < best {
            best = c;
            last = j;
        }
    }
    let mut rev = Vec::with_capacity(big);
    let mut mask = full;
    let mut j = last;
    loop {
        rev.push(j as u32 + 1);
        let pj = parent[mask * m + j];
        mask &= !(1 << j);
        if pj == u8::MAX || mask == 0 {
            break;
        }
        j = pj as usize;
    }
    rev.push(0);
    rev.reverse();
    rev
}

#[cfg(test)]
mod tests {
    use super::*;

    fn random_points(n: usize, seed: u64) -> Euclidean<2> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        Euclidean::new((0..n).map(|_| [rng.random_range(0.0..100.0), rng.random_range(0.0..100.0)]).collect())
    }

    #[test]
    fn reversals_keep_positions_consistent_and_undo() {
        let mut t = ArrayTour::new((0..11).collect());
        t.record = true;
        t.reverse_path(9, 2); // wraps: the complement is reversed
        t.move2(4, 5, 7, 8);
        for (k, &v) in t.t.iter().enumerate() {
            assert_eq!(t.pos[v as usize] as usize, k);
        }
        t.record = false;
        while let Some((s, l)) = t.journal.pop() {
            t.reverse_positions(s as usize, l as usize);
        }
        assert_eq!(t.t, (0..11).collect::<Vec<u32>>());
    }

    #[test]
    fn tracked_length_matches_recomputed() {
        let m = random_points(200, 3);
        for ends in
            [Ends::Closed, Ends::Open { start: Some(5), end: None }, Ends::Open { start: None, end: None }]
        {
            let p = TourProblem { metric: &m, ends };
            let aug = Aug::new(&p);
            let nb = Neighbours::new(&aug, 8);
            let (mut e, _, _) = descend(&aug, &nb, &Deadline::never());
            let mut rng = ChaCha8Rng::seed_from_u64(1);
            for _ in 0..300 {
                e.tour.journal.clear();
                e.tour.record = true;
                let before = e.len;
                if e.kick(&mut rng, 10) {
                    e.run(&Deadline::never());
                }
                if e.len > before {
                    e.undo();
                    e.len = before;
                }
            }
            let big = e.tour.n();
            let exact: f64 = (0..big).map(|k| aug.d(e.tour.t[k], e.tour.t[(k + 1) % big])).sum();
            assert!((exact - e.len).abs() < 1e-6, "{exact} vs {}", e.len);
            assert!(p.check_tour(&aug.cycle_to_route(&e.tour.t)).is_ok());
        }
    }
}
