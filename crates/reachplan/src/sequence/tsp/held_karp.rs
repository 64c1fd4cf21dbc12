//! Held–Karp: the exact dynamic programme over subsets behind [`HeldKarp`](super::HeldKarp).
//!
//! - **Input**: an [`Aug`] of `big_n` nodes (the caller keeps `big_n − 1 ≤ 17`, so that a
//!   predecessor fits in a byte and the tables in memory).
//! - **Output**: an optimal cycle over all `big_n` nodes, node 0 first (a forbidden dummy edge
//!   is infinitely long, so the cycle uses none when a route exists).
//! - **Complexity**: `O(2ⁿ n²)` time, `O(2ⁿ n)` memory (`n = big_n − 1`).
//! - **Failure**: none.

use super::Metric;
use super::augment::Aug;

/// Held–Karp over the cycle of all `big_n` nodes, node 0 fixed first.
pub(super) fn held_karp<M: Metric>(aug: &Aug<M>) -> Vec<u32> {
    let big = aug.big_n;
    let m = big - 1;
    let dm: Vec<f64> = (0..big * big).map(|k| aug.d((k / big) as u32, (k % big) as u32)).collect();
    let dd = |i: usize, j: usize| dm[i * big + j];
    let full = (1usize << m) - 1;
    let mut dp = vec![f64::INFINITY; (full + 1) * m];
    let mut parent = vec![u8::MAX; (full + 1) * m];
    for j in 0..m {
        dp[(1 << j) * m + j] = dd(0, j + 1);
    }
    for mask in 1..=full {
        for j in 0..m {
            if mask & (1 << j) == 0 {
                continue;
            }
            let v = dp[mask * m + j];
            if !v.is_finite() {
                continue;
            }
            for k in 0..m {
                if mask & (1 << k) != 0 {
                    continue;
                }
                let nm = mask | (1 << k);
                let c = v + dd(j + 1, k + 1);
                if c < dp[nm * m + k] {
                    dp[nm * m + k] = c;
                    parent[nm * m + k] = j as u8;
                }
            }
        }
    }
    let mut last = 0;
    let mut best = f64::INFINITY;
    for j in 0..m {
        let c = dp[full * m + j] + dd(j + 1, 0);
        if c < best {
            best = c;
            last = j;
        }
    }
    let mut rev = Vec::with_capacity(big);
    let mut mask = full;
    let mut j = last;
    loop {
        rev.push(j as u32 + 1);
        let pj = parent[mask * m + j];
        mask &= !(1 << j);
        if pj == u8::MAX || mask == 0 {
            break;
        }
        j = pj as usize;
    }
    rev.push(0);
    rev.reverse();
    rev
}
