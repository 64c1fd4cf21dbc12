//! Closed-form inverse kinematics for six-joint chains with a spherical wrist at one end (three
//! consecutive axes through one point) and two intersecting axes at the other: IK-Geo's
//! "spherical wrist, two intersecting axes" case (Elias & Wen 2022). This covers arms that are
//! not OPW because joints 2 and 3 are not parallel, and — with the redundant joint held
//! ([`super::redundant`]) — the S-R-S 7-axis arms: a KUKA iiwa or a Motoman SIA with joint 3
//! held (shoulder axes 1, 2 intersecting, wrist 5–7 spherical), a Franka Panda with joint 7
//! held (the shoulder 1–3 spherical, 5 and 6 intersecting: the same case with the chain read
//! from the tip, see *Reversed*).
//!
//! # Method
//! The chain in product-of-exponentials form: axes `hᵢ` through points `oᵢ` at q = 0, in the
//! root frame, `FK(q) = Rot(line₁, θ₁) ⋯ Rot(line₆, θ₆) · FK(0)` (exact for any revolute chain,
//! whatever its URDF frames). With `s` the intersection of axes 1 and 2 and `w` the wrist point
//! (on axes 4, 5, 6) at q = 0, and `w_t` that point in the tip frame:
//! - the wrist point of the target `T` is `W = T·w_t`; rotations 4–6 fix `w` and rotations 1–2
//!   fix `s`, so `|o₃ + Rot(h₃, θ₃)(w − o₃) − s| = |W − s|` gives θ₃ (subproblem 3, ≤ 2);
//! - `Rot(h₁, θ₁) Rot(h₂, θ₂) v = W − s` with `v` the turned wrist point less `s` (subproblem
//!   2, ≤ 2): θ₂ from `h₁ᵀ Rot(h₂, θ₂) v = h₁ᵀ (W − s)` (subproblem 4), θ₁ (subproblem 1);
//! - with `R_w = (R₁R₂R₃)ᵀ R_T R₀ᵀ`: `Rot(h₄, θ₄) Rot(h₅, θ₅) h₆ = R_w h₆` (subproblem 2) and θ₆
//!   from `Rot(h₆, θ₆) x = (R₄R₅)ᵀ R_w x` for `x ⊥ h₆` (subproblem 1).
//!
//! Up to 8 branches; each is checked against the chain's own FK (and polished by a few Newton
//! steps where the axes only nearly intersect), so a returned joint vector reproduces the pose
//! to ≤ 1e-10 m / rad.
//!
//! # Reversed
//! When the spherical triple is at the root (axes 1–3) and the intersecting pair at the tip
//! (axes 5, 6), the solver works on the inverse: `FK(q)⁻¹ = Rot(line′₆, −θ₆) ⋯ Rot(line′₁, −θ₁) ·
//! FK(0)⁻¹` with the lines carried by `FK(0)⁻¹`, which is the forward case on the reversed chain.

use glam::{DMat3, DVec3};

use super::chain::{Joints, SerialChain};
use super::transform::{Iso3, closest_points};
use super::ur::{rot_sc, sp1, sp4};
use super::{IkSolver, nearest_branch, verified_branches, with_turns, wrap_angle};

/// Relative tolerance of the geometric tests (intersecting axes), times the arm's size.
pub(super) const GEOMETRY_TOL: f64 = 1e-7;

/// Closed-form IK for a spherical wrist at one end and two intersecting axes at the other,
/// detected from a [`SerialChain`] by [`SphericalIk::detect`].
#[derive(Debug, Clone, PartialEq)]
pub struct SphericalIk {
    /// The model (its `w` the wrist point).
    m: EndModel,
    /// The intersection of axes 1 and 2.
    s: DVec3,
}

/// The model both solvers of two intersecting end axes work on ([`SphericalIk`],
/// [`SearchIk`](super::search::SearchIk)): the chain's axes at q = 0, forward or read from the
/// tip (`reversed`), and where the model's axes 5 and 6 meet.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct EndModel {
    /// Axis directions at q = 0 (of the reversed chain when `reversed`).
    pub(super) h: [DVec3; 6],
    /// Points on the axes at q = 0.
    pub(super) o: [DVec3; 6],
    /// The intersection of axes 5 and 6 at q = 0 and in the tip frame.
    pub(super) w: DVec3,
    pub(super) w_tip: DVec3,
    /// The tip rotation at q = 0, transposed.
    pub(super) r0_t: DMat3,
    /// A unit vector perpendicular to h₆.
    pub(super) x6: DVec3,
    /// Whether the model is the chain read from the tip.
    pub(super) reversed: bool,
}

impl EndModel {
    /// The model of axes `ax` (tip frame `tip0` at zero) whose axes 5 and 6 meet at `w`.
    pub(super) fn new(ax: &[(DVec3, DVec3); 6], tip0: &Iso3, reversed: bool, w: DVec3) -> Self {
        let h: [DVec3; 6] = std::array::from_fn(|i| ax[i].0);
        let any = if h[5].x.abs() < 0.9 { DVec3::X } else { DVec3::Y };
        Self {
            h,
            o: std::array::from_fn(|i| ax[i].1),
            w,
            w_tip: tip0.inverse().transform_point(w),
            r0_t: DMat3::from_quat(tip0.rotation).transpose(),
            x6: h[5].cross(any).normalize(),
            reversed,
        }
    }

    /// The tip frame the model solves for (the inverse when reversed); `None` when not finite.
    pub(super) fn model_tip(&self, tip: &Iso3) -> Option<Iso3> {
        if !tip.translation.is_finite() || !tip.rotation.is_finite() {
            return None;
        }
        Some(if self.reversed { tip.inverse() } else { *tip })
    }

    /// The chain's joints, in (−π, π], of the model's angles `a`.
    pub(super) fn joints(&self, a: [f64; 6]) -> Joints {
        let q = if self.reversed { std::array::from_fn(|i| -a[5 - i]) } else { a };
        Joints::from(q.map(wrap_angle))
    }
}

/// The axes (direction, point) of a chain at q = 0 and its tip frame there.
pub(super) fn zero_axes(chain: &SerialChain) -> ([(DVec3, DVec3); 6], Iso3) {
    let q0 = Joints::zeros(6);
    (chain.axes(&q0), chain.fk(&q0))
}

/// The arm's size: the lengths between consecutive axis points and to the tip.
pub(super) fn size(ax: &[(DVec3, DVec3); 6], tip: &Iso3) -> f64 {
    let mut s = ax[0].1.length() + (tip.translation - ax[5].1).length();
    for i in 0..5 {
        s += (ax[i + 1].1 - ax[i].1).length();
    }
    s.max(0.1)
}

/// The axes at q = 0 fitted by `fit` (axes, tip frame at zero, whether reversed, the geometric
/// tolerance, the arm's size): forward, or else the reversed chain (line i′ = FK(0)⁻¹ · line
/// 7 − i), the error naming both reasons. A chain of other than six joints, or with an axis that
/// is not a finite unit vector, is refused first.
pub(super) fn fit_either_way<T>(
    chain: &SerialChain,
    fit: impl Fn([(DVec3, DVec3); 6], &Iso3, bool, f64, f64) -> Result<T, String>,
) -> Result<T, String> {
    if chain.joints.len() != 6 {
        return Err(format!("the chain has {} joints, not 6", chain.joints.len()));
    }
    let (ax, tip0) = zero_axes(chain);
    if ax.iter().any(|(h, p)| !h.is_finite() || !p.is_finite() || (h.length() - 1.0).abs() > 1e-9) {
        return Err("a joint axis is not a finite unit vector".into());
    }
    let scale = size(&ax, &tip0);
    let tol = GEOMETRY_TOL * scale;
    let forward = match fit(ax, &tip0, false, tol, scale) {
        Ok(model) => return Ok(model),
        Err(reason) => reason,
    };
    let inv = tip0.inverse();
    let rev: [(DVec3, DVec3); 6] =
        std::array::from_fn(|i| (inv.transform_vector(ax[5 - i].0), inv.transform_point(ax[5 - i].1)));
    fit(rev, &inv, true, tol, scale).map_err(|r| format!("{forward}; read from the tip, {r}"))
}

/// The common point of two lines, or why not.
pub(super) fn meet(a: (DVec3, DVec3), b: (DVec3, DVec3), tol: f64, names: &str) -> Result<DVec3, String> {
    let (pa, pb) =
        closest_points(a.1, a.0, b.1, b.0).ok_or_else(|| format!("joints {names} are parallel"))?;
    let miss = (pa - pb).length();
    if miss > tol {
        return Err(format!("joints {names} do not intersect (they miss by {miss:.2e} m)"));
    }
    Ok(0.5 * (pa + pb))
}

impl SphericalIk {
    /// Fits the model to a six-joint chain: forward (axes 1, 2 intersecting, 4–6 through one
    /// point) or else reversed (axes 1–3 through one point, 5 and 6 intersecting). Returns the
    /// reason when the chain has neither geometry.
    pub fn detect(chain: &SerialChain) -> Result<Self, String> {
        fit_either_way(chain, |ax, tip0, reversed, tol, _| Self::fit(ax, tip0, reversed, tol))
    }

    fn fit(ax: [(DVec3, DVec3); 6], tip0: &Iso3, reversed: bool, tol: f64) -> Result<Self, String> {
        let n = |i: usize| if reversed { 6 - i } else { i + 1 };
        let pair = |a: usize, b: usize| format!("{} and {}", n(a), n(b));
        let s = meet(ax[0], ax[1], tol, &pair(0, 1))?;
        let w45 = meet(ax[3], ax[4], tol, &pair(3, 4))?;
        let w56 = meet(ax[4], ax[5], tol, &pair(4, 5))?;
        if (w45 - w56).length() > tol {
            return Err(format!(
                "joints {}, {} and {} do not pass through one point (off by {:.2e} m)",
                n(3),
                n(4),
                n(5),
                (w45 - w56).length()
            ));
        }
        Ok(Self { m: EndModel::new(&ax, tip0, reversed, 0.5 * (w45 + w56)), s })
    }

    /// Whether the model reads the chain from the tip (spherical shoulder, intersecting wrist).
    pub fn reversed(&self) -> bool {
        self.m.reversed
    }

    /// The closed-form branches of the model for a tip frame `t` (of the model's chain: the
    /// inverse target when reversed), angles `[sin, cos]` per joint.
    fn model_branches(&self, t: &Iso3, mut emit: impl FnMut([[f64; 2]; 6])) {
        let h = &self.m.h;
        let wt = t.transform_point(self.m.w_tip);
        let u = wt - self.s;
        let p3 = self.m.w - self.m.o[2];
        let q3 = self.s - self.m.o[2];
        let c3 = 0.5 * (p3.length_squared() + q3.length_squared() - u.length_squared());
        let mut t3 = [[0.0; 2]; 2];
        let rt = DMat3::from_quat(t.rotation);
        let n3 = sp4(q3, p3, h[2], c3, &mut t3);
        for &[s3, k3] in &t3[..n3] {
            let r3 = rot_sc(h[2], s3, k3);
            let v = self.m.o[2] + r3 * p3 - self.s;
            let mut t2 = [[0.0; 2]; 2];
            let n2 = sp4(h[0], v, h[1], h[0].dot(u), &mut t2);
            for &[s2, k2] in &t2[..n2] {
                let r2 = rot_sc(h[1], s2, k2);
                let [s1, k1] = sp1(r2 * v, u, h[0]);
                let r123 = rot_sc(h[0], s1, k1) * r2 * r3;
                let rw = r123.transpose() * rt * self.m.r0_t;
                let target6 = rw * h[5];
                let mut t5 = [[0.0; 2]; 2];
                let n5 = sp4(h[3], h[5], h[4], h[3].dot(target6), &mut t5);
                for &[s5, k5] in &t5[..n5] {
                    let r5 = rot_sc(h[4], s5, k5);
                    let [s4, k4] = sp1(r5 * h[5], target6, h[3]);
                    let r45 = rot_sc(h[3], s4, k4) * r5;
                    let [s6, k6] = sp1(self.m.x6, r45.transpose() * rw * self.m.x6, h[5]);
                    emit([[s1, k1], [s2, k2], [s3, k3], [s4, k4], [s5, k5], [s6, k6]]);
                }
            }
        }
    }

    /// The distinct closed-form branches for a tip frame, each verified against (and if need be
    /// polished on) the chain's FK, angles in (−π, π], limits not applied.
    pub fn branches(&self, chain: &SerialChain, tip: &Iso3) -> Vec<Joints> {
        verified_branches(chain, tip, self.raw_branches(tip), VERIFIED.0, VERIFIED.1)
    }

    /// The model's branches, angles in (−π, π], not verified.
    fn raw_branches(&self, tip: &Iso3) -> Vec<Joints> {
        let mut raw = Vec::with_capacity(8);
        let Some(t) = self.m.model_tip(tip) else { return raw };
        self.model_branches(&t, |sc| {
            raw.push(self.m.joints(std::array::from_fn(|i| sc[i][0].atan2(sc[i][1]))))
        });
        raw
    }
}

/// How [`SphericalIk`]'s branches are verified: always on the chain's FK (the model is exact
/// only where the axes meet exactly), and refused more than 0.1 mm off (a branch of the
/// idealised model the chain does not have).
const VERIFIED: (bool, f64) = (true, 1e-4);

impl IkSolver for SphericalIk {
    fn solve(&self, chain: &SerialChain, tip: &Iso3) -> Vec<Joints> {
        with_turns(chain, &self.branches(chain, tip))
    }

    fn solve_nearest(&self, chain: &SerialChain, tip: &Iso3, near: &Joints) -> Option<Joints> {
        nearest_branch(chain, tip, self.raw_branches(tip), VERIFIED, near)
    }

    fn name(&self) -> &str {
        "spherical"
    }
}
