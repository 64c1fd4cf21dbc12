//! `lrg`: Lagrangian relaxation, subgradient optimisation and Lagrangian-cost greedy, with
//! Caprara–Fischetti–Toth column fixing and refinement, a priced core on large problems, and a
//! row-weighting local search for unit costs.
//!
//! The schedule:
//! 1. a greedy cover; then subgradient optimisation of the multipliers (volume variant, see
//!    `subgradient`) from `u_i = min_{j ∋ i} c_j/|I_j|` on the whole problem, or on a core of
//!    promising columns re-priced from the multipliers when it has more than 120 000 nonzeros,
//!    with a Lagrangian-cost greedy every 10 iterations. The best `L(u*)` priced over all columns
//!    is the lower bound.
//! 2. On large problems the rest works on a core priced from `u*` (each row's 10 columns of least
//!    reduced cost, every column with `c̃_j < 0.1`, and the incumbent's columns): a cover of the core
//!    covers the problem.
//! 3. CFT's three phases on the residual problem until it is empty: subgradient phase, heuristic
//!    phase (120 more steps, a Lagrangian-cost greedy every 3–6 of them), then fixing the columns
//!    of negative reduced cost with disjoint rows and the `max(1, m/200)` columns the greedy picks
//!    first under the best multipliers.
//! 4. Refinement: fix the columns of the best cover with the smallest
//!    `δ_j = max(c̃_j, 0) + Σ_{i ∈ I_j} u*_i (q_i − 1)/q_i` (`q_i` = how often the cover covers row
//!    `i`) until they cover a fraction `π` of the rows, `π = 0, 0.3, 0.33, …, 1` (×1.1), and redo
//!    3 on the rest; then restart from multipliers perturbed by ±10 % ([`Lagrangian::with_restarts`]).
//! 5. Two streams, one per core (rayon): for weighted costs, refinement from `u*` and from
//!    perturbed `u*`; for unit costs, refinement on one core and a row-weighting local search
//!    (RWLS, Gao et al. 2015) from the greedy cover on the other, from the start, then RWLS again
//!    from the best cover while time remains.
//! 6. A bound phase, where the root phase priced a core: subgradient optimisation from `u*` over
//!    every column, while time and iterations remain (at most 3000 steps). It runs after every
//!    cover has been found, so it changes no cover, only the bound: weighted scpnrf1–5 6–9 →
//!    8–10, the LP optimum rounded up on each.
//!
//! Every cover found has its redundant columns removed. The greedy scores a column by
//! `γ_j / μ_j` if `γ_j > 0` and `γ_j μ_j` otherwise, `γ_j = c_j − Σ u_i` over its `μ_j` still
//! uncovered rows. The bound is rounded up for integral costs. The schedule is fixed by the seed
//! and iteration counts, so the answer is deterministic unless the time limit (default 2 s)
//! stops it. Measured on OR-Library (2 shared cores): mean gap to best known 0.09–0.14 %
//! weighted (0.8–1.1 s mean; 1.0 s with the bound phase), 1.6–1.8 % unit cost (1.6–1.8 s
//! mean; 1.7–2.0 % before the root phase priced every column for unit costs) over the 65
//! instances.

use std::collections::BinaryHeap;
use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::greedy::Entry;
use super::subgradient::{self, Core, SgOptions};
use super::{
    CoverProblem, CoverResult, CoverSolver, Limits, Status, gap, local_search, remove_redundant,
    solve_coverable,
};
use crate::deadline::Deadline;

/// The Lagrangian heuristic (`lrg`).
#[derive(Debug, Clone, Copy)]
pub struct Lagrangian {
    limits: Limits,
    restarts: u32,
    local_search_steps: u64,
}

impl Default for Lagrangian {
    fn default() -> Self {
        Self::new(Limits { time_limit_s: 2.0, ..Limits::default() })
    }
}

impl Lagrangian {
    /// With the given limits and default schedule (2 restarts, local search on).
    pub fn new(limits: Limits) -> Self {
        Self { limits, restarts: 2, local_search_steps: 200_000 }
    }

    /// How often to restart the refinement from perturbed multipliers after the first pass
    /// (default 2).
    pub fn with_restarts(mut self, n: u32) -> Self {
        self.restarts = n;
        self
    }

    /// Steps of the row-weighting local search per run (default 200 000; 0 turns it off).
    pub fn with_local_search_steps(mut self, n: u64) -> Self {
        self.local_search_steps = n;
        self
    }

    /// The limits.
    pub fn limits(&self) -> &Limits {
        &self.limits
    }
}

impl CoverSolver for Lagrangian {
    fn name(&self) -> &'static str {
        "lrg"
    }

    fn solve(&self, problem: &CoverProblem) -> CoverResult {
        let start = Instant::now();
        solve_coverable(problem, |p| {
            let out = run(p, self, start);
            CoverResult::new(p, out.cols, out.lb, out.iters, start, out.status)
        })
    }
}

/// What a run found.
pub(crate) struct LrgOutcome {
    pub cols: Vec<usize>,
    pub lb: f64,
    pub u: Vec<f64>,
    pub iters: u64,
    pub status: Status,
}

/// The best cover so far, in the full problem's indices.
#[derive(Clone)]
struct Incumbent {
    cols: Vec<usize>,
    cost: f64,
}

impl Incumbent {
    fn offer(&mut self, p: &CoverProblem, mut cols: Vec<usize>) -> bool {
        remove_redundant(p, &mut cols);
        let cost = p.cover_cost(&cols);
        if cost < self.cost - 1e-9 {
            self.cols = cols;
            self.cost = cost;
            true
        } else {
            false
        }
    }
}

#[derive(Clone)]
struct Ctx<'a> {
    p: &'a CoverProblem,
    deadline: Deadline,
    limits: Limits,
    iters: u64,
    lb: f64,
    stop: Option<Status>,
}

impl Ctx<'_> {
    fn check(&mut self, inc: &Incumbent) -> bool {
        if self.stop.is_some() {
            return true;
        }
        let lb = self.p.round_bound(self.lb);
        if inc.cost - lb <= 1e-9 * inc.cost.max(1.0) {
            self.stop = Some(Status::Optimal);
        } else if gap(inc.cost, lb) <= self.limits.relative_gap {
            self.stop = Some(Status::GapReached);
        } else if self.deadline.passed() {
            self.stop = Some(Status::TimeLimit);
        } else if self.iters >= self.limits.iteration_limit {
            self.stop = Some(Status::IterationLimit);
        }
        self.stop.is_some()
    }

    fn budget(&self, want: u64) -> u64 {
        want.min(self.limits.iteration_limit.saturating_sub(self.iters)).max(1)
    }
}

/// The whole `lrg` schedule on a coverable problem.
pub(crate) fn run(p: &CoverProblem, solver: &Lagrangian, start: Instant) -> LrgOutcome {
    // A work budget turns into this problem's iteration and step counts.
    let limits = Limits { iteration_limit: solver.limits.iterations_for(p), ..solver.limits };
    let search_steps = limits.search_steps_for(p, solver.local_search_steps);
    let deadline = Deadline::after(start, limits.time_limit_s);
    let mut rng = ChaCha8Rng::seed_from_u64(limits.seed);
    let seeds = [rng.random::<u64>(), rng.random::<u64>()];
    let mut g = super::greedy::greedy_cover(p, p.costs());
    remove_redundant(p, &mut g);
    let inc = Incumbent { cost: p.cover_cost(&g), cols: g };
    let ctx = Ctx { p, deadline: deadline.clone(), limits, iters: 0, lb: 0.0, stop: None };
    if p.n_rows() == 0 {
        return LrgOutcome { cols: Vec::new(), lb: 0.0, u: Vec::new(), iters: 0, status: Status::Optimal };
    }
    let local = p.is_unicost() && solver.local_search_steps > 0;
    let (mut ctx, mut inc, u_star) = if local {
        // Unit costs: the row-weighting local search is the stronger method (the Lagrangian
        // bound is weak there), so it gets the second core from the start.
        let proved = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let search_deadline = deadline.or_proved(proved.clone());
        let ((ctx, a, u), b) = rayon::join(
            || {
                let (mut ctx, mut inc) = (ctx.clone(), inc.clone());
                let u = root_phase(&mut ctx, &mut inc);
                if ctx.check(&inc) {
                    if ctx.stop == Some(Status::Optimal) {
                        proved.store(true, std::sync::atomic::Ordering::Relaxed);
                    }
                    return (ctx, inc, u);
                }
                let (c, i) = refine_stream(&ctx, &inc, solver, &u, seeds[0], false);
                if c.stop == Some(Status::Optimal) {
                    proved.store(true, std::sync::atomic::Ordering::Relaxed);
                }
                (c, i, u)
            },
            || {
                let mut i = inc.clone();
                let cols = local_search::rwls(p, &i.cols, search_steps, seeds[1], &search_deadline);
                i.offer(p, cols);
                i
            },
        );
        (ctx, if b.cost < a.cost - 1e-9 { b } else { a }, u)
    } else {
        let (mut ctx, mut inc) = (ctx, inc);
        let u = root_phase(&mut ctx, &mut inc);
        if ctx.check(&inc) {
            (ctx, inc, u)
        } else {
            // Two refinement streams, one per core: from u* and from perturbed multipliers.
            let ((ca, ia), (cb, ib)) = rayon::join(
                || refine_stream(&ctx, &inc, solver, &u, seeds[0], false),
                || refine_stream(&ctx, &inc, solver, &u, seeds[1], true),
            );
            let mut c = ca.clone();
            c.iters = ca.iters + cb.iters - ctx.iters;
            if cb.stop == Some(Status::Optimal) && ib.cost < ia.cost - 1e-9 {
                c.stop = cb.stop.clone();
            }
            (c, if ib.cost < ia.cost - 1e-9 { ib } else { ia }, u)
        }
    };
    if ctx.stop.is_none() {
        bound_phase(&mut ctx, &inc, &u_star);
    }
    let lb = ctx.lb;
    let mut status = ctx.stop.clone().unwrap_or(Status::Completed);
    if local && !deadline.passed() && inc.cost - p.round_bound(lb) > 1e-9 {
        // Polish the final incumbent.
        let cols = local_search::rwls(p, &inc.cols, search_steps / 2, seeds[1] ^ 1, &deadline);
        inc.offer(p, cols);
        if deadline.passed() && status == Status::Completed {
            status = Status::TimeLimit;
        }
    }
    if p.round_bound(lb) >= inc.cost - 1e-9 {
        status = Status::Optimal;
    }
    LrgOutcome { cols: inc.cols, lb, u: u_star, iters: ctx.iters, status }
}

/// A Lagrangian lower bound on `p` (rounded up for integral costs) by subgradient optimisation
/// from CFT's start, for the steps `limits` allows (at most the root phase's 1500): a bound for
/// a cover found by another method. `ub` is an upper bound on the optimum (a cover's cost).
pub(crate) fn lagrangian_bound(p: &CoverProblem, limits: &Limits, ub: f64) -> f64 {
    if p.n_rows() == 0 {
        return 0.0;
    }
    let u0 = subgradient::initial_multipliers(p);
    let core_nnz = root_core_nnz(p);
    let opts = SgOptions { max_iter: limits.iterations_for(p).min(1500), core_nnz, ..SgOptions::default() };
    let deadline = Deadline::after(Instant::now(), limits.time_limit_s);
    let sg = subgradient::optimize(p, &u0, ub, &opts, &deadline, |_, _, _| None);
    p.round_bound(sg.lb)
}

/// One refinement stream from `u_star`. On large problems it works on a core priced from `u_star`
/// (the incumbent's columns included): every cover of the core covers the problem, and the phases
/// stay cheap. Returns the context (iterations, stop reason) and the best cover, in `ctx.p`'s
/// indices.
fn refine_stream<'a>(
    ctx: &Ctx<'a>,
    inc: &Incumbent,
    solver: &Lagrangian,
    u_star: &[f64],
    seed: u64,
    perturb_first: bool,
) -> (Ctx<'a>, Incumbent) {
    let p = ctx.p;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    if p.nnz() <= SgOptions::default().core_nnz {
        let (mut c, mut i) = (ctx.clone(), inc.clone());
        refine(&mut c, &mut i, solver, u_star, &mut rng, perturb_first);
        return (c, i);
    }
    let mut rc = Vec::new();
    subgradient::lagrangian(p, u_star, &mut rc);
    let core = Core::priced_with(p, &rc, 10, &inc.cols);
    let mut pos = vec![usize::MAX; p.n_cols()];
    core.cols.iter().enumerate().for_each(|(k, &j)| pos[j] = k);
    let mut i = Incumbent { cols: inc.cols.iter().map(|&j| pos[j]).collect(), cost: inc.cost };
    let mut c = Ctx { p: &core.problem, ..ctx.clone() };
    refine(&mut c, &mut i, solver, u_star, &mut rng, perturb_first);
    let out = Ctx { p, deadline: c.deadline, limits: c.limits, iters: c.iters, lb: c.lb, stop: c.stop };
    (out, Incumbent { cols: i.cols.iter().map(|&j| core.cols[j]).collect(), cost: i.cost })
}

/// With unit costs the root phase prices every column, without a core, up to this many nonzeros
/// (all of OR-Library). Measured (`reachplan cover FILE --unicost --json`, 2 s): a core of each
/// row's 10 cheapest columns held the bound at 30–32 on scpnrg1–5 (30 after 73 000 iterations on
/// scpnrg1), the whole problem reaches 37, the LP optimum rounded up; scpnrh 15 → 17, scpnre
/// 8 → 9; no unit-cost cover got worse, six got better. With weights the core stays: without it
/// the weighted bounds rose on scpnrf (by 1–2) but four covers got worse (scpnrf5, scpnrh2–4),
/// the root phase eating the time of the heuristic one.
const UNICOST_ROOT_CORE_NNZ: usize = 1_000_000;

/// The nonzeros above which the root phase (and the bounds priced like it) work on a core:
/// [`UNICOST_ROOT_CORE_NNZ`] with unit costs, the subgradient default otherwise.
fn root_core_nnz(p: &CoverProblem) -> usize {
    if p.is_unicost() { UNICOST_ROOT_CORE_NNZ } else { SgOptions::default().core_nnz }
}

/// Subgradient optimisation from CFT's start on the whole problem (or its priced core: past
/// 120 000 nonzeros, past [`UNICOST_ROOT_CORE_NNZ`] with unit costs), with a Lagrangian greedy
/// every 10 iterations. Returns the best multipliers.
fn root_phase(ctx: &mut Ctx, inc: &mut Incumbent) -> Vec<f64> {
    let p = ctx.p;
    let u0 = subgradient::initial_multipliers(p);
    let core_nnz = root_core_nnz(p);
    let opts = SgOptions { max_iter: ctx.budget(1500), core_nnz, ..SgOptions::default() };
    let root = subgradient::optimize(p, &u0, inc.cost, &opts, &ctx.deadline, |core, u, it| {
        if it > 50 && it.is_multiple_of(10) {
            let cols: Vec<usize> = lagr_greedy(&core.problem, u).into_iter().map(|j| core.cols[j]).collect();
            if inc.offer(p, cols) {
                return Some(inc.cost);
            }
        }
        None
    });
    ctx.iters += root.iters;
    ctx.lb = ctx.lb.max(root.lb);
    root.u
}

/// After the search, while time and iterations remain, raises the bound by subgradient
/// optimisation from `u_star` over every column, where the root phase priced a core only.
/// It runs after every cover has been found, so it changes no cover, only the bound (and the
/// status, when the bound proves the incumbent).
fn bound_phase(ctx: &mut Ctx, inc: &Incumbent, u_star: &[f64]) {
    let p = ctx.p;
    let core_nnz = root_core_nnz(p);
    if p.nnz() <= core_nnz || ctx.deadline.passed() || ctx.iters >= ctx.limits.iteration_limit {
        return;
    }
    if inc.cost - p.round_bound(ctx.lb) <= 1e-9 * inc.cost.max(1.0) {
        return;
    }
    let opts =
        SgOptions { max_iter: ctx.budget(BOUND_PHASE_ITERS), core_nnz: usize::MAX, ..SgOptions::default() };
    let sg = subgradient::optimize(p, u_star, inc.cost, &opts, &ctx.deadline, |_, _, _| None);
    ctx.iters += sg.iters;
    ctx.lb = ctx.lb.max(sg.lb);
}

/// Most iterations of [`bound_phase`].
const BOUND_PHASE_ITERS: u64 = 3000;

/// CFT's refinement loop from `u_star`, restarted `solver.restarts` times from perturbed
/// multipliers (`perturb_first`: the first pass too).
fn refine(
    ctx: &mut Ctx,
    inc: &mut Incumbent,
    solver: &Lagrangian,
    u_star: &[f64],
    rng: &mut ChaCha8Rng,
    perturb_first: bool,
) {
    let p = ctx.p;
    let mut rc = Vec::new();
    subgradient::lagrangian(p, u_star, &mut rc);
    for round in 0..=solver.restarts {
        let u_start: Vec<f64> = if round == 0 && !perturb_first {
            u_star.to_vec()
        } else {
            u_star.iter().map(|&v| v * rng.random_range(0.9..1.1)).collect()
        };
        let mut pi = 0.0f64;
        loop {
            let fixed = if pi == 0.0 { Vec::new() } else { refine_fixing(p, &inc.cols, u_star, &rc, pi) };
            three_phase(ctx, inc, fixed, &u_start);
            if ctx.check(inc) {
                return;
            }
            pi = if pi == 0.0 { 0.3 } else { pi * 1.1 };
            if pi > 1.0 {
                break;
            }
        }
    }
}

/// CFT's refinement: the columns of the cover with the smallest δ, until they cover `pi · m` rows.
fn refine_fixing(p: &CoverProblem, cover: &[usize], u: &[f64], rc: &[f64], pi: f64) -> Vec<usize> {
    let mut q = vec![0u32; p.n_rows()];
    for &j in cover {
        for &i in p.column(j) {
            q[i as usize] += 1;
        }
    }
    let delta = |j: usize| -> f64 {
        rc[j].max(0.0)
            + p.column(j)
                .iter()
                .map(|&i| {
                    let qi = q[i as usize] as f64;
                    u[i as usize] * (qi - 1.0) / qi
                })
                .sum::<f64>()
    };
    let mut order: Vec<(f64, usize)> = cover.iter().map(|&j| (delta(j), j)).collect();
    order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let target = (pi * p.n_rows() as f64).ceil() as usize;
    let mut covered = vec![false; p.n_rows()];
    let mut n = 0usize;
    let mut fixed = Vec::new();
    for (_, j) in order {
        if n >= target {
            break;
        }
        fixed.push(j);
        for &i in p.column(j) {
            if !covered[i as usize] {
                covered[i as usize] = true;
                n += 1;
            }
        }
    }
    fixed
}

/// CFT's three phases on the problem left after fixing `fixed`, until nothing is left.
fn three_phase(ctx: &mut Ctx, inc: &mut Incumbent, mut fixed: Vec<usize>, u_full: &[f64]) {
    let p = ctx.p;
    let mut u_full = u_full.to_vec();
    loop {
        if ctx.check(inc) {
            return;
        }
        let mut covered = vec![false; p.n_rows()];
        let mut is_fixed = vec![false; p.n_cols()];
        for &j in &fixed {
            is_fixed[j] = true;
            for &i in p.column(j) {
                covered[i as usize] = true;
            }
        }
        let rows: Vec<usize> = (0..p.n_rows()).filter(|&i| !covered[i]).collect();
        if rows.is_empty() {
            inc.offer(p, fixed);
            return;
        }
        let fixed_cost = p.cover_cost(&fixed);
        if fixed_cost >= inc.cost - 1e-9 {
            return;
        }
        let cols: Vec<usize> = (0..p.n_cols())
            .filter(|&j| !is_fixed[j] && p.column(j).iter().any(|&i| !covered[i as usize]))
            .collect();
        let r = p.restrict(&rows, &cols);
        let u_r: Vec<f64> = rows.iter().map(|&i| u_full[i]).collect();
        let ub_r = inc.cost - fixed_cost;
        // Subgradient phase.
        let opts = SgOptions { max_iter: ctx.budget(300), stall_iter: 100, ..SgOptions::default() };
        let sg = subgradient::optimize(&r, &u_r, ub_r, &opts, &ctx.deadline, |_, _, _| None);
        ctx.iters += sg.iters;
        if fixed_cost + r.round_bound(sg.lb) >= inc.cost - 1e-9 {
            return;
        }
        // Heuristic phase.
        let heur_every = if r.nnz() > 60_000 { 6 } else { 3 };
        let opts = SgOptions {
            max_iter: ctx.budget(120),
            stall_iter: u64::MAX,
            lambda: sg.lambda.max(1e-3),
            ..SgOptions::default()
        };
        let offer = |core: &Core, u: &[f64], inc: &mut Incumbent| -> Option<f64> {
            let sub: Vec<usize> =
                lagr_greedy(&core.problem, u).into_iter().map(|j| cols[core.cols[j]]).collect();
            let mut all = fixed.clone();
            all.extend(sub);
            let before = inc.cost;
            inc.offer(p, all);
            (inc.cost < before).then_some(inc.cost - fixed_cost)
        };
        let heur = subgradient::optimize(&r, &sg.u, ub_r, &opts, &ctx.deadline, |core, u, it| {
            if it == 1 || it.is_multiple_of(heur_every) { offer(core, u, inc) } else { None }
        });
        ctx.iters += heur.iters;
        // Column fixing: disjoint columns of negative reduced cost, then greedy's first picks.
        let mut rc = Vec::new();
        subgradient::lagrangian(&r, &sg.u, &mut rc);
        let mut newly = Vec::new();
        let mut taken = vec![false; r.n_rows()];
        let mut neg: Vec<usize> = (0..r.n_cols()).filter(|&j| rc[j] < -1e-3).collect();
        neg.sort_by(|&a, &b| rc[a].total_cmp(&rc[b]).then(a.cmp(&b)));
        for j in neg {
            if r.column(j).iter().all(|&i| !taken[i as usize]) {
                for &i in r.column(j) {
                    taken[i as usize] = true;
                }
                newly.push(j);
            }
        }
        let k = (r.n_rows() / 200).max(1);
        let mut extra = 0;
        for j in lagr_greedy(&r, &sg.u) {
            if extra >= k {
                break;
            }
            if !newly.contains(&j) {
                newly.push(j);
                extra += 1;
            }
        }
        for (k, &i) in rows.iter().enumerate() {
            u_full[i] = sg.u[k];
        }
        fixed.extend(newly.into_iter().map(|j| cols[j]));
    }
}

fn score(gamma: f64, mu: usize) -> f64 {
    if gamma > 0.0 { gamma / mu as f64 } else { gamma * mu as f64 }
}

/// Greedy cover of `q` by CFT's Lagrangian score under multipliers `u` (lazy heap: scores only
/// grow as rows get covered). Returns the columns in the order chosen; `q` must be coverable.
pub(crate) fn lagr_greedy(q: &CoverProblem, u: &[f64]) -> Vec<usize> {
    let mut covered = vec![false; q.n_rows()];
    let mut left = q.n_rows();
    let eval = |j: usize, covered: &[bool]| -> (f64, usize) {
        let mut gamma = q.cost(j);
        let mut mu = 0;
        for &i in q.column(j) {
            if !covered[i as usize] {
                gamma -= u[i as usize];
                mu += 1;
            }
        }
        (gamma, mu)
    };
    let mut heap: BinaryHeap<Entry> = (0..q.n_cols())
        .filter_map(|j| {
            let (g, mu) = eval(j, &covered);
            (mu > 0).then(|| Entry { key: score(g, mu), col: j as u32 })
        })
        .collect();
    let mut out = Vec::new();
    while left > 0 {
        let Some(e) = heap.pop() else { break };
        let j = e.col as usize;
        let (g, mu) = eval(j, &covered);
        if mu == 0 {
            continue;
        }
        let key = score(g, mu);
        if key > e.key + 1e-12 && heap.peek().is_some_and(|t| t.key < key) {
            heap.push(Entry { key, col: e.col });
            continue;
        }
        out.push(j);
        for &i in q.column(j) {
            if !covered[i as usize] {
                covered[i as usize] = true;
                left -= 1;
            }
        }
    }
    out
}
