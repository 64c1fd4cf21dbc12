//! Check 5: the robot's bodies clear of the scene, of the base and of each other, by the
//! verifier's own geometry.
//!
//! - **Bodies**: the `<collision>` elements of the plan's `robot.urdf` — boxes, cylinders,
//!   spheres, and meshes read here from their STL files (binary or ASCII; `package://` found on
//!   the package path given, `file://` and paths as they are) as the triangles themselves, not a
//!   hull — placed by this module's forward kinematics of the URDF's whole tree (fixed, revolute
//!   and continuous joints; the joints' values from `joints` by `robot.joint_names`) under the
//!   base pose. Not reachplan's collision model (capsules, hulls simplified, its own frames): the
//!   only thing shared is parry's distance between two shapes.
//! - **Rigid groups**: links joined by fixed joints move as one, except across the joint whose
//!   child is `robot.frames.root` (the arm bolted on the base: neighbours, not one body).
//! - **Classes and margins** (`metrics.margins`): the arm's and tool's bodies against the scene's
//!   boxes and workpiece (`scene_m`); the base's bodies against them (`base_m`); bodies of two
//!   groups that are neither the same nor neighbours (one joint apart) against each other
//!   (`self_m`), except pairs of the arm's own bodies already closer than the self margin at the
//!   first sample (the home, which the planner keeps clear of every pair it checks: such a pair
//!   is one it leaves out as touching by construction; they are counted). A tool body (named
//!   `tool:…` or `bit:…`) is checked against every arm body but its own link's and its
//!   neighbour's, whatever the home: a tool touching the arm is the tool in the arm's way.
//!   The floor is not a body here (the planner's scene class holds it). During a visit's cycle the bit (the
//!   `<collision>` named `bit:…`) is not tested against the workpiece: check 1 follows its tip
//!   into the hole.
//! - **Bounds**: at every sample each class's clearance ≥ its margin − [`TOL_M`]; at the sub-steps
//!   between samples ≥ `metrics.min_clearance_between_samples` (what the plan promises there)
//!   − [`TOL_M`], and > 0. Distances beyond [`CUTOFF_M`] are not computed (their boxes apart);
//!   a mesh is measured by its hull first, and by its triangles when the hull comes within
//!   [`REFINE_M`] of the bound (the clearances reported are then exact near the bounds and lower
//!   bounds elsewhere).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use parry3d_f64::math::Pose;
use parry3d_f64::shape::SharedShape;
use rayon::prelude::*;
use reachplan::glam::{DAffine3, DMat3, DQuat, DVec3};
use serde_json::Value;

use super::checks::{Check, Sample, Violation, lerp, samples};
use super::kinematics::{child_el as child, triple, xyz_rpy};

/// Slack on every bound, m.
pub const TOL_M: f64 = 1e-6;

/// Pairs whose bounding boxes are farther apart than this are not measured, m.
pub const CUTOFF_M: f64 = 0.1;

/// A mesh's exact distance is measured when its hull's is within this of the bound (else the
/// hull's, a lower bound, stands for it), m.
pub const REFINE_M: f64 = 0.005;

/// One collision element: its link, name, pose in the link and shape.
pub struct Body {
    pub link: usize,
    pub name: String,
    pub origin: DAffine3,
    pub shape: SharedShape,
    /// A mesh's convex hull: a lower bound on its distances, measured first.
    pub hull: Option<SharedShape>,
}

impl Body {
    fn sh(&self) -> Sh<'_> {
        (&self.shape, self.hull.as_ref())
    }

    fn is_bit(&self) -> bool {
        self.name.starts_with("bit:")
    }

    fn is_tool(&self) -> bool {
        self.is_bit() || self.name.starts_with("tool:")
    }
}

/// A joint of the URDF tree.
struct TreeJoint {
    name: String,
    kind: String,
    parent: usize,
    child: usize,
    origin: DAffine3,
    axis: DVec3,
}

/// The robot of a URDF as bodies on a tree of links.
pub struct Bodies {
    pub links: Vec<String>,
    joints: Vec<TreeJoint>,
    pub bodies: Vec<Body>,
    /// Rigid group of each link.
    group: Vec<usize>,
    /// Group pairs one joint apart.
    neighbours: Vec<(usize, usize)>,
    /// The base's group.
    base_group: usize,
    /// Joints in an order where every parent comes first.
    order: Vec<usize>,
}

fn origin_of(n: roxmltree::Node) -> Result<DAffine3, String> {
    Ok(match child(n, "origin") {
        Some(o) => xyz_rpy(triple(o.attribute("xyz"), [0.0; 3])?, triple(o.attribute("rpy"), [0.0; 3])?),
        None => DAffine3::IDENTITY,
    })
}

/// Triangles of an STL file, binary or ASCII.
pub fn read_stl(bytes: &[u8]) -> Result<Vec<[DVec3; 3]>, String> {
    let f32_at = |i: usize| f32::from_le_bytes(bytes[i..i + 4].try_into().unwrap()) as f64;
    if bytes.len() >= 84 {
        let n = u32::from_le_bytes(bytes[80..84].try_into().unwrap()) as usize;
        if bytes.len() == 84 + 50 * n {
            return Ok((0..n)
                .map(|t| {
                    let at = 84 + 50 * t + 12;
                    std::array::from_fn(|k| {
                        let p = at + 12 * k;
                        DVec3::new(f32_at(p), f32_at(p + 4), f32_at(p + 8))
                    })
                })
                .collect());
        }
    }
    let text = std::str::from_utf8(bytes).map_err(|_| "neither binary STL nor text".to_string())?;
    let mut points = Vec::new();
    for line in text.lines() {
        let mut w = line.split_whitespace();
        if w.next() == Some("vertex") {
            let v: Vec<f64> =
                w.map(str::parse).collect::<Result<_, _>>().map_err(|e| format!("`{line}`: {e}"))?;
            points.push(DVec3::new(v[0], v[1], v[2]));
        }
    }
    if points.is_empty() || points.len() % 3 != 0 {
        return Err(format!("an ASCII STL of {} vertices", points.len()));
    }
    Ok(points.chunks(3).map(|c| [c[0], c[1], c[2]]).collect())
}

/// The folder of package `pkg`: an entry named so or holding it up to three folders down (a
/// folder named `pkg` or whose `package.xml` names it).
fn find_package(packages: &[PathBuf], pkg: &str) -> Option<PathBuf> {
    fn names(dir: &Path, pkg: &str) -> bool {
        let xml = std::fs::read_to_string(dir.join("package.xml")).unwrap_or_default();
        dir.file_name().is_some_and(|n| n == pkg) || xml.contains(&format!("<name>{pkg}</name>"))
    }
    fn walk(dir: &Path, pkg: &str, depth: usize) -> Option<PathBuf> {
        if names(dir, pkg) {
            return Some(dir.to_path_buf());
        }
        if depth == 0 {
            return None;
        }
        let mut subs: Vec<PathBuf> =
            std::fs::read_dir(dir).ok()?.flatten().map(|e| e.path()).filter(|p| p.is_dir()).collect();
        subs.sort();
        subs.iter().find_map(|s| walk(s, pkg, depth - 1))
    }
    packages.iter().find_map(|p| walk(p, pkg, 3))
}

fn mesh_file(uri: &str, packages: &[PathBuf], urdf_dir: Option<&Path>) -> Result<PathBuf, String> {
    if let Some(rest) = uri.strip_prefix("package://") {
        let (pkg, path) = rest.split_once('/').ok_or(format!("`{uri}` names no file"))?;
        let dir = find_package(packages, pkg)
            .ok_or(format!("package `{pkg}` of `{uri}` not on the package path"))?;
        return Ok(dir.join(path));
    }
    if let Some(p) = uri.strip_prefix("file://") {
        return Ok(PathBuf::from(p));
    }
    Ok(urdf_dir.map_or_else(|| PathBuf::from(uri), |d| d.join(uri)))
}

/// A box of half extents `h` as the convex hull of its corners: parry 0.27's `distance` between
/// two `Cuboid`s is its separating-axis gap, not the distance, for boxes turned to each other
/// (0.431 m for a base 0.023 m from the wing's table; measured here, GJK on the hulls gives
/// 0.023 m).
fn box_shape(h: DVec3) -> SharedShape {
    let corners: Vec<DVec3> = (0..8)
        .map(|i| h * DVec3::new([-1.0, 1.0][i & 1], [-1.0, 1.0][(i >> 1) & 1], [-1.0, 1.0][i >> 2]))
        .collect();
    SharedShape::convex_hull(&corners).expect("a box has a hull")
}

/// The shape of a `<geometry>` (parry's cylinder stands along y, URDF's along z: `turn` says
/// what to add to the element's origin).
fn shape_of(
    g: roxmltree::Node,
    packages: &[PathBuf],
    urdf_dir: Option<&Path>,
) -> Result<(SharedShape, DAffine3, Option<SharedShape>), String> {
    let e = g.children().find(|n| n.is_element()).ok_or("an empty <geometry>")?;
    let num = |k: &str| -> Result<f64, String> {
        e.attribute(k)
            .ok_or(format!("<{}> has no {k}", e.tag_name().name()))?
            .parse()
            .map_err(|x| format!("{k}: {x}"))
    };
    let none = DAffine3::IDENTITY;
    Ok(match e.tag_name().name() {
        "box" => {
            let s = triple(e.attribute("size"), [0.0; 3])?;
            (box_shape(DVec3::from_array(s) / 2.0), none, None)
        }
        "sphere" => (SharedShape::ball(num("radius")?), none, None),
        "cylinder" => (
            SharedShape::cylinder(num("length")? / 2.0, num("radius")?),
            DAffine3::from_rotation_x(std::f64::consts::FRAC_PI_2),
            None,
        ),
        "mesh" => {
            let uri = e.attribute("filename").ok_or("<mesh> has no filename")?;
            let scale = DVec3::from_array(triple(e.attribute("scale"), [1.0; 3])?);
            let file = mesh_file(uri, packages, urdf_dir)?;
            let bytes = std::fs::read(&file).map_err(|x| format!("{}: {x}", file.display()))?;
            let tris = read_stl(&bytes).map_err(|x| format!("{}: {x}", file.display()))?;
            let mut vertices = Vec::new();
            let mut index = HashMap::new();
            let mut triangles = Vec::new();
            for t in &tris {
                let ids = t.map(|p| {
                    let key = [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()];
                    *index.entry(key).or_insert_with(|| {
                        vertices.push(p * scale);
                        (vertices.len() - 1) as u32
                    })
                });
                if ids[0] != ids[1] && ids[1] != ids[2] && ids[0] != ids[2] {
                    triangles.push(ids);
                }
            }
            let hull = SharedShape::convex_hull(&vertices);
            let mesh = SharedShape::trimesh(vertices, triangles)
                .map_err(|x| format!("{}: {x:?}", file.display()))?;
            (mesh, none, hull)
        }
        other => return Err(format!("unknown geometry <{other}>")),
    })
}

impl Bodies {
    /// The bodies of `urdf` (meshes found on `packages`, relative ones next to `urdf_dir`), the
    /// base being link `base` and the arm's root link `root`.
    pub fn from_urdf(
        urdf: &str,
        base: &str,
        root: &str,
        packages: &[PathBuf],
        urdf_dir: Option<&Path>,
    ) -> Result<Self, String> {
        let doc = roxmltree::Document::parse(urdf).map_err(|e| e.to_string())?;
        let top = doc.root_element();
        let links: Vec<String> = top
            .children()
            .filter(|n| n.has_tag_name("link"))
            .map(|n| n.attribute("name").unwrap_or("").to_string())
            .collect();
        let index = |name: &str| links.iter().position(|l| l == name).ok_or(format!("no link `{name}`"));
        let mut bodies = Vec::new();
        for (li, l) in top.children().filter(|n| n.has_tag_name("link")).enumerate() {
            for c in l.children().filter(|n| n.has_tag_name("collision")) {
                let g = child(c, "geometry")
                    .ok_or(format!("link `{}`: a <collision> without <geometry>", links[li]))?;
                let (shape, turn, hull) =
                    shape_of(g, packages, urdf_dir).map_err(|e| format!("link `{}`: {e}", links[li]))?;
                let name = c.attribute("name").unwrap_or(&links[li]).to_string();
                bodies.push(Body { link: li, name, origin: origin_of(c)? * turn, shape, hull });
            }
        }
        let mut joints = Vec::new();
        for j in top.children().filter(|n| n.has_tag_name("joint")) {
            let name = j.attribute("name").unwrap_or("").to_string();
            let link_of = |tag: &str| -> Result<usize, String> {
                index(
                    child(j, tag)
                        .and_then(|e| e.attribute("link"))
                        .ok_or(format!("joint `{name}` has no {tag}"))?,
                )
            };
            let axis = DVec3::from_array(triple(
                child(j, "axis").and_then(|a| a.attribute("xyz")),
                [1.0, 0.0, 0.0],
            )?);
            joints.push(TreeJoint {
                kind: j.attribute("type").unwrap_or("").to_string(),
                parent: link_of("parent")?,
                child: link_of("child")?,
                origin: origin_of(j)?,
                axis: if axis.length() > 0.0 { axis.normalize() } else { axis },
                name,
            });
        }
        let (base, root) = (index(base)?, index(root)?);
        // Joints parents first: from the base down.
        let mut order = Vec::new();
        let mut reached = vec![false; links.len()];
        reached[base] = true;
        while order.len() < joints.len() {
            let before = order.len();
            for (k, j) in joints.iter().enumerate() {
                if !order.contains(&k) && reached[j.parent] {
                    reached[j.child] = true;
                    order.push(k);
                }
            }
            if order.len() == before {
                return Err("joints not below the base link".into());
            }
        }
        // Rigid groups: a union of the links joined by fixed joints (not across the mount).
        let mut group: Vec<usize> = (0..links.len()).collect();
        for &k in &order {
            let j = &joints[k];
            if j.kind == "fixed" && j.child != root {
                group[j.child] = group[j.parent];
            }
        }
        let neighbours = joints
            .iter()
            .filter(|j| j.kind != "fixed" || j.child == root)
            .map(|j| (group[j.parent], group[j.child]))
            .collect();
        Ok(Self { base_group: group[base], links, joints, bodies, group, neighbours, order })
    }

    /// Each link's frame in the world for base pose `[x, y, yaw]` and joint values by name.
    pub fn link_poses(&self, base: [f64; 3], values: &HashMap<&str, f64>) -> Vec<DAffine3> {
        let mut pose = vec![DAffine3::IDENTITY; self.links.len()];
        let root = self.joints.get(self.order[0]).map_or(0, |j| j.parent);
        pose[root] = DAffine3::from_mat3_translation(
            DMat3::from_rotation_z(base[2]),
            DVec3::new(base[0], base[1], 0.0),
        );
        for &k in &self.order {
            let j = &self.joints[k];
            let q = if j.kind == "fixed" { 0.0 } else { values.get(j.name.as_str()).copied().unwrap_or(0.0) };
            pose[j.child] =
                pose[j.parent] * j.origin * DAffine3::from_quat(DQuat::from_axis_angle(j.axis, q));
        }
        pose
    }

    fn is_arm(&self, b: &Body) -> bool {
        self.group[b.link] != self.base_group
    }
}

fn to_pose(a: DAffine3) -> Pose {
    Pose::from_parts(a.translation, DQuat::from_mat3(&a.matrix3))
}

/// The scene as the verifier sees it: boxes (min, max corners) and the workpiece's triangles.
pub struct SceneShapes {
    pub shapes: Vec<(String, SharedShape, Pose)>,
    /// Which of them is the workpiece.
    pub workpiece: Option<usize>,
}

impl SceneShapes {
    pub fn new(boxes: &[(String, DVec3, DVec3)], workpiece: Option<(&[DVec3], &[[u32; 3]])>) -> Self {
        let mut shapes: Vec<(String, SharedShape, Pose)> = boxes
            .iter()
            .map(|(n, lo, hi)| {
                let h = 0.5 * (*hi - *lo);
                (n.clone(), box_shape(h), Pose::from_translation(0.5 * (*lo + *hi)))
            })
            .collect();
        let workpiece = workpiece.map(|(v, t)| {
            let mesh = SharedShape::trimesh(v.to_vec(), t.to_vec()).expect("the workpiece is a mesh");
            shapes.push(("workpiece".into(), mesh, Pose::IDENTITY));
            shapes.len() - 1
        });
        Self { shapes, workpiece }
    }
}

/// The smallest clearance found per class, m (`f64::INFINITY` when none within the cutoff), and
/// which pair: (body, scene shape) for the scene and the base, (body, body) within the robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clearances {
    pub scene: f64,
    pub base: f64,
    pub robot: f64,
    pub pairs: [(usize, usize); 3],
}

impl Clearances {
    const FAR: Self = Self {
        scene: f64::INFINITY,
        base: f64::INFINITY,
        robot: f64::INFINITY,
        pairs: [(usize::MAX, usize::MAX); 3],
    };

    fn min(self, o: Self) -> Self {
        let pick = |a: f64, b: f64, k: usize| if b < a { (b, o.pairs[k]) } else { (a, self.pairs[k]) };
        let (scene, p0) = pick(self.scene, o.scene, 0);
        let (base, p1) = pick(self.base, o.base, 1);
        let (robot, p2) = pick(self.robot, o.robot, 2);
        Self { scene, base, robot, pairs: [p0, p1, p2] }
    }

    fn lower(&mut self, class: usize, d: f64, pair: (usize, usize)) {
        let slot = match class {
            0 => &mut self.scene,
            1 => &mut self.base,
            _ => &mut self.robot,
        };
        if d < *slot {
            *slot = d;
            self.pairs[class] = pair;
        }
    }

    /// The pair of class `class` (0 scene, 1 base, 2 self) in words.
    pub fn pair(&self, class: usize, bodies: &Bodies, scene: &SceneShapes) -> String {
        let (i, j) = self.pairs[class];
        let body = |k: usize| {
            bodies.bodies.get(k).map_or("-".to_string(), |b| format!("{} ({})", b.name, bodies.links[b.link]))
        };
        match class {
            2 => format!("{} ↔ {}", body(i), body(j)),
            _ => format!("{} ↔ {}", body(i), scene.shapes.get(j).map_or("-", |s| s.0.as_str())),
        }
    }
}

/// What check 5 found: the violations, the clearances at the samples and between them, and the
/// pairs left out as touching at the home.
pub struct BodyReport {
    pub violations: Vec<Violation>,
    pub at_samples: Clearances,
    pub between: Clearances,
    pub touching_at_home: usize,
    /// The closest pair of each class at the samples, in words (filled by the caller).
    pub closest: Vec<String>,
}

/// A shape and, for a mesh, its hull.
type Sh<'a> = (&'a SharedShape, Option<&'a SharedShape>);

/// The distance of two shapes at their poses; `None` when their boxes are more than
/// [`CUTOFF_M`] apart; the hulls' distance when it is more than [`REFINE_M`] above `bound`.
fn distance(a: (Sh, &Pose), b: (Sh, &Pose), bound: f64) -> Option<f64> {
    let (((sa, ha), pa), ((sb, hb), pb)) = (a, b);
    let (ba, bb) = (sa.compute_aabb(pa), sb.compute_aabb(pb));
    let gap = (ba.mins - bb.maxs).max(bb.mins - ba.maxs).max(DVec3::ZERO).length();
    if gap > CUTOFF_M {
        return None;
    }
    let measure = |x: &SharedShape, y: &SharedShape| {
        parry3d_f64::query::distance(pa, x.as_ref(), pb, y.as_ref()).expect("parry measures the pair")
    };
    if ha.is_some() || hb.is_some() {
        let lower = measure(ha.unwrap_or(sa), hb.unwrap_or(sb));
        if lower > bound + REFINE_M {
            return Some(lower);
        }
    }
    Some(measure(sa, sb))
}

impl Bodies {
    /// The clearances at one configuration, every pair of `pairs` and every body against the
    /// scene; the bit left out of the workpiece test when `drilling`.
    /// `bounds` are the scene's, the base's and the self class's.
    fn clearances(
        &self,
        poses: &[Pose],
        scene: &SceneShapes,
        pairs: &[(usize, usize)],
        drilling: bool,
        bounds: [f64; 3],
    ) -> Clearances {
        let mut c = Clearances::FAR;
        for (i, b) in self.bodies.iter().enumerate() {
            let arm = self.is_arm(b);
            for (k, (_, s, p)) in scene.shapes.iter().enumerate() {
                if drilling && b.is_bit() && Some(k) == scene.workpiece {
                    continue;
                }
                let bound = if arm { bounds[0] } else { bounds[1] };
                if let Some(d) = distance((b.sh(), &poses[i]), ((s, None), p), bound) {
                    c.lower(if arm { 0 } else { 1 }, d, (i, k));
                }
            }
        }
        for &(i, j) in pairs {
            let (a, b) = (&self.bodies[i], &self.bodies[j]);
            if let Some(d) = distance((a.sh(), &poses[i]), (b.sh(), &poses[j]), bounds[2]) {
                c.lower(2, d, (i, j));
            }
        }
        c
    }

    fn body_poses(&self, plan: &Value, s: (&[f64; 3], &[f64])) -> Vec<Pose> {
        let names: Vec<&str> = plan["robot"]["joint_names"]
            .as_array()
            .map_or(Vec::new(), |a| a.iter().filter_map(Value::as_str).collect());
        let values: HashMap<&str, f64> = names.iter().copied().zip(s.1.iter().copied()).collect();
        let links = self.link_poses(*s.0, &values);
        self.bodies.iter().map(|b| to_pose(links[b.link] * b.origin)).collect()
    }

    /// Body pairs of two groups neither the same nor neighbours.
    fn self_pairs(&self) -> Vec<(usize, usize)> {
        let n = self.bodies.len();
        let (g, nb) = (&self.group, &self.neighbours);
        (0..n)
            .flat_map(|i| (i + 1..n).map(move |j| (i, j)))
            .filter(|&(i, j)| {
                let (a, b) = (g[self.bodies[i].link], g[self.bodies[j].link]);
                a != b && !nb.contains(&(a, b)) && !nb.contains(&(b, a))
            })
            .collect()
    }
}

/// Check 5 on a plan (see the module doc).
pub fn check_bodies(plan: &Value, bodies: &Bodies, scene: &SceneShapes, substeps: usize) -> BodyReport {
    let s = samples(plan);
    let margin = |k: &str| plan["metrics"]["margins"][k].as_f64().unwrap_or(0.0);
    let promised = |k: &str| plan["metrics"]["min_clearance_between_samples"][k].as_f64().unwrap_or(0.0);
    let (m_scene, m_self, m_base) = (margin("scene_m"), margin("self_m"), margin("base_m"));
    let (p_scene, p_self, p_base) = (promised("scene_m"), promised("self_m"), promised("base_m"));
    let mut pairs = bodies.self_pairs();
    let all = pairs.len();
    if let Some(first) = s.first() {
        let poses = bodies.body_poses(plan, (&first.base, &first.joints));
        pairs.retain(|&(i, j)| {
            let (a, b) = (&bodies.bodies[i], &bodies.bodies[j]);
            if a.is_tool() || b.is_tool() {
                return true;
            }
            distance((a.sh(), &poses[i]), (b.sh(), &poses[j]), m_self).is_none_or(|d| d >= m_self)
        });
    }
    let touching_at_home = all - pairs.len();
    let drilling = |a: &Sample| a.cycle_visit().is_some();
    let per: Vec<(Clearances, Clearances, Vec<Violation>)> = (0..s.len())
        .into_par_iter()
        .map(|i| {
            let mut out = Vec::new();
            let mut v = |at: f64, what: &str, c: &Clearances, bounds: [f64; 3]| {
                for (class, (d, name)) in
                    [(c.scene, "scene"), (c.base, "base"), (c.robot, "self")].into_iter().enumerate()
                {
                    if d < bounds[class] - TOL_M {
                        out.push(Violation {
                            check: Check::Bodies,
                            sample: i,
                            at,
                            t: s[i].t,
                            amount: bounds[class] - d,
                            detail: format!(
                                "{name}{what} clearance {d:.4} m < {:.4} m: {}",
                                bounds[class],
                                c.pair(class, bodies, scene)
                            ),
                        });
                    }
                }
            };
            let poses = bodies.body_poses(plan, (&s[i].base, &s[i].joints));
            let here = bodies.clearances(&poses, scene, &pairs, drilling(&s[i]), [m_scene, m_base, m_self]);
            v(0.0, "", &here, [m_scene, m_base, m_self]);
            let mut between = Clearances::FAR;
            if i + 1 < s.len() && s[i + 1].t > s[i].t {
                for k in 1..substeps {
                    let f = k as f64 / substeps as f64;
                    let (b, q) = lerp(&s[i], &s[i + 1], f);
                    let poses = bodies.body_poses(plan, (&b, &q));
                    let drill = drilling(&s[i]) || drilling(&s[i + 1]);
                    let c = bodies.clearances(&poses, scene, &pairs, drill, [p_scene, p_base, p_self]);
                    v(f, " (between samples)", &c, [p_scene, p_base, p_self].map(|x| x.max(TOL_M)));
                    between = between.min(c);
                }
            }
            (here, between, out)
        })
        .collect();
    let mut report = BodyReport {
        violations: Vec::new(),
        at_samples: Clearances::FAR,
        between: Clearances::FAR,
        touching_at_home,
        closest: Vec::new(),
    };
    for (a, b, v) in per {
        report.at_samples = report.at_samples.min(a);
        report.between = report.between.min(b);
        report.violations.extend(v);
    }
    report
}

/// The base and root links a plan names (`robot.frames`).
pub fn frames(plan: &Value) -> Result<(String, String), String> {
    let f = &plan["robot"]["frames"];
    let get =
        |k: &str| f[k].as_str().map(str::to_string).ok_or(format!("the plan names no `robot.frames.{k}`"));
    Ok((get("base")?, get("root")?))
}
