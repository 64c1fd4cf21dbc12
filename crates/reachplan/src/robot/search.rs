//! Inverse kinematics by a one-dimensional search for six-joint chains with two intersecting
//! axes at one end and no closed form here: IK-Geo's "two intersecting axes" case (Elias & Wen,
//! *IK-Geo: Unified robot inverse kinematics using subproblem decomposition*, 2022/2024). It
//! covers a Fanuc CRX (axes 5 and 6 meet, no spherical wrist, joints 2 ∥ 3) and a Kinova Gen3
//! with any one joint held (a [`RedundantIk`](super::RedundantIk)): every pair of its consecutive axes meets, so
//! either axes 6, 7 or 1, 2 stay a pair in the held chain.
//!
//! # Method
//! The chain in product-of-exponentials form, as in [`super::spherical`]: axes `hᵢ` through
//! points `oᵢ` at q = 0, `FK(q) = Rot(line₁, θ₁) ⋯ Rot(line₆, θ₆) · FK(0)`. With `w` the common
//! point of axes 5 and 6 (fixed by both rotations), the target's wrist point is `W = T·w_tip`.
//! - For a fixed θ₄, `w₄ = o₄ + R₄(w − o₄)` is known and `W = Rot(line₁) Rot(line₂) Rot(line₃) w₄`
//!   is subproblem 5, `p₀ + Rot(−h₁, θ₁) p₁ = R₂(p₂ + R₃ p₃)` with `p₀ = o₁ − o₂`,
//!   `p₁ = W − o₁`, `p₂ = o₃ − o₂`, `p₃ = w₄ − o₃`: the length and the `h₂` component of both
//!   sides must agree, two equations affine in `(cos θ₁, sin θ₁)` and `(cos θ₃, sin θ₃)`;
//!   eliminating one pair leaves a quadratic on the unit circle, a quartic in the half-angle
//!   tangent (≤ 4 branches); θ₂ by subproblem 1.
//! - Each branch's orientation error is `e(θ₄) = h₅ᵀ R_w h₆ − h₅ᵀ h₆` with
//!   `R_w = (R₁R₂R₃R₄)ᵀ R_T R₀ᵀ`: zero exactly where some θ₅, θ₆ finish the rotation (then
//!   subproblem 1 twice).
//! - θ₄ is sampled at [`DEFAULT_SAMPLES`] points over the circle; branches are matched between
//!   neighbouring samples by their nearest (θ₁, θ₂, θ₃); every sign change of a branch's error is
//!   refined by the Illinois method to 1e-13 rad, and a local minimum of |e| that a parabola
//!   through three samples predicts to dip towards zero is searched (golden section) for a pair
//!   of roots between samples, or a double root.
//!
//! Every root is then polished by a few Newton steps on the chain's own FK and kept only if it
//! reproduces the pose to 1e-10 m / rad, as the closed forms' branches are; deterministic. Roots
//! closer together than the sampling resolves, with no dip a parabola sees, can be missed.
//!
//! # Reversed
//! When axes 1 and 2 meet instead, the solver works on the chain read from the tip, as
//! [`super::SphericalIk`] does: `FK(q)⁻¹ = Rot(line′₆, −θ₆) ⋯ Rot(line′₁, −θ₁) · FK(0)⁻¹`.

use glam::{DMat3, DVec3};
use std::f64::consts::{PI, TAU};

use super::chain::{Joints, SerialChain};
use super::spherical::{EndModel, fit_either_way, meet};
use super::transform::Iso3;
use super::ur::{rot_sc, sp1};
use super::{IkSolver, nearest_branch, verified_branches, with_turns, wrap_angle};

/// The θ₄ samples over the circle by default (1°).
pub const DEFAULT_SAMPLES: usize = 360;

/// How [`SearchIk`]'s roots are verified: always polished on the chain's FK, and refused more
/// than 1 mm or mrad off before polishing (a dip that did not reach zero).
const VERIFIED: (bool, f64) = (false, 1e-3);

/// The largest change of θ₁, θ₂ or θ₃ between matched branches of neighbouring samples, rad.
const MATCH_RAD: f64 = 0.5;

/// Below this sine of the angle between its rows a 2×2 system counts as singular.
const RANK_TOL: f64 = 1e-9;

/// IK by a 1-D search over θ₄ for two intersecting axes at one end (see the module doc),
/// detected from a [`SerialChain`] by [`SearchIk::detect`].
#[derive(Debug, Clone, PartialEq)]
pub struct SearchIk {
    /// The model.
    m: EndModel,
    /// The number of θ₄ samples.
    samples: usize,
    /// The arm's size, m (for the position residual of subproblem 5).
    scale: f64,
}

/// One side of subproblem 5's two scalar conditions as an affine map `m·u + c` of
/// `u = (cos θ, sin θ)`: the squared length of `q + Rot(k, θ) p` and its component along `k₂`.
#[derive(Debug, Clone, Copy)]
struct Side {
    m: [[f64; 2]; 2],
    c: [f64; 2],
    /// The rows' largest possible lengths, `2|q||p|` and `|p|`.
    n: [f64; 2],
}

impl Side {
    fn new(q: DVec3, p: DVec3, k: DVec3, k2: DVec3) -> Self {
        let par = k * k.dot(p);
        let perp = p - par;
        let kxp = k.cross(p);
        Self {
            m: [[2.0 * q.dot(perp), 2.0 * q.dot(kxp)], [k2.dot(perp), k2.dot(kxp)]],
            c: [q.length_squared() + p.length_squared() + 2.0 * q.dot(par), k2.dot(q + par)],
            n: [2.0 * q.length() * p.length(), p.length()],
        }
    }

    fn det(&self) -> f64 {
        self.m[0][0] * self.m[1][1] - self.m[0][1] * self.m[1][0]
    }

    /// The determinant over the rows' largest possible lengths: scale-free invertibility, 0
    /// where a row vanishes to rounding.
    fn conditioning(&self) -> f64 {
        let d = self.n[0] * self.n[1];
        if d > 0.0 { (self.det() / d).abs() } else { 0.0 }
    }
}

/// Every `(cos θ, sin θ)` with `a cos θ + b sin θ = d` (0, 1 or 2, into `out`).
fn linear_trig(a: f64, b: f64, d: f64, out: &mut [[f64; 2]; 2]) -> usize {
    let r = a.hypot(b);
    if r.is_nan() || r <= 1e-300 {
        return 0;
    }
    let ratio = d / r;
    if ratio.is_nan() || ratio.abs() > 1.0 + 1e-9 {
        return 0;
    }
    let phi = b.atan2(a);
    let delta = ratio.clamp(-1.0, 1.0).acos();
    for (o, t) in out.iter_mut().zip([phi + delta, phi - delta]) {
        let (s, c) = t.sin_cos();
        *o = [c, s];
    }
    if delta == 0.0 { 1 } else { 2 }
}

/// The real roots of `Σ cᵢ tⁱ` (degree ≤ 4, constant first) into `out`: each simple root
/// bracketed between the critical points (the derivative's roots, found the same way) and the
/// Cauchy bound and found by safeguarded Newton; a critical point where the polynomial vanishes
/// to rounding counts as a (double) root.
fn real_roots(c: &[f64], out: &mut [f64; 4]) -> usize {
    let big = c.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if !(big > 0.0 && big.is_finite()) {
        return 0;
    }
    let mut n = c.len() - 1;
    while n > 0 && c[n].abs() <= 1e-13 * big {
        n -= 1;
    }
    match n {
        0 => return 0,
        1 => {
            out[0] = -c[0] / c[1];
            return 1;
        }
        _ => {}
    }
    let mut d = [0.0; 4];
    for i in 1..=n {
        d[i - 1] = i as f64 * c[i];
    }
    let mut crit = [0.0; 4];
    let m = real_roots(&d[..n], &mut crit);
    let bound = 1.0 + (0..n).map(|i| (c[i] / c[n]).abs()).fold(0.0, f64::max);
    let eval = |t: f64| {
        let (mut f, mut df, mut mag) = (0.0, 0.0, 0.0);
        for &ci in c[..=n].iter().rev() {
            df = df * t + f;
            f = f * t + ci;
            mag = mag * t.abs() + ci.abs();
        }
        (f, df, mag)
    };
    let mut pts = [0.0; 6];
    pts[0] = -bound;
    for i in 0..m {
        pts[i + 1] = crit[i].clamp(-bound, bound);
    }
    pts[m + 1] = bound;
    let mut k = 0;
    for i in 0..=m {
        let (a, b) = (pts[i], pts[i + 1]);
        let (fa, fb) = (eval(a).0, eval(b).0);
        if (fa < 0.0) != (fb < 0.0) && fa != 0.0 && fb != 0.0 && k < 4 {
            out[k] = bracketed_root(&eval, a, b, fa);
            k += 1;
        }
        if i < m && k < 4 {
            let (f, _, mag) = eval(b);
            if f.abs() <= 1e-12 * mag {
                out[k] = b;
                k += 1;
            }
        }
    }
    k
}

/// The root of `f` in `[a, b]` (`f(a)` of sign `fa`, `f(b)` of the other) by Newton's method,
/// falling back to bisection where a step would leave the bracket.
fn bracketed_root(f: &impl Fn(f64) -> (f64, f64, f64), mut a: f64, mut b: f64, fa: f64) -> f64 {
    let mut x = 0.5 * (a + b);
    for _ in 0..100 {
        let (fx, dfx, _) = f(x);
        if fx == 0.0 {
            return x;
        }
        if (fx < 0.0) == (fa < 0.0) {
            a = x;
        } else {
            b = x;
        }
        let newton = x - fx / dfx;
        let next = if newton > a.min(b) && newton < a.max(b) { newton } else { 0.5 * (a + b) };
        if (next - x).abs() <= 1e-16 * (1.0 + x.abs()) {
            return next;
        }
        x = next;
    }
    x
}

/// Every θ with `A c² + 2B cs + C s² + D c + E s + F = 0` (`c, s = cos θ, sin θ`; ≤ 4 into
/// `out`): the half-angle quartic about a quarter turn `φ` chosen so that the substitution's
/// blind spot `φ + π` is no root, each root then polished by Newton on the trigonometric form.
fn circle_quadratic(k: [f64; 6], out: &mut [f64; 4]) -> usize {
    let [a, b, c, d, e, f] = k;
    let q = |t: f64| {
        let (s, co) = t.sin_cos();
        let v = a * co * co + 2.0 * b * co * s + c * s * s + d * co + e * s + f;
        let dv = 2.0 * (c - a) * co * s + 2.0 * b * (co * co - s * s) - d * s + e * co;
        (v, dv)
    };
    // (sin φ, cos φ) of the quarter turns, exactly.
    const QUARTERS: [(f64, f64); 4] = [(0.0, 1.0), (1.0, 0.0), (0.0, -1.0), (-1.0, 0.0)];
    let at_opposite =
        |&(s, co): &(f64, f64)| (a * co * co + 2.0 * b * co * s + c * s * s - d * co - e * s + f).abs();
    let (i, &(sp, cp)) = QUARTERS
        .iter()
        .enumerate()
        .max_by(|x, y| at_opposite(x.1).total_cmp(&at_opposite(y.1)))
        .unwrap_or((0, &(0.0, 1.0)));
    let phi = i as f64 * std::f64::consts::FRAC_PI_2;
    // The form in θ′ = θ − φ: u = R(φ) u′, S′ = R(φ)ᵀ S R(φ), L′ = R(φ)ᵀ L.
    let r = [[cp, -sp], [sp, cp]];
    let s_m = [[a, b], [b, c]];
    let rt_s_r = |i: usize, j: usize| -> f64 {
        (0..2).map(|k| (0..2).map(|l| r[k][i] * s_m[k][l] * r[l][j]).sum::<f64>()).sum()
    };
    let (a2, b2, c2) = (rt_s_r(0, 0), rt_s_r(0, 1), rt_s_r(1, 1));
    let (d2, e2) = (r[0][0] * d + r[1][0] * e, r[0][1] * d + r[1][1] * e);
    let poly =
        [a2 + d2 + f, 4.0 * b2 + 2.0 * e2, -2.0 * a2 + 4.0 * c2 + 2.0 * f, -4.0 * b2 + 2.0 * e2, a2 - d2 + f];
    let mut t = [0.0; 4];
    let n = real_roots(&poly, &mut t);
    for (o, &ti) in out.iter_mut().zip(&t[..n]) {
        let mut th = phi + 2.0 * ti.atan();
        for _ in 0..2 {
            let (v, dv) = q(th);
            let next = th - v / dv;
            if dv != 0.0 && q(next).0.abs() < v.abs() {
                th = next;
            }
        }
        *o = th;
    }
    n
}

/// Subproblem 5's circle pairs: every `(ua, ub)` on the unit circle with
/// `a.m·ua + a.c = b.m·ub + b.c`, as `[cos a, sin a, cos b, sin b]` (≤ 4 into `out`).
fn circle_pairs(a: &Side, b: &Side, out: &mut [[f64; 4]; 4]) -> usize {
    let (ka, kb) = (a.conditioning(), b.conditioning());
    if ka.max(kb) > RANK_TOL {
        return if kb >= ka { eliminate(a, b, out, false) } else { eliminate(b, a, out, true) };
    }
    // Both of rank ≤ 1: a combination of the rows frees one side of the other.
    let n = triangular(a, b, out, false);
    if n > 0 { n } else { triangular(b, a, out, true) }
}

/// [`circle_pairs`] with `inv.m` invertible: `ub = inv.m⁻¹ (free.m·ua + free.c − inv.c)` on the
/// unit circle is a quadratic in `ua` ([`circle_quadratic`]). `swap` puts `inv`'s first.
fn eliminate(free: &Side, inv: &Side, out: &mut [[f64; 4]; 4], swap: bool) -> usize {
    let det = inv.det();
    let adj = [[inv.m[1][1], -inv.m[0][1]], [-inv.m[1][0], inv.m[0][0]]];
    let dc = [free.c[0] - inv.c[0], free.c[1] - inv.c[1]];
    let p: [[f64; 2]; 2] =
        std::array::from_fn(|i| std::array::from_fn(|j| adj[i][0] * free.m[0][j] + adj[i][1] * free.m[1][j]));
    let q: [f64; 2] = std::array::from_fn(|i| adj[i][0] * dc[0] + adj[i][1] * dc[1]);
    // |p·u + q|² = det²
    let form = [
        p[0][0] * p[0][0] + p[1][0] * p[1][0],
        p[0][0] * p[0][1] + p[1][0] * p[1][1],
        p[0][1] * p[0][1] + p[1][1] * p[1][1],
        2.0 * (p[0][0] * q[0] + p[1][0] * q[1]),
        2.0 * (p[0][1] * q[0] + p[1][1] * q[1]),
        q[0] * q[0] + q[1] * q[1] - det * det,
    ];
    let mut th = [0.0; 4];
    let n = circle_quadratic(form, &mut th);
    for (o, t) in out.iter_mut().zip(&th[..n]) {
        let (s, c) = t.sin_cos();
        // v = det · ub
        let v = [(p[0][0] * c + p[0][1] * s + q[0]) / det, (p[1][0] * c + p[1][1] * s + q[1]) / det];
        let len = v[0].hypot(v[1]);
        let v = if len > 0.0 { [v[0] / len, v[1] / len] } else { [1.0, 0.0] };
        *o = if swap { [v[0], v[1], c, s] } else { [c, s, v[0], v[1]] };
    }
    n
}

/// [`circle_pairs`] with `sing.m` of rank ≤ 1: its left null vector `ℓ` gives
/// `ℓᵀ free.m·ua = ℓᵀ (sing.c − free.c)` (≤ 2 `ua`), the other row then `ub` (≤ 2 each).
fn triangular(free: &Side, sing: &Side, out: &mut [[f64; 4]; 4], swap: bool) -> usize {
    let m = &sing.m;
    let cols = [[m[0][0], m[1][0]], [m[0][1], m[1][1]]];
    let long = if cols[0][0].hypot(cols[0][1]) >= cols[1][0].hypot(cols[1][1]) { cols[0] } else { cols[1] };
    let len = long[0].hypot(long[1]);
    let (l, r) = if len > 0.0 {
        ([-long[1] / len, long[0] / len], [long[0] / len, long[1] / len])
    } else {
        return 0;
    };
    let lf = [l[0] * free.m[0][0] + l[1] * free.m[1][0], l[0] * free.m[0][1] + l[1] * free.m[1][1]];
    let scale = free.m.iter().flatten().fold(0.0f64, |s, v| s.max(v.abs()));
    if lf[0].hypot(lf[1]) <= 1e-9 * scale {
        return 0;
    }
    let mut ua = [[0.0; 2]; 2];
    let na =
        linear_trig(lf[0], lf[1], l[0] * (sing.c[0] - free.c[0]) + l[1] * (sing.c[1] - free.c[1]), &mut ua);
    let rm = [r[0] * m[0][0] + r[1] * m[1][0], r[0] * m[0][1] + r[1] * m[1][1]];
    let mut k = 0;
    for &[c, s] in &ua[..na] {
        let rhs: f64 =
            (0..2).map(|i| r[i] * (free.m[i][0] * c + free.m[i][1] * s + free.c[i] - sing.c[i])).sum();
        let mut ub = [[0.0; 2]; 2];
        let nb = linear_trig(rm[0], rm[1], rhs, &mut ub);
        for &[cb, sb] in &ub[..nb] {
            out[k] = if swap { [cb, sb, c, s] } else { [c, s, cb, sb] };
            k += 1;
        }
    }
    k
}

/// A branch of the position problem at one θ₄ with its orientation error.
#[derive(Debug, Clone, Copy, Default)]
struct Node {
    /// θ₁, θ₂, θ₃ (in (−π, π]) and θ₄.
    a: [f64; 4],
    /// `R_w`, the rotation left for joints 5 and 6.
    rw: DMat3,
    /// The orientation error `h₅ᵀ R_w h₆ − h₅ᵀ h₆`.
    e: f64,
}

/// What every θ₄ of one solve shares: the target's rotation times `R₀ᵀ`, side 1 of
/// subproblem 5 and its vectors.
struct Target {
    rt: DMat3,
    side1: Side,
    p0: DVec3,
    p1: DVec3,
}

/// The largest difference of θ₁..θ₃ between two nodes, wrapped.
fn gap(a: &Node, b: &Node) -> f64 {
    (0..3).map(|i| wrap_angle(a.a[i] - b.a[i]).abs()).fold(0.0, f64::max)
}

/// The node of `nodes` nearest `to` ([`gap`]), if within [`MATCH_RAD`].
fn nearest<'a>(to: &Node, nodes: &'a [Node]) -> Option<&'a Node> {
    nodes
        .iter()
        .map(|n| (gap(to, n), n))
        .filter(|(g, _)| *g <= MATCH_RAD)
        .min_by(|x, y| x.0.total_cmp(&y.0))
        .map(|x| x.1)
}

/// Which node of `b` continues each of `a` (one to one, within [`MATCH_RAD`]): the closest
/// pairs first.
fn matching(a: &[Node], b: &[Node]) -> [Option<usize>; 4] {
    let mut pairs: Vec<(f64, usize, usize)> = Vec::with_capacity(16);
    for (i, x) in a.iter().enumerate() {
        for (j, y) in b.iter().enumerate() {
            let g = gap(x, y);
            if g <= MATCH_RAD {
                pairs.push((g, i, j));
            }
        }
    }
    pairs.sort_by(|x, y| x.0.total_cmp(&y.0));
    let (mut out, mut used) = ([None; 4], [false; 4]);
    for (_, i, j) in pairs {
        if out[i].is_none() && !used[j] {
            out[i] = Some(j);
            used[j] = true;
        }
    }
    out
}

/// The golden ratio's conjugate, (√5 − 1)/2.
const GOLDEN: f64 = 0.618_033_988_749_894_9;

impl SearchIk {
    /// Fits the model to a six-joint chain: axes 5 and 6 intersecting, or else (read from the
    /// tip) axes 1 and 2. Returns the reason when the chain has neither, or when joints 1–3 of
    /// the model are all parallel (subproblem 5 degenerates there; the UR closed form's case).
    pub fn detect(chain: &SerialChain) -> Result<Self, String> {
        fit_either_way(chain, Self::fit)
    }

    fn fit(
        ax: [(DVec3, DVec3); 6],
        tip0: &Iso3,
        reversed: bool,
        tol: f64,
        scale: f64,
    ) -> Result<Self, String> {
        let n = |i: usize| if reversed { 6 - i } else { i + 1 };
        let w = meet(ax[4], ax[5], tol, &format!("{} and {}", n(4), n(5)))?;
        let parallel = |a: DVec3, b: DVec3| a.cross(b).length() < 1e-9;
        if parallel(ax[0].0, ax[1].0) && parallel(ax[1].0, ax[2].0) {
            return Err(format!("joints {}, {} and {} are parallel", n(0), n(1), n(2)));
        }
        Ok(Self { m: EndModel::new(&ax, tip0, reversed, w), samples: DEFAULT_SAMPLES, scale })
    }

    /// The same solver sampling θ₄ at `n` points over the circle (at least 16).
    pub fn with_samples(mut self, n: usize) -> Result<Self, String> {
        if !(16..=100_000).contains(&n) {
            return Err(format!("the search needs 16 to 100000 samples, got {n}"));
        }
        self.samples = n;
        Ok(self)
    }

    /// The number of θ₄ samples.
    pub fn samples(&self) -> usize {
        self.samples
    }

    /// Whether the model reads the chain from the tip (axes 1 and 2 intersecting).
    pub fn reversed(&self) -> bool {
        self.m.reversed
    }

    fn target(&self, t: &Iso3) -> Target {
        let (h, o) = (&self.m.h, &self.m.o);
        let p0 = o[0] - o[1];
        let p1 = t.transform_point(self.m.w_tip) - o[0];
        Target {
            rt: DMat3::from_quat(t.rotation) * self.m.r0_t,
            side1: Side::new(p0, p1, -h[0], h[1]),
            p0,
            p1,
        }
    }

    /// The branches of the position problem at `th4` into `out` (≤ 4).
    fn nodes(&self, t: &Target, th4: f64, out: &mut [Node; 4]) -> usize {
        let (h, o) = (&self.m.h, &self.m.o);
        let (s4, c4) = th4.sin_cos();
        let r4 = rot_sc(h[3], s4, c4);
        let p2 = o[2] - o[1];
        let p3 = o[3] + r4 * (self.m.w - o[3]) - o[2];
        let mut pairs = [[0.0; 4]; 4];
        let n = circle_pairs(&t.side1, &Side::new(p2, p3, h[2], h[1]), &mut pairs);
        let mut k = 0;
        for &[c1, s1, c3, s3] in &pairs[..n] {
            let lhs = t.p0 + rot_sc(-h[0], s1, c1) * t.p1;
            let rhs = p2 + rot_sc(h[2], s3, c3) * p3;
            let [s2, c2] = sp1(rhs, lhs, h[1]);
            let r2 = rot_sc(h[1], s2, c2);
            if (r2 * rhs - lhs).length() > 1e-6 * self.scale {
                continue;
            }
            let r1234 = rot_sc(h[0], s1, c1) * r2 * rot_sc(h[2], s3, c3) * r4;
            let rw = r1234.transpose() * t.rt;
            let e = h[4].dot(rw * h[5]) - h[4].dot(h[5]);
            out[k] = Node { a: [s1.atan2(c1), s2.atan2(c2), s3.atan2(c3), th4], rw, e };
            k += 1;
        }
        k
    }

    /// The node at `x` on the branch of `near`, if the branch goes on there.
    fn follow(&self, t: &Target, x: f64, near: &Node) -> Option<Node> {
        let mut v = [Node::default(); 4];
        let m = self.nodes(t, x, &mut v);
        nearest(near, &v[..m]).copied()
    }

    /// The root of a branch's error between nodes `a` and `b` of opposite signs (Illinois).
    fn refine(&self, t: &Target, mut a: Node, mut b: Node) -> Option<Node> {
        let (mut fa, mut fb) = (a.e, b.e);
        let mut side = 0i8;
        let mut last = f64::NAN;
        for _ in 0..100 {
            let (xa, xb) = (a.a[3], b.a[3]);
            let mut x = (xa * fb - xb * fa) / (fb - fa);
            if !(x > xa.min(xb) && x < xa.max(xb)) {
                x = 0.5 * (xa + xb);
            }
            if (x - last).abs() <= 1e-13 || (xb - xa).abs() <= 1e-13 {
                break;
            }
            last = x;
            // The branch at x is the node nearest the interpolation of its ends (near a fold
            // the branch it meets is as near either end).
            let f = (x - xa) / (xb - xa);
            let mut near = a;
            for i in 0..3 {
                near.a[i] = a.a[i] + f * wrap_angle(b.a[i] - a.a[i]);
            }
            let n = self.follow(t, x, &near)?;
            if n.e == 0.0 {
                return Some(n);
            }
            if (n.e < 0.0) == (fa < 0.0) {
                (a, fa) = (n, n.e);
                if side == -1 {
                    fb *= 0.5;
                }
                side = -1;
            } else {
                (b, fb) = (n, n.e);
                if side == 1 {
                    fa *= 0.5;
                }
                side = 1;
            }
        }
        Some(if a.e.abs() <= b.e.abs() { a } else { b })
    }

    /// A branch `a` that ends at a fold before `x_out` (where it meets another, two of the
    /// quartic's roots becoming complex): the fold by bisection, then the root between `a` and
    /// it if the error changes sign (the branch it meets is searched from its own side), or the
    /// fold itself if the error vanishes there.
    fn fold(&self, t: &Target, a: &Node, mut x_out: f64, found: &mut Vec<Node>) {
        let mut last = *a;
        for _ in 0..40 {
            let x = 0.5 * (last.a[3] + x_out);
            match self.follow(t, x, &last) {
                Some(n) => last = n,
                None => x_out = x,
            }
            if (x_out - last.a[3]).abs() <= 1e-12 {
                break;
            }
        }
        if (last.e < 0.0) != (a.e < 0.0) {
            found.extend(self.refine(t, *a, last));
        } else if last.e.abs() < 1e-6 {
            found.push(last);
        }
    }

    /// Roots between `prev` and `next` around a sample `cur` where |e| has a local minimum
    /// without a sign change: golden section on `sign·e`; two roots if it crosses zero, the
    /// minimum itself if it nearly touches.
    fn dip(&self, t: &Target, prev: &Node, cur: &Node, next: &Node, found: &mut Vec<Node>) {
        let s = cur.e.signum();
        let (mut lo, mut hi) = (*prev, *next);
        let mut best = *cur;
        for _ in 0..60 {
            let (x0, x1) = (lo.a[3], hi.a[3]);
            if x1 - x0 <= 1e-12 {
                break;
            }
            let xm = best.a[3];
            // Probe the larger part, at the golden point of it.
            let x = if xm - x0 > x1 - xm {
                xm - (1.0 - GOLDEN) * (xm - x0)
            } else {
                xm + (1.0 - GOLDEN) * (x1 - xm)
            };
            let Some(n) = self.follow(t, x, &best) else { return };
            if s * n.e <= 0.0 {
                let (l, r) = if x < xm { (lo, best) } else { (best, hi) };
                found.extend(self.refine(t, l, n));
                found.extend(self.refine(t, n, r));
                return;
            }
            if s * n.e < s * best.e {
                if x < xm {
                    hi = best
                } else {
                    lo = best
                }
                best = n;
            } else if x < xm {
                lo = n;
            } else {
                hi = n;
            }
        }
        if s * best.e < 1e-6 {
            found.push(best);
        }
    }

    /// Every root of every branch's error over the circle of θ₄ (see the module doc).
    fn roots(&self, t: &Target) -> Vec<Node> {
        let n = self.samples;
        let step = TAU / n as f64;
        let grid: Vec<([Node; 4], usize)> = (0..n)
            .map(|k| {
                let mut v = [Node::default(); 4];
                let m = self.nodes(t, -PI + step * k as f64, &mut v);
                (v, m)
            })
            .collect();
        // θ₄ of a sample unwrapped past the last one.
        let shifted = |k: usize, turn: f64| {
            let (v, m) = grid[k % n];
            let mut v = v;
            v.iter_mut().for_each(|x| x.a[3] += turn);
            (v, m)
        };
        let mut found = Vec::new();
        for k in 0..n {
            let (cur, mc) = &grid[k];
            let (next, mn) = shifted(k + 1, if k + 1 == n { TAU } else { 0.0 });
            let (prev, mp) = if k == 0 { shifted(n - 1, -TAU) } else { grid[k - 1] };
            // One to one between neighbouring samples; branches that end before the next sample
            // or begin after this one are followed to their fold.
            let fwd = matching(&cur[..*mc], &next[..mn]);
            let back = matching(&next[..mn], &cur[..*mc]);
            let x = -PI + step * k as f64;
            for (i, c) in cur[..*mc].iter().enumerate() {
                if fwd[i].is_none() {
                    self.fold(t, c, x + step, &mut found);
                }
            }
            for (j, c) in next[..mn].iter().enumerate() {
                if back[j].is_none() {
                    self.fold(t, c, x, &mut found);
                }
            }
            for (i, c) in cur[..*mc].iter().enumerate() {
                if c.e == 0.0 {
                    found.push(*c);
                    continue;
                }
                let Some(b) = fwd[i].map(|j| &next[j]) else { continue };
                if (c.e < 0.0) != (b.e < 0.0) && b.e != 0.0 {
                    found.extend(self.refine(t, *c, *b));
                    continue;
                }
                let Some(p) = matching(&cur[..*mc], &prev[..mp])[i].map(|j| &prev[j]) else { continue };
                let s = c.e.signum();
                let (ep, ec, en) = (s * p.e, s * c.e, s * b.e);
                let curve = en - 2.0 * ec + ep;
                if ep > 0.0
                    && ec <= ep
                    && ec <= en
                    && curve > 0.0
                    && ec - (en - ep).powi(2) / (8.0 * curve) < 0.5 * ec
                {
                    self.dip(t, p, c, b, &mut found);
                }
            }
        }
        found
    }

    /// The search's branches for a tip frame, angles in (−π, π], not verified.
    fn raw_branches(&self, tip: &Iso3) -> Vec<Joints> {
        let Some(model_tip) = self.m.model_tip(tip) else { return Vec::new() };
        let t = self.target(&model_tip);
        let h = &self.m.h;
        self.roots(&t)
            .iter()
            .map(|r| {
                let [s5, c5] = sp1(h[5], r.rw * h[5], h[4]);
                let r5 = rot_sc(h[4], s5, c5);
                let [s6, c6] = sp1(self.m.x6, r5.transpose() * r.rw * self.m.x6, h[5]);
                self.m.joints([r.a[0], r.a[1], r.a[2], r.a[3], s5.atan2(c5), s6.atan2(c6)])
            })
            .collect()
    }

    /// The distinct branches for a tip frame, each polished on and verified against the chain's
    /// FK, angles in (−π, π], limits not applied.
    pub fn branches(&self, chain: &SerialChain, tip: &Iso3) -> Vec<Joints> {
        verified_branches(chain, tip, self.raw_branches(tip), VERIFIED.0, VERIFIED.1)
    }
}

impl IkSolver for SearchIk {
    fn solve(&self, chain: &SerialChain, tip: &Iso3) -> Vec<Joints> {
        with_turns(chain, &self.branches(chain, tip))
    }

    fn solve_nearest(&self, chain: &SerialChain, tip: &Iso3, near: &Joints) -> Option<Joints> {
        nearest_branch(chain, tip, self.raw_branches(tip), VERIFIED, near)
    }

    fn name(&self) -> &str {
        "search"
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::chain::Joint;
    use crate::robot::{NumericIk, SphericalIk, joint_distance};
    use rand::{Rng, SeedableRng};

    /// (origin xyz, origin rpy, axis, limits) per joint.
    type Spec = ([f64; 3], [f64; 3], [f64; 3], [f64; 2]);

    fn chain(spec: &[Spec], tip: Iso3) -> SerialChain {
        let joints = spec
            .iter()
            .enumerate()
            .map(|(i, &(xyz, rpy, axis, limits))| Joint {
                name: format!("joint_{}", i + 1),
                origin: Iso3::from_xyz_rpy(xyz, rpy),
                axis: DVec3::from_array(axis).normalize(),
                limits,
                velocity: None,
            })
            .collect();
        SerialChain { joints, tip, root_link: "base_link".into(), tip_link: "tool0".into() }
    }

    /// `chain` with joint `k` held at `v` (folded into the next origin or the tip), as
    /// `redundant::held_chain` does (not imported: `redundant` imports this module).
    fn held(chain: &SerialChain, k: usize, v: f64) -> SerialChain {
        let mut c = chain.clone();
        let j = c.joints.remove(k);
        let fold = j.origin * Iso3::from_rotation(glam::DQuat::from_axis_angle(j.axis, v));
        match c.joints.get_mut(k) {
            Some(next) => next.origin = fold * next.origin,
            None => c.tip = fold * c.tip,
        }
        c
    }

    fn deg(lo: f64, hi: f64) -> [f64; 2] {
        [lo.to_radians(), hi.to_radians()]
    }

    /// The Fanuc CRX-10iA as FANUC's `crx10ia_urdf_macro.xacro` writes it (flange 0.16 m past J6).
    pub(super) fn crx10ia() -> SerialChain {
        let spec: [Spec; 6] = [
            ([0.0, 0.0, 0.245], [0.0; 3], [0.0, 0.0, 1.0], deg(-190.0, 190.0)),
            ([0.0; 3], [0.0; 3], [0.0, 1.0, 0.0], deg(-179.9, 179.9)),
            ([0.0, 0.0, 0.540], [0.0; 3], [0.0, -1.0, 0.0], deg(-71.0, 251.0)),
            ([0.0; 3], [0.0; 3], [-1.0, 0.0, 0.0], deg(-190.0, 190.0)),
            ([0.540, 0.0, 0.0], [0.0; 3], [0.0, -1.0, 0.0], deg(-179.9, 179.9)),
            ([0.0, -0.150, 0.0], [0.0; 3], [-1.0, 0.0, 0.0], deg(-225.0, 225.0)),
        ];
        chain(&spec, Iso3::from_xyz_rpy([0.160, 0.0, 0.0], [0.0; 3]))
    }

    /// The Kinova Gen3 (7 joints) as `kortex_description`'s `gen3_macro.xacro` writes it (its
    /// rounded π/2 = 1.5708 included), to `end_effector_link`.
    #[allow(clippy::approx_constant)] // the URDF's own rounded π and π/2
    fn gen3() -> SerialChain {
        let z = [0.0, 0.0, 1.0];
        let (wide, p) = ([-TAU, TAU], 1.5708);
        let spec: [Spec; 7] = [
            ([0.0, 0.0, 0.15643], [3.1416, 0.0, 0.0], z, wide),
            ([0.0, 0.005375, -0.12838], [p, 0.0, 0.0], z, [-2.24, 2.24]),
            ([0.0, -0.21038, -0.006375], [-p, 0.0, 0.0], z, wide),
            ([0.0, 0.006375, -0.21038], [p, 0.0, 0.0], z, [-2.57, 2.57]),
            ([0.0, -0.20843, -0.006375], [-p, 0.0, 0.0], z, wide),
            ([0.0, 0.00017505, -0.10593], [p, 0.0, 0.0], z, [-2.09, 2.09]),
            ([0.0, -0.10593, -0.00017505], [-p, 0.0, 0.0], z, wide),
        ];
        chain(&spec, Iso3::from_xyz_rpy([0.0, 0.0, -0.061525], [PI, 0.0, 0.0]))
    }

    /// A seeded random chain whose axes 5 and 6 meet (joint 6's frame on axis 5), nothing else.
    pub(super) fn random_chain(seed: u64) -> SerialChain {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut v = |s: f64| std::array::from_fn::<f64, 3, _>(|_| rng.random_range(-s..s));
        let mut spec: Vec<Spec> = (0..6).map(|_| (v(0.3), v(PI), [0.0, 0.0, 1.0], [-PI, PI])).collect();
        let d = v(0.3)[0];
        spec[5].0 = [0.0, 0.0, d];
        chain(&spec, Iso3::from_xyz_rpy(v(0.2), v(PI)))
    }

    fn random_q(chain: &SerialChain, rng: &mut impl Rng) -> Joints {
        let l = chain.limits();
        Joints::from_fn(6, |i| rng.random_range(l[i][0].max(-PI)..l[i][1].min(PI)))
    }

    /// FK → solve: every solution reproducing the pose; the number of trials whose original
    /// configuration is not among the solutions (within 1e-7 rad).
    fn round_trips(chain: &SerialChain, ik: &SearchIk, trials: usize, seed: u64) -> usize {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut missed = 0;
        for _ in 0..trials {
            let q = random_q(chain, &mut rng);
            let tip = chain.fk(&q);
            let sols = ik.solve(chain, &tip);
            for s in &sols {
                let (dp, dr) = chain.fk(s).distance(&tip);
                assert!(dp <= 1e-9 && dr <= 1e-9, "{q:?} → {s:?}: {dp:.1e} m, {dr:.1e} rad");
            }
            let best = sols.iter().map(|s| joint_distance(s, &q)).fold(f64::INFINITY, f64::min);
            missed += usize::from(best > 1e-7);
        }
        missed
    }

    #[test]
    fn real_roots_of_quartics_with_simple_and_double_roots() {
        let mut r = [0.0; 4];
        // (t − 1)(t + 2)(t − 3)(t + 0.5) = t⁴ − 1.5t³ − 6t² + 3.5t + 3
        assert_eq!(real_roots(&[3.0, 3.5, -6.0, -1.5, 1.0], &mut r), 4);
        let mut v = r.to_vec();
        v.sort_by(f64::total_cmp);
        for (a, b) in v.iter().zip([-2.0, -0.5, 1.0, 3.0]) {
            assert!((a - b).abs() < 1e-14, "{v:?}");
        }
        // (t − 1)² (t² + 1): one double root.
        let n = real_roots(&[1.0, -2.0, 2.0, -2.0, 1.0], &mut r);
        assert!(n >= 1 && r[..n].iter().all(|t| (t - 1.0).abs() < 1e-7), "{:?}", &r[..n]);
        // t² + 1: none; a leading zero drops the degree.
        assert_eq!(real_roots(&[1.0, 0.0, 1.0, 0.0, 0.0], &mut r), 0);
        assert_eq!(real_roots(&[-4.0, 0.0, 1.0, 0.0, 0.0], &mut r), 2);
    }

    #[test]
    fn the_crx_10ia_is_searched_forward_and_round_trips() {
        let c = crx10ia();
        let ik = SearchIk::detect(&c).unwrap();
        assert!(!ik.reversed());
        for other in [super::super::OpwIk::detect(&c).err(), super::super::UrIk::detect(&c).err()] {
            assert!(other.is_some());
        }
        assert!(SphericalIk::detect(&c).is_err());
        assert_eq!(round_trips(&c, &ik, 300, 1), 0);
    }

    #[test]
    fn a_gen3_with_any_joint_held_is_searched_and_round_trips() {
        let g = gen3();
        let mut missed = 0;
        for k in 0..7 {
            let sub = held(&g, k, 0.4);
            assert!(SphericalIk::detect(&sub).is_err(), "joint {} held", k + 1);
            let ik = SearchIk::detect(&sub).unwrap_or_else(|e| panic!("joint {} held: {e}", k + 1));
            // The last pair of the held chain meets unless joint 6 is held (then 1, 2 do).
            assert_eq!(ik.reversed(), k == 5, "joint {} held", k + 1);
            missed += round_trips(&sub, &ik, 40, 10 + k as u64);
        }
        // Roots closer than the sampling resolves (near a fold) are missed now and then.
        assert!(missed <= 7 * 40 / 20, "{missed} of {} missed", 7 * 40);
    }

    #[test]
    fn random_chains_with_axes_5_and_6_meeting_round_trip() {
        let mut missed = 0;
        for seed in 0..6 {
            let c = random_chain(seed);
            let ik = SearchIk::detect(&c).unwrap();
            assert!(!ik.reversed());
            missed += round_trips(&c, &ik, 40, 100 + seed);
        }
        assert!(missed <= 6 * 40 / 20, "{missed} of {} missed", 6 * 40);
    }

    /// The distinct branches of `sols` (wrapped to (−π, π]).
    fn branches(sols: &[Joints]) -> Vec<Joints> {
        let mut b: Vec<Joints> = sols.iter().map(|q| q.map(wrap_angle)).collect();
        crate::robot::dedup_solutions(&mut b);
        b
    }

    #[test]
    fn the_search_finds_every_branch_numeric_ik_finds_with_many_seeds() {
        let numeric = NumericIk { seeds: 400, ..NumericIk::default() };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let gen3_held = held(&gen3(), 3, -0.7);
        let mut missing = 0;
        for c in [crx10ia(), gen3_held, random_chain(3)] {
            let ik = SearchIk::detect(&c).unwrap();
            for _ in 0..3 {
                let tip = c.fk(&random_q(&c, &mut rng));
                let ours = branches(&ik.solve(&c, &tip));
                let theirs = branches(&numeric.solve(&c, &tip));
                missing +=
                    theirs.iter().filter(|q| !ours.iter().any(|s| joint_distance(s, q) < 1e-6)).count();
            }
        }
        assert_eq!(missing, 0);
    }

    #[test]
    fn closed_form_arms_get_the_same_branches_from_the_search() {
        // The UR5e (axes 5, 6 meet) and the VS-087 (spherical wrist): the search must find
        // exactly the closed forms' branches.
        for name in ["ur5e", "vs087"] {
            let arm = crate::robot::presets::arm(name).unwrap();
            let ik = SearchIk::detect(&arm.chain).unwrap();
            for (i, tip) in crate::robot::random_reachable_poses(&arm, 40, 3).iter().enumerate() {
                let closed = branches(&arm.ik(tip));
                let ours = branches(&ik.solve(&arm.chain, tip));
                assert_eq!(ours.len(), closed.len(), "{name} pose {i}: {ours:?} vs {closed:?}");
                for q in &closed {
                    assert!(ours.iter().any(|s| joint_distance(s, q) < 1e-7), "{name} pose {i}: {q:?}");
                }
            }
        }
    }

    #[test]
    fn detection_refuses_a_chain_without_intersecting_end_axes() {
        let mut c = random_chain(1);
        c.joints[5].origin = Iso3::from_xyz_rpy([0.1, 0.05, 0.2], [0.3, 0.2, 0.1]);
        let e = SearchIk::detect(&c).unwrap_err();
        assert!(
            e.contains("joints 5 and 6 do not intersect") && e.contains("read from the tip, joints 2 and 1"),
            "{e}"
        );
        let short = SerialChain { joints: c.joints[..5].to_vec(), ..c.clone() };
        assert!(SearchIk::detect(&short).unwrap_err().contains("5 joints"));
        assert!(SearchIk::detect(&crx10ia()).unwrap().with_samples(3).is_err());
    }

    #[test]
    fn solve_nearest_is_the_nearest_of_all() {
        let c = crx10ia();
        let ik = SearchIk::detect(&c).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        for _ in 0..20 {
            let tip = c.fk(&random_q(&c, &mut rng));
            let near = random_q(&c, &mut rng);
            let all = ik.solve(&c, &tip);
            let best = all.iter().map(|s| joint_distance(s, &near)).fold(f64::INFINITY, f64::min);
            let got = ik.solve_nearest(&c, &tip, &near).unwrap();
            assert!((joint_distance(&got, &near) - best).abs() < 1e-9);
        }
    }
}
