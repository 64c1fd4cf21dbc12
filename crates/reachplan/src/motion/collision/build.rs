//! The model built from a robot and a scene: the robot's shapes with their margins and
//! swept-distance reach, the base box, the obstacle boxes and the workpiece's hierarchy.
//! Uses `shapes`; the self-collision matrix is found last (`self_pairs`).

use glam::{DQuat, DVec3};
use parry3d_f64::math::Pose;
use parry3d_f64::shape::{Cuboid, SharedShape};

use super::shapes::{Aabb, Geom, RobotShape, SceneBox, convex_geom, enclosing_capsule, inner_capsule};
use super::{Body, CollisionModel, CollisionParams};
use crate::error::{Error, Result};
use crate::motion::mesh_bvh::MeshBvh;
use crate::robot::geometry::{FLANGE, LINK_NAMES, RobotGeometry};
use crate::robot::{Iso3, MAX_JOINTS, Robot, SerialChain, Shape, ShapeKind};
use crate::task::Scene;

/// Numbers the collision models of a process.
pub(super) static MODELS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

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
        let mut shapes = link_capsules(&geometry, dof, margin);
        for (i, s) in geometry.links.iter().chain(&geometry.tool).enumerate() {
            shapes.push(own_shape(s, i, &geometry, dof, &params)?);
        }
        let tip_holder = tip_holder(&geometry, shapes.len(), &params)?;
        let along = ChainOffsets::of(&chain);
        let extents_max = set_reach(&mut shapes, &geometry, &along, dof);
        let base_box = robot.base.map(|b| b.body_box());
        let (boxes, mut scene_aabb) = obstacle_boxes(scene)?;
        let mesh = workpiece_bvh(scene)?;
        if let Some((_, aabb)) = &mesh {
            scene_aabb = scene_aabb.union(aabb);
        }
        let robot_radius_m = {
            let arm = robot.mount.translation.length() + along.offs.iter().sum::<f64>() + along.tip_off;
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
            exact_pairs: Vec::new(),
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
}

/// Distances along the chain: each joint frame's offset from the one before, and the tip's from
/// the last.
struct ChainOffsets {
    offs: Vec<f64>,
    tip_off: f64,
}

impl ChainOffsets {
    fn of(chain: &SerialChain) -> Self {
        ChainOffsets {
            offs: chain.joints.iter().map(|j| j.origin.translation.length()).collect(),
            tip_off: chain.tip.translation.length(),
        }
    }

    /// Distance along the chain from joint frame `j`'s origin to frame `frame`'s origin
    /// (0 = root, `k + 1` = joint frame `k`, [`FLANGE`] = tip).
    fn to_frame(&self, j: usize, frame: usize) -> f64 {
        match frame {
            0 => 0.0,
            FLANGE => self.offs[j + 1..].iter().sum::<f64>() + self.tip_off,
            f => self.offs.get(j + 1..f).map_or(0.0, |o| o.iter().sum::<f64>()),
        }
    }
}

/// A capsule shape (its reach set later by [`set_reach`]), its radius grown by the scene margin.
fn capsule(
    body: Body,
    name: String,
    frames: [usize; 2],
    (a, b, r): (DVec3, DVec3, f64),
    group: u8,
    margin: f64,
) -> RobotShape {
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
        exact: None,
    }
}

/// The link capsules of the capsule-per-link geometry, for the frames without a shape of their own.
fn link_capsules(geometry: &RobotGeometry, dof: usize, margin: f64) -> Vec<RobotShape> {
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
                (DVec3::ZERO, DVec3::ZERO, r),
                1 + f as u8,
                margin,
            ));
        }
    }
    shapes
}

/// Arm shape or tool shape `i` (counting the arm's first, then the tool's): a capsule for
/// capsules and spheres, else a convex shape with its margins.
fn own_shape(
    s: &Shape,
    i: usize,
    geometry: &RobotGeometry,
    dof: usize,
    params: &CollisionParams,
) -> Result<RobotShape> {
    let margin = params.margin_m;
    let tool_start = geometry.links.len();
    let (body, frame, group) = if i < tool_start {
        (Body::Shape(i as u16), s.frame, 1 + s.frame as u8)
    } else {
        (Body::Tool((i - tool_start) as u8), FLANGE, 1 + dof as u8)
    };
    let sphere = match s.kind {
        ShapeKind::Sphere { radius_m } => Some((s.pose.translation, s.pose.translation, radius_m)),
        _ => None,
    };
    Ok(match s.capsule().or(sphere) {
        Some(abr) => capsule(body, s.name.clone(), [frame, frame], abr, group, margin),
        None => {
            // A hull of many vertices is tested as a simpler one grown to hold it.
            let original = s;
            let (simple, grow) = simplified(s);
            let s = simple.as_ref().unwrap_or(s);
            let (pose, shape) = convex_shape(s, margin + grow)?;
            let (_, self_shape) = convex_shape(s, 0.5 * params.self_margin_m + grow)?;
            let exact = mesh_shape(original);
            let (a, b, r) = enclosing_capsule(&s.kind);
            let inner = inner_capsule(&s.kind).map(|(a, b, r)| (a, b, r + grow));
            RobotShape {
                body,
                name: s.name.clone(),
                frames: [frame, frame],
                a: s.pose.transform_point(a),
                b: s.pose.transform_point(b),
                radius: r + grow + margin,
                geom: convex_geom(pose, shape, self_shape, (s.pose, inner)),
                group,
                moved_by: 0,
                reach: [0.0; MAX_JOINTS],
                exact,
            }
        }
    })
}

/// The triangles of the mesh a hull was read from, as a parry mesh in the hull's coordinates.
fn mesh_shape(s: &Shape) -> Option<SharedShape> {
    let ShapeKind::ConvexHull { mesh: Some(m), .. } = &s.kind else { return None };
    let mesh = crate::task::TriMesh::from_triangles(&m.triangles);
    let triangles = mesh.triangles.into_iter().filter(|[a, b, c]| a != b && b != c && a != c).collect();
    SharedShape::trimesh(mesh.vertices, triangles).ok()
}

/// Hull vertices up to which a hull is tested as it is ([`simplified`]).
const HULL_VERTICES: usize = 40;

/// What a simplified hull may leave outside it before it is grown to hold it, m.
const HULL_TOLERANCE_M: f64 = 2e-4;

/// Vertices a simplified hull stops at (its growth is then what it leaves out, measured).
const HULL_VERTICES_MAX: usize = 200;

/// A hull of more than [`HULL_VERTICES`] vertices (a real arm's collision mesh has hundreds) as
/// one of some of them, with the distance by which that must grow to hold every vertex of the
/// original: the extreme vertices along the 26 directions of a cube's faces, edges and
/// corners, then, while some vertex lies more than [`HULL_TOLERANCE_M`] outside, the eight
/// farthest out added (up to [`HULL_VERTICES_MAX`]). Grown by the largest distance left, the
/// simpler hull holds the original (convex, it holds the hull of the vertices it holds): the
/// test stays conservative and a support point scans a tenth of the vertices. `None` (and 0)
/// for other shapes and small hulls.
fn simplified(s: &Shape) -> (Option<Shape>, f64) {
    use parry3d_f64::query::PointQuery;
    use parry3d_f64::shape::ConvexPolyhedron;
    let ShapeKind::ConvexHull { points, .. } = &s.kind else { return (None, 0.0) };
    if points.len() <= HULL_VERTICES {
        return (None, 0.0);
    }
    let mut chosen: Vec<usize> = Vec::new();
    for c in 0..27 {
        let d = DVec3::new((c / 9) as f64 - 1.0, (c / 3 % 3) as f64 - 1.0, (c % 3) as f64 - 1.0);
        if d == DVec3::ZERO {
            continue;
        }
        let best = (0..points.len()).max_by(|&a, &b| points[a].dot(d).total_cmp(&points[b].dot(d)));
        if let Some(k) = best.filter(|k| !chosen.contains(k)) {
            chosen.push(k);
        }
    }
    loop {
        let vertices: Vec<DVec3> = chosen.iter().map(|&k| points[k]).collect();
        let Some(hull) = ConvexPolyhedron::from_convex_hull(&vertices) else { return (None, 0.0) };
        let mut out: Vec<(f64, usize)> = (0..points.len())
            .map(|k| (hull.distance_to_local_point(points[k], true), k))
            .filter(|(d, _)| *d > 0.0)
            .collect();
        out.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        let worst = out.first().map_or(0.0, |w| w.0);
        if worst <= HULL_TOLERANCE_M || chosen.len() >= HULL_VERTICES_MAX {
            let kind = ShapeKind::ConvexHull { points: vertices, mesh: None };
            return (Some(Shape { kind, ..s.clone() }), worst);
        }
        chosen.extend(out.iter().take(8).map(|&(_, k)| k));
    }
}

/// A box, cylinder or hull as a parry shape grown by `margin` (a round border), with its pose
/// in its frame (parry's cylinders stand along y, URDF's along z).
fn convex_shape(s: &Shape, margin: f64) -> Result<(Iso3, SharedShape)> {
    let shape = match &s.kind {
        ShapeKind::Cuboid { half_extents_m: h } if margin > 0.0 => {
            SharedShape::round_cuboid(h.x, h.y, h.z, margin)
        }
        ShapeKind::Cuboid { half_extents_m: h } => SharedShape::cuboid(h.x, h.y, h.z),
        ShapeKind::Cylinder { radius_m, half_length_m } => {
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
        ShapeKind::ConvexHull { points, .. } => {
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
        // Capsules and spheres take the closed-form path.
        ShapeKind::Capsule { .. } | ShapeKind::Sphere { .. } => {
            return Err(Error::param("geometry", format!("`{}` is not a convex shape", s.name)));
        }
    };
    Ok((s.pose, shape))
}

/// The shape holding the tool tip (the last tool shape, the last of the `n` shapes, when it is a
/// capsule); a tip exemption without one is refused.
fn tip_holder(geometry: &RobotGeometry, n: usize, params: &CollisionParams) -> Result<Option<usize>> {
    match geometry.tool.last() {
        Some(s) if s.capsule().is_some() => Ok(Some(n - 1)),
        Some(s) if params.tip_exempt_m > 0.0 => Err(Error::param(
            "tip_exempt_m",
            format!("the last tool shape `{}` holds the tip and must be a capsule for the exemption", s.name),
        )),
        _ => Ok(None),
    }
}

/// Sets each shape's joints that move it and its reach `R_j` (the module doc's bound); returns
/// how far any shape reaches from its frame (the link capsules along the chain aside).
fn set_reach(shapes: &mut [RobotShape], geometry: &RobotGeometry, along: &ChainOffsets, dof: usize) -> f64 {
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
                        if j < movers(f, p) { along.to_frame(j, f) + p.length() } else { 0.0 }
                    };
                    s.reach[j] = end(ends[0]).max(end(ends[1]));
                }
            }
            Geom::Convex { .. } => {
                let f = s.frames[0];
                s.moved_by = if f == FLANGE { dof } else { f };
                for j in 0..s.moved_by {
                    s.reach[j] = along.to_frame(j, f) + extent;
                }
            }
        }
    }
    extents_max
}

/// The scene's obstacles as boxes, and the box around them all.
fn obstacle_boxes(scene: &Scene) -> Result<(Vec<SceneBox>, Aabb)> {
    let mut boxes = Vec::new();
    let mut scene_aabb = Aabb::EMPTY;
    for b in &scene.obstacles {
        if !(b.min.is_finite() && b.max.is_finite() && b.yaw.is_finite()) {
            return Err(Error::param("obstacles", format!("box `{}` has non-finite corners or yaw", b.name)));
        }
        let (lo, hi) = b.bounds();
        let aabb = Aabb { lo, hi };
        scene_aabb = scene_aabb.union(&aabb);
        boxes.push(SceneBox {
            aabb,
            pose: {
                let p = b.pose();
                Pose::from_parts(p.translation, p.rotation)
            },
            shape: Cuboid::new(b.half_extents()),
        });
    }
    Ok((boxes, scene_aabb))
}

/// The workpiece's triangle hierarchy and its bounding box; its indices and vertices checked.
fn workpiece_bvh(scene: &Scene) -> Result<Option<(MeshBvh, Aabb)>> {
    let Some(w) = scene.workpiece.as_ref().filter(|w| !w.mesh.triangles.is_empty()) else { return Ok(None) };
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
    let (lo, hi) = m.bounds().unwrap_or((DVec3::ZERO, DVec3::ZERO));
    Ok(Some((MeshBvh::new(&m.vertices, &m.triangles), Aabb { lo, hi })))
}

#[cfg(test)]
mod tests {
    use super::*;
    use parry3d_f64::query::PointQuery;
    use parry3d_f64::shape::ConvexPolyhedron;

    /// A lumpy closed surface of `n` points (a sphere of 0.1 m pushed in and out).
    fn lumpy(n: usize) -> Vec<DVec3> {
        let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
        (0..n)
            .map(|k| {
                let z = 1.0 - 2.0 * (k as f64 + 0.5) / n as f64;
                let (s, c) = (golden * k as f64).sin_cos();
                let r = (1.0 - z * z).sqrt();
                let d = DVec3::new(r * c, r * s, z);
                d * 0.1 * (1.0 + 0.2 * (3.0 * d.x).sin() * (2.0 * d.y).cos())
            })
            .collect()
    }

    /// The simplified hull has fewer vertices, grown by what it reports it holds every vertex
    /// of the original (so the original hull), and it is no larger than needed: every one of
    /// its vertices is an original vertex; a small hull is left as it is.
    #[test]
    fn a_simplified_hull_grown_by_its_slack_holds_the_original() {
        let points = lumpy(600);
        let hull = ConvexPolyhedron::from_convex_hull(&points).unwrap();
        let original = hull.points().to_vec();
        let shape = Shape {
            kind: ShapeKind::ConvexHull { points: original.clone(), mesh: None },
            ..Shape::tool_capsule("x", DVec3::ZERO, DVec3::Z, 0.01)
        };
        let (simple, grow) = simplified(&shape);
        let Some(Shape { kind: ShapeKind::ConvexHull { points: kept, .. }, .. }) = simple else {
            panic!("a hull of {} vertices is simplified", original.len())
        };
        assert!(kept.len() < original.len() / 2, "{} of {}", kept.len(), original.len());
        assert!(kept.iter().all(|p| original.contains(p)));
        assert!(grow <= HULL_TOLERANCE_M || kept.len() >= HULL_VERTICES_MAX, "{grow}");
        let small = ConvexPolyhedron::from_convex_hull(&kept).unwrap();
        let worst = original.iter().map(|p| small.distance_to_local_point(*p, true)).fold(0.0, f64::max);
        assert!(worst <= grow + 1e-12 && worst > 0.0, "{worst} vs {grow}");
        let few = Shape {
            kind: ShapeKind::ConvexHull { points: original[..HULL_VERTICES].to_vec(), mesh: None },
            ..shape
        };
        assert_eq!(simplified(&few), (None, 0.0));
    }
}
