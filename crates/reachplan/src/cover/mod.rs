//! ④ Set cover: choose a cheapest family of sets (columns) that covers every element (row).
//!
//! - **Input**: a [`CoverProblem`]: `m` rows, `n` columns with non-negative costs, and which rows
//!   each column covers, stored compressed both by column and by row. Build one from a list of
//!   sets ([`CoverProblem::from_columns`], [`CoverProblem::from_columns_unicost`]), from a list of
//!   rows ([`CoverProblem::from_rows`]), or read OR-Library files ([`orlib`]).
//! - **Output**: a [`CoverResult`] from any [`CoverSolver`]: the chosen columns (0-based, sorted),
//!   their cost, a valid lower bound on the optimum, the relative gap, the iteration count, the
//!   wall time and the termination [`Status`].
//! - **Solvers** (interchangeable, same tests):
//!   - [`greedy::Greedy`] (`greedy`): most uncovered rows per unit cost, lazy priority queue, then
//!     redundant columns removed; the bound is a dual-ascent bound. `O(nnz log n)`.
//!   - [`lp_rounding::LpRounding`] (`lpr`): LP relaxation solved approximately by the volume
//!     algorithm (a subgradient method that also recovers primal values), deterministic rounding
//!     `x_j ≥ 1/f` (`f` = the most columns covering one row), repair, redundancy removal.
//!   - [`lagrangian::Lagrangian`] (`lrg`, the default): Lagrangian relaxation with subgradient
//!     optimisation of the multipliers (volume algorithm: Held–Karp steps along the violation of
//!     averaged Lagrangian solutions, adaptive step size), Lagrangian-cost greedy, column fixing
//!     and refinement in the manner of Caprara, Fischetti and Toth (CFT), a core problem priced
//!     from the multipliers on large instances, two parallel streams, and a row-weighting local
//!     search (RWLS) for unit costs.
//!   - [`exact::Exact`] (`exact`): depth-first branch-and-bound on Lagrangian bounds with
//!     reduced-cost fixing, started from the `lrg` cover and multipliers; proves optimality.
//! - **Guarantees**: every returned cover covers every coverable row and its `cost` is the sum of
//!   its columns' costs; `lower_bound ≤` the optimum (a Lagrangian or dual-feasible bound, rounded
//!   up when all costs are integers); a fixed seed gives the same answer as long as the time limit
//!   does not stop the solver.
//! - **Complexity**: `greedy` `O(nnz log n)`; `lpr` and `lrg` `O(iterations × nnz)` of the core;
//!   `exact` exponential in the worst case. Measured on the 65 OR-Library instances (2 cores):
//!   `lrg` within 0.09–0.14 % of the best known costs on average (1.7–2.0 % with unit costs;
//!   the range is machine load), ≤ 2 s each; `exact` proves all 45 of sets 4–6 and A–D optimal,
//!   0.5–1.0 s mean, 6.6 s the slowest (scpd3).
//! - **Parameters**: [`Limits`]: `time_limit_s` (wall seconds), `iteration_limit` (solver
//!   iterations: subgradient steps, or nodes for `exact`), `relative_gap` (stop when
//!   `(cost − bound) / cost` is at most this) and `seed`.
//! - **Failure**: malformed files are [`Error::Parse`] naming the line; bad
//!   problem data or parameters are [`Error::InvalidParameter`].
//!   A row that no column covers is not an error: the result has [`Status::Infeasible`] naming
//!   every such row, and covers the others.
//!
//! ```
//! use reachplan::cover::{CoverProblem, CoverSolver, Status, lagrangian::Lagrangian};
//!
//! // Rows 0..4; three sets.
//! let p = CoverProblem::from_columns(4, &[vec![0, 1], vec![1, 2, 3], vec![0, 3]], vec![1.0, 2.0, 1.5])?;
//! let r = Lagrangian::default().solve(&p);
//! assert_eq!(r.columns, vec![0, 1]);
//! assert_eq!(r.cost, 3.0);
//! assert_eq!(r.status, Status::Optimal);
//! assert!(p.is_cover(&r.columns));
//! # Ok::<(), reachplan::Error>(())
//! ```

pub mod exact;
pub mod greedy;
pub mod lagrangian;
mod local_search;
pub use local_search::FromCover;
pub mod lp_rounding;
pub mod orlib;
mod subgradient;

use serde::{Deserialize, Serialize};
use std::time::Instant;

use crate::error::{Error, Result};

/// A set-cover instance: `m` rows, `n` columns with costs, compressed by column and by row.
///
/// Invariants (checked by every constructor): costs are finite and non-negative, row indices are
/// below `m`, each column lists its rows sorted and without repeats, and the row-wise view is the
/// transpose of the column-wise one.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CoverProblem {
    n_rows: usize,
    costs: Vec<f64>,
    col_start: Vec<usize>,
    col_rows: Vec<u32>,
    row_start: Vec<usize>,
    row_cols: Vec<u32>,
    integral: bool,
}

impl CoverProblem {
    /// A problem from a list of sets over rows `0..n_rows`, with one cost per set.
    ///
    /// Repeated rows within a set are merged. Fails with
    /// [`Error::InvalidParameter`] if `costs.len()` differs from the
    /// number of sets, a cost is negative or not finite, or a row is `≥ n_rows`.
    pub fn from_columns<S: AsRef<[usize]>>(n_rows: usize, columns: &[S], costs: Vec<f64>) -> Result<Self> {
        if costs.len() != columns.len() {
            return Err(Error::param(
                "costs",
                format!("{} costs for {} columns", costs.len(), columns.len()),
            ));
        }
        check_sizes(n_rows, columns.len())?;
        let mut col_start = Vec::with_capacity(columns.len() + 1);
        let mut col_rows = Vec::new();
        col_start.push(0);
        for (j, c) in columns.iter().enumerate() {
            let first = col_rows.len();
            for &i in c.as_ref() {
                if i >= n_rows {
                    return Err(Error::param(
                        "columns",
                        format!("column {j} covers row {i}, but there are only {n_rows} rows"),
                    ));
                }
                col_rows.push(i as u32);
            }
            col_rows[first..].sort_unstable();
            let mut k = first;
            for t in first..col_rows.len() {
                if t == first || col_rows[t] != col_rows[k - 1] {
                    col_rows[k] = col_rows[t];
                    k += 1;
                }
            }
            col_rows.truncate(k);
            col_start.push(col_rows.len());
        }
        Self::from_parts(n_rows, costs, col_start, col_rows)
    }

    /// A problem from sets in compressed form: set `j` is
    /// `col_rows[col_start[j]..col_start[j + 1]]`, with one cost per set. The same problem as
    /// [`CoverProblem::from_columns`] on those sets, without a list per set (for large problems).
    ///
    /// Fails as [`CoverProblem::from_columns`] does, or unless `col_start` starts at 0, never
    /// decreases and ends at `col_rows.len()`.
    pub fn from_compressed(
        n_rows: usize,
        col_start: Vec<usize>,
        mut col_rows: Vec<u32>,
        costs: Vec<f64>,
    ) -> Result<Self> {
        let n = col_start.len().saturating_sub(1);
        if costs.len() != n {
            return Err(Error::param("costs", format!("{} costs for {n} columns", costs.len())));
        }
        check_sizes(n_rows, n)?;
        if col_start.first() != Some(&0)
            || col_start.last() != Some(&col_rows.len())
            || col_start.windows(2).any(|w| w[0] > w[1])
        {
            return Err(Error::param("columns", "column starts must rise from 0 to the number of entries"));
        }
        let mut out_start = Vec::with_capacity(col_start.len());
        out_start.push(0);
        let mut k = 0;
        for j in 0..n {
            let (a, b) = (col_start[j], col_start[j + 1]);
            if let Some(&i) = col_rows[a..b].iter().find(|&&i| i as usize >= n_rows) {
                return Err(Error::param(
                    "columns",
                    format!("column {j} covers row {i}, but there are only {n_rows} rows"),
                ));
            }
            col_rows[a..b].sort_unstable();
            let first = k;
            for t in a..b {
                if k == first || col_rows[t] != col_rows[k - 1] {
                    col_rows[k] = col_rows[t];
                    k += 1;
                }
            }
            out_start.push(k);
        }
        col_rows.truncate(k);
        Self::from_parts(n_rows, costs, out_start, col_rows)
    }

    /// A unit-cost problem from a list of sets over rows `0..n_rows`.
    pub fn from_columns_unicost<S: AsRef<[usize]>>(n_rows: usize, columns: &[S]) -> Result<Self> {
        Self::from_columns(n_rows, columns, vec![1.0; columns.len()])
    }

    /// A problem from, for each row, the columns that cover it (columns `0..costs.len()`).
    ///
    /// Fails as [`CoverProblem::from_columns`] does, or if a column index is `≥ costs.len()`.
    pub fn from_rows<S: AsRef<[usize]>>(rows: &[S], costs: Vec<f64>) -> Result<Self> {
        let n = costs.len();
        check_sizes(rows.len(), n)?;
        let mut columns: Vec<Vec<usize>> = vec![Vec::new(); n];
        for (i, r) in rows.iter().enumerate() {
            for &j in r.as_ref() {
                if j >= n {
                    return Err(Error::param(
                        "rows",
                        format!("row {i} lists column {j}, but there are only {n} columns"),
                    ));
                }
                columns[j].push(i);
            }
        }
        Self::from_columns(rows.len(), &columns, costs)
    }

    /// Builds from a valid column-wise structure (columns sorted, no repeats, rows in range).
    fn from_parts(n_rows: usize, costs: Vec<f64>, col_start: Vec<usize>, col_rows: Vec<u32>) -> Result<Self> {
        for (j, &c) in costs.iter().enumerate() {
            if !c.is_finite() || c < 0.0 {
                return Err(Error::param(
                    "costs",
                    format!("column {j} has cost {c}; costs must be finite and ≥ 0"),
                ));
            }
        }
        let n = costs.len();
        let mut row_start = vec![0usize; n_rows + 1];
        for &i in &col_rows {
            row_start[i as usize + 1] += 1;
        }
        for i in 0..n_rows {
            row_start[i + 1] += row_start[i];
        }
        let mut fill = row_start.clone();
        let mut row_cols = vec![0u32; col_rows.len()];
        for j in 0..n {
            for &i in &col_rows[col_start[j]..col_start[j + 1]] {
                row_cols[fill[i as usize]] = j as u32;
                fill[i as usize] += 1;
            }
        }
        let integral = costs.iter().all(|c| c.fract() == 0.0 && *c < 9.0e15);
        Ok(Self { n_rows, costs, col_start, col_rows, row_start, row_cols, integral })
    }

    /// The same matrix with every cost 1.
    pub fn with_unit_costs(&self) -> Self {
        Self { costs: vec![1.0; self.costs.len()], integral: true, ..self.clone() }
    }

    /// Number of rows (elements to cover).
    pub fn n_rows(&self) -> usize {
        self.n_rows
    }

    /// Number of columns (sets).
    pub fn n_cols(&self) -> usize {
        self.costs.len()
    }

    /// Number of (row, column) incidences.
    pub fn nnz(&self) -> usize {
        self.col_rows.len()
    }

    /// The cost of column `j`.
    pub fn cost(&self, j: usize) -> f64 {
        self.costs[j]
    }

    /// All column costs.
    pub fn costs(&self) -> &[f64] {
        &self.costs
    }

    /// The rows column `j` covers, sorted.
    pub fn column(&self, j: usize) -> &[u32] {
        &self.col_rows[self.col_start[j]..self.col_start[j + 1]]
    }

    /// The columns that cover row `i`, sorted.
    pub fn row(&self, i: usize) -> &[u32] {
        &self.row_cols[self.row_start[i]..self.row_start[i + 1]]
    }

    /// Whether every cost is an integer (bounds are then rounded up).
    pub fn has_integral_costs(&self) -> bool {
        self.integral
    }

    /// Whether every cost is 1.
    pub fn is_unicost(&self) -> bool {
        self.costs.iter().all(|&c| c == 1.0)
    }

    /// The largest number of columns covering one row (`f` of the `f`-approximation).
    pub fn max_row_degree(&self) -> usize {
        (0..self.n_rows).map(|i| self.row(i).len()).max().unwrap_or(0)
    }

    /// Rows that no column covers, ascending.
    pub fn uncoverable_rows(&self) -> Vec<usize> {
        (0..self.n_rows).filter(|&i| self.row(i).is_empty()).collect()
    }

    /// The summed cost of `columns` (repeats counted once).
    pub fn cover_cost(&self, columns: &[usize]) -> f64 {
        let mut cols = columns.to_vec();
        cols.sort_unstable();
        cols.dedup();
        cols.iter().map(|&j| self.costs[j]).sum()
    }

    /// Rows not covered by `columns`, ascending. Columns out of range are ignored.
    pub fn uncovered_rows(&self, columns: &[usize]) -> Vec<usize> {
        let mut covered = vec![false; self.n_rows];
        for &j in columns.iter().filter(|&&j| j < self.n_cols()) {
            for &i in self.column(j) {
                covered[i as usize] = true;
            }
        }
        (0..self.n_rows).filter(|&i| !covered[i]).collect()
    }

    /// Whether `columns` covers every row.
    pub fn is_cover(&self, columns: &[usize]) -> bool {
        self.uncovered_rows(columns).is_empty()
    }

    /// Rounds a lower bound up to the next integer when costs are integral (with a tolerance for
    /// floating-point error).
    pub fn round_bound(&self, lb: f64) -> f64 {
        if self.integral { (lb - 1e-6).ceil().max(0.0) } else { lb.max(0.0) }
    }

    /// The sub-problem on rows `rows` and columns `cols` (both in this problem's indices); each
    /// column keeps only its rows in `rows`. Returns it with nothing else: callers map indices.
    pub(crate) fn restrict(&self, rows: &[usize], cols: &[usize]) -> CoverProblem {
        let mut new_row = vec![u32::MAX; self.n_rows];
        for (k, &i) in rows.iter().enumerate() {
            new_row[i] = k as u32;
        }
        let mut col_start = Vec::with_capacity(cols.len() + 1);
        let mut col_rows = Vec::new();
        col_start.push(0);
        let mut costs = Vec::with_capacity(cols.len());
        for &j in cols {
            col_rows.extend(self.column(j).iter().map(|&i| new_row[i as usize]).filter(|&k| k != u32::MAX));
            // Rows may be given in any order: keep columns sorted.
            let s = *col_start.last().unwrap();
            col_rows[s..].sort_unstable();
            col_start.push(col_rows.len());
            costs.push(self.costs[j]);
        }
        let mut p =
            Self::from_parts(rows.len(), costs, col_start, col_rows).expect("restriction of a valid problem");
        p.integral = self.integral;
        p
    }
}

fn check_sizes(m: usize, n: usize) -> Result<()> {
    if m >= u32::MAX as usize || n >= u32::MAX as usize {
        return Err(Error::param("size", format!("{m} rows × {n} columns: at most 2³²−2 of each")));
    }
    Ok(())
}

/// Why a solver stopped.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum Status {
    /// The cover is proven optimal: its cost equals the lower bound.
    Optimal,
    /// The relative gap fell to [`Limits::relative_gap`] (and is not zero).
    GapReached,
    /// The time limit stopped the solver.
    TimeLimit,
    /// The iteration (or node) limit stopped the solver.
    IterationLimit,
    /// The solver ran its whole schedule (a heuristic's normal end); the cover is not proven
    /// optimal.
    Completed,
    /// Some rows are covered by no column; the result covers all the others.
    Infeasible {
        /// The uncoverable rows, 0-based, ascending.
        rows: Vec<usize>,
    },
}

impl Status {
    /// A short name: `optimal`, `gap_reached`, `time_limit`, `iteration_limit`, `completed`,
    /// `infeasible`.
    pub fn name(&self) -> &'static str {
        match self {
            Status::Optimal => "optimal",
            Status::GapReached => "gap_reached",
            Status::TimeLimit => "time_limit",
            Status::IterationLimit => "iteration_limit",
            Status::Completed => "completed",
            Status::Infeasible { .. } => "infeasible",
        }
    }
}

/// A solver's answer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CoverResult {
    /// The chosen columns, 0-based, ascending.
    pub columns: Vec<usize>,
    /// Their summed cost.
    pub cost: f64,
    /// A valid lower bound on the optimal cost (of covering the coverable rows).
    pub lower_bound: f64,
    /// `(cost − lower_bound) / cost`, 0 when the cost is 0.
    pub gap: f64,
    /// Iterations done (subgradient steps, or branch-and-bound nodes for `exact`).
    pub iterations: u64,
    /// Wall time, seconds.
    pub time_s: f64,
    /// Why the solver stopped.
    pub status: Status,
}

impl CoverResult {
    /// Builds a result, computing the cost and gap and sorting the columns.
    pub(crate) fn new(
        problem: &CoverProblem,
        mut columns: Vec<usize>,
        lower_bound: f64,
        iterations: u64,
        start: Instant,
        status: Status,
    ) -> Self {
        columns.sort_unstable();
        columns.dedup();
        let cost = problem.cover_cost(&columns);
        let lower_bound = problem.round_bound(lower_bound).min(cost);
        let status = if cost - lower_bound <= 1e-9 * cost.max(1.0) { Status::Optimal } else { status };
        Self {
            columns,
            cost,
            lower_bound,
            gap: gap(cost, lower_bound),
            iterations,
            time_s: start.elapsed().as_secs_f64(),
            status,
        }
    }
}

/// The relative gap `(cost − bound) / cost` (0 for a zero cost).
pub fn gap(cost: f64, bound: f64) -> f64 {
    if cost <= 0.0 { 0.0 } else { ((cost - bound) / cost).max(0.0) }
}

/// Limits and seed shared by the solvers.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Limits {
    /// Wall-clock limit, seconds.
    pub time_limit_s: f64,
    /// Iteration limit (subgradient steps; branch-and-bound nodes for `exact`).
    pub iteration_limit: u64,
    /// Stop once `(cost − bound) / cost ≤ relative_gap`.
    pub relative_gap: f64,
    /// Seed of the random choices.
    pub seed: u64,
    /// A budget of work that makes the answer a function of the problem and the seed alone, in
    /// nonzeros visited (`None`: the time limit alone). `lrg` takes at most `work / nnz`
    /// subgradient steps and `work / (nnz² / (m n))` local-search steps (a step visits the rows
    /// of a column and their columns). 10⁸ took 0.6–0.7 s with `lrg` on a problem of 10⁴ rows
    /// and 990 143 nonzeros (2 cores). Plans set it so that no clock decides them.
    #[serde(default)]
    pub work_limit: Option<u64>,
}

impl Default for Limits {
    fn default() -> Self {
        Self { time_limit_s: 10.0, iteration_limit: u64::MAX, relative_gap: 0.0, seed: 0, work_limit: None }
    }
}

impl Limits {
    /// The same limits with another time limit; fails unless `s > 0` (and not NaN).
    pub fn with_time_limit_s(mut self, s: f64) -> Result<Self> {
        if s.is_nan() || s <= 0.0 {
            return Err(Error::param("time_limit_s", format!("{s}: must be > 0")));
        }
        self.time_limit_s = s;
        Ok(self)
    }

    /// The same limits with another iteration limit; fails for 0.
    pub fn with_iteration_limit(mut self, n: u64) -> Result<Self> {
        if n == 0 {
            return Err(Error::param("iteration_limit", "must be ≥ 1"));
        }
        self.iteration_limit = n;
        Ok(self)
    }

    /// The same limits with another gap tolerance; fails unless `0 ≤ g < 1`.
    pub fn with_relative_gap(mut self, g: f64) -> Result<Self> {
        if !(0.0..1.0).contains(&g) {
            return Err(Error::param("relative_gap", format!("{g}: must be in [0, 1)")));
        }
        self.relative_gap = g;
        Ok(self)
    }

    /// The same limits with another seed.
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// The same limits with a work budget ([`Limits::work_limit`]); fails for 0.
    pub fn with_work_limit(mut self, work: u64) -> Result<Self> {
        if work == 0 {
            return Err(Error::param("work_limit", "must be ≥ 1"));
        }
        self.work_limit = Some(work);
        Ok(self)
    }

    /// The subgradient steps [`Limits::work_limit`] allows on `p` (the iteration limit without
    /// one), at least 1.
    pub fn iterations_for(&self, p: &CoverProblem) -> u64 {
        match self.work_limit {
            Some(w) => self.iteration_limit.min((w / p.nnz().max(1) as u64).max(1)),
            None => self.iteration_limit,
        }
    }

    /// The local-search steps of `wanted` that [`Limits::work_limit`] allows on `p`, at least 1.
    pub fn search_steps_for(&self, p: &CoverProblem, wanted: u64) -> u64 {
        match self.work_limit {
            Some(w) => wanted.min((w / local_search::step_cost(p)).max(1)),
            None => wanted,
        }
    }
}

/// A set-cover solver. Every implementation returns a cover of all coverable rows.
pub trait CoverSolver {
    /// The solver's short name (`greedy`, `lpr`, `lrg`, `exact`).
    fn name(&self) -> &'static str;

    /// Solves `problem`. Never panics on valid problems; uncoverable rows give
    /// [`Status::Infeasible`].
    fn solve(&self, problem: &CoverProblem) -> CoverResult;
}

/// The set-cover solvers, by name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SolverKind {
    /// [`greedy::Greedy`]: Chvátal's greedy with redundancy removal.
    Greedy,
    /// [`lp_rounding::LpRounding`]: LP relaxation and rounding.
    Lpr,
    /// [`lagrangian::Lagrangian`]: Lagrangian relaxation, greedy and local search (the default).
    #[default]
    Lrg,
    /// [`exact::Exact`]: branch and bound to proven optimality (or the limits).
    Exact,
}

crate::choice!(SolverKind, "cover solver", {
    Greedy => "greedy" []: "Chvátal's greedy",
    Lpr => "lpr" []: "LP relaxation + rounding",
    Lrg => "lrg" []: "Lagrangian relaxation + greedy + local search",
    Exact => "exact" []: "Branch and bound",
});

impl SolverKind {
    /// The solver with `limits`.
    pub fn solver(self, limits: Limits) -> Box<dyn CoverSolver + Send + Sync> {
        match self {
            SolverKind::Greedy => Box::new(greedy::Greedy),
            SolverKind::Lpr => Box::new(lp_rounding::LpRounding::new(limits)),
            SolverKind::Lrg => Box::new(lagrangian::Lagrangian::new(limits)),
            SolverKind::Exact => Box::new(exact::Exact::new(limits)),
        }
    }
}

/// Runs `solve` on the coverable part of `problem`, and marks the result infeasible (naming the
/// uncoverable rows) if there are any. Column indices are unchanged.
pub(crate) fn solve_coverable(
    problem: &CoverProblem,
    solve: impl FnOnce(&CoverProblem) -> CoverResult,
) -> CoverResult {
    let bad = problem.uncoverable_rows();
    if bad.is_empty() {
        return solve(problem);
    }
    let rows: Vec<usize> = (0..problem.n_rows).filter(|&i| !problem.row(i).is_empty()).collect();
    let cols: Vec<usize> = (0..problem.n_cols()).collect();
    let sub = problem.restrict(&rows, &cols);
    let mut r = solve(&sub);
    r.status = Status::Infeasible { rows: bad };
    r
}

/// Removes redundant columns from a cover: repeatedly drops the most expensive column whose rows
/// are all covered by others (ties: the larger index). Keeps `columns` a cover.
pub(crate) fn remove_redundant(problem: &CoverProblem, columns: &mut Vec<usize>) {
    let mut count = vec![0u32; problem.n_rows];
    for &j in columns.iter() {
        for &i in problem.column(j) {
            count[i as usize] += 1;
        }
    }
    columns.sort_unstable_by(|&a, &b| problem.costs[b].total_cmp(&problem.costs[a]).then(b.cmp(&a)));
    columns.retain(|&j| {
        let col = problem.column(j);
        if col.iter().all(|&i| count[i as usize] >= 2) {
            for &i in col {
                count[i as usize] -= 1;
            }
            false
        } else {
            true
        }
    });
    columns.sort_unstable();
}

/// A dual-feasible bound by one pass of dual ascent: rows in order of fewest columns, each raised
/// by the smallest remaining slack of its columns. `O(nnz)`.
pub(crate) fn dual_ascent_bound(problem: &CoverProblem) -> f64 {
    let mut slack = problem.costs.clone();
    let mut order: Vec<usize> = (0..problem.n_rows).filter(|&i| !problem.row(i).is_empty()).collect();
    order.sort_by_key(|&i| problem.row(i).len());
    let mut total = 0.0;
    for i in order {
        let cols = problem.row(i);
        let d = cols.iter().map(|&j| slack[j as usize]).fold(f64::INFINITY, f64::min);
        if d > 0.0 {
            total += d;
            for &j in cols {
                slack[j as usize] -= d;
            }
        }
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builders_agree_and_transpose() {
        let a = CoverProblem::from_columns(3, &[vec![0, 2, 2], vec![1]], vec![2.0, 1.0]).unwrap();
        let b = CoverProblem::from_rows(&[vec![0], vec![1], vec![0]], vec![2.0, 1.0]).unwrap();
        assert_eq!(a, b);
        assert_eq!(a.column(0), &[0, 2]);
        assert_eq!(a.row(2), &[0]);
        assert_eq!(a.nnz(), 3);
        assert!(a.has_integral_costs());
        assert!(!a.is_unicost());
        assert!(a.with_unit_costs().is_unicost());
    }

    #[test]
    fn the_compressed_builder_is_the_list_builder() {
        let lists = [vec![3usize, 0, 3, 1], vec![], vec![2, 2], vec![4, 0]];
        let a = CoverProblem::from_columns(5, &lists, vec![1.0, 2.0, 3.0, 4.0]).unwrap();
        let starts = vec![0, 4, 4, 6, 8];
        let rows: Vec<u32> = lists.iter().flatten().map(|&i| i as u32).collect();
        let b = CoverProblem::from_compressed(5, starts, rows, vec![1.0, 2.0, 3.0, 4.0]).unwrap();
        assert_eq!(a, b);
        assert_eq!(b.column(0), &[0, 1, 3]);
        assert!(CoverProblem::from_compressed(5, vec![0, 2], vec![0, 5], vec![1.0]).is_err());
        assert!(CoverProblem::from_compressed(5, vec![0, 3], vec![0, 1], vec![1.0]).is_err());
        assert!(CoverProblem::from_compressed(5, vec![1, 2], vec![0, 1], vec![1.0]).is_err());
        assert!(CoverProblem::from_compressed(5, vec![0, 2, 1, 2], vec![0, 1], vec![1.0; 3]).is_err());
        assert!(CoverProblem::from_compressed(5, vec![0, 2], vec![0, 1], vec![1.0, 1.0]).is_err());
    }

    #[test]
    fn builders_reject_bad_input() {
        assert!(CoverProblem::from_columns(2, &[vec![0, 2]], vec![1.0]).is_err());
        assert!(CoverProblem::from_columns(2, &[vec![0]], vec![1.0, 2.0]).is_err());
        assert!(CoverProblem::from_columns(2, &[vec![0]], vec![-1.0]).is_err());
        assert!(CoverProblem::from_columns(2, &[vec![0]], vec![f64::NAN]).is_err());
        assert!(CoverProblem::from_rows(&[vec![3]], vec![1.0]).is_err());
    }

    #[test]
    fn redundant_columns_go_most_expensive_first() {
        let p = CoverProblem::from_columns(2, &[vec![0, 1], vec![0], vec![1]], vec![3.0, 1.0, 1.0]).unwrap();
        let mut c = vec![0, 1, 2];
        remove_redundant(&p, &mut c);
        assert_eq!(c, vec![1, 2]);
    }

    #[test]
    fn limits_reject_bad_values() {
        assert!(Limits::default().with_time_limit_s(0.0).is_err());
        assert!(Limits::default().with_time_limit_s(f64::NAN).is_err());
        assert!(Limits::default().with_iteration_limit(0).is_err());
        assert!(Limits::default().with_relative_gap(1.0).is_err());
        assert!(Limits::default().with_work_limit(0).is_err());
    }

    /// A random unit-cost problem: `m` rows, `n` columns, each row in 2–6 random columns.
    fn random_unicost(m: usize, n: usize, seed: u64) -> CoverProblem {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let rows: Vec<Vec<usize>> =
            (0..m).map(|_| (0..rng.random_range(2..=6)).map(|_| rng.random_range(0..n)).collect()).collect();
        CoverProblem::from_rows(&rows, vec![1.0; n]).unwrap()
    }

    #[test]
    fn a_work_budget_bounds_the_steps_and_decides_the_answer() {
        for seed in 0..6 {
            let p = random_unicost(300, 120, seed);
            let work = 40 * p.nnz() as u64;
            let limits = Limits::default().with_time_limit_s(1e6).unwrap().with_work_limit(work).unwrap();
            assert_eq!(limits.iterations_for(&p), 40);
            assert!(limits.search_steps_for(&p, u64::MAX) <= work);
            let solver = SolverKind::Lrg.solver(limits);
            let (a, b) = (solver.solve(&p), solver.solve(&p));
            assert!(p.is_cover(&a.columns), "seed {seed}");
            assert_eq!(a.columns, b.columns, "seed {seed}");
            assert!(a.iterations <= 40, "seed {seed}: {} iterations", a.iterations);
            // Without one, the iterations are the time limit's and the schedule's.
            assert_eq!(Limits::default().iterations_for(&p), u64::MAX);
        }
    }

    #[test]
    fn the_search_from_a_cover_covers_improves_and_bounds_soundly() {
        for seed in 0..8 {
            let p = random_unicost(60, 30, 100 + seed);
            let exact = SolverKind::Exact.solver(Limits::default()).solve(&p);
            assert_eq!(exact.status, Status::Optimal, "seed {seed}");
            let limits = Limits::default().with_work_limit(1_000_000).unwrap().with_seed(seed);
            // From nothing, from a partial cover and from a redundant one.
            let mut start_full: Vec<usize> = (0..p.n_cols()).collect();
            for start in [vec![], vec![0, 1, 2], std::mem::take(&mut start_full)] {
                let from = FromCover { start: start.clone(), limits };
                let r = from.solve(&p);
                assert!(p.is_cover(&r.columns), "seed {seed} start {start:?}");
                let mut greedy = greedy::greedy_cover_from(&p, p.costs(), &start);
                remove_redundant(&p, &mut greedy);
                assert!(r.cost <= p.cover_cost(&greedy) + 1e-9, "seed {seed}: worse than its start");
                assert!(r.cost >= exact.cost - 1e-9);
                assert!(r.lower_bound <= exact.cost + 1e-9);
                assert_eq!(r.columns, from.solve(&p).columns, "seed {seed}: not deterministic");
            }
            let lb = lagrangian::lagrangian_bound(&p, &limits, exact.cost);
            assert!(lb <= exact.cost + 1e-9, "seed {seed}: bound {lb} above the optimum {}", exact.cost);
            assert!(
                lb >= dual_ascent_bound(&p).min(exact.cost) - 1.0,
                "seed {seed}: bound {lb} far too weak"
            );
        }
    }
}
