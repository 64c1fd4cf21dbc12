//! The shapes as the tests see them: bounding boxes, the robot's shapes (a capsule, or a parry
//! convex shape with its margins in it), shapes placed in a frame, and the closed-form distances
//! between segments. Uses nothing of the model's.

use glam::{DMat3, DQuat, DVec3};
use parry3d_f64::math::Pose;
use parry3d_f64::query;
use parry3d_f64::shape::{Capsule, Cuboid, Shape as ParryShape, SharedShape};

use super::Body;
use crate::robot::{Iso3, MAX_JOINTS, ShapeKind};

#[derive(Debug, Clone, Copy)]
pub(super) struct Aabb {
    pub(super) lo: DVec3,
    pub(super) hi: DVec3,
}

impl Default for Aabb {
    fn default() -> Self {
        Aabb::EMPTY
    }
}

impl Aabb {
    #[inline]
    pub(super) fn grown(&self, d: f64) -> Aabb {
        Aabb { lo: self.lo - DVec3::splat(d), hi: self.hi + DVec3::splat(d) }
    }

    pub(super) const EMPTY: Aabb =
        Aabb { lo: DVec3::splat(f64::INFINITY), hi: DVec3::splat(f64::NEG_INFINITY) };

    #[inline]
    pub(super) fn of_capsule(a: DVec3, b: DVec3, r: f64) -> Self {
        Aabb { lo: a.min(b) - DVec3::splat(r), hi: a.max(b) + DVec3::splat(r) }
    }

    #[inline]
    pub(super) fn overlaps(&self, o: &Aabb) -> bool {
        // Non-short-circuit: six comparisons without branches.
        (self.lo.x <= o.hi.x)
            & (self.lo.y <= o.hi.y)
            & (self.lo.z <= o.hi.z)
            & (o.lo.x <= self.hi.x)
            & (o.lo.y <= self.hi.y)
            & (o.lo.z <= self.hi.z)
    }

    pub(super) fn union(&self, o: &Aabb) -> Aabb {
        Aabb { lo: self.lo.min(o.lo), hi: self.hi.max(o.hi) }
    }
}

#[derive(Debug, Clone)]
pub(super) struct SceneBox {
    pub(super) aabb: Aabb,
    pub(super) pose: Pose,
    pub(super) shape: Cuboid,
}

/// How a robot shape is tested.
#[derive(Debug, Clone)]
pub(super) enum Geom {
    /// The segment `a`–`b` (ends on `frames[0]`, `frames[1]`) grown by `radius`: closed-form
    /// tests against other capsules.
    Capsule,
    /// A parry convex shape with the scene margin in it (a round border), at `pose` in
    /// `frames[0]`, and the same with half the self margin (`self_shape`); `local` is the first
    /// one's bounding box in the pose's coordinates (centre, half); `inner`, when the shape has
    /// one, a second capsule holding the shape without the margin (in the pose's coordinates),
    /// shorter and fatter than the enclosing one: a tighter bound off the shape's ends.
    Convex {
        pose: Iso3,
        shape: SharedShape,
        self_shape: SharedShape,
        local: (DVec3, DVec3),
        inner: Option<(DVec3, DVec3, f64)>,
    },
}

#[derive(Debug, Clone)]
pub(super) struct RobotShape {
    pub(super) body: Body,
    pub(super) name: String,
    /// Index of the frame it rides on: 0 = arm root, `k + 1` = joint frame `k`, 7 = tip.
    pub(super) frames: [usize; 2],
    /// Capsule ends in their frames.
    pub(super) a: DVec3,
    pub(super) b: DVec3,
    /// Capsule radius including the scene margin.
    pub(super) radius: f64,
    pub(super) geom: Geom,
    /// Rigid group for adjacency: 1 + the frame (the tool rides with frame 6); the base is 0.
    pub(super) group: u8,
    /// Joints that move it (the prefix 0..moved_by).
    pub(super) moved_by: usize,
    /// `R_j` of the module doc (largest over the shape's points), joint j < moved_by.
    pub(super) reach: [f64; MAX_JOINTS],
    /// A hull read from a mesh: the mesh's triangles at the convex shape's pose, for the pairs
    /// whose hulls are too coarse to test (see `self_pairs`).
    pub(super) exact: Option<SharedShape>,
}

/// One shape placed in the base or world frame: a capsule's ends and radius (for a convex
/// shape, those of a capsule enclosing it, margin included), a convex shape's pose (`pos`,
/// `rot`), and a bounding box.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Placed {
    pub(super) a: DVec3,
    pub(super) b: DVec3,
    pub(super) r: f64,
    pub(super) pos: DVec3,
    pub(super) rot: DQuat,
    pub(super) aabb: Aabb,
}

impl Placed {
    pub(super) fn capsule(a: DVec3, b: DVec3, r: f64) -> Self {
        Placed { a, b, r, pos: DVec3::ZERO, rot: DQuat::IDENTITY, aabb: Aabb::of_capsule(a, b, r) }
    }

    /// A convex shape at `pose` with its local box `(c, h)` and enclosing capsule `a`–`b`
    /// (placed) of radius `r`; the bounding box is the smaller of the two boxes' overlap.
    pub(super) fn convex(pose: Iso3, (c, h): (DVec3, DVec3), a: DVec3, b: DVec3, r: f64) -> Self {
        let m = DMat3::from_quat(pose.rotation);
        let half = m.x_axis.abs() * h.x + m.y_axis.abs() * h.y + m.z_axis.abs() * h.z;
        let centre = pose.transform_point(c);
        let cap = Aabb::of_capsule(a, b, r);
        Placed {
            a,
            b,
            r,
            pos: pose.translation,
            rot: pose.rotation,
            aabb: Aabb { lo: (centre - half).max(cap.lo), hi: (centre + half).min(cap.hi) },
        }
    }

    pub(super) fn pose(&self) -> Pose {
        Pose::from_parts(self.pos, self.rot)
    }

    /// The enclosing capsule's radius grown by `d` (the box too); the convex pose unchanged.
    #[inline]
    pub(super) fn grown(&self, d: f64) -> Self {
        Placed { r: self.r + d, aabb: self.aabb.grown(d.max(0.0)), ..*self }
    }

    /// The same shape moved by `t`.
    pub(super) fn moved(&self, t: &Iso3, geom: &Geom) -> Self {
        let (a, b) = (t.transform_point(self.a), t.transform_point(self.b));
        match geom {
            Geom::Capsule => Placed::capsule(a, b, self.r),
            Geom::Convex { local, .. } => {
                Placed::convex(*t * Iso3 { rotation: self.rot, translation: self.pos }, *local, a, b, self.r)
            }
        }
    }
}

/// Shapes placed for one call: on the stack for up to 16 shapes.
pub(super) type Buf = smallvec::SmallVec<[Placed; 16]>;

/// `n` shapes to be placed.
#[inline]
pub(super) fn buf(n: usize) -> Buf {
    Buf::from_elem(Placed::default(), n)
}

/// A capsule enclosing a box, cylinder or hull, in its pose's coordinates: the segment along
/// the longest side of its bounding box through the box's centre, the radius the farthest
/// point's distance from it.
pub(super) fn enclosing_capsule(kind: &ShapeKind) -> (DVec3, DVec3, f64) {
    let along = |c: DVec3, h: DVec3| -> (DVec3, DVec3) {
        let k = if h.x >= h.y && h.x >= h.z {
            DVec3::X
        } else if h.y >= h.z {
            DVec3::Y
        } else {
            DVec3::Z
        };
        (c - k * h, c + k * h)
    };
    match kind {
        ShapeKind::Capsule { a, b, radius_m } => (*a, *b, *radius_m),
        ShapeKind::Sphere { radius_m } => (DVec3::ZERO, DVec3::ZERO, *radius_m),
        ShapeKind::Cuboid { half_extents_m: h } => {
            let (a, b) = along(DVec3::ZERO, *h);
            let r = (h.length_squared() - (b * b).max_element()).max(0.0).sqrt();
            (a, b, r)
        }
        ShapeKind::Cylinder { radius_m, half_length_m } => {
            let h = DVec3::new(*radius_m, *radius_m, *half_length_m);
            if half_length_m >= radius_m {
                (DVec3::new(0.0, 0.0, -half_length_m), DVec3::new(0.0, 0.0, *half_length_m), *radius_m)
            } else {
                let (a, b) = along(DVec3::ZERO, h);
                (a, b, radius_m.hypot(*half_length_m))
            }
        }
        ShapeKind::ConvexHull { points, .. } => {
            let lo = points.iter().fold(DVec3::splat(f64::INFINITY), |m, p| m.min(*p));
            let hi = points.iter().fold(DVec3::splat(f64::NEG_INFINITY), |m, p| m.max(*p));
            let (a, b) = along(0.5 * (lo + hi), 0.5 * (hi - lo));
            let r = points.iter().map(|p| segment_distance(*p, *p, a, b)).fold(0.0, f64::max);
            (a, b, r)
        }
    }
}

/// `inner` is in the coordinates of the shape's own pose (its frame's `shape_pose`).
pub(super) fn convex_geom(
    pose: Iso3,
    shape: SharedShape,
    self_shape: SharedShape,
    (shape_pose, inner): (Iso3, Option<(DVec3, DVec3, f64)>),
) -> Geom {
    let aabb = shape.compute_local_aabb();
    let local = (0.5 * (aabb.mins + aabb.maxs), 0.5 * (aabb.maxs - aabb.mins));
    // From the shape's coordinates to those of `pose` (they differ for cylinders).
    let to_pose = pose.inverse() * shape_pose;
    let inner = inner.map(|(a, b, r)| (to_pose.transform_point(a), to_pose.transform_point(b), r));
    Geom::Convex { pose, shape, self_shape, local, inner }
}

/// A capsule holding a box, cylinder or hull (in its own coordinates) whose segment is the
/// enclosing capsule's ([`enclosing_capsule`]) shortened at each end by that capsule's radius
/// (by at most half its length), its radius the farthest the shape gets from it; `None` for
/// other shapes and where that leaves no segment.
pub(super) fn inner_capsule(kind: &ShapeKind) -> Option<(DVec3, DVec3, f64)> {
    let (a, b, r) = enclosing_capsule(kind);
    let len = (b - a).length();
    if len <= 0.0 || r <= 0.0 {
        return None;
    }
    let s = r.min(0.5 * len);
    let dir = (b - a) / len;
    let (ia, ib) = (a + dir * s, b - dir * s);
    let farthest = |pts: &[DVec3]| pts.iter().map(|p| segment_distance(*p, *p, ia, ib)).fold(0.0, f64::max);
    let radius = match kind {
        ShapeKind::Cuboid { half_extents_m: h } => {
            let corners: Vec<DVec3> = (0..8)
                .map(|k| DVec3::new(h.x, h.y, h.z) * DVec3::new(sign(k, 0), sign(k, 1), sign(k, 2)))
                .collect();
            farthest(&corners)
        }
        // Along its axis (the enclosing segment runs along z when the cylinder is long): every
        // rim point is `hypot(radius, s)` from the nearer end of the shortened segment.
        ShapeKind::Cylinder { radius_m, half_length_m } if half_length_m >= radius_m => radius_m.hypot(s),
        ShapeKind::ConvexHull { points, .. } => farthest(points),
        _ => return None,
    };
    Some((ia, ib, radius))
}

/// ±1 by bit `bit` of `k`.
pub(super) fn sign(k: usize, bit: usize) -> f64 {
    if k >> bit & 1 == 1 { 1.0 } else { -1.0 }
}

pub(super) fn capsule_convex(p: &Placed, pose: &Pose, shape: &dyn ParryShape) -> bool {
    let cap = Capsule::new(p.a, p.b, p.r);
    query::intersection_test(&Pose::IDENTITY, &cap, pose, shape).unwrap_or(true)
}

pub(super) fn capsule_cuboid(p: Placed, pose: &Pose, cuboid: &Cuboid) -> bool {
    let cap = Capsule::new(p.a, p.b, p.r);
    query::intersection_test(&Pose::IDENTITY, &cap, pose, cuboid).unwrap_or(true)
}

/// The distance between segments `p0p1` and `q0q1` (closed form, degenerate segments included).
pub fn segment_distance(p0: DVec3, p1: DVec3, q0: DVec3, q1: DVec3) -> f64 {
    let d1 = p1 - p0;
    let d2 = q1 - q0;
    let r = p0 - q0;
    let a = d1.dot(d1);
    let e = d2.dot(d2);
    let f = d2.dot(r);

    pub(super) const EPS: f64 = 1e-18;
    let (s, t) = if a <= EPS && e <= EPS {
        (0.0, 0.0)
    } else if a <= EPS {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = d1.dot(r);
        if e <= EPS {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = d1.dot(d2);
            let denom = a * e - b * b;
            let mut s = if denom > EPS * a * e { ((b * f - c * e) / denom).clamp(0.0, 1.0) } else { 0.0 };
            let mut t = (b * s + f) / e;
            if t < 0.0 {
                t = 0.0;
                s = (-c / a).clamp(0.0, 1.0);
            } else if t > 1.0 {
                t = 1.0;
                s = ((b - c) / a).clamp(0.0, 1.0);
            }
            (s, t)
        }
    };
    ((p0 + d1 * s) - (q0 + d2 * t)).length()
}
