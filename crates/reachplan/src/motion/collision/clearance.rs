//! The clearance: the smallest distance per pair class at a configuration, without margins,
//! capped at [`CLEARANCE_CAP_M`]. Uses [`shapes`](super::shapes) and [`workpiece`](super::workpiece).

use glam::DVec3;
use parry3d_f64::math::Pose;
use parry3d_f64::query;
use parry3d_f64::shape::{Capsule, Cuboid, Shape as ParryShape, SharedShape};
use serde::{Deserialize, Serialize};

use super::shapes::{Aabb, Geom, Placed, segment_distance};
use super::workpiece::{
    NODE_TIE_M, mesh_nearest, node_gap, own_extents, own_gap, plane_gap, segment_triangle_distance,
};
use super::{CollisionModel, Hole};
use crate::motion::mesh_bvh::{MeshBvh, Node};
use crate::robot::{BasePose, Joints};

/// The smallest distances of a configuration (or a trajectory), per pair class, m: arm and tool
/// against the scene (obstacles, workpiece, floor), the robot against itself (checked pairs and
/// the base box), the base box against the scene. Distances beyond [`CLEARANCE_CAP_M`] are not
/// measured: the value is then the cap.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Clearance {
    /// Arm and tool against obstacles, the workpiece (the bit at its own hole left out) and the
    /// floor, m.
    pub scene_m: f64,
    /// The robot against itself, m.
    pub self_m: f64,
    /// The base box against obstacles and the workpiece, m.
    pub base_m: f64,
}

/// Distances larger than this are not measured by [`CollisionModel::clearance`], m.
pub const CLEARANCE_CAP_M: f64 = 0.05;

impl Clearance {
    /// Every class at the cap.
    pub const CAP: Clearance =
        Clearance { scene_m: CLEARANCE_CAP_M, self_m: CLEARANCE_CAP_M, base_m: CLEARANCE_CAP_M };

    /// The smaller of each class.
    pub fn min(self, o: Clearance) -> Clearance {
        Clearance {
            scene_m: self.scene_m.min(o.scene_m),
            self_m: self.self_m.min(o.self_m),
            base_m: self.base_m.min(o.base_m),
        }
    }

    /// Each class less `d` (not below 0).
    pub fn less(self, d: f64) -> Clearance {
        Clearance {
            scene_m: (self.scene_m - d).max(0.0),
            self_m: (self.self_m - d).max(0.0),
            base_m: (self.base_m - d).max(0.0),
        }
    }
}

/// The distance between two shapes up to [`CLEARANCE_CAP_M`] (the cap beyond; 0 when they
/// touch): parry's closest points with the cap as the search radius, which prunes a mesh's
/// far triangles.
pub(super) fn capped_distance(p1: &Pose, g1: &dyn ParryShape, p2: &Pose, g2: &dyn ParryShape) -> f64 {
    match query::closest_points(p1, g1, p2, g2, CLEARANCE_CAP_M) {
        Ok(query::ClosestPoints::WithinMargin(a, b)) => (a - b).length().min(CLEARANCE_CAP_M),
        Ok(query::ClosestPoints::Disjoint) => CLEARANCE_CAP_M,
        Ok(query::ClosestPoints::Intersecting) | Err(_) => 0.0,
    }
}

/// The distance between two shapes when below `limit` (clamped to `[0, CLEARANCE_CAP_M]`):
/// GJK stops once it proves them farther, and the cap stands for any such distance; 0 when
/// they touch.
pub(super) fn distance_within(
    p1: &Pose,
    g1: &dyn ParryShape,
    p2: &Pose,
    g2: &dyn ParryShape,
    limit: f64,
) -> f64 {
    let limit = limit.clamp(0.0, CLEARANCE_CAP_M);
    match query::closest_points(p1, g1, p2, g2, limit) {
        Ok(query::ClosestPoints::WithinMargin(a, b)) => (a - b).length().min(CLEARANCE_CAP_M),
        Ok(query::ClosestPoints::Disjoint) => CLEARANCE_CAP_M,
        Ok(query::ClosestPoints::Intersecting) | Err(_) => 0.0,
    }
}

/// The distance from a shape grown by `border` to `d`: the shape's own distance (0 while they touch,
/// a lower bound).
pub(super) fn grown_distance(d: f64, border: f64) -> f64 {
    if d > 0.0 { d + border } else { 0.0 }
}

impl CollisionModel {
    /// The smallest distance per pair class at base pose `base` and joints `q` (while drilling
    /// `hole`, the bit against the workpiece left out inside the hole's cylinder), between the
    /// shapes as they are, without margins: capsules and spheres exactly, boxes, cylinders and
    /// hulls through their shapes grown by half the self margin (0 when those touch, a lower
    /// bound). Pairs whose bounding boxes are farther apart than [`CLEARANCE_CAP_M`] are not
    /// measured. The floor counts for the arm and tool shapes that do not stand on it.
    pub fn clearance(&self, base: &BasePose, q: &Joints, hole: Option<&Hole>) -> Clearance {
        self.clearance_within(base, q, hole, CLEARANCE_CAP_M)
    }

    /// [`CollisionModel::clearance`] with the scene class measured only up to `scene_cap`
    /// (at most [`CLEARANCE_CAP_M`]): the scene value is then the smaller of it and the cap.
    /// A workpiece part farther than the cap is refused at the hierarchy's first nodes.
    pub fn clearance_within(
        &self,
        base: &BasePose,
        q: &Joints,
        hole: Option<&Hole>,
        scene_cap: f64,
    ) -> Clearance {
        let mut out = Clearance::CAP;
        out.scene_m = scene_cap.clamp(0.0, CLEARANCE_CAP_M);
        if !(q.iter().all(|v| v.is_finite())
            && base.x.is_finite()
            && base.y.is_finite()
            && base.yaw.is_finite())
        {
            return Clearance { scene_m: 0.0, self_m: 0.0, base_m: 0.0 };
        }
        let cap = CLEARANCE_CAP_M;
        let hs = 0.5 * self.params.self_margin_m;
        let local = self.place(q, &self.mount);
        let local = local.as_slice();
        // Self pairs and the base box, in the base frame.
        for &(i, j) in &self.self_pairs {
            let (i, j) = (i as usize, j as usize);
            if local[i].aabb.grown(cap).overlaps(&local[j].aabb) {
                out.self_m = out.self_m.min(self.pair_distance(i, j, &local[i], &local[j]));
            }
        }
        for &(i, j) in &self.exact_pairs {
            let (i, j) = (i as usize, j as usize);
            if local[i].aabb.grown(cap).overlaps(&local[j].aabb) {
                out.self_m = out.self_m.min(self.exact_pair_distance(i, j, &local[i], &local[j]));
            }
        }
        if let Some((c, h)) = self.base_box {
            let bb = Aabb { lo: c - h, hi: c + h };
            for &i in &self.base_pairs {
                let i = i as usize;
                if local[i].aabb.grown(cap).overlaps(&bb) {
                    let d = self.shape_distance(i, &local[i], &Pose::from_translation(c), &Cuboid::new(h));
                    out.self_m = out.self_m.min(d);
                }
            }
        }
        for (i, (p, skip)) in local.iter().zip(&self.floor_exempt).enumerate() {
            if !skip && p.aabb.lo.z < cap {
                let z = match &self.shapes[i].geom {
                    Geom::Capsule => p.a.z.min(p.b.z) - self.raw_radius(p),
                    Geom::Convex { self_shape, .. } => match self_shape.as_support_map() {
                        Some(sm) => sm.support_point(&p.pose(), -DVec3::Z).z + hs,
                        None => p.aabb.lo.z,
                    },
                };
                out.scene_m = out.scene_m.min(z.max(0.0));
            }
        }
        // Scene, in the world frame.
        let base_iso = base.iso();
        let world = self.in_world(local, &base_iso);
        let base_world = self.base_in_world(&base_iso, 0.0);
        for ob in &self.boxes {
            for (i, p) in world.iter().enumerate() {
                if p.aabb.grown(cap).overlaps(&ob.aabb) {
                    out.scene_m = out.scene_m.min(self.shape_distance(i, p, &ob.pose, &ob.shape));
                }
            }
            if let Some((aabb, pose, cuboid)) = &base_world
                && aabb.grown(cap).overlaps(&ob.aabb)
            {
                let d = capped_distance(pose, cuboid, &ob.pose, &ob.shape);
                out.base_m = out.base_m.min(d);
            }
        }
        if let Some((mesh, maabb)) = &self.mesh {
            self.workpiece_clearance(&world, base_world.as_ref(), hole, (mesh, maabb), &mut out);
        }
        out
    }

    /// The workpiece's part of [`CollisionModel::clearance`]: the arm and tool shapes placed in the
    /// world (`world`; the bit drilling `hole` left out) and the base box (`base_world`) against the
    /// mesh, lowering `out`'s scene and base classes.
    fn workpiece_clearance(
        &self,
        world: &[Placed],
        base_world: Option<&(Aabb, Pose, Cuboid)>,
        hole: Option<&Hole>,
        (mesh, maabb): (&MeshBvh, &Aabb),
        out: &mut Clearance,
    ) {
        let cap = CLEARANCE_CAP_M;
        let hs = 0.5 * self.params.self_margin_m;
        let n = self.shapes.len();
        // Capsules first: their closed forms lower the best so far, which prunes the
        // convex shapes' GJK calls (the minimum is the same in any order).
        let convex_last = (0..n)
            .filter(|&i| matches!(self.shapes[i].geom, Geom::Capsule))
            .chain((0..n).filter(|&i| !matches!(self.shapes[i].geom, Geom::Capsule)));
        for i in convex_last {
            let p = &world[i];
            if self.drills(i, p, hole) {
                continue;
            }
            if p.aabb.grown(cap).overlaps(maabb) {
                // The triangles near enough to the shape's enclosing capsule (without the
                // margin) to come nearer than the best so far: a capsule's distance is its
                // segment's less its radius; a convex shape's is found by GJK on it grown by
                // half the self margin, exact only where those are apart.
                let raw = self.raw_radius(p);
                out.scene_m = match &self.shapes[i].geom {
                    Geom::Capsule => mesh_nearest(
                        (p.a, p.b, raw),
                        mesh,
                        out.scene_m,
                        0.0,
                        |_, _| 0.0,
                        |_, d, _| d.max(0.0),
                    ),
                    Geom::Convex { self_shape, inner, .. } => {
                        let sm = self_shape.as_support_map();
                        let inner = inner.map(|(a, b, r)| (p.pos + p.rot * a, p.pos + p.rot * b, r));
                        let pose = p.pose();
                        // The shape (grown by half the self margin) `g` outside a node's
                        // box is at least `g + hs` from its triangles.
                        let own = own_extents(p, self_shape.as_ref());
                        let separation = |n: &Node, enough: f64| {
                            let g = node_gap(n, self_shape.as_ref(), &pose, &own, raw, enough - hs);
                            grown_distance(g, hs)
                        };
                        mesh_nearest((p.a, p.b, raw), mesh, out.scene_m, hs, separation, |t, _, best| {
                            // The inner capsule's distance bounds the shape's too.
                            if let Some((a, b, r)) = inner {
                                let d = segment_triangle_distance(a, b, t) - r;
                                if d > hs && d >= best - NODE_TIE_M {
                                    return best;
                                }
                            }
                            // The shape (grown by half the self margin) on one side of the
                            // triangle's plane, `g` from it, is at least `g + hs` from it
                            // (as with nodes, one within NODE_TIE_M of the best is not
                            // measured: under a face parallel to the surface, every
                            // triangle is).
                            let gap = sm.map_or(0.0, |sm| plane_gap(sm, &pose, t)).max(own_gap(&own, t));
                            if gap > 0.0 && gap + hs >= best - NODE_TIE_M {
                                return best;
                            }
                            // GJK may stop once the shapes are proved farther than the best.
                            let d =
                                distance_within(&pose, self_shape.as_ref(), &Pose::IDENTITY, t, best - hs);
                            grown_distance(d, hs).max(0.0)
                        })
                    }
                };
            }
        }
        if let Some((aabb, pose, cuboid)) = base_world
            && aabb.grown(cap).overlaps(maabb)
        {
            let near = aabb.grown(cap);
            mesh.any(
                |n| near.overlaps(&Aabb { lo: n.aabb.mins, hi: n.aabb.maxs }),
                |t| {
                    out.base_m = out.base_m.min(capped_distance(pose, cuboid, &Pose::IDENTITY, t));
                    false
                },
            );
        }
    }

    /// A placed shape's capsule radius without the scene margin.
    pub(super) fn raw_radius(&self, p: &Placed) -> f64 {
        (p.r - self.params.margin_m).max(0.0)
    }

    /// The distance of robot shape `i` (placed) from `other` at `pose`, without margins (see
    /// [`CollisionModel::clearance`]).
    pub(super) fn shape_distance(&self, i: usize, p: &Placed, pose: &Pose, other: &dyn ParryShape) -> f64 {
        let d = match &self.shapes[i].geom {
            Geom::Capsule => {
                let cap = Capsule::new(p.a, p.b, self.raw_radius(p));
                capped_distance(&Pose::IDENTITY, &cap, pose, other)
            }
            Geom::Convex { self_shape, .. } => {
                let d = capped_distance(&p.pose(), self_shape.as_ref(), pose, other);
                grown_distance(d, 0.5 * self.params.self_margin_m)
            }
        };
        d.max(0.0)
    }

    /// The distance between robot shapes `i` and `j` (placed in one frame), without margins, on
    /// the mesh of either that has one ([`RobotShape::exact`](super::shapes::RobotShape)), capped
    /// at [`CLEARANCE_CAP_M`]. A mesh is its surface: a shape wholly inside it is not seen.
    pub(super) fn exact_pair_distance(&self, i: usize, j: usize, p: &Placed, q: &Placed) -> f64 {
        let hs = 0.5 * self.params.self_margin_m;
        let part = |k: usize, pl: &Placed| -> (Pose, SharedShape, f64) {
            match (&self.shapes[k].exact, &self.shapes[k].geom) {
                (Some(mesh), _) => (pl.pose(), mesh.clone(), 0.0),
                (None, Geom::Capsule) => {
                    (Pose::IDENTITY, SharedShape::capsule(pl.a, pl.b, self.raw_radius(pl)), 0.0)
                }
                (None, Geom::Convex { self_shape, .. }) => (pl.pose(), self_shape.clone(), hs),
            }
        };
        let ((pa, sa, ga), (pb, sb, gb)) = (part(i, p), part(j, q));
        (capped_distance(&pa, sa.as_ref(), &pb, sb.as_ref()) - ga - gb).max(0.0)
    }

    /// The distance between robot shapes `i` and `j` (placed in one frame), without margins.
    pub(super) fn pair_distance(&self, i: usize, j: usize, p: &Placed, q: &Placed) -> f64 {
        let hs = 0.5 * self.params.self_margin_m;
        match (&self.shapes[i].geom, &self.shapes[j].geom) {
            (Geom::Capsule, Geom::Capsule) => {
                (segment_distance(p.a, p.b, q.a, q.b) - self.raw_radius(p) - self.raw_radius(q)).max(0.0)
            }
            (Geom::Capsule, Geom::Convex { self_shape, .. }) => {
                grown_distance(self.shape_distance(i, p, &q.pose(), self_shape.as_ref()), hs)
            }
            (Geom::Convex { self_shape, .. }, Geom::Capsule) => {
                grown_distance(self.shape_distance(j, q, &p.pose(), self_shape.as_ref()), hs)
            }
            (Geom::Convex { self_shape: s, .. }, Geom::Convex { self_shape: t, .. }) => {
                let d = capped_distance(&p.pose(), s.as_ref(), &q.pose(), t.as_ref());
                grown_distance(d, 2.0 * hs)
            }
        }
    }
}
