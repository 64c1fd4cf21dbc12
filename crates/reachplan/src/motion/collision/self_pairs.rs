//! The self-collision matrix (MoveIt's SRDF rules found by sampling) and its pairs.
//! Uses [`shapes`](super::shapes) and the overlap tests of `contact` (as methods).

use glam::DVec3;
use parry3d_f64::math::Pose;
use parry3d_f64::shape::Cuboid;
use serde::{Deserialize, Serialize};

use super::shapes::{Aabb, Placed};
use super::{Body, CollisionModel};
use crate::robot::{Joints, random_joints};

/// Why a robot pair is or is not checked (MoveIt's SRDF reasons).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum PairRule {
    /// Checked: the pair touched in some of the samples but not all.
    Checked,
    /// Checked although it touched in none of the samples (kept: see the module doc).
    CheckedNeverSeen,
    /// Not checked: the two shapes ride on one rigid body or on neighbouring ones.
    Adjacent,
    /// Not checked: they overlap at the zero configuration (they touch by construction).
    TouchingAtZero,
    /// Not checked: they overlapped in every one of the samples.
    AlwaysTouching,
    /// Checked on the mesh's own triangles: a tool shape and an arm shape read from a mesh
    /// whose hulls overlap at zero or in every sample (a hull fills the mesh's hollows: too
    /// coarse a test to leave such a pair out on), the hull test first, the mesh where the hulls
    /// overlap. Touching at zero on the mesh too, the tool is in the arm's way there: checked.
    CheckedOnMesh,
}

/// One robot–robot pair of the self-collision matrix.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct SelfPair {
    /// The first shape (the lower index).
    pub a: Body,
    /// The second shape, or [`Body::Base`].
    pub b: Body,
    /// Whether and why (not) checked.
    pub rule: PairRule,
    /// In how many of the [`SELF_PAIR_SAMPLES`] samples the two overlapped (margin included);
    /// 0 for adjacent pairs (not sampled).
    pub touching_samples: u32,
    /// Whether the two overlap at the zero configuration (false for adjacent pairs).
    pub touching_at_zero: bool,
}

/// The number of random configurations the self-collision matrix is sampled at.
pub const SELF_PAIR_SAMPLES: usize = 1000;

/// The seed of those samples ([`random_joints`]).
pub const SELF_PAIR_SEED: u64 = 0x5e1f_c011;

impl CollisionModel {
    /// The base box for self tests (grown by half the self margin): centre and half extents.
    pub(super) fn base_box_self(&self) -> Option<(DVec3, DVec3)> {
        self.base_box.map(|(c, h)| (c, h + DVec3::splat(0.5 * self.params.self_margin_m)))
    }

    /// The self-collision matrix (MoveIt's SRDF rules): pairs on one rigid body or on
    /// neighbouring ones, pairs overlapping at the zero configuration and pairs overlapping in
    /// every one of [`SELF_PAIR_SAMPLES`] seeded random configurations are not checked.
    pub(super) fn choose_pairs(&mut self, arm: &crate::robot::Arm) {
        let zero = self.place(&Joints::zeros(self.chain.dof()), &self.mount);
        let zero = zero.as_slice();
        let n = self.shapes.len();
        // Candidates: (i, j) with j = n for the base, and whether they touch at zero.
        let mut cand: Vec<(usize, usize, bool)> = Vec::new();
        let mut matrix = Vec::new();
        for i in 0..n {
            for j in i + 1..=n {
                let base = j == n;
                if base && self.base_box.is_none() {
                    continue;
                }
                let gj = if base { 0 } else { self.shapes[j].group };
                let b = if base { Body::Base } else { self.shapes[j].body };
                let rule = if self.shapes[i].group.abs_diff(gj) <= 1 {
                    PairRule::Adjacent
                } else {
                    cand.push((i, j, self.touch(i, j, zero)));
                    PairRule::Checked
                };
                matrix.push(SelfPair {
                    a: self.shapes[i].body,
                    b,
                    rule,
                    touching_samples: 0,
                    touching_at_zero: false,
                });
            }
        }
        let mut counts = vec![0u32; cand.len()];
        for q in random_joints(arm, SELF_PAIR_SAMPLES, SELF_PAIR_SEED) {
            let placed = self.place(&q, &self.mount);
            for (c, &(i, j, _)) in counts.iter_mut().zip(&cand) {
                if self.touch(i, j, placed.as_slice()) {
                    *c += 1;
                }
            }
        }
        for (m, (&(i, j, at_zero), &c)) in
            matrix.iter_mut().filter(|m| m.rule == PairRule::Checked).zip(cand.iter().zip(&counts))
        {
            m.touching_samples = c;
            m.touching_at_zero = at_zero;
            // A tool shape against a link read from a mesh: the hull fills the mesh's hollows,
            // so a hull touching at zero (or always) says nothing; the mesh decides.
            let tool = matches!(m.a, Body::Tool(_)) || matches!(m.b, Body::Tool(_));
            let on_mesh = j < n && (self.shapes[i].exact.is_some() || self.shapes[j].exact.is_some());
            let always = c as usize == SELF_PAIR_SAMPLES;
            m.rule = if tool && on_mesh && (always || at_zero) {
                PairRule::CheckedOnMesh
            } else if always {
                PairRule::AlwaysTouching
            } else if at_zero {
                PairRule::TouchingAtZero
            } else if c == 0 {
                PairRule::CheckedNeverSeen
            } else {
                PairRule::Checked
            };
            if m.rule == PairRule::CheckedOnMesh {
                self.exact_pairs.push((i as u8, j as u8));
            } else if matches!(m.rule, PairRule::Checked | PairRule::CheckedNeverSeen) {
                if j == n {
                    self.base_pairs.push(i as u8);
                } else {
                    self.self_pairs.push((i as u8, j as u8));
                }
            }
        }
        self.matrix = matrix;
        self.floor_exempt = (0..n).map(|i| self.below_floor(i, &zero[i])).collect();
    }

    /// Whether shapes `i` and `j` (`j` = the number of shapes for the base box) overlap.
    pub(super) fn touch(&self, i: usize, j: usize, placed: &[Placed]) -> bool {
        let p = &placed[i];
        let slack = self.self_adjust.max(0.0);
        if j == self.shapes.len() {
            let Some((c, h)) = self.base_box_self() else { return false };
            let bb = Aabb { lo: c - h, hi: c + h };
            return p.aabb.grown(slack).overlaps(&bb)
                && self.touches_cuboid(i, p, &Pose::from_translation(c), &Cuboid::new(h), true);
        }
        let q = &placed[j];
        p.aabb.grown(slack).overlaps(&q.aabb.grown(slack)) && self.pair_touches(i, j, p, q)
    }

    /// The robot–robot pairs that are checked (the base is [`Body::Base`]).
    pub fn self_pairs(&self) -> Vec<(Body, Body)> {
        let mut v: Vec<(Body, Body)> = self
            .self_pairs
            .iter()
            .chain(&self.exact_pairs)
            .map(|&(i, j)| (self.shapes[i as usize].body, self.shapes[j as usize].body))
            .collect();
        v.extend(self.base_pairs.iter().map(|&i| (self.shapes[i as usize].body, Body::Base)));
        v
    }

    /// Every robot–robot pair with its rule (checked or why not), in shape order.
    pub fn self_pair_matrix(&self) -> &[SelfPair] {
        &self.matrix
    }
}
