//! A folded home for an arm that has none: the most compact collision-free configuration of a
//! seeded sample (each joint within its limits and within ±180°), compactness being how far the
//! robot's shapes reach horizontally from the base frame's origin. Uses `place` and the overlap
//! tests (as methods).

use super::CollisionModel;
use crate::robot::{BasePose, Joints, Robot, joint_distance, random_joints};

/// The configurations a folded home is chosen among.
pub const FOLD_SAMPLES: usize = 2000;
/// Their seed.
pub const FOLD_SEED: u64 = 0x0f01_d5ee;
/// How much less compact than the most compact a folded home may be for one nearer the
/// arm's zero, m.
pub const FOLD_SLACK_M: f64 = 0.02;

impl CollisionModel {
    /// How far the robot's shapes (margins included) reach horizontally from the base frame's
    /// origin at joints `q`, m: the farthest corner of any shape's bounding box.
    pub fn horizontal_reach_m(&self, q: &Joints) -> f64 {
        self.place(q, &self.mount)
            .iter()
            .flat_map(|p| {
                [
                    (p.aabb.lo.x, p.aabb.lo.y),
                    (p.aabb.lo.x, p.aabb.hi.y),
                    (p.aabb.hi.x, p.aabb.lo.y),
                    (p.aabb.hi.x, p.aabb.hi.y),
                ]
            })
            .map(|(x, y)| x.hypot(y))
            .fold(0.0, f64::max)
    }

    /// Among `first` and [`FOLD_SAMPLES`] seeded configurations at which nothing collides with
    /// the base at `base` (the scene included), the one nearest `first` (the largest joint
    /// difference) of those within [`FOLD_SLACK_M`] of the most compact, and its horizontal
    /// reach ([`CollisionModel::horizontal_reach_m`]); ties to the earlier one; `None` when none
    /// is free. Each joint is sampled within its limits narrowed to ±180° (a home a turn away is
    /// the same pose, and none a controller would choose).
    pub fn folded_home(&self, robot: &Robot, base: &BasePose, first: &Joints) -> Option<(Joints, f64)> {
        let mut arm = robot.arm.clone();
        for (i, [lo, hi]) in arm.limits().into_iter().enumerate() {
            let (lo, hi) = (lo.max(-std::f64::consts::PI), hi.min(std::f64::consts::PI));
            if lo <= hi {
                arm.set_limits(i, [lo, hi]).ok()?;
            }
        }
        let free: Vec<(Joints, f64)> = std::iter::once(*first)
            .chain(random_joints(&arm, FOLD_SAMPLES, FOLD_SEED))
            .filter(|q| robot.arm.first_outside_limits(q).is_none() && self.collides(base, q).is_none())
            .map(|q| (q, self.horizontal_reach_m(&q)))
            .collect();
        let most = free.iter().map(|(_, r)| *r).fold(f64::INFINITY, f64::min);
        free.into_iter().filter(|(_, r)| *r <= most + FOLD_SLACK_M).fold(
            None,
            |best: Option<(Joints, f64)>, c| match &best {
                Some(b) if joint_distance(&b.0, first) <= joint_distance(&c.0, first) => best,
                _ => Some(c),
            },
        )
    }
}
