//! `exact`: depth-first branch-and-bound on Lagrangian bounds with reduced-cost fixing.
//!
//! The incumbent and the root multipliers come from `lrg`. At every node (some columns fixed to
//! 1, some removed) the residual problem is built, the multipliers of the parent are improved by a
//! short subgradient run, and the node is pruned when its bound (rounded up for integral costs)
//! reaches the incumbent. Otherwise reduced-cost fixing removes every column `j` with
//! `L + c̃_j` above the best improving value and fixes to 1 every column with `L − c̃_j` above it,
//! a Lagrangian greedy tries to improve the incumbent, and the node branches on the column of
//! smallest reduced cost in the row with the fewest columns (`x_j = 1` first, then `x_j = 0`).
//! When a limit stops the search, the bound is the smallest bound of the open nodes.
//! `iteration_limit` counts nodes.

use std::time::Instant;

use super::lagrangian::{Lagrangian, lagr_greedy};
use super::subgradient::{self, SgOptions};
use super::{CoverProblem, CoverResult, CoverSolver, Limits, Status, gap, remove_redundant, solve_coverable};
use crate::deadline::Deadline;

/// Branch-and-bound (`exact`).
#[derive(Debug, Clone, Copy)]
pub struct Exact {
    limits: Limits,
    node_iterations: u64,
}

impl Default for Exact {
    fn default() -> Self {
        Self::new(Limits { time_limit_s: 60.0, ..Limits::default() })
    }
}

impl Exact {
    /// With the given limits.
    pub fn new(limits: Limits) -> Self {
        Self { limits, node_iterations: 150 }
    }

    /// Subgradient iterations per node (default 150).
    pub fn with_node_iterations(mut self, n: u64) -> Self {
        self.node_iterations = n.max(1);
        self
    }
}

impl CoverSolver for Exact {
    fn name(&self) -> &'static str {
        "exact"
    }

    fn solve(&self, problem: &CoverProblem) -> CoverResult {
        let start = Instant::now();
        solve_coverable(problem, |p| {
            let (cols, lb, nodes, status) = branch_and_bound(p, self, start);
            CoverResult::new(p, cols, lb, nodes, start, status)
        })
    }
}

struct Node {
    /// Columns fixed to 1 (problem indices).
    chosen: Vec<usize>,
    /// Free columns.
    free: Vec<usize>,
    /// Warm-start multipliers, one per row of the problem.
    u: Vec<f64>,
    /// The parent's bound (valid for this node).
    lb: f64,
}

fn branch_and_bound(p: &CoverProblem, solver: &Exact, start: Instant) -> (Vec<usize>, f64, u64, Status) {
    let limits = solver.limits;
    let deadline = Deadline::after(start, limits.time_limit_s);
    // Incumbent and root multipliers from lrg, with a quarter of the time.
    let lrg_limits = Limits {
        time_limit_s: (limits.time_limit_s * 0.25).min(2.0),
        iteration_limit: u64::MAX,
        relative_gap: 0.0,
        seed: limits.seed,
        work_limit: limits.work_limit,
    };
    let heur = super::lagrangian::run(p, &Lagrangian::new(lrg_limits).with_restarts(0), start);
    let mut best = heur.cols;
    let mut best_cost = p.cover_cost(&best);
    let delta = if p.has_integral_costs() { 1.0 - 1e-6 } else { 1e-9 };
    let mut stack =
        vec![Node { chosen: Vec::new(), free: (0..p.n_cols()).collect(), u: heur.u, lb: heur.lb }];
    let mut nodes = 0u64;
    let mut status = Status::Optimal;
    let mut open_lb = f64::INFINITY;
    while let Some(node) = stack.pop() {
        if node.lb > best_cost - delta {
            continue;
        }
        if nodes >= limits.iteration_limit || deadline.passed() {
            status = if nodes >= limits.iteration_limit { Status::IterationLimit } else { Status::TimeLimit };
            open_lb = stack.iter().map(|n| n.lb).fold(node.lb, f64::min);
            break;
        }
        if limits.relative_gap > 0.0 && nodes.is_multiple_of(64) {
            let lb = stack.iter().map(|n| n.lb).fold(node.lb, f64::min);
            if gap(best_cost, p.round_bound(lb)) <= limits.relative_gap {
                status = Status::GapReached;
                open_lb = lb;
                break;
            }
        }
        nodes += 1;
        let root = nodes == 1;
        let Node { mut chosen, mut free, mut u, lb: _ } = node;
        // Repeat bounding and fixing while fixing changes the node.
        let mut rounds = 0;
        loop {
            rounds += 1;
            let fixed_cost = p.cover_cost(&chosen);
            let mut covered = vec![false; p.n_rows()];
            for &j in &chosen {
                for &i in p.column(j) {
                    covered[i as usize] = true;
                }
            }
            let rows: Vec<usize> = (0..p.n_rows()).filter(|&i| !covered[i]).collect();
            if rows.is_empty() {
                if fixed_cost < best_cost - 1e-9 {
                    best_cost = fixed_cost;
                    best = chosen.clone();
                }
                break;
            }
            free.retain(|&j| p.column(j).iter().any(|&i| !covered[i as usize]));
            let r = p.restrict(&rows, &free);
            if (0..r.n_rows()).any(|i| r.row(i).is_empty()) {
                break;
            }
            let u_r: Vec<f64> = rows.iter().map(|&i| u[i]).collect();
            let want = if root { 3000 } else { solver.node_iterations };
            let opts = SgOptions {
                max_iter: want,
                stall_iter: if root { 300 } else { 60 },
                lambda: if root { 0.1 } else { 0.02 },
                core_nnz: usize::MAX,
                ..SgOptions::default()
            };
            let sg =
                subgradient::optimize(&r, &u_r, best_cost - fixed_cost, &opts, &deadline, |_, _, _| None);
            for (k, &i) in rows.iter().enumerate() {
                u[i] = sg.u[k];
            }
            let node_lb = fixed_cost + sg.lb;
            if node_lb > best_cost - delta {
                break;
            }
            // Primal heuristic.
            let mut cand: Vec<usize> = lagr_greedy(&r, &sg.u).into_iter().map(|k| free[k]).collect();
            cand.extend_from_slice(&chosen);
            remove_redundant(p, &mut cand);
            let c = p.cover_cost(&cand);
            if c < best_cost - 1e-9 {
                best_cost = c;
                best = cand;
                if node_lb > best_cost - delta {
                    break;
                }
            }
            // Reduced-cost fixing.
            let mut rc = Vec::new();
            let l = subgradient::lagrangian(&r, &sg.u, &mut rc);
            let room = best_cost - delta - fixed_cost - l;
            let mut changed = false;
            let mut keep = Vec::with_capacity(free.len());
            for (k, &j) in free.iter().enumerate() {
                if rc[k] > room {
                    changed = true;
                } else if -rc[k] > room {
                    chosen.push(j);
                    changed = true;
                } else {
                    keep.push(j);
                }
            }
            free = keep;
            if changed && rounds < 4 {
                continue;
            }
            if changed {
                // Re-evaluate once more with the reduced sets next time around: push back.
                stack.push(Node { chosen, free, u, lb: node_lb });
                break;
            }
            // Branch: the row with the fewest columns, its column of least reduced cost.
            let i = (0..r.n_rows()).min_by_key(|&i| (r.row(i).len(), i)).unwrap();
            let k = r
                .row(i)
                .iter()
                .map(|&k| k as usize)
                .min_by(|&a, &b| rc[a].total_cmp(&rc[b]).then(a.cmp(&b)))
                .unwrap();
            let j = free[k];
            let without: Vec<usize> = free.iter().copied().filter(|&c| c != j).collect();
            stack.push(Node { chosen: chosen.clone(), free: without, u: u.clone(), lb: node_lb });
            let mut with = chosen;
            with.push(j);
            stack.push(Node { chosen: with, free: free.clone(), u, lb: node_lb });
            break;
        }
    }
    let lb = if status == Status::Optimal { best_cost } else { open_lb.min(best_cost) };
    let status = if status != Status::Optimal && gap(best_cost, p.round_bound(lb)) <= limits.relative_gap {
        Status::GapReached
    } else {
        status
    };
    (best, lb, nodes, status)
}
