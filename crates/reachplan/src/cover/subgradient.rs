//! Subgradient optimisation of the Lagrangian dual of set cover, shared by `lrg`, `lpr` and
//! `exact`.
//!
//! Relaxing the covering rows with multipliers `u ≥ 0` gives
//! `L(u) = Σ_i u_i + Σ_j min(0, c̃_j)`, `c̃_j = c_j − Σ_{i ∈ j} u_i`: a lower bound on the optimum
//! for every `u`, whose maximum equals the LP optimum. The step is Held–Karp's,
//! `u ← max(0, u + λ (UB − L) s / ‖s‖²)` with `s_i = 1 − Σ_{j ∈ J_i, c̃_j < 0} 1`, and `λ` is halved
//! or raised by half after every 20 iterations when `L` oscillated by more than 1 % or less than
//! 0.1 % (Caprara, Fischetti, Toth 1999). On large problems it works on a core of promising
//! columns, re-priced from the multipliers every few iterations, and only the priced values
//! (over all columns) are taken as bounds.

use super::{CoverProblem, Deadline};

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
        let m = p.n_rows();
        let mut take = vec![false; p.n_cols()];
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
            let k = buf.len().min(5);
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

/// Runs subgradient optimisation on `p` from `u0`. `ub` is the target (an upper bound on the
/// optimum of `p`, or anything above the bound). `observe` is called after every iteration with
/// the core, the iteration's multipliers and its index; it may return a better `ub`.
pub(crate) fn optimize(
    p: &CoverProblem,
    u0: &[f64],
    mut ub: f64,
    opt: &SgOptions,
    deadline: &Deadline,
    mut observe: impl FnMut(&Core, &[f64], u64) -> Option<f64>,
) -> SgResult {
    let m = p.n_rows();
    let mut u = u0.to_vec();
    let mut rc_full = Vec::with_capacity(p.n_cols());
    let use_core = p.nnz() > opt.core_nnz;
    let mut best_lb = lagrangian(p, &u, &mut rc_full);
    let mut best_u = u.clone();
    let mut core = if use_core { Core::priced(p, &rc_full) } else { Core::whole(p) };
    let mut lambda = opt.lambda;
    let mut window_max = f64::NEG_INFINITY;
    let mut window_min = f64::INFINITY;
    let mut s = vec![0.0f64; m];
    let mut rc: Vec<f64> = Vec::new();
    let mut stall_ref = best_lb;
    let mut stall_at = 0u64;
    let mut next_price = 10u64;
    let mut iters = 0u64;
    while iters < opt.max_iter {
        if iters % 16 == 0 && deadline.passed() {
            break;
        }
        iters += 1;
        // L(u) on the core.
        let q = &core.problem;
        let l = lagrangian(q, &u, &mut rc);
        if !use_core && l > best_lb {
            best_lb = l;
            best_u.copy_from_slice(&u);
        }
        window_max = window_max.max(l);
        window_min = window_min.min(l);
        if iters % 20 == 0 {
            let spread = (window_max - window_min) / window_max.abs().max(1e-9);
            if spread > 0.01 {
                lambda /= 2.0;
            } else if spread < 0.001 {
                lambda *= 1.5;
            }
            window_max = f64::NEG_INFINITY;
            window_min = f64::INFINITY;
        }
        if let Some(new_ub) = observe(&core, &u, iters) {
            ub = ub.min(new_ub);
        }
        if p.round_bound(best_lb) >= ub - 1e-9 {
            break;
        }
        // Subgradient.
        s.iter_mut().for_each(|v| *v = 1.0);
        for (j, &r) in rc.iter().enumerate() {
            if r < 0.0 {
                for &i in q.column(j) {
                    s[i as usize] -= 1.0;
                }
            }
        }
        let mut norm = 0.0;
        for i in 0..m {
            if u[i] <= 0.0 && s[i] < 0.0 {
                s[i] = 0.0;
            }
            norm += s[i] * s[i];
        }
        if norm == 0.0 {
            // u is optimal for the core: its L is the core's LP optimum.
            if !use_core {
                break;
            }
            next_price = iters;
        } else {
            let target = ub.max(l + 1e-3 * l.abs().max(1.0));
            let t = lambda * (target - l) / norm;
            for i in 0..m {
                u[i] = (u[i] + t * s[i]).max(0.0);
            }
        }
        if use_core && iters >= next_price {
            let lf = lagrangian(p, &u, &mut rc_full);
            if lf > best_lb {
                best_lb = lf;
                best_u.copy_from_slice(&u);
            }
            core = Core::priced(p, &rc_full);
            next_price = iters + if iters < 100 { 10 } else { 50 };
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
        let lf = lagrangian(p, &u, &mut rc_full);
        if lf > best_lb {
            best_lb = lf;
            best_u.copy_from_slice(&u);
        }
    }
    SgResult { u: best_u, lb: best_lb, lambda, iters }
}
