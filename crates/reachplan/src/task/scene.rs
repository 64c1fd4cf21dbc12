//! Scenes: the floor region the base may stand on (and its grid), obstacle boxes, the workpiece
//! mesh, and the home pose.

use glam::{DQuat, DVec3};
use serde::{Deserialize, Serialize};
use std::path::Path;

use super::stl::{TriMesh, parse_stl};
use crate::error::{Error, Location, Result};
use crate::robot::{BasePose, HomeOverride, HomeSource, Iso3, Joints, MAX_JOINTS, XyzRpy};

/// A rectangle of the floor and the grid spacing of candidate base positions.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FloorRegion {
    /// `[min, max]` in x, m.
    pub x_m: [f64; 2],
    /// `[min, max]` in y, m.
    pub y_m: [f64; 2],
    /// Grid spacing, m.
    pub grid_m: f64,
}

/// The largest floor grid reachplan builds (points); larger ones are refused, with the memory
/// they would need. At [`FLOOR_POINT_BYTES`] a point this cap is about 2.1 GiB.
pub const MAX_FLOOR_POINTS: u64 = 50_000_000;

/// Memory a floor point costs before any bigraph edge, bytes: its position in the grid and in
/// the list of free points (16 + 16), its index (4), its free flag (1) and its row offset in the
/// bigraph (8). Each edge costs 8 more (both directions).
pub const FLOOR_POINT_BYTES: u64 = 45;

impl FloorRegion {
    /// Number of grid points along x and y (a point on each bound when the spacing divides).
    /// Saturates at `u64::MAX` for a region too large to count (which [`FloorRegion::validate`]
    /// refuses).
    pub fn grid_dims(&self) -> (u64, u64) {
        // `as u64` saturates (an infinite span gives `u64::MAX`), and so must the `+ 1`.
        let n = |[lo, hi]: [f64; 2]| (((hi - lo) / self.grid_m + 1e-9).floor() as u64).saturating_add(1);
        (n(self.x_m), n(self.y_m))
    }

    /// Checks that the region is a finite, non-empty rectangle and the grid fits in memory.
    pub fn validate(&self, source: &str) -> Result<()> {
        let loc = |f: &str| Location::file(source).with_field(f);
        for (name, [lo, hi]) in [("floor_region.x", self.x_m), ("floor_region.y", self.y_m)] {
            if !(lo.is_finite() && hi.is_finite()) {
                return Err(Error::parse(loc(name), "bounds must be finite"));
            }
            if lo > hi {
                return Err(Error::parse(loc(name), format!("[{lo}, {hi}] is inverted (min > max)")));
            }
            if lo == hi {
                return Err(Error::parse(
                    loc(name),
                    format!("[{lo}, {hi}] is empty (min = max): the base needs an area to stand on"),
                ));
            }
        }
        if !(self.grid_m.is_finite() && self.grid_m > 0.0) {
            return Err(Error::parse(
                loc("floor_region.grid_m"),
                format!("must be positive, got {}", self.grid_m),
            ));
        }
        let (nx, ny) = self.grid_dims();
        let total = nx.saturating_mul(ny);
        if total > MAX_FLOOR_POINTS {
            return Err(Error::parse(
                loc("floor_region.grid_m"),
                format!(
                    "a {} m grid over [{}, {}] × [{}, {}] m gives {nx} × {ny} = {total} floor points, \
                     which would need {} before any bigraph edge ({FLOOR_POINT_BYTES} bytes a point); the \
                     limit is {MAX_FLOOR_POINTS} points ({}): use a coarser grid or a smaller region",
                    self.grid_m,
                    self.x_m[0],
                    self.x_m[1],
                    self.y_m[0],
                    self.y_m[1],
                    human_bytes(total.saturating_mul(FLOOR_POINT_BYTES)),
                    human_bytes(MAX_FLOOR_POINTS * FLOOR_POINT_BYTES)
                ),
            ));
        }
        Ok(())
    }

    /// The memory the grid needs before any bigraph edge, bytes (saturating).
    pub fn grid_bytes(&self) -> u64 {
        let (nx, ny) = self.grid_dims();
        nx.saturating_mul(ny).saturating_mul(FLOOR_POINT_BYTES)
    }

    /// The grid point `(i, j)`.
    pub fn point(&self, i: u64, j: u64) -> [f64; 2] {
        [self.x_m[0] + i as f64 * self.grid_m, self.y_m[0] + j as f64 * self.grid_m]
    }
}

/// A byte count for people: `1.9 GiB`, `512.0 MiB`, `800 B`.
fn human_bytes(b: u64) -> String {
    const UNITS: [&str; 5] = ["KiB", "MiB", "GiB", "TiB", "PiB"];
    if b < 1024 {
        return format!("{b} B");
    }
    let mut v = b as f64 / 1024.0;
    let mut unit = 0;
    while v >= 1024.0 && unit < UNITS.len() - 1 {
        v /= 1024.0;
        unit += 1;
    }
    format!("{v:.1} {}", UNITS[unit])
}

/// A box obstacle, m: `min`..`max` along the world axes, then turned by `yaw` about the vertical
/// through its centre (0, the default, for an axis-aligned box).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BoxObstacle {
    /// Name.
    pub name: String,
    /// Minimum corner (before the turn).
    pub min: DVec3,
    /// Maximum corner (before the turn).
    pub max: DVec3,
    /// The turn about the vertical through the centre, rad.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub yaw: f64,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

impl BoxObstacle {
    /// An axis-aligned box.
    pub fn new(name: impl Into<String>, min: DVec3, max: DVec3) -> Self {
        BoxObstacle { name: name.into(), min, max, yaw: 0.0 }
    }

    /// Its centre.
    pub fn centre(&self) -> DVec3 {
        0.5 * (self.min + self.max)
    }

    /// Its half sizes along its own axes.
    pub fn half_extents(&self) -> DVec3 {
        0.5 * (self.max - self.min).abs()
    }

    /// Its centre's pose in the world: at the centre, turned by `yaw`.
    pub fn pose(&self) -> Iso3 {
        Iso3::new(DQuat::from_rotation_z(self.yaw), self.centre())
    }

    /// Its corners on the floor, counter-clockwise (as a footprint of its size centred there).
    pub fn floor_corners(&self) -> [[f64; 2]; 4] {
        let (c, h) = (self.centre(), self.half_extents());
        let footprint = crate::robot::Footprint { x_m: [-h.x, h.x], y_m: [-h.y, h.y] };
        footprint.corners(&BasePose::new(c.x, c.y, self.yaw))
    }

    /// The world axis-aligned box around it: lowest and highest corners.
    pub fn bounds(&self) -> (DVec3, DVec3) {
        let (c, h) = (self.centre(), self.half_extents());
        let (s, k) = self.yaw.sin_cos();
        let e = DVec3::new(k.abs() * h.x + s.abs() * h.y, s.abs() * h.x + k.abs() * h.y, h.z);
        (c - e, c + e)
    }
}

/// The workpiece: a mesh in the world frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Workpiece {
    /// Where it came from (file name or `built-in …`).
    pub source: String,
    /// The mesh, world frame, m.
    pub mesh: TriMesh,
}

/// A scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    /// Where the base may stand.
    pub floor: FloorRegion,
    /// Obstacle boxes.
    pub obstacles: Vec<BoxObstacle>,
    /// Floor areas where the base may drive but not stand to work (their floor rectangles; the
    /// heights are not used): walkways, or the places other robots of a fleet work from.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub keep_out: Vec<BoxObstacle>,
    /// The workpiece mesh, if any.
    pub workpiece: Option<Workpiece>,
    /// Home pose of the base, if the scene sets one.
    pub base_home: Option<BasePose>,
    /// Home configuration of the arm, radians, if the scene sets one.
    pub arm_home: Option<Joints>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SceneFile {
    #[serde(default)]
    #[allow(dead_code)]
    units: Option<String>,
    #[serde(default)]
    #[allow(dead_code)]
    description: Option<String>,
    floor_region: FloorFile,
    #[serde(default)]
    base_home: Option<BasePose>,
    #[serde(default)]
    arm_home_deg: Option<Vec<f64>>,
    #[serde(default)]
    obstacles_boxes: Vec<BoxObstacle>,
    #[serde(default)]
    keep_out: Vec<BoxObstacle>,
    #[serde(default)]
    workpiece_mesh: Option<MeshFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FloorFile {
    x: [f64; 2],
    y: [f64; 2],
    grid_m: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct MeshFile {
    file: String,
    #[serde(default)]
    #[allow(dead_code)]
    stl_units: Option<String>,
    #[serde(default = "one")]
    scale: f64,
    #[serde(default)]
    transform: Option<TransformSpec>,
}

fn one() -> f64 {
    1.0
}

#[derive(Deserialize)]
#[serde(untagged)]
enum TransformSpec {
    Text(String),
    XyzRpy(XyzRpy),
}

/// Parses a transform written as steps, e.g. `rotate 90 deg about z, then translate (0.2, -0.5,
/// 0.75)`. Steps apply in order (each to the result of the previous); `rotate A deg|rad about
/// x|y|z` and `translate (x, y, z)` are the step kinds.
pub fn parse_transform_text(text: &str) -> std::result::Result<Iso3, String> {
    let mut t = Iso3::IDENTITY;
    let normalised = text.replace("then", ";");
    // Split on ';' and on commas outside parentheses.
    let mut steps = Vec::new();
    let (mut depth, mut cur) = (0i32, String::new());
    for ch in normalised.chars() {
        match ch {
            '(' => depth += 1,
            ')' => depth -= 1,
            _ => {}
        }
        if (ch == ';' || ch == ',') && depth == 0 {
            steps.push(std::mem::take(&mut cur));
        } else {
            cur.push(ch);
        }
    }
    steps.push(cur);
    for step in steps.iter().map(|s| s.trim()).filter(|s| !s.is_empty()) {
        let words: Vec<&str> = step.split_whitespace().collect();
        let step_t = match words.first().copied() {
            Some("rotate") => {
                let [_, angle, unit, about, axis] = words.as_slice() else {
                    return Err(format!("`{step}`: expected `rotate ANGLE deg|rad about x|y|z`"));
                };
                let a: f64 = angle.parse().map_err(|_| format!("`{angle}` is not a number"))?;
                let a = match *unit {
                    "deg" | "degrees" => a.to_radians(),
                    "rad" | "radians" => a,
                    u => return Err(format!("`{u}`: the unit must be deg or rad")),
                };
                if *about != "about" {
                    return Err(format!("`{step}`: expected `about`"));
                }
                let axis = match *axis {
                    "x" => DVec3::X,
                    "y" => DVec3::Y,
                    "z" => DVec3::Z,
                    other => return Err(format!("`{other}`: the axis must be x, y or z")),
                };
                Iso3::from_rotation(DQuat::from_axis_angle(axis, a))
            }
            Some("translate") => {
                let rest = step["translate".len()..].trim().trim_start_matches('(').trim_end_matches(')');
                let v: Vec<f64> = rest
                    .split(|c: char| c == ',' || c.is_whitespace())
                    .filter(|s| !s.is_empty())
                    .map(|s| s.parse::<f64>().map_err(|_| format!("`{s}` is not a number")))
                    .collect::<std::result::Result<_, _>>()?;
                let [x, y, z] = v.as_slice() else {
                    return Err(format!("`{step}`: translate needs three numbers"));
                };
                Iso3::from_translation(DVec3::new(*x, *y, *z))
            }
            _ => return Err(format!("`{step}`: a step starts with `rotate` or `translate`")),
        };
        if !step_t.translation.is_finite() || !step_t.rotation.is_finite() {
            return Err(format!("`{step}`: values must be finite"));
        }
        t = step_t * t;
    }
    Ok(t)
}

impl Scene {
    /// The scene's `base_home` and `arm_home_deg` as a layer of the home's precedence (see
    /// [`crate::robot::home`]); `file` names the scene.
    pub fn home_override(&self, file: &str) -> HomeOverride {
        HomeOverride {
            base: self.base_home.map(|b| (b, HomeSource::scene(file, "base_home"))),
            arm: self.arm_home.map(|a| (a, HomeSource::scene(file, "arm_home_deg"))),
        }
    }

    /// Reads a scene JSON file (relative mesh paths resolve against its folder).
    pub fn load(path: &Path) -> Result<Self> {
        let text = crate::io::read_text(path)?;
        Self::parse(&text, &path.display().to_string(), path.parent().unwrap_or(Path::new(".")))
    }

    /// Parses scene JSON (`source` names it in errors; `dir` resolves the mesh file).
    pub fn parse(text: &str, source: &str, dir: &Path) -> Result<Self> {
        let f: SceneFile = serde_json::from_str(text).map_err(|e| crate::io::json_error(e, source))?;
        let floor =
            FloorRegion { x_m: f.floor_region.x, y_m: f.floor_region.y, grid_m: f.floor_region.grid_m };
        floor.validate(source)?;
        let boxes = f.obstacles_boxes.iter().map(|b| ("obstacles_boxes", b)).enumerate();
        let keep_out = f.keep_out.iter().map(|b| ("keep_out", b)).enumerate();
        for (i, (list, b)) in boxes.chain(keep_out) {
            let i = if list == "keep_out" { i - f.obstacles_boxes.len() } else { i };
            let loc = Location::file(source).with_field(format!("{list}[{i}] ({})", b.name));
            if !(b.min.is_finite() && b.max.is_finite()) {
                return Err(Error::parse(loc, "corners must be finite"));
            }
            if !b.yaw.is_finite() {
                return Err(Error::parse(loc, "yaw must be finite"));
            }
            if b.min.cmpgt(b.max).any() {
                return Err(Error::parse(loc, "min exceeds max"));
            }
        }
        if let Some(h) = &f.base_home
            && !(h.x.is_finite() && h.y.is_finite() && h.yaw.is_finite())
        {
            return Err(Error::parse(
                Location::file(source).with_field("base_home"),
                "values must be finite",
            ));
        }
        if let Some(a) = &f.arm_home_deg
            && (a.iter().any(|v| !v.is_finite()) || a.len() > MAX_JOINTS)
        {
            return Err(Error::parse(
                Location::file(source).with_field("arm_home_deg"),
                format!("values must be finite, at most {MAX_JOINTS} of them"),
            ));
        }
        let workpiece = match f.workpiece_mesh {
            None => None,
            Some(m) => {
                let loc = |fld: &str| Location::file(source).with_field(format!("workpiece_mesh.{fld}"));
                if !(m.scale.is_finite() && m.scale > 0.0) {
                    return Err(Error::parse(loc("scale"), format!("must be positive, got {}", m.scale)));
                }
                let t = match m.transform {
                    None => Iso3::IDENTITY,
                    Some(TransformSpec::Text(s)) => {
                        parse_transform_text(&s).map_err(|e| Error::parse(loc("transform"), e))?
                    }
                    Some(TransformSpec::XyzRpy(x)) => Iso3::from(x),
                };
                let path = dir.join(&m.file);
                let bytes = crate::io::read_bytes(&path)?;
                let mesh = parse_stl(&bytes, &path.display().to_string())?.transformed(m.scale, &t);
                // Finite scale and transform can still carry a vertex past f64's range.
                if !mesh.vertices.iter().all(|v| v.is_finite()) {
                    return Err(Error::parse(
                        loc("scale"),
                        "the scaled and transformed mesh has coordinates beyond the finite range",
                    ));
                }
                Some(Workpiece { source: m.file, mesh })
            }
        };
        Ok(Scene {
            floor,
            obstacles: f.obstacles_boxes,
            keep_out: f.keep_out,
            workpiece,
            base_home: f.base_home,
            arm_home: f.arm_home_deg.as_ref().map(|a| Joints::from_slice(a).map(f64::to_radians)),
        })
    }
}

/// Whether two convex polygons (counter-clockwise or clockwise) overlap, by separating axes.
fn convex_overlap(a: &[[f64; 2]], b: &[[f64; 2]]) -> bool {
    for poly in [a, b] {
        for k in 0..poly.len() {
            let p = poly[k];
            let q = poly[(k + 1) % poly.len()];
            let n = [q[1] - p[1], p[0] - q[0]];
            let proj = |s: &[[f64; 2]]| {
                s.iter()
                    .map(|v| v[0] * n[0] + v[1] * n[1])
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| (lo.min(x), hi.max(x)))
            };
            let (a0, a1) = proj(a);
            let (b0, b1) = proj(b);
            if a1 <= b0 || b1 <= a0 {
                return false;
            }
        }
    }
    true
}

/// A scene's obstacles as a base of one height meets them on the floor, made once for many
/// footprint tests ([`Scene::floor_obstacles`]).
///
/// The workpiece counts by its bounding box, which takes a pass over its vertices: at CAD
/// resolution (10⁵–10⁶ triangles) that pass per test was most of the planning time.
#[derive(Debug, Clone)]
pub struct FloorObstacles<'a> {
    /// Name and floor rectangle (corners counter-clockwise) of each obstacle, scene order, then
    /// the workpiece.
    rects: Vec<(&'a str, [[f64; 2]; 4])>,
}

impl<'a> FloorObstacles<'a> {
    /// The name of the first obstacle (or `workpiece`) that a base footprint overlaps, given its
    /// corners on the floor.
    pub fn collision(&self, corners: &[[f64; 2]; 4]) -> Option<&'a str> {
        self.rects.iter().find(|(_, rect)| convex_overlap(corners, rect)).map(|(name, _)| *name)
    }
}

impl Scene {
    /// The obstacles a base of height `height_m` can meet: boxes that reach below its top, and
    /// the workpiece's bounding box when it does.
    pub fn floor_obstacles(&self, height_m: f64) -> FloorObstacles<'_> {
        let rect = |lo: DVec3, hi: DVec3| [[lo.x, lo.y], [hi.x, lo.y], [hi.x, hi.y], [lo.x, hi.y]];
        let boxes = self.obstacles.iter().filter(|b| b.min.z < height_m && b.max.z > 0.0);
        let mut rects: Vec<_> = boxes.map(|b| (b.name.as_str(), b.floor_corners())).collect();
        if let Some(w) = &self.workpiece
            && let Some((lo, hi)) = w.mesh.bounds()
            && lo.z < height_m
        {
            rects.push(("workpiece", rect(lo, hi)));
        }
        FloorObstacles { rects }
    }

    /// [`Scene::floor_obstacles`] and the keep-out areas: where the base may not stand to work.
    pub fn parking_obstacles(&self, height_m: f64) -> FloorObstacles<'_> {
        let mut floor = self.floor_obstacles(height_m);
        floor.rects.extend(self.keep_out.iter().map(|b| (b.name.as_str(), b.floor_corners())));
        floor
    }

    /// The name of the first obstacle (or the workpiece) that a base footprint overlaps, given its
    /// corners on the floor and the base height: boxes count when they reach below the base's top.
    ///
    /// # Performance
    /// A pass over the workpiece's vertices; for many footprints of one base, test them against
    /// [`Scene::floor_obstacles`] once made.
    pub fn footprint_collision(&self, corners: &[[f64; 2]; 4], height_m: f64) -> Option<&str> {
        self.floor_obstacles(height_m).collision(corners)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transform_text_applies_steps_in_order() {
        let t =
            parse_transform_text("rotate 90 deg about z, then translate (0.2275, -0.500, 0.750)").unwrap();
        let p = t.transform_point(DVec3::X);
        assert!((p - DVec3::new(0.2275, 0.5, 0.75)).length() < 1e-12, "{p}");
        assert!(parse_transform_text("spin 3").is_err());
        assert!(parse_transform_text("translate (1, 2)").is_err());
    }

    #[test]
    fn bad_floor_regions_are_refused() {
        let scene =
            |floor: &str| Scene::parse(&format!(r#"{{"floor_region": {floor}}}"#), "s.json", Path::new("."));
        assert!(
            scene(r#"{"x": [1, -1], "y": [0, 1], "grid_m": 0.1}"#)
                .unwrap_err()
                .to_string()
                .contains("inverted")
        );
        assert!(
            scene(r#"{"x": [0, 1], "y": [0, 1], "grid_m": 0}"#)
                .unwrap_err()
                .to_string()
                .contains("must be positive")
        );
        let e = scene(r#"{"x": [0, 100], "y": [0, 100], "grid_m": 0.001}"#).unwrap_err().to_string();
        assert!(e.contains("100001 × 100001") && e.contains("would need 419.1 GiB"), "{e}");
        assert!(
            scene(r#"{"x": [1, 1], "y": [0, 1], "grid_m": 0.1}"#)
                .unwrap_err()
                .to_string()
                .contains("is empty")
        );
        assert!(scene(r#"{"x": [0, 1], "y": [0, 1], "grid_m": 0.1}"#).is_ok());
        // A span too large to count (infinite in f64) is refused, not an overflow.
        let e = scene(r#"{"x": [-1e308, 1e308], "y": [0, 1], "grid_m": 1}"#).unwrap_err().to_string();
        assert!(e.contains("floor points"), "{e}");
    }
}
