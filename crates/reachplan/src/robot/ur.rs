//! Closed-form inverse kinematics for arms with three consecutive parallel axes (J2 ∥ J3 ∥ J4)
//! and intersecting J5, J6: the Universal Robots family (UR3/5/10/16, e-series) and its clones.
//!
//! # Method
//! The model is the chain itself in product-of-exponentials form: the joint axes `hᵢ` and points
//! `oᵢ` on them at q = 0, in the root frame, so that `FK(q) = Rot(line₁, q₁) ⋯ Rot(line₆, q₆) ·
//! FK(0)`. Whatever frames, rpy rotations or offsets a URDF uses, only these lines matter. The
//! solver idealises the geometry (J3, J4 along exactly ±h₂; J5 and J6 through one point `w`) and
//! decomposes the problem into the subproblems of IK-Geo (Elias & Wen 2022, "three parallel axes,
//! two intersecting"):
//! - θ₁: `h₂ᵀ R₁₀ p₁₆ = h₂ᵀ(p₁₂ + p₂₃ + p₃₄ + p₄₅)` (subproblem 4, ≤ 2 solutions);
//! - θ₅: `h₂ᵀ R₄₅ h₆ = h₂ᵀ R₁₀ R₀₆ h₆` (subproblem 4, ≤ 2);
//! - θ₆ from `R₅₆ᵀ R₄₅ᵀ h₂ = R₀₆ᵀ R₀₁ h₂` (subproblem 1), then θ₂ + θ₃ + θ₄ from `R₁₄`;
//! - θ₃ from the planar triangle (subproblem 3, ≤ 2), θ₂ (subproblem 1), θ₄ by difference.
//!
//! That is up to 8 branches; every one is checked against the chain's own FK (and polished by a
//! few Newton steps when the chain deviates from the ideal geometry by rounding, e.g. a URDF's
//! 9-digit π/2), and each returned joint vector reproduces the pose to ≤ 1e-10 m / rad.
//!
//! # Singularities
//! - **Wrist** (θ₅ such that J6 ∥ J2–J4, for a UR q5 = 0): only θ₄ + θ₆ is determined; the solver
//!   takes **q6 = 0** and puts the rest on θ₄ (deterministic; the other splits are the same pose).
//! - **Shoulder** (the wrist point on J1's axis, possible only when the offsets along h₂ cancel):
//!   θ₁ is free; the solver takes **q1 = 0**.
//! - **Elbow** (the arm stretched or folded): the two elbow branches coincide and are returned
//!   once. Out of reach: no solution, never NaN.

use glam::{DMat3, DVec3};
use rand::{Rng, SeedableRng};

use super::chain::{Joints, SerialChain};
use super::transform::{Iso3, closest_points};
use super::{IkSolver, nearest_branch, verified_branches, with_turns, wrap_angle};

/// Relative tolerance of the geometric tests (parallel axes, intersecting axes), times the arm's
/// size for lengths.
const GEOMETRY_TOL: f64 = 1e-7;
/// Model error (m, rad) above which solutions are polished on the chain.
const EXACT: f64 = 1e-12;

/// Closed-form IK for the UR geometry (J2 ∥ J3 ∥ J4, J5 and J6 intersecting), detected from a
/// [`SerialChain`] by [`UrIk::detect`].
#[derive(Debug, Clone, PartialEq)]
pub struct UrIk {
    /// Axis directions at q = 0 in the root frame (J3 and J4 are `sign · h[1]`).
    h: [DVec3; 6],
    /// Points on the axes at q = 0 (o5 = o6 = the intersection of J5 and J6).
    o: [DVec3; 6],
    /// ±1: J3's and J4's axis directions relative to J2's.
    signs: [f64; 2],
    /// The tip frame at q = 0.
    tip0: Iso3,
    /// A unit vector perpendicular to h2.
    perp: DVec3,
    /// `o2 − o1`, `o3 − o2`, `o4 − o3`, `w − o4`.
    p: [DVec3; 4],
    /// `h2 · (p12 + p23 + p34 + p45)`: the offset along the parallel axes.
    d1: f64,
    /// `|p23|²`, `|p34|²`, `h2 × p34`, `p34 − h2 (h2 · p34)`, `h2 · p34`.
    p23_sq: f64,
    p34_sq: f64,
    h2xp34: DVec3,
    p34_perp: DVec3,
    h2_p34: f64,
    /// `(|p12| + |p23| + |p34| + |p45|)²` with a hair of slack: no wrist point is farther from o1.
    reach_sq: f64,
    /// The tip rotation at q = 0, transposed, and `tip(0) − w`.
    tip0_rot_t: DMat3,
    p6t: DVec3,
    /// The largest FK difference between the ideal model and the chain seen at detection, m.
    model_error: f64,
    /// The arm's size (sum of the distances between consecutive axis points), m.
    scale: f64,
}

/// `Rot(k, θ)` as a matrix from `sin θ`, `cos θ` (k unit; Rodrigues).
#[inline]
pub(super) fn rot_sc(k: DVec3, s: f64, c: f64) -> DMat3 {
    let t = 1.0 - c;
    let (x, y, z) = (k.x, k.y, k.z);
    DMat3::from_cols(
        DVec3::new(c + x * x * t, y * x * t + z * s, z * x * t - y * s),
        DVec3::new(x * y * t - z * s, c + y * y * t, z * y * t + x * s),
        DVec3::new(x * z * t + y * s, y * z * t - x * s, c + z * z * t),
    )
}

/// Subproblem 1: the θ turning `p1` about `k` onto `p2` (least squares when not exact; 0 when
/// `p1` or `p2` lies on the axis), as `[sin θ, cos θ]`.
#[inline]
pub(super) fn sp1(p1: DVec3, p2: DVec3, k: DVec3) -> [f64; 2] {
    let a = p2.dot(k.cross(p1));
    let b = p2.dot(p1 - k * k.dot(p1));
    let r = (a * a + b * b).sqrt();
    if r < 1e-150 { [0.0, 1.0] } else { [a / r, b / r] }
}

/// Subproblem 4: every θ with `hᵀ Rot(k, θ) p = d` as `[sin θ, cos θ]` (0, 1 or 2 values into
/// `out`; 1 value, θ = 0, when every θ solves it).
#[inline]
pub(super) fn sp4(h: DVec3, p: DVec3, k: DVec3, d: f64, out: &mut [[f64; 2]; 2]) -> usize {
    let kp = k.dot(p);
    let a = h.dot(k.cross(p));
    let b = h.dot(p - k * kp);
    let c = d - h.dot(k) * kp;
    let r = (a * a + b * b).sqrt();
    let scale = (h.length_squared() * p.length_squared()).sqrt();
    if r <= 1e-13 * scale.max(1e-150) {
        // θ does not change the left side: every θ or none.
        if c.abs() <= 1e-10 * scale.max(1.0) {
            out[0] = [0.0, 1.0];
            return 1;
        }
        return 0;
    }
    let ratio = c / r;
    if ratio.is_nan() || ratio.abs() > 1.0 + 1e-10 {
        return 0;
    }
    // θ = φ ± δ with (sin φ, cos φ) = (a, b)/r and cos δ = ratio.
    let (sp, cp) = (a / r, b / r);
    let cd = ratio.clamp(-1.0, 1.0);
    let sd = (1.0 - cd * cd).max(0.0).sqrt();
    out[0] = [sp * cd + cp * sd, cp * cd - sp * sd];
    out[1] = [sp * cd - cp * sd, cp * cd + sp * sd];
    if sd == 0.0 { 1 } else { 2 }
}

impl UrIk {
    /// Fits the UR geometry to a chain from its axes at q = 0 and proves it by comparing the
    /// model's FK with the chain's at 200 seeded random joint vectors within the limits
    /// (≤ 1e-7 relative to the arm's size; solutions are polished on the chain beyond 1e-12).
    ///
    /// Returns the reason when the chain does not have that geometry.
    pub fn detect(chain: &SerialChain) -> Result<Self, String> {
        if chain.joints.len() != 6 {
            return Err(format!("the chain has {} joints, not 6", chain.joints.len()));
        }
        let q0 = Joints::zeros(6);
        let ax = chain.axes(&q0);
        if ax.iter().any(|(h, p)| !h.is_finite() || !p.is_finite() || (h.length() - 1.0).abs() > 1e-9) {
            return Err("a joint axis is not a finite unit vector".into());
        }
        let tip0 = chain.fk(&q0);
        let mut scale = ax[0].1.length() + (tip0.translation - ax[5].1).length();
        for i in 0..5 {
            scale += (ax[i + 1].1 - ax[i].1).length();
        }
        let scale = scale.max(0.1);
        let h2 = ax[1].0;
        for (i, name) in [(2, "3"), (3, "4")] {
            let angle = ax[i].0.cross(h2).length().min(1.0).asin();
            if angle > GEOMETRY_TOL {
                return Err(format!("joint {name} is not parallel to joint 2 (off by {angle:.1e} rad)"));
            }
        }
        if ax[0].0.cross(h2).length() < 1e-6 {
            return Err("joint 1 is parallel to joint 2".into());
        }
        if ax[4].0.cross(h2).length() < 1e-6 {
            return Err("joint 5 is parallel to joints 2–4".into());
        }
        let (w5, w6) =
            closest_points(ax[4].1, ax[4].0, ax[5].1, ax[5].0).ok_or("joints 5 and 6 are parallel")?;
        let miss = (w5 - w6).length();
        if miss > GEOMETRY_TOL * scale {
            return Err(format!("joints 5 and 6 do not intersect (they miss by {miss:.2e} m)"));
        }
        let w = 0.5 * (w5 + w6);
        let signs = [ax[2].0.dot(h2).signum(), ax[3].0.dot(h2).signum()];
        let h = [ax[0].0, h2, h2 * signs[0], h2 * signs[1], ax[4].0, ax[5].0];
        let o = [ax[0].1, ax[1].1, ax[2].1, ax[3].1, w, w];
        for (a, b, name) in [(1, 2, "2 and 3"), (2, 3, "3 and 4")] {
            let d = o[b] - o[a];
            if (d - h2 * d.dot(h2)).length() < 1e-6 * scale {
                return Err(format!("joints {name} lie on one line"));
            }
        }
        let any = if h2.x.abs() < 0.9 { DVec3::X } else { DVec3::Y };
        let perp = h2.cross(any).normalize();
        let p = [o[1] - o[0], o[2] - o[1], o[3] - o[2], o[4] - o[3]];
        let p34 = p[2];
        let mut ik = Self {
            h,
            o,
            signs,
            tip0,
            perp,
            p,
            d1: h2.dot(p[0] + p[1] + p[2] + p[3]),
            p23_sq: p[1].length_squared(),
            p34_sq: p34.length_squared(),
            h2xp34: h2.cross(p34),
            p34_perp: p34 - h2 * h2.dot(p34),
            h2_p34: h2.dot(p34),
            reach_sq: (p.iter().map(|v| v.length()).sum::<f64>() * (1.0 + 1e-9) + 1e-12).powi(2),
            tip0_rot_t: DMat3::from_quat(tip0.rotation).transpose(),
            p6t: tip0.translation - w,
            model_error: 0.0,
            scale,
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x0b3e_7a12);
        let limits = chain.limits();
        let mut worst = 0.0f64;
        for _ in 0..200 {
            let q = Joints::from_fn(6, |i| {
                let [lo, hi] = limits[i];
                if lo <= hi && lo.is_finite() && hi.is_finite() { rng.random_range(lo..=hi) } else { 0.0 }
            });
            let (dp, dr) = chain.fk(&q).distance(&ik.model_fk(&q));
            worst = worst.max(dp).max(dr * scale);
            if !(dp <= GEOMETRY_TOL * scale && dr <= GEOMETRY_TOL) {
                return Err(format!(
                    "the fitted UR model differs from the chain's FK by {dp:.2e} m / {dr:.2e} rad at q = {q:?}"
                ));
            }
        }
        ik.model_error = worst;
        Ok(ik)
    }

    /// Forward kinematics of the ideal model (the chain's FK is the reference).
    pub fn model_fk(&self, q: &Joints) -> Iso3 {
        let mut rot_acc = DMat3::IDENTITY;
        let mut t = DVec3::ZERO;
        // T = Π (R_i, o_i − R_i o_i) · tip0
        for ((h, o), qi) in self.h.iter().zip(&self.o).zip(q) {
            let (sq, cq) = qi.sin_cos();
            let r = rot_sc(*h, sq, cq);
            let ti = *o - r * *o;
            t += rot_acc * ti;
            rot_acc *= r;
        }
        let rotation = glam::DQuat::from_mat3(&rot_acc) * self.tip0.rotation;
        Iso3::new(rotation, rot_acc * self.tip0.translation + t)
    }

    /// The largest difference between the ideal model's FK and the chain's seen at detection,
    /// m (rotations counted times the arm's size). Above 1e-12 every solution is polished.
    pub fn model_error(&self) -> f64 {
        self.model_error
    }

    /// The point where J5 and J6 meet at q = 0 (root frame): the wrist centre.
    pub fn wrist_point(&self) -> DVec3 {
        self.o[4]
    }

    /// The arm's size: the sum of the distances between consecutive axis points, m.
    pub fn scale(&self) -> f64 {
        self.scale
    }

    /// An upper bound on the distance from J2's point (the chain's J2 frame origin at q = 0)
    /// to the tip, m: the sum of the distances between consecutive axis points from J2 on.
    pub fn reach_from_j2(&self) -> f64 {
        (1..4).map(|i| (self.o[i + 1] - self.o[i]).length()).sum::<f64>()
            + (self.tip0.translation - self.o[5]).length()
    }

    /// The tip frame at q = 0 in the root frame.
    pub fn tip_at_zero(&self) -> Iso3 {
        self.tip0
    }

    /// The closed-form branches for a tip frame given as rotation and position (root frame), in
    /// the chain's joint coordinates, angles in (−π, π]; limits not applied, not verified against
    /// the chain. Up to 8 calls of `emit`; repeated at singularities.
    pub fn branches_with(&self, rotation: &DMat3, position: DVec3, mut emit: impl FnMut(Joints)) {
        let (r06, p16) = self.lean_inputs(rotation, position);
        self.lean_branches(&r06, p16, |sc| emit(Joints::from(sc.map(|[s, c]| s.atan2(c)))));
    }

    /// The inputs of [`UrIk::lean_branches`] for a tip rotation and position: `R₀₆ = R · R(0)ᵀ`
    /// and `p₁₆ = p − R₀₆·(tip(0) − w) − o₁`. Affine in `position`, so a caller with many
    /// positions per rotation (the reachability database) computes the offset once.
    pub fn lean_inputs(&self, rotation: &DMat3, position: DVec3) -> (DMat3, DVec3) {
        let r06 = *rotation * self.tip0_rot_t;
        (r06, position - r06 * self.p6t - self.o[0])
    }

    /// The closed form on prepared inputs ([`UrIk::lean_inputs`]), for hot loops: each branch
    /// as `[sin qᵢ, cos qᵢ]` per joint (chain coordinates), with no trigonometric call at all
    /// (square roots only), so that a caller takes `atan2` only of the joints whose limits
    /// matter. Up to 8 calls of `emit`.
    pub fn lean_branches(&self, r06: &DMat3, p16: DVec3, emit: impl FnMut([[f64; 2]; 6])) {
        self.lean_branches_where(r06, p16, |_| true, emit);
    }

    /// As [`UrIk::lean_branches`], skipping the four branches of a q1 (given as `[sin, cos]`)
    /// that `keep_q1` refuses: a database restricting J1 (|q1| ≤ 90°) halves its work.
    pub fn lean_branches_where(
        &self,
        r06: &DMat3,
        p16: DVec3,
        keep_q1: impl Fn([f64; 2]) -> bool,
        mut emit: impl FnMut([[f64; 2]; 6]),
    ) {
        let [h1, h2, _, _, h5, h6] = self.h;
        // Beyond the chain of lengths from J1 to the wrist point (or NaN): nothing.
        if !p16.is_finite() || p16.length_squared() > self.reach_sq || !r06.is_finite() {
            return;
        }
        let (p12, p23, p34, p45) = (self.p[0], self.p[1], self.p[2], self.p[3]);
        let mut t1 = [[0.0, 1.0]; 2];
        let n1 = sp4(h2, p16, -h1, self.d1, &mut t1);
        for &[s1, c1] in t1[..n1].iter().filter(|sc| keep_q1(**sc)) {
            // R10 = Rot(h1, −q1)
            let r10 = rot_sc(h1, -s1, c1);
            let m = r10 * *r06;
            let mt_h2 = m.transpose() * h2;
            let mut t5 = [[0.0, 1.0]; 2];
            let n5 = sp4(h2, h6, h5, mt_h2.dot(h6), &mut t5);
            let r10p16 = r10 * p16;
            for &[s5, c5] in &t5[..n5] {
                let r45t = rot_sc(h5, -s5, c5);
                let a = r45t * h2;
                // Wrist singularity: J6 parallel to J2–J4, a planar 4R with a self-motion; take
                // θ6 = 0. Near it θ5 comes from a cosine near ±1 and is good to ~1e-8 only, so
                // the test is that loose (the branch is then polished on the chain).
                let [s6, c6] =
                    if a.cross(h6).length_squared() < 1e-14 { [0.0, 1.0] } else { sp1(a, mt_h2, -h6) };
                // R14 = M · R56ᵀ · R45ᵀ, R56ᵀ = Rot(h6, −q6)
                let r14 = m * rot_sc(h6, -s6, c6) * r45t;
                let [s14, c14] = sp1(self.perp, r14 * self.perp, h2);
                let delta = r10p16 - r14 * p45 - p12;
                let mut t3 = [[0.0, 1.0]; 2];
                let d = 0.5 * (self.p34_sq + self.p23_sq - delta.length_squared());
                let n3 = sp4(-p23, p34, h2, d, &mut t3);
                for &[s3, c3] in &t3[..n3] {
                    // Rot(h2, q3)·p34
                    let v = p23 + self.p34_perp * c3 + self.h2xp34 * s3 + h2 * self.h2_p34;
                    let [s2, c2] = sp1(v, delta, h2);
                    // q4 = q14 − (q2 + q3)
                    let (s23, c23) = (s2 * c3 + c2 * s3, c2 * c3 - s2 * s3);
                    let (s4, c4) = (s14 * c23 - c14 * s23, c14 * c23 + s14 * s23);
                    emit([
                        [s1, c1],
                        [s2, c2],
                        [self.signs[0] * s3, c3],
                        [self.signs[1] * s4, c4],
                        [s5, c5],
                        [s6, c6],
                    ]);
                }
            }
        }
    }

    /// The distinct closed-form branches for a tip frame, each verified against (and if need be
    /// polished on) the chain's FK, angles in (−π, π], limits not applied.
    pub fn branches(&self, chain: &SerialChain, tip: &Iso3) -> Vec<Joints> {
        verified_branches(chain, tip, self.raw_branches(tip), self.model_error <= EXACT, f64::INFINITY)
    }

    /// The closed form's branches, angles in (−π, π], not verified.
    fn raw_branches(&self, tip: &Iso3) -> Vec<Joints> {
        let mut raw = Vec::with_capacity(8);
        if tip.translation.is_finite() && tip.rotation.is_finite() {
            self.branches_with(&tip.matrix(), tip.translation, |q| raw.push(q.map(wrap_angle)));
        }
        raw
    }
}

impl IkSolver for UrIk {
    fn solve(&self, chain: &SerialChain, tip: &Iso3) -> Vec<Joints> {
        with_turns(chain, &self.branches(chain, tip))
    }

    fn solve_nearest(&self, chain: &SerialChain, tip: &Iso3, near: &Joints) -> Option<Joints> {
        nearest_branch(chain, tip, self.raw_branches(tip), (self.model_error <= EXACT, f64::INFINITY), near)
    }

    fn name(&self) -> &str {
        "ur"
    }
}
