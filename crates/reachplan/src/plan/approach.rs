//! The drilling line of a visit, planned and checked once: the sequence asks whether each chosen
//! configuration's line is free (and takes another configuration where it is not), and the
//! motion stage takes the same line.
//!
//! - **Input**: the robot, the collision model, the targets, the motion's depth and line
//!   tolerance; per question, a base pose, a target and its pre-pose configuration.
//! - **Output**: the [`ApproachPath`] from the pre-pose to the hole's bottom, every segment of it
//!   free with the tip exempt only at its own hole ([`CollisionModel::segment_is_free_at`]), or
//!   why not (where along the axis, which bodies).
//! - **Why both ask**: the placement's quick test ([`drill::drills`]) follows the line at
//!   [`drill::QUICK_STEPS`] points only; at 10⁵ panel targets two chosen configurations passed it
//!   and met the drill housing with the wrist 4.4 mm along the axis. The sequence now refuses
//!   such a configuration before the motion stage is reached.
//! - **Memory**: a line the sequence checked is kept until the motion stage takes it (each is
//!   asked for once there), so the line is planned once per visit; the few lines of
//!   configurations the sequence gave up after a refusal in their cluster stay until the plan
//!   ends.

use std::collections::HashMap;
use std::sync::Mutex;

use super::hole_of;
use crate::motion::collision::{CollisionModel, lerp};
use crate::motion::drill::{self, ApproachPath};
use crate::robot::{BasePose, Joints, MAX_JOINTS, Robot};
use crate::task::Target;

/// A line's key: the base pose, the target and the pre-pose joints, bit for bit.
type Key = ([u64; 3], usize, [u64; MAX_JOINTS]);

/// The checked drilling lines of a plan's visits.
pub(super) struct Approaches<'a> {
    robot: &'a Robot,
    model: &'a CollisionModel,
    targets: &'a [Target],
    /// How deep the hole is, m.
    depth_m: f64,
    /// How far the tool tip may leave the line, m.
    tolerance_m: f64,
    /// Lines checked free and not yet taken.
    kept: Mutex<HashMap<Key, ApproachPath>>,
}

impl<'a> Approaches<'a> {
    pub(super) fn new(
        robot: &'a Robot,
        model: &'a CollisionModel,
        targets: &'a [Target],
        (depth_m, tolerance_m): (f64, f64),
    ) -> Self {
        Approaches { robot, model, targets, depth_m, tolerance_m, kept: Mutex::default() }
    }

    fn key(base: &BasePose, target: usize, q: &Joints) -> Key {
        ([base.x, base.y, base.yaw].map(f64::to_bits), target, q.padded().map(f64::to_bits))
    }

    /// Whether the line of `target` from `q` at `base` is planned and free; a free line is kept
    /// for [`Approaches::take`].
    pub(super) fn check(&self, base: &BasePose, target: usize, q: &Joints) -> Result<(), String> {
        if self.kept.lock().expect("no thread panicked holding it").contains_key(&Self::key(base, target, q))
        {
            return Ok(());
        }
        let path = self.plan(base, target, q)?;
        self.kept.lock().expect("no thread panicked holding it").insert(Self::key(base, target, q), path);
        Ok(())
    }

    /// The line of `target` from `q` at `base`: the one [`Approaches::check`] kept, or planned now.
    pub(super) fn take(&self, base: &BasePose, target: usize, q: &Joints) -> Result<ApproachPath, String> {
        let kept =
            self.kept.lock().expect("no thread panicked holding it").remove(&Self::key(base, target, q));
        kept.map_or_else(|| self.plan(base, target, q), Ok)
    }

    /// The line planned and checked (see the module doc).
    fn plan(&self, base: &BasePose, target: usize, q: &Joints) -> Result<ApproachPath, String> {
        let model = self.model;
        let hole = hole_of(&self.targets[target], model);
        let bottom = hole.point + self.depth_m * hole.direction;
        let path = drill::approach_path(self.robot, base, q, bottom, self.tolerance_m)?;
        for (k, w) in path.joints.windows(2).enumerate() {
            if !model.segment_is_free_at(base, &w[0], &w[1], Some(&hole)) {
                let hit = (0..=8)
                    .find_map(|i| model.collides_at(base, &lerp(&w[0], &w[1], i as f64 / 8.0), Some(&hole)))
                    .map_or_else(|| "a sample between".to_string(), |c| model.describe(&c));
                return Err(format!(
                    "the straight approach collides {:.1} mm along the axis ({hit})",
                    1e3 * path.knots[k + 1]
                ));
            }
        }
        Ok(path)
    }
}
