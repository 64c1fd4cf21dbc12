//! Straight joint-space moves: the swept-distance bound of the module doc, the samples it
//! asks for, and the segment checks. Uses the overlap tests (as methods).

use super::{Body, CollisionModel, Contact, Hole, SegmentHit};
use crate::robot::{BasePose, Joints};

/// The most samples one segment check takes; a segment needing more is reported as colliding
/// (with [`Body::InvalidInput`]).
pub const MAX_SEGMENT_STEPS: usize = 1_000_000;

/// Whether `free(i)` holds for every interior index `0 < i < n`, visited coarse to fine
/// (strides n/2, n/4, …, each index once), so that a sampled move that collides somewhere is
/// usually refused after a few tests. The ends are the caller's to test first.
pub fn interior_coarse_to_fine(n: usize, mut free: impl FnMut(usize) -> bool) -> bool {
    let mut stride = n.next_power_of_two();
    while stride > 1 {
        let half = stride / 2;
        if !(half..n).step_by(stride).all(&mut free) {
            return false;
        }
        stride = half;
    }
    true
}

/// `q0 + s · (q1 − q0)`.
pub fn lerp(q0: &Joints, q1: &Joints, s: f64) -> Joints {
    q0.zip_map(q1, |a, b| a + s * (b - a))
}

impl CollisionModel {
    /// How far any robot point moves when the base goes from `b0` to `b1` with the arm still: the
    /// translation plus the turn times the farthest a robot point can be from the base's origin,
    /// m.
    pub fn base_swept_bound_m(&self, b0: &BasePose, b1: &BasePose) -> f64 {
        let turn = crate::robot::wrap_angle(b1.yaw - b0.yaw).abs();
        (b1.x - b0.x).hypot(b1.y - b0.y) + turn * self.robot_radius_m
    }

    /// The bound `D` of the module doc for the segment `q0 → q1`: no robot point moves farther, m.
    pub fn swept_bound_m(&self, q0: &Joints, q1: &Joints) -> f64 {
        self.shapes
            .iter()
            .map(|s| (0..s.moved_by).map(|j| (q1[j] - q0[j]).abs() * s.reach[j]).sum::<f64>())
            .fold(0.0, f64::max)
    }

    /// The number of equal steps a segment check takes (samples = steps + 1), or `None` when it
    /// would exceed [`MAX_SEGMENT_STEPS`] or the input is not finite.
    pub fn segment_steps(&self, q0: &Joints, q1: &Joints) -> Option<usize> {
        let d = self.swept_bound_m(q0, q1);
        if !d.is_finite() {
            return None;
        }
        let n = (d / self.params.resolution_m).ceil().max(1.0);
        (n <= MAX_SEGMENT_STEPS as f64).then_some(n as usize)
    }

    /// The first colliding sample along the straight joint-space segment `q0 → q1` (samples in
    /// order of `s`, both ends included, spaced as the module doc's bound says), or `None` when
    /// every sample is free.
    pub fn first_collision_on_segment(
        &self,
        base: &BasePose,
        q0: &Joints,
        q1: &Joints,
    ) -> Option<SegmentHit> {
        let Some(n) = self.segment_steps(q0, q1) else {
            return Some(SegmentHit {
                s: 0.0,
                joints: *q0,
                contact: Contact { a: Body::InvalidInput, b: Body::InvalidInput },
            });
        };
        (0..=n).find_map(|i| {
            let s = i as f64 / n as f64;
            let q = lerp(q0, q1, s);
            self.collides(base, &q).map(|contact| SegmentHit { s, joints: q, contact })
        })
    }

    /// Whether every sample of the segment `q0 → q1` is free (the same samples as
    /// [`CollisionModel::first_collision_on_segment`], visited ends first, then by bisection, so
    /// that colliding segments are usually refused after a few tests).
    pub fn segment_is_free(&self, base: &BasePose, q0: &Joints, q1: &Joints) -> bool {
        self.segment_is_free_at(base, q0, q1, None)
    }

    /// [`CollisionModel::segment_is_free`] while drilling `hole` (see
    /// [`CollisionModel::collides_at`]).
    pub fn segment_is_free_at(&self, base: &BasePose, q0: &Joints, q1: &Joints, hole: Option<&Hole>) -> bool {
        let Some(n) = self.segment_steps(q0, q1) else { return false };
        if self.collides_at(base, q0, hole).is_some() || self.collides_at(base, q1, hole).is_some() {
            return false;
        }
        interior_coarse_to_fine(n, |i| {
            self.collides_at(base, &lerp(q0, q1, i as f64 / n as f64), hole).is_none()
        })
    }
}
