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
//!
//! The files: `parse` (the XML: attributes, origins, joints, the link tree, xacro refused),
//! `chain` (the tip link, the arm's chain with fixed, locked and mimic joints folded or refused,
//! every link's frame), `limits` (the chain's joints with their limits) and `meshes` (the
//! `<collision>` elements, `package://` resolution, STL meshes); this one holds the model's types
//! and the reading in order. `chain`, `limits` and `meshes` use `parse`.

mod chain;
mod limits;
mod meshes;
mod parse;

use glam::DVec3;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::error::{Error, Location, Result};
use crate::robot::chain::SerialChain;
use crate::robot::transform::Iso3;
use parse::{refuse_xacro_name, refuse_xacro_text};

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
        /// The `filename` attribute as written.
        filename: String,
        /// The `scale` attribute (ones when absent).
        scale: DVec3,
        /// The mesh file it was read from.
        file: PathBuf,
        /// Its triangles, scaled.
        triangles: std::sync::Arc<Vec<[DVec3; 3]>>,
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

struct Reader<'a, 'input> {
    doc: &'a roxmltree::Document<'input>,
    source: &'a str,
    dir: Option<&'a Path>,
    options: &'a UrdfOptions,
    notes: Vec<String>,
}

impl<'input> Reader<'_, 'input> {
    /// The whole model, read in order: the link tree, the locks, the tip link, the chain and its
    /// limits, every link's frame, the collision elements.
    fn read(mut self) -> Result<UrdfModel> {
        let source = self.source;
        let doc = self.doc;
        let robot = doc.root_element();
        if robot.tag_name().name() != "robot" {
            return Err(Error::parse(Location::file(source), "the root element is not <robot>"));
        }
        let robot_name = robot.attribute("name").unwrap_or_default().to_string();
        let tree = self.tree(robot)?;
        self.check_locks(&tree)?;
        let tip_link = self.tip_link(&tree)?;
        let path = self.chain_path(&tree, &tip_link)?;
        self.check_joint_count(&tree, &path, &tip_link)?;
        let joints = self.chain_joints(&tree, &path)?;
        let chain = SerialChain { joints, tip: path.tip, root_link: path.root_link.clone(), tip_link };
        for (name, v) in &path.locked {
            self.notes.push(format!(
                "joint `{name}` locked at {:.6}° ({v} rad): folded into a fixed transform",
                v.to_degrees()
            ));
        }
        let placed = self.link_frames(&tree, &path)?;
        let links: Vec<UrdfLink> = tree
            .link_names
            .iter()
            .filter_map(|l| {
                placed.get(*l).map(|&(frame, pose)| UrdfLink { name: l.to_string(), frame, pose })
            })
            .collect();
        let collisions = if self.options.collisions {
            self.collisions(&tree, &placed, &path.root_link)?
        } else {
            Vec::new()
        };
        Ok(UrdfModel {
            name: robot_name,
            source: source.to_string(),
            chain,
            links,
            collisions,
            locked: path.locked,
            notes: self.notes,
        })
    }
}
