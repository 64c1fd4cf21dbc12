//! The URDF reader: the whole model (links, joints, collision elements) and the arm's
//! [`SerialChain`] built from it.
//!
//! - **Input**: URDF text or a file, and [`UrdfOptions`] (tip link, package search path, locked
//!   joints, whether velocity limits must come from the URDF, whether to read collisions).
//! - **Output**: a [`UrdfModel`]: the chain of six independent revolute joints, every link's
//!   frame ([`UrdfLink`]), the collision elements placed in the chain's frames
//!   ([`UrdfCollision`]), and notes for the user (which tip link was chosen, which links have no
//!   collision shape, which joints were locked or placed at a fixed value).
//! - **Rules**:
//!   - *fixed joints* fold into the next movable joint's origin (or the tip transform); their
//!     `<axis>` is ignored, a zero one included. A zero axis on a movable joint is an error.
//!   - *locked joints* ([`UrdfOptions::lock_joints`], radians) fold like fixed joints, turned to
//!     their value; that is how a 7-axis arm becomes a 6-axis one. Seven or more independent
//!     joints without a lock is an error listing them.
//!   - *mimic joints* never count as independent joints. Off the chain (gripper fingers) they
//!     are placed at `multiplier · q_master + offset`, the master's value being its lock, or 0
//!     when it is an unlocked joint (a chain joint included: the shapes do not follow it). On the
//!     chain (parallelogram linkages) they are refused: [`SerialChain`]'s FK is
//!     `Π origin_i · Rot(axis_i, q_i)` with six independent `q_i`, and every consumer of
//!     `SerialChain::joints` (FK, Jacobian, IK back-ends, limits) relies on that.
//!   - *other off-chain movable joints* are placed at 0 (or their lock).
//!   - *xacro files* (a `.xacro` name, `<xacro:…>` elements, or `${…}` / `$(…)` with the xacro
//!     namespace declared) are refused with the command that expands them.
//! - **Collision meshes**: `package://pkg/rel`, `file:///abs` and paths relative to the URDF;
//!   STL only (binary or ASCII, [`crate::io::stl`]); each mesh becomes the convex hull of its
//!   scaled vertices.
//! - **Failure**: every error names the file, the line and the element or attribute.

use glam::{DQuat, DVec3};
use std::collections::{BTreeMap, HashMap, HashSet, VecDeque};
use std::path::{Path, PathBuf};

use super::chain::{Joint, MAX_JOINTS, SerialChain};
use super::transform::{Iso3, unit_vector};
use crate::error::{Error, Location, Result};

/// How to read a URDF.
#[derive(Debug, Clone, PartialEq)]
pub struct UrdfOptions {
    /// The tip link. Default: `tool0`, else `flange`, else the one deepest link reached from the
    /// root through revolute and fixed joints only, six or more of them revolute.
    pub tip_link: Option<String>,
    /// Folders searched first for `package://` meshes (each may be a package, hold it, or hold
    /// it a few folders down).
    pub package_path: Vec<PathBuf>,
    /// Also search the folders of the `ROS_PACKAGE_PATH` environment variable (default true).
    pub ros_package_path: bool,
    /// Joints held at a value, radians: folded into fixed transforms (a chain joint) or placed
    /// there (an off-chain joint such as a gripper's).
    pub lock_joints: BTreeMap<String, f64>,
    /// Whether every independent joint must give `velocity` in its `<limit>` (set it to false
    /// when the caller gives the velocity limits).
    pub velocity_required: bool,
    /// Whether to read `<collision>` elements (and their meshes).
    pub collisions: bool,
}

impl Default for UrdfOptions {
    fn default() -> Self {
        Self {
            tip_link: None,
            package_path: Vec::new(),
            ros_package_path: true,
            lock_joints: BTreeMap::new(),
            velocity_required: true,
            collisions: true,
        }
    }
}

impl UrdfOptions {
    /// Options for kinematics only: no collisions, velocities optional, `tip_link` as given.
    pub fn kinematics(tip_link: Option<&str>) -> Self {
        Self {
            tip_link: tip_link.map(str::to_string),
            velocity_required: false,
            collisions: false,
            ..Self::default()
        }
    }
}

/// One collision element of a link, placed in a frame of the chain.
#[derive(Debug, Clone, PartialEq)]
pub struct UrdfCollision {
    /// The link it belongs to.
    pub link: String,
    /// The chain frame the link moves with: 0 = the chain's root link frame (static links),
    /// k = 1..=n = the child frame of the k-th independent joint (`SerialChain::link_frames(q)[k-1]`).
    pub frame: usize,
    /// The collision origin expressed in that frame (fixed joints, locks and mimic values folded).
    pub origin: Iso3,
    /// The shape, in the collision origin's frame.
    pub geometry: UrdfGeometry,
}

/// A collision shape, in its collision origin's frame (metres).
#[derive(Debug, Clone, PartialEq)]
pub enum UrdfGeometry {
    /// A box centred on the origin.
    Box {
        /// Edge lengths along x, y, z.
        size: DVec3,
    },
    /// A cylinder along z, centred on the origin.
    Cylinder {
        /// Radius.
        radius: f64,
        /// Length along z.
        length: f64,
    },
    /// A sphere centred on the origin.
    Sphere {
        /// Radius.
        radius: f64,
    },
    /// A mesh, as the convex hull of its vertices (scaled by the URDF's `scale`).
    Mesh {
        /// The mesh file it was read from.
        file: PathBuf,
        /// The hull's vertices.
        hull: Vec<DVec3>,
    },
}

/// Where a link sits: its chain frame and its pose in that frame.
#[derive(Debug, Clone, PartialEq)]
pub struct UrdfLink {
    /// Link name.
    pub name: String,
    /// The chain frame it moves with (as [`UrdfCollision::frame`]).
    pub frame: usize,
    /// The link frame in that chain frame.
    pub pose: Iso3,
}

/// A URDF read whole: the arm's chain, the links' frames, the collision elements and notes.
#[derive(Debug, Clone, PartialEq)]
pub struct UrdfModel {
    /// The `<robot name>`.
    pub name: String,
    /// The file (or description) it was read from.
    pub source: String,
    /// The arm: six independent revolute joints from the root link to the tip link.
    pub chain: SerialChain,
    /// Every link connected to the chain's root, in file order.
    pub links: Vec<UrdfLink>,
    /// The collision elements of those links, in file order (empty unless
    /// [`UrdfOptions::collisions`]).
    pub collisions: Vec<UrdfCollision>,
    /// The joints locked on the chain, with their values (radians), root first.
    pub locked: Vec<(String, f64)>,
    /// What a user should be told once (tip link chosen, links without collision shapes, joints
    /// placed at a fixed value).
    pub notes: Vec<String>,
}

impl UrdfModel {
    /// Reads a URDF file; relative mesh paths are relative to its folder.
    pub fn load(path: &Path, options: &UrdfOptions) -> Result<Self> {
        let source = path.display().to_string();
        refuse_xacro_name(&source)?;
        let text = crate::io::read_text(path)?;
        let dir = path.parent().map(|d| if d.as_os_str().is_empty() { Path::new(".") } else { d });
        Self::parse(&text, &source, dir, options)
    }

    /// Reads URDF text (`source` names it in errors; `dir` resolves relative mesh paths and is
    /// where the search for `package://` packages starts).
    pub fn parse(text: &str, source: &str, dir: Option<&Path>, options: &UrdfOptions) -> Result<Self> {
        refuse_xacro_name(source)?;
        refuse_xacro_text(text, source)?;
        let doc = roxmltree::Document::parse(text)
            .map_err(|e| Error::parse(Location::file(source).at_line(e.pos().row as usize), e.to_string()))?;
        Reader { doc: &doc, source, dir, options, notes: Vec::new() }.read()
    }
}

impl SerialChain {
    /// Reads a chain from URDF text (kinematics only, [`UrdfOptions::kinematics`]). `tip` names
    /// the tip link; by default `tool0`, else `flange`, else the deepest link reached through
    /// revolute joints (see [`UrdfOptions::tip_link`]).
    pub fn from_urdf_str(text: &str, source: &str, tip: Option<&str>) -> Result<Self> {
        UrdfModel::parse(text, source, None, &UrdfOptions::kinematics(tip)).map(|m| m.chain)
    }

    /// Reads a chain from a URDF file (see [`SerialChain::from_urdf_str`]).
    pub fn from_urdf_file(path: &Path, tip: Option<&str>) -> Result<Self> {
        UrdfModel::load(path, &UrdfOptions::kinematics(tip)).map(|m| m.chain)
    }
}

/// The command that expands a xacro file named `source`.
fn xacro_message(source: &str) -> String {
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

fn refuse_xacro_name(source: &str) -> Result<()> {
    if source.to_ascii_lowercase().ends_with(".xacro") {
        return Err(Error::parse(Location::file(source), xacro_message(source)));
    }
    Ok(())
}

/// A xacro element, or a `${…}` / `$(…)` substitution in a file that declares the xacro
/// namespace. The declaration alone is no sign: xacro's own output keeps it on `<robot>`.
fn refuse_xacro_text(text: &str, source: &str) -> Result<()> {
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
enum Kind {
    Revolute,
    Continuous,
    Prismatic,
    Fixed,
    Floating,
    Planar,
}

impl Kind {
    fn rotates(self) -> bool {
        matches!(self, Kind::Revolute | Kind::Continuous)
    }

    fn name(self) -> &'static str {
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
struct Mimic {
    joint: String,
    multiplier: f64,
    offset: f64,
    line: usize,
}

#[derive(Debug)]
struct RawJoint {
    name: String,
    kind: Kind,
    parent: String,
    child: String,
    origin: Iso3,
    /// Unit axis (movable joints; `X` for fixed ones, whose axis means nothing).
    axis: DVec3,
    limits: Option<[f64; 2]>,
    velocity: Option<f64>,
    mimic: Option<Mimic>,
    line: usize,
    /// The line of its `<limit>`, if it has one.
    limit_line: Option<usize>,
}

impl RawJoint {
    /// The joint's motion at value `v` (radians or metres).
    fn motion(&self, v: f64) -> Iso3 {
        match self.kind {
            Kind::Revolute | Kind::Continuous => Iso3::from_rotation(DQuat::from_axis_angle(self.axis, v)),
            Kind::Prismatic => Iso3::from_translation(self.axis * v),
            Kind::Fixed | Kind::Floating | Kind::Planar => Iso3::IDENTITY,
        }
    }
}

struct Reader<'a, 'input> {
    doc: &'a roxmltree::Document<'input>,
    source: &'a str,
    dir: Option<&'a Path>,
    options: &'a UrdfOptions,
    notes: Vec<String>,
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

fn list(names: &[&str]) -> String {
    names.iter().map(|n| format!("`{n}`")).collect::<Vec<_>>().join(", ")
}

impl<'input> Reader<'_, 'input> {
    fn line(&self, n: roxmltree::Node) -> usize {
        self.doc.text_pos_at(n.range().start).row as usize
    }

    fn at(&self, n: roxmltree::Node) -> Location {
        Location::file(self.source).at_line(self.line(n))
    }

    fn attr<'n>(&self, n: roxmltree::Node<'n, 'input>, a: &str, what: &str) -> Result<&'n str> {
        n.attribute(a)
            .ok_or_else(|| Error::parse(self.at(n).with_field(what), format!("missing attribute `{a}`")))
    }

    /// A positive finite number attribute.
    fn positive(&self, n: roxmltree::Node, a: &str, field: &str) -> Result<f64> {
        let s = self.attr(n, a, field)?;
        s.trim().parse::<f64>().ok().filter(|v| v.is_finite() && *v > 0.0).ok_or_else(|| {
            Error::parse(self.at(n).with_field(field), format!("`{s}` is not a positive number"))
        })
    }

    fn origin(&self, parent: roxmltree::Node, field: &str) -> Result<Iso3> {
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

    fn joint(&self, n: roxmltree::Node) -> Result<RawJoint> {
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

    fn read(mut self) -> Result<UrdfModel> {
        let source = self.source;
        let file = || Location::file(source);
        let robot = self.doc.root_element();
        if robot.tag_name().name() != "robot" {
            return Err(Error::parse(file(), "the root element is not <robot>"));
        }
        let robot_name = robot.attribute("name").unwrap_or_default().to_string();
        // Links, in file order.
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
        // Joints, in file order.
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
        // Locks name existing, independent joints, within their limits.
        for (name, &v) in &self.options.lock_joints {
            let Some(&i) = joint_index.get(name) else {
                let movable: Vec<&str> =
                    joints.iter().filter(|j| j.kind != Kind::Fixed).map(|j| j.name.as_str()).collect();
                return Err(Error::parse(
                    file().with_field("lock_joints"),
                    format!("no joint named `{name}` to lock (the movable joints: {})", list(&movable)),
                ));
            };
            let j = &joints[i];
            let loc = Location::file(source).at_line(j.line).with_field("lock_joints");
            if !v.is_finite() {
                return Err(Error::parse(loc, format!("joint `{name}`: the lock value {v} is not finite")));
            }
            if !matches!(j.kind, Kind::Revolute | Kind::Continuous | Kind::Prismatic) {
                return Err(Error::parse(
                    loc,
                    format!(
                        "joint `{name}` is {}: only revolute, continuous and prismatic joints can be locked",
                        j.kind.name()
                    ),
                ));
            }
            if let Some(m) = &j.mimic {
                return Err(Error::parse(
                    loc,
                    format!("joint `{name}` mimics `{}`: lock `{}` instead", m.joint, m.joint),
                ));
            }
            if let (Kind::Revolute | Kind::Prismatic, Some([lo, hi])) = (j.kind, j.limits)
                && !(lo - 1e-12..=hi + 1e-12).contains(&v)
            {
                return Err(Error::parse(
                    loc,
                    format!("joint `{name}`: the lock value {v} is outside its limits [{lo}, {hi}]"),
                ));
            }
        }
        let locked = |j: &RawJoint| self.options.lock_joints.get(&j.name).copied();
        let path_to_root = |tip: &str| -> Vec<usize> {
            let mut out = Vec::new();
            let mut seen = vec![false; joints.len()];
            let mut link = tip;
            while let Some(&i) = by_child.get(link) {
                if std::mem::replace(&mut seen[i], true) {
                    break; // a cycle: its links are reached from no root, reported below
                }
                out.push(i);
                link = joints[i].parent.as_str();
            }
            out.reverse();
            out
        };

        // The tip link.
        let tip_link = match &self.options.tip_link {
            Some(t) => {
                if !link_index.contains_key(t.as_str()) {
                    return Err(Error::parse(file().with_field("tip_link"), format!("no link named `{t}`")));
                }
                self.notes.push(format!("tip link `{t}` (as asked)"));
                t.clone()
            }
            None => {
                let found: Vec<&str> =
                    ["tool0", "flange"].into_iter().filter(|c| link_index.contains_key(c)).collect();
                if let Some(t) = found.first() {
                    self.notes.push(format!("tip link `{t}` (the first of tool0, flange found)"));
                    t.to_string()
                } else {
                    // Links reached through revolute and fixed joints only, six or more of
                    // them revolute and not mimic; the deepest of them (no such child).
                    let arm_like = |l: &str| {
                        let p = path_to_root(l);
                        p.iter().all(|&i| joints[i].kind.rotates() || joints[i].kind == Kind::Fixed)
                            && p.iter()
                                .filter(|&&i| joints[i].kind.rotates() && joints[i].mimic.is_none())
                                .count()
                                >= 6
                    };
                    let candidates: Vec<&str> = link_names
                        .iter()
                        .copied()
                        .filter(|l| arm_like(l))
                        .filter(|l| !joints.iter().any(|j| j.parent == *l && arm_like(&j.child)))
                        .collect();
                    match candidates.as_slice() {
                        [one] => {
                            self.notes.push(format!(
                                "tip link `{one}` (no tool0 or flange: the deepest link reached through revolute joints)"
                            ));
                            one.to_string()
                        }
                        [] => {
                            return Err(Error::parse(
                                file(),
                                "no link is reached through six revolute joints (and there is no `tool0` or `flange`)",
                            ));
                        }
                        many => {
                            return Err(Error::parse(
                                file().with_field("tip_link"),
                                format!("several possible tip links ({}); name one", list(many)),
                            ));
                        }
                    }
                }
            }
        };

        // The chain, root first.
        let path = path_to_root(&tip_link);
        let root_link = path.first().map(|&i| joints[i].parent.clone()).unwrap_or_else(|| tip_link.clone());
        let mut chain_joints: Vec<(usize, Iso3)> = Vec::new(); // (joint, origin with the folded part)
        let mut locked_on_chain = Vec::new();
        let mut pending = Iso3::IDENTITY;
        for &i in &path {
            let j = &joints[i];
            let loc = Location::file(source).at_line(j.line);
            if let Some(m) = &j.mimic {
                return Err(Error::parse(
                    Location::file(source).at_line(m.line).with_field("mimic"),
                    format!(
                        "joint `{}` on the arm's chain mimics `{}`: coupled joints on the chain (parallelogram \
                         linkages) are not supported; reachplan's arms have six or seven independent joints",
                        j.name, m.joint
                    ),
                ));
            }
            match j.kind {
                Kind::Fixed => pending = pending * j.origin,
                Kind::Revolute | Kind::Continuous => {
                    if let Some(v) = locked(j) {
                        pending = pending * j.origin * j.motion(v);
                        locked_on_chain.push((j.name.clone(), v));
                    } else {
                        chain_joints.push((i, pending * j.origin));
                        pending = Iso3::IDENTITY;
                    }
                }
                other => {
                    return Err(Error::parse(
                        loc.with_field("type"),
                        format!(
                            "joint `{}` is of type `{}`; only revolute arms are supported",
                            j.name,
                            other.name()
                        ),
                    ));
                }
            }
        }
        let names: Vec<&str> = chain_joints.iter().map(|&(i, _)| joints[i].name.as_str()).collect();
        match chain_joints.len() {
            6 | MAX_JOINTS => {}
            n if n > MAX_JOINTS => {
                // The example: the joint nearest the middle whose range holds 0.
                let mut order: Vec<usize> = (0..n).collect();
                order.sort_by_key(|&k| (k.abs_diff(n / 2), k));
                let holds_zero = |k: &usize| {
                    let j = &joints[chain_joints[*k].0];
                    j.kind == Kind::Continuous || j.limits.is_some_and(|[lo, hi]| lo <= 0.0 && 0.0 <= hi)
                };
                let example = names[order.iter().copied().find(holds_zero).unwrap_or(n / 2)];
                return Err(Error::parse(
                    file(),
                    format!(
                        "the chain from `{root_link}` to `{tip_link}` has {n} independent revolute joints ({}); \
                         reachplan plans with 6 or {MAX_JOINTS}: lock {} of them at a value, e.g. \
                         `arm.lock_joints_deg = {{ {example} = 0.0 }}` in the robot file (degrees; \
                         `UrdfOptions::lock_joints` in radians)",
                        list(&names),
                        n - MAX_JOINTS
                    ),
                ));
            }
            n => {
                return Err(Error::parse(
                    file(),
                    format!(
                        "the chain from `{root_link}` to `{tip_link}` has {n} independent revolute joints{}; 6 or {MAX_JOINTS} are needed",
                        if n == 0 { String::new() } else { format!(" ({})", list(&names)) }
                    ),
                ));
            }
        }
        let mut out = Vec::new();
        for &(i, origin) in &chain_joints {
            let j = &joints[i];
            let loc = Location::file(source).at_line(j.line);
            let limits = match (j.kind, j.limits) {
                (Kind::Continuous, _) => [-2.0 * std::f64::consts::PI, 2.0 * std::f64::consts::PI],
                (_, Some(l)) => l,
                _ => {
                    return Err(Error::parse(
                        loc.with_field("limit"),
                        format!("revolute joint `{}` has no lower/upper limit", j.name),
                    ));
                }
            };
            if self.options.velocity_required && j.velocity.is_none() {
                return Err(Error::parse(
                    Location::file(source)
                        .at_line(j.limit_line.unwrap_or(j.line))
                        .with_field("limit.velocity"),
                    format!(
                        "joint `{}` gives no velocity in its <limit>: add it there, or give the arm's \
                         velocity limits (`arm.velocity_limits_deg_s` in the robot file)",
                        j.name
                    ),
                ));
            }
            out.push(Joint { name: j.name.clone(), origin, axis: j.axis, limits, velocity: j.velocity });
        }
        let chain = SerialChain { joints: out, tip: pending, root_link: root_link.clone(), tip_link };
        for (name, v) in &locked_on_chain {
            self.notes.push(format!(
                "joint `{name}` locked at {:.6}° ({v} rad): folded into a fixed transform",
                v.to_degrees()
            ));
        }

        // Every link's frame: walk the tree down from the chain's root.
        let independent: HashMap<usize, usize> =
            chain_joints.iter().enumerate().map(|(k, &(i, _))| (i, k + 1)).collect();
        let mut children: HashMap<&str, Vec<usize>> = HashMap::new();
        for (i, j) in joints.iter().enumerate() {
            children.entry(j.parent.as_str()).or_default().push(i);
        }
        let mut placed: HashMap<String, (usize, Iso3)> = HashMap::new();
        placed.insert(root_link.clone(), (0, Iso3::IDENTITY));
        let mut queue = VecDeque::from([root_link.clone()]);
        while let Some(link) = queue.pop_front() {
            let (frame, pose) = placed[&link];
            for &i in children.get(link.as_str()).map(Vec::as_slice).unwrap_or(&[]) {
                let j = &joints[i];
                let at = match independent.get(&i) {
                    Some(&k) => (k, Iso3::IDENTITY),
                    None => (
                        frame,
                        pose * j.origin * j.motion(self.value(&joints, &joint_index, i, &independent)?),
                    ),
                };
                if placed.insert(j.child.clone(), at).is_none() {
                    queue.push_back(j.child.clone());
                }
            }
        }
        let links: Vec<UrdfLink> = link_names
            .iter()
            .filter_map(|l| {
                placed.get(*l).map(|&(frame, pose)| UrdfLink { name: l.to_string(), frame, pose })
            })
            .collect();

        let mut collisions = Vec::new();
        if self.options.collisions {
            let mut packages: HashMap<String, PathBuf> = HashMap::new();
            for (n, name) in link_nodes.iter().zip(&link_names) {
                let elements: Vec<roxmltree::Node> =
                    n.children().filter(|c| c.has_tag_name("collision")).collect();
                let Some(&(frame, pose)) = placed.get(*name) else {
                    if !elements.is_empty() {
                        self.notes.push(format!(
                            "link `{name}` is not connected to the chain's root `{root_link}`: its <collision> is left out"
                        ));
                    }
                    continue;
                };
                for c in elements {
                    let origin = pose * self.origin(c, "collision.origin")?;
                    let geometry = self.geometry(c, name, &mut packages)?;
                    collisions.push(UrdfCollision { link: name.to_string(), frame, origin, geometry });
                }
            }
            if collisions.is_empty() {
                self.notes.push(
                    "the URDF has no <collision> elements: every link's shape falls back to a capsule".into(),
                );
            }
            // Frames with no shape are noted where the stand-in capsules are made
            // (`RobotGeometry::from_shapes`).
        }
        Ok(UrdfModel {
            name: robot_name,
            source: source.to_string(),
            chain,
            links,
            collisions,
            locked: locked_on_chain,
            notes: self.notes,
        })
    }

    /// The value an off-chain joint is placed at: its lock, its mimic value, else 0 (noted).
    fn value(
        &mut self,
        joints: &[RawJoint],
        index: &HashMap<String, usize>,
        i: usize,
        independent: &HashMap<usize, usize>,
    ) -> Result<f64> {
        let mut factor = 1.0;
        let mut sum = 0.0;
        let mut k = i;
        let mut how = Vec::new();
        for _ in 0..=joints.len() {
            let j = &joints[k];
            if j.kind == Kind::Fixed {
                return Ok(0.0);
            }
            if let Some(v) = self.options.lock_joints.get(&j.name) {
                let v = factor * v + sum;
                if k != i {
                    self.notes.push(format!("joint `{}` {}: placed at {v}", joints[i].name, how.join(", ")));
                }
                return Ok(v);
            }
            match &j.mimic {
                Some(m) => {
                    how.push(format!("mimics `{}` (× {} + {})", m.joint, m.multiplier, m.offset));
                    sum += factor * m.offset;
                    factor *= m.multiplier;
                    k = index[&m.joint];
                }
                None => {
                    let why = if independent.contains_key(&k) {
                        format!("`{}` is an arm joint, which its shapes do not follow: taken as 0", j.name)
                    } else {
                        format!(
                            "`{}` is not on the arm's chain: taken as 0 (lock it to choose a value)",
                            j.name
                        )
                    };
                    if k == i {
                        self.notes.push(format!("{} joint {why}", j.kind.name()));
                    } else {
                        self.notes.push(format!(
                            "joint `{}` {}; {why}; placed at {sum}",
                            joints[i].name,
                            how.join(", ")
                        ));
                    }
                    return Ok(sum);
                }
            }
        }
        Err(Error::parse(
            Location::file(self.source).at_line(joints[i].line).with_field("mimic"),
            format!("joint `{}`: its mimic joints form a cycle", joints[i].name),
        ))
    }

    fn geometry(
        &self,
        c: roxmltree::Node,
        link: &str,
        packages: &mut HashMap<String, PathBuf>,
    ) -> Result<UrdfGeometry> {
        let loc = self.at(c);
        let g = c.children().find(|n| n.has_tag_name("geometry")).ok_or_else(|| {
            Error::parse(
                loc.clone().with_field("collision"),
                format!("link `{link}`: a <collision> has no <geometry>"),
            )
        })?;
        let shape = g.children().find(|n| n.is_element()).ok_or_else(|| {
            Error::parse(self.at(g).with_field("geometry"), format!("link `{link}`: an empty <geometry>"))
        })?;
        match shape.tag_name().name() {
            "box" => {
                let s = self.attr(shape, "size", "box.size")?;
                let size = parse_floats::<3>(s, &self.at(shape).with_field("box.size"))?;
                if size.iter().any(|v| *v <= 0.0) {
                    return Err(Error::parse(
                        self.at(shape).with_field("box.size"),
                        format!("link `{link}`: box edges must be positive, found `{s}`"),
                    ));
                }
                Ok(UrdfGeometry::Box { size: DVec3::from_array(size) })
            }
            "cylinder" => Ok(UrdfGeometry::Cylinder {
                radius: self.positive(shape, "radius", "cylinder.radius")?,
                length: self.positive(shape, "length", "cylinder.length")?,
            }),
            "sphere" => Ok(UrdfGeometry::Sphere { radius: self.positive(shape, "radius", "sphere.radius")? }),
            "mesh" => self.mesh(shape, link, packages),
            other => Err(Error::parse(
                self.at(shape).with_field("geometry"),
                format!("link `{link}`: unknown geometry <{other}> (box, cylinder, sphere and mesh are)"),
            )),
        }
    }

    fn mesh(
        &self,
        m: roxmltree::Node,
        link: &str,
        packages: &mut HashMap<String, PathBuf>,
    ) -> Result<UrdfGeometry> {
        let loc = self.at(m).with_field("mesh.filename");
        let filename = self.attr(m, "filename", "mesh.filename")?;
        let scale = match m.attribute("scale") {
            Some(s) => {
                let l = self.at(m).with_field("mesh.scale");
                let v = DVec3::from_array(parse_floats::<3>(s, &l)?);
                if v.min_element().abs() == 0.0 || v.abs().min_element() == 0.0 {
                    return Err(Error::parse(l, format!("link `{link}`: a zero scale `{s}`")));
                }
                v
            }
            None => DVec3::ONE,
        };
        let ext = Path::new(filename).extension().map(|e| e.to_string_lossy().to_ascii_lowercase());
        if let Some(ext) = ext.as_deref().filter(|e| *e != "stl") {
            let format = match ext {
                "dae" => "COLLADA (.dae)".to_string(),
                "obj" => "Wavefront OBJ (.obj)".to_string(),
                "ply" => "PLY (.ply)".to_string(),
                "glb" | "gltf" => format!("glTF (.{ext})"),
                "3ds" | "fbx" | "blend" | "step" | "stp" | "iges" | "igs" => format!(".{ext}"),
                other => format!("of the unknown format `.{other}`"),
            };
            return Err(Error::parse(
                loc,
                format!(
                    "link `{link}`: the collision mesh `{filename}` is {format}; reachplan reads STL only: \
                     convert it to STL (e.g. with MeshLab or Blender) and point `filename` at the .stl"
                ),
            ));
        }
        let path = self.resolve(filename, link, &loc, packages)?;
        if !path.is_file() {
            return Err(Error::parse(
                loc,
                format!(
                    "link `{link}`: the collision mesh `{filename}` is `{}`, which is not a file",
                    path.display()
                ),
            ));
        }
        let bytes = crate::io::read_bytes(&path)?;
        let mesh_source = path.display().to_string();
        let tris = crate::io::stl::read_triangles(&bytes, &mesh_source).map_err(|e| match e {
            Error::Parse { location, message } => Error::Parse {
                location,
                message: format!("{message} (the collision mesh of link `{link}`, {})", self.at(m)),
            },
            other => other,
        })?;
        // Each vertex once (an STL repeats it in every triangle around it): a third of the
        // points for quickhull.
        let mut seen = HashSet::new();
        let points: Vec<DVec3> = tris
            .iter()
            .flatten()
            .filter(|p| seen.insert([p.x.to_bits(), p.y.to_bits(), p.z.to_bits()]))
            .map(|p| *p * scale)
            .collect();
        if points.iter().any(|p| !p.is_finite()) {
            return Err(Error::parse(
                self.at(m).with_field("mesh.scale"),
                format!("link `{link}`: `{mesh_source}` scaled by {scale} has points beyond the f64 range"),
            ));
        }
        let hull = match parry3d_f64::transformation::try_convex_hull(&points) {
            Ok((vertices, _)) if !vertices.is_empty() => vertices,
            _ => {
                return Err(Error::parse(
                    loc,
                    format!(
                        "link `{link}`: the collision mesh `{mesh_source}` has no convex hull (all its points on a line?)"
                    ),
                ));
            }
        };
        Ok(UrdfGeometry::Mesh { file: path, hull })
    }

    /// The file a mesh `filename` names.
    fn resolve(
        &self,
        filename: &str,
        link: &str,
        loc: &Location,
        packages: &mut HashMap<String, PathBuf>,
    ) -> Result<PathBuf> {
        if let Some(rest) = filename.strip_prefix("package://") {
            let (pkg, rel) = rest.split_once('/').unwrap_or((rest, ""));
            if pkg.is_empty() {
                return Err(Error::parse(
                    loc.clone(),
                    format!("link `{link}`: `{filename}` names no package"),
                ));
            }
            if let Some(dir) = packages.get(pkg) {
                return Ok(dir.join(rel));
            }
            let dir = self.find_package(pkg).map_err(|searched| {
                Error::parse(
                    loc.clone(),
                    format!(
                        "link `{link}`: cannot find the package `{pkg}` of `{filename}`; searched {searched}; \
                         add the folder that holds `{pkg}` to the package path (`package_path`, `--package-path`) \
                         or to ROS_PACKAGE_PATH"
                    ),
                )
            })?;
            packages.insert(pkg.to_string(), dir.clone());
            return Ok(dir.join(rel));
        }
        if let Some(rest) = filename.strip_prefix("file://") {
            return Ok(PathBuf::from(rest));
        }
        if let Some((scheme, _)) = filename.split_once("://") {
            return Err(Error::parse(
                loc.clone(),
                format!(
                    "link `{link}`: `{filename}`: `{scheme}://` is not read (package://, file:// and paths are)"
                ),
            ));
        }
        let p = Path::new(filename);
        Ok(if p.is_absolute() { p.to_path_buf() } else { self.dir.unwrap_or(Path::new(".")).join(p) })
    }

    /// The folder of package `pkg`, or a description of where it was looked for.
    fn find_package(&self, pkg: &str) -> std::result::Result<PathBuf, String> {
        let mut searched = Vec::new();
        let given: Vec<PathBuf> = self.options.package_path.clone();
        let env: Vec<PathBuf> = match (self.options.ros_package_path, std::env::var_os("ROS_PACKAGE_PATH")) {
            (true, Some(v)) => std::env::split_paths(&v).filter(|p| !p.as_os_str().is_empty()).collect(),
            _ => Vec::new(),
        };
        for (what, entries) in [("the package path", &given), ("ROS_PACKAGE_PATH", &env)] {
            for e in entries {
                if let Some(p) = package_in(e, pkg, SEARCH_DEPTH) {
                    return Ok(p);
                }
            }
            searched.push(if entries.is_empty() {
                format!("{what} (empty)")
            } else {
                format!(
                    "{what} ({})",
                    entries.iter().map(|p| format!("`{}`", p.display())).collect::<Vec<_>>().join(", ")
                )
            });
        }
        let ancestors: Vec<PathBuf> = match self.dir {
            Some(d) => {
                let d = d.canonicalize().unwrap_or_else(|_| d.to_path_buf());
                d.ancestors().map(Path::to_path_buf).collect()
            }
            None => Vec::new(),
        };
        for a in &ancestors {
            // The URDF's own package, or a sibling package beside one of its folders.
            if let Some(p) = package_in(a, pkg, 0) {
                return Ok(p);
            }
        }
        searched.push(match self.dir {
            Some(d) => format!("the folders above the URDF (`{}` and up)", d.display()),
            None => "no folders above the URDF (it was read from text)".to_string(),
        });
        Err(searched.join(", "))
    }
}

/// How many folders below a package-path entry a package is looked for.
const SEARCH_DEPTH: usize = 4;
/// At most this many folders are read below one entry.
const SEARCH_FOLDERS: usize = 20_000;

/// The name in `dir/package.xml`, if there is one.
fn package_name(dir: &Path) -> Option<String> {
    let text = std::fs::read_to_string(dir.join("package.xml")).ok()?;
    let doc = roxmltree::Document::parse(&text).ok()?;
    let name = doc.root_element().children().find(|n| n.has_tag_name("name"))?;
    Some(name.text()?.trim().to_string())
}

fn is_package(dir: &Path, pkg: &str) -> bool {
    dir.is_dir()
        && match package_name(dir) {
            Some(name) => name == pkg,
            None => dir.file_name().is_some_and(|n| n == pkg),
        }
}

/// Package `pkg` at `entry`: the entry itself, `entry/pkg`, or a folder up to `depth` levels
/// below holding a package.xml that names it (breadth first, folders in name order).
fn package_in(entry: &Path, pkg: &str, depth: usize) -> Option<PathBuf> {
    if is_package(entry, pkg) {
        return Some(entry.to_path_buf());
    }
    let direct = entry.join(pkg);
    if direct.is_dir() {
        return Some(direct);
    }
    let mut queue = VecDeque::from([(entry.to_path_buf(), 0usize)]);
    let mut visited = 0;
    let mut seen = HashSet::new();
    while let Some((dir, d)) = queue.pop_front() {
        if d >= depth || visited >= SEARCH_FOLDERS {
            continue;
        }
        visited += 1;
        let Ok(read) = std::fs::read_dir(&dir) else { continue };
        let mut subs: Vec<PathBuf> = read
            .filter_map(|e| e.ok())
            .filter(|e| e.file_type().is_ok_and(|t| t.is_dir()))
            .map(|e| e.path())
            .filter(|p| !p.file_name().is_some_and(|n| n.to_string_lossy().starts_with('.')))
            .collect();
        subs.sort();
        for s in subs {
            if !seen.insert(s.clone()) {
                continue;
            }
            if package_name(&s).as_deref() == Some(pkg) {
                return Some(s);
            }
            queue.push_back((s, d + 1));
        }
    }
    None
}
