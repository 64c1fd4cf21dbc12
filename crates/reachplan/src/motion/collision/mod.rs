//! The collision model: the robot as capsules, spheres, boxes, cylinders and convex hulls and a
//! box for the base, the scene as boxes and a triangle mesh.
//!
//! - **Input**: a [`Robot`], a [`Scene`](crate::task::Scene) and [`CollisionParams`]; the
//!   robot's shapes are its own [`Robot::geometry`] (data of the robot description: presets
//!   carry theirs, a robot file may give a `[geometry]` section, a URDF's `<collision>`
//!   elements come through [`RobotGeometry::from_shapes`], the rest is
//!   [`RobotGeometry::derived`]; see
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
//!   ([`PairRule::TouchingAtZero`]: touching by construction) — except a tool shape against an
//!   arm shape read from a mesh, whose hull fills the mesh's hollows: such a pair is checked on
//!   the mesh's triangles ([`PairRule::CheckedOnMesh`]; with the paper's drill on a Stäubli
//!   RX160, its housing overlapped link 4's hull at zero and, left out, went 38.9 mm into link 4's
//!   mesh in the plan, by Pinocchio + Coal and by the tests' own verifier). Unlike MoveIt, a pair that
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
//!
//! The files, each importing only those before it (and this one): `shapes` (the shapes as
//! tested and placed, the closed forms), `build` (the model from a robot and a scene), `place`
//! (the robot's shapes at a configuration), `workpiece` (the mesh hierarchy's pruned queries),
//! `contact` (the overlap tests), `self_pairs` (the self-collision matrix, found with the overlap
//! tests), `clearance` (the distances), `segment` (straight joint-space moves) and `fold` (a
//! compact collision-free home for an arm with none).

mod build;
mod clearance;
mod contact;
mod fold;
mod place;
mod segment;
mod self_pairs;
mod shapes;

#[cfg(test)]
mod tests;
mod workpiece;

use glam::DVec3;
use serde::{Deserialize, Serialize};

use super::mesh_bvh::MeshBvh;
use crate::error::{Error, Result};
pub use crate::robot::geometry::{
    LINK_NAMES, MAX_LINK_SHAPES, MAX_TOOL_CAPSULES, MAX_TOOL_SHAPES, RobotGeometry,
};
use crate::robot::{Iso3, Joints, Robot, SerialChain};
pub use clearance::{CLEARANCE_CAP_M, Clearance};
pub use fold::{FOLD_SAMPLES, FOLD_SEED, FOLD_SLACK_M};
pub use segment::{MAX_SEGMENT_STEPS, interior_coarse_to_fine, lerp};
pub use self_pairs::{PairRule, SELF_PAIR_SAMPLES, SELF_PAIR_SEED, SelfPair};
pub use shapes::segment_distance;
use shapes::{Aabb, RobotShape, SceneBox};
pub use workpiece::{segment_triangle_distance, segment_triangle_within};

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
    /// A scene obstacle box (index into [`Scene::obstacles`](crate::task::Scene::obstacles)).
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
    /// Pairs checked on a mesh's own triangles ([`PairRule::CheckedOnMesh`]).
    exact_pairs: Vec<(u8, u8)>,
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

impl CollisionModel {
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

    /// The model's own number (no two models made in one process share it).
    pub fn id(&self) -> u64 {
        self.id
    }
}
