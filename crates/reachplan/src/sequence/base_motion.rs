//! Travel time of the mobile base between two poses under its limits.
//!
//! The Ridgeback is holonomic (mecanum wheels): it translates and turns at the same time, each
//! along a trapezoidal (or triangular) velocity profile from rest to rest; the move lasts as long
//! as the slower of the two.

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
pub fn profile_limits(a: &BasePose, b: &BasePose, l: &BaseLimits) -> (f64, f64) {
    let d = (b.x - a.x).hypot(b.y - a.y);
    let turn = wrap_angle(b.yaw - a.yaw).abs();
    let lim = |x: f64, v: f64| if x > 0.0 { v / x } else { f64::INFINITY };
    (
        lim(d, l.linear_velocity_m_s).min(lim(turn, l.angular_velocity_rad_s)),
        lim(d, l.linear_acceleration_m_s2).min(lim(turn, l.angular_acceleration_rad_s2)),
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
        let l = BaseLimits {
            linear_velocity_m_s: 1.0,
            linear_acceleration_m_s2: 1.0,
            angular_velocity_rad_s: 1.0,
            angular_acceleration_rad_s2: 1.0,
        };
        let t = travel_time(&BasePose::new(0.0, 0.0, 3.0), &BasePose::new(0.0, 0.0, -3.0), &l);
        // The short way round: 2π − 6 rad.
        assert!((t - trapezoid_time(std::f64::consts::TAU - 6.0, 1.0, 1.0)).abs() < 1e-12);
    }
}
