//! The solvers' front ends: [`NearestNeighbour`], [`LocalSearch`] (2-opt, or 2-opt + Or-opt),
//! [`IteratedLocalSearch`] and [`HeldKarp`], each a [`TourSolver`].
//!
//! - **Input**: a [`TourProblem`] (and, for `improve`, a starting route) and the solver's
//!   parameters.
//! - **Output**: a [`TourResult`]: the route in the user's node order, its length recomputed
//!   from the metric, the iteration count, the wall time and the [`Termination`].
//! - **Complexity**: see the [module](super) and each solver.
//! - **Failure**: [`Error::InvalidParameter`] for a bad parameter, a starting route that is no
//!   valid route, too many nodes for [`HeldKarp`] or at least `2³¹ − 1` nodes.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::time::Instant;

use super::augment::{Aug, Shape};
use super::engine::Engine;
use super::held_karp::held_karp;
use super::neighbours::Neighbours;
use super::{Ends, Metric, Termination, TourProblem, TourResult, TourSolver};
use crate::deadline::Deadline;
use crate::error::{Error, Result};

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

/// The default neighbour-list size `k`.
pub const DEFAULT_NEIGHBOURS: usize = 10;

fn check_neighbours(k: usize) -> Result<usize> {
    if k == 0 {
        return Err(Error::param("neighbours", "must be ≥ 1"));
    }
    Ok(k)
}

/// The move set of a [`LocalSearch`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Moves {
    /// 2-opt only: remove two edges, reconnect the two paths the other way (solver name `2opt`).
    TwoOpt,
    /// 2-opt to a local optimum, then 2-opt and Or-opt (a segment of 1–3 nodes moved next to a
    /// near neighbour, in either orientation) together to a local optimum (solver name `oropt`).
    TwoOptOrOpt,
}

impl Moves {
    /// The name of a [`LocalSearch`] with these moves: `2opt` or `oropt`.
    pub fn name(self) -> &'static str {
        match self {
            Moves::TwoOpt => "2opt",
            Moves::TwoOptOrOpt => "oropt",
        }
    }
}

/// Local search with neighbour lists and don't-look bits to a local optimum of its [`Moves`]:
/// from nearest neighbour ([`TourSolver::solve`]) or from a given route
/// ([`LocalSearch::improve`]).
///
/// - [`LocalSearch::two_opt`] (`2opt`): 2-opt.
/// - [`LocalSearch::or_opt`] (`oropt`): 2-opt, then 2-opt and Or-opt together, so it starts from
///   the 2-opt local optimum and is never longer than it.
///
/// Each scans the `k` nearest neighbours of each node ([`DEFAULT_NEIGHBOURS`] unless
/// [`LocalSearch::with_neighbours`]); the iteration count is the number of improving moves. No
/// time limit: the result is reproducible.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LocalSearch {
    moves: Moves,
    neighbours: usize,
}

impl LocalSearch {
    /// Local search with `moves` and `k` = [`DEFAULT_NEIGHBOURS`].
    pub fn new(moves: Moves) -> Self {
        Self { moves, neighbours: DEFAULT_NEIGHBOURS }
    }

    /// 2-opt ([`Moves::TwoOpt`], `2opt`).
    pub fn two_opt() -> Self {
        Self::new(Moves::TwoOpt)
    }

    /// 2-opt, then 2-opt + Or-opt ([`Moves::TwoOptOrOpt`], `oropt`).
    pub fn or_opt() -> Self {
        Self::new(Moves::TwoOptOrOpt)
    }

    /// The move set.
    pub fn moves(&self) -> Moves {
        self.moves
    }

    /// The same solver scanning the `k` nearest neighbours of each node; fails for `k = 0`.
    pub fn with_neighbours(mut self, k: usize) -> Result<Self> {
        self.neighbours = check_neighbours(k)?;
        Ok(self)
    }

    /// Local search from the route `start` (checked by [`TourProblem::check_tour`]); never
    /// longer than `start`.
    pub fn improve<M: Metric>(&self, problem: &TourProblem<M>, start: &[usize]) -> Result<TourResult> {
        let t0 = Instant::now();
        problem.check_tour(start)?;
        if problem.len() <= 2 {
            return Ok(finish(problem, start.to_vec(), 0, t0, Termination::Optimal));
        }
        let aug = Aug::new(problem);
        let nb = Neighbours::new(&aug, self.neighbours);
        let mut e = Engine::new(&aug, &nb, aug.route_to_cycle(start));
        let (moves, _) = e.descend(self.moves == Moves::TwoOptOrOpt, &Deadline::never());
        Ok(finish(problem, aug.cycle_to_route(&e.tour.t), moves, t0, Termination::LocalOptimum))
    }
}

impl TourSolver for LocalSearch {
    fn name(&self) -> &'static str {
        self.moves.name()
    }
    fn solve<M: Metric>(&self, problem: &TourProblem<M>) -> Result<TourResult> {
        let t0 = Instant::now();
        if let Some(r) = trivial(problem, t0)? {
            return Ok(r);
        }
        let aug = Aug::new(problem);
        let nb = Neighbours::new(&aug, self.neighbours);
        let mut e = nn_engine(&aug, &nb);
        let (moves, _) = e.descend(self.moves == Moves::TwoOptOrOpt, &Deadline::never());
        Ok(finish(problem, aug.cycle_to_route(&e.tour.t), moves, t0, Termination::LocalOptimum))
    }
}

/// Iterated local search: [`LocalSearch::or_opt`], then Lin–Kernighan chains to a local optimum,
/// then kicks (of every eight, five a double bridge of consecutive blocks, two a segment swap
/// between cuts near one another in the plane, one a 3-opt move on three of the longest edges),
/// each repaired by 2-opt, Or-opt and LK chains from the touched nodes only and kept if no
/// longer, under an iteration budget (reproducible) and a time limit (a safety net).
#[derive(Debug, Clone, Copy)]
pub struct IteratedLocalSearch {
    neighbours: usize,
    iterations: Option<u64>,
    time_limit_s: f64,
    seed: u64,
    max_segment: usize,
}

impl Default for IteratedLocalSearch {
    /// `k = 10`, the default iteration budget, a 10 s time limit, seed 0, blocks of ≤ 200 nodes
    /// (measured on 64 TSPLIB instances of 100–2392 nodes in 2 s, `bench tsp`: ≤ 30 left four
    /// 1.0–1.6 % above the optimum, ≤ 100 and ≤ 400 two, ≤ 200 none).
    fn default() -> Self {
        Self {
            neighbours: DEFAULT_NEIGHBOURS,
            iterations: None,
            time_limit_s: 10.0,
            seed: 0,
            max_segment: 200,
        }
    }
}

impl IteratedLocalSearch {
    /// The default iteration budget for `n` nodes: `100 n`, at least 100 000 (with LK chains
    /// about 3 s at 1000 nodes on one core of the development machine: a 2 s limit ends the
    /// search first, the CLI's default 10 s does not up to a few thousand nodes). The planner's tours set
    /// their own budget ([`crate::plan::config::SequenceConfig::tour_kicks_per_node`]).
    pub fn default_iterations(n: usize) -> u64 {
        (100 * n as u64).max(100_000)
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
        let mut e = nn_engine(&aug, &nb);
        let (_, mut timed_out) = e.descend(true, &deadline);
        if !timed_out {
            e.lk = true;
            e.push_all();
            timed_out = e.run(&deadline).1;
        }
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
            let kicked = if it % LONG_KICK_EVERY == 1 {
                e.kick_long(&mut rng)
            } else if it.is_multiple_of(CLOSE_KICK_EVERY) {
                e.kick_close(&mut rng)
            } else {
                e.kick(&mut rng, self.max_segment)
            };
            if !kicked {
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

/// Of every this many kicks of [`IteratedLocalSearch`], one (the second) is a 3-opt move on
/// three of the longest edges ([`Engine::kick_long`]).
const LONG_KICK_EVERY: u64 = 8;

/// Every this many kicks of [`IteratedLocalSearch`] is a segment swap between cuts near one
/// another in the plane ([`Engine::kick_close`]) rather than a double bridge of consecutive
/// blocks. Measured on TSPLIB in 2 s (`bench tsp`): fl1577 (clusters of coincident points)
/// 3.5 % → 1.2–1.6 % above the optimum; every second kick made the others worse.
const CLOSE_KICK_EVERY: u64 = 4;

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

/// The engine on the nearest-neighbour route (from the neighbour lists), every node queued.
pub(super) fn nn_engine<'a, M: Metric>(aug: &'a Aug<'a, M>, nb: &'a Neighbours) -> Engine<'a, M> {
    let start = nearest_neighbour(aug, Some(nb));
    Engine::new(aug, nb, aug.route_to_cycle(&start))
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
