//! Named robot presets. Their URDFs (kinematics only) are built into the library; their
//! collision geometry is data here.
//!
//! Link capsule radii, m, links in order base column, shoulder, upper arm, forearm, wrist,
//! flange ([`arm_link_radii`]):
//!
//! | arm | radii | why |
//! | --- | --- | --- |
//! | `vs087` (and the paper's robot) | 0.08, 0.07, 0.06, 0.05, 0.045, 0.04 | the VS-087's casting is ≈ 0.15 m wide at the base, ≈ 0.12 m at the upper arm, ≈ 0.09 m at the wrist; the 0.080 m flange disc |
//! | `kr6r900sixx` | 0.09, 0.08, 0.065, 0.05, 0.045, 0.035 | the KR 6's wider base and rotating column |
//! | `irb2400` | 0.20, 0.15, 0.10, 0.08, 0.06, 0.05 | a 1.5 m arm of 380 kg |
//! | `ur5e` | 0.075, 0.075, 0.06, 0.05, 0.045, 0.045 | the UR5e's 0.15 m joint housings, thinner tubes |
//!
//! Arms outside this table (a URDF, OPW parameters) get
//! [`RobotGeometry::derived`](super::RobotGeometry::derived) unless their description gives
//! radii. The arm presets alone carry no tool capsules (their tool tip is the flange); the
//! paper's robot carries its drill ([`paper_drill`]).

use glam::DVec3;

use super::{
    Arm, BaseLimits, BasePose, Footprint, Home, IkChoice, Iso3, MobileBase, Robot, RobotGeometry,
    SerialChain, geometry::Shape,
};
use crate::error::{Error, Result};

/// Link capsule radii of the DENSO VS-087, m: its casting is ≈ 0.15 m wide at the base,
/// ≈ 0.12 m at the upper arm, ≈ 0.09 m at the wrist; the 0.080 m flange disc. Also the reference
/// that [`RobotGeometry::derived`] scales.
pub const VS087_LINK_RADII_M: [f64; 6] = super::geometry::REFERENCE_LINK_RADII_M;
/// Link capsule radii of the KUKA KR 6 R900 sixx, m: its wider base and rotating column.
pub const KR6R900SIXX_LINK_RADII_M: [f64; 6] = [0.09, 0.08, 0.065, 0.05, 0.045, 0.035];
/// Link capsule radii of the ABB IRB 2400, m: a 1.5 m arm of 380 kg.
pub const IRB2400_LINK_RADII_M: [f64; 6] = [0.20, 0.15, 0.10, 0.08, 0.06, 0.05];
/// Link capsule radii of the Universal Robots UR5e, m: its 0.15 m joint housings, thinner tubes.
pub const UR5E_LINK_RADII_M: [f64; 6] = [0.075, 0.075, 0.06, 0.05, 0.045, 0.045];

/// Built-in URDF of the DENSO VS-087 (tip link `flange`).
pub const VS087_URDF: &str = include_str!("../../data/robots/denso_vs087.urdf");
/// Built-in URDF of the KUKA KR 6 R900 sixx (tip link `tool0`).
pub const KR6R900SIXX_URDF: &str = include_str!("../../data/robots/kuka_kr6r900sixx.urdf");
/// Built-in URDF of the ABB IRB 2400 (tip link `tool0`).
pub const IRB2400_URDF: &str = include_str!("../../data/robots/abb_irb2400.urdf");
/// Built-in URDF of the Universal Robots UR5e (tip link `tool0`; not OPW, solved by [`UrIk`](super::UrIk)).
pub const UR5E_URDF: &str = include_str!("../../data/robots/ur5e.urdf");

/// Acceleration limit used where the arm's sources publish none, rad/s².
pub const DEFAULT_ACCELERATION_RAD_S2: f64 = 5.0;

/// The presets: name and one-line description.
pub const PRESETS: &[(&str, &str)] = &[
    ("vs087", "DENSO VS-087 arm alone, tip = flange (OPW, 8 branches)"),
    ("kr6r900sixx", "KUKA KR 6 R900 sixx arm alone, tip = tool0 (OPW with offsets and sign flips)"),
    ("irb2400", "ABB IRB 2400 arm alone, tip = tool0 (OPW, J3 offset, tool0 rotated from the OPW flange)"),
    ("ur5e", "Universal Robots UR5e arm alone, tip = tool0 (not OPW: the UR closed form, 8 branches)"),
    (
        "vs087-ridgeback-drill",
        "the paper's robot: VS-087 on a Clearpath Ridgeback with an offset drill, limits at 95 %",
    ),
];

/// The names of the presets.
pub fn names() -> Vec<String> {
    PRESETS.iter().map(|(n, _)| n.to_string()).collect()
}

/// The built-in URDF of an arm preset and its tip link.
pub fn builtin_urdf(arm: &str) -> Option<(&'static str, &'static str)> {
    match arm {
        "vs087" | "vs087-ridgeback-drill" => Some((VS087_URDF, "flange")),
        "kr6r900sixx" => Some((KR6R900SIXX_URDF, "tool0")),
        "irb2400" => Some((IRB2400_URDF, "tool0")),
        "ur5e" => Some((UR5E_URDF, "tool0")),
        _ => None,
    }
}

/// The link capsule radii of an arm preset (the names [`builtin_urdf`] knows), m.
pub fn arm_link_radii(arm: &str) -> Option<[f64; 6]> {
    match arm {
        "vs087" | "vs087-ridgeback-drill" => Some(VS087_LINK_RADII_M),
        "kr6r900sixx" => Some(KR6R900SIXX_LINK_RADII_M),
        "irb2400" => Some(IRB2400_LINK_RADII_M),
        "ur5e" => Some(UR5E_LINK_RADII_M),
        _ => None,
    }
}

/// A preset by name.
pub fn preset(name: &str) -> Result<Robot> {
    match name {
        "vs087" | "kr6r900sixx" | "irb2400" | "ur5e" => arm_alone(name),
        "vs087-ridgeback-drill" => vs087_ridgeback_drill(),
        _ => Err(Error::UnknownName { kind: "robot", name: name.into(), known: names() }),
    }
}

/// The arm of a preset: its built-in chain, velocities from the URDF, accelerations from the
/// robots' sources where published.
pub fn arm(name: &str) -> Result<Arm> {
    let (urdf, tip) = builtin_urdf(name).ok_or_else(|| Error::UnknownName {
        kind: "arm",
        name: name.into(),
        known: names(),
    })?;
    let chain = SerialChain::from_urdf_str(urdf, &format!("<built-in {name} URDF>"), Some(tip))?;
    let velocity: [f64; 6] = std::array::from_fn(|i| chain.joints[i].velocity.unwrap_or(1.0));
    let acceleration = match name {
        // denso_robot_moveit_config joint_limits.yaml (see data/robots/README.md)
        "vs087" | "vs087-ridgeback-drill" => [
            11.4043303983813,
            9.70403064108847,
            10.9706160792608,
            11.8366484541003,
            11.1404366154798,
            14.0368105091644,
        ],
        _ => [DEFAULT_ACCELERATION_RAD_S2; 6],
    };
    let arm_name = match name {
        "vs087-ridgeback-drill" => "vs087",
        n => n,
    };
    Arm::new(arm_name, chain, velocity, acceleration, IkChoice::Auto)
}

fn arm_alone(name: &str) -> Result<Robot> {
    let arm = arm(name)?;
    let link_radii_m = arm_link_radii(name).ok_or_else(|| Error::UnknownName {
        kind: "arm",
        name: name.into(),
        known: names(),
    })?;
    Ok(Robot {
        name: name.into(),
        ..Robot::arm_alone(arm, RobotGeometry::capsules(link_radii_m, Vec::new()))
    })
}

/// The Clearpath Ridgeback (footprint ±0.48 × ±0.40 m, body 0.32 m high with the riser, limits
/// from `ridgeback_control/config/control.yaml`).
pub fn ridgeback() -> MobileBase {
    MobileBase {
        footprint: Footprint { x_m: [-0.48, 0.48], y_m: [-0.40, 0.40] },
        height_m: 0.32,
        limits: BaseLimits::new(1.1, 2.5, 2.0, 1.0),
    }
}

/// The paper's drill in the flange frame, for the tool tip frame `tool` (the drill's axis is the
/// tool's z axis through the tip): a bracket capsule from the flange centre to the drill axis
/// (radius 0.02 m, 0.02 m above the flange), a housing *cylinder* of radius 0.04 m over 0.20 m
/// of the axis ending 0.05 m behind the tip, and a bit capsule of radius 0.005 m over those last
/// 0.05 m. The housing is a cylinder, not a capsule: a capsule's rounded nose would reach 4 cm
/// further, to 1 cm from the tip, and no hole could be drilled with a 1 cm margin.
pub fn paper_drill(tool: &Iso3) -> Vec<Shape> {
    let tip = tool.translation;
    let axis = tool.rotation * DVec3::Z;
    let bit_start = tip - 0.05 * axis;
    let housing_start = bit_start - 0.20 * axis;
    let foot = DVec3::new(tip.x, tip.y, 0.0) + DVec3::new(0.0, 0.0, 0.02);
    vec![
        Shape::tool_capsule("drill bracket", DVec3::new(0.0, 0.0, 0.02), foot, 0.02),
        Shape {
            name: "drill housing".into(),
            frame: crate::robot::geometry::FLANGE,
            pose: Iso3 { rotation: tool.rotation, translation: 0.5 * (housing_start + bit_start) },
            kind: crate::robot::ShapeKind::Cylinder { radius_m: 0.04, half_length_m: 0.10 },
        },
        Shape::tool_capsule("drill bit", bit_start, tip, 0.005),
    ]
}

/// The VS-087's joint velocity limits in the paper's code (MoboTSP), °/s: 10 % of its OpenRAVE
/// model's (285, 252.5, 303, 379, 379, 606 °/s), as the issue gives them from that code. 10 % of
/// the URDF's (180, 165, 198, 247.5, 247.5, 396 °/s, from denso_robot_ros) would be ≈ 1.5 times
/// slower, so the paper's robot carries these as data ([`Arm::paper_velocity_limits`]).
pub const PAPER_VS087_VELOCITY_DEG_S: [f64; 6] = [28.5, 25.25, 30.3, 37.9, 37.9, 60.6];

/// The paper's robot: a DENSO VS-087 on a Clearpath Ridgeback, arm base at (0.2115, 0, 0.32) m
/// in the base frame, drill tip at flange · translate(−0.08485, 0.08485, 0.15155) m with the
/// tool z along the flange z, arm joint limits narrowed to 95 % of the hardware limits, the paper
/// code's velocity limits ([`PAPER_VS087_VELOCITY_DEG_S`]); the VS-087's link radii
/// ([`VS087_LINK_RADII_M`]) and the drill of [`paper_drill`].
pub fn vs087_ridgeback_drill() -> Result<Robot> {
    let mut arm = arm("vs087-ridgeback-drill")?;
    arm.scale_limits(0.95)?;
    arm.paper_velocity_limits = Some(PAPER_VS087_VELOCITY_DEG_S.map(f64::to_radians).into());
    let deg = f64::to_radians;
    let tool = Iso3::from_translation(DVec3::new(-0.08485, 0.08485, 0.15155));
    Ok(Robot {
        name: "vs087-ridgeback-drill".into(),
        arm,
        mount: Iso3::from_translation(DVec3::new(0.2115, 0.0, 0.32)),
        tool,
        base: Some(ridgeback()),
        home: Home {
            base: BasePose::new(0.0, -2.0, deg(90.0)),
            arm: [0.0, -20.0, 130.0, 0.0, 70.0, -45.0].map(deg).into(),
        },
        home_source: Default::default(),
        geometry: RobotGeometry::capsules(VS087_LINK_RADII_M, paper_drill(&tool)),
    })
}
