//! Paths of the whole robot: the base `(x, y, yaw)` and the arm's joints as one curve (9-D for
//! six joints), timed as one piece.
//!
//! - **Input**: base waypoints (a base path's, straight pieces), the arm's configurations at the
//!   two ends, the limits.
//! - **Output**: a [`BodyPath`]: a C² cubic spline through the base waypoints (yaw unwrapped) with
//!   the joints going linearly from the first configuration to the last along it, its states
//!   for a collision check ([`BodyPath::states`]) and its time parameterisation
//!   ([`BodyPath::parameterise`]).
//! - **Knots**: each base waypoint at the time the base alone would need to get there at its
//!   speed limits (the larger of travel and turn), so the spline's speed is about even along it.
//!   Straight through two waypoints; the joints stay linear (a cubic spline reproduces a line).
//! - **Smoothing**: the spline cuts and overshoots a path's corners, so it is checked; where it
//!   collides, [`BodyPath::through`] with more `refinement` inserts the midpoints of the pieces,
//!   which pulls the spline towards the straight pieces (at refinement `r`, `2ʳ` sub-pieces each).
//! - **Timing**: TOPP-RA under every limit at once: each joint's velocity and acceleration, the
//!   base's per-axis (world x, y, yaw) limits, its turn limits on yaw, its speed along the path
//!   (exact: `|p′|·ṡ ≤ v`) and its planar acceleration `|p′·s̈ + p″·ṡ²| ≤ a` (inside a 16-gon
//!   inscribed in the circle of radius `a`, a vertex along the path's tangent: each side one
//!   linear constraint; exact on a straight move, within cos(π/16) = 98 % of `a` on a curve).

use std::f64::consts::PI;

use super::spline::CubicSpline;
use super::topp::{self, Constraints, Parameterisation};
use crate::error::{Error, Result};
use crate::robot::{BaseLimits, BasePose, Joints, MAX_JOINTS, wrap_angle};

/// The whole robot's state: the base pose and the arm's joints.
pub type BodyState = (BasePose, Joints);

/// The coordinates of a whole-body path: the base's x, y, yaw and up to [`MAX_JOINTS`] joints.
const BODY: usize = 3 + MAX_JOINTS;

/// Sides of the polygon bounding the base's planar acceleration.
const ACCELERATION_POLYGON_SIDES: usize = 16;

/// A whole-body path: `(x, y, yaw, q₁…qₙ)(s)`.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyPath {
    spline: CubicSpline<BODY>,
    /// The arm's joints, `n`.
    dof: usize,
    /// The two ends exactly (yaw wrapped).
    ends: [BodyState; 2],
}

impl BodyPath {
    /// The spline through `base` (≥ 2 waypoints; each piece cut into `2^refinement` equal
    /// sub-pieces), the joints linear from `q0` at the first to `q1` at the last.
    pub fn through(
        base: &[BasePose],
        q0: &Joints,
        q1: &Joints,
        limits: &BaseLimits,
        refinement: u32,
    ) -> Result<Self> {
        if base.len() < 2 {
            return Err(Error::param("base path", format!("needs ≥ 2 waypoints, got {}", base.len())));
        }
        let sub = 1usize << refinement.min(8);
        // Yaw unwrapped along the path, then the sub-pieces.
        let mut poses: Vec<[f64; 3]> = vec![[base[0].x, base[0].y, base[0].yaw]];
        for w in base.windows(2) {
            let last = *poses.last().expect("one pose");
            let end = [w[1].x, w[1].y, last[2] + wrap_angle(w[1].yaw - w[0].yaw)];
            for k in 1..=sub {
                let f = k as f64 / sub as f64;
                poses.push(std::array::from_fn(|i| last[i] + f * (end[i] - last[i])));
            }
        }
        let mut knots = vec![0.0];
        for w in poses.windows(2) {
            let d = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
            let turn = (w[1][2] - w[0][2]).abs();
            let h = (d / limits.linear_velocity_m_s).max(turn / limits.angular_velocity_rad_s).max(1e-6);
            knots.push(knots.last().expect("one knot") + h);
        }
        let span = *knots.last().expect("one knot");
        let dof = q0.len();
        if q1.len() != dof {
            return Err(Error::param("whole-body path", "the two ends have different numbers of joints"));
        }
        let points: Vec<[f64; BODY]> = poses
            .iter()
            .zip(&knots)
            .map(|(p, k)| {
                let f = k / span;
                std::array::from_fn(|i| match i {
                    0..3 => p[i],
                    i if i < 3 + dof => q0[i - 3] + f * (q1[i - 3] - q0[i - 3]),
                    _ => 0.0,
                })
            })
            .collect();
        let last = base[base.len() - 1];
        let ends = [
            (BasePose::new(base[0].x, base[0].y, wrap_angle(base[0].yaw)), *q0),
            (BasePose::new(last.x, last.y, wrap_angle(last.yaw)), *q1),
        ];
        Ok(Self { spline: CubicSpline::with_dims(&knots, &points, 3 + dof)?, dof, ends })
    }

    /// The parameter range's end.
    pub fn length(&self) -> f64 {
        self.spline.span()
    }

    /// The number of knots (waypoints after refinement).
    pub fn knot_count(&self) -> usize {
        self.spline.knots().count()
    }

    /// The base pose (yaw wrapped to (−π, π]) and the joints at `s` (the ends exactly).
    pub fn state(&self, s: f64) -> BodyState {
        if s <= 0.0 {
            return self.ends[0];
        }
        if s >= self.length() {
            return self.ends[1];
        }
        let (c, _, _) = self.spline.evaluate(s);
        (BasePose::new(c[0], c[1], wrap_angle(c[2])), Joints::from_slice(&c[3..3 + self.dof]))
    }

    /// The joints and their first two derivatives with respect to `s` (clamped to the path).
    pub fn joint_derivatives(&self, s: f64) -> (Joints, Joints, Joints) {
        let (c, d, dd) = self.spline.evaluate(s.clamp(0.0, self.length()));
        let joints = |v: [f64; BODY]| Joints::from_slice(&v[3..3 + self.dof]);
        (joints(c), joints(d), joints(dd))
    }

    /// States along the path, the ends included, no two neighbours farther apart than
    /// `base_step_m` in translation, `yaw_step_rad` in yaw or `joint_step_rad` in any joint (for
    /// a collision check that interpolates between them).
    pub fn states(&self, base_step_m: f64, yaw_step_rad: f64, joint_step_rad: f64) -> Vec<BodyState> {
        let far = |a: &BodyState, b: &BodyState| {
            (b.0.x - a.0.x).hypot(b.0.y - a.0.y) > base_step_m
                || wrap_angle(b.0.yaw - a.0.yaw).abs() > yaw_step_rad
                || b.1.iter().zip(&a.1).any(|(x, y)| (x - y).abs() > joint_step_rad)
        };
        // Each knot interval bisected until its neighbours are near enough.
        fn split(
            path: &BodyPath,
            far: &dyn Fn(&BodyState, &BodyState) -> bool,
            (s0, a): (f64, BodyState),
            (s1, b): (f64, BodyState),
            depth: u32,
            out: &mut Vec<BodyState>,
        ) {
            if depth < 2 || (depth < 24 && far(&a, &b)) {
                let m = 0.5 * (s0 + s1);
                let mid = path.state(m);
                split(path, far, (s0, a), (m, mid), depth + 1, out);
                split(path, far, (m, mid), (s1, b), depth + 1, out);
            } else {
                out.push(b);
            }
        }
        let knots: Vec<f64> = self.spline.knots().collect();
        let mut out = vec![self.state(0.0)];
        for w in knots.windows(2) {
            let a = *out.last().expect("one state");
            split(self, &far, (w[0], a), (w[1], self.state(w[1])), 0, &mut out);
        }
        out
    }

    /// The time parameterisation from rest to rest under the arm's `velocity` and
    /// `acceleration` limits and the base's `limits`, on `grid_points` grid points.
    ///
    /// TOPP-RA holds the limits at its grid points; on a curve they can be exceeded a little
    /// between them. So the result is measured ([`BodyPath::peak_load`]) and, where it exceeds a
    /// limit, slowed uniformly until every limit holds with 0.1 % to spare at the points measured.
    pub fn parameterise(
        &self,
        velocity: &[f64],
        acceleration: &[f64],
        limits: &BaseLimits,
        grid_points: usize,
    ) -> Result<Parameterisation> {
        let (v_lim, a_lim) = coordinate_limits(velocity, acceleration, limits);
        topp::check_limits(
            v_lim.iter().chain(&a_lim).chain(&[limits.linear_velocity_m_s, limits.linear_acceleration_m_s2]),
        )?;
        let side = limits.linear_acceleration_m_s2 * (PI / ACCELERATION_POLYGON_SIDES as f64).cos();
        let tp = topp::parameterise_constrained(self.length(), grid_points, |s| {
            let (d1, d2) = self.spline.derivatives(s);
            let mut c = Constraints::default();
            for i in 0..3 + self.dof {
                c.coordinate(d1[i], d2[i], v_lim[i], a_lim[i]);
            }
            let planar = d1[0].hypot(d1[1]);
            if planar > 1e-12 {
                c.speed((limits.linear_velocity_m_s / planar).powi(2));
            }
            // A vertex along the tangent: a straight move may use all of `a`.
            let tangent = d1[1].atan2(d1[0]);
            for k in 0..ACCELERATION_POLYGON_SIDES {
                let a = tangent + PI * (2 * k + 1) as f64 / ACCELERATION_POLYGON_SIDES as f64;
                let (dx, dy) = (a.cos(), a.sin());
                c.inequality(dx * d1[0] + dy * d1[1], dx * d2[0] + dy * d2[1], side);
            }
            c
        })?;
        let load = self.peak_load(&tp, velocity, acceleration, limits);
        Ok(tp.held_to(load))
    }

    /// The largest share of its limit any velocity and any acceleration takes along `tp`
    /// (joints, base axes, yaw, the planar speed and acceleration), measured exactly (from the
    /// path's derivatives and `ṡ`, `s̈`) at [`Parameterisation::measured_points`]:
    /// `(velocity, acceleration)`.
    pub fn peak_load(
        &self,
        tp: &Parameterisation,
        velocity: &[f64],
        acceleration: &[f64],
        limits: &BaseLimits,
    ) -> (f64, f64) {
        let (v_lim, a_lim) = coordinate_limits(velocity, acceleration, limits);
        let (mut pv, mut pa) = (0.0f64, 0.0f64);
        for (s, sd, sdd) in tp.measured_points() {
            let (d1, d2) = self.spline.derivatives(s);
            let vel: [f64; BODY] = std::array::from_fn(|i| d1[i] * sd);
            let acc: [f64; BODY] = std::array::from_fn(|i| d1[i] * sdd + d2[i] * sd * sd);
            for i in 0..3 + self.dof {
                pv = pv.max(vel[i].abs() / v_lim[i]);
                pa = pa.max(acc[i].abs() / a_lim[i]);
            }
            pv = pv.max(vel[0].hypot(vel[1]) / limits.linear_velocity_m_s);
            pa = pa.max(acc[0].hypot(acc[1]) / limits.linear_acceleration_m_s2);
        }
        (pv, pa)
    }
}

/// The velocity and acceleration limits of the coordinates: the base's world x and y, its yaw
/// (the per-axis limit or the turn limit, the smaller), the joints (1 past them: unused).
fn coordinate_limits(
    velocity: &[f64],
    acceleration: &[f64],
    limits: &BaseLimits,
) -> ([f64; BODY], [f64; BODY]) {
    let (axis_v, axis_a) = (limits.axis_velocity(), limits.axis_acceleration());
    let v = std::array::from_fn(|i| match i {
        0 | 1 => axis_v[i],
        2 => axis_v[2].min(limits.angular_velocity_rad_s),
        _ => velocity.get(i - 3).copied().unwrap_or(1.0),
    });
    let a = std::array::from_fn(|i| match i {
        0 | 1 => axis_a[i],
        2 => axis_a[2].min(limits.angular_acceleration_rad_s2),
        _ => acceleration.get(i - 3).copied().unwrap_or(1.0),
    });
    (v, a)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> BaseLimits {
        BaseLimits::new(1.0, 0.5, 1.0, 1.0)
    }

    #[test]
    fn a_straight_base_move_is_the_trapezoid_of_its_limits() {
        // 2 m at v = 1, a = 0.5: 2 s to full speed (1 m), ... a triangle: 2·√(2/0.5) = 4 s.
        let a = BasePose::new(0.0, 0.0, 0.0);
        let b = BasePose::new(2.0, 0.0, 0.0);
        let q = Joints::zeros(6);
        let p = BodyPath::through(&[a, b], &q, &q, &limits(), 0).unwrap();
        let t = p.parameterise(&[1.0; 6], &[1.0; 6], &limits(), 2001).unwrap();
        assert!((t.duration() - 4.0).abs() < 1e-2, "{}", t.duration());
        // The arm moving 3 rad at 1 rad/s, 1 rad/s² needs 4 s (1 + 2 + 1): the slower wins, and
        // both end together.
        let q1 = Joints::from([3.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        let p = BodyPath::through(&[a, b], &q, &q1, &limits(), 0).unwrap();
        let t = p.parameterise(&[1.0; 6], &[1.0; 6], &limits(), 2001).unwrap();
        assert!(t.duration() >= 4.0 - 1e-2, "{}", t.duration());
        let (end, qe) = p.state(p.length());
        assert!((end.x - 2.0).abs() < 1e-12 && (qe[0] - 3.0).abs() < 1e-12);
    }

    #[test]
    fn a_corner_is_rounded_and_refinement_pulls_the_curve_to_the_corner() {
        let l = limits();
        let pts = [BasePose::new(0.0, 0.0, 0.0), BasePose::new(1.0, 0.0, 0.0), BasePose::new(1.0, 1.0, 0.0)];
        let q = Joints::zeros(6);
        // The largest distance of the curve from the polyline.
        let off = |r: u32| {
            let p = BodyPath::through(&pts, &q, &q, &l, r).unwrap();
            (0..=400)
                .map(|k| {
                    let (b, _) = p.state(p.length() * k as f64 / 400.0);
                    let d0 = if (0.0..=1.0).contains(&b.x) { b.y.abs() } else { f64::INFINITY };
                    let d1 = if (0.0..=1.0).contains(&b.y) { (b.x - 1.0).abs() } else { f64::INFINITY };
                    d0.min(d1).min(b.x.hypot(b.y)).min((b.x - 1.0).hypot(b.y - 1.0))
                })
                .fold(0.0, f64::max)
        };
        let (o0, o2) = (off(0), off(2));
        assert!(o0 > 0.01 && o2 < 0.5 * o0, "{o0} {o2}");
        // Its states are within the steps asked, the ends exact.
        let p = BodyPath::through(&pts, &q, &[1.0; 6].into(), &l, 1).unwrap();
        let s = p.states(0.02, 0.05, 0.01);
        assert_eq!(s[0].0, pts[0]);
        assert!((s.last().unwrap().0.y - 1.0).abs() < 1e-12);
        for w in s.windows(2) {
            assert!((w[1].0.x - w[0].0.x).hypot(w[1].0.y - w[0].0.y) <= 0.02 + 1e-9);
            assert!((w[1].1[0] - w[0].1[0]).abs() <= 0.01 + 1e-9);
        }
        // Timed under the limits: its planar speed never exceeds 1 m/s at the grid points.
        let t = p.parameterise(&[1.0; 6], &[1.0; 6], &l, 400).unwrap();
        for (i, &s) in t.grid.iter().enumerate() {
            let (_, d1, _) = p.spline.evaluate(s);
            assert!(d1[0].hypot(d1[1]) * t.x[i].sqrt() <= 1.0 + 1e-9);
        }
    }
}
