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
//!   on the coarse mesh; this build takes 0.31 s there (DESIGN.md, #16).
//! - **Culling**: the caller's test sees each node's box; parry's mesh queries cull by the other
//!   shape's box alone, which on a fine mesh lets a long slanted link through to every triangle
//!   in its box.

use glam::DVec3;
use parry3d_f64::bounding_volume::{Aabb, BoundingVolume};
use parry3d_f64::shape::Triangle;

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
    /// Leaf buckets, a power of two.
    buckets: usize,
}

impl MeshBvh {
    /// Builds the hierarchy. `triangles` must index into `vertices`.
    pub fn new(vertices: &[DVec3], triangles: &[[u32; 3]]) -> Self {
        let corners = |t: &[u32; 3]| t.map(|i| vertices[i as usize]);
        let boxes: Vec<Aabb> = triangles.iter().map(|t| Triangle::from(corners(t)).local_aabb()).collect();
        let all = boxes.iter().fold(Aabb::new_invalid(), |a, b| a.merged(b));
        let size = (all.maxs - all.mins).max(DVec3::splat(f64::MIN_POSITIVE));
        // 21 bits an axis, interleaved.
        let morton = |b: &Aabb| {
            let u = ((b.center() - all.mins) / size * ((1u64 << 21) - 1) as f64).as_u64vec3();
            spread(u.x) | spread(u.y) << 1 | spread(u.z) << 2
        };
        let mut order: Vec<(u64, u32)> =
            boxes.iter().enumerate().map(|(i, b)| (morton(b), i as u32)).collect();
        order.sort_unstable();
        let buckets = triangles.len().div_ceil(LEAF_TRIANGLES).max(1).next_power_of_two();
        let mut nodes = vec![Aabb::new_invalid(); 2 * buckets - 1];
        for (k, chunk) in order.chunks(LEAF_TRIANGLES).enumerate() {
            nodes[buckets - 1 + k] =
                chunk.iter().fold(Aabb::new_invalid(), |a, &(_, i)| a.merged(&boxes[i as usize]));
        }
        for k in (0..buckets - 1).rev() {
            nodes[k] = nodes[2 * k + 1].merged(&nodes[2 * k + 2]);
        }
        MeshBvh {
            vertices: vertices.to_vec(),
            triangles: order.iter().map(|&(_, i)| triangles[i as usize]).collect(),
            nodes,
            buckets,
        }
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
    /// above it (`near` sees a node's box; empty boxes are skipped). Stops at the first hit.
    pub fn any(&self, near: impl Fn(&Aabb) -> bool, hit: impl FnMut(&Triangle) -> bool) -> bool {
        // One key for all: the children in heap order, as a depth-first walk takes them.
        self.any_nearest_first(|b| near(b).then_some(0.0), hit)
    }

    /// [`MeshBvh::any`] nearest first: `near` gives a node it lets through a key (its distance,
    /// say), and of two children let through the one with the smaller key is visited first, so
    /// that a search for the nearest triangle finds near ones early and prunes more.
    pub fn any_nearest_first(
        &self,
        near: impl Fn(&Aabb) -> Option<f64>,
        mut hit: impl FnMut(&Triangle) -> bool,
    ) -> bool {
        if self.triangles.is_empty() {
            return false;
        }
        let keyed = |k: usize| {
            let b = &self.nodes[k];
            if b.mins.x > b.maxs.x { None } else { near(b) }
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
            assert_eq!(bvh.any(|b| b.intersects(&q), |t| t.local_aabb().intersects(&q)), scan);
        }
    }
}
