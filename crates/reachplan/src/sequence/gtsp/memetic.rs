//! Recombination of the [`super::Lns`] starts' routes (in the manner of Gutin and Karapetyan's
//! memetic GTSP algorithm, 2010): a child takes a stretch of one parent and the other sets in the
//! other parent's order, has its nodes chosen again and is improved by the annealing search; the
//! cheapest distinct routes of parents and children form the next generation.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::{Closed, Costs};

/// A child of the cycles `a` and `b` (the same sets): a stretch of a third to two thirds of `a`,
/// then the other sets in `b`'s cyclic order from the set that follows the stretch in `a`, each
/// with its node in `b`.
pub(super) fn crossover<C: Costs>(
    form: &Closed<C>,
    a: &[usize],
    b: &[usize],
    rng: &mut ChaCha8Rng,
) -> Vec<usize> {
    let m = a.len();
    if m < 4 {
        return a.to_vec();
    }
    let len = rng.random_range(m / 3..=(2 * m) / 3).max(1);
    let i = rng.random_range(0..m);
    let mut taken = vec![false; form.sets.len()];
    let mut child = Vec::with_capacity(m);
    for k in 0..len {
        let v = a[(i + k) % m];
        taken[form.set_of[v]] = true;
        child.push(v);
    }
    let next = form.set_of[a[(i + len) % m]];
    let from = b.iter().position(|&v| form.set_of[v] == next).unwrap_or(0);
    child.extend((0..m).map(|k| b[(from + k) % m]).filter(|&v| !taken[form.set_of[v]]));
    with_fixed_ends(form, child)
}

/// `cycle` with an open path's fixed first and last sets moved next to its dummy (just after
/// and just before it), so that the cycle uses no forbidden edge; a closed tour as it is.
fn with_fixed_ends<C: Costs>(form: &Closed<C>, mut cycle: Vec<usize>) -> Vec<usize> {
    let Some((first, last)) = form.ends() else { return cycle };
    let dummy = form.sets[form.sets.len() - 1][0];
    let take = |cycle: &mut Vec<usize>, set: Option<usize>| {
        let i = set.and_then(|s| cycle.iter().position(|&v| form.set_of[v] == s && v != dummy))?;
        Some(cycle.remove(i))
    };
    let (a, b) = (take(&mut cycle, first), take(&mut cycle, last));
    let d = cycle.iter().position(|&v| v == dummy).expect("an open path's cycle holds its dummy");
    cycle.splice(d + 1..d + 1, a);
    cycle.splice(d..d, b);
    cycle
}

/// The `keep` cheapest of `pool` (cycle, cost, iterations) with distinct costs (a route found
/// twice is kept once), cheapest first; ties in cost keep the earlier entry.
pub(super) fn survivors(mut pool: Vec<(Vec<usize>, f64)>, keep: usize) -> Vec<(Vec<usize>, f64)> {
    pool.sort_by(|x, y| x.1.total_cmp(&y.1));
    let mut out: Vec<(Vec<usize>, f64)> = Vec::with_capacity(keep);
    for r in pool {
        if out.len() == keep {
            break;
        }
        if out.last().is_none_or(|l| (r.1 - l.1).abs() > 1e-9 * r.1.abs().max(1.0)) {
            out.push(r);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;
    use rand::seq::SliceRandom;

    use super::super::{CostMatrix, GtspProblem, Route};
    use super::*;

    /// Random cycles of a problem with 12 sets of 3 nodes (an open path's dummy included).
    fn cycles(route: Route, seed: u64) -> (GtspProblem<CostMatrix>, Vec<Vec<usize>>) {
        let n = 36;
        let costs = CostMatrix::new(n, (0..n * n).map(|k| ((k * 7919) % 101) as f64).collect()).unwrap();
        let sets: Vec<Vec<usize>> = (0..12).map(|s| (3 * s..3 * s + 3).collect()).collect();
        let p = GtspProblem::new(costs, sets, route).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let out = (0..2)
            .map(|_| {
                let mut order: Vec<usize> = (0..12).map(|s| 3 * s + rng.random_range(0..3)).collect();
                order.shuffle(&mut rng);
                order.push(n); // the dummy (dropped again for a closed tour)
                if route == Route::Closed {
                    order.pop();
                }
                order
            })
            .collect();
        (p, out)
    }

    #[test]
    fn a_child_visits_every_set_once_and_keeps_a_stretch_of_its_first_parent() {
        let open = Route::Open { start: Some(2), end: Some(7) };
        for (seed, route) in (0..40u64).zip([Route::Closed, open].into_iter().cycle()) {
            let (p, parents) = cycles(route, seed);
            let form = Closed::of(&p);
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let child = crossover(&form, &parents[0], &parents[1], &mut rng);
            let mut sets: Vec<usize> = child.iter().map(|&v| form.set_of[v]).collect();
            sets.sort_unstable();
            assert_eq!(sets, (0..form.sets.len()).collect::<Vec<_>>(), "seed {seed}: {child:?}");
            assert!(form.cycle_cost(&child) < super::super::FORBIDDEN, "seed {seed}: a forbidden edge");
            p.check_route(&form.to_route(&child)).unwrap();
            // Every node comes from a parent: a third of the sets (4) or more in a's order with
            // a's nodes, the rest with b's.
            let from_a = child.iter().filter(|v| parents[0].contains(v)).count();
            assert!(from_a >= 4 && child.iter().all(|v| parents[0].contains(v) || parents[1].contains(v)));
        }
    }

    #[test]
    fn the_survivors_are_the_cheapest_distinct_routes() {
        let pool = vec![(vec![1], 3.0), (vec![2], 1.0), (vec![3], 3.0), (vec![4], 2.0), (vec![5], 1.0)];
        let kept = survivors(pool, 3);
        let got: Vec<(usize, f64)> = kept.iter().map(|(r, c)| (r[0], *c)).collect();
        assert_eq!(got, vec![(2, 1.0), (4, 2.0), (1, 3.0)]);
    }
}
