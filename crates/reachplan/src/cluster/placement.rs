//! What every placement method works from: [`PlacementInputs`] (the bigraph, the targets, the
//! robot, the scene, the robot frame) and its reach questions: in the azimuth window, by IK,
//! within the localisation tolerance (memoised by `robust`'s [`ReachMemo`]), and the
//! footprint's free yaw.

use glam::DVec3;

use super::robust::ReachMemo;
use crate::bigraph::{Bigraph, effective_azimuth};
use crate::reach::{ReachDatabase, RobotFrame};
use crate::robot::{BasePose, BaseTolerance, Configuration, Joints, Robot, RollStep, wrap_angle};
use crate::task::{FloorObstacles, Scene, Target};

/// Accepts configuration `q` for target `t` at a base pose: `accept(base, t, q)`.
pub type Accept<'a> = &'a (dyn Fn(&BasePose, usize, &Joints) -> bool + Sync);

/// A yaw whose reach (`azimuth_width` wide) holds every azimuth of the arc `(start, width)` and
/// that `free` accepts: the arc's middle first, then steps of 1° outwards within the slack; with
/// whether it was turned from the middle.
pub(crate) fn free_yaw(
    start: f64,
    width: f64,
    azimuth_width: f64,
    free: impl Fn(f64) -> bool,
) -> Option<(f64, bool)> {
    let mid = start + 0.5 * width;
    let slack = 0.5 * (azimuth_width - width).max(0.0);
    let step = 1f64.to_radians();
    let n = (slack / step).floor() as i64;
    std::iter::once(0)
        .chain((1..=n).flat_map(|k| [k, -k]))
        .map(|k| (wrap_angle(mid + k as f64 * step), k != 0))
        .find(|&(yaw, _)| free(yaw))
}

/// What every placement method works from — reachplan's cover ([`assign`](super::assign)) and the baselines
/// alike: the bigraph and what it was built from, with the reach and footprint queries they all
/// ask.
#[derive(Clone, Copy)]
pub struct PlacementInputs<'a> {
    /// The robot.
    pub robot: &'a Robot,
    /// The targets.
    pub targets: &'a [Target],
    /// Their tool-tip points, world frame.
    pub tips: &'a [DVec3],
    /// The bigraph (free floor points and who reaches whom).
    pub bigraph: &'a Bigraph,
    /// The reachability databases, one per band.
    pub databases: &'a [ReachDatabase],
    /// The scene.
    pub scene: &'a Scene,
    /// The scene's floor obstacles for the robot's base (footprint checks).
    pub floor: &'a FloorObstacles<'a>,
    /// The robot frame.
    pub frame: &'a RobotFrame,
    /// Reachable azimuth width per base pose `Δφ_max`, rad.
    pub azimuth_width: f64,
    /// Roll sampling of every IK query.
    pub roll_step: RollStep,
    /// Accepts a configuration for a target at a base pose (the collision model; with the
    /// drilling cycle, the hole reached from it too).
    pub accept: Accept<'a>,
    /// The base's localisation error a target's reach must survive
    /// ([`PlacementInputs::reaches_robustly`]).
    pub tolerance: BaseTolerance,
    /// Seed of every random choice.
    pub seed: u64,
    /// Whether a target that the footprint leaves in no azimuth window of any floor point is
    /// dropped as unreachable ([`Unreachable::NoFloorPoint`](crate::bigraph::Unreachable::NoFloorPoint)) rather than an error
    /// ([`Error::InfeasibleCover`](crate::error::Error::InfeasibleCover)): the run's `allow_unreachable`.
    pub allow_unreachable: bool,
    /// The answers of [`PlacementInputs::reaches_within`] so far.
    pub reach_memo: &'a ReachMemo,
}

impl std::fmt::Debug for PlacementInputs<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PlacementInputs")
            .field("targets", &self.targets.len())
            .field("floor_points", &self.bigraph.floor.points.len())
            .finish_non_exhaustive()
    }
}

impl PlacementInputs<'_> {
    /// The azimuth of target `t` seen from floor point `f` ([`effective_azimuth`]).
    pub fn azimuth(&self, t: usize, f: u32) -> f64 {
        effective_azimuth(self.bigraph.azimuth[t], self.bigraph.floor.points[f as usize], self.tips[t])
    }

    /// Whether the base footprint at `pose` clears every obstacle (true for a robot without a
    /// base).
    pub fn footprint_free(&self, pose: &BasePose) -> bool {
        self.robot.base.as_ref().is_none_or(|b| self.floor.collision(&b.footprint.corners(pose)).is_none())
    }

    /// A yaw at floor point `p` whose reach holds every azimuth of the arc `(start, width)` and
    /// whose footprint is free: the arc's middle first, then steps of 1° outwards within the
    /// slack `Δφ_max − width`; with whether it was turned from the middle.
    pub fn free_yaw(&self, p: [f64; 2], start: f64, width: f64) -> Option<(f64, bool)> {
        free_yaw(start, width, self.azimuth_width, |yaw| {
            self.footprint_free(&self.frame.base_pose_for(p, yaw))
        })
    }

    /// Whether IK reaches target `t` from `pose` within the joint limits (collisions not asked).
    pub fn reaches_ik(&self, pose: &BasePose, t: usize) -> bool {
        self.robot.reaches(pose, self.tips[t], self.targets[t].direction, self.roll_step)
    }

    /// Whether some accepted (collision-free) configuration reaches target `t` from `pose`.
    pub fn reaches(&self, pose: &BasePose, t: usize) -> bool {
        self.reaching(pose, t, None).is_some()
    }

    /// Whether target `t` is reached ([`PlacementInputs::reaches`]) from `pose` and from every
    /// check pose of `tolerance` around it ([`BaseTolerance::check_poses`]: the box's corners),
    /// and the footprint stays clear at each (asked first: it is the cheap test).
    pub fn reaches_within(&self, pose: &BasePose, t: usize, tolerance: &BaseTolerance) -> bool {
        self.reach_memo.answer(pose, t, tolerance, || self.reaches_within_asked(pose, t, tolerance))
    }

    /// [`PlacementInputs::reaches_within`], not remembered.
    pub(super) fn reaches_within_asked(&self, pose: &BasePose, t: usize, tolerance: &BaseTolerance) -> bool {
        let poses = tolerance.check_poses(pose);
        if !poses[1..].iter().all(|p| self.footprint_free(p)) {
            return false;
        }
        // The configuration that reached the target from one pose is the first asked at the
        // next: the check poses are centimetres apart, so it (or its roll's nearest
        // solution) mostly reaches it again.
        let mut hint = None;
        poses.iter().all(|p| {
            hint = self.reaching(p, t, hint.as_ref());
            hint.is_some()
        })
    }

    /// [`PlacementInputs::reaches`] with the configuration that holds ([`Robot::reaching_with`]).
    pub(super) fn reaching(
        &self,
        pose: &BasePose,
        t: usize,
        hint: Option<&Configuration>,
    ) -> Option<Configuration> {
        let (tip, dir) = (self.tips[t], self.targets[t].direction);
        self.robot.reaching_with(pose, tip, dir, self.roll_step, |q| (self.accept)(pose, t, q), hint)
    }

    /// [`PlacementInputs::reaches_within`] the plan's [`PlacementInputs::tolerance`].
    pub fn reaches_robustly(&self, pose: &BasePose, t: usize) -> bool {
        self.reaches_within(pose, t, &self.tolerance)
    }
}
