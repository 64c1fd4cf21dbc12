//! ③ The bigraph between targets and floor points (paper section IV.B).
//!
//! - **Input**: targets (tool-tip points, world frame), the scene's floor grid, one fitted
//!   [`ReachRegion`] per polar band (and, in exact mode, the databases), the robot frame and the
//!   base footprint.
//! - **Output**: a [`Bigraph`]: for every target the floor points (candidate positions of joint
//!   1's axis) from which it is reachable, and the inverse, one set of targets per floor point;
//!   the unreachable targets with their reasons.
//! - **Rule** (geometric mode): with `u = (cos φ, sin φ)` the target's azimuth, floor point `f`
//!   reaches target `t` when `(t − f)·u ≥ X_min`, `r_min(z) ≤ |t − f − X_s·u| ≤ r_max(z)` (the
//!   region's annulus at the target's height) and `Z_min ≤ z ≤ Z_max`. Exact mode instead asks IK:
//!   the base at `f` turned to `φ` reaches the target with |q1| ≤ j1_res (then any base yaw within
//!   `Δφ_max / 2` of `φ` reaches it too, J1 taking up the difference); the database prunes the
//!   candidates first (the target's voxel must have reached at least one sampled direction). A vertical direction has no azimuth: the robot may face the target from anywhere, so
//!   `u` is the bearing from `f` to the target.
//! - **Footprint**: floor points whose base footprint overlaps an obstacle at every yaw (sampled
//!   every 5°) are dropped before anything else.
//! - **Complexity**: O(n·k) for n targets and k floor points in each annulus' bounding box,
//!   parallel over targets.

use glam::DVec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

pub use crate::error::Unreachable;
use crate::error::{Error, Result};
use crate::reach::{ReachDatabase, ReachRegion, RobotFrame};
use crate::robot::{Configuration, Joints, MobileBase, RollStep};
use crate::task::{FloorRegion, Scene, Target};

/// Compressed rows of indices (`offsets.len() = rows + 1`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Csr {
    /// Row starts into `items`.
    pub offsets: Vec<usize>,
    /// The indices.
    pub items: Vec<u32>,
}

impl Csr {
    /// From rows.
    pub fn from_rows(rows: Vec<Vec<u32>>) -> Self {
        let mut offsets = Vec::with_capacity(rows.len() + 1);
        offsets.push(0);
        let mut items = Vec::with_capacity(rows.iter().map(Vec::len).sum());
        for r in rows {
            items.extend(r);
            offsets.push(items.len());
        }
        Self { offsets, items }
    }

    /// Row `i`.
    pub fn row(&self, i: usize) -> &[u32] {
        &self.items[self.offsets[i]..self.offsets[i + 1]]
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// The transpose, with `cols` rows.
    pub fn transpose(&self, cols: usize) -> Self {
        let mut count = vec![0usize; cols + 1];
        for &j in &self.items {
            count[j as usize + 1] += 1;
        }
        for c in 0..cols {
            count[c + 1] += count[c];
        }
        let mut items = vec![0u32; self.items.len()];
        let mut next = count.clone();
        for i in 0..self.rows() {
            for &j in self.row(i) {
                items[next[j as usize]] = i as u32;
                next[j as usize] += 1;
            }
        }
        Self { offsets: count, items }
    }
}

/// How edges are decided.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BigraphMode {
    /// The fitted region (conservative; the paper's).
    Geometric,
    /// IK from each floor point, pruned by the database (the default: with the localisation
    /// tolerance, the cover then asks each candidate base pose for robust reach).
    #[default]
    Exact,
}

crate::choice!(BigraphMode, "bigraph mode", {
    Geometric => "geometric" ["paper"]: "The fitted region: 3 planes and 2 spheres (the paper's)",
    Exact => "exact" []: "IK from each floor point, pruned by the database's voxels",
});

/// The floor grid after removing points whose footprint collides at every yaw.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FloorGrid {
    /// The region and spacing.
    pub region: FloorRegion,
    /// Grid size along x and y.
    pub dims: [usize; 2],
    /// The free points, in grid order (x fastest).
    pub points: Vec<[f64; 2]>,
    /// Grid cell `(i, j)` → index into `points`, or `u32::MAX` for a dropped point.
    pub index: Vec<u32>,
    /// Points dropped because the footprint collides at every yaw.
    pub dropped: usize,
}

/// Yaw samples for the "collides at every yaw" test.
pub const FOOTPRINT_YAW_SAMPLES: usize = 72;

impl FloorGrid {
    /// Builds the grid; with a base, drops points where the footprint collides at every yaw
    /// (with the obstacles or the keep-out areas).
    pub fn new(scene: &Scene, frame: &RobotFrame, base: Option<&MobileBase>) -> Result<Self> {
        scene.floor.validate("scene")?;
        let (nx, ny) = scene.floor.grid_dims();
        let (nx, ny) = (nx as usize, ny as usize);
        let cells: Vec<[f64; 2]> = (0..ny)
            .flat_map(|j| (0..nx).map(move |i| (i, j)))
            .map(|(i, j)| scene.floor.point(i as u64, j as u64))
            .collect();
        let obstacles = base.map(|b| (b, scene.parking_obstacles(b.height_m)));
        let free: Vec<bool> = cells
            .par_iter()
            .map(|p| match &obstacles {
                None => true,
                Some((b, floor)) => (0..FOOTPRINT_YAW_SAMPLES).any(|k| {
                    let yaw = k as f64 * std::f64::consts::TAU / FOOTPRINT_YAW_SAMPLES as f64;
                    let pose = frame.base_pose_for(*p, yaw);
                    floor.collision(&b.footprint.corners(&pose)).is_none()
                }),
            })
            .collect();
        let mut points = Vec::new();
        let mut index = vec![u32::MAX; cells.len()];
        for (c, (p, ok)) in cells.iter().zip(&free).enumerate() {
            if *ok {
                index[c] = points.len() as u32;
                points.push(*p);
            }
        }
        let dropped = cells.len() - points.len();
        if points.is_empty() {
            return Err(Error::BlockedFloor { points: cells.len() });
        }
        Ok(Self { region: scene.floor, dims: [nx, ny], points, index, dropped })
    }

    /// Free points within the axis-aligned box `[lo, hi]`, by grid index.
    fn in_box(&self, lo: [f64; 2], hi: [f64; 2], mut f: impl FnMut(u32, [f64; 2])) {
        let g = self.region.grid_m;
        let range = |lo: f64, hi: f64, o: f64, n: usize| -> Option<(usize, usize)> {
            let a = ((lo - o) / g - 1e-9).ceil().max(0.0);
            let b = ((hi - o) / g + 1e-9).floor().min(n as f64 - 1.0);
            (a <= b).then_some((a as usize, b as usize))
        };
        let (Some((i0, i1)), Some((j0, j1))) = (
            range(lo[0], hi[0], self.region.x_m[0], self.dims[0]),
            range(lo[1], hi[1], self.region.y_m[0], self.dims[1]),
        ) else {
            return;
        };
        for j in j0..=j1 {
            for i in i0..=i1 {
                let k = self.index[j * self.dims[0] + i];
                if k != u32::MAX {
                    f(k, self.points[k as usize]);
                }
            }
        }
    }
}

/// The bigraph.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Bigraph {
    /// How edges were decided.
    pub mode: BigraphMode,
    /// The free floor grid.
    pub floor: FloorGrid,
    /// Per target: the floor points that reach it.
    pub target_points: Csr,
    /// Per floor point: the targets it reaches.
    pub point_targets: Csr,
    /// Per target: the database band it falls in.
    pub band: Vec<Option<u32>>,
    /// Per target: its azimuth (rad), `None` for a vertical direction.
    pub azimuth: Vec<Option<f64>>,
    /// The targets that cannot be planned, with the reason, ascending.
    pub unreachable: Vec<(usize, Unreachable)>,
}

/// Targets per parallel chunk of [`Bigraph::build`].
const BUILD_CHUNK: usize = 1 << 16;

/// One target's edges, band, azimuth and (if any) why it is unreachable.
type TargetRow = (Vec<u32>, Option<u32>, Option<f64>, Option<Unreachable>);

/// Everything the bigraph needs to know about the robot's reach.
#[derive(Debug, Clone, Copy)]
pub struct Reach<'a> {
    /// One region per band.
    pub regions: &'a [ReachRegion],
    /// The databases of the bands (used in exact mode), in the same order.
    pub databases: &'a [ReachDatabase],
    /// The robot frame.
    pub frame: &'a RobotFrame,
    /// The robot (exact mode's IK).
    pub robot: &'a crate::robot::Robot,
    /// Roll sampling of exact mode's IK.
    pub roll_step: RollStep,
}

impl Bigraph {
    /// Builds the bigraph for tool-tip points `tips` (world frame) and their targets.
    pub fn build(
        targets: &[Target],
        tips: &[DVec3],
        floor: FloorGrid,
        reach: Reach,
        mode: BigraphMode,
    ) -> Result<Self> {
        if reach.regions.is_empty() {
            return Err(Error::param("reach regions", "at least one band is needed"));
        }
        if mode == BigraphMode::Exact && reach.databases.len() != reach.regions.len() {
            return Err(Error::param("reach databases", "exact mode needs one database per region"));
        }
        let row = |(t, tip): (&Target, &DVec3)| -> TargetRow {
            let polar = t.polar();
            let azimuth = t.azimuth();
            let Some(band) = reach.regions.iter().position(|r| r.holds_polar(polar)) else {
                return (
                    Vec::new(),
                    None,
                    azimuth,
                    Some(Unreachable::PolarOutsideBands { polar_deg: polar.to_degrees() }),
                );
            };
            let r = &reach.regions[band];
            if tip.z < r.z_min - 1e-12 || tip.z > r.z_max + 1e-12 {
                let u = Unreachable::HeightOutsideRegion { z_m: tip.z, range_m: [r.z_min, r.z_max] };
                return (Vec::new(), Some(band as u32), azimuth, Some(u));
            }
            let mut pts = Vec::new();
            match mode {
                BigraphMode::Geometric => geometric_edges(&floor, r, *tip, azimuth, &mut pts),
                BigraphMode::Exact => exact_edges(&floor, &reach, &reach.databases[band], t, *tip, &mut pts),
            }
            let why = pts.is_empty().then_some(Unreachable::NoFloorPoint);
            (pts, Some(band as u32), azimuth, why)
        };
        // Rows are found in parallel a chunk of targets at a time and appended to one CSR, so
        // memory never holds a second copy of the edges (at 10⁶ targets they take ~1 GB).
        let mut target_points = Csr { offsets: Vec::with_capacity(targets.len() + 1), items: Vec::new() };
        target_points.offsets.push(0);
        let (mut band, mut azimuth, mut unreachable) =
            (Vec::with_capacity(targets.len()), Vec::with_capacity(targets.len()), Vec::new());
        for start in (0..targets.len()).step_by(BUILD_CHUNK) {
            let end = (start + BUILD_CHUNK).min(targets.len());
            let rows: Vec<TargetRow> =
                targets[start..end].par_iter().zip(&tips[start..end]).map(row).collect();
            for (i, (pts, b, a, u)) in rows.into_iter().enumerate() {
                target_points.items.extend(pts);
                target_points.offsets.push(target_points.items.len());
                band.push(b);
                azimuth.push(a);
                if let Some(u) = u {
                    unreachable.push((start + i, u));
                }
            }
        }
        target_points.items.shrink_to_fit();
        let point_targets = target_points.transpose(floor.points.len());
        Ok(Self { mode, floor, target_points, point_targets, band, azimuth, unreachable })
    }

    /// Number of edges.
    pub fn edges(&self) -> usize {
        self.target_points.items.len()
    }
}

/// The azimuth to use for target `tip` seen from floor point `f`: its own, or the bearing.
pub fn effective_azimuth(azimuth: Option<f64>, f: [f64; 2], tip: DVec3) -> f64 {
    azimuth.unwrap_or_else(|| (tip.y - f[1]).atan2(tip.x - f[0]))
}

fn geometric_edges(floor: &FloorGrid, r: &ReachRegion, tip: DVec3, azimuth: Option<f64>, out: &mut Vec<u32>) {
    let Some((inner, outer)) = r.annulus_at(tip.z) else { return };
    let eps = 1e-9;
    match azimuth {
        Some(phi) => {
            let u = [phi.cos(), phi.sin()];
            let c = [tip.x - r.x_s * u[0], tip.y - r.x_s * u[1]];
            floor.in_box([c[0] - outer, c[1] - outer], [c[0] + outer, c[1] + outer], |k, f| {
                let (dx, dy) = (tip.x - f[0], tip.y - f[1]);
                if dx * u[0] + dy * u[1] < r.x_min - eps {
                    return;
                }
                let d = ((c[0] - f[0]).powi(2) + (c[1] - f[1]).powi(2)).sqrt();
                if d >= inner - eps && d <= outer + eps {
                    out.push(k);
                }
            });
        }
        None => {
            // Facing the target: the distance ρ from f must satisfy ρ ≥ X_min and
            // inner ≤ |ρ − X_s| ≤ outer.
            let reach = r.x_s.abs() + outer;
            floor.in_box([tip.x - reach, tip.y - reach], [tip.x + reach, tip.y + reach], |k, f| {
                let rho = ((tip.x - f[0]).powi(2) + (tip.y - f[1]).powi(2)).sqrt();
                let d = (rho - r.x_s).abs();
                if rho >= r.x_min - eps && d >= inner - eps && d <= outer + eps {
                    out.push(k);
                }
            });
        }
    }
}

fn exact_edges(
    floor: &FloorGrid,
    reach: &Reach,
    db: &ReachDatabase,
    t: &Target,
    tip: DVec3,
    out: &mut Vec<u32>,
) {
    let bound = db.frame.j2_m[0].abs() + db.frame.reach_bound_m;
    let j1_res = db.params.j1_res_deg.to_radians();
    let azimuth = t.azimuth();
    // The configuration that reached the target from the last floor point is asked first at
    // the next (its neighbour, mostly): [`crate::robot::Robot::reaching_with`], the same answer.
    let mut hint: Option<Configuration> = None;
    floor.in_box([tip.x - bound, tip.y - bound], [tip.x + bound, tip.y + bound], |k, f| {
        let phi = effective_azimuth(azimuth, f, tip);
        let (s, c) = phi.sin_cos();
        let (dx, dy) = (tip.x - f[0], tip.y - f[1]);
        let local = DVec3::new(c * dx + s * dy, -s * dx + c * dy, tip.z);
        let promising =
            db.grid.locate(local).is_some_and(|(i, j, kk)| db.reached[db.grid.index(i, j, kk)] > 0);
        if !promising {
            return;
        }
        let base = reach.frame.base_pose_for(f, phi);
        let within = |q: &Joints| q[0].abs() <= j1_res + 1e-12;
        let found =
            reach.robot.reaching_with(&base, tip, t.direction, reach.roll_step, within, hint.as_ref());
        if found.is_some() {
            out.push(k);
            hint = found;
        }
    });
}
