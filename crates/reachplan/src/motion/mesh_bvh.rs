//! The workpiece mesh with a bounding-volume hierarchy made for CAD resolution.
//!
//! - **Input**: vertices and triangles (checked by the caller: indices in range, finite).
//! - **Output**: [`MeshBvh::any`]: whether a test holds for some triangle in the nodes a culling
//!   test lets through, depth first.
//! - **Build**: triangles sorted by the Morton code of their box centres, cut into buckets of
//!   [`LEAF_TRIANGLES`], a complete binary tree over the buckets (implicit, heap order), boxes
//!   merged bottom-up: O(n log n) for the sort, O(n) for the rest. Parry's
//!   [`TriMesh::new`](parry3d_f64::shape::TriMesh::new) builds its BVH by binned splits at
//!   1.5–2.5 µs a triangle, 1.3–2.2 s for the wing at 852 k triangles, more than the whole plan
//!   on the coarse mesh; this build takes 0.25 s there with its oriented boxes (DESIGN.md, #16).
//! - **Culling**: the caller's test sees each node's boxes ([`Node`]): the axis-aligned one and
//!   one along the node's mean normal ([`OrientedBox`]), thin where the surface is, with the
//!   exact segment–box distance and a convex shape's separation from it. Parry's mesh queries
//!   cull by the other shape's box alone, which on a fine mesh lets a long slanted link through
//!   to every triangle in its box.

use glam::{DMat3, DQuat, DVec3};
use parry3d_f64::bounding_volume::{Aabb, BoundingVolume};
use parry3d_f64::math::Pose;
use parry3d_f64::shape::{Cuboid, Triangle};
use rayon::prelude::*;

/// Triangles per leaf bucket.
pub const LEAF_TRIANGLES: usize = 4;

/// A triangle mesh and its hierarchy of boxes.
#[derive(Debug, Clone)]
pub struct MeshBvh {
    vertices: Vec<DVec3>,
    /// Triangles in Morton order of their box centres.
    triangles: Vec<[u32; 3]>,
    /// Boxes of a complete binary tree in heap order (children of `k` at `2k + 1`, `2k + 2`);
    /// the last `buckets` nodes are the leaf buckets, padded with empty boxes.
    nodes: Vec<Aabb>,
    /// The same nodes' boxes along their triangles' own mean normal.
    oriented: Vec<OrientedBox>,
    /// Leaf buckets, a power of two.
    buckets: usize,
}

/// A node of [`MeshBvh`] as its culling tests see it.
#[derive(Debug, Clone, Copy)]
pub struct Node<'a> {
    /// Its axis-aligned box.
    pub aabb: &'a Aabb,
    /// Its box along the mean normal of its triangles.
    pub oriented: &'a OrientedBox,
    /// How many triangles it holds at most.
    pub span: usize,
}

/// A box along axes `(u, v, n)`: `n` a node's mean triangle normal (area-weighted, the
/// normals turned to agree), `(u, v)` = `n.any_orthonormal_pair()`; `[lo, hi]` the extents
/// along them.
///
/// Near a fine, gently curved surface a node's axis-aligned box sticks out of the surface by
/// about its own size wherever the surface is slanted to the axes, and a distance bound by it is
/// loose by as much: every node within that of the nearest passes, more of them the finer the
/// mesh. Along the normal this box is as thick as the surface bends within the node.
#[derive(Debug, Clone, Copy)]
pub struct OrientedBox {
    n: DVec3,
    lo: DVec3,
    hi: DVec3,
}

impl OrientedBox {
    fn axes(&self) -> [DVec3; 3] {
        let (u, v) = self.n.any_orthonormal_pair();
        [u, v, self.n]
    }

    /// The box that holds `points`, along `n`.
    fn around(n: DVec3, points: impl Iterator<Item = DVec3>) -> OrientedBox {
        let mut b = OrientedBox { n, lo: DVec3::splat(f64::INFINITY), hi: DVec3::splat(f64::NEG_INFINITY) };
        let [u, v, n] = b.axes();
        for p in points {
            let x = DVec3::new(u.dot(p), v.dot(p), n.dot(p));
            b.lo = b.lo.min(x);
            b.hi = b.hi.max(x);
        }
        b
    }

    /// Its eight corners (none when it holds nothing).
    fn corners(&self) -> impl Iterator<Item = DVec3> + '_ {
        let [u, v, n] = self.axes();
        let valid = self.lo.cmple(self.hi).all();
        (0..8).filter(move |_| valid).map(move |k| {
            let pick = |bit: usize, lo: f64, hi: f64| if k >> bit & 1 == 1 { hi } else { lo };
            u * pick(0, self.lo.x, self.hi.x)
                + v * pick(1, self.lo.y, self.hi.y)
                + n * pick(2, self.lo.z, self.hi.z)
        })
    }

    /// How far a convex shape lies outside this box along one of the box's axes or of
    /// `more` (unit vectors, each with the shape's least and greatest projection on it; 0 when
    /// the projections overlap on all): a lower bound of its distance from anything in the box,
    /// as projection onto a line shortens no distance. `support(d)` is the shape's farthest
    /// point along `d`. Stops once it reaches `enough`.
    pub fn separation(
        &self,
        support: impl Fn(DVec3) -> DVec3,
        more: &[(DVec3, f64, f64)],
        enough: f64,
    ) -> f64 {
        let axes = self.axes();
        // The shape's own axes first: no support point to find.
        let mut gap = self.gap_along(&axes, more, enough);
        if gap >= enough {
            return gap;
        }
        // The normal first: near a surface it is the axis that separates most often.
        for k in [2, 0, 1] {
            let e = axes[k];
            gap = gap.max(self.lo[k] - e.dot(support(e))).max(e.dot(support(-e)) - self.hi[k]);
            if gap >= enough {
                return gap;
            }
        }
        gap
    }

    /// [`OrientedBox::separation`] along the axes of `more` alone (no support point needed).
    pub fn separation_along(&self, more: &[(DVec3, f64, f64)], enough: f64) -> f64 {
        self.gap_along(&self.axes(), more, enough)
    }

    /// [`OrientedBox::separation_along`] with the box's axes ([`OrientedBox::axes`]) given.
    fn gap_along(&self, axes: &[DVec3; 3], more: &[(DVec3, f64, f64)], enough: f64) -> f64 {
        let centre = (self.lo + self.hi) * 0.5;
        let half = (self.hi - self.lo) * 0.5;
        let mut gap = 0.0f64;
        for &(e, least, most) in more {
            // The box's extent along `e`.
            let local = DVec3::new(axes[0].dot(e), axes[1].dot(e), axes[2].dot(e));
            let (mid, reach) = (centre.dot(local), half.dot(local.abs()));
            gap = gap.max(mid - reach - most).max(least - (mid + reach));
            if gap >= enough {
                return gap;
            }
        }
        gap
    }

    /// Half its diagonal (0 when it holds nothing).
    pub fn radius(&self) -> f64 {
        if self.lo.cmple(self.hi).all() { 0.5 * (self.hi - self.lo).length() } else { 0.0 }
    }

    /// This box as a parry cuboid at its pose (`None` when it holds nothing).
    pub fn cuboid(&self) -> Option<(Pose, Cuboid)> {
        if !self.lo.cmple(self.hi).all() {
            return None;
        }
        let [u, v, n] = self.axes();
        let rot = DQuat::from_mat3(&DMat3::from_cols(u, v, n));
        let centre = (self.lo + self.hi) * 0.5;
        let at = u * centre.x + v * centre.y + n * centre.z;
        Some((Pose::from_parts(at, rot), Cuboid::new((self.hi - self.lo) * 0.5)))
    }

    /// The squared distance between segment `a`–`b` and this box (0 where they meet).
    pub fn segment_distance_squared(&self, a: DVec3, b: DVec3) -> f64 {
        self.segment_distance_squared_within(a, b, f64::INFINITY).unwrap_or(f64::INFINITY)
    }

    /// [`OrientedBox::segment_distance_squared`] where the segment may come within `reach` of
    /// the box; `None` where both its ends lie beyond one of the box's faces by more than that.
    pub fn segment_distance_squared_within(&self, a: DVec3, b: DVec3, reach: f64) -> Option<f64> {
        let [u, v, n] = self.axes();
        let local = |p: DVec3| DVec3::new(u.dot(p), v.dot(p), n.dot(p));
        let (a, b) = (local(a), local(b));
        let beyond = a.min(b).cmpgt(self.hi + reach).any() || a.max(b).cmplt(self.lo - reach).any();
        (!beyond).then(|| segment_box_distance_squared(a, b, self.lo, self.hi))
    }
}

/// The squared distance between segment `a`–`b` and the box `[lo, hi]` (0 where they meet).
///
/// Along the segment, `a + t (b - a)`, the squared distance is a sum over the axes of the
/// squared excess beyond the box's slab, a convex quadratic between the `t` where the segment
/// crosses a slab's plane: minimised on each such piece in closed form.
pub fn segment_box_distance_squared(a: DVec3, b: DVec3, lo: DVec3, hi: DVec3) -> f64 {
    let d = b - a;
    let mut cuts = [0.0f64; 8];
    let mut n = 1;
    for k in 0..3 {
        if d[k] != 0.0 {
            for plane in [lo[k], hi[k]] {
                let t = (plane - a[k]) / d[k];
                if t > 0.0 && t < 1.0 {
                    cuts[n] = t;
                    n += 1;
                }
            }
        }
    }
    cuts[n] = 1.0;
    n += 1;
    let cuts = &mut cuts[..n];
    cuts.sort_unstable_by(f64::total_cmp);
    let mut best = f64::INFINITY;
    for w in cuts.windows(2) {
        let (t0, t1) = (w[0], w[1]);
        let mid = a + d * (0.5 * (t0 + t1));
        // On this piece, excess_k(t) = c_k + g_k t on the axes outside their slab.
        let (mut cc, mut cg, mut gg) = (0.0, 0.0, 0.0);
        let mut terms = [(0.0f64, 0.0f64); 3];
        for k in 0..3 {
            let (c, g) = if mid[k] < lo[k] {
                (lo[k] - a[k], -d[k])
            } else if mid[k] > hi[k] {
                (a[k] - hi[k], d[k])
            } else {
                continue;
            };
            terms[k] = (c, g);
            cc += c * c;
            cg += c * g;
            gg += g * g;
        }
        if gg == 0.0 && cc == 0.0 {
            return 0.0;
        }
        let t = if gg > 0.0 { (-cg / gg).clamp(t0, t1) } else { t0 };
        // Evaluated term by term (not as cc + 2 cg t + gg t², which cancels near the minimum).
        let at: f64 = terms.iter().map(|&(c, g)| (c + g * t) * (c + g * t)).sum();
        best = best.min(at);
    }
    best
}

impl MeshBvh {
    /// Builds the hierarchy. `triangles` must index into `vertices`.
    pub fn new(vertices: &[DVec3], triangles: &[[u32; 3]]) -> Self {
        let corners = |t: &[u32; 3]| t.map(|i| vertices[i as usize]);
        let boxes: Vec<Aabb> =
            triangles.par_iter().map(|t| Triangle::from(corners(t)).local_aabb()).collect();
        let all = boxes.iter().fold(Aabb::new_invalid(), |a, b| a.merged(b));
        let size = (all.maxs - all.mins).max(DVec3::splat(f64::MIN_POSITIVE));
        // 21 bits an axis, interleaved.
        let morton = |b: &Aabb| {
            let u = ((b.center() - all.mins) / size * ((1u64 << 21) - 1) as f64).as_u64vec3();
            spread(u.x) | spread(u.y) << 1 | spread(u.z) << 2
        };
        let mut order: Vec<(u64, u32)> =
            boxes.par_iter().enumerate().map(|(i, b)| (morton(b), i as u32)).collect();
        order.par_sort_unstable();
        let buckets = triangles.len().div_ceil(LEAF_TRIANGLES).max(1).next_power_of_two();
        let mut nodes = vec![Aabb::new_invalid(); 2 * buckets - 1];
        nodes[buckets - 1..].par_iter_mut().zip(order.par_chunks(LEAF_TRIANGLES)).for_each(
            |(node, chunk)| {
                *node = chunk.iter().fold(Aabb::new_invalid(), |a, &(_, i)| a.merged(&boxes[i as usize]));
            },
        );
        for k in (0..buckets - 1).rev() {
            nodes[k] = nodes[2 * k + 1].merged(&nodes[2 * k + 2]);
        }
        let triangles: Vec<[u32; 3]> = order.par_iter().map(|&(_, i)| triangles[i as usize]).collect();
        let oriented = oriented_boxes(vertices, &triangles, buckets);
        MeshBvh { vertices: vertices.to_vec(), triangles, nodes, oriented, buckets }
    }

    /// The number of triangles.
    pub fn len(&self) -> usize {
        self.triangles.len()
    }

    /// Whether the mesh has no triangle.
    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    /// Whether `hit` holds for a triangle of a leaf that `near` lets through with every node
    /// above it (`near` sees a node's boxes; empty nodes are skipped). Stops at the first hit.
    pub fn any(&self, near: impl Fn(Node) -> bool, hit: impl FnMut(&Triangle) -> bool) -> bool {
        // One key for all: the children in heap order, as a depth-first walk takes them.
        self.any_nearest_first(|b| near(b).then_some(0.0), hit)
    }

    /// [`MeshBvh::any`] nearest first: `near` gives a node it lets through a key (its distance,
    /// say), and of two children let through the one with the smaller key is visited first, so
    /// that a search for the nearest triangle finds near ones early and prunes more.
    pub fn any_nearest_first(
        &self,
        near: impl Fn(Node) -> Option<f64>,
        mut hit: impl FnMut(&Triangle) -> bool,
    ) -> bool {
        if self.triangles.is_empty() {
            return false;
        }
        let keyed = |k: usize| {
            let b = &self.nodes[k];
            let span = (self.buckets >> (k + 1).ilog2()) * LEAF_TRIANGLES;
            if b.mins.x > b.maxs.x { None } else { near(Node { aabb: b, oriented: &self.oriented[k], span }) }
        };
        let mut stack = Vec::with_capacity(64);
        if keyed(0).is_some() {
            stack.push(0usize);
        }
        while let Some(k) = stack.pop() {
            if k + 1 >= self.buckets {
                let first = (k + 1 - self.buckets) * LEAF_TRIANGLES;
                let last = (first + LEAF_TRIANGLES).min(self.triangles.len());
                for t in &self.triangles[first..last] {
                    if hit(&Triangle::from(t.map(|i| self.vertices[i as usize]))) {
                        return true;
                    }
                }
                continue;
            }
            // The children as they are let through (their keys asked now, with what the
            // triangles so far have taught `near`), the nearer on top.
            match (keyed(2 * k + 1), keyed(2 * k + 2)) {
                (Some(l), Some(r)) if r < l => stack.extend([2 * k + 1, 2 * k + 2]),
                (Some(_), Some(_)) => stack.extend([2 * k + 2, 2 * k + 1]),
                (Some(_), None) => stack.push(2 * k + 1),
                (None, Some(_)) => stack.push(2 * k + 2),
                (None, None) => {}
            }
        }
        false
    }
}

/// Nodes over at most this many triangles get their oriented box from their vertices; those
/// above, from their children's boxes' corners (a looser box, found in O(1) a node).
const EXACT_TRIANGLES: usize = 256;

/// The oriented box of every node of the complete tree over `buckets` leaf buckets of
/// `triangles` (in heap order, as [`MeshBvh`]'s nodes).
fn oriented_boxes(vertices: &[DVec3], triangles: &[[u32; 3]], buckets: usize) -> Vec<OrientedBox> {
    let corners = |t: &[u32; 3]| t.map(|i| vertices[i as usize]);
    let area_normal = |t: &[u32; 3]| {
        let [a, b, c] = corners(t);
        (b - a).cross(c - a)
    };
    // The normals of a node's triangles turned to agree with the largest, summed (a node over
    // both skins of a thin wing would otherwise have none).
    let agreeing = |ns: &[DVec3]| {
        let big = ns.iter().copied().max_by(|p, q| p.length_squared().total_cmp(&q.length_squared()));
        let big = big.unwrap_or(DVec3::ZERO);
        ns.iter().fold(DVec3::ZERO, |s, &n| if n.dot(big) < 0.0 { s - n } else { s + n })
    };
    // The triangles of node `k` (the `i`-th of its level, over `width` buckets).
    let range = |k: usize| {
        let level = (k + 1).ilog2();
        let width = buckets >> level;
        let i = k + 1 - (1 << level);
        let first = (i * width * LEAF_TRIANGLES).min(triangles.len());
        (first, ((i + 1) * width * LEAF_TRIANGLES).min(triangles.len()), width)
    };
    let n_nodes = 2 * buckets - 1;
    let mut sums = vec![DVec3::ZERO; n_nodes];
    sums[buckets - 1..].par_iter_mut().enumerate().for_each(|(k, sum)| {
        let first = (k * LEAF_TRIANGLES).min(triangles.len());
        let last = (first + LEAF_TRIANGLES).min(triangles.len());
        let mut ns = [DVec3::ZERO; LEAF_TRIANGLES];
        for (n, t) in ns.iter_mut().zip(&triangles[first..last]) {
            *n = area_normal(t);
        }
        *sum = agreeing(&ns[..last - first]);
    });
    for k in (0..buckets - 1).rev() {
        sums[k] = agreeing(&[sums[2 * k + 1], sums[2 * k + 2]]);
    }
    let normal = |k: usize| sums[k].try_normalize().unwrap_or(DVec3::Z);
    let empty =
        OrientedBox { n: DVec3::Z, lo: DVec3::splat(f64::INFINITY), hi: DVec3::splat(f64::NEG_INFINITY) };
    let mut boxes = vec![empty; n_nodes];
    // The nodes from their vertices: those of the levels over at most EXACT_TRIANGLES, the
    // last ones in heap order.
    let top_exact = (buckets * LEAF_TRIANGLES / EXACT_TRIANGLES).max(1).next_power_of_two().min(buckets) - 1;
    boxes[top_exact..].par_iter_mut().enumerate().for_each(|(j, b)| {
        let (first, last, _) = range(top_exact + j);
        if first < last {
            *b = OrientedBox::around(normal(top_exact + j), triangles[first..last].iter().flat_map(corners));
        }
    });
    // Those above from their children's corners.
    for k in (0..top_exact).rev() {
        let (first, last, width) = range(k);
        debug_assert!(width * LEAF_TRIANGLES > EXACT_TRIANGLES);
        if first < last {
            let (l, r) = (boxes[2 * k + 1], boxes[2 * k + 2]);
            boxes[k] = OrientedBox::around(normal(k), l.corners().chain(r.corners()));
        }
    }
    boxes
}

/// The low 21 bits of `x`, two zero bits after each.
fn spread(x: u64) -> u64 {
    let mut x = x & 0x1f_ffff;
    x = (x | x << 32) & 0x1f_0000_0000_ffff;
    x = (x | x << 16) & 0x1f_0000_ff00_00ff;
    x = (x | x << 8) & 0x100f_00f0_0f00_f00f;
    x = (x | x << 4) & 0x10c3_0c30_c30c_30c3;
    (x | x << 2) & 0x1249_2492_4924_9249
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spread_interleaves() {
        assert_eq!(spread(0b111), 0b1001001);
        assert_eq!(spread(0x1f_ffff).count_ones(), 21);
    }

    #[test]
    fn any_finds_what_a_scan_finds() {
        let m = crate::task::scenarios::wing_mesh().subdivided(2);
        let bvh = MeshBvh::new(&m.vertices, &m.triangles);
        assert_eq!(bvh.len(), m.triangles.len());
        for k in 0..200 {
            let p = m.vertices[(k * 97) % m.vertices.len()] + DVec3::new(0.013, -0.007, 0.011);
            let q = Aabb::new(p - DVec3::splat(0.01), p + DVec3::splat(0.01));
            let scan = m
                .triangles
                .iter()
                .any(|t| Triangle::from(t.map(|i| m.vertices[i as usize])).local_aabb().intersects(&q));
            assert_eq!(bvh.any(|n| n.aabb.intersects(&q), |t| t.local_aabb().intersects(&q)), scan);
        }
    }

    #[test]
    fn an_oriented_box_holds_its_triangles_and_is_thin_on_a_fine_surface() {
        let m = crate::task::scenarios::wing_mesh().subdivided(3);
        let bvh = MeshBvh::new(&m.vertices, &m.triangles);
        let (mut thin, mut leaves) = (0, 0);
        for k in 0..bvh.nodes.len() {
            let level = (k + 1).ilog2();
            let width = bvh.buckets >> level;
            let i = k + 1 - (1 << level);
            let first = (i * width * LEAF_TRIANGLES).min(bvh.len());
            let last = ((i + 1) * width * LEAF_TRIANGLES).min(bvh.len());
            let b = &bvh.oriented[k];
            for t in &bvh.triangles[first..last] {
                for v in t.map(|j| bvh.vertices[j as usize]) {
                    assert!(b.segment_distance_squared(v, v) < 1e-24, "node {k}: {v} outside");
                }
            }
            // A leaf over a fine surface: thinner along its normal than a tenth of its width.
            if width == 1 && first < last {
                leaves += 1;
                let e = b.hi - b.lo;
                thin += (e.z < 0.1 * e.x.max(e.y)) as usize;
            }
        }
        assert!(thin * 10 > leaves * 9, "{thin} of {leaves} leaves thin");
    }

    #[test]
    fn the_cuboid_of_an_oriented_box_is_that_box() {
        for n in [
            DVec3::Z,
            -DVec3::Z,
            DVec3::X,
            DVec3::new(0.3, -0.8, 0.52).normalize(),
            DVec3::new(-0.1, 0.05, -0.99).normalize(),
        ] {
            let points =
                [DVec3::new(0.1, 0.2, 0.3), DVec3::new(-0.4, 0.0, 0.25), DVec3::new(0.05, -0.3, -0.2)];
            let b = OrientedBox::around(n, points.into_iter());
            let (pose, cuboid) = b.cuboid().unwrap();
            let h = cuboid.half_extents;
            for k in 0..8 {
                let s = DVec3::new(
                    if k & 1 == 1 { 1.0 } else { -1.0 },
                    if k & 2 == 2 { 1.0 } else { -1.0 },
                    if k & 4 == 4 { 1.0 } else { -1.0 },
                );
                let c = pose.transform_point(h * s);
                let nearest = b.corners().map(|x| (x - c).length()).fold(f64::INFINITY, f64::min);
                assert!(nearest < 1e-12, "{n}: the cuboid's corner {c} is none of the box's");
            }
            for p in points {
                assert!(b.segment_distance_squared(p, p) < 1e-24);
            }
        }
    }

    #[test]
    fn segment_box_distance_is_parrys() {
        use parry3d_f64::query;
        use parry3d_f64::shape::Segment;
        use rand::{Rng, SeedableRng};
        use rand_chacha::ChaCha8Rng;
        let (lo, hi) = (DVec3::new(-0.2, 0.1, -0.05), DVec3::new(0.3, 0.4, 0.0));
        let (c, h) = (0.5 * (lo + hi), 0.5 * (hi - lo));
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut next = || rng.random_range(-1.0..1.0);
        let mut touching = 0;
        for k in 0..20_000 {
            let a = DVec3::new(next(), next(), next());
            // Some segments along an axis, or a point: the degenerate pieces.
            let b = match k % 5 {
                0 => a + DVec3::X * next(),
                1 => a,
                _ => DVec3::new(next(), next(), next()),
            };
            let ours = segment_box_distance_squared(a, b, lo, hi).sqrt();
            let theirs = query::distance(
                &Pose::IDENTITY,
                &Segment::new(a, b),
                &Pose::from_translation(c),
                &Cuboid::new(h),
            )
            .unwrap();
            assert!((ours - theirs).abs() < 1e-9, "{a} {b}: {ours} against parry's {theirs}");
            touching += (theirs == 0.0) as usize;
        }
        assert!(touching > 100, "{touching} segments met the box");
    }
}
