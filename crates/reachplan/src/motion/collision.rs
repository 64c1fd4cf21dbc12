//! The collision model: the robot as capsules and a box, the scene as boxes and a triangle mesh.
//!
//! - **Input**: a [`Robot`], a [`Scene`] and [`CollisionParams`]; the robot's shapes are its
//!   own [`Robot::geometry`] (data of the robot description: presets carry theirs, a robot file
//!   may give a `[geometry]` section, the rest is [`RobotGeometry::derived`]; see
//!   [`robot::geometry`](crate::robot::geometry)) or are given ([`CollisionModel::with_geometry`]).
//! - **Output**: a [`CollisionModel`] answering, for a base pose and arm joints, whether any two
//!   bodies overlap ([`CollisionModel::collides`], naming the two [`Body`]s) and whether a
//!   straight joint-space segment stays free ([`CollisionModel::first_collision_on_segment`],
//!   [`CollisionModel::segment_is_free`]).
//! - **Shapes** (robot shapes grow by `margin_m`, except the base box against the scene): arm
//!   link `k` is a capsule from the origin of
//!   joint frame `k − 1` (the arm root for `k = 0`) to the origin of joint frame `k`, the last
//!   one to the tip frame, of radius [`RobotGeometry::link_radii_m`]`[k]`; tool capsules
//!   ([`RobotGeometry::tool`]) ride on the tip frame; the mobile base is a box over its
//!   footprint from the floor to `height_m`; the floor is the plane z = 0; obstacles are boxes;
//!   the workpiece is a parry [`TriMesh`](parry3d_f64::shape::TriMesh) (surface only: a shape
//!   wholly inside a closed mesh is not seen, which the segment check's bound rules out for
//!   motions that start outside).
//! - **Self-collision**: every pair of robot shapes is checked except those within one rigid
//!   group or adjacent in the chain (link `k` and `k + 1`; the last link and every tool capsule;
//!   tool capsules among themselves; the base column and the base) and those that overlap at
//!   the zero configuration (they touch by construction); likewise shapes that touch the floor at
//!   the zero configuration (an arm standing on the floor) are not tested against it; [`CollisionModel::self_pairs`] lists
//!   the pairs checked. For the paper's robot (6 links, 3 drill capsules, the base): of the 45
//!   pairs, 5 link–link, 3 flange–drill and 3 drill–drill neighbours and the column on the base
//!   are excluded, none overlaps at the zero configuration, and 33 are checked.
//! - **Drilling**: the bit may touch the workpiece only at its own hole. Check the pose at the
//!   standoff (tip at `target − standoff · direction`, standoff ≥ margin + bit radius clears a
//!   surface met head-on), or set `tip_exempt_m` to leave that much of the tool's end out of the
//!   workpiece test only (obstacles still see it).
//! - **Swept-distance bound** (segment check): along `q(s) = q0 + s·Δq`, `s ∈ [0, 1]`, an end
//!   point of a capsule's axis moved by joints `J` travels at most `Σ_{j ∈ J} |Δq_j| · R_j`, where
//!   `R_j` bounds its distance from joint `j`'s axis by the sum of the joint offsets from joint
//!   `j` out to it (configuration-independent, by the triangle inequality); every point of the
//!   axis segment, a convex combination of the ends, travels no more than the faster end, so the
//!   capsule stays within that distance (Hausdorff) of where it was. `D` = the largest such sum
//!   over the shapes ([`CollisionModel::swept_bound_m`]). The segment is sampled at
//!   `n = ⌈D / resolution_m⌉` equal steps, both ends included, so between neighbouring samples
//!   no shape moves more than `resolution_m`, and every intermediate pose is within
//!   `resolution_m / 2` of a checked one. With `resolution_m ≤ margin_m` (the default sets both
//!   to 0.01 m) the un-inflated robot keeps ≥ `margin_m / 2` from the scene (and robot–robot
//!   pairs ≥ `2·margin_m − resolution_m`) along a segment whose samples are free.
//! - **Complexity**: one call is one forward kinematics, then a broad phase (axis-aligned boxes
//!   around every shape, the whole robot and every obstacle; a bounding box around the mesh),
//!   closed-form segment–segment distances for self-collision, and parry's GJK (capsule–box) or
//!   BVH (capsule–mesh) for the pairs that survive: median ≈ 1.5 µs a call on the wing scene (the
//!   bench `collision`). A segment costs `n + 1` calls.
//! - **Failure**: [`CollisionModel::new`] refuses non-finite or negative parameters, a robot
//!   whose geometry fails [`RobotGeometry::validate`], and a workpiece mesh with indices
//!   out of range or non-finite vertices ([`Error::InvalidParameter`]). Non-finite joints or base
//!   poses are reported as a contact of [`Body::InvalidInput`] with itself, never a panic.

use glam::DVec3;
use parry3d_f64::math::Pose;
use parry3d_f64::query;
use parry3d_f64::shape::{Capsule, Cuboid, TriMesh as ParryMesh};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
pub use crate::robot::geometry::{FrameCapsule, LINK_NAMES, MAX_TOOL_CAPSULES, RobotGeometry};
use crate::robot::{BasePose, Iso3, Joints, Robot, SerialChain};
use crate::task::Scene;

/// The most samples one segment check takes; a segment needing more is reported as colliding
/// (with [`Body::InvalidInput`]).
pub const MAX_SEGMENT_STEPS: usize = 1_000_000;

const LINKS: usize = 6;
/// Slack of the self-collision broad phase, m.
const SELF_SLACK_M: f64 = 1e-9;
const MAX_SHAPES: usize = LINKS + MAX_TOOL_CAPSULES;

/// Parameters of the collision model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CollisionParams {
    /// Every robot shape grows by this much, m (robot–robot pairs thus keep 2 × apart).
    pub margin_m: f64,
    /// Largest motion of any robot point between two samples of a segment check, m.
    pub resolution_m: f64,
    /// This much of the tool's end (measured back from the tool tip along the last tool
    /// capsule) is left out of the workpiece test, m.
    pub tip_exempt_m: f64,
    /// Whether the base box is checked against obstacles and the workpiece. It is checked
    /// without the margin: the floor stage accepts footprints by exact overlap, and a base pose
    /// it accepted (some sit millimetres from a wall) must not collide here.
    pub base_against_scene: bool,
}

impl Default for CollisionParams {
    fn default() -> Self {
        Self { margin_m: 0.01, resolution_m: 0.01, tip_exempt_m: 0.0, base_against_scene: true }
    }
}

impl CollisionParams {
    /// Checks that every value is finite and in range.
    pub fn validate(&self) -> Result<()> {
        if !(self.margin_m.is_finite() && self.margin_m >= 0.0) {
            return Err(Error::param("margin_m", format!("must be ≥ 0, got {}", self.margin_m)));
        }
        if !(self.resolution_m.is_finite() && self.resolution_m > 0.0) {
            return Err(Error::param("resolution_m", format!("must be > 0, got {}", self.resolution_m)));
        }
        if !(self.tip_exempt_m.is_finite() && self.tip_exempt_m >= 0.0) {
            return Err(Error::param("tip_exempt_m", format!("must be ≥ 0, got {}", self.tip_exempt_m)));
        }
        Ok(())
    }
}

/// A body of the model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Body {
    /// Arm link capsule `0..6` (see [`LINK_NAMES`]).
    Link(u8),
    /// Tool capsule (index into [`RobotGeometry::tool`]).
    Tool(u8),
    /// The mobile base box.
    Base,
    /// The floor, z = 0.
    Floor,
    /// A scene obstacle box (index into [`Scene::obstacles`]).
    Obstacle(u32),
    /// The workpiece mesh.
    Workpiece,
    /// The joints or base pose were not finite, or a segment was too long to check.
    InvalidInput,
}

/// Two bodies that overlap; `a` is a robot body.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Contact {
    /// The robot body.
    pub a: Body,
    /// The other body (robot or scene).
    pub b: Body,
}

/// The first colliding sample of a segment.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SegmentHit {
    /// Where along the segment, in [0, 1].
    pub s: f64,
    /// The joints there.
    pub joints: Joints,
    /// What touches.
    pub contact: Contact,
}

#[derive(Debug, Clone, Copy)]
struct Aabb {
    lo: DVec3,
    hi: DVec3,
}

impl Aabb {
    const EMPTY: Aabb = Aabb { lo: DVec3::splat(f64::INFINITY), hi: DVec3::splat(f64::NEG_INFINITY) };

    #[inline]
    fn of_capsule(a: DVec3, b: DVec3, r: f64) -> Self {
        Aabb { lo: a.min(b) - DVec3::splat(r), hi: a.max(b) + DVec3::splat(r) }
    }

    #[inline]
    fn overlaps(&self, o: &Aabb) -> bool {
        // Non-short-circuit: six comparisons without branches.
        (self.lo.x <= o.hi.x)
            & (self.lo.y <= o.hi.y)
            & (self.lo.z <= o.hi.z)
            & (o.lo.x <= self.hi.x)
            & (o.lo.y <= self.hi.y)
            & (o.lo.z <= self.hi.z)
    }

    fn union(&self, o: &Aabb) -> Aabb {
        Aabb { lo: self.lo.min(o.lo), hi: self.hi.max(o.hi) }
    }
}

#[derive(Debug, Clone)]
struct SceneBox {
    aabb: Aabb,
    pose: Pose,
    shape: Cuboid,
}

#[derive(Debug, Clone)]
struct RobotShape {
    body: Body,
    /// Index of the frame it rides on: 0 = arm root, `k + 1` = joint frame `k`, 7 = tip.
    frames: [usize; 2],
    /// Ends in their frames.
    a: DVec3,
    b: DVec3,
    /// Radius including the margin.
    radius: f64,
    /// Joints that move it (the prefix 0..moved_by).
    moved_by: usize,
    /// `R_j` of the module doc (largest over the two ends), joint j < moved_by.
    reach: [f64; 6],
}

/// The collision model of a robot in a scene.
#[derive(Debug, Clone)]
pub struct CollisionModel {
    chain: SerialChain,
    mount: Iso3,
    limits: [[f64; 2]; 6],
    params: CollisionParams,
    geometry: RobotGeometry,
    shapes: Vec<RobotShape>,
    /// Base box in the base frame: centre and half extents (margin included).
    base_box: Option<(DVec3, DVec3)>,
    self_pairs: Vec<(u8, u8)>,
    /// Shapes checked against the base box.
    base_pairs: Vec<u8>,
    /// Shapes that touch the floor at the zero configuration (an arm standing on it).
    floor_exempt: Vec<bool>,
    boxes: Vec<SceneBox>,
    scene_aabb: Aabb,
    mesh: Option<(ParryMesh, Aabb)>,
    obstacle_names: Vec<String>,
}

/// One shape's end points (world or base frame) and radius.
#[derive(Debug, Clone, Copy, Default)]
struct Placed {
    a: DVec3,
    b: DVec3,
    r: f64,
}

impl CollisionModel {
    /// The model of `robot` in `scene` with the robot's own geometry ([`Robot::geometry`]).
    ///
    /// # Example
    /// ```
    /// use reachplan::motion::collision::{CollisionModel, CollisionParams};
    /// use reachplan::robot::presets;
    /// use reachplan::task::scenarios;
    ///
    /// let robot = presets::preset("vs087-ridgeback-drill")?;
    /// let model = CollisionModel::new(&robot, &scenarios::wing_scene(), CollisionParams::default())?;
    /// assert_eq!(model.collides(&robot.home.base, &robot.home.arm), None);
    /// // Folded down through the base.
    /// assert!(model.collides(&robot.home.base, &[0.0, 1.9, 1.2, 0.0, 0.0, 0.0]).is_some());
    /// # Ok::<(), reachplan::Error>(())
    /// ```
    pub fn new(robot: &Robot, scene: &Scene, params: CollisionParams) -> Result<Self> {
        Self::with_geometry(robot, scene, robot.geometry.clone(), params)
    }

    /// The model with a given robot geometry in place of the robot's own.
    pub fn with_geometry(
        robot: &Robot,
        scene: &Scene,
        geometry: RobotGeometry,
        params: CollisionParams,
    ) -> Result<Self> {
        params.validate()?;
        let margin = params.margin_m;
        geometry.validate()?;
        let chain = robot.arm.chain.clone();
        // Distance along the chain from joint frame j's origin to frame k's origin (k > j),
        // and to the tip.
        let offs: Vec<f64> = chain.joints.iter().map(|j| j.origin.translation.length()).collect();
        let tip_off = chain.tip.translation.length();
        let chain_dist = |j: usize, frame: usize| -> f64 {
            // frame: 0 = root, k + 1 = joint frame k, 7 = tip.
            match frame {
                0 => 0.0,
                7 => offs[j + 1..].iter().sum::<f64>() + tip_off,
                f => offs.get(j + 1..f).map_or(0.0, |o| o.iter().sum::<f64>()),
            }
        };
        let mut shapes = Vec::new();
        for k in 0..LINKS {
            let frames = [k, if k == LINKS - 1 { 7 } else { k + 1 }];
            shapes.push(RobotShape {
                body: Body::Link(k as u8),
                frames,
                a: DVec3::ZERO,
                b: DVec3::ZERO,
                radius: geometry.link_radii_m[k] + margin,
                moved_by: 0,
                reach: [0.0; 6],
            });
        }
        for (i, c) in geometry.tool.iter().enumerate() {
            shapes.push(RobotShape {
                body: Body::Tool(i as u8),
                frames: [7, 7],
                a: c.a,
                b: c.b,
                radius: c.radius_m + margin,
                moved_by: 0,
                reach: [0.0; 6],
            });
        }
        // Which joints move an end: the origin of joint frame k (index k + 1) moves with joints
        // 0..k, a point off it with 0..=k as well; the tip frame with all six.
        let movers = |frame: usize, p: DVec3| -> usize {
            match frame {
                0 => 0,
                7 => 6,
                f if p == DVec3::ZERO => f - 1,
                f => f,
            }
        };
        for s in &mut shapes {
            let ends = [(s.frames[0], s.a), (s.frames[1], s.b)];
            s.moved_by = ends.iter().map(|&(f, p)| movers(f, p)).max().unwrap_or(0);
            for j in 0..s.moved_by {
                let end = |(f, p): (usize, DVec3)| {
                    if j < movers(f, p) { chain_dist(j, f) + p.length() } else { 0.0 }
                };
                s.reach[j] = end(ends[0]).max(end(ends[1]));
            }
        }
        let base_box = robot.base.map(|b| {
            let f = b.footprint;
            let lo = DVec3::new(f.x_m[0], f.y_m[0], 0.0);
            let hi = DVec3::new(f.x_m[1], f.y_m[1], b.height_m);
            (0.5 * (lo + hi), 0.5 * (hi - lo) + DVec3::splat(margin))
        });
        let mut boxes = Vec::new();
        let mut scene_aabb = Aabb::EMPTY;
        for b in &scene.obstacles {
            let lo = b.min.min(b.max);
            let hi = b.min.max(b.max);
            if !(lo.is_finite() && hi.is_finite()) {
                return Err(Error::param("obstacles", format!("box `{}` has non-finite corners", b.name)));
            }
            let aabb = Aabb { lo, hi };
            scene_aabb = scene_aabb.union(&aabb);
            boxes.push(SceneBox {
                aabb,
                pose: Pose::from_translation(0.5 * (lo + hi)),
                shape: Cuboid::new(0.5 * (hi - lo)),
            });
        }
        let mesh = match &scene.workpiece {
            Some(w) if !w.mesh.triangles.is_empty() => {
                let m = &w.mesh;
                let n = m.vertices.len();
                if m.vertices.iter().any(|v| !v.is_finite()) {
                    return Err(Error::param("workpiece", format!("`{}` has non-finite vertices", w.source)));
                }
                if let Some(t) = m.triangles.iter().find(|t| t.iter().any(|&i| i as usize >= n)) {
                    return Err(Error::param(
                        "workpiece",
                        format!("`{}`: triangle {t:?} indexes past its {n} vertices", w.source),
                    ));
                }
                let pm = ParryMesh::new(m.vertices.clone(), m.triangles.clone())
                    .map_err(|e| Error::param("workpiece", format!("`{}`: {e}", w.source)))?;
                let (lo, hi) = m.bounds().unwrap_or((DVec3::ZERO, DVec3::ZERO));
                let aabb = Aabb { lo, hi };
                scene_aabb = scene_aabb.union(&aabb);
                Some((pm, aabb))
            }
            _ => None,
        };
        let mut model = CollisionModel {
            chain,
            mount: robot.mount,
            limits: robot.arm.limits(),
            params,
            geometry,
            shapes,
            base_box,
            self_pairs: Vec::new(),
            base_pairs: Vec::new(),
            floor_exempt: Vec::new(),
            boxes,
            scene_aabb,
            mesh,
            obstacle_names: scene.obstacles.iter().map(|b| b.name.clone()).collect(),
        };
        model.choose_pairs();
        Ok(model)
    }

    /// Self pairs: all but rigid / adjacent ones and those overlapping at the zero configuration.
    fn choose_pairs(&mut self) {
        let placed = self.place(&[0.0; 6], &self.mount);
        let n = self.shapes.len();
        let adjacent = |i: usize, j: usize| -> bool {
            let (bi, bj) = (self.shapes[i].body, self.shapes[j].body);
            match (bi, bj) {
                (Body::Link(a), Body::Link(b)) => a.abs_diff(b) <= 1,
                (Body::Link(a), Body::Tool(_)) | (Body::Tool(_), Body::Link(a)) => a as usize == LINKS - 1,
                (Body::Tool(_), Body::Tool(_)) => true,
                _ => false,
            }
        };
        for i in 0..n {
            for j in i + 1..n {
                if adjacent(i, j) {
                    continue;
                }
                let (p, q) = (placed[i], placed[j]);
                if segment_distance(p.a, p.b, q.a, q.b) > p.r + q.r {
                    self.self_pairs.push((i as u8, j as u8));
                }
            }
        }
        self.floor_exempt = placed[..n].iter().map(|p| p.a.z.min(p.b.z) - p.r < 0.0).collect();
        if let Some((c, h)) = self.base_box {
            for (i, s) in self.shapes.iter().enumerate() {
                if s.body == Body::Link(0) {
                    continue;
                }
                if !capsule_box(placed[i], c, h, &Iso3::IDENTITY) {
                    self.base_pairs.push(i as u8);
                }
            }
        }
    }

    /// The parameters.
    pub fn params(&self) -> &CollisionParams {
        &self.params
    }

    /// The robot geometry (before the margin).
    pub fn geometry(&self) -> &RobotGeometry {
        &self.geometry
    }

    /// The joint position limits of the arm, rad.
    pub fn limits(&self) -> [[f64; 2]; 6] {
        self.limits
    }

    /// The robot–robot pairs that are checked (the base is [`Body::Base`]).
    pub fn self_pairs(&self) -> Vec<(Body, Body)> {
        let mut v: Vec<(Body, Body)> = self
            .self_pairs
            .iter()
            .map(|&(i, j)| (self.shapes[i as usize].body, self.shapes[j as usize].body))
            .collect();
        v.extend(self.base_pairs.iter().map(|&i| (self.shapes[i as usize].body, Body::Base)));
        v
    }

    /// A body's name: a link or tool capsule's, `mobile base`, `floor`, the obstacle's,
    /// `workpiece`, or `invalid input`.
    pub fn name(&self, body: Body) -> &str {
        match body {
            Body::Link(k) => LINK_NAMES.get(k as usize).copied().unwrap_or("link"),
            Body::Tool(i) => self.geometry.tool.get(i as usize).map(|c| c.name.as_str()).unwrap_or("tool"),
            Body::Base => "mobile base",
            Body::Floor => "floor",
            Body::Obstacle(i) => {
                self.obstacle_names.get(i as usize).map(|s| s.as_str()).unwrap_or("obstacle")
            }
            Body::Workpiece => "workpiece",
            Body::InvalidInput => "invalid input",
        }
    }

    /// Checks the robot's home pose (its base at home, the arm at its home joints) against itself
    /// and the scene: [`Error::BadHome`] naming the two bodies that touch.
    pub fn check_home(&self, robot: &Robot) -> Result<()> {
        match self.collides(&robot.home.base, &robot.home.arm) {
            None => Ok(()),
            Some(c) => Err(Error::BadHome {
                robot: robot.name.clone(),
                message: format!(
                    "collides: {} (margin {} m): give the robot another home (`[home]` in its robot file; \
                     `--home-base`, `--home-deg` with `--urdf`)",
                    self.describe(&c),
                    self.params.margin_m
                ),
            }),
        }
    }

    /// `"upper arm ↔ table"`.
    pub fn describe(&self, c: &Contact) -> String {
        format!("{} ↔ {}", self.name(c.a), self.name(c.b))
    }

    /// The robot's shapes (margin included) in the frame `frame · arm root`.
    fn place(&self, q: &Joints, frame: &Iso3) -> [Placed; MAX_SHAPES] {
        let lf = self.chain.link_frames(q);
        let root = *frame;
        let world = |i: usize| -> Iso3 {
            match i {
                0 => root,
                7 => root * lf[6],
                k => root * lf[k - 1],
            }
        };
        let tip = world(7);
        // A frame's origin is the translation of `root · frame`, the same numbers as the whole
        // product's, without its rotation (link capsules only need origins).
        let origin = |i: usize| -> DVec3 {
            match i {
                0 => root.translation,
                7 => tip.translation,
                k => root.rotation * lf[k - 1].translation + root.translation,
            }
        };
        let end = |f: usize, p: DVec3| -> DVec3 {
            match f {
                7 => tip.transform_point(p),
                _ if p == DVec3::ZERO => origin(f),
                _ => world(f).transform_point(p),
            }
        };
        let mut out = [Placed::default(); MAX_SHAPES];
        for (o, s) in out.iter_mut().zip(&self.shapes) {
            *o = Placed { a: end(s.frames[0], s.a), b: end(s.frames[1], s.b), r: s.radius };
        }
        out
    }

    /// The first pair of overlapping bodies at base pose `base` and joints `q`, or `None`.
    ///
    /// Order of the tests (the first contact found is returned): floor, base box, self pairs,
    /// obstacles, workpiece. Joint limits are not checked here.
    pub fn collides(&self, base: &BasePose, q: &Joints) -> Option<Contact> {
        if !(q.iter().all(|v| v.is_finite())
            && base.x.is_finite()
            && base.y.is_finite()
            && base.yaw.is_finite())
        {
            return Some(Contact { a: Body::InvalidInput, b: Body::InvalidInput });
        }
        let base_iso = base.iso();
        // Robot-internal tests in the base frame, where the base box is axis-aligned.
        let local = self.place(q, &self.mount);
        let n = self.shapes.len();
        if let Some((c, h)) = self.base_box {
            let bb = Aabb { lo: c - h, hi: c + h };
            for &i in &self.base_pairs {
                let p = local[i as usize];
                if Aabb::of_capsule(p.a, p.b, p.r).overlaps(&bb) && capsule_box(p, c, h, &Iso3::IDENTITY) {
                    return Some(Contact { a: self.shapes[i as usize].body, b: Body::Base });
                }
            }
        }
        // The floor is z = 0 in the base frame too.
        for ((p, s), skip) in local.iter().zip(&self.shapes).zip(&self.floor_exempt) {
            if !skip && p.a.z.min(p.b.z) - p.r < 0.0 {
                return Some(Contact { a: s.body, b: Body::Floor });
            }
        }
        // Broad phase: capsules in disjoint boxes are apart (one box grows by a nanometre, far
        // more than the rounding of either test, so the answer is the narrow phase's).
        let mut boxes = [Aabb::EMPTY; MAX_SHAPES];
        for (b, p) in boxes.iter_mut().zip(&local[..n]) {
            *b = Aabb::of_capsule(p.a, p.b, p.r + 0.5 * SELF_SLACK_M);
        }
        for &(i, j) in &self.self_pairs {
            let (p, r) = (local[i as usize], local[j as usize]);
            if !boxes[i as usize].overlaps(&boxes[j as usize]) {
                continue;
            }
            if segment_distance(p.a, p.b, r.a, r.b) <= p.r + r.r {
                return Some(Contact { a: self.shapes[i as usize].body, b: self.shapes[j as usize].body });
            }
        }
        // Scene tests in the world frame.
        let mut world = [Placed::default(); MAX_SHAPES];
        let mut aabbs = [Aabb::EMPTY; MAX_SHAPES];
        let mut all = Aabb::EMPTY;
        for i in 0..n {
            let p = local[i];
            world[i] = Placed { a: base_iso.transform_point(p.a), b: base_iso.transform_point(p.b), r: p.r };
            aabbs[i] = Aabb::of_capsule(world[i].a, world[i].b, p.r);
            all = all.union(&aabbs[i]);
        }
        let base_world = match (self.base_box, self.params.base_against_scene) {
            (Some((c, h)), true) => {
                // Without the margin: the floor stage placed the footprint by exact overlap.
                let h = h - DVec3::splat(self.params.margin_m);
                let corner =
                    |sx: f64, sy: f64| base_iso.transform_point(c + DVec3::new(sx * h.x, sy * h.y, 0.0));
                let pts = [corner(-1.0, -1.0), corner(1.0, -1.0), corner(1.0, 1.0), corner(-1.0, 1.0)];
                let lo = pts.iter().fold(DVec3::splat(f64::INFINITY), |a, p| a.min(*p));
                let hi = pts.iter().fold(DVec3::splat(f64::NEG_INFINITY), |a, p| a.max(*p));
                let aabb =
                    Aabb { lo: DVec3::new(lo.x, lo.y, c.z - h.z), hi: DVec3::new(hi.x, hi.y, c.z + h.z) };
                Some((aabb, Pose::from_parts(base_iso.transform_point(c), base_iso.rotation), Cuboid::new(h)))
            }
            _ => None,
        };
        let reach_scene = all.overlaps(&self.scene_aabb)
            || base_world.as_ref().is_some_and(|b| b.0.overlaps(&self.scene_aabb));
        if !reach_scene {
            return None;
        }
        for (k, ob) in self.boxes.iter().enumerate() {
            if let Some((aabb, pose, cuboid)) = &base_world
                && aabb.overlaps(&ob.aabb)
                && query::intersection_test(pose, cuboid, &ob.pose, &ob.shape).unwrap_or(true)
            {
                return Some(Contact { a: Body::Base, b: Body::Obstacle(k as u32) });
            }
            if !all.overlaps(&ob.aabb) {
                continue;
            }
            for i in 0..n {
                if aabbs[i].overlaps(&ob.aabb) && capsule_cuboid(world[i], &ob.pose, &ob.shape) {
                    return Some(Contact { a: self.shapes[i].body, b: Body::Obstacle(k as u32) });
                }
            }
        }
        if let Some((mesh, maabb)) = &self.mesh {
            if let Some((aabb, pose, cuboid)) = &base_world
                && aabb.overlaps(maabb)
                && query::intersection_test(pose, cuboid, &Pose::IDENTITY, mesh).unwrap_or(true)
            {
                return Some(Contact { a: Body::Base, b: Body::Workpiece });
            }
            if all.overlaps(maabb) {
                let exempt = self.params.tip_exempt_m;
                for (i, &placed) in world[..n].iter().enumerate() {
                    let mut p = placed;
                    if exempt > 0.0 && i == n - 1 && n > LINKS {
                        // The last tool capsule holds the tip at its `b` end.
                        let len = (p.b - p.a).length();
                        if exempt >= len {
                            continue;
                        }
                        p.b = p.a + (p.b - p.a) * ((len - exempt) / len);
                    }
                    if Aabb::of_capsule(p.a, p.b, p.r).overlaps(maabb) && capsule_shape(p, mesh) {
                        return Some(Contact { a: self.shapes[i].body, b: Body::Workpiece });
                    }
                }
            }
        }
        None
    }

    /// The bound `D` of the module doc for the segment `q0 → q1`: no robot point moves farther, m.
    pub fn swept_bound_m(&self, q0: &Joints, q1: &Joints) -> f64 {
        self.shapes
            .iter()
            .map(|s| (0..s.moved_by).map(|j| (q1[j] - q0[j]).abs() * s.reach[j]).sum::<f64>())
            .fold(0.0, f64::max)
    }

    /// The number of equal steps a segment check takes (samples = steps + 1), or `None` when it
    /// would exceed [`MAX_SEGMENT_STEPS`] or the input is not finite.
    pub fn segment_steps(&self, q0: &Joints, q1: &Joints) -> Option<usize> {
        let d = self.swept_bound_m(q0, q1);
        if !d.is_finite() {
            return None;
        }
        let n = (d / self.params.resolution_m).ceil().max(1.0);
        (n <= MAX_SEGMENT_STEPS as f64).then_some(n as usize)
    }

    /// The first colliding sample along the straight joint-space segment `q0 → q1` (samples in
    /// order of `s`, both ends included, spaced as the module doc's bound says), or `None` when
    /// every sample is free.
    pub fn first_collision_on_segment(
        &self,
        base: &BasePose,
        q0: &Joints,
        q1: &Joints,
    ) -> Option<SegmentHit> {
        let Some(n) = self.segment_steps(q0, q1) else {
            return Some(SegmentHit {
                s: 0.0,
                joints: *q0,
                contact: Contact { a: Body::InvalidInput, b: Body::InvalidInput },
            });
        };
        (0..=n).find_map(|i| {
            let s = i as f64 / n as f64;
            let q = lerp(q0, q1, s);
            self.collides(base, &q).map(|contact| SegmentHit { s, joints: q, contact })
        })
    }

    /// Whether every sample of the segment `q0 → q1` is free (the same samples as
    /// [`CollisionModel::first_collision_on_segment`], visited ends first, then by bisection, so
    /// that colliding segments are usually refused after a few tests).
    pub fn segment_is_free(&self, base: &BasePose, q0: &Joints, q1: &Joints) -> bool {
        let Some(n) = self.segment_steps(q0, q1) else { return false };
        if self.collides(base, q0).is_some() || self.collides(base, q1).is_some() {
            return false;
        }
        // Visit the interior samples coarse to fine: strides n/2, n/4, … (each index once).
        let mut stride = n.next_power_of_two();
        while stride > 1 {
            let half = stride / 2;
            let mut i = half;
            while i < n {
                if self.collides(base, &lerp(q0, q1, i as f64 / n as f64)).is_some() {
                    return false;
                }
                i += stride;
            }
            stride = half;
        }
        true
    }
}

/// `q0 + s · (q1 − q0)`.
pub fn lerp(q0: &Joints, q1: &Joints, s: f64) -> Joints {
    std::array::from_fn(|i| q0[i] + s * (q1[i] - q0[i]))
}

fn capsule_cuboid(p: Placed, pose: &Pose, cuboid: &Cuboid) -> bool {
    let cap = Capsule::new(p.a, p.b, p.r);
    query::intersection_test(&Pose::IDENTITY, &cap, pose, cuboid).unwrap_or(true)
}

fn capsule_shape(p: Placed, shape: &ParryMesh) -> bool {
    let cap = Capsule::new(p.a, p.b, p.r);
    query::intersection_test(&Pose::IDENTITY, &cap, &Pose::IDENTITY, shape).unwrap_or(true)
}

/// Capsule against the box `centre ± half` placed by `frame`.
fn capsule_box(p: Placed, centre: DVec3, half: DVec3, frame: &Iso3) -> bool {
    let pose = Pose::from_parts(frame.transform_point(centre), frame.rotation);
    capsule_cuboid(p, &pose, &Cuboid::new(half))
}

/// The distance between segments `p0p1` and `q0q1` (closed form, degenerate segments included).
pub fn segment_distance(p0: DVec3, p1: DVec3, q0: DVec3, q1: DVec3) -> f64 {
    let d1 = p1 - p0;
    let d2 = q1 - q0;
    let r = p0 - q0;
    let a = d1.dot(d1);
    let e = d2.dot(d2);
    let f = d2.dot(r);
    const EPS: f64 = 1e-18;
    let (s, t) = if a <= EPS && e <= EPS {
        (0.0, 0.0)
    } else if a <= EPS {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = d1.dot(r);
        if e <= EPS {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = d1.dot(d2);
            let denom = a * e - b * b;
            let mut s = if denom > EPS * a * e { ((b * f - c * e) / denom).clamp(0.0, 1.0) } else { 0.0 };
            let mut t = (b * s + f) / e;
            if t < 0.0 {
                t = 0.0;
                s = (-c / a).clamp(0.0, 1.0);
            } else if t > 1.0 {
                t = 1.0;
                s = ((b - c) / a).clamp(0.0, 1.0);
            }
            (s, t)
        }
    };
    ((p0 + d1 * s) - (q0 + d2 * t)).length()
}
