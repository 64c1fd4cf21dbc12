//! Subgradient optimisation of the Lagrangian dual of set cover, shared by `lrg` and `exact`.
//!
//! Relaxing the covering rows with multipliers `u ≥ 0` gives
//! `L(u) = Σ_i u_i + Σ_j min(0, c̃_j)`, `c̃_j = c_j − Σ_{i ∈ j} u_i`: a lower bound on the optimum
//! for every `u`, whose maximum equals the LP optimum. The method is the volume algorithm
//! (Barahona and Anbil 2000): a Held–Karp step `u = max(0, ū + λ (UB − L(ū)) v / ‖v‖²)` from the
//! best point `ū` along `v = 1 − A x̄`, the violation of the exponentially averaged Lagrangian
//! solutions `x̄` (weight 0.1), `ū` moving only when `L` improves; `λ` grows by 10 % on an
//! improvement and shrinks by a third after 20 steps without one. (Plain subgradient steps with
//! CFT's oscillation rule stalled at L ≈ 33 on scpnrh1 after 1500 steps; this reaches 48.0 of the
//! LP's 48.12.) On large problems it works on a core of promising columns, re-priced from the
//! multipliers every 10, later 50, iterations; only priced values (over all columns) are bounds.

use super::CoverProblem;
use crate::deadline::Deadline;

/// Reduced costs under `u` into `rc`, returning `L(u)` over all columns.
pub(crate) fn lagrangian(p: &CoverProblem, u: &[f64], rc: &mut Vec<f64>) -> f64 {
    rc.clear();
    let mut l: f64 = u.iter().sum();
    for j in 0..p.n_cols() {
        let r = p.cost(j) - p.column(j).iter().map(|&i| u[i as usize]).sum::<f64>();
        if r < 0.0 {
            l += r;
        }
        rc.push(r);
    }
    l
}

/// CFT's starting multipliers: `u_i = min_{j ∋ i} c_j / |I_j|`.
pub(crate) fn initial_multipliers(p: &CoverProblem) -> Vec<f64> {
    (0..p.n_rows())
        .map(|i| {
            p.row(i)
                .iter()
                .map(|&j| p.cost(j as usize) / p.column(j as usize).len() as f64)
                .fold(f64::INFINITY, f64::min)
        })
        .map(|v| if v.is_finite() { v } else { 0.0 })
        .collect()
}

/// Options of one subgradient run.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SgOptions {
    /// Starting step factor λ.
    pub lambda: f64,
    /// Most iterations.
    pub max_iter: u64,
    /// Stop when the best bound improved by less than `stall_tol` (relative) over this many
    /// iterations.
    pub stall_iter: u64,
    /// See `stall_iter`.
    pub stall_tol: f64,
    /// Use a core problem when the problem has more nonzeros than this.
    pub core_nnz: usize,
}

impl Default for SgOptions {
    fn default() -> Self {
        Self { lambda: 0.1, max_iter: 1000, stall_iter: 300, stall_tol: 1e-3, core_nnz: 120_000 }
    }
}

/// The outcome of a run.
#[derive(Debug, Clone)]
pub(crate) struct SgResult {
    /// Multipliers of the best bound.
    pub u: Vec<f64>,
    /// The best valid bound `L(u)` on the problem given.
    pub lb: f64,
    /// λ at the end.
    pub lambda: f64,
    /// Iterations done.
    pub iters: u64,
}

/// A core: a restriction to all rows and some columns, with the map back.
#[derive(Debug)]
pub(crate) struct Core {
    /// The restricted problem (rows unchanged).
    pub problem: CoverProblem,
    /// Core column → column of the full problem.
    pub cols: Vec<usize>,
}

impl Core {
    /// The whole problem as its own core.
    pub fn whole(p: &CoverProblem) -> Self {
        Self { problem: p.clone(), cols: (0..p.n_cols()).collect() }
    }

    /// CFT's core from reduced costs: columns with `c̃_j < 0.1` (at most `5m`, the smallest), and
    /// each row's 5 columns of smallest `c̃_j`.
    pub fn priced(p: &CoverProblem, rc: &[f64]) -> Self {
        Self::priced_with(p, rc, 5, &[])
    }

    /// As [`Core::priced`] with `per_row` columns per row, and the columns `extra` added.
    pub fn priced_with(p: &CoverProblem, rc: &[f64], per_row: usize, extra: &[usize]) -> Self {
        let m = p.n_rows();
        let mut take = vec![false; p.n_cols()];
        for &j in extra {
            take[j] = true;
        }
        let mut low: Vec<usize> = (0..p.n_cols()).filter(|&j| rc[j] < 0.1).collect();
        if low.len() > 5 * m {
            low.select_nth_unstable_by(5 * m, |&a, &b| rc[a].total_cmp(&rc[b]).then(a.cmp(&b)));
            low.truncate(5 * m);
        }
        for j in low {
            take[j] = true;
        }
        let mut buf: Vec<u32> = Vec::new();
        for i in 0..m {
            buf.clear();
            buf.extend_from_slice(p.row(i));
            let k = buf.len().min(per_row);
            if buf.len() > k {
                buf.select_nth_unstable_by(k, |&a, &b| {
                    rc[a as usize].total_cmp(&rc[b as usize]).then(a.cmp(&b))
                });
            }
            for &j in &buf[..k] {
                take[j as usize] = true;
            }
        }
        let cols: Vec<usize> = (0..p.n_cols()).filter(|&j| take[j]).collect();
        let rows: Vec<usize> = (0..m).collect();
        Self { problem: p.restrict(&rows, &cols), cols }
    }
}

/// Runs the volume variant of subgradient optimisation on `p` from `u0`. `ub` is the target (an
/// upper bound on the optimum of `p`, or anything above the bound). `observe` is called after
/// every iteration with the core, the iteration's trial multipliers and its index; it may return a
/// better `ub`.
pub(crate) fn optimize(
    p: &CoverProblem,
    u0: &[f64],
    mut ub: f64,
    opt: &SgOptions,
    deadline: &Deadline,
    mut observe: impl FnMut(&Core, &[f64], u64) -> Option<f64>,
) -> SgResult {
    let m = p.n_rows();
    let mut rc_full = Vec::with_capacity(p.n_cols());
    let use_core = p.nnz() > opt.core_nnz;
    // The centre ū, its core value z̄, and the best valid (priced) bound.
    let mut centre = u0.to_vec();
    let mut best_lb = lagrangian(p, &centre, &mut rc_full);
    let mut best_u = centre.clone();
    let mut core = if use_core { Core::priced(p, &rc_full) } else { Core::whole(p) };
    let mut rc: Vec<f64> = Vec::new();
    let mut z_bar = lagrangian(&core.problem, &centre, &mut rc);
    // The averaged primal point, indexed by columns of `p`.
    let mut x_bar: Vec<f64> = vec![0.0; p.n_cols()];
    for (k, &j) in core.cols.iter().enumerate() {
        x_bar[j] = if rc[k] < 0.0 { 1.0 } else { 0.0 };
    }
    let alpha = 0.1;
    let mut lambda = opt.lambda;
    let mut reds = 0u32;
    let mut v = vec![0.0f64; m];
    let mut u = vec![0.0f64; m];
    let mut stall_ref = best_lb;
    let mut stall_at = 0u64;
    let mut next_price = 10u64;
    let mut iters = 0u64;
    while iters < opt.max_iter {
        if iters.is_multiple_of(16) && deadline.passed() {
            break;
        }
        iters += 1;
        let q = &core.problem;
        // Direction: the violation of the averaged primal point.
        v.iter_mut().for_each(|e| *e = 1.0);
        for (k, &j) in core.cols.iter().enumerate() {
            let x = x_bar[j];
            if x > 0.0 {
                for &i in q.column(k) {
                    v[i as usize] -= x;
                }
            }
        }
        let mut norm = 0.0;
        for i in 0..m {
            if centre[i] <= 0.0 && v[i] < 0.0 {
                v[i] = 0.0;
            }
            norm += v[i] * v[i];
        }
        if norm < 1e-12 {
            // x̄ is feasible and ū nearly optimal for the core.
            if !use_core {
                break;
            }
            next_price = iters;
            u.copy_from_slice(&centre);
        } else {
            let target = ub.max(z_bar + 1e-3 * z_bar.abs().max(1.0));
            let t = lambda * (target - z_bar) / norm;
            for i in 0..m {
                u[i] = (centre[i] + t * v[i]).max(0.0);
            }
        }
        let z = lagrangian(q, &u, &mut rc);
        for (k, &j) in core.cols.iter().enumerate() {
            let x = if rc[k] < 0.0 { 1.0 } else { 0.0 };
            x_bar[j] = alpha * x + (1.0 - alpha) * x_bar[j];
        }
        if z > z_bar {
            centre.copy_from_slice(&u);
            z_bar = z;
            lambda = (lambda * 1.1).min(2.0);
            reds = 0;
            if !use_core && z > best_lb {
                best_lb = z;
                best_u.copy_from_slice(&u);
            }
        } else {
            reds += 1;
            if reds >= 20 {
                lambda = (lambda * 0.66).max(1e-6);
                reds = 0;
            }
        }
        if let Some(new_ub) = observe(&core, &u, iters) {
            ub = ub.min(new_ub);
        }
        if use_core && iters >= next_price {
            let lf = lagrangian(p, &centre, &mut rc_full);
            if lf > best_lb {
                best_lb = lf;
                best_u.copy_from_slice(&centre);
            }
            core = Core::priced(p, &rc_full);
            z_bar = lagrangian(&core.problem, &centre, &mut rc);
            next_price = iters + if iters < 100 { 10 } else { 50 };
        }
        if p.round_bound(best_lb) >= ub - 1e-9 {
            break;
        }
        if iters - stall_at >= opt.stall_iter {
            if best_lb - stall_ref <= opt.stall_tol * best_lb.abs().max(1e-9) {
                break;
            }
            stall_ref = best_lb;
            stall_at = iters;
        }
    }
    if use_core {
        let lf = lagrangian(p, &centre, &mut rc_full);
        if lf > best_lb {
            best_lb = lf;
            best_u.copy_from_slice(&centre);
        }
    }
    SgResult { u: best_u, lb: best_lb, lambda, iters }
}
