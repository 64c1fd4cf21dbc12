//! Step (1): the set cover over the bigraph, its columns floor points or, by default, azimuth
//! windows at each floor point (base poses); the cover solved with its lower bound, and the
//! chosen windows assigned their targets. May use the parent's types, [`Context`](super::Context)
//! and `split`'s azimuth ranges.

use rayon::prelude::*;
use std::f64::consts::TAU;

use super::split::circular_range;
use super::{Cluster, ClusterParams, Context, CoverSummary};
use crate::bigraph::Csr;
use crate::cover::{CoverProblem, CoverResult, CoverSolver};
use crate::error::{Error, Result};
use crate::robot::BasePose;

/// A candidate cluster of the cover: a floor point and a base pose there (its targets are a row
/// of a [`Csr`], ~2.5 · 10⁸ entries at 10⁶ targets).
pub(super) struct Column {
    pub(super) floor: u32,
    pub(super) base: BasePose,
}

/// Floor points per parallel chunk of [`azimuth_columns`].
pub(super) const COLUMN_CHUNK: usize = 1 << 14;

pub(super) fn summarize(params: &ClusterParams, cover: &CoverResult) -> CoverSummary {
    CoverSummary {
        solver: params.solver.to_string(),
        cost: cover.cost,
        lower_bound: Some(cover.lower_bound),
        status: cover.status.name().to_string(),
    }
}

/// Row numbers of the reachable targets (`u32::MAX` for the others) and their count.
pub(super) fn rows_of(reachable: &[bool]) -> (Vec<u32>, usize) {
    let mut row_of = vec![u32::MAX; reachable.len()];
    let mut rows = 0u32;
    for (t, r) in reachable.iter().enumerate() {
        if *r {
            row_of[t] = rows;
            rows += 1;
        }
    }
    (row_of, rows as usize)
}

/// The unit-cost cover of the reachable targets by the sets `members(j)`, `j < n_sets` (target
/// indices).
pub(super) fn solve_sets<'a>(
    cx: &Context,
    n_sets: usize,
    members: impl Fn(usize) -> &'a [u32],
    reachable: &[bool],
) -> Result<CoverResult> {
    let (row_of, rows) = rows_of(reachable);
    let mut col_start = Vec::with_capacity(n_sets + 1);
    col_start.push(0);
    let mut col_rows = Vec::with_capacity((0..n_sets).map(|j| members(j).len()).sum());
    for j in 0..n_sets {
        col_rows.extend(members(j).iter().map(|&t| row_of[t as usize]).filter(|&r| r != u32::MAX));
        col_start.push(col_rows.len());
    }
    let problem = CoverProblem::from_compressed(rows, col_start, col_rows, vec![1.0; n_sets])?;
    solve_problem(cx, &problem, &row_of)
}

/// The unit-cost cover problem of the reachable targets by the sets given as the rows of
/// `members`, which becomes the problem without a copy; with each target's row (`u32::MAX` for
/// the unreachable).
pub(super) fn columns_problem(members: Csr, reachable: &[bool]) -> Result<(CoverProblem, Vec<u32>)> {
    let (row_of, rows) = rows_of(reachable);
    let Csr { offsets, mut items } = members;
    let mut col_start = Vec::with_capacity(offsets.len());
    col_start.push(0);
    let mut k = 0;
    for w in offsets.windows(2) {
        for i in w[0]..w[1] {
            let r = row_of[items[i] as usize];
            if r != u32::MAX {
                items[k] = r;
                k += 1;
            }
        }
        col_start.push(k);
    }
    items.truncate(k);
    let n_sets = col_start.len() - 1;
    Ok((CoverProblem::from_compressed(rows, col_start, items, vec![1.0; n_sets])?, row_of))
}

/// The cover of [`columns_problem`] by `solver`; also returns the targets of each chosen set (in
/// the result's column order).
pub(super) fn cover_columns(
    cx: &Context,
    members: Csr,
    reachable: &[bool],
    solver: &dyn CoverSolver,
) -> Result<(CoverResult, Vec<Vec<u32>>)> {
    let (problem, row_of) = columns_problem(members, reachable)?;
    let result = solve_with(cx, &problem, &row_of, solver)?;
    let mut target_of = vec![0u32; problem.n_rows()];
    for (t, &r) in row_of.iter().enumerate() {
        if r != u32::MAX {
            target_of[r as usize] = t as u32;
        }
    }
    let chosen = result
        .columns
        .iter()
        .map(|&j| problem.column(j).iter().map(|&r| target_of[r as usize]).collect())
        .collect();
    Ok((result, chosen))
}

/// Runs the solver; an uncoverable row is an error naming its target.
pub(super) fn solve_problem(cx: &Context, problem: &CoverProblem, row_of: &[u32]) -> Result<CoverResult> {
    solve_with(cx, problem, row_of, &*cx.solver())
}

/// [`solve_problem`] with another solver.
pub(super) fn solve_with(
    cx: &Context,
    problem: &CoverProblem,
    row_of: &[u32],
    solver: &dyn CoverSolver,
) -> Result<CoverResult> {
    let result = solver.solve(problem);
    if let crate::cover::Status::Infeasible { rows: bad } = &result.status {
        // Only the footprint (dropped windows, banned points) can make rows uncoverable.
        let names: Vec<String> = bad
            .iter()
            .filter_map(|&r| row_of.iter().position(|&x| x as usize == r))
            .map(|t| cx.targets[t].name.clone())
            .collect();
        return Err(Error::InfeasibleCover { targets: names });
    }
    Ok(result)
}

/// The unit-cost cover over the free, unbanned floor points; returns the result and the floor
/// point of each column.
pub(super) fn solve_cover(
    cx: &Context,
    reachable: &[bool],
    banned: &[bool],
) -> Result<(CoverResult, Vec<u32>)> {
    let bg = cx.bigraph;
    let mut cols = Vec::new();
    for (f, _) in banned.iter().enumerate().filter(|(_, b)| !**b) {
        if bg.point_targets.row(f).iter().any(|&t| reachable[t as usize]) {
            cols.push(f as u32);
        }
    }
    Ok((solve_sets(cx, cols.len(), |j| bg.point_targets.row(cols[j] as usize), reachable)?, cols))
}

/// Every floor point's maximal azimuth windows of width `Δφ_max` that have a collision-free yaw,
/// as candidate clusters (targets ascending).
pub(super) fn azimuth_columns(cx: &Context, reachable: &[bool]) -> (Vec<Column>, Csr) {
    let w = cx.azimuth_width;
    let windows_of = |f: usize| -> Vec<(Column, Vec<u32>)> {
        let f = f as u32;
        let set: Vec<usize> = cx
            .bigraph
            .point_targets
            .row(f as usize)
            .iter()
            .map(|&t| t as usize)
            .filter(|&t| reachable[t])
            .collect();
        let mut out = Vec::new();
        if set.is_empty() {
            return out;
        }
        let az: Vec<f64> = set.iter().map(|&t| cx.azimuth(t, f).rem_euclid(TAU)).collect();
        let mut windows: Vec<Vec<usize>> = Vec::new();
        let (_, width) = circular_range(&az);
        if width <= w + 1e-12 {
            windows.push(set.clone());
        } else {
            let mut order: Vec<usize> = (0..set.len()).collect();
            order.sort_by(|&i, &j| az[i].total_cmp(&az[j]).then(i.cmp(&j)));
            let n = order.len();
            // end[i]: how many consecutive angles from position i fit in the window.
            let at = |k: usize| az[order[k % n]] + if k >= n { TAU } else { 0.0 };
            let mut ends = vec![0usize; n];
            let mut hi = 0usize;
            for (lo, end) in ends.iter_mut().enumerate() {
                hi = hi.max(lo);
                while hi + 1 < lo + n && at(hi + 1) - at(lo) <= w + 1e-12 {
                    hi += 1;
                }
                *end = hi;
            }
            for lo in 0..n {
                // Window `lo` is not maximal when the previous start's window reaches as far.
                let dominated = if lo == 0 { ends[n - 1] >= ends[0] + n } else { ends[lo - 1] >= ends[lo] };
                if dominated {
                    continue;
                }
                let mut members: Vec<usize> = (lo..=ends[lo]).map(|k| set[order[k % n]]).collect();
                members.sort_unstable();
                windows.push(members);
            }
            windows.sort();
            windows.dedup();
        }
        for members in windows {
            let a: Vec<f64> = members.iter().map(|&t| cx.azimuth(t, f)).collect();
            let (start, width) = circular_range(&a);
            if let Some((yaw, _)) = cx.free_yaw(f, start, width) {
                let p = cx.bigraph.floor.points[f as usize];
                let targets = members.into_iter().map(|t| t as u32).collect();
                out.push((Column { floor: f, base: cx.frame.base_pose_for(p, yaw) }, targets));
            }
        }
        out
    };
    // A chunk of floor points at a time in parallel, appended in order: memory holds the
    // members once, in the CSR, plus one chunk's lists.
    let points = cx.bigraph.point_targets.rows();
    let mut columns = Vec::new();
    let mut members = Csr { offsets: vec![0], items: Vec::new() };
    for start in (0..points).step_by(COLUMN_CHUNK) {
        let end = (start + COLUMN_CHUNK).min(points);
        let chunk: Vec<Vec<(Column, Vec<u32>)>> = (start..end).into_par_iter().map(windows_of).collect();
        for (column, targets) in chunk.into_iter().flatten() {
            columns.push(column);
            members.items.extend(targets);
            members.offsets.push(members.items.len());
        }
    }
    (columns, members)
}

/// Turns the chosen columns into clusters: the largest first takes its targets, the next its
/// remaining ones, …; each cluster's yaw is re-centred on the targets it kept.
pub(super) fn assign_chosen(
    cx: &Context,
    columns: &[Column],
    chosen: &[usize],
    targets: &[Vec<u32>],
    reachable: &[bool],
    robust: &[bool],
) -> (Vec<Cluster>, usize) {
    // Positions into `chosen` (and `targets`), the largest set first, then the lower column.
    let mut order: Vec<usize> = (0..chosen.len()).collect();
    order.sort_by(|&a, &b| targets[b].len().cmp(&targets[a].len()).then(chosen[a].cmp(&chosen[b])));
    let mut assigned: Vec<bool> = reachable.iter().map(|r| !r).collect();
    let mut out = Vec::new();
    let mut repairs = 0;
    for k in order {
        let col = &columns[chosen[k]];
        let f = col.floor;
        let floor_point = cx.bigraph.floor.points[f as usize];
        let members: Vec<usize> = targets[k].iter().map(|&t| t as usize).filter(|&t| !assigned[t]).collect();
        if members.is_empty() {
            continue;
        }
        let a: Vec<f64> = members.iter().map(|&t| cx.azimuth(t, f)).collect();
        let (start, width) = circular_range(&a);
        // Re-centred on the targets it kept, unless that loses the robust reach of one (the
        // column's members were checked at the column's pose).
        let base = match cx.free_yaw(f, start, width) {
            Some((yaw, turned)) => {
                let base = cx.frame.base_pose_for(floor_point, yaw);
                let keeps = |t: &usize| !robust[*t] || cx.reaches_robustly(&base, *t);
                if base == col.base || members.par_iter().all(keeps) {
                    repairs += usize::from(turned);
                    base
                } else {
                    col.base
                }
            }
            None => col.base,
        };
        for &t in &members {
            assigned[t] = true;
        }
        out.push(Cluster { base, floor_point, targets: members });
    }
    (out, repairs)
}
