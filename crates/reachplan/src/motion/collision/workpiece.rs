//! The workpiece's triangle hierarchy asked only where a shape may be near: node bounds on the
//! shape's own axes and by GJK, the capsule's pruned contact and nearest-triangle searches, the
//! segment–triangle closed forms, and the bit exempt at its own hole.
//! Uses [`shapes`](super::shapes).

use glam::DVec3;
use parry3d_f64::bounding_volume::BoundingVolume;
use parry3d_f64::math::Pose;
use parry3d_f64::query;
use parry3d_f64::shape::{Capsule, Shape as ParryShape, SupportMap, Triangle};

use super::shapes::{Aabb, Placed, segment_distance};
use super::{CollisionModel, Hole};
use crate::motion::mesh_bvh::{MeshBvh, Node};

/// The axes of `p`'s frame in the world, each with the least and greatest projection on it of
/// `shape` placed there (from its local bounding box).
pub(super) fn own_extents(p: &Placed, shape: &dyn ParryShape) -> [(DVec3, f64, f64); 3] {
    let b = shape.compute_local_aabb();
    [DVec3::X, DVec3::Y, DVec3::Z].map(|u| {
        let e = p.rot * u;
        let (o, lo, hi) = (e.dot(p.pos), u.dot(b.mins), u.dot(b.maxs));
        (e, o + lo, o + hi)
    })
}

/// A lower bound of the distance between the convex `shape` at `pose` (`own`: its frame's
/// axes with its extents along them, [`own_extents`]) and the triangles of node `n`, proved
/// `enough` or more where it is: by projections on the node's axes and the shape's, then (a
/// node over [`GJK_NODE_TRIANGLES`] or more) by GJK on the node's oriented box. A node larger
/// than `size` (the shape's enclosing radius) is measured on the shape's axes alone (its
/// support points seldom separate it; its children are measured in full): the drill housing's
/// flat face a bit's length above the surface clears the coarse wing's nodes that way, where
/// the enclosing capsule's round end reaches into them.
pub(super) fn node_gap(
    n: &Node,
    shape: &dyn ParryShape,
    pose: &Pose,
    own: &[(DVec3, f64, f64); 3],
    size: f64,
    enough: f64,
) -> f64 {
    let b = n.oriented;
    let Some(sm) = shape.as_support_map() else { return 0.0 };
    if b.radius() > size {
        return b.separation_along(own, enough);
    }
    let g = b.separation(|d| sm.support_point(pose, d), own, enough);
    if g >= enough || n.span < GJK_NODE_TRIANGLES {
        return g;
    }
    let Some((at, cuboid)) = b.cuboid() else { return g };
    match query::closest_points(pose, shape, &at, &cuboid, enough.max(0.0)) {
        Ok(query::ClosestPoints::Disjoint) => enough,
        Ok(query::ClosestPoints::WithinMargin(x, y)) => g.max((x - y).length()),
        _ => g,
    }
}

/// Nodes over fewer triangles than this are not measured by GJK in [`node_gap`]: their
/// triangles' own tests cost about as much.
pub(super) const GJK_NODE_TRIANGLES: usize = 16;

/// How far triangle `t` lies outside a shape's extents along its own axes (`own`,
/// [`own_extents`]; 0 when it overlaps them along all three): a lower bound of their distance.
pub(super) fn own_gap(own: &[(DVec3, f64, f64); 3], t: &Triangle) -> f64 {
    own.iter().fold(0.0f64, |gap, &(e, least, most)| {
        let (a, b, c) = (e.dot(t.a), e.dot(t.b), e.dot(t.c));
        gap.max(a.min(b).min(c) - most).max(least - a.max(b).max(c))
    })
}

/// Slack of [`mesh_near_capsule`]'s node test, m: far below any margin, far above rounding.
pub(super) const NEAR_SLACK_M: f64 = 1e-6;

/// Whether `hit` holds for a triangle of `mesh` that may touch the capsule of `p` (the mesh's
/// frame is the world's).
///
/// Culling by the capsule's bounding box alone (parry's mesh queries) lets a long slanted link
/// near a fine mesh through to every triangle in its box: 10⁵ of them on the wing at CAD
/// resolution. A node here must also come within the capsule's radius of its segment (by the
/// node's oriented box), and not be `apart` from the shape the capsule holds (a convex shape:
/// [`node_gap`]), so the triangles tested are those near the shape; each is tested as parry's
/// mesh test does (triangle first), so the answers are parry's.
pub(super) fn mesh_near_capsule(
    p: &Placed,
    mesh: &MeshBvh,
    apart: impl Fn(&Node) -> bool,
    hit: impl Fn(&Triangle) -> bool,
) -> bool {
    let cap_box = Capsule::new(p.a, p.b, p.r).compute_aabb(&Pose::IDENTITY);
    let reach = p.r + NEAR_SLACK_M;
    let reach2 = reach * reach;
    mesh.any(
        |n| {
            n.aabb.intersects(&cap_box)
                && n.oriented.segment_distance_squared_within(p.a, p.b, reach).is_some_and(|d| d <= reach2)
                && !apart(&n)
        },
        // The closed-form distance first: GJK only for triangles the capsule may touch.
        |t| segment_triangle_within(p.a, p.b, t, reach) && hit(t),
    )
}

/// The smallest `exact(t)` over the triangles `t` of `mesh` that may come nearer than `best`
/// to a shape inside the capsule `a`–`b` of radius `r` (`best` when none does). `exact` must
/// be at least the capsule's own distance (its segment's less `r`) wherever that is above
/// `floor`: nodes and triangles whose capsule distance is at least the best so far and above
/// `floor` are skipped, so the answer is the minimum over every triangle, found by visiting
/// the near ones.
pub(super) fn mesh_nearest(
    (a, b, r): (DVec3, DVec3, f64),
    mesh: &MeshBvh,
    best: f64,
    floor: f64,
    separation: impl Fn(&Node, f64) -> f64,
    exact: impl Fn(&Triangle, f64, f64) -> f64,
) -> f64 {
    let best = std::cell::Cell::new(best);
    // A node whose lower bound `lb` leaves it this open may hold a triangle nearer than the
    // best; one within NODE_TIE_M of it is not visited (the surface under a face parallel to
    // it: every triangle as near as the nearest).
    let open = |lb: f64| lb < best.get() - NODE_TIE_M || lb <= floor;
    mesh.any_nearest_first(
        |n| {
            let reach = r + best.get().max(floor) + NEAR_SLACK_M;
            let grow = DVec3::splat(reach);
            if !(a.min(b).cmple(n.aabb.maxs + grow).all() && a.max(b).cmpge(n.aabb.mins - grow).all()) {
                return None;
            }
            // The node's distance from the capsule and the shape's separation from the node:
            // lower bounds of its triangles'.
            let near = n.oriented.segment_distance_squared_within(a, b, reach)?;
            if !open(near.sqrt() - r) {
                return None;
            }
            let enough = (best.get() - NODE_TIE_M).max(floor + NEAR_SLACK_M);
            open(separation(&n, enough)).then_some(near)
        },
        |t| {
            // One closed form refuses most of a fine mesh's triangles near the shape.
            let (c, rad) = enclosing_sphere(t);
            let coarse = segment_distance(a, b, c, c) - rad - r;
            if best.get() <= 0.0 || (coarse >= best.get() && coarse > floor) {
                return false;
            }
            let lower = segment_triangle_distance(a, b, t) - r;
            if lower < best.get() || lower <= floor {
                best.set(best.get().min(exact(t, lower, best.get())));
            }
            false
        },
    );
    best.get()
}

/// How near to the best so far a node's lower bound may come and the node still be left out
/// by [`mesh_nearest`], m: the distance it finds is the smallest to within this.
pub(super) const NODE_TIE_M: f64 = 1e-9;

/// The distance from segment `a`–`b` to triangle `t` (a degenerate triangle: to its edges).
pub fn segment_triangle_distance(a: DVec3, b: DVec3, t: &Triangle) -> f64 {
    let [p, q, r] = [t.a, t.b, t.c];
    let n = (q - p).cross(r - p);
    let (da, db) = (n.dot(a - p), n.dot(b - p));
    // Whether `x` projects onto the triangle (along its normal).
    let inside = |x: DVec3| [(p, q), (q, r), (r, p)].iter().all(|&(u, v)| (v - u).cross(x - u).dot(n) >= 0.0);
    // The segment crosses the plane: at a point inside the triangle, they meet.
    if da * db <= 0.0 && da != db && inside(a + (b - a) * (da / (da - db))) {
        return 0.0;
    }
    let edges = [(p, q), (q, r), (r, p)].map(|(u, v)| segment_distance(a, b, u, v));
    // An end whose projection falls outside the triangle is nearest one of its edges, which
    // are no nearer to it than to the whole segment: only ends over the face count.
    let len = n.length();
    let over_face = |x: DVec3, d: f64| if inside(x) && len > 0.0 { d.abs() / len } else { f64::INFINITY };
    edges.into_iter().chain([over_face(a, da), over_face(b, db)]).fold(f64::INFINITY, f64::min)
}

/// How far the convex shape `sm` at `pose` lies beyond the plane of triangle `t` on either
/// side (0 when it meets the plane or the triangle is degenerate): a lower bound of their
/// distance.
pub(super) fn plane_gap(sm: &dyn SupportMap, pose: &Pose, t: &Triangle) -> f64 {
    let Some(n) = (t.b - t.a).cross(t.c - t.a).try_normalize() else { return 0.0 };
    let o = n.dot(t.a);
    let above = n.dot(sm.support_point(pose, -n)) - o;
    let below = o - n.dot(sm.support_point(pose, n));
    above.max(below).max(0.0)
}

/// A sphere holding triangle `t`: about its centroid, through its farthest corner.
pub(super) fn enclosing_sphere(t: &Triangle) -> (DVec3, f64) {
    let c = (t.a + t.b + t.c) / 3.0;
    (c, (t.a - c).length().max((t.b - c).length()).max((t.c - c).length()))
}

/// Whether segment `a`–`b` comes within `reach` of triangle `t`
/// ([`segment_triangle_distance`] `<= reach`, the same answer): a segment whose ends lie on
/// one side of the triangle's plane, both farther than `reach` from it, is refused from the
/// plane alone, one farther than `reach` from the triangle's enclosing sphere from the sphere.
pub fn segment_triangle_within(a: DVec3, b: DVec3, t: &Triangle, reach: f64) -> bool {
    let n = (t.b - t.a).cross(t.c - t.a);
    let (da, db) = (n.dot(a - t.a), n.dot(b - t.a));
    // |d| / |n| is the distance from the plane; compared squared, without a root.
    let far = reach.max(0.0).powi(2) * n.length_squared();
    if da * db > 0.0 && da * da > far && db * db > far {
        return false;
    }
    // Nor can it where it passes farther from the triangle's enclosing sphere.
    let (c, rad) = enclosing_sphere(t);
    if segment_distance(a, b, c, c) > reach + rad {
        return false;
    }
    segment_triangle_distance(a, b, t) <= reach
}

impl CollisionModel {
    /// Robot shape `i` (placed in the world) as the workpiece test sees it while drilling
    /// `hole`: none for the bit inside its hole's cylinder ([`CollisionModel::drills`]), the tip
    /// holder without the last `exempt` of its length (none when that is all of it).
    pub(super) fn against_workpiece(
        &self,
        i: usize,
        p: &Placed,
        hole: Option<&Hole>,
        exempt: f64,
    ) -> Option<Placed> {
        if self.drills(i, p, hole) {
            return None;
        }
        let mut p = *p;
        if exempt > 0.0 && Some(i) == self.tip_holder {
            // The last tool shape, a capsule, holds the tip at its `b` end.
            let len = (p.b - p.a).length();
            if exempt >= len {
                return None;
            }
            p.b = p.a + (p.b - p.a) * ((len - exempt) / len);
            p.aabb = Aabb::of_capsule(p.a, p.b, p.r);
        }
        Some(p)
    }

    /// Whether robot shape `i` (placed in the world) is the bit drilling `hole`: the tip holder
    /// with its core inside the hole's cylinder (exempt from the workpiece).
    pub(super) fn drills(&self, i: usize, p: &Placed, hole: Option<&Hole>) -> bool {
        Some(i) == self.tip_holder && hole.is_some_and(|h| h.holds(p.a) && h.holds(p.b))
    }
}
