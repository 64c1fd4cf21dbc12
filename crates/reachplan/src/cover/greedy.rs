//! The classic greedy rule: repeatedly take the column with the most uncovered rows per unit cost,
//! then drop redundant columns.
//!
//! A lazy priority queue keeps it at `O(nnz log n)`: a column's ratio only worsens as rows get
//! covered, so a popped column whose stored ratio is stale is re-queued with its true ratio. Ties
//! go to the lower column index, so the answer is deterministic. Zero-cost columns are taken
//! first. The lower bound is a one-pass dual-ascent bound (a feasible solution of the LP dual).

use std::cmp::Ordering;
use std::collections::BinaryHeap;
use std::time::Instant;

use super::{
    CoverProblem, CoverResult, CoverSolver, Status, dual_ascent_bound, remove_redundant, solve_coverable,
};

/// The greedy heuristic (`greedy`). It has no parameters.
#[derive(Debug, Clone, Copy, Default)]
pub struct Greedy;

impl CoverSolver for Greedy {
    fn name(&self) -> &'static str {
        "greedy"
    }

    fn solve(&self, problem: &CoverProblem) -> CoverResult {
        let start = Instant::now();
        solve_coverable(problem, |p| {
            let mut cols = greedy_cover(p, p.costs());
            remove_redundant(p, &mut cols);
            let lb = dual_ascent_bound(p);
            CoverResult::new(p, cols, lb, 1, start, Status::Completed)
        })
    }
}

/// Heap entry of the lazy greedy rules (here and the Lagrangian greedy): smaller `key` first,
/// then smaller column.
#[derive(Debug, PartialEq)]
pub(crate) struct Entry {
    pub(crate) key: f64,
    pub(crate) col: u32,
}

impl Eq for Entry {}

impl Ord for Entry {
    fn cmp(&self, other: &Self) -> Ordering {
        other.key.total_cmp(&self.key).then(other.col.cmp(&self.col))
    }
}

impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

/// Greedy cover under `weights` (cost per column; ratio = weight / new rows). The problem must be
/// coverable. Redundant columns are not removed.
pub(crate) fn greedy_cover(p: &CoverProblem, weights: &[f64]) -> Vec<usize> {
    greedy_cover_from(p, weights, &[])
}

/// [`greedy_cover`] that starts from the columns `start` (kept, in their order): the rows they
/// leave uncovered are covered greedily.
pub(crate) fn greedy_cover_from(p: &CoverProblem, weights: &[f64], start: &[usize]) -> Vec<usize> {
    let mut covered = vec![false; p.n_rows()];
    let mut uncovered = p.n_rows();
    for &j in start {
        for &i in p.column(j) {
            if !covered[i as usize] {
                covered[i as usize] = true;
                uncovered -= 1;
            }
        }
    }
    let mut heap: BinaryHeap<Entry> = (0..p.n_cols())
        .filter(|&j| !p.column(j).is_empty())
        .map(|j| Entry { key: weights[j] / p.column(j).len() as f64, col: j as u32 })
        .collect();
    let mut chosen = start.to_vec();
    while uncovered > 0 {
        let Some(e) = heap.pop() else { break };
        let j = e.col as usize;
        let fresh = p.column(j).iter().filter(|&&i| !covered[i as usize]).count();
        if fresh == 0 {
            continue;
        }
        let key = weights[j] / fresh as f64;
        if key > e.key && heap.peek().is_some_and(|t| t.key < key || (t.key == key && t.col < e.col)) {
            heap.push(Entry { key, col: e.col });
            continue;
        }
        chosen.push(j);
        for &i in p.column(j) {
            if !covered[i as usize] {
                covered[i as usize] = true;
                uncovered -= 1;
            }
        }
    }
    chosen
}
