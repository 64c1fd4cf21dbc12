//! The URDF's XML read with locations: attributes, numbers, origins, one joint, the tree of
//! links and joints in file order; xacro files refused with the command that expands them.

use glam::{DQuat, DVec3};
use std::collections::HashMap;
use std::path::Path;

use super::Reader;
use crate::error::{Error, Location, Result};
use crate::robot::transform::{Iso3, unit_vector};

/// The command that expands a xacro file named `source`.
pub(super) fn xacro_message(source: &str) -> String {
    let name = Path::new(source).file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let name = if name.is_empty() { "robot.urdf.xacro".to_string() } else { name };
    let out = match name.strip_suffix(".xacro") {
        Some(stem) if stem.ends_with(".urdf") => stem.to_string(),
        Some(stem) => format!("{stem}.urdf"),
        None => format!("{}.expanded.urdf", name.strip_suffix(".urdf").unwrap_or(&name)),
    };
    format!(
        "this is a xacro file, not a URDF: expand it first with `xacro {name} > {out}` \
         (in a ROS 2 workspace: `ros2 run xacro xacro {name} > {out}`) and read `{out}`"
    )
}

pub(super) fn refuse_xacro_name(source: &str) -> Result<()> {
    if source.to_ascii_lowercase().ends_with(".xacro") {
        return Err(Error::parse(Location::file(source), xacro_message(source)));
    }
    Ok(())
}

/// A xacro element, or a `${…}` / `$(…)` substitution in a file that declares the xacro
/// namespace. The declaration alone is no sign: xacro's own output keeps it on `<robot>`.
pub(super) fn refuse_xacro_text(text: &str, source: &str) -> Result<()> {
    let at = text.find("<xacro:").or_else(|| {
        text.contains("xmlns:xacro").then(|| ["${", "$("].iter().filter_map(|p| text.find(p)).min()).flatten()
    });
    if let Some(offset) = at {
        let line = crate::io::line_of_offset(text, offset);
        return Err(Error::parse(Location::file(source).at_line(line), xacro_message(source)));
    }
    Ok(())
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Kind {
    Revolute,
    Continuous,
    Prismatic,
    Fixed,
    Floating,
    Planar,
}

impl Kind {
    pub(super) fn rotates(self) -> bool {
        matches!(self, Kind::Revolute | Kind::Continuous)
    }

    pub(super) fn name(self) -> &'static str {
        match self {
            Kind::Revolute => "revolute",
            Kind::Continuous => "continuous",
            Kind::Prismatic => "prismatic",
            Kind::Fixed => "fixed",
            Kind::Floating => "floating",
            Kind::Planar => "planar",
        }
    }
}

#[derive(Debug)]
pub(super) struct Mimic {
    pub(super) joint: String,
    pub(super) multiplier: f64,
    pub(super) offset: f64,
    pub(super) line: usize,
}

#[derive(Debug)]
pub(super) struct RawJoint {
    pub(super) name: String,
    pub(super) kind: Kind,
    pub(super) parent: String,
    pub(super) child: String,
    pub(super) origin: Iso3,
    /// Unit axis (movable joints; `X` for fixed ones, whose axis means nothing).
    pub(super) axis: DVec3,
    pub(super) limits: Option<[f64; 2]>,
    pub(super) velocity: Option<f64>,
    pub(super) mimic: Option<Mimic>,
    pub(super) line: usize,
    /// The line of its `<limit>`, if it has one.
    pub(super) limit_line: Option<usize>,
}

impl RawJoint {
    /// The joint's motion at value `v` (radians or metres).
    pub(super) fn motion(&self, v: f64) -> Iso3 {
        match self.kind {
            Kind::Revolute | Kind::Continuous => Iso3::from_rotation(DQuat::from_axis_angle(self.axis, v)),
            Kind::Prismatic => Iso3::from_translation(self.axis * v),
            Kind::Fixed | Kind::Floating | Kind::Planar => Iso3::IDENTITY,
        }
    }
}

pub(super) fn parse_floats<const N: usize>(s: &str, loc: &Location) -> Result<[f64; N]> {
    let v: Vec<f64> = s
        .split_whitespace()
        .map(|t| t.parse::<f64>().map_err(|_| Error::parse(loc.clone(), format!("`{t}` is not a number"))))
        .collect::<Result<_>>()?;
    if v.len() != N || v.iter().any(|x| !x.is_finite()) {
        return Err(Error::parse(loc.clone(), format!("expected {N} finite numbers, found `{s}`")));
    }
    Ok(std::array::from_fn(|i| v[i]))
}

pub(super) fn list(names: &[&str]) -> String {
    names.iter().map(|n| format!("`{n}`")).collect::<Vec<_>>().join(", ")
}

impl<'input> Reader<'_, 'input> {
    pub(super) fn line(&self, n: roxmltree::Node) -> usize {
        self.doc.text_pos_at(n.range().start).row as usize
    }

    pub(super) fn at(&self, n: roxmltree::Node) -> Location {
        Location::file(self.source).at_line(self.line(n))
    }

    pub(super) fn attr<'n>(&self, n: roxmltree::Node<'n, 'input>, a: &str, what: &str) -> Result<&'n str> {
        n.attribute(a)
            .ok_or_else(|| Error::parse(self.at(n).with_field(what), format!("missing attribute `{a}`")))
    }

    /// A positive finite number attribute.
    pub(super) fn positive(&self, n: roxmltree::Node, a: &str, field: &str) -> Result<f64> {
        let s = self.attr(n, a, field)?;
        s.trim().parse::<f64>().ok().filter(|v| v.is_finite() && *v > 0.0).ok_or_else(|| {
            Error::parse(self.at(n).with_field(field), format!("`{s}` is not a positive number"))
        })
    }

    pub(super) fn origin(&self, parent: roxmltree::Node, field: &str) -> Result<Iso3> {
        match parent.children().find(|c| c.has_tag_name("origin")) {
            Some(o) => {
                let l = self.at(o);
                let xyz = o
                    .attribute("xyz")
                    .map(|s| parse_floats::<3>(s, &l.clone().with_field(format!("{field}.xyz"))));
                let rpy = o
                    .attribute("rpy")
                    .map(|s| parse_floats::<3>(s, &l.clone().with_field(format!("{field}.rpy"))));
                Ok(Iso3::from_xyz_rpy(
                    xyz.transpose()?.unwrap_or_default(),
                    rpy.transpose()?.unwrap_or_default(),
                ))
            }
            None => Ok(Iso3::IDENTITY),
        }
    }

    pub(super) fn joint(&self, n: roxmltree::Node) -> Result<RawJoint> {
        let line = self.line(n);
        let loc = self.at(n);
        let name = self.attr(n, "name", "joint")?.to_string();
        let kind = match self.attr(n, "type", "joint")? {
            "revolute" => Kind::Revolute,
            "continuous" => Kind::Continuous,
            "prismatic" => Kind::Prismatic,
            "fixed" => Kind::Fixed,
            "floating" => Kind::Floating,
            "planar" => Kind::Planar,
            other => {
                return Err(Error::parse(
                    loc.with_field("type"),
                    format!("joint `{name}` has the unknown type `{other}`"),
                ));
            }
        };
        let child_el = |tag: &str| n.children().find(|c| c.has_tag_name(tag));
        let parent = child_el("parent")
            .ok_or_else(|| Error::parse(loc.clone(), format!("joint `{name}` has no <parent>")))
            .and_then(|p| self.attr(p, "link", "parent"))?
            .to_string();
        let child = child_el("child")
            .ok_or_else(|| Error::parse(loc.clone(), format!("joint `{name}` has no <child>")))
            .and_then(|p| self.attr(p, "link", "child"))?
            .to_string();
        let origin = self.origin(n, "origin")?;
        let axis = match child_el("axis").and_then(|a| a.attribute("xyz").map(|s| (a, s))) {
            Some((a, s)) => {
                let l = self.at(a).with_field("axis");
                let v = DVec3::from_array(parse_floats::<3>(s, &l)?);
                match unit_vector(v, 1e-9) {
                    Some(u) => u,
                    // The axis of a fixed (or floating) joint means nothing; exporters write 0 0 0.
                    None if matches!(kind, Kind::Fixed | Kind::Floating) => DVec3::X,
                    None => {
                        return Err(Error::parse(
                            l,
                            format!("{} joint `{name}` has a zero axis", kind.name()),
                        ));
                    }
                }
            }
            None => DVec3::X, // the URDF default
        };
        let (mut limits, mut velocity) = (None, None);
        let limit_line = child_el("limit").map(|l| self.line(l));
        if let Some(l) = child_el("limit") {
            let lloc = self.at(l);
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
        let mimic = match child_el("mimic") {
            Some(m) => {
                let ml = self.at(m);
                let num = |a: &str, default: f64| -> Result<f64> {
                    m.attribute(a).map_or(Ok(default), |s| {
                        s.trim().parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| {
                            Error::parse(
                                ml.clone().with_field(format!("mimic.{a}")),
                                format!("`{s}` is not a finite number"),
                            )
                        })
                    })
                };
                Some(Mimic {
                    joint: self.attr(m, "joint", "mimic")?.to_string(),
                    multiplier: num("multiplier", 1.0)?,
                    offset: num("offset", 0.0)?,
                    line: self.line(m),
                })
            }
            None => None,
        };
        Ok(RawJoint { name, kind, parent, child, origin, axis, limits, velocity, mimic, line, limit_line })
    }
}

/// The links and joints of a URDF, in file order, checked to form a tree.
pub(super) struct Tree<'a, 'input> {
    pub(super) link_nodes: Vec<roxmltree::Node<'a, 'input>>,
    pub(super) link_index: HashMap<&'a str, usize>,
    pub(super) link_names: Vec<&'a str>,
    pub(super) joints: Vec<RawJoint>,
    pub(super) joint_index: HashMap<String, usize>,
    pub(super) by_child: HashMap<String, usize>,
}

impl Tree<'_, '_> {
    /// The joints from the root down to link `tip`.
    pub(super) fn path_to_root(&self, tip: &str) -> Vec<usize> {
        let mut out = Vec::new();
        let mut seen = vec![false; self.joints.len()];
        let mut link = tip;
        while let Some(&i) = self.by_child.get(link) {
            if std::mem::replace(&mut seen[i], true) {
                break; // a cycle: its links are reached from no root, reported below
            }
            out.push(i);
            link = self.joints[i].parent.as_str();
        }
        out.reverse();
        out
    }
}

impl<'a, 'input> Reader<'a, 'input> {
    /// The links and joints under `<robot>`: unique names, links that exist, one parent per link,
    /// mimics of existing other joints.
    pub(super) fn tree(&self, robot: roxmltree::Node<'a, 'input>) -> Result<Tree<'a, 'input>> {
        let source = self.source;
        let mut link_nodes: Vec<roxmltree::Node> = Vec::new();
        let mut link_index: HashMap<&str, usize> = HashMap::new();
        for n in robot.children().filter(|n| n.has_tag_name("link")) {
            let name = self.attr(n, "name", "link")?;
            if link_index.insert(name, link_nodes.len()).is_some() {
                return Err(Error::parse(
                    self.at(n).with_field("name"),
                    format!("a second link named `{name}`"),
                ));
            }
            link_nodes.push(n);
        }
        let link_names: Vec<&str> =
            link_nodes.iter().map(|n| n.attribute("name").unwrap_or_default()).collect();
        let mut joints: Vec<RawJoint> = Vec::new();
        let mut joint_index: HashMap<String, usize> = HashMap::new();
        let mut by_child: HashMap<String, usize> = HashMap::new();
        for n in robot.children().filter(|n| n.has_tag_name("joint")) {
            let j = self.joint(n)?;
            let loc = Location::file(source).at_line(j.line);
            if joint_index.insert(j.name.clone(), joints.len()).is_some() {
                return Err(Error::parse(
                    loc.with_field("name"),
                    format!("a second joint named `{}`", j.name),
                ));
            }
            for (role, link) in [("parent", &j.parent), ("child", &j.child)] {
                if !link_index.contains_key(link.as_str()) {
                    return Err(Error::parse(
                        loc.clone().with_field(role),
                        format!("joint `{}` names the {role} link `{link}`, which is not defined", j.name),
                    ));
                }
            }
            if let Some(&other) = by_child.get(&j.child) {
                return Err(Error::parse(
                    loc.with_field("child"),
                    format!(
                        "link `{}` is the child of two joints (`{}` and `{}`); a URDF is a tree",
                        j.child, joints[other].name, j.name
                    ),
                ));
            }
            by_child.insert(j.child.clone(), joints.len());
            joints.push(j);
        }
        for j in &joints {
            if let Some(m) = &j.mimic {
                let loc = Location::file(source).at_line(m.line).with_field("mimic.joint");
                match joint_index.get(&m.joint) {
                    None => {
                        return Err(Error::parse(
                            loc,
                            format!("joint `{}` mimics `{}`, which is not defined", j.name, m.joint),
                        ));
                    }
                    Some(_) if m.joint == j.name => {
                        return Err(Error::parse(loc, format!("joint `{}` mimics itself", j.name)));
                    }
                    Some(_) => {}
                }
            }
        }
        Ok(Tree { link_nodes, link_index, link_names, joints, joint_index, by_child })
    }
}
