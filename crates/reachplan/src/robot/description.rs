//! Robot description files (TOML) for users' own robots.
//!
//! See `examples/robot.toml` in the repository for an annotated file. Lengths are metres;
//! `xyz`/`rpy` follow URDF conventions (radians, `R = Rz(yaw)·Ry(pitch)·Rx(roll)`); joint
//! quantities carry their unit in the key (`_deg`, `_deg_s`, `_deg_s2`).

use serde::Deserialize;
use std::path::Path;

use super::{
    Arm, BaseLimits, BasePose, Footprint, FrameCapsule, Home, IkChoice, Iso3, MobileBase, OpwParams, Robot,
    RobotGeometry, SerialChain, XyzRpy, presets,
};
use crate::error::{Error, Location, Result};

/// The top level of a robot description file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotFile {
    /// Robot name.
    pub name: String,
    /// The arm.
    pub arm: ArmSpec,
    /// Arm root frame in the base frame.
    #[serde(default)]
    pub mount: XyzRpy,
    /// Tool tip in the arm's tip frame.
    #[serde(default)]
    pub tool: XyzRpy,
    /// The mobile base; absent for a fixed arm.
    pub base: Option<BaseSpec>,
    /// Home pose.
    #[serde(default)]
    pub home: HomeSpec,
    /// Collision geometry; what it leaves out comes from the preset arm or
    /// [`RobotGeometry::derived`].
    #[serde(default)]
    pub geometry: GeometrySpec,
}

/// The collision geometry (`[geometry]`, every key optional).
#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct GeometrySpec {
    /// Radii of the six link capsules, m (base column, shoulder, upper arm, forearm, wrist,
    /// flange). Default: the preset arm's ([`presets::arm_link_radii`]), else
    /// [`RobotGeometry::derived_link_radii`].
    pub link_radii_m: Option<[f64; 6]>,
    /// Tool capsules in the flange frame (`[[geometry.tool]]`, at most
    /// [`MAX_TOOL_CAPSULES`](super::geometry::MAX_TOOL_CAPSULES); `tool = []` for none), the last
    /// one holding the tool tip. Default: [`RobotGeometry::derived_tool`].
    pub tool: Option<Vec<CapsuleSpec>>,
}

/// One tool capsule: the segment `a`–`b` in the flange frame grown by `radius_m`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CapsuleSpec {
    /// Name used in contacts (default `tool N`, N from 1).
    pub name: Option<String>,
    /// One end, m.
    pub a: [f64; 3],
    /// The other end, m.
    pub b: [f64; 3],
    /// Radius, m.
    pub radius_m: f64,
}

/// How the arm is given: exactly one of `preset`, `urdf` or `opw`.
#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct ArmSpec {
    /// A preset arm (`vs087`, `kr6r900sixx`, `irb2400`, `ur5e`).
    pub preset: Option<String>,
    /// A URDF file, relative to the description file.
    pub urdf: Option<String>,
    /// The tip link of the URDF (default `tool0`, else `flange`).
    pub tip_link: Option<String>,
    /// OPW parameters (then `joint_limits_deg` is required).
    pub opw: Option<OpwParams>,
    /// IK back-end: `auto` (default: OPW, else UR, else numeric), `opw` or `ur` (an error if the
    /// chain does not have that geometry) or `numeric`.
    #[serde(default)]
    pub ik: IkChoice,
    /// Joint position limits, degrees, `[[lo, hi]; 6]` (overrides the URDF's).
    pub joint_limits_deg: Option<[[f64; 2]; 6]>,
    /// Joint velocity limits, degrees/s.
    pub velocity_limits_deg_s: Option<[f64; 6]>,
    /// Joint acceleration limits, degrees/s².
    pub acceleration_limits_deg_s2: Option<[f64; 6]>,
    /// Scale applied to the position limits, in (0, 1] (the paper uses 0.95).
    pub limit_scale: Option<f64>,
}

/// The mobile base.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BaseSpec {
    /// Footprint along the base's x, `[min, max]` m.
    pub footprint_x_m: [f64; 2],
    /// Footprint along the base's y, `[min, max]` m.
    pub footprint_y_m: [f64; 2],
    /// Body height, m.
    #[serde(default = "default_height")]
    pub height_m: f64,
    /// Linear velocity limit, m/s.
    pub linear_velocity_m_s: f64,
    /// Linear acceleration limit, m/s².
    pub linear_acceleration_m_s2: f64,
    /// Angular velocity limit, rad/s.
    pub angular_velocity_rad_s: f64,
    /// Angular acceleration limit, rad/s².
    pub angular_acceleration_rad_s2: f64,
}

fn default_height() -> f64 {
    0.3
}

/// The home pose.
#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct HomeSpec {
    /// Base `[x_m, y_m, yaw_deg]`.
    #[serde(default)]
    pub base: [f64; 3],
    /// Arm joints, degrees.
    #[serde(default)]
    pub arm_deg: [f64; 6],
}

fn loc(file: &str, field: &str) -> Location {
    Location::file(file).with_field(field)
}

/// Puts an error that names no file at a field of the description file (errors that already name
/// a file, such as a URDF's, stay as they are).
fn at(file: &str, field: &str) -> impl Fn(Error) -> Error {
    let l = loc(file, field);
    let arm = loc(file, "arm");
    move |e| match e {
        Error::Io { .. } | Error::Parse { .. } => e,
        Error::InvalidRobot { message, .. } => Error::parse(arm.clone(), message),
        other => Error::parse(l.clone(), other.to_string()),
    }
}

/// Checks `[lo, hi]` pairs given in degrees, naming the joint.
fn check_limits_deg(limits: &[[f64; 2]; 6], source: &str) -> Result<()> {
    for (i, [lo, hi]) in limits.iter().enumerate() {
        let bad = |m: String| {
            Err(Error::parse(loc(source, "arm.joint_limits_deg"), format!("joint {}: {m}", i + 1)))
        };
        if !(lo.is_finite() && hi.is_finite()) {
            return bad(format!("[{lo}, {hi}]° must be finite"));
        }
        if lo > hi {
            return bad(format!("[{lo}, {hi}]° is inverted: lower must not exceed upper"));
        }
    }
    Ok(())
}

/// Checks per-joint rates given in degrees, naming the joint.
fn check_rates_deg(rates: &[f64; 6], field: &str, source: &str) -> Result<()> {
    for (i, v) in rates.iter().enumerate() {
        if !(v.is_finite() && *v > 0.0) {
            return Err(Error::parse(
                loc(source, field),
                format!("joint {}: must be positive, got {v}", i + 1),
            ));
        }
    }
    Ok(())
}

impl RobotFile {
    /// Parses the TOML text of a description (`source` names it in errors).
    pub fn parse(text: &str, source: &str) -> Result<Self> {
        toml::from_str(text).map_err(|e| crate::io::toml_error(&e, text, source))
    }

    /// Builds the robot; `dir` resolves relative paths.
    pub fn build(&self, source: &str, dir: &Path) -> Result<Robot> {
        let a = &self.arm;
        let given = [a.preset.is_some(), a.urdf.is_some(), a.opw.is_some()].iter().filter(|b| **b).count();
        if given != 1 {
            return Err(Error::parse(loc(source, "arm"), "give exactly one of `preset`, `urdf` or `opw`"));
        }
        let deg = |v: f64| v.to_radians();
        if let Some(l) = &a.joint_limits_deg {
            check_limits_deg(l, source)?;
        }
        if let Some(v) = &a.velocity_limits_deg_s {
            check_rates_deg(v, "arm.velocity_limits_deg_s", source)?;
        }
        if let Some(v) = &a.acceleration_limits_deg_s2 {
            check_rates_deg(v, "arm.acceleration_limits_deg_s2", source)?;
        }
        let mut arm = if let Some(p) = &a.preset {
            let mut arm = presets::arm(p).map_err(at(source, "arm.preset"))?;
            // The preset's back-end is `auto`'s choice; `opw` insists on it, `numeric` replaces it.
            if a.ik != IkChoice::Auto {
                arm = Arm::new(arm.name, arm.chain, arm.velocity_limits, arm.acceleration_limits, a.ik)
                    .map_err(at(source, "arm.ik"))?;
            }
            arm
        } else {
            let chain = if let Some(u) = &a.urdf {
                SerialChain::from_urdf_file(&dir.join(u), a.tip_link.as_deref())?
            } else {
                let opw = a.opw.as_ref().expect("one of three is given");
                opw.validate().map_err(|m| Error::parse(loc(source, "arm.opw"), m))?;
                let limits = a.joint_limits_deg.ok_or_else(|| {
                    Error::parse(loc(source, "arm.joint_limits_deg"), "required with `opw`")
                })?;
                opw.chain(limits.map(|l| l.map(deg)), [None; 6])
            };
            let vel = match a.velocity_limits_deg_s {
                Some(v) => v.map(deg),
                None => std::array::from_fn(|i| chain.joints[i].velocity.unwrap_or(1.0)),
            };
            let acc = a
                .acceleration_limits_deg_s2
                .map(|v| v.map(deg))
                .unwrap_or([presets::DEFAULT_ACCELERATION_RAD_S2; 6]);
            Arm::new(self.name.clone(), chain, vel, acc, a.ik).map_err(at(source, "arm.ik"))?
        };
        if let Some(l) = a.joint_limits_deg {
            for (i, lim) in l.iter().enumerate() {
                arm.set_limits(i, lim.map(deg))
                    .map_err(|e| Error::parse(loc(source, "arm.joint_limits_deg"), e.to_string()))?;
            }
        }
        if let Some(v) = a.velocity_limits_deg_s {
            arm.velocity_limits = v.map(deg);
        }
        if let Some(v) = a.acceleration_limits_deg_s2 {
            arm.acceleration_limits = v.map(deg);
        }
        if let Some(s) = a.limit_scale {
            arm.scale_limits(s).map_err(|e| Error::parse(loc(source, "arm.limit_scale"), e.to_string()))?;
        }
        // Re-check after the overrides (inverted limits, non-positive velocities).
        arm.validate().map_err(|e| match e {
            Error::InvalidRobot { message, .. } => Error::parse(loc(source, "arm"), message),
            other => other,
        })?;
        let base = self.base.as_ref().map(|b| b.build(source)).transpose()?;
        let finite = |v: &[f64], field: &str| {
            if v.iter().all(|x| x.is_finite()) {
                Ok(())
            } else {
                Err(Error::parse(loc(source, field), "values must be finite"))
            }
        };
        finite(&self.mount.xyz, "mount.xyz")?;
        finite(&self.mount.rpy, "mount.rpy")?;
        finite(&self.tool.xyz, "tool.xyz")?;
        finite(&self.tool.rpy, "tool.rpy")?;
        finite(&self.home.base, "home.base")?;
        finite(&self.home.arm_deg, "home.arm_deg")?;
        let home = Home {
            base: BasePose::new(self.home.base[0], self.home.base[1], deg(self.home.base[2])),
            arm: self.home.arm_deg.map(deg),
        };
        if !arm.within_limits(&home.arm) {
            return Err(Error::parse(
                loc(source, "home.arm_deg"),
                "the home configuration is outside the joint limits",
            ));
        }
        let tool = Iso3::from(self.tool);
        let geometry = self.geometry.build(a.preset.as_deref(), &arm, &tool, source)?;
        Ok(Robot { name: self.name.clone(), arm, mount: Iso3::from(self.mount), tool, base, home, geometry })
    }
}

impl GeometrySpec {
    /// The geometry: the given values, the rest from the preset arm `preset` or derived from the
    /// arm and the tool.
    fn build(&self, preset: Option<&str>, arm: &Arm, tool: &Iso3, source: &str) -> Result<RobotGeometry> {
        let link_radii_m = match (self.link_radii_m, preset.and_then(presets::arm_link_radii)) {
            (Some(r), _) | (None, Some(r)) => r,
            (None, None) => RobotGeometry::derived_link_radii(&arm.chain),
        };
        let tool = match &self.tool {
            Some(capsules) => capsules
                .iter()
                .enumerate()
                .map(|(i, c)| FrameCapsule {
                    name: c.name.clone().unwrap_or_else(|| format!("tool {}", i + 1)),
                    a: c.a.into(),
                    b: c.b.into(),
                    radius_m: c.radius_m,
                })
                .collect(),
            None => RobotGeometry::derived_tool(tool),
        };
        let geometry = RobotGeometry { link_radii_m, tool };
        geometry.validate().map_err(|e| match e {
            Error::InvalidParameter { name, message } => {
                Error::parse(loc(source, &format!("geometry.{name}")), message)
            }
            other => other,
        })?;
        Ok(geometry)
    }
}

impl BaseSpec {
    fn build(&self, source: &str) -> Result<MobileBase> {
        for (name, [lo, hi]) in
            [("base.footprint_x_m", self.footprint_x_m), ("base.footprint_y_m", self.footprint_y_m)]
        {
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(Error::parse(
                    loc(source, name),
                    format!("[{lo}, {hi}] is not an increasing range"),
                ));
            }
        }
        for (name, v) in [
            ("base.height_m", self.height_m),
            ("base.linear_velocity_m_s", self.linear_velocity_m_s),
            ("base.linear_acceleration_m_s2", self.linear_acceleration_m_s2),
            ("base.angular_velocity_rad_s", self.angular_velocity_rad_s),
            ("base.angular_acceleration_rad_s2", self.angular_acceleration_rad_s2),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::parse(loc(source, name), format!("must be positive, got {v}")));
            }
        }
        Ok(MobileBase {
            footprint: Footprint { x_m: self.footprint_x_m, y_m: self.footprint_y_m },
            height_m: self.height_m,
            limits: BaseLimits {
                linear_velocity_m_s: self.linear_velocity_m_s,
                linear_acceleration_m_s2: self.linear_acceleration_m_s2,
                angular_velocity_rad_s: self.angular_velocity_rad_s,
                angular_acceleration_rad_s2: self.angular_acceleration_rad_s2,
            },
        })
    }
}

/// Loads a robot description file.
pub fn load(path: &Path) -> Result<Robot> {
    let text = crate::io::read_text(path)?;
    let source = path.display().to_string();
    let file = RobotFile::parse(&text, &source)?;
    file.build(&source, path.parent().unwrap_or(Path::new(".")))
}
