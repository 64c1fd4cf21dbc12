//! The robot's shapes placed at a configuration: in the base frame (forward kinematics once,
//! then each shape on its frame), moved into the world at a base pose, and the base box there.
//! Uses [`shapes`](super::shapes).

use glam::DVec3;
use parry3d_f64::math::Pose;
use parry3d_f64::shape::Cuboid;

use super::CollisionModel;
use super::shapes::{Aabb, Buf, Geom, Placed, buf};
use crate::robot::geometry::FLANGE;
use crate::robot::{BasePose, Iso3, Joints};

impl CollisionModel {
    /// The robot's shapes (margin included) in the frame `frame · arm root`.
    pub(super) fn place(&self, q: &Joints, frame: &Iso3) -> Buf {
        let mut out = buf(self.shapes.len());
        self.place_into(q, frame, out.as_mut_slice());
        out
    }

    pub(super) fn place_into(&self, q: &Joints, frame: &Iso3, out: &mut [Placed]) {
        let lf = self.chain.link_frames(q);
        let root = *frame;
        let world = |i: usize| -> Iso3 {
            match i {
                0 => root,
                FLANGE => root * lf.tip(),
                k => root * lf[k - 1],
            }
        };
        let tip = world(FLANGE);
        // A frame's origin is the translation of `root · frame`, the same numbers as the whole
        // product's, without its rotation (link capsules only need origins).
        let origin = |i: usize| -> DVec3 {
            match i {
                0 => root.translation,
                FLANGE => tip.translation,
                k => root.rotation * lf[k - 1].translation + root.translation,
            }
        };
        let end = |f: usize, p: DVec3| -> DVec3 {
            match f {
                FLANGE => tip.transform_point(p),
                _ if p == DVec3::ZERO => origin(f),
                _ => world(f).transform_point(p),
            }
        };
        for (o, s) in out.iter_mut().zip(&self.shapes) {
            *o = match &s.geom {
                Geom::Capsule => Placed::capsule(end(s.frames[0], s.a), end(s.frames[1], s.b), s.radius),
                Geom::Convex { pose, local, .. } => {
                    let f = s.frames[0];
                    let w = if f == FLANGE { tip } else { world(f) };
                    Placed::convex(
                        w * *pose,
                        *local,
                        w.transform_point(s.a),
                        w.transform_point(s.b),
                        s.radius,
                    )
                }
            };
        }
    }

    /// The base box in the world (when it is tested against the scene), grown by `m` along the
    /// floor: its bounding box (from its corners), pose and shape.
    pub(super) fn base_in_world(&self, base_iso: &Iso3, m: f64) -> Option<(Aabb, Pose, Cuboid)> {
        let (c, h) = self.base_box.filter(|_| self.params.base_against_scene)?;
        let h = h + DVec3::new(m, m, 0.0);
        let corner = |sx: f64, sy: f64| base_iso.transform_point(c + DVec3::new(sx * h.x, sy * h.y, 0.0));
        let pts = [corner(-1.0, -1.0), corner(1.0, -1.0), corner(1.0, 1.0), corner(-1.0, 1.0)];
        let lo = pts.iter().fold(DVec3::splat(f64::INFINITY), |a, p| a.min(*p));
        let hi = pts.iter().fold(DVec3::splat(f64::NEG_INFINITY), |a, p| a.max(*p));
        let aabb = Aabb { lo: DVec3::new(lo.x, lo.y, c.z - h.z), hi: DVec3::new(hi.x, hi.y, c.z + h.z) };
        Some((aabb, Pose::from_parts(base_iso.transform_point(c), base_iso.rotation), Cuboid::new(h)))
    }

    /// The shapes placed in the base frame (`local`) moved to the world frame at `base_iso`.
    pub(super) fn in_world(&self, local: &[Placed], base_iso: &Iso3) -> Buf {
        local.iter().zip(&self.shapes).map(|(p, s)| p.moved(base_iso, &s.geom)).collect()
    }
}

impl CollisionModel {
    /// The robot at base pose `base` and joints `q` as world capsules `(a, b, radius)`, one per
    /// shape: a capsule shape itself, a box, cylinder or hull its enclosing capsule; each the
    /// shape's own size (the scene margin taken off), so a distance between two robots' capsules
    /// is at most the distance between their shapes. Robots on one clock are checked with them
    /// ([`crate::fleet`]).
    pub fn world_capsules(&self, base: &BasePose, q: &Joints) -> Vec<(DVec3, DVec3, f64)> {
        let local = self.place(q, &self.mount);
        let m = self.params.margin_m;
        self.in_world(local.as_slice(), &base.iso()).iter().map(|p| (p.a, p.b, (p.r - m).max(0.0))).collect()
    }

    /// The base's box at base pose `base`: its centre's pose in the world and its half extents
    /// (`None` for an arm on a fixed stand).
    pub fn base_box_at(&self, base: &BasePose) -> Option<(Iso3, DVec3)> {
        let (c, h) = self.base_box?;
        let iso = base.iso();
        Some((Iso3 { rotation: iso.rotation, translation: iso.transform_point(c) }, h))
    }
}
