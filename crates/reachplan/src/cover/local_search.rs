//! Row-weighting local search (RWLS; Gao, Weise, Li 2015), generalised to weighted costs by
//! comparing scores per unit cost.
//!
//! Rows carry weights (initially 1). A column's score is the weight it would newly cover (outside
//! the solution) or, negated, the weight it alone covers (inside). While the solution covers every
//! row it is recorded and its least useful column dropped; otherwise one column leaves (best
//! score, not the one just added), a random uncovered row is picked, the best-scoring column of
//! that row whose neighbourhood changed since it left (configuration checking) enters, and every
//! uncovered row gains weight. Ties go to the column unchanged for longest. Deterministic for a
//! seed and a step count.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use std::time::Instant;

use super::{
    CoverProblem, CoverResult, CoverSolver, Limits, Status, dual_ascent_bound, remove_redundant,
    solve_coverable,
};
use crate::deadline::Deadline;

/// RWLS from a given start: the rows the start leaves uncovered are covered greedily, then RWLS
/// searches from that cover for the steps the limits' work budget allows (of
/// [`FromCover::STEPS`]; [`Limits::search_steps_for`]). Its bound is the dual-ascent one. It
/// serves a sequence of covers of problems that change a little, each started from the last.
#[derive(Debug, Clone)]
pub struct FromCover {
    /// The columns to start from (they need not cover; out-of-range ones are ignored).
    pub start: Vec<usize>,
    /// The limits (the time limit a safety net, the work budget the step count).
    pub limits: Limits,
}

impl FromCover {
    /// The most steps: the `lrg` local search's.
    pub const STEPS: u64 = 200_000;
}

impl CoverSolver for FromCover {
    fn name(&self) -> &'static str {
        "rwls"
    }

    fn solve(&self, problem: &CoverProblem) -> CoverResult {
        let t0 = Instant::now();
        solve_coverable(problem, |p| {
            let start: Vec<usize> = self.start.iter().copied().filter(|&j| j < p.n_cols()).collect();
            let mut cols = super::greedy::greedy_cover_from(p, p.costs(), &start);
            remove_redundant(p, &mut cols);
            let steps = self.limits.search_steps_for(p, Self::STEPS);
            let deadline = Deadline::after(t0, self.limits.time_limit_s);
            let cols = rwls(p, &cols, steps, self.limits.seed, &deadline);
            CoverResult::new(p, cols, dual_ascent_bound(p), steps, t0, Status::Completed)
        })
    }
}

struct State<'a> {
    p: &'a CoverProblem,
    in_sol: Vec<bool>,
    count: Vec<u32>,
    weight: Vec<f64>,
    score: Vec<f64>,
    stamp: Vec<u64>,
    conf: Vec<bool>,
    sol: Vec<usize>,
    cost: f64,
    uncovered: Vec<usize>,
    pos: Vec<usize>,
}

const NONE: usize = usize::MAX;

impl<'a> State<'a> {
    fn new(p: &'a CoverProblem) -> Self {
        let m = p.n_rows();
        let n = p.n_cols();
        let mut s = Self {
            p,
            in_sol: vec![false; n],
            count: vec![0; m],
            weight: vec![1.0; m],
            score: (0..n).map(|j| p.column(j).len() as f64).collect(),
            stamp: vec![0; n],
            conf: vec![true; n],
            sol: Vec::new(),
            cost: 0.0,
            uncovered: (0..m).collect(),
            pos: (0..m).collect(),
        };
        s.pos.iter_mut().enumerate().for_each(|(i, v)| *v = i);
        s
    }

    fn cover_row(&mut self, i: usize) {
        let k = self.pos[i];
        let last = *self.uncovered.last().unwrap();
        self.uncovered.swap_remove(k);
        if last != i {
            self.pos[last] = k;
        }
        self.pos[i] = NONE;
    }

    fn uncover_row(&mut self, i: usize) {
        self.pos[i] = self.uncovered.len();
        self.uncovered.push(i);
    }

    fn add(&mut self, j: usize, step: u64) {
        let p = self.p;
        self.in_sol[j] = true;
        self.sol.push(j);
        self.cost += p.cost(j);
        self.score[j] = -self.score[j];
        self.stamp[j] = step;
        for &i in p.column(j) {
            let i = i as usize;
            self.count[i] += 1;
            let w = self.weight[i];
            if self.count[i] == 1 {
                self.cover_row(i);
                for &l in p.row(i) {
                    let l = l as usize;
                    if l != j {
                        self.score[l] -= w;
                        self.conf[l] = true;
                    }
                }
            } else if self.count[i] == 2 {
                for &l in p.row(i) {
                    let l = l as usize;
                    if l != j && self.in_sol[l] {
                        self.score[l] += w;
                        break;
                    }
                }
            }
        }
    }

    fn remove(&mut self, j: usize, step: u64) {
        let p = self.p;
        self.in_sol[j] = false;
        let k = self.sol.iter().position(|&c| c == j).unwrap();
        self.sol.swap_remove(k);
        self.cost -= p.cost(j);
        self.score[j] = -self.score[j];
        self.stamp[j] = step;
        self.conf[j] = false;
        for &i in p.column(j) {
            let i = i as usize;
            self.count[i] -= 1;
            let w = self.weight[i];
            if self.count[i] == 0 {
                self.uncover_row(i);
                for &l in p.row(i) {
                    let l = l as usize;
                    if l != j {
                        self.score[l] += w;
                        self.conf[l] = true;
                    }
                }
            } else if self.count[i] == 1 {
                for &l in p.row(i) {
                    let l = l as usize;
                    if self.in_sol[l] {
                        self.score[l] -= w;
                        break;
                    }
                }
            }
        }
    }

    /// The column of the solution with the best (least negative) score per cost, not `tabu`.
    fn best_to_remove(&self, tabu: usize) -> Option<usize> {
        let mut best: Option<(f64, u64, usize)> = None;
        for &j in &self.sol {
            if j == tabu {
                continue;
            }
            let s = self.score[j] / self.p.cost(j).max(1e-9);
            let better = match best {
                None => true,
                Some((bs, bt, _)) => s > bs || (s == bs && self.stamp[j] < bt),
            };
            if better {
                best = Some((s, self.stamp[j], j));
            }
        }
        best.map(|b| b.2)
    }
}

/// The work of one RWLS step on `p`, in nonzeros visited: a column's rows and their columns,
/// `nnz/n · nnz/m` on average (at least 1).
pub(crate) fn step_cost(p: &CoverProblem) -> u64 {
    let nnz = p.nnz() as f64;
    ((nnz / p.n_cols().max(1) as f64) * (nnz / p.n_rows().max(1) as f64)).ceil().max(1.0) as u64
}

/// Runs RWLS for `steps` steps from the cover `start`; returns the best cover seen (redundant
/// columns removed). `p` must be coverable.
pub(crate) fn rwls(
    p: &CoverProblem,
    start: &[usize],
    steps: u64,
    seed: u64,
    deadline: &Deadline,
) -> Vec<usize> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut s = State::new(p);
    for &j in start {
        if !s.in_sol[j] {
            s.add(j, 0);
        }
    }
    let mut best = start.to_vec();
    remove_redundant(p, &mut best);
    let mut best_cost = p.cover_cost(&best);
    // Drop redundant columns of the start.
    while let Some(j) = s.sol.iter().copied().find(|&j| s.score[j] == 0.0) {
        s.remove(j, 0);
    }
    let mut tabu = NONE;
    for step in 1..=steps {
        if step.is_multiple_of(512) && deadline.passed() {
            break;
        }
        while s.uncovered.is_empty() {
            if s.cost < best_cost - 1e-9 {
                best_cost = s.cost;
                best = s.sol.clone();
            }
            let Some(j) = s.best_to_remove(NONE) else { break };
            s.remove(j, step);
        }
        if s.uncovered.is_empty() {
            break;
        }
        // Weighted: drop columns until the solution is cheaper than the best by a margin.
        if let Some(j) = s.best_to_remove(tabu) {
            s.remove(j, step);
        }
        while s.cost >= best_cost - 1e-9 {
            match s.best_to_remove(tabu) {
                Some(j) => s.remove(j, step),
                None => break,
            }
        }
        let i = s.uncovered[rng.random_range(0..s.uncovered.len())];
        let mut pick: Option<(f64, u64, usize)> = None;
        for &l in p.row(i) {
            let l = l as usize;
            if !s.conf[l] {
                continue;
            }
            let sc = s.score[l] / p.cost(l).max(1e-9);
            let better = match pick {
                None => true,
                Some((bs, bt, _)) => sc > bs || (sc == bs && s.stamp[l] < bt),
            };
            if better {
                pick = Some((sc, s.stamp[l], l));
            }
        }
        let j = match pick {
            Some(x) => x.2,
            None => p.row(i)[rng.random_range(0..p.row(i).len())] as usize,
        };
        s.add(j, step);
        tabu = j;
        for k in 0..s.uncovered.len() {
            let i = s.uncovered[k];
            s.weight[i] += 1.0;
            for &l in p.row(i) {
                s.score[l as usize] += 1.0;
            }
        }
    }
    if s.uncovered.is_empty() && s.cost < best_cost - 1e-9 {
        best = s.sol.clone();
    }
    remove_redundant(p, &mut best);
    best
}
