//! The collision model: the robot as capsules, spheres, boxes, cylinders and convex hulls and a
//! box for the base, the scene as boxes and a triangle mesh.
//!
//! - **Input**: a [`Robot`], a [`Scene`] and [`CollisionParams`]; the robot's shapes are its
//!   own [`Robot::geometry`] (data of the robot description: presets carry theirs, a robot file
//!   may give a `[geometry]` section, a URDF's `<collision>` elements come through
//!   [`RobotGeometry::from_shapes`], the rest is [`RobotGeometry::derived`]; see
//!   [`robot::geometry`](crate::robot::geometry)) or are given ([`CollisionModel::with_geometry`]).
//! - **Output**: a [`CollisionModel`] answering, for a base pose and arm joints, whether any two
//!   bodies overlap ([`CollisionModel::collides`], naming the two [`Body`]s) and whether a
//!   straight joint-space segment stays free ([`CollisionModel::first_collision_on_segment`],
//!   [`CollisionModel::segment_is_free`]).
//! - **Margins per pair class** ([`CollisionParams`]): against the scene (obstacles, workpiece,
//!   floor) every arm and tool shape grows by `margin_m`; within the robot each shape of a pair
//!   (and the base box against the arm) grows by half of `self_margin_m`; the base box grows by
//!   `base_margin_m` against obstacles and the workpiece. [`CollisionModel::clearance`] measures
//!   the distances themselves, per class.
//! - **Shapes** (grown by the margin of the test at hand): every
//!   robot shape rides on one frame of the arm (0 = root, `k` moves with joint `k`, the tool on
//!   the flange) at a fixed pose ([`Shape`](crate::robot::Shape)); the link capsules of the
//!   capsule-per-link geometry run between joint-frame origins (link `k` from joint frame
//!   `k − 1`, the arm root for `k = 0`, to joint frame `k`, the last one to the tip frame, radius
//!   [`RobotGeometry::link_radii_m`]`[k]`) and stand in for every frame without a shape of its
//!   own. Capsules grow their radius; spheres their radius; boxes, cylinders and hulls become
//!   parry round shapes (`RoundCuboid`, `RoundCylinder`, `RoundConvexPolyhedron`, the margin as
//!   border radius: the exact Minkowski sum with a ball of radius `margin_m`; a hull is built
//!   once, at model build). The mobile base is a box over its footprint from the floor to
//!   `height_m`; the floor is the plane z = 0; obstacles are boxes; the workpiece is a triangle
//!   mesh, [`MeshBvh`] (surface only: a shape wholly inside a closed mesh
//!   is not seen, which the segment check's bound rules out for motions that start outside).
//! - **Narrow phase**: capsule–capsule in closed form (segment distance ≤ radius sum: the
//!   presets' path, unchanged); every other pair by parry's `intersection_test` (GJK on the
//!   round shapes; against the mesh, per triangle in the BVH nodes near the shape's enclosing
//!   capsule and not apart from the shape itself, by its projections and GJK on the node's
//!   oriented box); a shape against the floor by its support point along −z.
//! - **Self-collision** (MoveIt's SRDF rules, found by sampling at model build): a pair is not
//!   checked when its shapes ride on one rigid body or on neighbouring ones (frames `k` and
//!   `k + 1`; the tool rides with frame 6; the base is the neighbour of frame 0 only), when the
//!   pair overlaps in every one of [`SELF_PAIR_SAMPLES`] seeded random configurations within the
//!   limits ([`PairRule::AlwaysTouching`]), or when it overlaps at the zero configuration
//!   ([`PairRule::TouchingAtZero`]: touching by construction). Unlike MoveIt, a pair that
//!   touched in *none* of the samples is still checked ([`PairRule::CheckedNeverSeen`]): a
//!   random sample rarely lands near a joint limit, where such a pair may meet, and a far pair
//!   costs only its bounding-box test. Shapes that reach below the floor at the zero
//!   configuration (an arm standing on it) are not tested against it.
//!   [`CollisionModel::self_pairs`] lists the pairs checked, [`CollisionModel::self_pair_matrix`]
//!   all with their rule and sample count. For the paper's robot (6 link capsules, 3 drill
//!   capsules, the base): of the 45 pairs, 5 link–link, 3 flange–drill and 3 drill–drill
//!   neighbours and the column on the base are excluded, none overlaps at the zero configuration
//!   or in every sample, and 33 are checked (as before the sampling: the sampled rule gives the
//!   presets what the adjacency rule gave). Sampling takes milliseconds (the bench
//!   `build_model`), so it is done at every model build, not cached.
//! - **Drilling**: the bit may touch the workpiece only at its own hole:
//!   [`CollisionModel::collides_at`] with a [`Hole`] leaves the bit (the last tool shape, a
//!   capsule ending at the tip) out of the workpiece test while its core lies within the hole's
//!   cylinder; obstacles still see it. The paper's composition instead sets `tip_exempt_m` to
//!   leave that much of the tool's end out of the workpiece test everywhere; the model refuses
//!   that exemption when the last tool shape is not a capsule.
//! - **Swept-distance bound** (segment check): along `q(s) = q0 + s·Δq`, `s ∈ [0, 1]`, a point
//!   `p` rigidly attached to a frame moved by joints `J` travels at most `Σ_{j ∈ J} |Δq_j| · R_j`,
//!   where `R_j` bounds its distance from joint `j`'s axis: the sum of the joint offsets from
//!   joint `j` out to the frame's origin plus `|p|` in the frame (configuration-independent, by
//!   the triangle inequality). A shape's core (a capsule's segment, a sphere's centre, a box's,
//!   cylinder's or hull's solid) lies within [`Shape::core_extent_m`](crate::robot::Shape::core_extent_m)
//!   of its frame's origin (≤ the centre offset plus the bounding-sphere radius), so every core
//!   point stays within that sum of where it was; the grown shape is the core plus a ball, which
//!   stays within the same distance (Hausdorff). For link capsules between two frames, the
//!   origin of joint frame `k` does not move with joint `k` itself, which the bound uses. `D` =
//!   the largest such sum over the shapes ([`CollisionModel::swept_bound_m`]). The segment is
//!   sampled at `n = ⌈D / resolution_m⌉` equal steps, both ends included, so between neighbouring
//!   samples no shape moves more than `resolution_m`, and every intermediate pose is within
//!   `resolution_m / 2` of a checked one. With `resolution_m ≤ margin_m` (the model's default sets
//!   both to 0.01 m, the pipeline's a 5 mm resolution) the un-inflated robot keeps
//!   ≥ `margin_m − resolution_m / 2` from the scene along a segment whose samples are free (and
//!   robot–robot pairs ≥ `self_margin_m − resolution_m`).
//! - **Complexity**: one call is one forward kinematics, then a broad phase (axis-aligned boxes
//!   around every shape — a convex shape's from its local box turned into the world, no vertex
//!   loop —, the whole robot and every obstacle; a bounding box around the mesh), closed-form
//!   segment–segment distances for capsule pairs, and parry's GJK or BVH for the pairs that
//!   survive: median ≈ 1.5 µs a call on the wing scene for the paper's capsules (quiet
//!   machine); seven 98-point hulls and the drill cost 2.4–2.8× the capsules in the same run
//!   (the bench `collision`, see DESIGN.md), the scene tests (GJK on the hulls near the table
//!   and the wing) being most of the difference. A segment costs `n + 1` calls.
//! - **Failure**: [`CollisionModel::new`] refuses non-finite or negative parameters, a robot
//!   whose geometry fails [`RobotGeometry::validate`], a tip exemption without a tip capsule,
//!   and a workpiece mesh with indices out of range or non-finite vertices
//!   ([`Error::InvalidParameter`]). Non-finite joints or base poses are reported as a contact
//!   of [`Body::InvalidInput`] with itself, never a panic.

use glam::{DMat3, DQuat, DVec3};
use parry3d_f64::bounding_volume::BoundingVolume;
use parry3d_f64::math::Pose;
use parry3d_f64::query;
use parry3d_f64::shape::{Capsule, Cuboid, Shape as ParryShape, SharedShape, SupportMap, Triangle};

use super::mesh_bvh::{MeshBvh, Node};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::robot::ShapeKind;
use crate::robot::geometry::FLANGE;
pub use crate::robot::geometry::{
    LINK_NAMES, MAX_LINK_SHAPES, MAX_TOOL_CAPSULES, MAX_TOOL_SHAPES, RobotGeometry,
};
use crate::robot::{BasePose, Iso3, Joints, MAX_JOINTS, Robot, SerialChain, random_joints};
use crate::task::Scene;

/// The most samples one segment check takes; a segment needing more is reported as colliding
/// (with [`Body::InvalidInput`]).
pub const MAX_SEGMENT_STEPS: usize = 1_000_000;

/// Slack of the self-collision broad phase, m.
const SELF_SLACK_M: f64 = 1e-9;

/// Parameters of the collision model: a clearance margin per pair class, the segment check's
/// resolution and the drilling exemptions.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CollisionParams {
    /// Arm and tool against the scene (obstacles, workpiece, floor): every robot shape grows by
    /// this much for those tests, m.
    pub margin_m: f64,
    /// The robot against itself (shape pairs, and the arm against the base box): each pair keeps
    /// this much apart, m.
    pub self_margin_m: f64,
    /// The base box against obstacles and the workpiece, m (the floor stage keeps the footprint
    /// this far from them too).
    pub base_margin_m: f64,
    /// Largest motion of any robot point between two samples of a segment check, m.
    pub resolution_m: f64,
    /// This much of the tool's end (measured back from the tool tip along the last tool
    /// capsule) is left out of the workpiece test everywhere, m (the paper's composition,
    /// `motion.drill_cycle = false`; the drilling cycle uses [`Hole`] instead).
    pub tip_exempt_m: f64,
    /// Radius of the cylinder around a hole's axis inside which the bit may touch the workpiece
    /// while it drills that hole ([`Hole`]), m.
    pub hole_radius_m: f64,
    /// Whether the base box is checked against obstacles and the workpiece.
    pub base_against_scene: bool,
}

impl Default for CollisionParams {
    fn default() -> Self {
        Self {
            margin_m: 0.01,
            self_margin_m: 0.005,
            base_margin_m: 0.02,
            resolution_m: 0.01,
            tip_exempt_m: 0.0,
            hole_radius_m: 0.01,
            base_against_scene: true,
        }
    }
}

impl CollisionParams {
    /// Checks that every value is finite and in range.
    pub fn validate(&self) -> Result<()> {
        for (name, v) in [
            ("margin_m", self.margin_m),
            ("self_margin_m", self.self_margin_m),
            ("base_margin_m", self.base_margin_m),
            ("tip_exempt_m", self.tip_exempt_m),
            ("hole_radius_m", self.hole_radius_m),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::param(name, format!("must be ≥ 0, got {v}")));
            }
        }
        if !(self.resolution_m.is_finite() && self.resolution_m > 0.0) {
            return Err(Error::param("resolution_m", format!("must be > 0, got {}", self.resolution_m)));
        }
        Ok(())
    }
}

/// A hole being drilled: the bit may touch the workpiece while its core lies within `radius_m`
/// of the axis through `point` along `direction` (the tool's approach direction).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hole {
    /// The target point on the surface, m (world).
    pub point: DVec3,
    /// Unit approach direction.
    pub direction: DVec3,
    /// Radius of the exempt cylinder, m.
    pub radius_m: f64,
}

impl Hole {
    /// Whether `p` lies within the cylinder (the axis line, any depth).
    fn holds(&self, p: DVec3) -> bool {
        let d = p - self.point;
        (d - self.direction * d.dot(self.direction)).length() <= self.radius_m
    }
}

/// The smallest distances of a configuration (or a trajectory), per pair class, m: arm and tool
/// against the scene (obstacles, workpiece, floor), the robot against itself (checked pairs and
/// the base box), the base box against the scene. Distances beyond [`CLEARANCE_CAP_M`] are not
/// measured: the value is then the cap.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Clearance {
    /// Arm and tool against obstacles, the workpiece (the bit at its own hole left out) and the
    /// floor, m.
    pub scene_m: f64,
    /// The robot against itself, m.
    pub self_m: f64,
    /// The base box against obstacles and the workpiece, m.
    pub base_m: f64,
}

/// Distances larger than this are not measured by [`CollisionModel::clearance`], m.
pub const CLEARANCE_CAP_M: f64 = 0.05;

impl Clearance {
    /// Every class at the cap.
    pub const CAP: Clearance =
        Clearance { scene_m: CLEARANCE_CAP_M, self_m: CLEARANCE_CAP_M, base_m: CLEARANCE_CAP_M };

    /// The smaller of each class.
    pub fn min(self, o: Clearance) -> Clearance {
        Clearance {
            scene_m: self.scene_m.min(o.scene_m),
            self_m: self.self_m.min(o.self_m),
            base_m: self.base_m.min(o.base_m),
        }
    }

    /// Each class less `d` (not below 0).
    pub fn less(self, d: f64) -> Clearance {
        Clearance {
            scene_m: (self.scene_m - d).max(0.0),
            self_m: (self.self_m - d).max(0.0),
            base_m: (self.base_m - d).max(0.0),
        }
    }
}

/// A body of the model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Body {
    /// The capsule standing in for arm frame `0..=6` (for the capsule-per-link geometry, link
    /// capsule `k` of [`LINK_NAMES`]).
    Link(u8),
    /// Tool shape (index into [`RobotGeometry::tool`]).
    Tool(u8),
    /// Arm shape (index into [`RobotGeometry::links`]).
    Shape(u16),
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

impl Default for Aabb {
    fn default() -> Self {
        Aabb::EMPTY
    }
}

impl Aabb {
    #[inline]
    fn grown(&self, d: f64) -> Aabb {
        Aabb { lo: self.lo - DVec3::splat(d), hi: self.hi + DVec3::splat(d) }
    }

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

/// How a robot shape is tested.
#[derive(Debug, Clone)]
enum Geom {
    /// The segment `a`–`b` (ends on `frames[0]`, `frames[1]`) grown by `radius`: closed-form
    /// tests against other capsules.
    Capsule,
    /// A parry convex shape with the scene margin in it (a round border), at `pose` in
    /// `frames[0]`, and the same with half the self margin (`self_shape`); `local` is the first
    /// one's bounding box in the pose's coordinates (centre, half); `inner`, when the shape has
    /// one, a second capsule holding the shape without the margin (in the pose's coordinates),
    /// shorter and fatter than the enclosing one: a tighter bound off the shape's ends.
    Convex {
        pose: Iso3,
        shape: SharedShape,
        self_shape: SharedShape,
        local: (DVec3, DVec3),
        inner: Option<(DVec3, DVec3, f64)>,
    },
}

#[derive(Debug, Clone)]
struct RobotShape {
    body: Body,
    name: String,
    /// Index of the frame it rides on: 0 = arm root, `k + 1` = joint frame `k`, 7 = tip.
    frames: [usize; 2],
    /// Capsule ends in their frames.
    a: DVec3,
    b: DVec3,
    /// Capsule radius including the scene margin.
    radius: f64,
    geom: Geom,
    /// Rigid group for adjacency: 1 + the frame (the tool rides with frame 6); the base is 0.
    group: u8,
    /// Joints that move it (the prefix 0..moved_by).
    moved_by: usize,
    /// `R_j` of the module doc (largest over the shape's points), joint j < moved_by.
    reach: [f64; MAX_JOINTS],
}

/// Why a robot pair is or is not checked (MoveIt's SRDF reasons).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum PairRule {
    /// Checked: the pair touched in some of the samples but not all.
    Checked,
    /// Checked although it touched in none of the samples (kept: see the module doc).
    CheckedNeverSeen,
    /// Not checked: the two shapes ride on one rigid body or on neighbouring ones.
    Adjacent,
    /// Not checked: they overlap at the zero configuration (they touch by construction).
    TouchingAtZero,
    /// Not checked: they overlapped in every one of the samples.
    AlwaysTouching,
}

/// One robot–robot pair of the self-collision matrix.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct SelfPair {
    /// The first shape (the lower index).
    pub a: Body,
    /// The second shape, or [`Body::Base`].
    pub b: Body,
    /// Whether and why (not) checked.
    pub rule: PairRule,
    /// In how many of the [`SELF_PAIR_SAMPLES`] samples the two overlapped (margin included);
    /// 0 for adjacent pairs (not sampled).
    pub touching_samples: u32,
    /// Whether the two overlap at the zero configuration (false for adjacent pairs).
    pub touching_at_zero: bool,
}

/// The collision model of a robot in a scene.
#[derive(Debug, Clone)]
pub struct CollisionModel {
    chain: SerialChain,
    mount: Iso3,
    limits: Vec<[f64; 2]>,
    params: CollisionParams,
    geometry: RobotGeometry,
    shapes: Vec<RobotShape>,
    /// Base box in the base frame: centre and half extents (no margin).
    base_box: Option<(DVec3, DVec3)>,
    /// What a robot shape's radius gains for a self test over its scene radius:
    /// `self_margin_m / 2 − margin_m` (each shape of a pair grows by half the self margin).
    self_adjust: f64,
    /// The farthest any robot point can be from the base frame's origin, m.
    robot_radius_m: f64,
    self_pairs: Vec<(u8, u8)>,
    /// Shapes checked against the base box.
    base_pairs: Vec<u8>,
    /// The whole matrix, checked or not.
    matrix: Vec<SelfPair>,
    /// Shapes that touch the floor at the zero configuration (an arm standing on it).
    floor_exempt: Vec<bool>,
    /// The shape holding the tool tip (the last tool shape, a capsule), for `tip_exempt_m`.
    tip_holder: Option<usize>,
    boxes: Vec<SceneBox>,
    scene_aabb: Aabb,
    mesh: Option<(MeshBvh, Aabb)>,
    obstacle_names: Vec<String>,
    /// This model's number among the models made in this process ([`CollisionModel::is_free`]'s
    /// memo tells them apart).
    id: u64,
}

/// Numbers the collision models of a process.
static MODELS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

/// What [`CollisionModel::is_free`] asks: the model, the base pose, the joints wrapped, the hole.
type FreeKey = (u64, [u64; 3], [u64; MAX_JOINTS], Option<[u64; 7]>);

thread_local! {
    /// The last question [`CollisionModel::is_free`] answered on this thread without a hole and
    /// with one (a drilling test asks both by turns), and its answer.
    static LAST_FREE: std::cell::Cell<[Option<(FreeKey, bool)>; 2]> = const { std::cell::Cell::new([None; 2]) };
}

/// The model, the number of joints and their bits.
type LocalKey = (u64, usize, [u64; MAX_JOINTS]);

thread_local! {
    /// The last joints [`CollisionModel::collides_at`] placed the robot at on this thread, the
    /// placement (base frame) and the robot-internal verdict.
    static LAST_LOCAL: std::cell::RefCell<Option<(LocalKey, Buf, Option<Contact>)>> = const { std::cell::RefCell::new(None) };
}

/// One shape placed in the base or world frame: a capsule's ends and radius (for a convex
/// shape, those of a capsule enclosing it, margin included), a convex shape's pose (`pos`,
/// `rot`), and a bounding box.
#[derive(Debug, Clone, Copy, Default)]
struct Placed {
    a: DVec3,
    b: DVec3,
    r: f64,
    pos: DVec3,
    rot: DQuat,
    aabb: Aabb,
}

impl Placed {
    fn capsule(a: DVec3, b: DVec3, r: f64) -> Self {
        Placed { a, b, r, pos: DVec3::ZERO, rot: DQuat::IDENTITY, aabb: Aabb::of_capsule(a, b, r) }
    }

    /// A convex shape at `pose` with its local box `(c, h)` and enclosing capsule `a`–`b`
    /// (placed) of radius `r`; the bounding box is the smaller of the two boxes' overlap.
    fn convex(pose: Iso3, (c, h): (DVec3, DVec3), a: DVec3, b: DVec3, r: f64) -> Self {
        let m = DMat3::from_quat(pose.rotation);
        let half = m.x_axis.abs() * h.x + m.y_axis.abs() * h.y + m.z_axis.abs() * h.z;
        let centre = pose.transform_point(c);
        let cap = Aabb::of_capsule(a, b, r);
        Placed {
            a,
            b,
            r,
            pos: pose.translation,
            rot: pose.rotation,
            aabb: Aabb { lo: (centre - half).max(cap.lo), hi: (centre + half).min(cap.hi) },
        }
    }

    fn pose(&self) -> Pose {
        Pose::from_parts(self.pos, self.rot)
    }

    /// The enclosing capsule's radius grown by `d` (the box too); the convex pose unchanged.
    #[inline]
    fn grown(&self, d: f64) -> Self {
        Placed { r: self.r + d, aabb: self.aabb.grown(d.max(0.0)), ..*self }
    }

    /// The same shape moved by `t`.
    fn moved(&self, t: &Iso3, geom: &Geom) -> Self {
        let (a, b) = (t.transform_point(self.a), t.transform_point(self.b));
        match geom {
            Geom::Capsule => Placed::capsule(a, b, self.r),
            Geom::Convex { local, .. } => {
                Placed::convex(*t * Iso3 { rotation: self.rot, translation: self.pos }, *local, a, b, self.r)
            }
        }
    }
}

/// Shapes placed for one call: on the stack for up to 16 shapes.
type Buf = smallvec::SmallVec<[Placed; 16]>;

/// `n` shapes to be placed.
#[inline]
fn buf(n: usize) -> Buf {
    Buf::from_elem(Placed::default(), n)
}

/// The number of random configurations the self-collision matrix is sampled at.
pub const SELF_PAIR_SAMPLES: usize = 1000;
/// The seed of those samples ([`random_joints`]).
pub const SELF_PAIR_SEED: u64 = 0x5e1f_c011;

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
    /// assert!(model.collides(&robot.home.base, &[0.0, 1.9, 1.2, 0.0, 0.0, 0.0].into()).is_some());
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
        let dof = chain.dof();
        if let Some(s) = geometry.links.iter().find(|s| s.frame > dof) {
            return Err(Error::param(
                "geometry",
                format!(
                    "`{}` rides on frame {}, but the arm has {dof} joints (frames 0 to {dof})",
                    s.name, s.frame
                ),
            ));
        }
        let chain_dist = |j: usize, frame: usize| -> f64 {
            // frame: 0 = root, k + 1 = joint frame k, FLANGE = tip.
            match frame {
                0 => 0.0,
                FLANGE => offs[j + 1..].iter().sum::<f64>() + tip_off,
                f => offs.get(j + 1..f).map_or(0.0, |o| o.iter().sum::<f64>()),
            }
        };
        let capsule =
            |body: Body, name: String, frames: [usize; 2], a: DVec3, b: DVec3, r: f64, group: u8| {
                RobotShape {
                    body,
                    name,
                    frames,
                    a,
                    b,
                    radius: r + margin,
                    geom: Geom::Capsule,
                    group,
                    moved_by: 0,
                    reach: [0.0; MAX_JOINTS],
                }
            };
        let mut shapes = Vec::new();
        for (f, fallback) in geometry.fallback_frames(dof).iter().enumerate() {
            if let Some((k, (fa, fb))) = *fallback {
                let name = if geometry.frame_names.is_empty() {
                    LINK_NAMES.get(f).copied().unwrap_or(LINK_NAMES[5]).to_string()
                } else {
                    geometry.frame_name(f).to_string()
                };
                let r = geometry.link_radii_m[k];
                shapes.push(capsule(
                    Body::Link(f as u8),
                    name,
                    [fa, fb],
                    DVec3::ZERO,
                    DVec3::ZERO,
                    r,
                    1 + f as u8,
                ));
            }
        }
        let convex = |s: &crate::robot::Shape, margin: f64| -> Result<(Iso3, SharedShape)> {
            let shape = match &s.kind {
                ShapeKind::Cuboid { half_extents_m: h } if margin > 0.0 => {
                    SharedShape::round_cuboid(h.x, h.y, h.z, margin)
                }
                ShapeKind::Cuboid { half_extents_m: h } => SharedShape::cuboid(h.x, h.y, h.z),
                ShapeKind::Cylinder { radius_m, half_length_m } => {
                    // parry's cylinders stand along y; URDF's along z.
                    let c = if margin > 0.0 {
                        SharedShape::round_cylinder(*half_length_m, *radius_m, margin)
                    } else {
                        SharedShape::cylinder(*half_length_m, *radius_m)
                    };
                    return Ok((
                        s.pose * Iso3::from_rotation(DQuat::from_rotation_x(std::f64::consts::FRAC_PI_2)),
                        c,
                    ));
                }
                ShapeKind::ConvexHull { points } => {
                    let hull = if margin > 0.0 {
                        SharedShape::round_convex_hull(points, margin)
                    } else {
                        SharedShape::convex_hull(points)
                    };
                    hull.ok_or_else(|| {
                        Error::param(
                            "geometry",
                            format!("`{}`: no convex hull of its {} points", s.name, points.len()),
                        )
                    })?
                }
                // Capsules and spheres take the closed-form path (see below).
                ShapeKind::Capsule { .. } | ShapeKind::Sphere { .. } => {
                    return Err(Error::param("geometry", format!("`{}` is not a convex shape", s.name)));
                }
            };
            Ok((s.pose, shape))
        };
        let convex_pair = |s: &crate::robot::Shape| -> Result<Geom> {
            let (pose, shape) = convex(s, margin)?;
            let (_, self_shape) = convex(s, 0.5 * params.self_margin_m)?;
            Ok(convex_geom(pose, shape, self_shape, (s.pose, inner_capsule(&s.kind))))
        };
        let tool_start = geometry.links.len();
        for (i, s) in geometry.links.iter().chain(&geometry.tool).enumerate() {
            let (body, frame, group) = if i < tool_start {
                (Body::Shape(i as u16), s.frame, 1 + s.frame as u8)
            } else {
                (Body::Tool((i - tool_start) as u8), FLANGE, 1 + dof as u8)
            };
            let sphere = match s.kind {
                ShapeKind::Sphere { radius_m } => Some((s.pose.translation, s.pose.translation, radius_m)),
                _ => None,
            };
            match s.capsule().or(sphere) {
                Some((a, b, r)) => shapes.push(capsule(body, s.name.clone(), [frame, frame], a, b, r, group)),
                None => shapes.push(RobotShape {
                    body,
                    name: s.name.clone(),
                    frames: [frame, frame],
                    a: s.pose.transform_point(enclosing_capsule(&s.kind).0),
                    b: s.pose.transform_point(enclosing_capsule(&s.kind).1),
                    radius: enclosing_capsule(&s.kind).2 + margin,
                    geom: convex_pair(s)?,
                    group,
                    moved_by: 0,
                    reach: [0.0; MAX_JOINTS],
                }),
            }
        }
        let tip_holder = match geometry.tool.last() {
            Some(s) if s.capsule().is_some() => Some(shapes.len() - 1),
            Some(s) if params.tip_exempt_m > 0.0 => {
                return Err(Error::param(
                    "tip_exempt_m",
                    format!(
                        "the last tool shape `{}` holds the tip and must be a capsule for the exemption",
                        s.name
                    ),
                ));
            }
            _ => None,
        };
        // Which joints move an end: the origin of joint frame k (index k + 1) moves with joints
        // 0..k, a point off it with 0..=k as well; the tip frame with all of them.
        let movers = |frame: usize, p: DVec3| -> usize {
            match frame {
                0 => 0,
                FLANGE => dof,
                f if p == DVec3::ZERO => f - 1,
                f => f,
            }
        };
        let extents: Vec<f64> = {
            let mut v = vec![0.0; shapes.len() - geometry.links.len() - geometry.tool.len()];
            v.extend(geometry.links.iter().chain(&geometry.tool).map(|s| s.core_extent_m()));
            v
        };
        // Link capsules run along the chain; every other shape reaches this far from its frame.
        let extents_max = extents.iter().copied().fold(0.0, f64::max)
            + shapes.iter().map(|s| s.a.length().max(s.b.length()) + s.radius).fold(0.0, f64::max);
        for (s, extent) in shapes.iter_mut().zip(extents) {
            match s.geom {
                Geom::Capsule => {
                    let ends = [(s.frames[0], s.a), (s.frames[1], s.b)];
                    s.moved_by = ends.iter().map(|&(f, p)| movers(f, p)).max().unwrap_or(0);
                    for j in 0..s.moved_by {
                        let end = |(f, p): (usize, DVec3)| {
                            if j < movers(f, p) { chain_dist(j, f) + p.length() } else { 0.0 }
                        };
                        s.reach[j] = end(ends[0]).max(end(ends[1]));
                    }
                }
                Geom::Convex { .. } => {
                    let f = s.frames[0];
                    s.moved_by = if f == FLANGE { dof } else { f };
                    for j in 0..s.moved_by {
                        s.reach[j] = chain_dist(j, f) + extent;
                    }
                }
            }
        }
        let base_box = robot.base.map(|b| {
            let f = b.footprint;
            let lo = DVec3::new(f.x_m[0], f.y_m[0], 0.0);
            let hi = DVec3::new(f.x_m[1], f.y_m[1], b.height_m);
            (0.5 * (lo + hi), 0.5 * (hi - lo))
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
                let pm = MeshBvh::new(&m.vertices, &m.triangles);
                let (lo, hi) = m.bounds().unwrap_or((DVec3::ZERO, DVec3::ZERO));
                let aabb = Aabb { lo, hi };
                scene_aabb = scene_aabb.union(&aabb);
                Some((pm, aabb))
            }
            _ => None,
        };
        let robot_radius_m = {
            let arm = robot.mount.translation.length() + offs.iter().sum::<f64>() + tip_off;
            let shape = extents_max + margin;
            let base = base_box.map_or(0.0, |(c, h)| (c.abs() + h).length());
            (arm + shape).max(base)
        };
        let mut model = CollisionModel {
            chain,
            mount: robot.mount,
            limits: robot.arm.limits(),
            params,
            geometry,
            shapes,
            base_box,
            self_adjust: 0.5 * params.self_margin_m - margin,
            robot_radius_m,
            self_pairs: Vec::new(),
            base_pairs: Vec::new(),
            matrix: Vec::new(),
            floor_exempt: Vec::new(),
            tip_holder,
            boxes,
            scene_aabb,
            mesh,
            obstacle_names: scene.obstacles.iter().map(|b| b.name.clone()).collect(),
            id: MODELS.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
        };
        model.choose_pairs(&robot.arm);
        Ok(model)
    }

    /// Whether robot shapes `i` and `j` (placed in one frame) come closer than the self margin
    /// (each grown by half of it).
    #[inline]
    fn pair_touches(&self, i: usize, j: usize, p: &Placed, q: &Placed) -> bool {
        let adj = self.self_adjust;
        // Closed form on the (enclosing) capsules: exact for capsule pairs, a filter otherwise.
        if segment_distance(p.a, p.b, q.a, q.b) > p.r + q.r + 2.0 * adj {
            return false;
        }
        let (p, q) = (p.grown(adj), q.grown(adj));
        match (&self.shapes[i].geom, &self.shapes[j].geom) {
            (Geom::Capsule, Geom::Capsule) => true,
            (Geom::Capsule, Geom::Convex { self_shape, .. }) => {
                capsule_convex(&p, &q.pose(), self_shape.as_ref())
            }
            (Geom::Convex { self_shape, .. }, Geom::Capsule) => {
                capsule_convex(&q, &p.pose(), self_shape.as_ref())
            }
            (Geom::Convex { self_shape: s, .. }, Geom::Convex { self_shape: t, .. }) => {
                query::intersection_test(&p.pose(), s.as_ref(), &q.pose(), t.as_ref()).unwrap_or(true)
            }
        }
    }

    /// Whether robot shape `i` (placed), grown by the scene margin (or by half the self margin,
    /// `self_class`), overlaps the box `cuboid` placed by `pose`.
    #[inline]
    fn touches_cuboid(&self, i: usize, p: &Placed, pose: &Pose, cuboid: &Cuboid, self_class: bool) -> bool {
        let p = if self_class { p.grown(self.self_adjust) } else { *p };
        match &self.shapes[i].geom {
            Geom::Capsule => capsule_cuboid(p, pose, cuboid),
            Geom::Convex { shape, self_shape, .. } => {
                let shape = if self_class { self_shape } else { shape };
                capsule_cuboid(p, pose, cuboid)
                    && query::intersection_test(&p.pose(), shape.as_ref(), pose, cuboid).unwrap_or(true)
            }
        }
    }

    /// The base box for self tests (grown by half the self margin): centre and half extents.
    fn base_box_self(&self) -> Option<(DVec3, DVec3)> {
        self.base_box.map(|(c, h)| (c, h + DVec3::splat(0.5 * self.params.self_margin_m)))
    }

    /// Whether robot shape `i` (placed) reaches below z = 0.
    #[inline]
    fn below_floor(&self, i: usize, p: &Placed) -> bool {
        if p.aabb.lo.z >= 0.0 {
            return false;
        }
        match &self.shapes[i].geom {
            Geom::Capsule => true,
            Geom::Convex { .. } if p.a.z.min(p.b.z) - p.r >= 0.0 => false,
            Geom::Convex { shape, .. } => match shape.as_support_map() {
                Some(sm) => sm.support_point(&p.pose(), -DVec3::Z).z < 0.0,
                None => true,
            },
        }
    }

    /// The self-collision matrix (MoveIt's SRDF rules): pairs on one rigid body or on
    /// neighbouring ones, pairs overlapping at the zero configuration and pairs overlapping in
    /// every one of [`SELF_PAIR_SAMPLES`] seeded random configurations are not checked.
    fn choose_pairs(&mut self, arm: &crate::robot::Arm) {
        let zero = self.place(&Joints::zeros(self.chain.dof()), &self.mount);
        let zero = zero.as_slice();
        let n = self.shapes.len();
        // Candidates: (i, j) with j = n for the base, and whether they touch at zero.
        let mut cand: Vec<(usize, usize, bool)> = Vec::new();
        let mut matrix = Vec::new();
        for i in 0..n {
            for j in i + 1..=n {
                let base = j == n;
                if base && self.base_box.is_none() {
                    continue;
                }
                let gj = if base { 0 } else { self.shapes[j].group };
                let b = if base { Body::Base } else { self.shapes[j].body };
                let rule = if self.shapes[i].group.abs_diff(gj) <= 1 {
                    PairRule::Adjacent
                } else {
                    cand.push((i, j, self.touch(i, j, zero)));
                    PairRule::Checked
                };
                matrix.push(SelfPair {
                    a: self.shapes[i].body,
                    b,
                    rule,
                    touching_samples: 0,
                    touching_at_zero: false,
                });
            }
        }
        let mut counts = vec![0u32; cand.len()];
        for q in random_joints(arm, SELF_PAIR_SAMPLES, SELF_PAIR_SEED) {
            let placed = self.place(&q, &self.mount);
            for (c, &(i, j, _)) in counts.iter_mut().zip(&cand) {
                if self.touch(i, j, placed.as_slice()) {
                    *c += 1;
                }
            }
        }
        for (m, (&(i, j, at_zero), &c)) in
            matrix.iter_mut().filter(|m| m.rule == PairRule::Checked).zip(cand.iter().zip(&counts))
        {
            m.touching_samples = c;
            m.touching_at_zero = at_zero;
            m.rule = if c as usize == SELF_PAIR_SAMPLES {
                PairRule::AlwaysTouching
            } else if at_zero {
                PairRule::TouchingAtZero
            } else if c == 0 {
                PairRule::CheckedNeverSeen
            } else {
                PairRule::Checked
            };
            if matches!(m.rule, PairRule::Checked | PairRule::CheckedNeverSeen) {
                if j == n {
                    self.base_pairs.push(i as u8);
                } else {
                    self.self_pairs.push((i as u8, j as u8));
                }
            }
        }
        self.matrix = matrix;
        self.floor_exempt = (0..n).map(|i| self.below_floor(i, &zero[i])).collect();
    }

    /// Whether shapes `i` and `j` (`j` = the number of shapes for the base box) overlap.
    fn touch(&self, i: usize, j: usize, placed: &[Placed]) -> bool {
        let p = &placed[i];
        let slack = self.self_adjust.max(0.0);
        if j == self.shapes.len() {
            let Some((c, h)) = self.base_box_self() else { return false };
            let bb = Aabb { lo: c - h, hi: c + h };
            return p.aabb.grown(slack).overlaps(&bb)
                && self.touches_cuboid(i, p, &Pose::from_translation(c), &Cuboid::new(h), true);
        }
        let q = &placed[j];
        p.aabb.grown(slack).overlaps(&q.aabb.grown(slack)) && self.pair_touches(i, j, p, q)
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
    pub fn limits(&self) -> &[[f64; 2]] {
        &self.limits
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

    /// Every robot–robot pair with its rule (checked or why not), in shape order.
    pub fn self_pair_matrix(&self) -> &[SelfPair] {
        &self.matrix
    }

    /// A body's name: a shape's (a link capsule's [`LINK_NAMES`] or the URDF link's, a tool
    /// shape's), `mobile base`, `floor`, the obstacle's, `workpiece`, or `invalid input`.
    pub fn name(&self, body: Body) -> &str {
        match body {
            Body::Link(_) | Body::Tool(_) | Body::Shape(_) => {
                self.shapes.iter().find(|s| s.body == body).map(|s| s.name.as_str()).unwrap_or("robot")
            }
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
    /// and, with `scene`, against the scene: [`Error::BadHome`] naming the two bodies that touch.
    pub fn check_home(&self, robot: &Robot, scene: bool) -> Result<()> {
        let robot_body = |b: Body| matches!(b, Body::Link(_) | Body::Tool(_) | Body::Shape(_) | Body::Base);
        match self.collides(&robot.home.base, &robot.home.arm) {
            None => Ok(()),
            Some(c) if !scene && !robot_body(c.b) => Ok(()),
            Some(c) => Err(Error::BadHome {
                robot: robot.name.clone(),
                message: format!(
                    "collides: {} (margin {} m): give the robot another home (`[home]` in its robot file; \
                     `--home-base`, `--home-deg`, a scene's `base_home`)",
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
    fn place(&self, q: &Joints, frame: &Iso3) -> Buf {
        let mut out = buf(self.shapes.len());
        self.place_into(q, frame, out.as_mut_slice());
        out
    }

    fn place_into(&self, q: &Joints, frame: &Iso3, out: &mut [Placed]) {
        let lf = self.chain.link_frames(q);
        let root = *frame;
        let world = |i: usize| -> Iso3 {
            match i {
                0 => root,
                FLANGE => root * lf.tip(),
                k => root * lf[k - 1],
            }
        };
        let tip = world(FLANGE);
        // A frame's origin is the translation of `root · frame`, the same numbers as the whole
        // product's, without its rotation (link capsules only need origins).
        let origin = |i: usize| -> DVec3 {
            match i {
                0 => root.translation,
                FLANGE => tip.translation,
                k => root.rotation * lf[k - 1].translation + root.translation,
            }
        };
        let end = |f: usize, p: DVec3| -> DVec3 {
            match f {
                FLANGE => tip.transform_point(p),
                _ if p == DVec3::ZERO => origin(f),
                _ => world(f).transform_point(p),
            }
        };
        for (o, s) in out.iter_mut().zip(&self.shapes) {
            *o = match &s.geom {
                Geom::Capsule => Placed::capsule(end(s.frames[0], s.a), end(s.frames[1], s.b), s.radius),
                Geom::Convex { pose, local, .. } => {
                    let f = s.frames[0];
                    let w = if f == FLANGE { tip } else { world(f) };
                    Placed::convex(
                        w * *pose,
                        *local,
                        w.transform_point(s.a),
                        w.transform_point(s.b),
                        s.radius,
                    )
                }
            };
        }
    }

    /// The first pair of overlapping bodies at base pose `base` and joints `q`, or `None`.
    ///
    /// Order of the tests (the first contact found is returned): base box, floor, self pairs,
    /// obstacles, workpiece. Joint limits are not checked here.
    pub fn collides(&self, base: &BasePose, q: &Joints) -> Option<Contact> {
        self.collides_at(base, q, None)
    }

    /// [`CollisionModel::collides`] while drilling `hole`: the bit (the last tool shape, a
    /// capsule) is left out of the workpiece test while its core lies within the hole's
    /// cylinder ([`Hole`]); everything else, the bit against obstacles included, is tested as
    /// usual.
    pub fn collides_at(&self, base: &BasePose, q: &Joints, hole: Option<&Hole>) -> Option<Contact> {
        self.collides_exempting(base, q, hole, self.params.tip_exempt_m)
    }

    /// The model's own number (no two models made in one process share it).
    pub fn id(&self) -> u64 {
        self.id
    }

    /// Whether nothing collides at base pose `base` and joints `q` while drilling `hole`
    /// ([`CollisionModel::collides_at`]), asked of `q` with every joint wrapped to (−π, π]:
    /// the geometry depends on the joints only modulo 2π, so an IK solution's turns all get one
    /// answer, and the answer is a function of the wrapped joints alone. The last question is
    /// remembered per thread: the turns of one branch come one after the other (IK lists them
    /// so), and half of the candidate configurations of the wing are such repeats.
    pub fn is_free(&self, base: &BasePose, q: &Joints, hole: Option<&Hole>) -> bool {
        let wrapped = q.map(crate::robot::wrap_angle);
        let key: FreeKey = (
            self.id,
            [base.x, base.y, base.yaw].map(f64::to_bits),
            std::array::from_fn(|i| wrapped.get(i).map_or(0, |v| v.to_bits())),
            hole.map(|h| {
                let [a, b, c] = h.point.to_array().map(f64::to_bits);
                let [d, e, f] = h.direction.to_array().map(f64::to_bits);
                [a, b, c, d, e, f, h.radius_m.to_bits()]
            }),
        );
        let slot = usize::from(hole.is_some());
        if let Some((k, free)) = LAST_FREE.with(|l| l.get()[slot])
            && k == key
        {
            return free;
        }
        let free = self.collides_at(base, &wrapped, hole).is_none();
        LAST_FREE.with(|l| {
            let mut last = l.get();
            last[slot] = Some((key, free));
            l.set(last);
        });
        free
    }

    /// [`CollisionModel::collides`] with the whole bit tested against the workpiece, even where
    /// [`CollisionParams::tip_exempt_m`] exempts its end (moves that never drill: whole-body
    /// moves between clusters).
    pub fn collides_strict(&self, base: &BasePose, q: &Joints) -> Option<Contact> {
        self.collides_exempting(base, q, None, 0.0)
    }

    fn collides_exempting(
        &self,
        base: &BasePose,
        q: &Joints,
        hole: Option<&Hole>,
        exempt: f64,
    ) -> Option<Contact> {
        if !(q.iter().all(|v| v.is_finite())
            && base.x.is_finite()
            && base.y.is_finite()
            && base.yaw.is_finite())
        {
            return Some(Contact { a: Body::InvalidInput, b: Body::InvalidInput });
        }
        // The robot-internal tests depend on the joints alone: the last joints' placement and
        // verdict are remembered per thread (a base path asks of one arm pose at every base
        // pose on its way).
        let key: LocalKey = (self.id, q.len(), std::array::from_fn(|i| q.get(i).map_or(0, |v| v.to_bits())));
        LAST_LOCAL.with(|cell| {
            let mut last = cell.borrow_mut();
            match last.as_mut() {
                Some((k, _, _)) if *k == key => {}
                // Placed again where the last ones were (the key holds the model, so the count).
                Some((k, local, internal)) if local.len() == self.shapes.len() => {
                    self.place_into(q, &self.mount, local.as_mut_slice());
                    *internal = self.internal_contact(local.as_slice());
                    *k = key;
                }
                _ => {
                    let local = self.place(q, &self.mount);
                    let internal = self.internal_contact(local.as_slice());
                    *last = Some((key, local, internal));
                }
            }
            let (_, local, internal) = last.as_ref().expect("just placed");
            if internal.is_some() {
                return *internal;
            }
            self.scene_contact(base, local.as_slice(), hole, exempt)
        })
    }

    /// The first contact of the robot with itself, its base box or the floor, its shapes
    /// placed in the base frame as `local`.
    fn internal_contact(&self, local: &[Placed]) -> Option<Contact> {
        let slack = self.self_adjust.max(0.0);
        if let Some((c, h)) = self.base_box_self() {
            let bb = Aabb { lo: c - h, hi: c + h };
            for &i in &self.base_pairs {
                let i = i as usize;
                let p = &local[i];
                if p.aabb.grown(slack).overlaps(&bb)
                    && self.touches_cuboid(i, p, &Pose::from_translation(c), &Cuboid::new(h), true)
                {
                    return Some(Contact { a: self.shapes[i].body, b: Body::Base });
                }
            }
        }
        // The floor is z = 0 in the base frame too.
        for (i, (p, skip)) in local.iter().zip(&self.floor_exempt).enumerate() {
            if !skip && self.below_floor(i, p) {
                return Some(Contact { a: self.shapes[i].body, b: Body::Floor });
            }
        }
        // Broad phase: shapes in disjoint boxes are apart (one box grows by a nanometre, far
        // more than the rounding of either test, so the answer is the narrow phase's).
        for &(i, j) in &self.self_pairs {
            let (i, j) = (i as usize, j as usize);
            let g = 0.5 * SELF_SLACK_M + slack;
            if !local[i].aabb.grown(g).overlaps(&local[j].aabb.grown(g)) {
                continue;
            }
            if self.pair_touches(i, j, &local[i], &local[j]) {
                return Some(Contact { a: self.shapes[i].body, b: self.shapes[j].body });
            }
        }
        None
    }

    /// The first contact of the robot, its shapes placed in the base frame as `local`, with
    /// the scene (obstacles, the workpiece) at base pose `base`.
    fn scene_contact(
        &self,
        base: &BasePose,
        local: &[Placed],
        hole: Option<&Hole>,
        exempt: f64,
    ) -> Option<Contact> {
        let base_iso = base.iso();
        // Scene tests in the world frame.
        let world = self.in_world(local, &base_iso);
        let all = world.iter().fold(Aabb::EMPTY, |all, p| all.union(&p.aabb));
        // The floor stage keeps the footprint as far from the scene.
        let base_world = self.base_in_world(&base_iso, self.params.base_margin_m);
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
            for (i, p) in world.iter().enumerate() {
                if p.aabb.overlaps(&ob.aabb) && self.touches_cuboid(i, p, &ob.pose, &ob.shape, false) {
                    return Some(Contact { a: self.shapes[i].body, b: Body::Obstacle(k as u32) });
                }
            }
        }
        if let Some((mesh, maabb)) = &self.mesh {
            if let Some((aabb, pose, cuboid)) = &base_world
                && aabb.overlaps(maabb)
                && mesh.any(
                    |n| n.aabb.intersects(&cuboid.compute_aabb(pose)),
                    |t| query::intersection_test(&Pose::IDENTITY, t, pose, cuboid).unwrap_or(true),
                )
            {
                return Some(Contact { a: Body::Base, b: Body::Workpiece });
            }
            if all.overlaps(maabb) {
                for (i, placed) in world.iter().enumerate() {
                    let Some(p) = self.against_workpiece(i, placed, hole, exempt) else { continue };
                    if !p.aabb.overlaps(maabb) {
                        continue;
                    }
                    let hit = match &self.shapes[i].geom {
                        Geom::Capsule => {
                            let cap = Capsule::new(p.a, p.b, p.r);
                            mesh_near_capsule(
                                &p,
                                mesh,
                                |_| false,
                                |t| {
                                    query::intersection_test(&Pose::IDENTITY, t, &Pose::IDENTITY, &cap)
                                        .unwrap_or(true)
                                },
                            )
                        }
                        // The enclosing capsule holds the shape: a triangle it misses, the shape
                        // misses; so does one in a node the shape is apart from.
                        Geom::Convex { shape, .. } => {
                            let pose = p.pose();
                            let own = own_extents(&p, shape.as_ref());
                            let apart = |n: &Node| {
                                node_gap(n, shape.as_ref(), &pose, &own, p.r, NEAR_SLACK_M) >= NEAR_SLACK_M
                            };
                            // A triangle outside the shape's extents along its own axes
                            // misses it; GJK for the others.
                            mesh_near_capsule(&p, mesh, apart, |t| {
                                own_gap(&own, t) < NEAR_SLACK_M
                                    && query::intersection_test(&Pose::IDENTITY, t, &pose, shape.as_ref())
                                        .unwrap_or(true)
                            })
                        }
                    };
                    if hit {
                        return Some(Contact { a: self.shapes[i].body, b: Body::Workpiece });
                    }
                }
            }
        }
        None
    }

    /// The smallest distance per pair class at base pose `base` and joints `q` (while drilling
    /// `hole`, the bit against the workpiece left out inside the hole's cylinder), between the
    /// shapes as they are, without margins: capsules and spheres exactly, boxes, cylinders and
    /// hulls through their shapes grown by half the self margin (0 when those touch, a lower
    /// bound). Pairs whose bounding boxes are farther apart than [`CLEARANCE_CAP_M`] are not
    /// measured. The floor counts for the arm and tool shapes that do not stand on it.
    pub fn clearance(&self, base: &BasePose, q: &Joints, hole: Option<&Hole>) -> Clearance {
        self.clearance_within(base, q, hole, CLEARANCE_CAP_M)
    }

    /// [`CollisionModel::clearance`] with the scene class measured only up to `scene_cap`
    /// (at most [`CLEARANCE_CAP_M`]): the scene value is then the smaller of it and the cap.
    /// A workpiece part farther than the cap is refused at the hierarchy's first nodes.
    pub fn clearance_within(
        &self,
        base: &BasePose,
        q: &Joints,
        hole: Option<&Hole>,
        scene_cap: f64,
    ) -> Clearance {
        let mut out = Clearance::CAP;
        out.scene_m = scene_cap.clamp(0.0, CLEARANCE_CAP_M);
        if !(q.iter().all(|v| v.is_finite())
            && base.x.is_finite()
            && base.y.is_finite()
            && base.yaw.is_finite())
        {
            return Clearance { scene_m: 0.0, self_m: 0.0, base_m: 0.0 };
        }
        let cap = CLEARANCE_CAP_M;
        let hs = 0.5 * self.params.self_margin_m;
        let local = self.place(q, &self.mount);
        let local = local.as_slice();
        // Self pairs and the base box, in the base frame.
        for &(i, j) in &self.self_pairs {
            let (i, j) = (i as usize, j as usize);
            if local[i].aabb.grown(cap).overlaps(&local[j].aabb) {
                out.self_m = out.self_m.min(self.pair_distance(i, j, &local[i], &local[j]));
            }
        }
        if let Some((c, h)) = self.base_box {
            let bb = Aabb { lo: c - h, hi: c + h };
            for &i in &self.base_pairs {
                let i = i as usize;
                if local[i].aabb.grown(cap).overlaps(&bb) {
                    let d = self.shape_distance(i, &local[i], &Pose::from_translation(c), &Cuboid::new(h));
                    out.self_m = out.self_m.min(d);
                }
            }
        }
        for (i, (p, skip)) in local.iter().zip(&self.floor_exempt).enumerate() {
            if !skip && p.aabb.lo.z < cap {
                let z = match &self.shapes[i].geom {
                    Geom::Capsule => p.a.z.min(p.b.z) - self.raw_radius(p),
                    Geom::Convex { self_shape, .. } => match self_shape.as_support_map() {
                        Some(sm) => sm.support_point(&p.pose(), -DVec3::Z).z + hs,
                        None => p.aabb.lo.z,
                    },
                };
                out.scene_m = out.scene_m.min(z.max(0.0));
            }
        }
        // Scene, in the world frame.
        let base_iso = base.iso();
        let n = self.shapes.len();
        let world = self.in_world(local, &base_iso);
        let base_world = self.base_in_world(&base_iso, 0.0);
        for ob in &self.boxes {
            for (i, p) in world.iter().enumerate() {
                if p.aabb.grown(cap).overlaps(&ob.aabb) {
                    out.scene_m = out.scene_m.min(self.shape_distance(i, p, &ob.pose, &ob.shape));
                }
            }
            if let Some((aabb, pose, cuboid)) = &base_world
                && aabb.grown(cap).overlaps(&ob.aabb)
            {
                let d = capped_distance(pose, cuboid, &ob.pose, &ob.shape);
                out.base_m = out.base_m.min(d);
            }
        }
        if let Some((mesh, maabb)) = &self.mesh {
            // Capsules first: their closed forms lower the best so far, which prunes the
            // convex shapes' GJK calls (the minimum is the same in any order).
            let convex_last = (0..n)
                .filter(|&i| matches!(self.shapes[i].geom, Geom::Capsule))
                .chain((0..n).filter(|&i| !matches!(self.shapes[i].geom, Geom::Capsule)));
            for i in convex_last {
                let p = &world[i];
                if self.drills(i, p, hole) {
                    continue;
                }
                if p.aabb.grown(cap).overlaps(maabb) {
                    // The triangles near enough to the shape's enclosing capsule (without the
                    // margin) to come nearer than the best so far: a capsule's distance is its
                    // segment's less its radius; a convex shape's is found by GJK on it grown by
                    // half the self margin, exact only where those are apart.
                    let raw = self.raw_radius(p);
                    out.scene_m = match &self.shapes[i].geom {
                        Geom::Capsule => mesh_nearest(
                            (p.a, p.b, raw),
                            mesh,
                            out.scene_m,
                            0.0,
                            |_, _| 0.0,
                            |_, d, _| d.max(0.0),
                        ),
                        Geom::Convex { self_shape, inner, .. } => {
                            let sm = self_shape.as_support_map();
                            let inner = inner.map(|(a, b, r)| (p.pos + p.rot * a, p.pos + p.rot * b, r));
                            let pose = p.pose();
                            // The shape (grown by half the self margin) `g` outside a node's
                            // box is at least `g + hs` from its triangles.
                            let own = own_extents(p, self_shape.as_ref());
                            let separation = |n: &Node, enough: f64| {
                                let g = node_gap(n, self_shape.as_ref(), &pose, &own, raw, enough - hs);
                                grown_distance(g, hs)
                            };
                            mesh_nearest((p.a, p.b, raw), mesh, out.scene_m, hs, separation, |t, _, best| {
                                // The inner capsule's distance bounds the shape's too.
                                if let Some((a, b, r)) = inner {
                                    let d = segment_triangle_distance(a, b, t) - r;
                                    if d > hs && d >= best - NODE_TIE_M {
                                        return best;
                                    }
                                }
                                // The shape (grown by half the self margin) on one side of the
                                // triangle's plane, `g` from it, is at least `g + hs` from it
                                // (as with nodes, one within NODE_TIE_M of the best is not
                                // measured: under a face parallel to the surface, every
                                // triangle is).
                                let gap = sm.map_or(0.0, |sm| plane_gap(sm, &pose, t)).max(own_gap(&own, t));
                                if gap > 0.0 && gap + hs >= best - NODE_TIE_M {
                                    return best;
                                }
                                // GJK may stop once the shapes are proved farther than the best.
                                let d = distance_within(
                                    &pose,
                                    self_shape.as_ref(),
                                    &Pose::IDENTITY,
                                    t,
                                    best - hs,
                                );
                                grown_distance(d, hs).max(0.0)
                            })
                        }
                    };
                }
            }
            if let Some((aabb, pose, cuboid)) = &base_world
                && aabb.grown(cap).overlaps(maabb)
            {
                let near = aabb.grown(cap);
                mesh.any(
                    |n| near.overlaps(&Aabb { lo: n.aabb.mins, hi: n.aabb.maxs }),
                    |t| {
                        out.base_m = out.base_m.min(capped_distance(pose, cuboid, &Pose::IDENTITY, t));
                        false
                    },
                );
            }
        }
        out
    }

    /// The base box in the world (when it is tested against the scene), grown by `m` along the
    /// floor: its bounding box (from its corners), pose and shape.
    fn base_in_world(&self, base_iso: &Iso3, m: f64) -> Option<(Aabb, Pose, Cuboid)> {
        let (c, h) = self.base_box.filter(|_| self.params.base_against_scene)?;
        let h = h + DVec3::new(m, m, 0.0);
        let corner = |sx: f64, sy: f64| base_iso.transform_point(c + DVec3::new(sx * h.x, sy * h.y, 0.0));
        let pts = [corner(-1.0, -1.0), corner(1.0, -1.0), corner(1.0, 1.0), corner(-1.0, 1.0)];
        let lo = pts.iter().fold(DVec3::splat(f64::INFINITY), |a, p| a.min(*p));
        let hi = pts.iter().fold(DVec3::splat(f64::NEG_INFINITY), |a, p| a.max(*p));
        let aabb = Aabb { lo: DVec3::new(lo.x, lo.y, c.z - h.z), hi: DVec3::new(hi.x, hi.y, c.z + h.z) };
        Some((aabb, Pose::from_parts(base_iso.transform_point(c), base_iso.rotation), Cuboid::new(h)))
    }

    /// The shapes placed in the base frame (`local`) moved to the world frame at `base_iso`.
    fn in_world(&self, local: &[Placed], base_iso: &Iso3) -> Buf {
        local.iter().zip(&self.shapes).map(|(p, s)| p.moved(base_iso, &s.geom)).collect()
    }

    /// Robot shape `i` (placed in the world) as the workpiece test sees it while drilling
    /// `hole`: none for the bit inside its hole's cylinder ([`CollisionModel::drills`]), the tip
    /// holder without the last `exempt` of its length (none when that is all of it).
    fn against_workpiece(&self, i: usize, p: &Placed, hole: Option<&Hole>, exempt: f64) -> Option<Placed> {
        if self.drills(i, p, hole) {
            return None;
        }
        let mut p = *p;
        if exempt > 0.0 && Some(i) == self.tip_holder {
            // The last tool shape, a capsule, holds the tip at its `b` end.
            let len = (p.b - p.a).length();
            if exempt >= len {
                return None;
            }
            p.b = p.a + (p.b - p.a) * ((len - exempt) / len);
            p.aabb = Aabb::of_capsule(p.a, p.b, p.r);
        }
        Some(p)
    }

    /// Whether robot shape `i` (placed in the world) is the bit drilling `hole`: the tip holder
    /// with its core inside the hole's cylinder (exempt from the workpiece).
    fn drills(&self, i: usize, p: &Placed, hole: Option<&Hole>) -> bool {
        Some(i) == self.tip_holder && hole.is_some_and(|h| h.holds(p.a) && h.holds(p.b))
    }

    /// A placed shape's capsule radius without the scene margin.
    fn raw_radius(&self, p: &Placed) -> f64 {
        (p.r - self.params.margin_m).max(0.0)
    }

    /// The distance of robot shape `i` (placed) from `other` at `pose`, without margins (see
    /// [`CollisionModel::clearance`]).
    fn shape_distance(&self, i: usize, p: &Placed, pose: &Pose, other: &dyn ParryShape) -> f64 {
        let d = match &self.shapes[i].geom {
            Geom::Capsule => {
                let cap = Capsule::new(p.a, p.b, self.raw_radius(p));
                capped_distance(&Pose::IDENTITY, &cap, pose, other)
            }
            Geom::Convex { self_shape, .. } => {
                let d = capped_distance(&p.pose(), self_shape.as_ref(), pose, other);
                grown_distance(d, 0.5 * self.params.self_margin_m)
            }
        };
        d.max(0.0)
    }

    /// The distance between robot shapes `i` and `j` (placed in one frame), without margins.
    fn pair_distance(&self, i: usize, j: usize, p: &Placed, q: &Placed) -> f64 {
        let hs = 0.5 * self.params.self_margin_m;
        match (&self.shapes[i].geom, &self.shapes[j].geom) {
            (Geom::Capsule, Geom::Capsule) => {
                (segment_distance(p.a, p.b, q.a, q.b) - self.raw_radius(p) - self.raw_radius(q)).max(0.0)
            }
            (Geom::Capsule, Geom::Convex { self_shape, .. }) => {
                grown_distance(self.shape_distance(i, p, &q.pose(), self_shape.as_ref()), hs)
            }
            (Geom::Convex { self_shape, .. }, Geom::Capsule) => {
                grown_distance(self.shape_distance(j, q, &p.pose(), self_shape.as_ref()), hs)
            }
            (Geom::Convex { self_shape: s, .. }, Geom::Convex { self_shape: t, .. }) => {
                let d = capped_distance(&p.pose(), s.as_ref(), &q.pose(), t.as_ref());
                grown_distance(d, 2.0 * hs)
            }
        }
    }

    /// How far any robot point moves when the base goes from `b0` to `b1` with the arm still: the
    /// translation plus the turn times the farthest a robot point can be from the base's origin,
    /// m.
    pub fn base_swept_bound_m(&self, b0: &BasePose, b1: &BasePose) -> f64 {
        let turn = crate::robot::wrap_angle(b1.yaw - b0.yaw).abs();
        (b1.x - b0.x).hypot(b1.y - b0.y) + turn * self.robot_radius_m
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
        self.segment_is_free_at(base, q0, q1, None)
    }

    /// [`CollisionModel::segment_is_free`] while drilling `hole` (see
    /// [`CollisionModel::collides_at`]).
    pub fn segment_is_free_at(&self, base: &BasePose, q0: &Joints, q1: &Joints, hole: Option<&Hole>) -> bool {
        let Some(n) = self.segment_steps(q0, q1) else { return false };
        if self.collides_at(base, q0, hole).is_some() || self.collides_at(base, q1, hole).is_some() {
            return false;
        }
        interior_coarse_to_fine(n, |i| {
            self.collides_at(base, &lerp(q0, q1, i as f64 / n as f64), hole).is_none()
        })
    }
}

/// Whether `free(i)` holds for every interior index `0 < i < n`, visited coarse to fine
/// (strides n/2, n/4, …, each index once), so that a sampled move that collides somewhere is
/// usually refused after a few tests. The ends are the caller's to test first.
pub fn interior_coarse_to_fine(n: usize, mut free: impl FnMut(usize) -> bool) -> bool {
    let mut stride = n.next_power_of_two();
    while stride > 1 {
        let half = stride / 2;
        if !(half..n).step_by(stride).all(&mut free) {
            return false;
        }
        stride = half;
    }
    true
}

/// The distance between two shapes up to [`CLEARANCE_CAP_M`] (the cap beyond; 0 when they
/// touch): parry's closest points with the cap as the search radius, which prunes a mesh's
/// far triangles.
fn capped_distance(p1: &Pose, g1: &dyn ParryShape, p2: &Pose, g2: &dyn ParryShape) -> f64 {
    match query::closest_points(p1, g1, p2, g2, CLEARANCE_CAP_M) {
        Ok(query::ClosestPoints::WithinMargin(a, b)) => (a - b).length().min(CLEARANCE_CAP_M),
        Ok(query::ClosestPoints::Disjoint) => CLEARANCE_CAP_M,
        Ok(query::ClosestPoints::Intersecting) | Err(_) => 0.0,
    }
}

/// The distance between two shapes when below `limit` (clamped to `[0, CLEARANCE_CAP_M]`):
/// GJK stops once it proves them farther, and the cap stands for any such distance; 0 when
/// they touch.
fn distance_within(p1: &Pose, g1: &dyn ParryShape, p2: &Pose, g2: &dyn ParryShape, limit: f64) -> f64 {
    let limit = limit.clamp(0.0, CLEARANCE_CAP_M);
    match query::closest_points(p1, g1, p2, g2, limit) {
        Ok(query::ClosestPoints::WithinMargin(a, b)) => (a - b).length().min(CLEARANCE_CAP_M),
        Ok(query::ClosestPoints::Disjoint) => CLEARANCE_CAP_M,
        Ok(query::ClosestPoints::Intersecting) | Err(_) => 0.0,
    }
}

/// The distance from a shape grown by `border` to `d`: the shape's own distance (0 while they touch,
/// a lower bound).
fn grown_distance(d: f64, border: f64) -> f64 {
    if d > 0.0 { d + border } else { 0.0 }
}

/// `q0 + s · (q1 − q0)`.
pub fn lerp(q0: &Joints, q1: &Joints, s: f64) -> Joints {
    q0.zip_map(q1, |a, b| a + s * (b - a))
}

/// A capsule enclosing a box, cylinder or hull, in its pose's coordinates: the segment along
/// the longest side of its bounding box through the box's centre, the radius the farthest
/// point's distance from it.
fn enclosing_capsule(kind: &ShapeKind) -> (DVec3, DVec3, f64) {
    let along = |c: DVec3, h: DVec3| -> (DVec3, DVec3) {
        let k = if h.x >= h.y && h.x >= h.z {
            DVec3::X
        } else if h.y >= h.z {
            DVec3::Y
        } else {
            DVec3::Z
        };
        (c - k * h, c + k * h)
    };
    match kind {
        ShapeKind::Capsule { a, b, radius_m } => (*a, *b, *radius_m),
        ShapeKind::Sphere { radius_m } => (DVec3::ZERO, DVec3::ZERO, *radius_m),
        ShapeKind::Cuboid { half_extents_m: h } => {
            let (a, b) = along(DVec3::ZERO, *h);
            let r = (h.length_squared() - (b * b).max_element()).max(0.0).sqrt();
            (a, b, r)
        }
        ShapeKind::Cylinder { radius_m, half_length_m } => {
            let h = DVec3::new(*radius_m, *radius_m, *half_length_m);
            if half_length_m >= radius_m {
                (DVec3::new(0.0, 0.0, -half_length_m), DVec3::new(0.0, 0.0, *half_length_m), *radius_m)
            } else {
                let (a, b) = along(DVec3::ZERO, h);
                (a, b, radius_m.hypot(*half_length_m))
            }
        }
        ShapeKind::ConvexHull { points } => {
            let lo = points.iter().fold(DVec3::splat(f64::INFINITY), |m, p| m.min(*p));
            let hi = points.iter().fold(DVec3::splat(f64::NEG_INFINITY), |m, p| m.max(*p));
            let (a, b) = along(0.5 * (lo + hi), 0.5 * (hi - lo));
            let r = points.iter().map(|p| segment_distance(*p, *p, a, b)).fold(0.0, f64::max);
            (a, b, r)
        }
    }
}

/// `inner` is in the coordinates of the shape's own pose (its frame's `shape_pose`).
fn convex_geom(
    pose: Iso3,
    shape: SharedShape,
    self_shape: SharedShape,
    (shape_pose, inner): (Iso3, Option<(DVec3, DVec3, f64)>),
) -> Geom {
    let aabb = shape.compute_local_aabb();
    let local = (0.5 * (aabb.mins + aabb.maxs), 0.5 * (aabb.maxs - aabb.mins));
    // From the shape's coordinates to those of `pose` (they differ for cylinders).
    let to_pose = pose.inverse() * shape_pose;
    let inner = inner.map(|(a, b, r)| (to_pose.transform_point(a), to_pose.transform_point(b), r));
    Geom::Convex { pose, shape, self_shape, local, inner }
}

/// A capsule holding a box, cylinder or hull (in its own coordinates) whose segment is the
/// enclosing capsule's ([`enclosing_capsule`]) shortened at each end by that capsule's radius
/// (by at most half its length), its radius the farthest the shape gets from it; `None` for
/// other shapes and where that leaves no segment.
fn inner_capsule(kind: &ShapeKind) -> Option<(DVec3, DVec3, f64)> {
    let (a, b, r) = enclosing_capsule(kind);
    let len = (b - a).length();
    if len <= 0.0 || r <= 0.0 {
        return None;
    }
    let s = r.min(0.5 * len);
    let dir = (b - a) / len;
    let (ia, ib) = (a + dir * s, b - dir * s);
    let farthest = |pts: &[DVec3]| pts.iter().map(|p| segment_distance(*p, *p, ia, ib)).fold(0.0, f64::max);
    let radius = match kind {
        ShapeKind::Cuboid { half_extents_m: h } => {
            let corners: Vec<DVec3> = (0..8)
                .map(|k| DVec3::new(h.x, h.y, h.z) * DVec3::new(sign(k, 0), sign(k, 1), sign(k, 2)))
                .collect();
            farthest(&corners)
        }
        // Along its axis (the enclosing segment runs along z when the cylinder is long): every
        // rim point is `hypot(radius, s)` from the nearer end of the shortened segment.
        ShapeKind::Cylinder { radius_m, half_length_m } if half_length_m >= radius_m => radius_m.hypot(s),
        ShapeKind::ConvexHull { points } => farthest(points),
        _ => return None,
    };
    Some((ia, ib, radius))
}

/// ±1 by bit `bit` of `k`.
fn sign(k: usize, bit: usize) -> f64 {
    if k >> bit & 1 == 1 { 1.0 } else { -1.0 }
}

fn capsule_convex(p: &Placed, pose: &Pose, shape: &dyn ParryShape) -> bool {
    let cap = Capsule::new(p.a, p.b, p.r);
    query::intersection_test(&Pose::IDENTITY, &cap, pose, shape).unwrap_or(true)
}

fn capsule_cuboid(p: Placed, pose: &Pose, cuboid: &Cuboid) -> bool {
    let cap = Capsule::new(p.a, p.b, p.r);
    query::intersection_test(&Pose::IDENTITY, &cap, pose, cuboid).unwrap_or(true)
}

/// The axes of `p`'s frame in the world, each with the least and greatest projection on it of
/// `shape` placed there (from its local bounding box).
fn own_extents(p: &Placed, shape: &dyn ParryShape) -> [(DVec3, f64, f64); 3] {
    let b = shape.compute_local_aabb();
    [DVec3::X, DVec3::Y, DVec3::Z].map(|u| {
        let e = p.rot * u;
        let (o, lo, hi) = (e.dot(p.pos), u.dot(b.mins), u.dot(b.maxs));
        (e, o + lo, o + hi)
    })
}

/// A lower bound of the distance between the convex `shape` at `pose` (`own`: its frame's
/// axes with its extents along them, [`own_extents`]) and the triangles of node `n`, proved
/// `enough` or more where it is: by projections on the node's axes and the shape's, then (a
/// node over [`GJK_NODE_TRIANGLES`] or more) by GJK on the node's oriented box. A node larger
/// than `size` (the shape's enclosing radius) is measured on the shape's axes alone (its
/// support points seldom separate it; its children are measured in full): the drill housing's
/// flat face a bit's length above the surface clears the coarse wing's nodes that way, where
/// the enclosing capsule's round end reaches into them.
fn node_gap(
    n: &Node,
    shape: &dyn ParryShape,
    pose: &Pose,
    own: &[(DVec3, f64, f64); 3],
    size: f64,
    enough: f64,
) -> f64 {
    let b = n.oriented;
    let Some(sm) = shape.as_support_map() else { return 0.0 };
    if b.radius() > size {
        return b.separation_along(own, enough);
    }
    let g = b.separation(|d| sm.support_point(pose, d), own, enough);
    if g >= enough || n.span < GJK_NODE_TRIANGLES {
        return g;
    }
    let Some((at, cuboid)) = b.cuboid() else { return g };
    match query::closest_points(pose, shape, &at, &cuboid, enough.max(0.0)) {
        Ok(query::ClosestPoints::Disjoint) => enough,
        Ok(query::ClosestPoints::WithinMargin(x, y)) => g.max((x - y).length()),
        _ => g,
    }
}

/// Nodes over fewer triangles than this are not measured by GJK in [`node_gap`]: their
/// triangles' own tests cost about as much.
const GJK_NODE_TRIANGLES: usize = 16;

/// How far triangle `t` lies outside a shape's extents along its own axes (`own`,
/// [`own_extents`]; 0 when it overlaps them along all three): a lower bound of their distance.
fn own_gap(own: &[(DVec3, f64, f64); 3], t: &Triangle) -> f64 {
    own.iter().fold(0.0f64, |gap, &(e, least, most)| {
        let (a, b, c) = (e.dot(t.a), e.dot(t.b), e.dot(t.c));
        gap.max(a.min(b).min(c) - most).max(least - a.max(b).max(c))
    })
}

/// Slack of [`mesh_near_capsule`]'s node test, m: far below any margin, far above rounding.
const NEAR_SLACK_M: f64 = 1e-6;

/// Whether `hit` holds for a triangle of `mesh` that may touch the capsule of `p` (the mesh's
/// frame is the world's).
///
/// Culling by the capsule's bounding box alone (parry's mesh queries) lets a long slanted link
/// near a fine mesh through to every triangle in its box: 10⁵ of them on the wing at CAD
/// resolution. A node here must also come within the capsule's radius of its segment (by the
/// node's oriented box), and not be `apart` from the shape the capsule holds (a convex shape:
/// [`node_gap`]), so the triangles tested are those near the shape; each is tested as parry's
/// mesh test does (triangle first), so the answers are parry's.
fn mesh_near_capsule(
    p: &Placed,
    mesh: &MeshBvh,
    apart: impl Fn(&Node) -> bool,
    hit: impl Fn(&Triangle) -> bool,
) -> bool {
    let cap_box = Capsule::new(p.a, p.b, p.r).compute_aabb(&Pose::IDENTITY);
    let reach = p.r + NEAR_SLACK_M;
    let reach2 = reach * reach;
    mesh.any(
        |n| {
            n.aabb.intersects(&cap_box)
                && n.oriented.segment_distance_squared_within(p.a, p.b, reach).is_some_and(|d| d <= reach2)
                && !apart(&n)
        },
        // The closed-form distance first: GJK only for triangles the capsule may touch.
        |t| segment_triangle_within(p.a, p.b, t, reach) && hit(t),
    )
}

/// The smallest `exact(t)` over the triangles `t` of `mesh` that may come nearer than `best`
/// to a shape inside the capsule `a`–`b` of radius `r` (`best` when none does). `exact` must
/// be at least the capsule's own distance (its segment's less `r`) wherever that is above
/// `floor`: nodes and triangles whose capsule distance is at least the best so far and above
/// `floor` are skipped, so the answer is the minimum over every triangle, found by visiting
/// the near ones.
fn mesh_nearest(
    (a, b, r): (DVec3, DVec3, f64),
    mesh: &MeshBvh,
    best: f64,
    floor: f64,
    separation: impl Fn(&Node, f64) -> f64,
    exact: impl Fn(&Triangle, f64, f64) -> f64,
) -> f64 {
    let best = std::cell::Cell::new(best);
    // A node whose lower bound `lb` leaves it this open may hold a triangle nearer than the
    // best; one within NODE_TIE_M of it is not visited (the surface under a face parallel to
    // it: every triangle as near as the nearest).
    let open = |lb: f64| lb < best.get() - NODE_TIE_M || lb <= floor;
    mesh.any_nearest_first(
        |n| {
            let reach = r + best.get().max(floor) + NEAR_SLACK_M;
            let grow = DVec3::splat(reach);
            if !(a.min(b).cmple(n.aabb.maxs + grow).all() && a.max(b).cmpge(n.aabb.mins - grow).all()) {
                return None;
            }
            // The node's distance from the capsule and the shape's separation from the node:
            // lower bounds of its triangles'.
            let near = n.oriented.segment_distance_squared_within(a, b, reach)?;
            if !open(near.sqrt() - r) {
                return None;
            }
            let enough = (best.get() - NODE_TIE_M).max(floor + NEAR_SLACK_M);
            open(separation(&n, enough)).then_some(near)
        },
        |t| {
            // One closed form refuses most of a fine mesh's triangles near the shape.
            let (c, rad) = enclosing_sphere(t);
            let coarse = segment_distance(a, b, c, c) - rad - r;
            if best.get() <= 0.0 || (coarse >= best.get() && coarse > floor) {
                return false;
            }
            let lower = segment_triangle_distance(a, b, t) - r;
            if lower < best.get() || lower <= floor {
                best.set(best.get().min(exact(t, lower, best.get())));
            }
            false
        },
    );
    best.get()
}

/// How near to the best so far a node's lower bound may come and the node still be left out
/// by [`mesh_nearest`], m: the distance it finds is the smallest to within this.
const NODE_TIE_M: f64 = 1e-9;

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

/// The distance from segment `a`–`b` to triangle `t` (a degenerate triangle: to its edges).
pub fn segment_triangle_distance(a: DVec3, b: DVec3, t: &Triangle) -> f64 {
    let [p, q, r] = [t.a, t.b, t.c];
    let n = (q - p).cross(r - p);
    let (da, db) = (n.dot(a - p), n.dot(b - p));
    // Whether `x` projects onto the triangle (along its normal).
    let inside = |x: DVec3| [(p, q), (q, r), (r, p)].iter().all(|&(u, v)| (v - u).cross(x - u).dot(n) >= 0.0);
    // The segment crosses the plane: at a point inside the triangle, they meet.
    if da * db <= 0.0 && da != db && inside(a + (b - a) * (da / (da - db))) {
        return 0.0;
    }
    let edges = [(p, q), (q, r), (r, p)].map(|(u, v)| segment_distance(a, b, u, v));
    // An end whose projection falls outside the triangle is nearest one of its edges, which
    // are no nearer to it than to the whole segment: only ends over the face count.
    let len = n.length();
    let over_face = |x: DVec3, d: f64| if inside(x) && len > 0.0 { d.abs() / len } else { f64::INFINITY };
    edges.into_iter().chain([over_face(a, da), over_face(b, db)]).fold(f64::INFINITY, f64::min)
}

/// How far the convex shape `sm` at `pose` lies beyond the plane of triangle `t` on either
/// side (0 when it meets the plane or the triangle is degenerate): a lower bound of their
/// distance.
fn plane_gap(sm: &dyn SupportMap, pose: &Pose, t: &Triangle) -> f64 {
    let Some(n) = (t.b - t.a).cross(t.c - t.a).try_normalize() else { return 0.0 };
    let o = n.dot(t.a);
    let above = n.dot(sm.support_point(pose, -n)) - o;
    let below = o - n.dot(sm.support_point(pose, n));
    above.max(below).max(0.0)
}

/// A sphere holding triangle `t`: about its centroid, through its farthest corner.
fn enclosing_sphere(t: &Triangle) -> (DVec3, f64) {
    let c = (t.a + t.b + t.c) / 3.0;
    (c, (t.a - c).length().max((t.b - c).length()).max((t.c - c).length()))
}

/// Whether segment `a`–`b` comes within `reach` of triangle `t`
/// ([`segment_triangle_distance`] `<= reach`, the same answer): a segment whose ends lie on
/// one side of the triangle's plane, both farther than `reach` from it, is refused from the
/// plane alone, one farther than `reach` from the triangle's enclosing sphere from the sphere.
pub fn segment_triangle_within(a: DVec3, b: DVec3, t: &Triangle, reach: f64) -> bool {
    let n = (t.b - t.a).cross(t.c - t.a);
    let (da, db) = (n.dot(a - t.a), n.dot(b - t.a));
    // |d| / |n| is the distance from the plane; compared squared, without a root.
    let far = reach.max(0.0).powi(2) * n.length_squared();
    if da * db > 0.0 && da * da > far && db * db > far {
        return false;
    }
    // Nor can it where it passes farther from the triangle's enclosing sphere.
    let (c, rad) = enclosing_sphere(t);
    if segment_distance(a, b, c, c) > reach + rad {
        return false;
    }
    segment_triangle_distance(a, b, t) <= reach
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::{RollStep, presets, random_joints};
    use crate::task::scenarios;

    /// The paper's robot, the wing scene's model and the same scene's without its workpiece.
    fn wing_models() -> (crate::robot::Robot, CollisionModel, CollisionModel) {
        let robot = presets::preset("vs087-ridgeback-drill").unwrap();
        let scene = scenarios::wing_scene();
        let mut bare = scene.clone();
        bare.workpiece = None;
        let model = CollisionModel::new(&robot, &scene, CollisionParams::default()).unwrap();
        let without = CollisionModel::new(&robot, &bare, CollisionParams::default()).unwrap();
        (robot, model, without)
    }

    /// The workpiece part of [`CollisionModel::clearance`] the long way: every shape against
    /// every triangle by parry's distance (no closed form, no bound, no pruning).
    fn workpiece_clearance_by_scan(
        m: &CollisionModel,
        base: &BasePose,
        q: &Joints,
        hole: Option<&Hole>,
    ) -> f64 {
        let world = m.in_world(&m.place(q, &m.mount), &base.iso());
        let (mesh, _) = m.mesh.as_ref().expect("a workpiece");
        let mut best = CLEARANCE_CAP_M;
        for (i, p) in world.iter().enumerate() {
            if m.drills(i, p, hole) {
                continue;
            }
            mesh.any(
                |_| true,
                |t| {
                    best = best.min(m.shape_distance(i, p, &Pose::IDENTITY, t));
                    false
                },
            );
        }
        best
    }

    #[test]
    fn the_pruned_workpiece_clearance_is_the_scan_of_every_triangle() {
        let (robot, model, without) = wing_models();
        // Configurations near the wing: the tool on the holes' axes 0–6 cm out (at the hole
        // itself, drilling it), from a base facing the front; random ones around it.
        let task = scenarios::wing();
        let base = BasePose::new(-0.75, 0.0, 0.0);
        let mut cases: Vec<(Joints, Option<Hole>)> = Vec::new();
        for t in task.targets.iter().filter(|t| t.direction.x > 0.0).step_by(29) {
            let hole = Hole { point: t.position, direction: t.direction, radius_m: 0.01 };
            for s in [0.0, 0.01, 0.03, 0.06] {
                let tip = t.position - s * t.direction;
                for c in robot.ik_target(&base, tip, t.direction, RollStep::with_samples(6)) {
                    cases.push((c.joints, (s == 0.0).then_some(hole)));
                }
            }
        }
        cases.extend(random_joints(&robot.arm, 300, 7).into_iter().map(|q| (q, None)));
        let mut near = 0;
        for (q, hole) in &cases {
            let got = model.clearance(&base, q, hole.as_ref()).scene_m;
            let rest = without.clearance(&base, q, hole.as_ref()).scene_m;
            let scan = workpiece_clearance_by_scan(&model, &base, q, hole.as_ref());
            let want = rest.min(scan);
            assert!((got - want).abs() < 1e-9, "{q:?}: {got} m, the scan gives {want} m");
            near += usize::from(scan < rest && scan < CLEARANCE_CAP_M);
        }
        assert!(near > 500, "the workpiece decided only {near} of {} clearances", cases.len());
    }

    /// Whether the workpiece is hit, the long way: every shape (the bit as the model exempts it)
    /// against every triangle by parry's intersection test (no node, no bound, no pruning).
    fn workpiece_contact_by_scan(
        m: &CollisionModel,
        base: &BasePose,
        q: &Joints,
        hole: Option<&Hole>,
    ) -> bool {
        let world = m.in_world(&m.place(q, &m.mount), &base.iso());
        let (mesh, _) = m.mesh.as_ref().expect("a workpiece");
        world.iter().enumerate().any(|(i, p)| {
            let Some(p) = m.against_workpiece(i, p, hole, m.params.tip_exempt_m) else { return false };
            mesh.any(
                |_| true,
                |t| {
                    match &m.shapes[i].geom {
                        Geom::Capsule => query::intersection_test(
                            &Pose::IDENTITY,
                            t,
                            &Pose::IDENTITY,
                            &Capsule::new(p.a, p.b, p.r),
                        ),
                        Geom::Convex { shape, .. } => {
                            query::intersection_test(&Pose::IDENTITY, t, &p.pose(), shape.as_ref())
                        }
                    }
                    .unwrap_or(true)
                },
            )
        })
    }

    #[test]
    fn the_pruned_workpiece_test_is_the_scan_of_every_triangle() {
        // The tool on the holes' axes from 6 cm out to 2 cm past the surface (at the hole,
        // drilling it: the housing's flat face a bit's length above the surface), and random
        // configurations. A contact counts when the model without the workpiece has none.
        let (robot, model, without) = wing_models();
        let task = scenarios::wing();
        let mut cases: Vec<(BasePose, Joints, Option<Hole>)> = Vec::new();
        // The default plan's three base poses.
        let bases = [(-0.81, 0.31, -3.2f64), (-0.79, -0.59, 24.0), (1.11, -0.10, 180.0)];
        for base in bases.map(|(x, y, yaw)| BasePose::new(x, y, yaw.to_radians())) {
            for t in task.targets.iter().step_by(43) {
                let hole = Hole { point: t.position, direction: t.direction, radius_m: 0.01 };
                for s in [-0.02, -0.005, 0.0, 0.002, 0.01, 0.03, 0.06] {
                    let tip = t.position - s * t.direction;
                    for c in robot.ik_target(&base, tip, t.direction, RollStep::with_samples(6)) {
                        cases.push((base, c.joints, (s <= 0.0).then_some(hole)));
                    }
                }
            }
            cases.extend(random_joints(&robot.arm, 300, 8).into_iter().map(|q| (base, q, None)));
        }
        let (mut contacts, mut free) = (0, 0);
        for (base, q, hole) in &cases {
            if without.collides_at(base, q, hole.as_ref()).is_some() {
                continue;
            }
            let got = model.collides_at(base, q, hole.as_ref());
            let scan = workpiece_contact_by_scan(&model, base, q, hole.as_ref());
            assert_eq!(got.is_some(), scan, "{base:?} {q:?} {hole:?}: the model says {got:?}");
            if scan {
                contacts += 1;
            } else {
                free += 1;
            }
        }
        assert!(
            contacts > 300 && free > 300,
            "{contacts} workpiece contacts, {free} free of {}",
            cases.len()
        );
    }

    #[test]
    fn segment_triangle_within_agrees_with_the_distance() {
        let t = Triangle::new(DVec3::ZERO, DVec3::X, DVec3::Y);
        let mut rng = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            (rng >> 11) as f64 / (1u64 << 53) as f64 * 3.0 - 1.0
        };
        for _ in 0..20_000 {
            let a = DVec3::new(next(), next(), next());
            let b = DVec3::new(next(), next(), next());
            let reach = 0.5 * (next() + 1.0);
            assert_eq!(
                segment_triangle_within(a, b, &t, reach),
                segment_triangle_distance(a, b, &t) <= reach,
                "{a} {b} {reach}"
            );
        }
    }
}
