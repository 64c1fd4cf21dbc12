//! [`MinMaxExact`]: the min–max mTSP solved exactly by dynamic programming over subsets.
//!
//! For each salesman, Held–Karp gives its cheapest route over every subset of the customers
//! (`O(2^c·c²)`); then `best[k][S]`, the least makespan of salesmen `0..=k` serving exactly `S`,
//! is the minimum over the subsets `T` of `S` of `max(best[k−1][S∖T], route_k(T))`
//! (`O(m·3^c)`).

use super::{MinMaxProblem, MinMaxResult, MinMaxSolver};
use crate::error::{Error, Result};
use crate::sequence::tsp::{Metric, Termination};

/// The exact min–max mTSP solver, for at most [`MinMaxExact::MAX_CUSTOMERS`] customers.
#[derive(Debug, Clone, Copy, Default)]
pub struct MinMaxExact;

impl MinMaxExact {
    /// The most customers it takes.
    pub const MAX_CUSTOMERS: usize = 12;
}

impl MinMaxSolver for MinMaxExact {
    fn name(&self) -> &'static str {
        "exact"
    }

    fn solve<M: Metric + Sync>(&self, problem: &MinMaxProblem<M>) -> Result<MinMaxResult> {
        let t0 = std::time::Instant::now();
        let c = problem.customers().len();
        if c > Self::MAX_CUSTOMERS {
            return Err(Error::param(
                "solver",
                format!(
                    "the exact solver takes at most {} customers, the problem has {c}",
                    Self::MAX_CUSTOMERS
                ),
            ));
        }
        let full = (1usize << c) - 1;
        let tables: Vec<Routes> = (0..problem.salesmen()).map(|k| Routes::of(problem, k)).collect();
        // best[k][S] and the subset salesman k takes there.
        let mut best = vec![tables[0].cost.clone()];
        let mut took: Vec<Vec<usize>> = vec![(0..=full).collect()];
        for table in &tables[1..] {
            let prev = best.last().expect("salesman 0's row");
            let (mut row, mut pick) = (vec![f64::INFINITY; full + 1], vec![0usize; full + 1]);
            for s in 0..=full {
                // Every subset t of s, the empty one included.
                let mut t = s;
                loop {
                    let v = prev[s & !t].max(table.cost[t]);
                    if v < row[s] {
                        (row[s], pick[s]) = (v, t);
                    }
                    if t == 0 {
                        break;
                    }
                    t = (t - 1) & s;
                }
            }
            best.push(row);
            took.push(pick);
        }
        let mut routes = vec![Vec::new(); problem.salesmen()];
        let mut s = full;
        for k in (0..problem.salesmen()).rev() {
            let t = took[k][s];
            routes[k] = tables[k].route(t).into_iter().map(|i| problem.customers()[i]).collect();
            s &= !t;
        }
        Ok(problem.result(routes, 0, t0, Termination::Optimal))
    }
}

/// One salesman's cheapest route over every subset of the customers (indices into them).
struct Routes {
    /// Per subset, the route's cost (travel and service).
    cost: Vec<f64>,
    /// `before[S·c + j]`: the customer before `j` on the cheapest path from the depot through
    /// `S` ending at `j` (`u8::MAX`: none, `j` comes first).
    before: Vec<u8>,
    /// Per subset, the last customer of its cheapest route.
    last: Vec<usize>,
    c: usize,
}

impl Routes {
    fn of<M: Metric>(p: &MinMaxProblem<M>, k: usize) -> Self {
        let cs = p.customers();
        let c = cs.len();
        let depot = p.depots()[k];
        let node = |i: usize| if i == c { depot } else { cs[i] };
        let dist: Vec<f64> = (0..=c)
            .flat_map(|a| (0..=c).map(move |b| (a, b)))
            .map(|(a, b)| if a == b { 0.0 } else { p.metric().dist(node(a), node(b)) })
            .collect();
        let d = |a: usize, b: usize| dist[a * (c + 1) + b];
        let full = (1usize << c) - 1;
        let mut path = vec![f64::INFINITY; (full + 1) * c.max(1)];
        let mut before = vec![u8::MAX; (full + 1) * c.max(1)];
        let (mut cost, mut last) = (vec![0.0; full + 1], vec![usize::MAX; full + 1]);
        for s in 1..=full {
            let service: f64 = (0..c).filter(|&j| s >> j & 1 == 1).map(|j| p.service(cs[j])).sum();
            let mut best = (f64::INFINITY, usize::MAX);
            for j in (0..c).filter(|&j| s >> j & 1 == 1) {
                let rest = s & !(1 << j);
                let (v, from) = if rest == 0 {
                    (d(c, j), u8::MAX)
                } else {
                    // The first cheapest predecessor.
                    (0..c).filter(|&i| rest >> i & 1 == 1).fold((f64::INFINITY, u8::MAX), |best, i| {
                        let v = path[rest * c + i] + d(i, j);
                        if v < best.0 { (v, i as u8) } else { best }
                    })
                };
                (path[s * c + j], before[s * c + j]) = (v, from);
                let end = v + if p.closed() { d(j, c) } else { 0.0 };
                if end < best.0 {
                    best = (end, j);
                }
            }
            (cost[s], last[s]) = (best.0 + service, best.1);
        }
        Self { cost, before, last, c }
    }

    /// The customers of subset `s` in the order of its cheapest route.
    fn route(&self, mut s: usize) -> Vec<usize> {
        let mut out = Vec::new();
        let mut j = if s == 0 { usize::MAX } else { self.last[s] };
        while s != 0 {
            out.push(j);
            let from = self.before[s * self.c + j];
            s &= !(1 << j);
            j = usize::from(from);
        }
        out.reverse();
        out
    }
}
