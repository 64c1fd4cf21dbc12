//! The overlap tests: a configuration against the robot itself, its base box and the floor,
//! then against the obstacles and the workpiece, with the per-thread memos of the last answer.
//! Uses [`shapes`](super::shapes) and [`workpiece`](super::workpiece).

use glam::DVec3;
use parry3d_f64::bounding_volume::BoundingVolume;
use parry3d_f64::math::Pose;
use parry3d_f64::query;
use parry3d_f64::shape::{Capsule, Cuboid, Shape as ParryShape};

use super::shapes::{Aabb, Buf, Geom, Placed, capsule_convex, capsule_cuboid, segment_distance};
use super::workpiece::{NEAR_SLACK_M, mesh_near_capsule, node_gap, own_extents, own_gap};
use super::{Body, CollisionModel, Contact, Hole};
use crate::motion::mesh_bvh::Node;
use crate::robot::{BasePose, Joints, MAX_JOINTS};

/// Slack of the self-collision broad phase, m.
pub(super) const SELF_SLACK_M: f64 = 1e-9;

/// What [`CollisionModel::is_free`] asks: the model, the base pose, the joints wrapped, the hole.
pub(super) type FreeKey = (u64, [u64; 3], [u64; MAX_JOINTS], Option<[u64; 7]>);

thread_local! {
    /// The last question [`CollisionModel::is_free`] answered on this thread without a hole and
    /// with one (a drilling test asks both by turns), and its answer.
    static LAST_FREE: std::cell::Cell<[Option<(FreeKey, bool)>; 2]> = const { std::cell::Cell::new([None; 2]) };
}

/// The model, the number of joints and their bits.
pub(super) type LocalKey = (u64, usize, [u64; MAX_JOINTS]);

thread_local! {
    /// The last joints [`CollisionModel::collides_at`] placed the robot at on this thread, the
    /// placement (base frame) and the robot-internal verdict.
    static LAST_LOCAL: std::cell::RefCell<Option<(LocalKey, Buf, Option<Contact>)>> = const { std::cell::RefCell::new(None) };
}

impl CollisionModel {
    /// Whether robot shapes `i` and `j` (placed in one frame) come closer than the self margin
    /// (each grown by half of it).
    #[inline]
    pub(super) fn pair_touches(&self, i: usize, j: usize, p: &Placed, q: &Placed) -> bool {
        let adj = self.self_adjust;
        // Closed form on the (enclosing) capsules: exact for capsule pairs, a filter otherwise.
        if segment_distance(p.a, p.b, q.a, q.b) > p.r + q.r + 2.0 * adj {
            return false;
        }
        let (p, q) = (p.grown(adj), q.grown(adj));
        match (&self.shapes[i].geom, &self.shapes[j].geom) {
            (Geom::Capsule, Geom::Capsule) => true,
            (Geom::Capsule, Geom::Convex { self_shape, .. }) => {
                capsule_convex(&p, &q.pose(), self_shape.as_ref())
            }
            (Geom::Convex { self_shape, .. }, Geom::Capsule) => {
                capsule_convex(&q, &p.pose(), self_shape.as_ref())
            }
            (Geom::Convex { self_shape: s, .. }, Geom::Convex { self_shape: t, .. }) => {
                query::intersection_test(&p.pose(), s.as_ref(), &q.pose(), t.as_ref()).unwrap_or(true)
            }
        }
    }

    /// Whether robot shape `i` (placed), grown by the scene margin (or by half the self margin,
    /// `self_class`), overlaps the box `cuboid` placed by `pose`.
    #[inline]
    pub(super) fn touches_cuboid(
        &self,
        i: usize,
        p: &Placed,
        pose: &Pose,
        cuboid: &Cuboid,
        self_class: bool,
    ) -> bool {
        let p = if self_class { p.grown(self.self_adjust) } else { *p };
        match &self.shapes[i].geom {
            Geom::Capsule => capsule_cuboid(p, pose, cuboid),
            Geom::Convex { shape, self_shape, .. } => {
                let shape = if self_class { self_shape } else { shape };
                capsule_cuboid(p, pose, cuboid)
                    && query::intersection_test(&p.pose(), shape.as_ref(), pose, cuboid).unwrap_or(true)
            }
        }
    }

    /// Whether robot shape `i` (placed) reaches below z = 0.
    #[inline]
    pub(super) fn below_floor(&self, i: usize, p: &Placed) -> bool {
        if p.aabb.lo.z >= 0.0 {
            return false;
        }
        match &self.shapes[i].geom {
            Geom::Capsule => true,
            Geom::Convex { .. } if p.a.z.min(p.b.z) - p.r >= 0.0 => false,
            Geom::Convex { shape, .. } => match shape.as_support_map() {
                Some(sm) => sm.support_point(&p.pose(), -DVec3::Z).z < 0.0,
                None => true,
            },
        }
    }

    /// The first pair of overlapping bodies at base pose `base` and joints `q`, or `None`.
    ///
    /// Order of the tests (the first contact found is returned): base box, floor, self pairs,
    /// obstacles, workpiece. Joint limits are not checked here.
    pub fn collides(&self, base: &BasePose, q: &Joints) -> Option<Contact> {
        self.collides_at(base, q, None)
    }

    /// [`CollisionModel::collides`] while drilling `hole`: the bit (the last tool shape, a
    /// capsule) is left out of the workpiece test while its core lies within the hole's
    /// cylinder ([`Hole`]); everything else, the bit against obstacles included, is tested as
    /// usual.
    pub fn collides_at(&self, base: &BasePose, q: &Joints, hole: Option<&Hole>) -> Option<Contact> {
        self.collides_exempting(base, q, hole, self.params.tip_exempt_m)
    }

    /// Whether nothing collides at base pose `base` and joints `q` while drilling `hole`
    /// ([`CollisionModel::collides_at`]), asked of `q` with every joint wrapped to (−π, π]:
    /// the geometry depends on the joints only modulo 2π, so an IK solution's turns all get one
    /// answer, and the answer is a function of the wrapped joints alone. The last question is
    /// remembered per thread: the turns of one branch come one after the other (IK lists them
    /// so), and half of the candidate configurations of the wing are such repeats.
    pub fn is_free(&self, base: &BasePose, q: &Joints, hole: Option<&Hole>) -> bool {
        let wrapped = q.map(crate::robot::wrap_angle);
        let key: FreeKey = (
            self.id,
            [base.x, base.y, base.yaw].map(f64::to_bits),
            std::array::from_fn(|i| wrapped.get(i).map_or(0, |v| v.to_bits())),
            hole.map(|h| {
                let [a, b, c] = h.point.to_array().map(f64::to_bits);
                let [d, e, f] = h.direction.to_array().map(f64::to_bits);
                [a, b, c, d, e, f, h.radius_m.to_bits()]
            }),
        );
        let slot = usize::from(hole.is_some());
        if let Some((k, free)) = LAST_FREE.with(|l| l.get()[slot])
            && k == key
        {
            return free;
        }
        let free = self.collides_at(base, &wrapped, hole).is_none();
        LAST_FREE.with(|l| {
            let mut last = l.get();
            last[slot] = Some((key, free));
            l.set(last);
        });
        free
    }

    /// [`CollisionModel::collides`] with the whole bit tested against the workpiece, even where
    /// [`CollisionParams::tip_exempt_m`](super::CollisionParams::tip_exempt_m) exempts its end (moves that never drill: whole-body
    /// moves between clusters).
    pub fn collides_strict(&self, base: &BasePose, q: &Joints) -> Option<Contact> {
        self.collides_exempting(base, q, None, 0.0)
    }

    pub(super) fn collides_exempting(
        &self,
        base: &BasePose,
        q: &Joints,
        hole: Option<&Hole>,
        exempt: f64,
    ) -> Option<Contact> {
        if !(q.iter().all(|v| v.is_finite())
            && base.x.is_finite()
            && base.y.is_finite()
            && base.yaw.is_finite())
        {
            return Some(Contact { a: Body::InvalidInput, b: Body::InvalidInput });
        }
        // The robot-internal tests depend on the joints alone: the last joints' placement and
        // verdict are remembered per thread (a base path asks of one arm pose at every base
        // pose on its way).
        let key: LocalKey = (self.id, q.len(), std::array::from_fn(|i| q.get(i).map_or(0, |v| v.to_bits())));
        LAST_LOCAL.with(|cell| {
            let mut last = cell.borrow_mut();
            match last.as_mut() {
                Some((k, _, _)) if *k == key => {}
                // Placed again where the last ones were (the key holds the model, so the count).
                Some((k, local, internal)) if local.len() == self.shapes.len() => {
                    self.place_into(q, &self.mount, local.as_mut_slice());
                    *internal = self.internal_contact(local.as_slice());
                    *k = key;
                }
                _ => {
                    let local = self.place(q, &self.mount);
                    let internal = self.internal_contact(local.as_slice());
                    *last = Some((key, local, internal));
                }
            }
            let (_, local, internal) = last.as_ref().expect("just placed");
            if internal.is_some() {
                return *internal;
            }
            self.scene_contact(base, local.as_slice(), hole, exempt)
        })
    }

    /// The first contact of the robot with itself, its base box or the floor, its shapes
    /// placed in the base frame as `local`.
    pub(super) fn internal_contact(&self, local: &[Placed]) -> Option<Contact> {
        let slack = self.self_adjust.max(0.0);
        if let Some((c, h)) = self.base_box_self() {
            let bb = Aabb { lo: c - h, hi: c + h };
            for &i in &self.base_pairs {
                let i = i as usize;
                let p = &local[i];
                if p.aabb.grown(slack).overlaps(&bb)
                    && self.touches_cuboid(i, p, &Pose::from_translation(c), &Cuboid::new(h), true)
                {
                    return Some(Contact { a: self.shapes[i].body, b: Body::Base });
                }
            }
        }
        // The floor is z = 0 in the base frame too.
        for (i, (p, skip)) in local.iter().zip(&self.floor_exempt).enumerate() {
            if !skip && self.below_floor(i, p) {
                return Some(Contact { a: self.shapes[i].body, b: Body::Floor });
            }
        }
        // Broad phase: shapes in disjoint boxes are apart (one box grows by a nanometre, far
        // more than the rounding of either test, so the answer is the narrow phase's).
        for &(i, j) in &self.self_pairs {
            let (i, j) = (i as usize, j as usize);
            let g = 0.5 * SELF_SLACK_M + slack;
            if !local[i].aabb.grown(g).overlaps(&local[j].aabb.grown(g)) {
                continue;
            }
            if self.pair_touches(i, j, &local[i], &local[j]) {
                return Some(Contact { a: self.shapes[i].body, b: self.shapes[j].body });
            }
        }
        // Pairs tested on a mesh: the hulls first (they hold the meshes), then the triangles.
        for &(i, j) in &self.exact_pairs {
            let (i, j) = (i as usize, j as usize);
            let g = 0.5 * SELF_SLACK_M + slack;
            if local[i].aabb.grown(g).overlaps(&local[j].aabb.grown(g))
                && self.pair_touches(i, j, &local[i], &local[j])
                && self.exact_pair_distance(i, j, &local[i], &local[j]) < self.params.self_margin_m
            {
                return Some(Contact { a: self.shapes[i].body, b: self.shapes[j].body });
            }
        }
        None
    }

    /// The first contact of the robot, its shapes placed in the base frame as `local`, with
    /// the scene (obstacles, the workpiece) at base pose `base`.
    pub(super) fn scene_contact(
        &self,
        base: &BasePose,
        local: &[Placed],
        hole: Option<&Hole>,
        exempt: f64,
    ) -> Option<Contact> {
        let base_iso = base.iso();
        // Scene tests in the world frame.
        let world = self.in_world(local, &base_iso);
        let all = world.iter().fold(Aabb::EMPTY, |all, p| all.union(&p.aabb));
        // The floor stage keeps the footprint as far from the scene.
        let base_world = self.base_in_world(&base_iso, self.params.base_margin_m);
        let reach_scene = all.overlaps(&self.scene_aabb)
            || base_world.as_ref().is_some_and(|b| b.0.overlaps(&self.scene_aabb));
        if !reach_scene {
            return None;
        }
        for (k, ob) in self.boxes.iter().enumerate() {
            if let Some((aabb, pose, cuboid)) = &base_world
                && aabb.overlaps(&ob.aabb)
                && query::intersection_test(pose, cuboid, &ob.pose, &ob.shape).unwrap_or(true)
            {
                return Some(Contact { a: Body::Base, b: Body::Obstacle(k as u32) });
            }
            if !all.overlaps(&ob.aabb) {
                continue;
            }
            for (i, p) in world.iter().enumerate() {
                if p.aabb.overlaps(&ob.aabb) && self.touches_cuboid(i, p, &ob.pose, &ob.shape, false) {
                    return Some(Contact { a: self.shapes[i].body, b: Body::Obstacle(k as u32) });
                }
            }
        }
        if let Some((mesh, maabb)) = &self.mesh {
            if let Some((aabb, pose, cuboid)) = &base_world
                && aabb.overlaps(maabb)
                && mesh.any(
                    |n| n.aabb.intersects(&cuboid.compute_aabb(pose)),
                    |t| query::intersection_test(&Pose::IDENTITY, t, pose, cuboid).unwrap_or(true),
                )
            {
                return Some(Contact { a: Body::Base, b: Body::Workpiece });
            }
            if all.overlaps(maabb) {
                for (i, placed) in world.iter().enumerate() {
                    let Some(p) = self.against_workpiece(i, placed, hole, exempt) else { continue };
                    if !p.aabb.overlaps(maabb) {
                        continue;
                    }
                    let hit = match &self.shapes[i].geom {
                        Geom::Capsule => {
                            let cap = Capsule::new(p.a, p.b, p.r);
                            mesh_near_capsule(
                                &p,
                                mesh,
                                |_| false,
                                |t| {
                                    query::intersection_test(&Pose::IDENTITY, t, &Pose::IDENTITY, &cap)
                                        .unwrap_or(true)
                                },
                            )
                        }
                        // The enclosing capsule holds the shape: a triangle it misses, the shape
                        // misses; so does one in a node the shape is apart from.
                        Geom::Convex { shape, .. } => {
                            let pose = p.pose();
                            let own = own_extents(&p, shape.as_ref());
                            let apart = |n: &Node| {
                                node_gap(n, shape.as_ref(), &pose, &own, p.r, NEAR_SLACK_M) >= NEAR_SLACK_M
                            };
                            // A triangle outside the shape's extents along its own axes
                            // misses it; GJK for the others.
                            mesh_near_capsule(&p, mesh, apart, |t| {
                                own_gap(&own, t) < NEAR_SLACK_M
                                    && query::intersection_test(&Pose::IDENTITY, t, &pose, shape.as_ref())
                                        .unwrap_or(true)
                            })
                        }
                    };
                    if hit {
                        return Some(Contact { a: self.shapes[i].body, b: Body::Workpiece });
                    }
                }
            }
        }
        None
    }
}
