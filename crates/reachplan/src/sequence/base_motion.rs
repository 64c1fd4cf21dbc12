//! Travel time of the mobile base between two poses under its limits.
//!
//! The Ridgeback is holonomic (mecanum wheels): it translates and turns at the same time, along
//! one trapezoidal (or triangular) velocity profile from rest to rest of the straight line between
//! the poses, as fast as the slowest of its limits allows: the path's speed and turn rate, and each
//! world axis x, y, yaw ([`BaseLimits`]' per-axis limits, as OpenRAVE's affine degrees of freedom).

use crate::robot::{BaseLimits, BasePose, wrap_angle};

/// Duration of a rest-to-rest move over `d ≥ 0` with speed `v` and acceleration `a`, seconds.
pub fn trapezoid_time(d: f64, v: f64, a: f64) -> f64 {
    if d <= 0.0 {
        return 0.0;
    }
    if d >= v * v / a { d / v + v / a } else { 2.0 * (d / a).sqrt() }
}

/// The path-parameter limits `(ṡ_max, s̈_max)` of the straight move `a → b` (`s ∈ [0, 1]`, yaw
/// the short way): translation and rotation share one profile, so the footprint follows the
/// straight line with the yaw interpolated in step.
///
/// Each axis moves by `Δ` times the parameter's rate, so each limit `L` over a displacement `Δ`
/// bounds the parameter by `L / |Δ|`: the path's speed and turn (linear and angular limits) and
/// each world axis x, y, yaw (the per-axis limits); the smallest bound holds. A move of zero
/// length has no bound (`f64::INFINITY`).
pub fn profile_limits(a: &BasePose, b: &BasePose, l: &BaseLimits) -> (f64, f64) {
    let d = (b.x - a.x).hypot(b.y - a.y);
    let turn = wrap_angle(b.yaw - a.yaw).abs();
    let axes = [(b.x - a.x).abs(), (b.y - a.y).abs(), turn];
    let lim = |x: f64, v: f64| if x > 0.0 { v / x } else { f64::INFINITY };
    let per_axis = |limits: [f64; 3]| (0..3).map(|i| lim(axes[i], limits[i])).fold(f64::INFINITY, f64::min);
    (
        lim(d, l.linear_velocity_m_s)
            .min(lim(turn, l.angular_velocity_rad_s))
            .min(per_axis(l.axis_velocity())),
        lim(d, l.linear_acceleration_m_s2)
            .min(lim(turn, l.angular_acceleration_rad_s2))
            .min(per_axis(l.axis_acceleration())),
    )
}

/// Travel time from `a` to `b`, translation and rotation together on one rest-to-rest profile,
/// seconds (equal to the slower of the two alone when one dominates in speed and acceleration).
pub fn travel_time(a: &BasePose, b: &BasePose, l: &BaseLimits) -> f64 {
    let (v, acc) = profile_limits(a, b, l);
    if v.is_infinite() {
        return 0.0;
    }
    trapezoid_time(1.0, v, acc)
}

/// Position along a rest-to-rest trapezoidal profile over `[0, 1]` at time `t`.
pub fn trapezoid_position(t: f64, v: f64, a: f64) -> f64 {
    let total = trapezoid_time(1.0, v, a);
    let t = t.clamp(0.0, total);
    let (t_acc, v_peak) =
        if 1.0 >= v * v / a { (v / a, v) } else { ((1.0 / a).sqrt(), (1.0 / a).sqrt() * a) };
    if t <= t_acc {
        0.5 * a * t * t
    } else if t >= total - t_acc {
        let r = total - t;
        1.0 - 0.5 * a * r * r
    } else {
        0.5 * a * t_acc * t_acc + v_peak * (t - t_acc)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profiles() {
        // Triangular: d = 1, a = 1 → 2 s; trapezoidal: d = 10, v = 1, a = 1 → 11 s.
        assert!((trapezoid_time(1.0, 10.0, 1.0) - 2.0).abs() < 1e-12);
        assert!((trapezoid_time(10.0, 1.0, 1.0) - 11.0).abs() < 1e-12);
        let l = BaseLimits::new(1.0, 1.0, 1.0, 1.0);
        let t = travel_time(&BasePose::new(0.0, 0.0, 3.0), &BasePose::new(0.0, 0.0, -3.0), &l);
        // The short way round: 2π − 6 rad.
        assert!((t - trapezoid_time(std::f64::consts::TAU - 6.0, 1.0, 1.0)).abs() < 1e-12);
    }

    #[test]
    fn the_slowest_axis_bounds_a_straight_move() {
        let path = BaseLimits::new(1.0, 1.0, 1.0, 1.0);
        let (a, b) = (BasePose::new(0.0, 0.0, 0.0), BasePose::new(3.0, 4.0, 0.5));
        // Path only: 5 m at 1 m/s and 1 m/s².
        assert_eq!(profile_limits(&a, &b, &path), (0.2, 0.2));
        // y moves 4 m at most 0.4 m/s and 0.1 m/s²; x (3 m at 0.9) and yaw do not bind.
        let l = path.with_axes([0.9, 0.4, 1.0], [1.0, 0.1, 1.0]);
        let (v, acc) = profile_limits(&a, &b, &l);
        assert!((v - 0.1).abs() < 1e-15 && (acc - 0.025).abs() < 1e-15, "{v} {acc}");
        // Yaw: 0.5 rad at 0.01 rad/s binds before anything else.
        let (v, _) = profile_limits(&a, &b, &path.with_axes([1.0, 1.0, 0.01], [1.0; 3]));
        assert!((v - 0.02).abs() < 1e-15, "{v}");
        // Pure y motion: x's limit plays no part.
        let (v, _) =
            profile_limits(&a, &BasePose::new(0.0, 2.0, 0.0), &path.with_axes([1e-3, 0.5, 1.0], [1.0; 3]));
        assert!((v - 0.25).abs() < 1e-15, "{v}");
    }
}
