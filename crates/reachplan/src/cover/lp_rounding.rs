//! `lpr`: LP relaxation, deterministic rounding and redundancy removal (the paper's LPr).
//!
//! The LP `min cᵀx, Ax ≥ 1, 0 ≤ x ≤ 1` is solved approximately by the volume algorithm (Barahona
//! and Anbil 2000): subgradient steps on the Lagrangian dual whose direction is the violation of
//! an exponentially averaged primal point `x̄`; `x̄` converges to a near-optimal LP solution and
//! the dual value is a valid bound. (The pure-Rust simplex of `good_lp` + `microlp` solves the
//! weighted LPs exactly in 0.003 s (scp41) to 0.66 s (scpnrh1), but takes 29 s and 45 s on the
//! unit-cost scpnrg1 and scpnrh1, where the volume algorithm needs 0.2–0.6 s; its rounded bound
//! matched the rounded LP optimum on the instances compared.) Rounding keeps every
//! column with `x̄_j ≥ 1/f`, `f` = the most columns covering one row (Hochbaum's f-approximation
//! for an exact LP optimum), covers any row the approximate `x̄` leaves open with the column of
//! largest `x̄`, then removes redundant columns. `O(iterations × nnz)`.

use std::time::Instant;

use super::subgradient::{initial_multipliers, lagrangian};
use super::{CoverProblem, CoverResult, CoverSolver, Limits, Status, remove_redundant, solve_coverable};
use crate::deadline::Deadline;

/// LP rounding (`lpr`).
#[derive(Debug, Clone, Copy)]
pub struct LpRounding {
    limits: Limits,
    iterations: u64,
}

impl Default for LpRounding {
    fn default() -> Self {
        Self::new(Limits::default())
    }
}

impl LpRounding {
    /// With the given limits and 1000 volume iterations.
    pub fn new(limits: Limits) -> Self {
        Self { limits, iterations: 1000 }
    }

    /// Volume-algorithm iterations (default 1000; also capped by the iteration limit).
    pub fn with_iterations(mut self, n: u64) -> Self {
        self.iterations = n.max(1);
        self
    }
}

impl CoverSolver for LpRounding {
    fn name(&self) -> &'static str {
        "lpr"
    }

    fn solve(&self, problem: &CoverProblem) -> CoverResult {
        let start = Instant::now();
        solve_coverable(problem, |p| {
            let deadline = Deadline::after(start, self.limits.time_limit_s);
            let max_iter = self.iterations.min(self.limits.iteration_limit);
            let (x, lb, iters, stopped) = volume(p, max_iter, &deadline);
            let f = p.max_row_degree().max(1) as f64;
            let mut cols: Vec<usize> = (0..p.n_cols()).filter(|&j| x[j] >= 1.0 / f - 1e-9).collect();
            let mut covered = vec![false; p.n_rows()];
            for &j in &cols {
                for &i in p.column(j) {
                    covered[i as usize] = true;
                }
            }
            for i in 0..p.n_rows() {
                if !covered[i] {
                    let j = p
                        .row(i)
                        .iter()
                        .copied()
                        .max_by(|&a, &b| x[a as usize].total_cmp(&x[b as usize]).then(b.cmp(&a)));
                    if let Some(j) = j {
                        cols.push(j as usize);
                        for &r in p.column(j as usize) {
                            covered[r as usize] = true;
                        }
                    }
                }
            }
            remove_redundant(p, &mut cols);
            let status = if stopped { Status::TimeLimit } else { Status::Completed };
            CoverResult::new(p, cols, lb, iters, start, status)
        })
    }
}

/// The volume algorithm: returns (x̄, best bound, iterations, stopped by the deadline).
pub(crate) fn volume(p: &CoverProblem, max_iter: u64, deadline: &Deadline) -> (Vec<f64>, f64, u64, bool) {
    let m = p.n_rows();
    let n = p.n_cols();
    let mut u_bar = initial_multipliers(p);
    let mut rc = Vec::with_capacity(n);
    let mut z_bar = lagrangian(p, &u_bar, &mut rc);
    let mut x: Vec<f64> = rc.iter().map(|&r| if r < 0.0 { 1.0 } else { 0.0 }).collect();
    // An upper bound for the step: the all-columns-by-cheapest-per-row cover cost.
    let ub: f64 = {
        let mut c: Vec<usize> = (0..m)
            .filter_map(|i| {
                p.row(i).iter().copied().min_by(|&a, &b| p.cost(a as usize).total_cmp(&p.cost(b as usize)))
            })
            .map(|j| j as usize)
            .collect();
        c.sort_unstable();
        c.dedup();
        p.cover_cost(&c)
    };
    let mut lambda = 0.1;
    let alpha = 0.1;
    let mut v = vec![0.0; m];
    let mut u = vec![0.0; m];
    let mut iters = 0;
    let mut stopped = false;
    let mut non_improving = 0;
    while iters < max_iter {
        if iters.is_multiple_of(16) && deadline.passed() {
            stopped = true;
            break;
        }
        iters += 1;
        v.iter_mut().for_each(|e| *e = 1.0);
        for (j, &xj) in x.iter().enumerate() {
            if xj > 0.0 {
                for &i in p.column(j) {
                    v[i as usize] -= xj;
                }
            }
        }
        let mut norm = 0.0;
        for i in 0..m {
            if u_bar[i] <= 0.0 && v[i] < 0.0 {
                v[i] = 0.0;
            }
            norm += v[i] * v[i];
        }
        if norm < 1e-12 {
            break;
        }
        let target = ub.max(z_bar * 1.001 + 1e-6);
        let t = lambda * (target - z_bar) / norm;
        for i in 0..m {
            u[i] = (u_bar[i] + t * v[i]).max(0.0);
        }
        let z = lagrangian(p, &u, &mut rc);
        for j in 0..n {
            let xt = if rc[j] < 0.0 { 1.0 } else { 0.0 };
            x[j] = alpha * xt + (1.0 - alpha) * x[j];
        }
        if z > z_bar {
            u_bar.copy_from_slice(&u);
            z_bar = z;
            non_improving = 0;
            lambda = (lambda * 1.1).min(2.0);
        } else {
            non_improving += 1;
            if non_improving >= 20 {
                lambda = (lambda * 0.66).max(1e-5);
                non_improving = 0;
            }
        }
    }
    (x, z_bar, iters, stopped)
}
