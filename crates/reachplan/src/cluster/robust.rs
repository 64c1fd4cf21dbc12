//! Robust reach: a target counts only where it is reached from every corner of the tolerance's
//! box, asked lazily by the cover (`cover_robustly`) of the columns it picks, and memoised
//! ([`ReachMemo`]). May use the parent's types and `columns`.

use rayon::prelude::*;

use super::columns::{Column, columns_problem, cover_columns};
use super::{ClusterTimings, Context};
use crate::bigraph::Csr;
use crate::cover::lagrangian::lagrangian_bound;
use crate::cover::{CoverResult, FromCover, Limits, SolverKind, dual_ascent_bound};
use crate::error::Result;
use crate::robot::{BasePose, BaseTolerance};

/// The answers of [`PlacementInputs::reaches_within`](super::PlacementInputs::reaches_within),
/// a function of the pose, the target and the tolerance (for the inputs it was made with): the
/// robustness figure asks again what the placement asked of its clusters' poses.
#[derive(Debug, Default)]
pub struct ReachMemo(std::sync::Mutex<std::collections::HashMap<ReachKey, bool>>);

/// The bits of a pose, a target and a tolerance.
pub(super) type ReachKey = ([u64; 3], usize, [u64; 2]);

impl ReachMemo {
    /// The answer for `(pose, t, tolerance)`, asked of `f` once.
    pub(super) fn answer(
        &self,
        pose: &BasePose,
        t: usize,
        tolerance: &BaseTolerance,
        f: impl FnOnce() -> bool,
    ) -> bool {
        let key = (
            [pose.x, pose.y, pose.yaw].map(f64::to_bits),
            t,
            [tolerance.xy_m, tolerance.yaw_deg].map(f64::to_bits),
        );
        let known = self.0.lock().map(|m| m.get(&key).copied()).unwrap_or(None);
        if let Some(answer) = known {
            return answer;
        }
        let answer = f();
        if let Ok(mut m) = self.0.lock() {
            m.insert(key, answer);
        }
        answer
    }
}

/// What is known of one column member's robust reach.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(super) enum Known {
    Unchecked,
    Robust,
    Fragile,
}

/// The cover over the columns with robust reach ([`PlacementInputs::reaches_robustly`] at the
/// column's own pose) asked lazily: an unchecked member counts as robust. The chosen columns'
/// members are then checked, and every column of a target found fragile in one of them; this
/// repeats until a cover uses checked members only. A target that no column reaches robustly
/// keeps every column it had (it will be fragile: the tolerance never loses a target). After
/// the configured solver's rounds and [`OPTIMISTIC_ROUNDS`] more, a target known robust
/// somewhere counts only its members known robust, so the rounds settle on checked columns.
/// The bound is the last optimistic problem's (a relaxation of the fully checked robust cover):
/// the last solve's, or a Lagrangian one where a local search or a sure round made the cover.
/// Returns the cover, the chosen columns' targets and which targets are known to be reached
/// robustly from every chosen column that holds them. Without a tolerance, one plain cover (and
/// no target known robust).
pub(super) fn cover_robustly(
    cx: &Context,
    columns: &[Column],
    members: Csr,
    reachable: &[bool],
    timings: &mut ClusterTimings,
) -> Result<(CoverResult, Vec<Vec<u32>>, Vec<bool>)> {
    let n = cx.targets.len();
    if cx.tolerance.is_zero() {
        let t = std::time::Instant::now();
        let (cover, chosen) = cover_columns(cx, members, reachable, &*cx.solver())?;
        timings.cover_s += t.elapsed().as_secs_f64();
        return Ok((cover, chosen, vec![false; n]));
    }
    let t = std::time::Instant::now();
    let column_of: Vec<u32> =
        (0..members.rows()).flat_map(|j| std::iter::repeat_n(j as u32, members.row(j).len())).collect();
    let mut lazy = LazyReach {
        known: vec![Known::Unchecked; members.items.len()],
        robust: vec![false; n],
        unchecked: vec![0; n],
    };
    for &t in &members.items {
        lazy.unchecked[t as usize] += 1;
    }
    // A column whose footprint meets an obstacle at some corner is fragile for all its members.
    let clear: Vec<bool> = columns
        .par_iter()
        .map(|c| cx.tolerance.check_poses(&c.base)[1..].iter().all(|p| cx.footprint_free(p)))
        .collect();
    let blocked: Vec<usize> = (0..columns.len())
        .filter(|&j| !clear[j])
        .flat_map(|j| members.offsets[j]..members.offsets[j + 1])
        .collect();
    lazy.record(&members, blocked.iter().map(|&i| (i, Known::Fragile)));
    timings.robust_reach_s += t.elapsed().as_secs_f64();
    let check = |lazy: &mut LazyReach, items: &[usize]| {
        let answers: Vec<(usize, Known)> = items
            .par_iter()
            .map(|&i| {
                let (j, t) = (column_of[i] as usize, members.items[i] as usize);
                (i, if cx.reaches_robustly(&columns[j].base, t) { Known::Robust } else { Known::Fragile })
            })
            .collect();
        lazy.record(&members, answers.into_iter());
    };
    // A few rounds of the configured solver (fewer on large problems), then rounds of RWLS each
    // from the last round's cover with a share of the work budget (greedy rounds when greedy is
    // the solver) until a cover of checked columns. Counted, not timed, so that the plan does
    // not depend on the machine's speed.
    let solver_rounds = (ROBUST_SOLVER_WORK / members.items.len().max(1)).clamp(1, ROBUST_SOLVER_ROUNDS);
    let rows = |lazy: &LazyReach, sure: bool| {
        let rows = (0..members.rows()).map(|j| {
            let span = members.offsets[j]..members.offsets[j + 1];
            span.filter(|&i| lazy.counts(i, members.items[i] as usize, sure))
                .map(|i| members.items[i])
                .collect()
        });
        Csr::from_rows(rows.collect())
    };
    let optimistic_rounds = solver_rounds as u64 + OPTIMISTIC_ROUNDS;
    let mut round = 0u64;
    let mut last: Vec<usize> = Vec::new();
    loop {
        round += 1;
        let t = std::time::Instant::now();
        let configured = round <= solver_rounds as u64 || cx.params.solver == SolverKind::Greedy;
        // Later rounds count only what is known robust of a target known robust somewhere.
        let sure = round > optimistic_rounds;
        let (mut cover, chosen) = if configured {
            cover_columns(cx, rows(&lazy, sure), reachable, &*cx.solver())?
        } else {
            let limits = cx.params.limits;
            let work = limits.work_limit.map(|w| (w / ROUND_WORK_SHARE).max(1));
            let search = FromCover {
                start: last,
                limits: Limits { work_limit: work, seed: limits.seed ^ round, ..limits },
            };
            cover_columns(cx, rows(&lazy, sure), reachable, &search)?
        };
        last = cover.columns.clone();
        timings.cover_s += t.elapsed().as_secs_f64();
        let t = std::time::Instant::now();
        let unchecked: Vec<usize> = cover
            .columns
            .iter()
            .flat_map(|&j| members.offsets[j]..members.offsets[j + 1])
            .filter(|&i| lazy.known[i] == Known::Unchecked)
            .collect();
        if unchecked.is_empty() {
            timings.robust_reach_s += t.elapsed().as_secs_f64();
            let t = std::time::Instant::now();
            // This last solve's bound holds for the robust cover: every target is now robust in
            // some checked column (its fragile members left out, as the fully checked cover
            // would) or checked everywhere (all its members in, as it would), and an unchecked
            // member only counts one more. (An earlier solve's need not: it leaves out the
            // fragile members of a target that may yet keep them all.) A local search's own
            // bound is weak: a Lagrangian one is computed for it.
            if sure {
                // A sure round's problem leaves out unchecked members that the fully checked
                // cover may use: its bound is not one. The optimistic problem's is.
                cover.lower_bound = 0.0;
            }
            if !configured || sure {
                let (problem, _) = columns_problem(rows(&lazy, false), reachable)?;
                let lb = lagrangian_bound(&problem, &cx.params.limits, cover.cost);
                cover.lower_bound =
                    cover.lower_bound.max(lb).max(problem.round_bound(dual_ascent_bound(&problem)));
            }
            cover.lower_bound = cover.lower_bound.min(cover.cost);
            cover.gap = if cover.cost > 0.0 { (cover.cost - cover.lower_bound) / cover.cost } else { 0.0 };
            if cover.gap <= 0.0 {
                cover.status = crate::cover::Status::Optimal;
            } else if !configured {
                cover.status = crate::cover::Status::IterationLimit;
            }
            timings.cover_s += t.elapsed().as_secs_f64();
            return Ok((cover, chosen, lazy.robust));
        }
        check(&mut lazy, &unchecked);
        // A target fragile where it was chosen and robust nowhere yet has all its columns
        // checked, so that it either finds a robust one or settles as fragile.
        let mut doubtful = vec![false; n];
        for &i in &unchecked {
            let t = members.items[i] as usize;
            doubtful[t] |= lazy.known[i] == Known::Fragile && !lazy.robust[t] && lazy.unchecked[t] > 0;
        }
        let rest: Vec<usize> = (0..members.items.len())
            .filter(|&i| lazy.known[i] == Known::Unchecked && doubtful[members.items[i] as usize])
            .collect();
        check(&mut lazy, &rest);
        timings.robust_reach_s += t.elapsed().as_secs_f64();
    }
}

/// The rounds after the configured solver's in [`cover_robustly`] that count an unchecked
/// member as robust; the later ones count only what is known robust of a target known robust
/// somewhere, so that they converge on checked columns.
const OPTIMISTIC_ROUNDS: u64 = 4;

/// The later rounds of [`cover_robustly`] each search with this fraction of the work budget.
const ROUND_WORK_SHARE: u64 = 4;

/// The configured solver's rounds in [`cover_robustly`] before the local-search ones: this much
/// work (rounds × column members) …
pub(super) const ROBUST_SOLVER_WORK: usize = 1_000_000;

/// … and between 1 and this many rounds.
pub(super) const ROBUST_SOLVER_ROUNDS: usize = 8;

/// What [`cover_robustly`] knows: per column member its robust reach; per target whether some
/// member is robust and how many are unchecked.
pub(super) struct LazyReach {
    pub(super) known: Vec<Known>,
    pub(super) robust: Vec<bool>,
    pub(super) unchecked: Vec<u32>,
}

impl LazyReach {
    /// Records answers for members not known before.
    pub(super) fn record(&mut self, members: &Csr, answers: impl Iterator<Item = (usize, Known)>) {
        for (i, a) in answers {
            if self.known[i] == Known::Unchecked {
                let t = members.items[i] as usize;
                self.known[i] = a;
                self.unchecked[t] -= 1;
                self.robust[t] |= a == Known::Robust;
            }
        }
    }

    /// Whether member `i` (of target `t`) counts in the cover: unless known fragile, or when
    /// every member of `t` is known fragile (it keeps them all); when `sure`, only if known
    /// robust where `t` is known robust somewhere.
    pub(super) fn counts(&self, i: usize, t: usize, sure: bool) -> bool {
        if sure && self.robust[t] {
            return self.known[i] == Known::Robust;
        }
        self.known[i] != Known::Fragile || (self.unchecked[t] == 0 && !self.robust[t])
    }
}
