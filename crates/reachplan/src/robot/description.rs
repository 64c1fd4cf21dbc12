//! Robot description files (TOML) for users' own robots.
//!
//! See `examples/robot.toml` in the repository for an annotated file. Lengths are metres;
//! `xyz`/`rpy` follow URDF conventions (radians, `R = Rz(yaw)·Ry(pitch)·Rx(roll)`); joint
//! quantities carry their unit in the key (`_deg`, `_deg_s`, `_deg_s2`).

use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

use super::{
    Arm, BaseLimits, BasePose, Footprint, Home, IkChoice, Iso3, Joints, MobileBase, OpwParams, Robot,
    RobotGeometry, SerialChain, Shape, ShapeKind, XyzRpy,
    geometry::FLANGE,
    presets,
    urdf::{UrdfModel, UrdfOptions},
};
use crate::error::{Error, Location, Result};
use glam::DVec3;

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
    /// Tool shapes in the flange frame (`[[geometry.tool]]`, at most
    /// [`MAX_TOOL_SHAPES`](super::geometry::MAX_TOOL_SHAPES); `tool = []` for none), the last
    /// one holding the tool tip. Default: [`RobotGeometry::derived_tool`].
    pub tool: Option<Vec<ToolShapeSpec>>,
}

/// A drill made of a spindle and a bit on the tool's axis, as the paper's is built: the bit a
/// capsule over the last `bit_length_m` before the tip, the spindle a cylinder over the
/// `spindle_length_m` behind it, and a bracket capsule (0.02 m radius) from the flange centre,
/// 0.02 m above the flange, to the axis. [`DrillSpec::tool_shapes`] gives its robot-file form
/// (`[[geometry.tool]]`), so a flag and a file hold the same shapes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DrillSpec {
    /// The bit's length, m.
    pub bit_length_m: f64,
    /// The bit's radius, m.
    pub bit_radius_m: f64,
    /// The spindle's length, m.
    pub spindle_length_m: f64,
    /// The spindle's radius, m.
    pub spindle_radius_m: f64,
}

impl DrillSpec {
    /// The paper's spindle (0.20 m long, 0.04 m radius); the bit as given.
    pub fn with_paper_spindle(bit_length_m: f64, bit_radius_m: f64) -> Self {
        Self { bit_length_m, bit_radius_m, spindle_length_m: 0.20, spindle_radius_m: 0.04 }
    }

    /// The bracket, spindle and bit in the flange frame for the tool tip frame `tool`, as
    /// robot-file shapes; an error names the value that is not a positive length.
    pub fn tool_shapes(&self, tool: &Iso3) -> std::result::Result<Vec<ToolShapeSpec>, String> {
        for (what, v) in [
            ("bit length", self.bit_length_m),
            ("bit radius", self.bit_radius_m),
            ("spindle length", self.spindle_length_m),
            ("spindle radius", self.spindle_radius_m),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("the {what} must be a positive length in m, got {v}"));
            }
        }
        let tip = tool.translation;
        let axis = tool.rotation * DVec3::Z;
        let bit_start = tip - self.bit_length_m * axis;
        let spindle_mid = bit_start - 0.5 * self.spindle_length_m * axis;
        // The bracket meets the axis where it passes nearest the flange centre's bracket point.
        let root = DVec3::new(0.0, 0.0, 0.02);
        let foot = tip + axis * (root - tip).dot(axis);
        let shape = |name: &str, kind: ToolShapeKind| ToolShapeSpec {
            name: Some(name.into()),
            kind,
            a: None,
            b: None,
            radius_m: None,
            size_m: None,
            length_m: None,
            xyz: None,
            rpy: None,
        };
        Ok(vec![
            ToolShapeSpec {
                a: Some(root.to_array()),
                b: Some(foot.to_array()),
                radius_m: Some(0.02),
                ..shape("drill bracket", ToolShapeKind::Capsule)
            },
            ToolShapeSpec {
                radius_m: Some(self.spindle_radius_m),
                length_m: Some(self.spindle_length_m),
                xyz: Some(spindle_mid.to_array()),
                rpy: Some(Iso3 { rotation: tool.rotation, translation: DVec3::ZERO }.rpy()),
                ..shape("drill spindle", ToolShapeKind::Cylinder)
            },
            ToolShapeSpec {
                a: Some(bit_start.to_array()),
                b: Some(tip.to_array()),
                radius_m: Some(self.bit_radius_m),
                ..shape("drill bit", ToolShapeKind::Capsule)
            },
        ])
    }
}

/// The kind of a tool shape (`kind = "…"`, default `capsule`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum ToolShapeKind {
    /// The segment `a`–`b` grown by `radius_m` (keys `a`, `b`, `radius_m`).
    #[default]
    Capsule,
    /// A box of `size_m` (full size, as URDF) centred at `xyz`, turned by `rpy`.
    Box,
    /// A cylinder of `radius_m` and `length_m` along its z, centred at `xyz`, turned by `rpy`.
    Cylinder,
    /// A ball of `radius_m` at `xyz`.
    Sphere,
}

/// One tool shape in the flange frame. A capsule (the default kind) is the segment `a`–`b`
/// grown by `radius_m`; the other kinds sit at `xyz` / `rpy` (URDF conventions).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ToolShapeSpec {
    /// Name used in contacts (default `tool N`, N from 1).
    pub name: Option<String>,
    /// The kind (default `capsule`).
    #[serde(default)]
    pub kind: ToolShapeKind,
    /// Capsule: one end, m.
    pub a: Option<[f64; 3]>,
    /// Capsule: the other end, m.
    pub b: Option<[f64; 3]>,
    /// Capsule, cylinder, sphere: radius, m.
    pub radius_m: Option<f64>,
    /// Box: size along x, y, z, m.
    pub size_m: Option<[f64; 3]>,
    /// Cylinder: length along its z, m.
    pub length_m: Option<f64>,
    /// Box, cylinder, sphere: centre in the flange frame, m.
    pub xyz: Option<[f64; 3]>,
    /// Box, cylinder: orientation, rad (`R = Rz(yaw)·Ry(pitch)·Rx(roll)`).
    pub rpy: Option<[f64; 3]>,
}

impl ToolShapeSpec {
    /// The shape; the error names the missing or misplaced key (`a`, `size_m`, …).
    fn build(&self, i: usize) -> std::result::Result<Shape, (&'static str, String)> {
        let name = self.name.clone().unwrap_or_else(|| format!("tool {}", i + 1));
        let kind_name = match self.kind {
            ToolShapeKind::Capsule => "capsule",
            ToolShapeKind::Box => "box",
            ToolShapeKind::Cylinder => "cylinder",
            ToolShapeKind::Sphere => "sphere",
        };
        let need = |key: &'static str, v: Option<f64>| {
            v.ok_or((key, format!("`{name}`: a {kind_name} needs `{key}`")))
        };
        let need3 = |key: &'static str, v: Option<[f64; 3]>| {
            v.ok_or((key, format!("`{name}`: a {kind_name} needs `{key}`")))
        };
        let keys: [(&'static str, bool); 7] = [
            ("a", self.a.is_some()),
            ("b", self.b.is_some()),
            ("radius_m", self.radius_m.is_some()),
            ("size_m", self.size_m.is_some()),
            ("length_m", self.length_m.is_some()),
            ("xyz", self.xyz.is_some()),
            ("rpy", self.rpy.is_some()),
        ];
        let allowed: &[&str] = match self.kind {
            ToolShapeKind::Capsule => &["a", "b", "radius_m"],
            ToolShapeKind::Box => &["size_m", "xyz", "rpy"],
            ToolShapeKind::Cylinder => &["radius_m", "length_m", "xyz", "rpy"],
            ToolShapeKind::Sphere => &["radius_m", "xyz"],
        };
        if let Some((key, _)) = keys.iter().find(|(k, given)| *given && !allowed.contains(k)) {
            return Err((
                key,
                format!("`{name}`: a {kind_name} takes no `{key}` (it takes {})", allowed.join(", ")),
            ));
        }
        let pose = Iso3::from_xyz_rpy(self.xyz.unwrap_or_default(), self.rpy.unwrap_or_default());
        let kind = match self.kind {
            ToolShapeKind::Capsule => ShapeKind::Capsule {
                a: need3("a", self.a)?.into(),
                b: need3("b", self.b)?.into(),
                radius_m: need("radius_m", self.radius_m)?,
            },
            ToolShapeKind::Box => {
                ShapeKind::Cuboid { half_extents_m: 0.5 * DVec3::from(need3("size_m", self.size_m)?) }
            }
            ToolShapeKind::Cylinder => ShapeKind::Cylinder {
                radius_m: need("radius_m", self.radius_m)?,
                half_length_m: 0.5 * need("length_m", self.length_m)?,
            },
            ToolShapeKind::Sphere => ShapeKind::Sphere { radius_m: need("radius_m", self.radius_m)? },
        };
        Ok(Shape { name, frame: FLANGE, pose, kind })
    }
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
    /// URDF joints held at a value, degrees (`lock_joints_deg = { panda_joint3 = 0.0 }`): a
    /// 7-axis arm becomes a 6-axis one; a gripper joint off the chain is placed there.
    pub lock_joints_deg: Option<BTreeMap<String, f64>>,
    /// A 7-axis arm's redundant joint, the one its IK holds on a grid (default: chosen so that
    /// the other six have a closed form; see [`super::redundant`]).
    pub redundant_joint: Option<String>,
    /// The step of that joint's grid, degrees (default
    /// [`DEFAULT_STEP_DEG`](super::redundant::DEFAULT_STEP_DEG)).
    pub redundant_step_deg: Option<f64>,
    /// Folders searched for the URDF's `package://` meshes, relative to the description file
    /// (before `ROS_PACKAGE_PATH` and the URDF's own folders).
    pub package_path: Option<Vec<String>>,
    /// OPW parameters (then `joint_limits_deg` is required).
    pub opw: Option<OpwParams>,
    /// IK back-end: `auto` (default: OPW, else UR, else spherical, else search, else numeric),
    /// `opw`, `ur`, `spherical` or `search` (an error if the chain does not have that geometry)
    /// or `numeric`.
    #[serde(default)]
    pub ik: IkChoice,
    /// Joint position limits, degrees, `[lo, hi]` per joint (overrides the URDF's).
    pub joint_limits_deg: Option<Vec<[f64; 2]>>,
    /// Joint velocity limits, degrees/s: one per joint, or one for every joint.
    pub velocity_limits_deg_s: Option<Vec<f64>>,
    /// Joint acceleration limits, degrees/s² (required with `urdf`: a URDF has none): one per
    /// joint, or one for every joint.
    pub acceleration_limits_deg_s2: Option<Vec<f64>>,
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
    /// Velocity limit along the world x axis, m/s (default: `linear_velocity_m_s`).
    #[serde(default)]
    pub x_velocity_m_s: Option<f64>,
    /// Velocity limit along the world y axis, m/s (default: `linear_velocity_m_s`).
    #[serde(default)]
    pub y_velocity_m_s: Option<f64>,
    /// Yaw rate limit, rad/s (default: `angular_velocity_rad_s`).
    #[serde(default)]
    pub yaw_velocity_rad_s: Option<f64>,
    /// Acceleration limit along the world x axis, m/s² (default: `linear_acceleration_m_s2`).
    #[serde(default)]
    pub x_acceleration_m_s2: Option<f64>,
    /// Acceleration limit along the world y axis, m/s² (default: `linear_acceleration_m_s2`).
    #[serde(default)]
    pub y_acceleration_m_s2: Option<f64>,
    /// Yaw acceleration limit, rad/s² (default: `angular_acceleration_rad_s2`).
    #[serde(default)]
    pub yaw_acceleration_rad_s2: Option<f64>,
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
    /// Arm joints, degrees, one per joint (default: all zero).
    #[serde(default)]
    pub arm_deg: Option<Vec<f64>>,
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
fn check_limits_deg(limits: &[[f64; 2]], source: &str) -> Result<()> {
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

/// Per-joint values of a field that gives one per joint, or one for every joint (`dof` joints).
fn per_joint(v: &[f64], dof: usize, field: &str, source: &str) -> Result<Joints> {
    match v.len() {
        1 => Ok(Joints::from_fn(dof, |_| v[0])),
        n if n == dof => Ok(Joints::from_slice(v)),
        n => Err(Error::parse(
            loc(source, field),
            format!("gives {n} values; the arm has {dof} joints (give one per joint, or one for all)"),
        )),
    }
}

/// Checks per-joint rates given in degrees, naming the joint.
fn check_rates_deg(rates: &[f64], field: &str, source: &str) -> Result<()> {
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

    /// How the arm's URDF is read: its tip link, locks (degrees here, radians there), package
    /// path (relative to `dir`); velocities not required (what times motion asks for them,
    /// [`Arm::rates`]).
    pub fn urdf_options(&self, dir: &Path, collisions: bool) -> UrdfOptions {
        let a = &self.arm;
        UrdfOptions {
            tip_link: a.tip_link.clone(),
            package_path: a.package_path.iter().flatten().map(|p| dir.join(p)).collect(),
            lock_joints: a
                .lock_joints_deg
                .iter()
                .flatten()
                .map(|(k, v)| (k.clone(), v.to_radians()))
                .collect(),
            velocity_required: false,
            collisions,
            ..UrdfOptions::default()
        }
    }

    /// The arm's URDF read whole (`None` when the arm is not given by `urdf`), with its
    /// collision elements when `collisions` is set; `dir` resolves relative paths.
    pub fn urdf_model(&self, source: &str, dir: &Path, collisions: bool) -> Result<Option<UrdfModel>> {
        let Some(u) = &self.arm.urdf else { return Ok(None) };
        if let Some((name, v)) = self.arm.lock_joints_deg.iter().flatten().find(|(_, v)| !v.is_finite()) {
            return Err(Error::parse(
                loc(source, "arm.lock_joints_deg"),
                format!("joint `{name}`: {v} is not a finite angle"),
            ));
        }
        UrdfModel::load(&dir.join(u), &self.urdf_options(dir, collisions)).map(Some)
    }

    /// Builds the robot; `dir` resolves relative paths.
    pub fn build(&self, source: &str, dir: &Path) -> Result<Robot> {
        self.build_noted(source, dir).map(|(robot, _)| robot)
    }

    /// As [`RobotFile::build`], with the notes a user should see once: the URDF's tip link,
    /// locked joints, and the links whose collision shape is a stand-in capsule.
    pub fn build_noted(&self, source: &str, dir: &Path) -> Result<(Robot, Vec<String>)> {
        self.build_for(source, dir, Uses::Everything)
    }

    /// As [`RobotFile::build_noted`] for a command that uses `uses` of the robot: with
    /// [`Uses::Kinematics`] a URDF's collision meshes are not read (a mesh missing from the
    /// package path is no error; the geometry is the stand-in capsules, noted).
    pub fn build_for(&self, source: &str, dir: &Path, uses: Uses) -> Result<(Robot, Vec<String>)> {
        self.check_arm_spec(source)?;
        let (arm, urdf_model) = self.given_arm(source, dir, uses)?;
        let arm = self.overridden_arm(arm, source)?;
        let base = self.base.as_ref().map(|b| b.build(source)).transpose()?;
        self.check_finite_poses(source)?;
        let home = self.home_pose(arm.dof(), source)?;
        let tool = Iso3::from(self.tool);
        let mut notes = urdf_model.as_ref().map(|m| m.notes.clone()).unwrap_or_default();
        notes.extend(redundancy_note(&arm));
        let geometry =
            self.geometry.build(self.arm.preset.as_deref(), &arm, &tool, urdf_model.as_ref(), source)?;
        notes.extend(geometry.1);
        let geometry = geometry.0;
        let mut robot = Robot {
            name: self.name.clone(),
            arm,
            mount: Iso3::from(self.mount),
            tool,
            base,
            home,
            home_source: Default::default(),
            geometry,
        };
        if self.home.arm_deg.is_none() {
            (robot.home.arm, robot.home_source.arm) = super::home::derived_arm_home(&robot.arm);
        }
        robot.check_home_limits().map_err(|e| match e {
            Error::BadHome { message, .. } => {
                Error::parse(loc(source, "home.arm_deg"), format!("the home pose {message}"))
            }
            other => other,
        })?;
        Ok((robot, notes))
    }

    /// Checks the `[arm]` table before anything is built: exactly one way of giving the arm, the
    /// URDF-only keys only with `urdf`, joint limits and rates well formed.
    fn check_arm_spec(&self, source: &str) -> Result<()> {
        let a = &self.arm;
        let given = [a.preset.is_some(), a.urdf.is_some(), a.opw.is_some()].iter().filter(|b| **b).count();
        if given != 1 {
            return Err(Error::parse(loc(source, "arm"), "give exactly one of `preset`, `urdf` or `opw`"));
        }
        if a.urdf.is_none() {
            for (key, set) in
                [("lock_joints_deg", a.lock_joints_deg.is_some()), ("package_path", a.package_path.is_some())]
            {
                if set {
                    return Err(Error::parse(
                        loc(source, &format!("arm.{key}")),
                        "only for an arm given by `urdf`",
                    ));
                }
            }
        }
        if let Some(l) = &a.joint_limits_deg {
            check_limits_deg(l, source)?;
        }
        if let Some(v) = &a.velocity_limits_deg_s {
            check_rates_deg(v, "arm.velocity_limits_deg_s", source)?;
        }
        if let Some(v) = &a.acceleration_limits_deg_s2 {
            check_rates_deg(v, "arm.acceleration_limits_deg_s2", source)?;
        }
        Ok(())
    }

    /// The arm as `preset`, `urdf` or `opw` gives it (before the overrides), with the URDF read
    /// (when the arm is given by `urdf`).
    fn given_arm(&self, source: &str, dir: &Path, uses: Uses) -> Result<(Arm, Option<UrdfModel>)> {
        let a = &self.arm;
        if let Some(p) = &a.preset {
            let mut arm = presets::arm(p).map_err(at(source, "arm.preset"))?;
            // The preset's back-end is `auto`'s choice; `opw` insists on it, `numeric` replaces it.
            if a.ik != IkChoice::Auto {
                arm =
                    Arm::with_rates(arm.name, arm.chain, arm.velocity_limits, arm.acceleration_limits, a.ik)
                        .map_err(at(source, "arm.ik"))?;
            }
            return Ok((arm, None));
        }
        // The URDF's collision elements are read unless `[geometry]` gives the link radii or the
        // command checks no collisions.
        let collisions = self.geometry.link_radii_m.is_none() && uses == Uses::Everything;
        let model = self.urdf_model(source, dir, collisions)?;
        let (chain, vel, acc) = match &model {
            Some(model) => self.urdf_chain(model, source)?,
            None => self.opw_chain(source)?,
        };
        let arm = Arm::with_rates(self.name.clone(), chain, vel, acc, a.ik).map_err(at(source, "arm.ik"))?;
        Ok((arm, model))
    }

    /// The URDF's chain with its velocity and acceleration limits (rad/s, rad/s²): the file's,
    /// else the URDF's velocities where every joint gives one; `None` where neither gives them
    /// (a URDF has no acceleration limits), for what times motion to ask ([`Arm::rates`]).
    fn urdf_chain(
        &self,
        model: &UrdfModel,
        source: &str,
    ) -> Result<(SerialChain, Option<Joints>, Option<Joints>)> {
        let a = &self.arm;
        let dof = model.chain.dof();
        let vel = match &a.velocity_limits_deg_s {
            Some(v) => Some(per_joint(v, dof, "arm.velocity_limits_deg_s", source)?.map(f64::to_radians)),
            None => model
                .chain
                .joints
                .iter()
                .map(|j| j.velocity)
                .collect::<Option<Vec<f64>>>()
                .map(|v| Joints::from_slice(&v)),
        };
        let acc = match &a.acceleration_limits_deg_s2 {
            Some(v) => {
                Some(per_joint(v, dof, "arm.acceleration_limits_deg_s2", source)?.map(f64::to_radians))
            }
            None => None,
        };
        Ok((model.chain.clone(), vel, acc))
    }

    /// The OPW arm's chain from its parameters and `joint_limits_deg` (required), with its
    /// velocity and acceleration limits (rad/s, rad/s²; defaults when not given).
    fn opw_chain(&self, source: &str) -> Result<(SerialChain, Option<Joints>, Option<Joints>)> {
        let a = &self.arm;
        let opw = a.opw.as_ref().expect("one of three is given");
        opw.validate().map_err(|m| Error::parse(loc(source, "arm.opw"), m))?;
        let limits = a
            .joint_limits_deg
            .as_deref()
            .ok_or_else(|| Error::parse(loc(source, "arm.joint_limits_deg"), "required with `opw`"))?;
        let limits: [[f64; 2]; 6] = limits.try_into().map_err(|_| {
            Error::parse(
                loc(source, "arm.joint_limits_deg"),
                format!("an OPW arm has six joints: give six [lo, hi] pairs, got {}", limits.len()),
            )
        })?;
        let chain = opw.chain(limits.map(|l| l.map(f64::to_radians)), [None; 6]);
        let rate = |v: &Option<Vec<f64>>, field: &str, default: f64| match v {
            Some(v) => per_joint(v, 6, field, source).map(|v| v.map(f64::to_radians)),
            None => Ok(Joints::from([default; 6])),
        };
        let vel = rate(&a.velocity_limits_deg_s, "arm.velocity_limits_deg_s", 1.0)?;
        let acc = rate(
            &a.acceleration_limits_deg_s2,
            "arm.acceleration_limits_deg_s2",
            presets::DEFAULT_ACCELERATION_RAD_S2,
        )?;
        Ok((chain, Some(vel), Some(acc)))
    }

    /// `arm` with the file's overrides: joint, velocity and acceleration limits, the redundant
    /// joint and its step, the limit scale; re-checked after them.
    fn overridden_arm(&self, mut arm: Arm, source: &str) -> Result<Arm> {
        let a = &self.arm;
        if let Some(l) = &a.joint_limits_deg {
            if l.len() != arm.dof() {
                return Err(Error::parse(
                    loc(source, "arm.joint_limits_deg"),
                    format!("gives {} [lo, hi] pairs; the arm has {} joints", l.len(), arm.dof()),
                ));
            }
            for (i, lim) in l.iter().enumerate() {
                arm.set_limits(i, lim.map(f64::to_radians))
                    .map_err(|e| Error::parse(loc(source, "arm.joint_limits_deg"), e.to_string()))?;
            }
        }
        if let Some(v) = &a.velocity_limits_deg_s {
            arm.velocity_limits =
                Some(per_joint(v, arm.dof(), "arm.velocity_limits_deg_s", source)?.map(f64::to_radians));
        }
        if let Some(v) = &a.acceleration_limits_deg_s2 {
            arm.acceleration_limits =
                Some(per_joint(v, arm.dof(), "arm.acceleration_limits_deg_s2", source)?.map(f64::to_radians));
        }
        // A 7-joint arm has its default redundancy from `Arm::new` already.
        if a.redundant_joint.is_some() || a.redundant_step_deg.is_some() {
            let field =
                if a.redundant_joint.is_some() { "arm.redundant_joint" } else { "arm.redundant_step_deg" };
            let step = a.redundant_step_deg.unwrap_or(super::redundant::DEFAULT_STEP_DEG);
            arm = arm.with_redundancy(a.redundant_joint.as_deref(), step, a.ik).map_err(|e| match e {
                Error::InvalidRobot { message, .. } => Error::parse(loc(source, field), message),
                other => other,
            })?;
        }
        if let Some(s) = a.limit_scale {
            arm.scale_limits(s).map_err(|e| Error::parse(loc(source, "arm.limit_scale"), e.to_string()))?;
        }
        // Re-check after the overrides (inverted limits, non-positive velocities).
        arm.validate().map_err(|e| match e {
            Error::InvalidRobot { message, .. } => Error::parse(loc(source, "arm"), message),
            other => other,
        })?;
        Ok(arm)
    }

    /// Checks that the mount, the tool and the home base pose are finite.
    fn check_finite_poses(&self, source: &str) -> Result<()> {
        check_finite(&self.mount.xyz, "mount.xyz", source)?;
        check_finite(&self.mount.rpy, "mount.rpy", source)?;
        check_finite(&self.tool.xyz, "tool.xyz", source)?;
        check_finite(&self.tool.rpy, "tool.rpy", source)?;
        check_finite(&self.home.base, "home.base", source)
    }

    /// The home pose (yaw and joints given in degrees) of an arm with `dof` joints.
    fn home_pose(&self, dof: usize, source: &str) -> Result<Home> {
        let arm = match &self.home.arm_deg {
            // Derived from the limits in `build_noted`, once the arm is complete.
            None => Joints::zeros(dof),
            Some(v) => {
                check_finite(v, "home.arm_deg", source)?;
                if v.len() != dof {
                    return Err(Error::parse(
                        loc(source, "home.arm_deg"),
                        format!("gives {} joint values; the arm has {} joints", v.len(), dof),
                    ));
                }
                Joints::from_slice(v).map(f64::to_radians)
            }
        };
        let base = BasePose::new(self.home.base[0], self.home.base[1], self.home.base[2].to_radians());
        Ok(Home { base, arm })
    }
}

/// Checks that a field's values are all finite.
fn check_finite(v: &[f64], field: &str, source: &str) -> Result<()> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(Error::parse(loc(source, field), "values must be finite"))
    }
}

/// The note on a 7-axis arm's redundancy: the joint held on a grid and the inner IK.
fn redundancy_note(arm: &Arm) -> Option<String> {
    let super::IkBackend::Redundant(r) = &arm.ik else { return None };
    Some(format!(
        "7-axis arm: joint `{}` held at {} values {:.1}° apart, the other six by `{}` IK",
        arm.chain.joints[r.joint()].name,
        r.values().count(),
        r.spacing_rad().to_degrees(),
        r.inner_kind()
    ))
}

impl GeometrySpec {
    /// The geometry: the given values, the rest from the preset arm `preset` or derived from the
    /// arm and the tool.
    fn build(
        &self,
        preset: Option<&str>,
        arm: &Arm,
        tool: &Iso3,
        urdf: Option<&UrdfModel>,
        source: &str,
    ) -> Result<(RobotGeometry, Vec<String>)> {
        let link_radii_m = match (self.link_radii_m, preset.and_then(presets::arm_link_radii)) {
            (Some(r), _) | (None, Some(r)) => r,
            (None, None) => RobotGeometry::derived_link_radii(&arm.chain),
        };
        let tool = match &self.tool {
            Some(specs) => specs
                .iter()
                .enumerate()
                .map(|(i, c)| {
                    c.build(i).map_err(|(key, m)| {
                        Error::parse(loc(source, &format!("geometry.tool[{i}].{key}")), m)
                    })
                })
                .collect::<Result<Vec<_>>>()?,
            None => RobotGeometry::derived_tool(tool),
        };
        let named = |e| match e {
            Error::InvalidParameter { name, message } => {
                Error::parse(loc(source, &format!("geometry.{name}")), message)
            }
            other => other,
        };
        // A URDF's collision elements, where `[geometry]` does not give the link radii.
        // (A URDF without any says so in its own note: one capsule per link then.)
        if let Some(model) = urdf.filter(|m| self.link_radii_m.is_none() && !m.collisions.is_empty()) {
            let (shapes, frame_names) = urdf_shapes(model);
            return RobotGeometry::from_shapes(frame_names, shapes, tool, link_radii_m).map_err(
                |e| match e {
                    Error::InvalidParameter { message, .. } => {
                        Error::parse(Location::file(&model.source), message)
                    }
                    other => other,
                },
            );
        }
        let geometry = RobotGeometry::capsules(link_radii_m, tool);
        geometry.validate().map_err(named)?;
        Ok((geometry, Vec::new()))
    }
}

/// A URDF's collision elements as shapes on the arm's frames, and the names of frames 0..=n (the
/// link at each frame's origin: the chain's root link, then each joint's child link).
fn urdf_shapes(model: &UrdfModel) -> (Vec<Shape>, Vec<String>) {
    use super::MeshRef;
    use super::urdf::UrdfGeometry;
    let shapes = model
        .collisions
        .iter()
        .map(|c| Shape {
            name: c.link.clone(),
            frame: c.frame,
            pose: c.origin,
            kind: match &c.geometry {
                UrdfGeometry::Box { size } => ShapeKind::Cuboid { half_extents_m: *size / 2.0 },
                UrdfGeometry::Cylinder { radius, length } => {
                    ShapeKind::Cylinder { radius_m: *radius, half_length_m: length / 2.0 }
                }
                UrdfGeometry::Sphere { radius } => ShapeKind::Sphere { radius_m: *radius },
                UrdfGeometry::Mesh { filename, scale, file, triangles, hull } => ShapeKind::ConvexHull {
                    points: hull.clone(),
                    mesh: Some(MeshRef {
                        filename: filename.clone(),
                        file: file.clone(),
                        scale: *scale,
                        triangles: triangles.clone(),
                    }),
                },
            },
        })
        .collect();
    let names = (0..=model.chain.dof())
        .map(|f| {
            model
                .links
                .iter()
                .find(|l| l.frame == f && l.pose.distance(&Iso3::IDENTITY) == (0.0, 0.0))
                .or_else(|| model.links.iter().find(|l| l.frame == f))
                .map_or_else(|| format!("frame {f}"), |l| l.name.clone())
        })
        .collect();
    (shapes, names)
}

impl From<&MobileBase> for BaseSpec {
    /// The file's form of a base (what `reachplan init --robot-from-urdf --base …` writes).
    fn from(b: &MobileBase) -> Self {
        Self {
            footprint_x_m: b.footprint.x_m,
            footprint_y_m: b.footprint.y_m,
            height_m: b.height_m,
            linear_velocity_m_s: b.limits.linear_velocity_m_s,
            linear_acceleration_m_s2: b.limits.linear_acceleration_m_s2,
            angular_velocity_rad_s: b.limits.angular_velocity_rad_s,
            angular_acceleration_rad_s2: b.limits.angular_acceleration_rad_s2,
            x_velocity_m_s: Some(b.limits.x_velocity_m_s),
            y_velocity_m_s: Some(b.limits.y_velocity_m_s),
            yaw_velocity_rad_s: Some(b.limits.yaw_velocity_rad_s),
            x_acceleration_m_s2: Some(b.limits.x_acceleration_m_s2),
            y_acceleration_m_s2: Some(b.limits.y_acceleration_m_s2),
            yaw_acceleration_rad_s2: Some(b.limits.yaw_acceleration_rad_s2),
        }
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
        let path = BaseLimits::new(
            self.linear_velocity_m_s,
            self.linear_acceleration_m_s2,
            self.angular_velocity_rad_s,
            self.angular_acceleration_rad_s2,
        );
        // Per axis, each defaulting to its path limit (files without the keys keep working).
        let [vx, vy, vw] = path.axis_velocity();
        let [ax, ay, aw] = path.axis_acceleration();
        let limits = path.with_axes(
            [
                self.x_velocity_m_s.unwrap_or(vx),
                self.y_velocity_m_s.unwrap_or(vy),
                self.yaw_velocity_rad_s.unwrap_or(vw),
            ],
            [
                self.x_acceleration_m_s2.unwrap_or(ax),
                self.y_acceleration_m_s2.unwrap_or(ay),
                self.yaw_acceleration_rad_s2.unwrap_or(aw),
            ],
        );
        for (name, v) in [
            ("base.height_m", self.height_m),
            ("base.linear_velocity_m_s", self.linear_velocity_m_s),
            ("base.linear_acceleration_m_s2", self.linear_acceleration_m_s2),
            ("base.angular_velocity_rad_s", self.angular_velocity_rad_s),
            ("base.angular_acceleration_rad_s2", self.angular_acceleration_rad_s2),
            ("base.x_velocity_m_s", limits.x_velocity_m_s),
            ("base.y_velocity_m_s", limits.y_velocity_m_s),
            ("base.yaw_velocity_rad_s", limits.yaw_velocity_rad_s),
            ("base.x_acceleration_m_s2", limits.x_acceleration_m_s2),
            ("base.y_acceleration_m_s2", limits.y_acceleration_m_s2),
            ("base.yaw_acceleration_rad_s2", limits.yaw_acceleration_rad_s2),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::parse(loc(source, name), format!("must be positive, got {v}")));
            }
        }
        Ok(MobileBase {
            footprint: Footprint { x_m: self.footprint_x_m, y_m: self.footprint_y_m },
            height_m: self.height_m,
            limits,
        })
    }
}

/// What a command uses of a robot: its collision geometry or its kinematics alone.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Uses {
    /// The chain and its position limits (`ik`, `robots`, `reach build`): a URDF's collision
    /// meshes are not read.
    Kinematics,
    /// Everything the description gives (`plan`).
    Everything,
}

/// Loads a robot description file.
pub fn load(path: &Path) -> Result<Robot> {
    load_noted(path).map(|(robot, _)| robot)
}

/// As [`load`], with the notes of [`RobotFile::build_noted`].
pub fn load_noted(path: &Path) -> Result<(Robot, Vec<String>)> {
    let (file, source, dir) = read(path)?;
    file.build_noted(&source, &dir)
}

/// A robot description file read, not built: the file, the name its errors give it, and the
/// folder its relative paths start from (for [`RobotFile::build_for`]).
pub fn read(path: &Path) -> Result<(RobotFile, String, std::path::PathBuf)> {
    let text = crate::io::read_text(path)?;
    let source = path.display().to_string();
    let file = RobotFile::parse(&text, &source)?;
    Ok((file, source, path.parent().unwrap_or(Path::new(".")).to_path_buf()))
}
