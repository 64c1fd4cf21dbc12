//! Serial chains of six revolute joints, and the URDF reader that builds them.
//!
//! Forward kinematics is a pure function of the chain and the joint vector: `T = Π origin_i ·
//! Rot(axis_i, q_i)`, then the fixed tip transform. Fixed joints between movable ones are folded
//! into the next movable joint's origin.

use glam::{DQuat, DVec3};
use std::collections::HashMap;

use super::transform::Iso3;
use crate::error::{Error, Location, Result};

/// Six joint values, radians.
pub type Joints = [f64; 6];

/// One revolute joint.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// Joint name (from the URDF, or `joint_1` … for generated chains).
    pub name: String,
    /// Transform from the parent link frame to this joint's frame at q = 0.
    pub origin: Iso3,
    /// Unit rotation axis in the joint frame.
    pub axis: DVec3,
    /// Position limits `[lower, upper]`, radians.
    pub limits: [f64; 2],
    /// Velocity limit, rad/s, when the source gives one.
    pub velocity: Option<f64>,
}

/// A chain of six revolute joints from a root link to a tip frame (the flange or `tool0`).
#[derive(Debug, Clone, PartialEq)]
pub struct SerialChain {
    /// The six joints from the root.
    pub joints: Vec<Joint>,
    /// Fixed transform from the last joint's frame to the tip frame.
    pub tip: Iso3,
    /// Name of the root link.
    pub root_link: String,
    /// Name of the tip link.
    pub tip_link: String,
}

impl SerialChain {
    /// Forward kinematics of the tip frame in the root frame.
    pub fn fk(&self, q: &Joints) -> Iso3 {
        let mut t = Iso3::IDENTITY;
        for (j, &qi) in self.joints.iter().zip(q) {
            t = t * j.origin * Iso3::from_rotation(DQuat::from_axis_angle(j.axis, qi));
        }
        t * self.tip
    }

    /// The frames of the six joint (child link) frames, then the tip frame, in the root frame.
    pub fn link_frames(&self, q: &Joints) -> [Iso3; 7] {
        let mut out = [Iso3::IDENTITY; 7];
        let mut t = Iso3::IDENTITY;
        for (i, (j, &qi)) in self.joints.iter().zip(q).enumerate() {
            t = t * j.origin * Iso3::from_rotation(DQuat::from_axis_angle(j.axis, qi));
            out[i] = t;
        }
        out[6] = t * self.tip;
        out
    }

    /// Joint axes (unit, root frame) and the joint frame origins (points on the axes) at `q`.
    pub fn axes(&self, q: &Joints) -> [(DVec3, DVec3); 6] {
        let frames = self.link_frames(q);
        std::array::from_fn(|i| (frames[i].transform_vector(self.joints[i].axis), frames[i].translation))
    }

    /// Geometric Jacobian of the tip (rows: linear velocity, angular velocity) at `q`.
    pub fn jacobian(&self, q: &Joints) -> [[f64; 6]; 6] {
        let frames = self.link_frames(q);
        let pe = frames[6].translation;
        let mut jac = [[0.0; 6]; 6];
        for i in 0..6 {
            let a = frames[i].transform_vector(self.joints[i].axis);
            let v = a.cross(pe - frames[i].translation);
            for r in 0..3 {
                jac[r][i] = v[r];
                jac[r + 3][i] = a[r];
            }
        }
        jac
    }

    /// The position limits of every joint.
    pub fn limits(&self) -> [[f64; 2]; 6] {
        std::array::from_fn(|i| self.joints[i].limits)
    }

    /// Reads a chain from URDF text. `tip` names the tip link; by default `tool0`, else `flange`,
    /// else the one leaf link reached through six movable joints.
    pub fn from_urdf_str(text: &str, source: &str, tip: Option<&str>) -> Result<Self> {
        parse_urdf(text, source, tip)
    }

    /// Reads a chain from a URDF file (see [`SerialChain::from_urdf_str`]).
    pub fn from_urdf_file(path: &std::path::Path, tip: Option<&str>) -> Result<Self> {
        let text = crate::io::read_text(path)?;
        parse_urdf(&text, &path.display().to_string(), tip)
    }
}

struct UrdfJoint {
    name: String,
    kind: String,
    parent: String,
    child: String,
    origin: Iso3,
    axis: DVec3,
    limits: Option<[f64; 2]>,
    velocity: Option<f64>,
    line: usize,
}

fn parse_floats<const N: usize>(s: &str, loc: &Location) -> Result<[f64; N]> {
    let v: Vec<f64> = s
        .split_whitespace()
        .map(|t| t.parse::<f64>().map_err(|_| Error::parse(loc.clone(), format!("`{t}` is not a number"))))
        .collect::<Result<_>>()?;
    if v.len() != N || v.iter().any(|x| !x.is_finite()) {
        return Err(Error::parse(loc.clone(), format!("expected {N} finite numbers, found `{s}`")));
    }
    Ok(std::array::from_fn(|i| v[i]))
}

fn parse_urdf(text: &str, source: &str, tip: Option<&str>) -> Result<SerialChain> {
    let doc = roxmltree::Document::parse(text)
        .map_err(|e| Error::parse(Location::file(source).at_line(e.pos().row as usize), e.to_string()))?;
    let line_of = |n: roxmltree::Node| doc.text_pos_at(n.range().start).row as usize;
    let robot = doc.root_element();
    if robot.tag_name().name() != "robot" {
        return Err(Error::parse(Location::file(source), "the root element is not <robot>"));
    }
    let links: Vec<String> = robot
        .children()
        .filter(|n| n.has_tag_name("link"))
        .filter_map(|n| n.attribute("name").map(str::to_string))
        .collect();
    let mut joints = Vec::new();
    for n in robot.children().filter(|n| n.has_tag_name("joint")) {
        let line = line_of(n);
        let loc = Location::file(source).at_line(line);
        let attr = |node: roxmltree::Node, a: &str, what: &str| {
            node.attribute(a)
                .map(str::to_string)
                .ok_or_else(|| Error::parse(loc.clone().with_field(what), format!("missing attribute `{a}`")))
        };
        let name = attr(n, "name", "joint")?;
        let kind = attr(n, "type", "joint")?;
        let child_el = |tag: &str| n.children().find(|c| c.has_tag_name(tag));
        let parent = child_el("parent")
            .ok_or_else(|| Error::parse(loc.clone(), format!("joint `{name}` has no <parent>")))
            .and_then(|p| attr(p, "link", "parent"))?;
        let child = child_el("child")
            .ok_or_else(|| Error::parse(loc.clone(), format!("joint `{name}` has no <child>")))
            .and_then(|p| attr(p, "link", "child"))?;
        let origin = match child_el("origin") {
            Some(o) => {
                let l = Location::file(source).at_line(line_of(o));
                let xyz = o.attribute("xyz").map(|s| parse_floats::<3>(s, &l.clone().with_field("xyz")));
                let rpy = o.attribute("rpy").map(|s| parse_floats::<3>(s, &l.clone().with_field("rpy")));
                Iso3::from_xyz_rpy(xyz.transpose()?.unwrap_or_default(), rpy.transpose()?.unwrap_or_default())
            }
            None => Iso3::IDENTITY,
        };
        let axis = match child_el("axis").and_then(|a| a.attribute("xyz").map(|s| (a, s))) {
            Some((a, s)) => {
                let l = Location::file(source).at_line(line_of(a)).with_field("axis");
                let v = DVec3::from_array(parse_floats::<3>(s, &l)?);
                super::transform::unit_vector(v, 1e-9)
                    .ok_or_else(|| Error::parse(l, format!("joint `{name}` has a zero axis")))?
            }
            None => DVec3::X, // the URDF default
        };
        let (mut limits, mut velocity) = (None, None);
        if let Some(l) = child_el("limit") {
            let lloc = Location::file(source).at_line(line_of(l));
            let num = |a: &str| -> Result<Option<f64>> {
                l.attribute(a)
                    .map(|s| {
                        s.trim().parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| {
                            Error::parse(lloc.clone().with_field(a), format!("`{s}` is not a finite number"))
                        })
                    })
                    .transpose()
            };
            let lo = num("lower")?;
            let hi = num("upper")?;
            velocity = num("velocity")?.filter(|v| *v > 0.0);
            if let (Some(lo), Some(hi)) = (lo, hi) {
                if lo > hi {
                    return Err(Error::parse(
                        lloc.with_field("lower"),
                        format!("joint `{name}`: lower limit {lo} is above upper limit {hi}"),
                    ));
                }
                limits = Some([lo, hi]);
            }
        }
        joints.push(UrdfJoint { name, kind, parent, child, origin, axis, limits, velocity, line });
    }

    let by_child: HashMap<&str, usize> =
        joints.iter().enumerate().map(|(i, j)| (j.child.as_str(), i)).collect();
    let parents: std::collections::HashSet<&str> = joints.iter().map(|j| j.parent.as_str()).collect();
    let movable = |j: &UrdfJoint| j.kind == "revolute" || j.kind == "continuous";
    // Walk from a tip link up to the root, collecting joints (tip first).
    let path_to_root = |tip: &str| -> Vec<usize> {
        let mut out = Vec::new();
        let mut visited = vec![false; joints.len()];
        let mut link = tip;
        while let Some(&i) = by_child.get(link) {
            if std::mem::replace(&mut visited[i], true) {
                break; // a cycle; the caller reports it through the joint count
            }
            out.push(i);
            link = joints[i].parent.as_str();
        }
        out
    };
    let tip_link = match tip {
        Some(t) => {
            if !links.iter().any(|l| l == t) {
                return Err(Error::parse(Location::file(source), format!("no link named `{t}`")));
            }
            t.to_string()
        }
        None => {
            let candidates = ["tool0", "flange"];
            if let Some(t) = candidates.iter().find(|c| links.iter().any(|l| l == *c)) {
                t.to_string()
            } else {
                let leaves: Vec<&String> = links
                    .iter()
                    .filter(|l| !parents.contains(l.as_str()))
                    .filter(|l| path_to_root(l).iter().filter(|&&i| movable(&joints[i])).count() == 6)
                    .collect();
                match leaves.as_slice() {
                    [one] => one.to_string(),
                    [] => {
                        return Err(Error::parse(
                            Location::file(source),
                            "no link is reached through six revolute joints",
                        ));
                    }
                    many => {
                        return Err(Error::parse(
                            Location::file(source),
                            format!(
                                "several possible tip links ({}); name one",
                                many.iter().map(|s| s.as_str()).collect::<Vec<_>>().join(", ")
                            ),
                        ));
                    }
                }
            }
        }
    };
    let mut path = path_to_root(&tip_link);
    path.reverse();
    let root_link = path.first().map(|&i| joints[i].parent.clone()).unwrap_or_else(|| tip_link.clone());
    let mut out = Vec::new();
    let mut pending = Iso3::IDENTITY;
    for &i in &path {
        let j = &joints[i];
        let loc = Location::file(source).at_line(j.line);
        match j.kind.as_str() {
            "fixed" => pending = pending * j.origin,
            "revolute" | "continuous" => {
                let limits = match (j.kind.as_str(), j.limits) {
                    ("continuous", _) => [-2.0 * std::f64::consts::PI, 2.0 * std::f64::consts::PI],
                    (_, Some(l)) => l,
                    _ => {
                        return Err(Error::parse(
                            loc.with_field("limit"),
                            format!("revolute joint `{}` has no lower/upper limit", j.name),
                        ));
                    }
                };
                out.push(Joint {
                    name: j.name.clone(),
                    origin: pending * j.origin,
                    axis: j.axis,
                    limits,
                    velocity: j.velocity,
                });
                pending = Iso3::IDENTITY;
            }
            other => {
                return Err(Error::parse(
                    loc.with_field("type"),
                    format!("joint `{}` is of type `{other}`; only revolute arms are supported", j.name),
                ));
            }
        }
    }
    if out.len() != 6 {
        return Err(Error::parse(
            Location::file(source),
            format!(
                "the chain from `{root_link}` to `{tip_link}` has {} revolute joints; 6 are needed",
                out.len()
            ),
        ));
    }
    Ok(SerialChain { joints: out, tip: pending, root_link, tip_link })
}

impl SerialChain {
    /// The chain as URDF text (kinematics only): root link, six revolute joints with their
    /// limits, and the tip link. Reading it back gives the same forward kinematics.
    pub fn to_urdf(&self, robot_name: &str, velocity: &[f64; 6]) -> String {
        let f = |v: [f64; 3]| format!("{} {} {}", v[0], v[1], v[2]);
        let mut s = format!(
            "<?xml version=\"1.0\"?>\n<!-- written by reachplan: kinematic chain only -->\n<robot name=\"{}\">\n",
            xml_escape(robot_name)
        );
        // Intermediate links are `link_1` … `link_6`, with a longer prefix where one of those
        // is the root's or the tip's own name (a chain read up to `link_6` has tip `link_6`).
        let mut prefix = "link_".to_string();
        while (1..=6).any(|i| [&self.root_link, &self.tip_link].contains(&&format!("{prefix}{i}"))) {
            prefix.insert_str(0, "rp_");
        }
        let link = |i: usize| if i == 0 { self.root_link.clone() } else { format!("{prefix}{i}") };
        for i in 0..=6 {
            s += &format!("  <link name=\"{}\"/>\n", xml_escape(&link(i)));
        }
        s += &format!("  <link name=\"{}\"/>\n", xml_escape(&self.tip_link));
        for (i, j) in self.joints.iter().enumerate() {
            s += &format!(
                "  <joint name=\"{}\" type=\"revolute\">\n    <parent link=\"{}\"/>\n    <child link=\"{}\"/>\n    \
                 <origin xyz=\"{}\" rpy=\"{}\"/>\n    <axis xyz=\"{}\"/>\n    \
                 <limit lower=\"{}\" upper=\"{}\" velocity=\"{}\" effort=\"0\"/>\n  </joint>\n",
                xml_escape(&j.name),
                xml_escape(&link(i)),
                xml_escape(&link(i + 1)),
                f(j.origin.xyz()),
                f(j.origin.rpy()),
                f(j.axis.to_array()),
                j.limits[0],
                j.limits[1],
                velocity[i]
            );
        }
        s += &format!(
            "  <joint name=\"tip\" type=\"fixed\">\n    <parent link=\"{}\"/>\n    <child link=\"{}\"/>\n    \
             <origin xyz=\"{}\" rpy=\"{}\"/>\n  </joint>\n</robot>\n",
            xml_escape(&link(6)),
            xml_escape(&self.tip_link),
            f(self.tip.xyz()),
            f(self.tip.rpy())
        );
        s
    }
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}
