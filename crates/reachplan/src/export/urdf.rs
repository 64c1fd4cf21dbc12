//! `robot.urdf`: the robot as the plan used it, with its geometry, so that RViz or Foxglove draw it
//! from `/robot_description` alone.
//!
//! - **Tree**: the mobile base's link ([`Frames::base`]) → fixed joint `mount` ([`Robot::mount`]; the fixed joints are prefixed `reachplan_` if the arm has joints of those names,
//!   `plan.json`'s `robot.mount`) → the arm's root link → the chain's revolute joints
//!   ([`SerialChain::urdf_joints`], links named by [`SerialChain::urdf_link_names`]) → the tip
//!   link → fixed joint `tool` ([`Robot::tool`], `robot.tool`) → [`Frames::tool`]. The links are
//!   the ones `plan.mcap`'s `/tf` and `/tf_static` move, so `robot_state_publisher` fed this file
//!   and `/joint_states` gives the same frames.
//! - **Shapes**: every shape the collision model tests ([`RobotGeometry::rigid_shapes`]: the
//!   description's own and the capsules that stand in for links without one), each a
//!   `<collision>` and the same `<visual>` on the link it rides with. Boxes, cylinders and spheres
//!   are URDF's; a capsule is a cylinder and a sphere at each end (one sphere when its ends meet);
//!   a hull read from a mesh is that mesh ([`MeshRef::uri`]: `package://` kept as the description
//!   wrote it, a relative path made a `file://` URI) with its scale; a hull of no mesh is its
//!   bounding box. The mobile base is a box over its footprint from the floor to its height.
//! - **Names**: a `<collision>` is named after its shape; a tool shape's name starts with `tool:`,
//!   the last one's (holding the tool tip, which alone may enter its own hole while drilling) with
//!   `bit:`.
//!
//! [`RobotGeometry::rigid_shapes`]: crate::robot::RobotGeometry::rigid_shapes
//! [`SerialChain::urdf_joints`]: crate::robot::SerialChain::urdf_joints
//! [`SerialChain::urdf_link_names`]: crate::robot::SerialChain::urdf_link_names
//! [`MeshRef::uri`]: crate::robot::MeshRef::uri

use std::fmt::Write as _;

use glam::{DQuat, DVec3};

use super::Frames;
use crate::robot::chain::xml_escape;
use crate::robot::geometry::FLANGE;
use crate::robot::{Iso3, Robot, Shape, ShapeKind};

/// The file's name.
pub const FILE: &str = "robot.urdf";

/// The prefix of the bit's `<collision>` names.
pub const BIT_PREFIX: &str = "bit:";

/// The prefix of the other tool shapes' `<collision>` names.
pub const TOOL_PREFIX: &str = "tool:";

/// The materials: the arm, the tool, the base.
const MATERIALS: [(&str, [f64; 4]); 3] = [
    ("reachplan_arm", [0.78, 0.8, 0.84, 1.0]),
    ("reachplan_tool", [0.95, 0.55, 0.15, 1.0]),
    ("reachplan_base", [0.3, 0.32, 0.36, 1.0]),
];

fn triple(v: [f64; 3]) -> String {
    format!("{} {} {}", v[0], v[1], v[2])
}

fn origin(pose: &Iso3) -> String {
    format!("<origin xyz=\"{}\" rpy=\"{}\"/>", triple(pose.xyz()), triple(pose.rpy()))
}

/// One URDF primitive or mesh at a pose in its link.
struct Element {
    pose: Iso3,
    geometry: String,
}

/// The URDF elements of a shape (a capsule gives up to three).
fn elements(shape: &Shape) -> Vec<Element> {
    let at = |pose: Iso3, geometry: String| Element { pose, geometry };
    let pose = shape.pose;
    match &shape.kind {
        ShapeKind::Capsule { a, b, radius_m } => {
            let sphere =
                |p: DVec3| at(pose * Iso3::from_translation(p), format!("<sphere radius=\"{radius_m}\"/>"));
            let d = *b - *a;
            if d.length() < 1e-9 {
                return vec![sphere(*a)];
            }
            let turn = DQuat::from_rotation_arc(DVec3::Z, d.normalize());
            let mid = pose * Iso3::new(turn, 0.5 * (*a + *b));
            vec![
                at(mid, format!("<cylinder radius=\"{radius_m}\" length=\"{}\"/>", d.length())),
                sphere(*a),
                sphere(*b),
            ]
        }
        ShapeKind::Sphere { radius_m } => vec![at(pose, format!("<sphere radius=\"{radius_m}\"/>"))],
        ShapeKind::Cuboid { half_extents_m: h } => {
            vec![at(pose, format!("<box size=\"{}\"/>", triple((2.0 * *h).to_array())))]
        }
        ShapeKind::Cylinder { radius_m, half_length_m } => {
            vec![at(pose, format!("<cylinder radius=\"{radius_m}\" length=\"{}\"/>", 2.0 * half_length_m))]
        }
        ShapeKind::ConvexHull { mesh: Some(m), .. } => vec![at(
            pose,
            format!("<mesh filename=\"{}\" scale=\"{}\"/>", xml_escape(&m.uri()), triple(m.scale.to_array())),
        )],
        ShapeKind::ConvexHull { points, mesh: None } => {
            let lo = points.iter().fold(DVec3::splat(f64::INFINITY), |m, p| m.min(*p));
            let hi = points.iter().fold(DVec3::splat(f64::NEG_INFINITY), |m, p| m.max(*p));
            let centre = pose * Iso3::from_translation(0.5 * (lo + hi));
            vec![at(centre, format!("<box size=\"{}\"/>", triple((hi - lo).to_array())))]
        }
    }
}

/// A `<link>` with the elements of `shapes` as collision and visual elements.
fn link(name: &str, shapes: &[(String, &Shape)], material: &str) -> String {
    if shapes.is_empty() {
        return format!("  <link name=\"{}\"/>\n", xml_escape(name));
    }
    let mut s = format!("  <link name=\"{}\">\n", xml_escape(name));
    for (shape_name, shape) in shapes {
        for e in elements(shape) {
            let (o, g) = (origin(&e.pose), &e.geometry);
            let _ = write!(
                s,
                "    <visual>\n      {o}\n      <geometry>{g}</geometry>\n      <material name=\"{material}\"/>\n    </visual>\n    \
                 <collision name=\"{}\">\n      {o}\n      <geometry>{g}</geometry>\n    </collision>\n",
                xml_escape(shape_name)
            );
        }
    }
    s + "  </link>\n"
}

fn fixed_joint(name: &str, parent: &str, child: &str, pose: &Iso3) -> String {
    format!(
        "  <joint name=\"{}\" type=\"fixed\">\n    <parent link=\"{}\"/>\n    <child link=\"{}\"/>\n    {}\n  </joint>\n",
        xml_escape(name),
        xml_escape(parent),
        xml_escape(child),
        origin(pose)
    )
}

/// The text of `robot.urdf` for `robot` (see the module doc).
pub fn robot_urdf(robot: &Robot) -> String {
    let frames = Frames::of(robot);
    let chain = &robot.arm.chain;
    let n = chain.dof();
    let (shapes, bent) = robot.geometry.rigid_shapes(chain);
    let tool_count = robot.geometry.tool.len();
    let named: Vec<(String, &Shape)> = shapes
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let bit = tool_count > 0 && i + 1 == shapes.len();
            let tool = i + tool_count >= shapes.len();
            let prefix = if bit {
                BIT_PREFIX
            } else if tool {
                TOOL_PREFIX
            } else {
                ""
            };
            (format!("{prefix}{}", s.name), s)
        })
        .collect();
    // Link shapes ride on frames 0..=n, tool shapes on the flange (checked by the geometry).
    let on = |frame: usize| -> Vec<(String, &Shape)> {
        named.iter().filter(|(_, s)| s.frame == frame).cloned().collect()
    };
    let mut s = format!(
        "<?xml version=\"1.0\"?>\n<!-- written by reachplan: the robot as its plan used it, with every collision shape{} -->\n\
         <robot name=\"{}\">\n",
        if bent {
            " (the last link capsule bent at the wrist: the flange is off joint 6's axis)"
        } else {
            ""
        },
        xml_escape(&robot.name)
    );
    for (name, rgba) in MATERIALS {
        let _ = writeln!(s, "  <material name=\"{name}\"><color rgba=\"{}\"/></material>", {
            rgba.map(|v| v.to_string()).join(" ")
        });
    }
    let base_box = robot.base.as_ref().map(|b| {
        let (centre, half) = b.body_box();
        Shape {
            name: "base".into(),
            frame: 0,
            pose: Iso3::from_translation(centre),
            kind: ShapeKind::Cuboid { half_extents_m: half },
        }
    });
    let base_shapes: Vec<(String, &Shape)> = base_box.iter().map(|b| (b.name.clone(), b)).collect();
    s += &link(&frames.base, &base_shapes, "reachplan_base");
    let links = chain.urdf_link_names();
    for (k, name) in links.iter().enumerate() {
        let frame = if k == n + 1 { FLANGE } else { k };
        let material = if frame == FLANGE { "reachplan_tool" } else { "reachplan_arm" };
        s += &link(name, &on(frame), material);
    }
    s += &link(&frames.tool, &[], "reachplan_tool");
    let free = |name: &str| {
        let mut j = name.to_string();
        while j == "tip" || chain.joints.iter().any(|c| c.name == j) {
            j.insert_str(0, "reachplan_");
        }
        j
    };
    s += &fixed_joint(&free("mount"), &frames.base, &links[0], &robot.mount);
    s += &chain.urdf_joints(robot.arm.velocity_limits.as_ref());
    s += &fixed_joint(&free("tool"), &links[n + 1], &frames.tool, &robot.tool);
    s + "</robot>\n"
}
