//! A k-d tree over joint vectors, for the cheapest edges out of a configuration under a
//! [`JointMetric`].
//!
//! - **Input**: points, each a joint vector tagged with its set (a target's configurations form
//!   one set), and the metric.
//! - **Query**: [`JointTree::cheapest_pair`], the sum of the two cheapest edges from a joint
//!   vector to points of other sets, exact below a cap (at least the cap otherwise).
//! - **Algorithm**: median splits on the joint whose spread costs most to cross; a query visits
//!   subtrees best first by the cost of crossing the gap to their bounding box alone
//!   (`max_j joint_cost(j, gap_j)`, below the cost of any point inside for every
//!   [`JointMetric`]), and stops when that exceeds the second cheapest edge found or when no pair
//!   below the cap can remain.
//! - **Complexity**: `O(N log N)` to build; a query is `O(log N)` for well-separated points and
//!   `O(N)` at worst.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use super::config_path::JointMetric;
use crate::robot::Joints;

/// Points per leaf.
const LEAF: usize = 8;

/// A node: the bounding box of its points `start..end` (of the tree's order) and its children.
#[derive(Debug)]
struct Node {
    lo: Joints,
    hi: Joints,
    start: usize,
    end: usize,
    children: Option<(usize, usize)>,
}

/// The tree (see the module doc).
#[derive(Debug)]
pub struct JointTree<'m> {
    metric: &'m JointMetric,
    /// The points in tree order: (set, joints).
    points: Vec<(usize, Joints)>,
    nodes: Vec<Node>,
}

/// A subtree waiting in a query, cheapest first.
struct Pending(f64, usize);

impl PartialEq for Pending {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}
impl Eq for Pending {}
impl PartialOrd for Pending {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Pending {
    fn cmp(&self, other: &Self) -> Ordering {
        // A max-heap: the smaller bound (then the smaller node) first.
        other.0.total_cmp(&self.0).then(other.1.cmp(&self.1))
    }
}

impl<'m> JointTree<'m> {
    /// The tree of `points` ((set, joints)) under `metric`.
    pub fn new(points: Vec<(usize, Joints)>, metric: &'m JointMetric) -> Self {
        let mut tree = JointTree { metric, points, nodes: Vec::new() };
        if !tree.points.is_empty() {
            tree.build(0, tree.points.len());
        }
        tree
    }

    /// Builds the subtree of points `start..end` and returns its node.
    fn build(&mut self, start: usize, end: usize) -> usize {
        let first = self.points[start].1;
        let (mut lo, mut hi) = (first, first);
        for (_, q) in &self.points[start..end] {
            for j in 0..q.len() {
                lo[j] = lo[j].min(q[j]);
                hi[j] = hi[j].max(q[j]);
            }
        }
        let id = self.nodes.len();
        self.nodes.push(Node { lo, hi, start, end, children: None });
        if end - start > LEAF {
            let spread = |j: usize| self.metric.joint_cost(j, hi[j] - lo[j]);
            let axis =
                (0..lo.len()).max_by(|&a, &b| spread(a).total_cmp(&spread(b)).then(b.cmp(&a))).unwrap_or(0);
            let mid = start + (end - start) / 2;
            self.points[start..end].select_nth_unstable_by(mid - start, |a, b| {
                a.1[axis].total_cmp(&b.1[axis]).then(a.0.cmp(&b.0))
            });
            let left = self.build(start, mid);
            let right = self.build(mid, end);
            self.nodes[id].children = Some((left, right));
        }
        id
    }

    /// What any point of node `n` costs from `q` at least.
    fn reach(&self, n: usize, q: &Joints) -> f64 {
        let node = &self.nodes[n];
        let mut m = 0.0f64;
        for j in 0..q.len() {
            let gap = (node.lo[j] - q[j]).max(q[j] - node.hi[j]).max(0.0);
            m = m.max(self.metric.joint_cost(j, gap));
        }
        m
    }

    /// The two cheapest edges from `q` (of set `set`) to points of other sets, summed; a value
    /// `≥ cap` (and no more than the pair) when the pair is at least `cap`; infinite when there
    /// are fewer than two such points. `cost` is the metric's cost (possibly a faster form).
    pub fn cheapest_pair(
        &self,
        set: usize,
        q: &Joints,
        cap: f64,
        cost: impl Fn(&Joints, &Joints) -> f64,
    ) -> f64 {
        let (mut e1, mut e2) = (f64::INFINITY, f64::INFINITY);
        let mut heap = BinaryHeap::new();
        if !self.nodes.is_empty() {
            heap.push(Pending(self.reach(0, q), 0));
        }
        while let Some(Pending(l, n)) = heap.pop() {
            // Everything left costs at least `l`.
            if l >= e2 || e1.min(l) + e2.min(l) >= cap {
                return e1.min(l) + e2.min(l);
            }
            let node = &self.nodes[n];
            match node.children {
                Some((a, b)) => {
                    heap.push(Pending(self.reach(a, q).max(l), a));
                    heap.push(Pending(self.reach(b, q).max(l), b));
                }
                None => {
                    for (s, p) in &self.points[node.start..node.end] {
                        if *s != set {
                            let c = cost(q, p);
                            if c < e1 {
                                (e1, e2) = (c, e1);
                            } else if c < e2 {
                                e2 = c;
                            }
                        }
                    }
                }
            }
        }
        e1 + e2
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// Brute force: the two cheapest edges to other sets.
    fn brute(points: &[(usize, Joints)], set: usize, q: &Joints, metric: &JointMetric) -> f64 {
        let mut c: Vec<f64> = points.iter().filter(|p| p.0 != set).map(|p| metric.cost(q, &p.1)).collect();
        c.sort_by(f64::total_cmp);
        c.iter().take(2).sum::<f64>() + if c.len() < 2 { f64::INFINITY } else { 0.0 }
    }

    #[test]
    fn the_cheapest_pair_is_the_brute_force_one_below_the_cap_and_at_least_the_cap_above() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        let metrics = [
            JointMetric::RestToRest {
                velocity: Joints::from_slice(&[1.0, 1.5, 2.0, 3.0, 3.0, 4.0]),
                acceleration: Joints::from_slice(&[2.0, 3.0, 4.0, 8.0, 8.0, 10.0]),
            },
            JointMetric::MaxTime { velocity: Joints::from_slice(&[1.0, 1.5, 2.0, 3.0, 3.0, 4.0]) },
            JointMetric::WeightedEuclidean { weights: Joints::from_slice(&[4.0, 3.0, 2.0, 1.0, 1.0, 0.5]) },
        ];
        for metric in &metrics {
            for n in [1usize, 2, 9, 40, 300] {
                let points: Vec<(usize, Joints)> = (0..n)
                    .map(|i| {
                        let q: Vec<f64> = (0..6).map(|_| rng.random_range(-3.0..3.0)).collect();
                        (i / 5, Joints::from_slice(&q))
                    })
                    .collect();
                let tree = JointTree::new(points.clone(), metric);
                for (set, q) in points.iter().take(30) {
                    let exact = brute(&points, *set, q, metric);
                    let got = tree.cheapest_pair(*set, q, f64::INFINITY, |a, b| metric.cost(a, b));
                    assert!(exact == got || (exact - got).abs() < 1e-12, "{exact} vs {got}");
                    let cap = exact * rng.random_range(0.3..1.7);
                    let capped = tree.cheapest_pair(*set, q, cap, |a, b| metric.cost(a, b));
                    if exact < cap {
                        assert!((capped - exact).abs() < 1e-12, "below the cap: {capped} vs {exact}");
                    } else {
                        assert!(capped >= cap && capped <= exact + 1e-12, "cap {cap}: {capped} vs {exact}");
                    }
                }
            }
        }
    }
}
