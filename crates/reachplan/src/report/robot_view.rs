//! The robot in the report: its collision shapes (from the robot description) posed at a
//! configuration and projected orthographically, for the per-base-pose pictures (top and side)
//! and the replay of the trajectory.
//!
//! A shape becomes one 2-D outline: a capsule a stroke of its diameter with round caps (the exact
//! projection of a capsule), a sphere a disc, a box, cylinder or convex hull the convex hull of
//! its projected corners (16 points per cylinder rim). Links without a collision shape get the
//! capsule the collision model stands in for them with; the mobile base is its footprint box of
//! its height.

use std::fmt::Write as _;

use glam::DVec3;

use crate::motion::trajectory::Sample;
use crate::robot::geometry::{FLANGE, Shape, ShapeKind};
use crate::robot::{BasePose, Iso3, Joints, Robot};
use crate::task::Scene;

/// What an outline belongs to (its CSS class).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Part {
    /// The mobile base.
    Base,
    /// An arm link.
    Arm,
    /// The tool.
    Tool,
}

impl Part {
    /// Its CSS class in the report: `rb`, `ra`, `rt`.
    pub fn class(self) -> &'static str {
        match self {
            Part::Base => "rb",
            Part::Arm => "ra",
            Part::Tool => "rt",
        }
    }
}

/// A projected outline, in projection coordinates (m).
#[derive(Debug, Clone, PartialEq)]
pub enum Outline {
    /// A convex polygon.
    Polygon(Vec<[f64; 2]>),
    /// A segment drawn `width` wide with round caps.
    Stroke([f64; 2], [f64; 2], f64),
    /// A disc.
    Disc([f64; 2], f64),
}

/// An orthographic projection: world point → 2-D (m), the second coordinate up on the page.
#[derive(Debug, Clone, Copy)]
pub enum View {
    /// From above: (x, y).
    Top,
    /// From the side, looking along the base's −y (its left): (along the heading, z), the
    /// heading `yaw` and the origin `(x, y)`.
    Side {
        /// Heading of the base the view belongs to, rad.
        yaw: f64,
        /// Origin on the floor.
        origin: [f64; 2],
    },
}

impl View {
    /// The projection of `p`.
    pub fn project(&self, p: DVec3) -> [f64; 2] {
        match *self {
            View::Top => [p.x, p.y],
            View::Side { yaw, origin } => {
                let (s, c) = yaw.sin_cos();
                [(p.x - origin[0]) * c + (p.y - origin[1]) * s, p.z]
            }
        }
    }
}

/// The 2-D convex hull, counter-clockwise (Andrew's monotone chain).
pub fn hull(mut pts: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let cross =
        |o: [f64; 2], a: [f64; 2], b: [f64; 2]| (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
    let mut lower: Vec<[f64; 2]> = Vec::new();
    for &p in &pts {
        while lower.len() >= 2 && cross(lower[lower.len() - 2], lower[lower.len() - 1], p) <= 0.0 {
            lower.pop();
        }
        lower.push(p);
    }
    let mut upper: Vec<[f64; 2]> = Vec::new();
    for &p in pts.iter().rev() {
        while upper.len() >= 2 && cross(upper[upper.len() - 2], upper[upper.len() - 1], p) <= 0.0 {
            upper.pop();
        }
        upper.push(p);
    }
    lower.pop();
    upper.pop();
    lower.extend(upper);
    lower
}

/// The corners of a box `(centre, half extents)` at `pose`.
fn box_corners(pose: &Iso3, c: DVec3, h: DVec3) -> Vec<DVec3> {
    (0..8)
        .map(|k| {
            let s = DVec3::new(
                if k & 1 == 0 { -1.0 } else { 1.0 },
                if k & 2 == 0 { -1.0 } else { 1.0 },
                if k & 4 == 0 { -1.0 } else { 1.0 },
            );
            pose.transform_point(c + s * h)
        })
        .collect()
}

/// The outline of `shape` placed at `at` (its frame's world pose).
fn shape_outline(shape: &Shape, at: &Iso3, view: View) -> Outline {
    let pose = *at * shape.pose;
    let poly = |pts: Vec<DVec3>| Outline::Polygon(hull(pts.into_iter().map(|p| view.project(p)).collect()));
    match &shape.kind {
        ShapeKind::Capsule { a, b, radius_m } => Outline::Stroke(
            view.project(pose.transform_point(*a)),
            view.project(pose.transform_point(*b)),
            2.0 * radius_m,
        ),
        ShapeKind::Sphere { radius_m } => Outline::Disc(view.project(pose.translation), *radius_m),
        ShapeKind::Cuboid { half_extents_m } => poly(box_corners(&pose, DVec3::ZERO, *half_extents_m)),
        ShapeKind::Cylinder { radius_m, half_length_m } => poly(
            (0..32)
                .map(|k| {
                    let a = std::f64::consts::TAU * (k % 16) as f64 / 16.0;
                    let z = if k < 16 { -half_length_m } else { *half_length_m };
                    pose.transform_point(DVec3::new(radius_m * a.cos(), radius_m * a.sin(), z))
                })
                .collect(),
        ),
        ShapeKind::ConvexHull { points, .. } => {
            poly(points.iter().map(|p| pose.transform_point(*p)).collect())
        }
    }
}

/// The robot's outlines at base pose `base` and joints `q`, base first, then the links, then the
/// tool.
pub fn robot_outlines(robot: &Robot, base: &BasePose, q: &Joints, view: View) -> Vec<(Part, Outline)> {
    let mut out = Vec::new();
    let world = base.iso();
    if let Some(mb) = &robot.base {
        let (c, h) = mb.body_box();
        let pts = box_corners(&world, c, h).into_iter().map(|p| view.project(p)).collect();
        out.push((Part::Base, Outline::Polygon(hull(pts))));
    }
    let root = world * robot.mount;
    let links = robot.arm.chain.link_frames(q);
    // Frame numbering of the geometry: 0 = root, k = 1..=n the joint frames, FLANGE the tip.
    let frame = |f: usize| match f {
        0 => root,
        FLANGE => root * links.tip(),
        f => root * links[(f - 1).min(links.len() - 1)],
    };
    let g = &robot.geometry;
    for (k, (from, to)) in g.fallback_frames(robot.arm.dof()).iter().flatten() {
        let (a, b) = (frame(*from).translation, frame(*to).translation);
        out.push((Part::Arm, Outline::Stroke(view.project(a), view.project(b), 2.0 * g.link_radii_m[*k])));
    }
    for s in &g.links {
        out.push((Part::Arm, shape_outline(s, &frame(s.frame.min(robot.arm.dof())), view)));
    }
    for s in &g.tool {
        out.push((Part::Tool, shape_outline(s, &frame(FLANGE), view)));
    }
    out
}

/// Page coordinates: `(x0, y_top)` in projection metres maps to (0, 0), `scale` px per m, y
/// down.
#[derive(Debug, Clone, Copy)]
pub struct Frame2 {
    /// Left edge, m.
    pub x0: f64,
    /// Top edge, m.
    pub y1: f64,
    /// Pixels per metre.
    pub scale: f64,
}

impl Frame2 {
    /// The frame fitting `[x0, x1] × [y0, y1]` (m) into `width` px with a margin of 10 px.
    pub fn fit(lo: [f64; 2], hi: [f64; 2], width: f64) -> (Self, f64) {
        let (w, h) = ((hi[0] - lo[0]).max(1e-6), (hi[1] - lo[1]).max(1e-6));
        let scale = (width - 20.0) / w;
        (Self { x0: lo[0] - 10.0 / scale, y1: hi[1] + 10.0 / scale, scale }, h * scale + 20.0)
    }

    /// `[x, y]` in px.
    pub fn px(&self, p: [f64; 2]) -> [f64; 2] {
        [(p[0] - self.x0) * self.scale, (self.y1 - p[1]) * self.scale]
    }
}

/// An outline as an SVG element of class `class`.
pub fn svg_element(o: &Outline, f: &Frame2, class: &str) -> String {
    match o {
        Outline::Polygon(pts) => {
            let d: Vec<String> =
                pts.iter().map(|&p| f.px(p)).map(|[x, y]| format!("{x:.1},{y:.1}")).collect();
            format!("<polygon class=\"{class}\" points=\"{}\"/>", d.join(" "))
        }
        Outline::Stroke(a, b, w) => {
            let ([x1, y1], [x2, y2]) = (f.px(*a), f.px(*b));
            format!(
                "<line class=\"{class}\" x1=\"{x1:.1}\" y1=\"{y1:.1}\" x2=\"{x2:.1}\" y2=\"{y2:.1}\" stroke-width=\"{:.1}\"/>",
                (w * f.scale).max(1.0)
            )
        }
        Outline::Disc(c, r) => {
            let [x, y] = f.px(*c);
            format!(
                "<circle class=\"{class}\" cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"{:.1}\"/>",
                (r * f.scale).max(1.0)
            )
        }
    }
}

/// The scene projected: obstacles as boxes, the workpiece as its triangles (or, past
/// `MAX_TRIANGLES`, the hull of its vertices), each an outline.
pub fn scene_outlines(scene: &Scene, view: View) -> Vec<(&'static str, Outline)> {
    const MAX_TRIANGLES: usize = 6000;
    let mut out = Vec::new();
    for b in &scene.obstacles {
        let pts = box_corners(&b.pose(), DVec3::ZERO, b.half_extents())
            .into_iter()
            .map(|p| view.project(p))
            .collect();
        out.push(("so", Outline::Polygon(hull(pts))));
    }
    if let Some(w) = &scene.workpiece {
        let m = &w.mesh;
        if m.triangles.len() <= MAX_TRIANGLES {
            for t in &m.triangles {
                let pts: Vec<[f64; 2]> = t.iter().map(|&i| view.project(m.vertices[i as usize])).collect();
                out.push(("sw", Outline::Polygon(pts)));
            }
        } else {
            out.push(("sw", Outline::Polygon(hull(m.vertices.iter().map(|&p| view.project(p)).collect()))));
        }
    }
    out
}

/// The bounds of outlines, m.
pub fn bounds<'a>(outlines: impl IntoIterator<Item = &'a Outline>) -> ([f64; 2], [f64; 2]) {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    let mut add = |p: [f64; 2], r: f64| {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k] - r);
            hi[k] = hi[k].max(p[k] + r);
        }
    };
    for o in outlines {
        match o {
            Outline::Polygon(pts) => pts.iter().for_each(|&p| add(p, 0.0)),
            Outline::Stroke(a, b, w) => {
                add(*a, 0.5 * w);
                add(*b, 0.5 * w);
            }
            Outline::Disc(c, r) => add(*c, *r),
        }
    }
    (lo, hi)
}

/// The replay's frames: at most `max_frames` samples evenly spread in time (the first and the
/// last included), as indices into `samples`.
pub fn replay_frames(samples: &[Sample], max_frames: usize) -> Vec<usize> {
    let Some(last) = samples.last() else { return Vec::new() };
    let n = max_frames.max(2);
    let mut out = Vec::with_capacity(n);
    let mut i = 0;
    for k in 0..n {
        let t = last.t * k as f64 / (n - 1) as f64;
        while i + 1 < samples.len() && samples[i + 1].t <= t {
            i += 1;
        }
        if out.last() != Some(&i) {
            out.push(i);
        }
    }
    out
}

/// One frame of the replay as compact JSON: per outline `[class, kind, numbers…]` in px (kind 0
/// polygon, 1 stroke with its width last, 2 disc).
pub fn frame_json(outlines: &[(Part, Outline)], f: &Frame2) -> String {
    let mut s = String::from("[");
    for (k, (part, o)) in outlines.iter().enumerate() {
        if k > 0 {
            s.push(',');
        }
        let _ = write!(s, "[\"{}\",", part.class());
        match o {
            Outline::Polygon(pts) => {
                s += "0";
                for p in pts {
                    let [x, y] = f.px(*p);
                    let _ = write!(s, ",{x:.1},{y:.1}");
                }
            }
            Outline::Stroke(a, b, w) => {
                let ([x1, y1], [x2, y2]) = (f.px(*a), f.px(*b));
                let _ = write!(s, "1,{x1:.1},{y1:.1},{x2:.1},{y2:.1},{:.1}", (w * f.scale).max(1.0));
            }
            Outline::Disc(c, r) => {
                let [x, y] = f.px(*c);
                let _ = write!(s, "2,{x:.1},{y:.1},{:.1}", (r * f.scale).max(1.0));
            }
        }
        s.push(']');
    }
    s.push(']');
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hull_of_a_square_and_its_inside_is_the_square() {
        let h = hull(vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.5, 0.5], [0.2, 0.9]]);
        assert_eq!(h, vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]);
    }

    #[test]
    fn the_outlines_of_the_drill_robot_reach_its_tool_tip() {
        let robot = crate::robot::presets::preset("vs087-ridgeback-drill").unwrap();
        let base = BasePose::new(1.0, 2.0, 0.3);
        let q = robot.home.arm;
        for view in [View::Top, View::Side { yaw: 0.3, origin: [1.0, 2.0] }] {
            let o = robot_outlines(&robot, &base, &q, view);
            assert!(o.iter().any(|(p, _)| *p == Part::Base) && o.iter().any(|(p, _)| *p == Part::Tool));
            assert!(o.iter().filter(|(p, _)| *p == Part::Arm).count() >= 6, "{o:?}");
            let (lo, hi) = bounds(o.iter().map(|(_, o)| o));
            let tip = view.project(robot.tool_pose(&base, &q).translation);
            for k in 0..2 {
                assert!(lo[k] - 1e-9 <= tip[k] && tip[k] <= hi[k] + 1e-9, "{tip:?} outside {lo:?}–{hi:?}");
            }
        }
    }

    #[test]
    fn every_kind_of_collision_shape_projects_to_an_outline_holding_its_corners() {
        use crate::robot::geometry::RobotGeometry;
        let mut robot = crate::robot::presets::preset("vs087-ridgeback-drill").unwrap();
        let at = |x: f64| Iso3::from_translation(DVec3::new(x, 0.0, 0.1));
        let shape = |frame: usize, x: f64, kind: ShapeKind| Shape {
            name: format!("s{frame}"),
            frame,
            pose: at(x),
            kind,
        };
        let h = DVec3::new(0.05, 0.04, 0.03);
        let links = vec![
            shape(0, 0.0, ShapeKind::Cuboid { half_extents_m: h }),
            shape(1, 0.0, ShapeKind::Cylinder { radius_m: 0.05, half_length_m: 0.1 }),
            shape(2, 0.1, ShapeKind::Sphere { radius_m: 0.06 }),
            shape(
                3,
                0.0,
                ShapeKind::ConvexHull { points: box_corners(&Iso3::IDENTITY, DVec3::ZERO, h), mesh: None },
            ),
        ];
        robot.geometry = RobotGeometry { links: links.clone(), ..robot.geometry.clone() };
        let base = BasePose::new(0.0, 0.0, 0.0);
        let q = [0.3, -0.2, 0.5, 0.1, 0.4, 0.0];
        let o = robot_outlines(&robot, &base, &crate::robot::Joints::from(q), View::Top);
        // The base, the stand-in capsules of frames 4–6, the four shapes, the tool.
        assert_eq!(o.iter().filter(|(p, _)| *p == Part::Base).count(), 1);
        let arm: Vec<&Outline> = o.iter().filter(|(p, _)| *p == Part::Arm).map(|(_, o)| o).collect();
        let stand_ins = robot.geometry.fallback_frames(robot.arm.dof()).iter().flatten().count();
        assert_eq!(arm.len(), stand_ins + links.len());
        // The box's outline holds the projection of each of its corners.
        let root = base.iso() * robot.mount;
        let corners = box_corners(&(root * at(0.0)), DVec3::ZERO, h);
        let Outline::Polygon(poly) = arm[stand_ins] else { panic!("a box projects to a polygon") };
        assert!(poly.len() >= 4);
        let (lo, hi) = bounds([arm[stand_ins]]);
        for c in corners {
            let p = View::Top.project(c);
            assert!((0..2).all(|k| lo[k] - 1e-12 <= p[k] && p[k] <= hi[k] + 1e-12));
        }
        assert!(matches!(arm[stand_ins + 2], Outline::Disc(_, r) if (*r - 0.06).abs() < 1e-12));
    }
}
