//! The geometric reachable region: `x′ ≥ X_min`, `Z_min ≤ z′ ≤ Z_max`, and
//! `R_min ≤ |p − (X_s, 0, Z_s)| ≤ R_max`, fitted inside the valid voxels of a database.
//!
//! The centre follows the paper: `X_s = x′_j2 + l·sin θ̄`, `Z_s = z′_j2 + l·cos θ̄` with θ̄ the mean
//! sampled polar angle and `l` the distance from the wrist centre to the tool tip (a tool held at
//! θ̄ puts its wrist at `p − l·d`, which must lie in the arm's shell around joint 2). The radii are
//! the widest interval between invalid voxels: every voxel whose cube touches the region is
//! valid, because voxels are checked out to half a voxel diagonal beyond every face.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use super::ReachDatabase;
use crate::error::{Error, Result};

/// The user-given planes of the region, robot frame (z′ from the floor), metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RegionParams {
    /// Lowest target height.
    pub z_min_m: f64,
    /// Highest target height.
    pub z_max_m: f64,
    /// Safety distance in front of joint 1.
    pub x_min_m: f64,
}

impl Default for RegionParams {
    /// The paper's values for its robot: Z from 0.40 to 1.20 m, X_min 0.40 m.
    fn default() -> Self {
        Self { z_min_m: 0.40, z_max_m: 1.20, x_min_m: 0.40 }
    }
}

/// A fitted reachable region, robot frame (z′ from the floor), metres and radians.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ReachRegion {
    /// Front plane.
    pub x_min: f64,
    /// Bottom plane.
    pub z_min: f64,
    /// Top plane.
    pub z_max: f64,
    /// Sphere centre x′.
    pub x_s: f64,
    /// Sphere centre z′.
    pub z_s: f64,
    /// Inner radius.
    pub r_min: f64,
    /// Outer radius.
    pub r_max: f64,
    /// Reachable azimuth width per base pose, rad.
    pub azimuth_width: f64,
    /// The polar band it holds for, rad.
    pub polar: [f64; 2],
    /// Margin kept from invalid voxel centres (half the voxel diagonal), m.
    pub margin_m: f64,
}

impl ReachRegion {
    /// Whether a robot-frame point lies in the closed region.
    pub fn contains(&self, p: DVec3) -> bool {
        let r = (p - DVec3::new(self.x_s, 0.0, self.z_s)).length();
        p.x >= self.x_min && p.z >= self.z_min && p.z <= self.z_max && r >= self.r_min && r <= self.r_max
    }

    /// Whether a polar angle (rad) lies in the band.
    pub fn holds_polar(&self, polar: f64) -> bool {
        polar >= self.polar[0] - 1e-9 && polar <= self.polar[1] + 1e-9
    }

    /// The annulus `(r_min, r_max)` of the horizontal cut at height `z` around the centre's
    /// vertical; `None` outside `[z_min, z_max]` or above/below the outer sphere.
    pub fn annulus_at(&self, z: f64) -> Option<(f64, f64)> {
        if z < self.z_min || z > self.z_max {
            return None;
        }
        let dz2 = (z - self.z_s).powi(2);
        let outer2 = self.r_max * self.r_max - dz2;
        if outer2 < 0.0 {
            return None;
        }
        let inner2 = self.r_min * self.r_min - dz2;
        Some((inner2.max(0.0).sqrt(), outer2.sqrt()))
    }

    /// Volume of the region (its y′-extent comes from the spheres), m³, by numeric integration.
    pub fn volume(&self) -> f64 {
        let n = 200;
        let dz = (self.z_max - self.z_min) / n as f64;
        (0..n)
            .map(|k| {
                let z = self.z_min + (k as f64 + 0.5) * dz;
                self.annulus_at(z).map_or(0.0, |(a, b)| {
                    let h = self.x_min - self.x_s;
                    (segment_area(b, h) - segment_area(a, h)) * dz
                })
            })
            .sum()
    }
}

impl std::fmt::Display for ReachRegion {
    /// `X_min 0.400  Z_min 0.400  Z_max 1.200  X_s 0.230  Z_s 0.547  R_min 0.290  R_max 0.852 m, azimuth width 143.0°`
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "X_min {:.3}  Z_min {:.3}  Z_max {:.3}  X_s {:.3}  Z_s {:.3}  R_min {:.3}  R_max {:.3} m, azimuth width {:.1}°",
            self.x_min,
            self.z_min,
            self.z_max,
            self.x_s,
            self.z_s,
            self.r_min,
            self.r_max,
            self.azimuth_width.to_degrees()
        )
    }
}

/// Area of the part of a disc of radius `r` (centre at 0) with x ≥ `h`.
fn segment_area(r: f64, h: f64) -> f64 {
    if r <= 0.0 || h >= r {
        return 0.0;
    }
    if h <= -r {
        return std::f64::consts::PI * r * r;
    }
    r * r * (h / r).acos() - h * (r * r - h * h).sqrt()
}

/// Fits the region inside a database's valid voxels.
pub fn fit(db: &ReachDatabase, p: &RegionParams) -> Result<ReachRegion> {
    if !(p.z_min_m.is_finite() && p.z_max_m.is_finite() && p.z_min_m <= p.z_max_m) {
        return Err(Error::param(
            "z_min_m/z_max_m",
            format!("[{}, {}] is not an ordered range", p.z_min_m, p.z_max_m),
        ));
    }
    if !(p.x_min_m.is_finite() && p.x_min_m >= 0.0) {
        return Err(Error::param("x_min_m", format!("must be ≥ 0, got {}", p.x_min_m)));
    }
    let polar = db.params.polar_samples();
    let mean = polar.iter().sum::<f64>() / polar.len() as f64;
    let l = db.frame.tool_length_m;
    let [j2x, j2z] = db.frame.j2_m;
    let centre = DVec3::new(j2x + l * mean.sin(), 0.0, j2z + l * mean.cos());
    let g = &db.grid;
    let h = 0.5 * 3f64.sqrt() * g.voxel_m;
    // Radii of the voxels that could touch the region; invalid ones are forbidden radii.
    let mut invalid: Vec<f64> = Vec::new();
    let mut valid: Vec<f64> = Vec::new();
    let mut outermost = 0.0f64;
    // The voxel centres that measure the region's size lie in [z_min, z_max]; a range thinner
    // than a voxel (a single target height) may hold none, so it counts the centres within half
    // a voxel of its middle instead.
    let (count_lo, count_hi) = if p.z_max_m - p.z_min_m < g.voxel_m {
        let mid = 0.5 * (p.z_min_m + p.z_max_m);
        (mid - 0.5 * g.voxel_m, mid + 0.5 * g.voxel_m)
    } else {
        (p.z_min_m, p.z_max_m)
    };
    for k in 0..g.nz {
        for j in 0..g.ny {
            for i in 0..g.nx {
                let c = g.center(i, j, k);
                if c.x < p.x_min_m - h || c.z < p.z_min_m - h || c.z > p.z_max_m + h {
                    continue;
                }
                let r = (c - centre).length();
                outermost = outermost.max(r);
                if db.is_valid(g.index(i, j, k)) {
                    // Only centres inside the unexpanded slab count towards the region's size.
                    if c.x >= p.x_min_m && c.z >= count_lo && c.z <= count_hi {
                        valid.push(r);
                    }
                } else {
                    invalid.push(r);
                }
            }
        }
    }
    // Beyond the grid nothing is known: treat it as invalid.
    invalid.push(outermost + g.voxel_m);
    invalid.push(-h); // lets R_min be 0 when no invalid voxel lies inside
    invalid.sort_by(f64::total_cmp);
    valid.sort_by(f64::total_cmp);
    let count_in = |a: f64, b: f64| valid.partition_point(|r| *r <= b) - valid.partition_point(|r| *r < a);
    let mut best: Option<(usize, f64, f64)> = None;
    for w in invalid.windows(2) {
        let (r_min, r_max) = ((w[0] + h).max(0.0), w[1] - h);
        if r_max <= r_min {
            continue;
        }
        let n = count_in(r_min, r_max);
        if n > 0 && best.is_none_or(|(b, _, _)| n > b) {
            best = Some((n, r_min, r_max));
        }
    }
    let Some((_, r_min, r_max)) = best else {
        return Err(Error::param(
            "reach region",
            format!(
                "no spherical shell of valid voxels fits between z′ = {} and {} m in front of x′ = {} m \
                 at voxel size {} m",
                p.z_min_m, p.z_max_m, p.x_min_m, g.voxel_m
            ),
        ));
    };
    Ok(ReachRegion {
        x_min: p.x_min_m,
        z_min: p.z_min_m,
        z_max: p.z_max_m,
        x_s: centre.x,
        z_s: centre.z,
        r_min,
        r_max,
        azimuth_width: db.azimuth_width(),
        polar: db.params.polar_deg.map(f64::to_radians),
        margin_m: h,
    })
}

/// Checks a region by IK: `n` seeded random points inside it, each with a random polar angle in
/// the band (azimuth 0), solved with the database's roll step and J1 restriction. Returns how
/// many were reached.
pub fn validate(
    robot: &crate::robot::Robot,
    db: &ReachDatabase,
    r: &ReachRegion,
    n: usize,
    seed: u64,
) -> Result<usize> {
    use rand::{Rng, SeedableRng};
    let base = db.frame.base_pose_for([0.0, 0.0], 0.0);
    let j1_res = db.params.j1_res_deg.to_radians();
    let roll = crate::robot::RollStep::from_degrees(db.params.roll_step_deg)?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let (mut tried, mut reached) = (0, 0);
    let mut attempts = 0usize;
    while tried < n {
        attempts += 1;
        if attempts > 1000 * n.max(1) {
            return Err(Error::param("reach region", "too small to sample"));
        }
        let p = DVec3::new(
            rng.random_range(r.x_min..r.x_s + r.r_max),
            rng.random_range(-r.r_max..r.r_max),
            rng.random_range(r.z_min..=r.z_max),
        );
        if !r.contains(p) {
            continue;
        }
        tried += 1;
        let theta = rng.random_range(r.polar[0]..=r.polar[1]);
        let dir = DVec3::new(theta.sin(), 0.0, theta.cos());
        let base_p = base.iso() * db.frame.in_base();
        let configs = robot.ik_target(&base, base_p.transform_point(p), base_p.transform_vector(dir), roll);
        if configs.iter().any(|c| c.joints[0].abs() <= j1_res) {
            reached += 1;
        }
    }
    Ok(reached)
}
