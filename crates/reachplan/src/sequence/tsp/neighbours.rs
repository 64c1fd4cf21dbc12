//! Neighbour lists: the `k` nearest nodes of every node of the augmented problem.
//!
//! - **Input**: an [`Aug`] and `k`.
//! - **Output**: [`Neighbours`]: for each node its `k` nearest other nodes at a finite distance,
//!   and for planar points also the [`QUADRANT_NEIGHBOURS`] nearest in each quadrant around it,
//!   nearest first (ties: the lower index; with the grid, ties between equal rounded distances
//!   may be broken differently), with their distances.
//! - **Complexity**: `O(n²)` distance evaluations in general; `O(Σ candidates)` for metrics with
//!   [`candidates`](super::Metric::candidates); for metrics with
//!   [`planar_points`](super::Metric::planar_points) and more than 64 nodes, a uniform grid
//!   ([`Grid`], about two points per cell) finds them in about `O(n k)`. Memory `O(n k)`; no
//!   `n × n` matrix is stored.
//! - **Failure**: none.

use super::Metric;
use super::augment::Aug;

/// The `k` nearest nodes of every node (finite distances only), nearest first.
pub(super) struct Neighbours {
    start: Vec<u32>,
    node: Vec<u32>,
    dist: Vec<f64>,
}

impl Neighbours {
    pub(super) fn new<M: Metric>(aug: &Aug<M>, k: usize) -> Self {
        let big = aug.big_n;
        let k = k.min(big.saturating_sub(1));
        let grid = aug.m.planar_points().filter(|p| p.len() == aug.n && p.len() > 64).map(|p| Grid::new(&p));
        let mut start = Vec::with_capacity(big + 1);
        let mut node = Vec::with_capacity(big * k);
        let mut dist = Vec::with_capacity(big * k);
        // The k best so far, sorted by (distance, index); candidates come in index order, so a
        // tie never displaces an earlier node.
        let mut top: Vec<(f64, u32)> = Vec::with_capacity(k + 1);
        let offer = |top: &mut Vec<(f64, u32)>, dj: f64, j: u32| {
            if !dj.is_finite() || (top.len() == k && dj >= top[k - 1].0) {
                return;
            }
            let at = top.partition_point(|x| x.0 <= dj);
            if top.len() == k {
                top.pop();
            }
            top.insert(at, (dj, j));
        };
        let mut near = Vec::with_capacity(k);
        start.push(0);
        for i in 0..big as u32 {
            top.clear();
            if k > 0 {
                match &grid {
                    Some(g) if (i as usize) < aug.n => {
                        g.nearest(i, k, &mut near);
                        for &j in &near {
                            offer(&mut top, aug.d(i, j), j);
                        }
                        for j in aug.n as u32..big as u32 {
                            offer(&mut top, aug.d(i, j), j);
                        }
                        // The nearest in each quadrant, so that a node of a tight cluster also
                        // sees the clusters around it.
                        g.quadrant_nearest(i, QUADRANT_NEIGHBOURS, &mut near);
                        for &j in &near {
                            let dj = aug.d(i, j);
                            if dj.is_finite() && !top.iter().any(|x| x.1 == j) {
                                let at = top.partition_point(|x| (x.0, x.1) <= (dj, j));
                                top.insert(at, (dj, j));
                            }
                        }
                    }
                    _ => match aug.m.candidates().filter(|c| c.len() == aug.n && (i as usize) < aug.n) {
                        Some(lists) => {
                            near.clear();
                            near.extend(lists[i as usize].iter().map(|&j| j as u32).filter(|&j| j != i));
                            near.sort_unstable();
                            near.dedup();
                            for &j in &near {
                                offer(&mut top, aug.d(i, j), j);
                            }
                            for j in aug.n as u32..big as u32 {
                                offer(&mut top, aug.d(i, j), j);
                            }
                        }
                        None => {
                            for j in (0..big as u32).filter(|&j| j != i) {
                                offer(&mut top, aug.d(i, j), j);
                            }
                        }
                    },
                }
            }
            node.extend(top.iter().map(|x| x.1));
            dist.extend(top.iter().map(|x| x.0));
            start.push(node.len() as u32);
        }
        Self { start, node, dist }
    }

    #[inline]
    pub(super) fn of(&self, v: u32) -> (&[u32], &[f64]) {
        let (a, b) = (self.start[v as usize] as usize, self.start[v as usize + 1] as usize);
        (&self.node[a..b], &self.dist[a..b])
    }
}

/// For planar points, each node also lists this many nearest nodes per quadrant around it (when
/// they are not among its `k` nearest already), as LKH's quadrant candidates do: on clustered
/// instances the `k` nearest all lie in the node's own cluster. Measured on TSPLIB's fl1577
/// (clusters of coincident points), ILS in 2 s: 13.3 % above the optimum without them, 3.5 % with
/// them (fl417 2.2 → 0.0 %, fl1400 3.2 → 1.0 %).
const QUADRANT_NEIGHBOURS: usize = 2;

/// A uniform grid over planar points, about two points per cell, for k-nearest queries.
struct Grid {
    pts: Vec<[f64; 2]>,
    lo: [f64; 2],
    cell: f64,
    side: [usize; 2],
    start: Vec<u32>,
    items: Vec<u32>,
}

impl Grid {
    fn new(pts: &[[f64; 2]]) -> Self {
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for p in pts {
            for a in 0..2 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
        let (w, h) = ((hi[0] - lo[0]).max(0.0), (hi[1] - lo[1]).max(0.0));
        let cells = (pts.len() as f64 / 2.0).max(1.0);
        let mut cell = ((w * h) / cells).sqrt();
        if !(cell.is_finite() && cell > 0.0) {
            cell = (w.max(h) / cells).max(1e-300);
        }
        let side = [((w / cell) as usize + 1).min(1 << 15), ((h / cell) as usize + 1).min(1 << 15)];
        let cell = cell.max(w / side[0] as f64).max(h / side[1] as f64);
        let mut g = Self { pts: pts.to_vec(), lo, cell, side, start: Vec::new(), items: Vec::new() };
        let mut count = vec![0u32; side[0] * side[1] + 1];
        let cells_of: Vec<usize> = pts.iter().map(|p| g.cell_of(p)).collect();
        for &c in &cells_of {
            count[c + 1] += 1;
        }
        for c in 0..side[0] * side[1] {
            count[c + 1] += count[c];
        }
        let mut fill = count.clone();
        g.items = vec![0; pts.len()];
        for (i, &c) in cells_of.iter().enumerate() {
            g.items[fill[c] as usize] = i as u32;
            fill[c] += 1;
        }
        g.start = count;
        g
    }

    fn coord(&self, p: &[f64; 2], a: usize) -> usize {
        (((p[a] - self.lo[a]) / self.cell) as usize).min(self.side[a] - 1)
    }

    /// Calls `f` with every point in the cells of ring `r` around cell `(cx, cy)` (the cells at
    /// Chebyshev distance `r`; the cell itself for `r = 0`) that lie in the grid.
    fn for_ring(&self, cx: isize, cy: isize, r: isize, mut f: impl FnMut(u32)) {
        for y in cy - r..=cy + r {
            if y < 0 || y >= self.side[1] as isize {
                continue;
            }
            let ring_row = y == cy - r || y == cy + r;
            let step = if ring_row || r == 0 { 1 } else { 2 * r };
            let mut x = cx - r;
            while x <= cx + r {
                if x >= 0 && x < self.side[0] as isize {
                    let c = y as usize * self.side[0] + x as usize;
                    for &j in &self.items[self.start[c] as usize..self.start[c + 1] as usize] {
                        f(j);
                    }
                }
                x += step;
            }
        }
    }

    fn cell_of(&self, p: &[f64; 2]) -> usize {
        self.coord(p, 1) * self.side[0] + self.coord(p, 0)
    }

    /// The `k` nearest other points of point `i` by Euclidean distance (ties: lower index), in
    /// `out`, nearest first.
    fn nearest(&self, i: u32, k: usize, out: &mut Vec<u32>) {
        let p = self.pts[i as usize];
        let (cx, cy) = (self.coord(&p, 0) as isize, self.coord(&p, 1) as isize);
        let mut top: Vec<(f64, u32)> = Vec::with_capacity(k + 1);
        let max_r = self.side[0].max(self.side[1]) as isize;
        for r in 0..=max_r {
            // Every point in ring r is at least (r − 1) cells away.
            if top.len() == k {
                let reach = (r - 1).max(0) as f64 * self.cell;
                if reach * reach > top[k - 1].0 {
                    break;
                }
            }
            self.for_ring(cx, cy, r, |j| {
                if j != i {
                    let q = self.pts[j as usize];
                    keep_smallest(&mut top, k, ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2), j));
                }
            });
        }
        out.clear();
        out.extend(top.iter().map(|x| x.1));
    }

    /// The `q` nearest other points of point `i` in each of the four quadrants around it (points
    /// at the same place belong to none), in `out`, quadrant by quadrant, nearest first.
    fn quadrant_nearest(&self, i: u32, q: usize, out: &mut Vec<u32>) {
        let p = self.pts[i as usize];
        let (cx, cy) = (self.coord(&p, 0) as isize, self.coord(&p, 1) as isize);
        let mut top: [Vec<(f64, u32)>; 4] = Default::default();
        let max_r = self.side[0].max(self.side[1]) as isize;
        for r in 0..=max_r {
            let reach = (r - 1).max(0) as f64 * self.cell;
            if top.iter().all(|t| t.len() == q && reach * reach > t[q - 1].0) {
                break;
            }
            self.for_ring(cx, cy, r, |j| {
                let o = self.pts[j as usize];
                let (dx, dy) = (o[0] - p[0], o[1] - p[1]);
                let quadrant = match (dx, dy) {
                    _ if dx == 0.0 && dy == 0.0 => return,
                    _ if dx > 0.0 && dy >= 0.0 => 0,
                    _ if dx <= 0.0 && dy > 0.0 => 1,
                    _ if dx < 0.0 && dy <= 0.0 => 2,
                    _ => 3,
                };
                keep_smallest(&mut top[quadrant], q, (dx * dx + dy * dy, j));
            });
        }
        out.clear();
        out.extend(top.iter().flatten().map(|x| x.1));
    }
}

/// Inserts `x` into `top`, ascending and at most `k` long, if it is among the `k` smallest.
fn keep_smallest(top: &mut Vec<(f64, u32)>, k: usize, x: (f64, u32)) {
    if top.len() == k && x >= top[k - 1] {
        return;
    }
    let at = top.partition_point(|&y| y < x);
    if top.len() == k {
        top.pop();
    }
    top.insert(at, x);
}

#[cfg(test)]
mod tests {
    use super::super::{Euclidean, TourProblem};
    use super::*;

    #[test]
    fn a_node_of_a_stack_of_coincident_points_sees_the_stacks_in_every_quadrant() {
        // 30 points at each of five places, as TSPLIB's fl instances stack holes: the 10 nearest
        // of a node at the origin are its own place, and the quadrants (which skip points at
        // the same place) reach the four places around it.
        let places = [[0.0, 0.0], [50.0, 20.0], [-30.0, 60.0], [-40.0, -10.0], [10.0, -70.0]];
        let pts: Vec<[f64; 2]> = places.iter().flat_map(|&c| std::iter::repeat_n(c, 30)).collect();
        let m = Euclidean::new(pts);
        let p = TourProblem::closed(&m);
        let aug = Aug::new(&p);
        let nb = Neighbours::new(&aug, 10);
        for v in 0..30u32 {
            let (ns, ds) = nb.of(v);
            assert!(ds.windows(2).all(|w| w[0] <= w[1]), "node {v}: not nearest first");
            assert_eq!(ns.iter().filter(|&&j| (j as usize) < 30).count(), 10, "node {v}: its 10 nearest");
            for place in 1..5 {
                let seen = ns.iter().filter(|&&j| j as usize / 30 == place).count();
                assert_eq!(seen, QUADRANT_NEIGHBOURS, "node {v} lists {seen} nodes of place {place}");
            }
        }
    }
}
