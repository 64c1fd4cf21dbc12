//! The mobile base: a planar pose, the footprint rectangle, per-axis limits (from a robot file's
//! `[base.limits]` too), the base as a whole, and the localisation tolerance a pose must survive.

use glam::{DQuat, DVec3};
use serde::{Deserialize, Serialize};

use super::Iso3;
use crate::error::{Error, Result};

/// A planar base pose: position (m) and heading (rad) in the world frame.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct BasePose {
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
    /// Heading about +z, rad.
    pub yaw: f64,
}

impl BasePose {
    /// A pose from its parts.
    pub fn new(x: f64, y: f64, yaw: f64) -> Self {
        Self { x, y, yaw }
    }

    /// The base frame in the world: translate by (x, y, 0), then rotate yaw about z.
    pub fn iso(&self) -> Iso3 {
        Iso3::new(DQuat::from_rotation_z(self.yaw), DVec3::new(self.x, self.y, 0.0))
    }
}

impl From<[f64; 3]> for BasePose {
    /// `[x, y, yaw]`, as a trajectory sample holds it.
    fn from([x, y, yaw]: [f64; 3]) -> Self {
        Self { x, y, yaw }
    }
}

/// The rectangle the base occupies on the floor, in the base frame, metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Footprint {
    /// `[min, max]` along the base's x.
    pub x_m: [f64; 2],
    /// `[min, max]` along the base's y.
    pub y_m: [f64; 2],
}

impl Footprint {
    /// The four corners in the world frame for a base pose, counter-clockwise.
    pub fn corners(&self, pose: &BasePose) -> [[f64; 2]; 4] {
        let (s, c) = pose.yaw.sin_cos();
        let pts = [
            [self.x_m[0], self.y_m[0]],
            [self.x_m[1], self.y_m[0]],
            [self.x_m[1], self.y_m[1]],
            [self.x_m[0], self.y_m[1]],
        ];
        pts.map(|[x, y]| [pose.x + c * x - s * y, pose.y + s * x + c * y])
    }

    /// The footprint grown by `m` on every side.
    pub fn grown(&self, m: f64) -> Footprint {
        Footprint { x_m: [self.x_m[0] - m, self.x_m[1] + m], y_m: [self.y_m[0] - m, self.y_m[1] + m] }
    }
}

/// Velocity and acceleration limits of the base: along its path (speed and turn rate,
/// whatever the direction) and per axis of the world frame (x, y, yaw, as OpenRAVE's affine
/// degrees of freedom). A move obeys both.
///
/// Made with [`BaseLimits::new`] (per-axis limits equal to the path limits, so they never bind
/// alone) and [`BaseLimits::with_axes`]. A serialised form without the per-axis keys (plan files
/// of earlier versions) reads with that default.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(from = "BaseLimitsFile")]
pub struct BaseLimits {
    /// Linear velocity along the path, m/s.
    pub linear_velocity_m_s: f64,
    /// Linear acceleration along the path, m/s².
    pub linear_acceleration_m_s2: f64,
    /// Angular velocity, rad/s.
    pub angular_velocity_rad_s: f64,
    /// Angular acceleration, rad/s².
    pub angular_acceleration_rad_s2: f64,
    /// Velocity along the world x axis, m/s.
    pub x_velocity_m_s: f64,
    /// Velocity along the world y axis, m/s.
    pub y_velocity_m_s: f64,
    /// Yaw rate, rad/s.
    pub yaw_velocity_rad_s: f64,
    /// Acceleration along the world x axis, m/s².
    pub x_acceleration_m_s2: f64,
    /// Acceleration along the world y axis, m/s².
    pub y_acceleration_m_s2: f64,
    /// Yaw acceleration, rad/s².
    pub yaw_acceleration_rad_s2: f64,
}

impl BaseLimits {
    /// Path limits; the per-axis limits equal them (x and y the linear ones, yaw the angular).
    pub fn new(
        linear_velocity_m_s: f64,
        linear_acceleration_m_s2: f64,
        angular_velocity_rad_s: f64,
        angular_acceleration_rad_s2: f64,
    ) -> Self {
        Self {
            linear_velocity_m_s,
            linear_acceleration_m_s2,
            angular_velocity_rad_s,
            angular_acceleration_rad_s2,
            x_velocity_m_s: linear_velocity_m_s,
            y_velocity_m_s: linear_velocity_m_s,
            yaw_velocity_rad_s: angular_velocity_rad_s,
            x_acceleration_m_s2: linear_acceleration_m_s2,
            y_acceleration_m_s2: linear_acceleration_m_s2,
            yaw_acceleration_rad_s2: angular_acceleration_rad_s2,
        }
    }

    /// The same path limits with per-axis limits `[x m/s, y m/s, yaw rad/s]` and
    /// `[x m/s², y m/s², yaw rad/s²]`.
    pub fn with_axes(self, velocity: [f64; 3], acceleration: [f64; 3]) -> Self {
        Self {
            x_velocity_m_s: velocity[0],
            y_velocity_m_s: velocity[1],
            yaw_velocity_rad_s: velocity[2],
            x_acceleration_m_s2: acceleration[0],
            y_acceleration_m_s2: acceleration[1],
            yaw_acceleration_rad_s2: acceleration[2],
            ..self
        }
    }

    /// The per-axis velocity limits `[x, y, yaw]` (m/s, m/s, rad/s).
    pub fn axis_velocity(&self) -> [f64; 3] {
        [self.x_velocity_m_s, self.y_velocity_m_s, self.yaw_velocity_rad_s]
    }

    /// The per-axis acceleration limits `[x, y, yaw]` (m/s², m/s², rad/s²).
    pub fn axis_acceleration(&self) -> [f64; 3] {
        [self.x_acceleration_m_s2, self.y_acceleration_m_s2, self.yaw_acceleration_rad_s2]
    }
}

/// [`BaseLimits`] as read: the per-axis keys optional.
#[derive(Deserialize)]
struct BaseLimitsFile {
    linear_velocity_m_s: f64,
    linear_acceleration_m_s2: f64,
    angular_velocity_rad_s: f64,
    angular_acceleration_rad_s2: f64,
    x_velocity_m_s: Option<f64>,
    y_velocity_m_s: Option<f64>,
    yaw_velocity_rad_s: Option<f64>,
    x_acceleration_m_s2: Option<f64>,
    y_acceleration_m_s2: Option<f64>,
    yaw_acceleration_rad_s2: Option<f64>,
}

impl From<BaseLimitsFile> for BaseLimits {
    fn from(f: BaseLimitsFile) -> Self {
        let path = BaseLimits::new(
            f.linear_velocity_m_s,
            f.linear_acceleration_m_s2,
            f.angular_velocity_rad_s,
            f.angular_acceleration_rad_s2,
        );
        let [vx, vy, vw] = path.axis_velocity();
        let [ax, ay, aw] = path.axis_acceleration();
        path.with_axes(
            [
                f.x_velocity_m_s.unwrap_or(vx),
                f.y_velocity_m_s.unwrap_or(vy),
                f.yaw_velocity_rad_s.unwrap_or(vw),
            ],
            [
                f.x_acceleration_m_s2.unwrap_or(ax),
                f.y_acceleration_m_s2.unwrap_or(ay),
                f.yaw_acceleration_rad_s2.unwrap_or(aw),
            ],
        )
    }
}

/// A mobile base: its footprint, height (for collision checking) and limits.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MobileBase {
    /// Footprint rectangle in the base frame.
    pub footprint: Footprint,
    /// Height of the base body above the floor, m.
    pub height_m: f64,
    /// Motion limits.
    pub limits: BaseLimits,
}

impl MobileBase {
    /// The base's body, a box over the footprint from the floor to `height_m`, in the base
    /// frame: its centre and half extents.
    pub fn body_box(&self) -> (DVec3, DVec3) {
        let f = self.footprint;
        let lo = DVec3::new(f.x_m[0], f.y_m[0], 0.0);
        let hi = DVec3::new(f.x_m[1], f.y_m[1], self.height_m);
        (0.5 * (lo + hi), 0.5 * (hi - lo))
    }
}

/// How far the base may land from where it was sent (its localisation error): up to `xy_m` in
/// each of x and y and `yaw_deg` in yaw, both ways. Zero turns robustness off.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BaseTolerance {
    /// Position error along each floor axis, m.
    pub xy_m: f64,
    /// Heading error, degrees.
    pub yaw_deg: f64,
}

impl Default for BaseTolerance {
    /// ±2 cm, ±1°: a Ridgeback-class platform with a laser localiser.
    fn default() -> Self {
        Self { xy_m: 0.02, yaw_deg: 1.0 }
    }
}

impl BaseTolerance {
    /// No tolerance.
    pub const ZERO: BaseTolerance = BaseTolerance { xy_m: 0.0, yaw_deg: 0.0 };

    /// Whether it is zero (robustness off).
    pub fn is_zero(&self) -> bool {
        self.xy_m == 0.0 && self.yaw_deg == 0.0
    }

    /// The tolerance `k` times as large.
    pub fn scaled(&self, k: f64) -> Self {
        Self { xy_m: k * self.xy_m, yaw_deg: k * self.yaw_deg }
    }

    /// The poses a target's reach is checked at: `centre` and the 8 corners of the box
    /// `centre ± (xy_m, xy_m, yaw_deg)` (the centre alone when zero).
    pub fn check_poses(&self, centre: &BasePose) -> Vec<BasePose> {
        let mut out = vec![*centre];
        if self.is_zero() {
            return out;
        }
        let yaw = self.yaw_deg.to_radians();
        for sx in [-1.0, 1.0] {
            for sy in [-1.0, 1.0] {
                for sw in [-1.0, 1.0] {
                    out.push(BasePose::new(
                        centre.x + sx * self.xy_m,
                        centre.y + sy * self.xy_m,
                        centre.yaw + sw * yaw,
                    ));
                }
            }
        }
        out
    }

    /// An error unless both are finite and ≥ 0.
    pub fn validate(&self) -> Result<()> {
        for (name, v) in [("base_tolerance.xy_m", self.xy_m), ("base_tolerance.yaw_deg", self.yaw_deg)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::param(name, format!("must be a finite number ≥ 0, got {v}")));
            }
        }
        Ok(())
    }
}
