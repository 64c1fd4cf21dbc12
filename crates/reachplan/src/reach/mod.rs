//! ② The reachability database and the geometric reachable region (paper section IV.A).
//!
//! - **Robot frame** (primed): origin on the floor under joint 1's axis, z′ up along that axis,
//!   x′ along the arm root's x axis (the arm's forward at q1 = 0), y′ to the left. For the paper's
//!   robot it is the base frame shifted 0.2115 m forward. See [`RobotFrame`].
//! - **Input**: a [`Robot`] and [`ReachParams`] (voxel size, polar band, samples, roll step, J1
//!   restriction).
//! - **Output**: a [`ReachDatabase`]: for every voxel of the half-space x′ ≥ 0 out to the arm's
//!   reach, how many of the sampled tool directions (sin θ, 0, cos θ) have an IK solution (some
//!   roll, joint limits held, |q1| ≤ j1_res) and how many solutions were found in all. A voxel is
//!   **valid** when every direction is reached. [`region::fit`] then fits the paper's region
//!   (3 planes, 2 concentric spheres) inside the valid voxels.
//! - **Guarantees**: deterministic (voxels are independent; rayon only splits the work); every
//!   voxel touching the fitted region is valid (the fit keeps a half-voxel-diagonal margin).
//! - **Complexity**: voxels × samples × rolls analytic IK evaluations (≈ 0.2 µs each with the lean
//!   OPW path), skipping voxels beyond the arm's reach bound.
//! - **Failure**: invalid parameters, a robot whose joint 1 is not vertical; loading a file built
//!   for another robot or other parameters names the field that differs (see [`mod@file`]).

pub mod file;
pub mod plot;
pub mod region;

use glam::{DMat3, DQuat, DVec3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicUsize, Ordering};

use crate::error::{Error, Result};
use crate::robot::{IkBackend, Iso3, Joints, Robot, roll_steps, transform::frame_with_z, turn_within};

pub use region::{ReachRegion, RegionParams};

/// Parameters of a reachability database.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReachParams {
    /// Voxel edge, m.
    pub voxel_m: f64,
    /// Polar band `[lo, hi]` of the sampled tool directions, degrees from +z.
    pub polar_deg: [f64; 2],
    /// Number of polar samples spanning the band (ends included).
    pub samples: usize,
    /// Roll sampling step about the tool axis, degrees.
    pub roll_step_deg: f64,
    /// Joint 1 restriction ±j1_res for the database, degrees.
    pub j1_res_deg: f64,
}

impl Default for ReachParams {
    fn default() -> Self {
        Self { voxel_m: 0.05, polar_deg: [110.0, 150.0], samples: 10, roll_step_deg: 45.0, j1_res_deg: 90.0 }
    }
}

impl ReachParams {
    /// Checks every parameter's range.
    pub fn validate(&self) -> Result<()> {
        if !(self.voxel_m.is_finite() && (0.005..=1.0).contains(&self.voxel_m)) {
            return Err(Error::param("voxel_m", format!("must be in [0.005, 1] m, got {}", self.voxel_m)));
        }
        let [lo, hi] = self.polar_deg;
        if !(lo.is_finite() && hi.is_finite() && 0.0 <= lo && lo <= hi && hi <= 180.0) {
            return Err(Error::param(
                "polar_deg",
                format!("must satisfy 0 ≤ lo ≤ hi ≤ 180, got [{lo}, {hi}]"),
            ));
        }
        if !(1..=360).contains(&self.samples) {
            return Err(Error::param("samples", format!("must be in 1..=360, got {}", self.samples)));
        }
        roll_steps(self.roll_step_deg.to_radians()).map_err(|_| {
            Error::param("roll_step_deg", format!("must be in (0, 360], got {}", self.roll_step_deg))
        })?;
        if !(self.j1_res_deg.is_finite() && self.j1_res_deg > 0.0 && self.j1_res_deg <= 180.0) {
            return Err(Error::param("j1_res_deg", format!("must be in (0, 180], got {}", self.j1_res_deg)));
        }
        Ok(())
    }

    /// The sampled polar angles, radians.
    pub fn polar_samples(&self) -> Vec<f64> {
        let [lo, hi] = self.polar_deg.map(f64::to_radians);
        if self.samples == 1 {
            return vec![0.5 * (lo + hi)];
        }
        (0..self.samples).map(|k| lo + (hi - lo) * k as f64 / (self.samples - 1) as f64).collect()
    }

    /// Splits a wide polar range into bands no wider than `max_width_deg`, one database each
    /// (the paper: "divide it into smaller ranges").
    ///
    /// At most 180 bands (`max_width_deg` below 1° counts as 1°, as does NaN), so a bad width
    /// cannot ask for an unbounded list.
    pub fn bands(&self, max_width_deg: f64) -> Vec<ReachParams> {
        let [lo, hi] = self.polar_deg;
        let width = if max_width_deg >= 1.0 { max_width_deg } else { 1.0 };
        let n = (((hi - lo) / width).ceil() as usize).clamp(1, 180);
        (0..n)
            .map(|i| {
                let a = lo + (hi - lo) * i as f64 / n as f64;
                let b = lo + (hi - lo) * (i + 1) as f64 / n as f64;
                ReachParams { polar_deg: [a, b], ..*self }
            })
            .collect()
    }
}

/// The robot frame of the paper and the quantities of the region fit that depend on the robot.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RobotFrame {
    /// The robot frame in the mobile base frame: `(x, y)` of joint 1's axis on the floor, m.
    pub origin_in_base_m: [f64; 2],
    /// Yaw of x′ in the base frame, rad.
    pub yaw_in_base: f64,
    /// Joint 2's axis at q = 0 in the robot frame: `[x′, z′]`, m.
    pub j2_m: [f64; 2],
    /// Distance from the wrist centre (the second-last joint) to the tool tip, m.
    pub tool_length_m: f64,
    /// The smaller of |lower| and upper of joint 1's limits, rad.
    pub j1_limit: f64,
    /// An upper bound on the distance from joint 2 to the tool tip, m.
    pub reach_bound_m: f64,
}

/// The yaw of the arm's root link's x in the mobile base frame: the robot frame's x′, the
/// region's front.
pub fn mount_yaw(robot: &Robot) -> f64 {
    let x_root = robot.mount.transform_vector(DVec3::X);
    x_root.y.atan2(x_root.x)
}

/// Where the arm faces at q = 0 on its mount: a yaw in the mobile base frame and how it was
/// found, which `reachplan robots` prints beside the robot frame's x′ (the mount's x, the
/// region's front). The arm reaches in the plane across joint 2's axis; at q = 0 an arm
/// stretched out (a UR's, a KUKA's, an ABB's forearm) puts its flange on one side of joint 1
/// in that plane, and that side is its front, whatever way its root link is turned. An arm
/// upright at zero (the flange within a quarter of the reach of joint 1's axis along that plane,
/// the VS-087's) has the root link's x; so has an arm whose joint 2 is not across joint 1.
///
/// The robot frame does not turn with it (measured on the wing: a UR10 and a KUKA KR 10 whose
/// base link is turned 180° on the mount plan with 2 base poses each about the mount's x; about
/// the arm's zero direction, over its own base, the UR10 needed 5 and the KR 10 found no floor
/// point for 9 holes).
pub fn arm_front(robot: &Robot) -> (f64, &'static str) {
    let chain = &robot.arm.chain;
    let zero = Joints::zeros(chain.dof());
    let axes = chain.axes(&zero);
    let root_yaw = mount_yaw(robot);
    if axes.len() < 2 {
        return (root_yaw, "the root link's x");
    }
    let (a1, p1) = (robot.mount.transform_vector(axes[0].0), robot.mount.transform_point(axes[0].1));
    let a2 = robot.mount.transform_vector(axes[1].0);
    let across = a1.cross(a2);
    let flange = robot.mount.transform_point(chain.fk(&zero).translation);
    let reach: f64 = chain.joints[1..].iter().map(|j| j.origin.translation.length()).sum::<f64>()
        + chain.tip.translation.length();
    if across.length() < 0.5 || reach <= 0.0 {
        return (root_yaw, "the root link's x: joint 2 is not across joint 1");
    }
    let n = across.normalize();
    let out = n.dot(flange - p1);
    if out.abs() < 0.25 * reach {
        return (root_yaw, "the root link's x: the arm stands upright at zero");
    }
    let front = n * out.signum();
    (front.y.atan2(front.x), "where the arm reaches at zero")
}

impl RobotFrame {
    /// Derives the frame from a robot; an error when joint 1 is not vertical.
    pub fn of(robot: &Robot) -> Result<Self> {
        let axes = robot.arm.chain.axes(&Joints::zeros(robot.arm.dof()));
        let (a1, p1) = (robot.mount.transform_vector(axes[0].0), robot.mount.transform_point(axes[0].1));
        if a1.cross(DVec3::Z).length() > 1e-9 {
            return Err(Error::InvalidRobot {
                robot: robot.name.clone(),
                message: "joint 1 is not vertical in the base frame: the reachability database needs it so"
                    .into(),
            });
        }
        let yaw = mount_yaw(robot);
        let in_base = Iso3::new(DQuat::from_rotation_z(yaw), DVec3::new(p1.x, p1.y, 0.0));
        let j2 = in_base.inverse().transform_point(robot.mount.transform_point(axes[1].1));
        let tool_length_m;
        let reach_bound_m;
        match &robot.arm.ik {
            IkBackend::Opw(ik) => {
                let p = ik.params();
                let tip = ik.post() * robot.tool;
                tool_length_m = (tip.translation + DVec3::Z * p.c4).length();
                reach_bound_m = p.c2 + (p.a2 * p.a2 + p.c3 * p.c3).sqrt() + p.b.abs() + tool_length_m;
            }
            IkBackend::Ur(ik) => {
                let tip = ik.tip_at_zero() * robot.tool;
                tool_length_m = (tip.translation - ik.wrist_point()).length();
                // Axis point to axis point from J2 on (the chain's lengths, whatever its frames).
                reach_bound_m = ik.reach_from_j2() + robot.tool.translation.length();
            }
            IkBackend::Spherical(_)
            | IkBackend::Search(_)
            | IkBackend::Redundant(_)
            | IkBackend::Numeric(_)
            | IkBackend::Custom(_) => {
                let chain = &robot.arm.chain;
                let frames = chain.link_frames(&Joints::zeros(chain.dof()));
                let tip = frames.tip() * robot.tool;
                // The second-last joint's origin (joint 5 of six) stands in for the wrist.
                tool_length_m = (tip.translation - frames[chain.dof() - 2].translation).length();
                reach_bound_m = chain.joints[2..].iter().map(|j| j.origin.translation.length()).sum::<f64>()
                    + chain.tip.translation.length()
                    + robot.tool.translation.length();
            }
        }
        let [lo, hi] = robot.arm.limits()[0];
        Ok(Self {
            origin_in_base_m: [p1.x, p1.y],
            yaw_in_base: yaw,
            j2_m: [j2.x, j2.z],
            tool_length_m,
            j1_limit: lo.abs().min(hi.abs()),
            reach_bound_m,
        })
    }

    /// The robot frame in the base frame.
    pub fn in_base(&self) -> Iso3 {
        Iso3::new(
            DQuat::from_rotation_z(self.yaw_in_base),
            DVec3::new(self.origin_in_base_m[0], self.origin_in_base_m[1], 0.0),
        )
    }

    /// The floor point under the robot frame's origin at base pose `base` (the inverse of
    /// [`RobotFrame::base_pose_for`]).
    pub fn floor_point_of(&self, base: &crate::robot::BasePose) -> [f64; 2] {
        let (s, c) = base.yaw.sin_cos();
        let [ox, oy] = self.origin_in_base_m;
        [base.x + c * ox - s * oy, base.y + s * ox + c * oy]
    }

    /// The base pose that puts the robot frame's origin at floor point `(x, y)` with x′ at `yaw`.
    pub fn base_pose_for(&self, floor: [f64; 2], yaw: f64) -> crate::robot::BasePose {
        let base_yaw = yaw - self.yaw_in_base;
        let (s, c) = base_yaw.sin_cos();
        let [ox, oy] = self.origin_in_base_m;
        crate::robot::BasePose::new(floor[0] - (c * ox - s * oy), floor[1] - (s * ox + c * oy), base_yaw)
    }
}

/// The voxel grid: centres at `x′ = (i + ½)·v`, `y′ = (j − ny_half)·v`, `z′ = (k + ½)·v`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VoxelGrid {
    /// Edge, m.
    pub voxel_m: f64,
    /// Voxels along x′.
    pub nx: usize,
    /// Voxels along y′ (odd: y′ = 0 is a centre plane).
    pub ny: usize,
    /// Voxels along z′.
    pub nz: usize,
}

impl VoxelGrid {
    /// Number of voxels.
    pub fn len(&self) -> usize {
        self.nx * self.ny * self.nz
    }

    /// Whether the grid is empty.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The flat index of voxel `(i, j, k)`.
    pub fn index(&self, i: usize, j: usize, k: usize) -> usize {
        (k * self.ny + j) * self.nx + i
    }

    /// The centre of a voxel, robot frame.
    pub fn center(&self, i: usize, j: usize, k: usize) -> DVec3 {
        let v = self.voxel_m;
        DVec3::new((i as f64 + 0.5) * v, (j as f64 - (self.ny / 2) as f64) * v, (k as f64 + 0.5) * v)
    }

    /// The voxel holding a point of the robot frame.
    pub fn locate(&self, p: DVec3) -> Option<(usize, usize, usize)> {
        let v = self.voxel_m;
        let i = (p.x / v).floor();
        let j = (p.y / v + 0.5).floor() + (self.ny / 2) as f64;
        let k = (p.z / v).floor();
        let inside = |x: f64, n: usize| x >= 0.0 && x < n as f64;
        (inside(i, self.nx) && inside(j, self.ny) && inside(k, self.nz))
            .then_some((i as usize, j as usize, k as usize))
    }
}

/// A reachability database for one polar band.
#[derive(Debug, Clone, PartialEq)]
pub struct ReachDatabase {
    /// Robot name (information only; [`file::Fingerprint`] decides compatibility).
    pub robot: String,
    /// What the content depends on.
    pub fingerprint: file::Fingerprint,
    /// The parameters it was built with.
    pub params: ReachParams,
    /// The robot frame.
    pub frame: RobotFrame,
    /// The grid.
    pub grid: VoxelGrid,
    /// Per voxel: how many sampled directions have a solution (0..=samples).
    pub reached: Vec<u8>,
    /// Per voxel: IK solutions found over all sampled (direction, roll) pairs (each analytic
    /// branch within the limits once).
    pub solutions: Vec<u32>,
}

/// How a voxel's samples are solved: the lean OPW or UR path or the generic IK.
enum Solver<'a> {
    /// `a`: the robot frame in the OPW base frame.
    Opw {
        ik: &'a crate::robot::OpwIk,
        a: Iso3,
        samples: Vec<(DMat3, DVec3)>,
    },
    /// Per sample `R₀₆` and the offset of `p₁₆` from the voxel centre mapped to the root frame
    /// ([`crate::robot::UrIk::lean_inputs`]).
    Ur {
        ik: &'a crate::robot::UrIk,
        samples: Vec<(DMat3, DVec3)>,
    },
    Generic {
        robot: &'a Robot,
        samples: Vec<Iso3>,
    },
}

impl ReachDatabase {
    /// Builds the database in parallel; `progress(done, total)` is called from worker threads
    /// as layers of voxels finish.
    pub fn build(
        robot: &Robot,
        params: &ReachParams,
        progress: &(dyn Fn(usize, usize) + Sync),
    ) -> Result<Self> {
        params.validate()?;
        let frame = RobotFrame::of(robot)?;
        let v = params.voxel_m;
        let [j2x, j2z] = frame.j2_m;
        let rb = frame.reach_bound_m;
        let grid = VoxelGrid {
            voxel_m: v,
            nx: ((j2x + rb).max(v) / v).ceil() as usize,
            ny: 2 * (rb / v).ceil() as usize + 1,
            nz: ((j2z + rb).max(v) / v).ceil() as usize,
        };
        // Tool frames of every (direction, roll) sample in the robot frame.
        let steps = roll_steps(params.roll_step_deg.to_radians())?;
        let polar = params.polar_samples();
        let tool_rotations: Vec<DQuat> = polar
            .iter()
            .flat_map(|&t| {
                let z = frame_with_z(DVec3::new(t.sin(), 0.0, t.cos()));
                (0..steps)
                    .map(move |m| z * DQuat::from_rotation_z(m as f64 * std::f64::consts::TAU / steps as f64))
            })
            .collect();
        // a: robot frame → arm root.
        let a = robot.mount.inverse() * frame.in_base();
        let solver = match &robot.arm.ik {
            IkBackend::Opw(ik) => {
                let g = (ik.post() * robot.tool).inverse();
                let c4 = ik.params().c4;
                let a = ik.pre().inverse() * a;
                let samples = tool_rotations
                    .iter()
                    .map(|r| {
                        let q = a.rotation * *r * g.rotation;
                        let rot = DMat3::from_quat(q);
                        // wrist = a·p + (a.R·R·g.t − c4·Q·z)
                        let offset = a.rotation * (*r * g.translation) - rot.z_axis * c4;
                        (rot, offset)
                    })
                    .collect();
                Solver::Opw { ik, a, samples }
            }
            IkBackend::Ur(ik) => {
                let g = robot.tool.inverse();
                let samples = tool_rotations
                    .iter()
                    .map(|r| {
                        // flange = a · (r, p) · g: rotation a.R·r·g.R, position a·p + a.R·r·g.t;
                        // the closed form's inputs are affine in the position.
                        let rot = DMat3::from_quat(a.rotation * *r * g.rotation);
                        ik.lean_inputs(&rot, a.rotation * (*r * g.translation))
                    })
                    .collect();
                Solver::Ur { ik, samples }
            }
            IkBackend::Spherical(_)
            | IkBackend::Search(_)
            | IkBackend::Redundant(_)
            | IkBackend::Numeric(_)
            | IkBackend::Custom(_) => Solver::Generic {
                robot,
                samples: tool_rotations.iter().map(|r| Iso3::from_rotation(*r)).collect(),
            },
        };
        let mut limits = robot.arm.limits();
        let j1_res = params.j1_res_deg.to_radians();
        limits[0] = [limits[0][0].max(-j1_res), limits[0][1].min(j1_res)];
        let j2 = DVec3::new(j2x, 0.0, j2z);
        let per_layer = grid.nx * grid.ny;
        let done = AtomicUsize::new(0);
        let layers: Vec<(Vec<u8>, Vec<u32>)> = (0..grid.nz)
            .into_par_iter()
            .map(|k| {
                let mut reached = vec![0u8; per_layer];
                let mut sols = vec![0u32; per_layer];
                for j in 0..grid.ny {
                    for i in 0..grid.nx {
                        let p = grid.center(i, j, k);
                        if (p - j2).length() > rb + 1e-9 {
                            continue;
                        }
                        let (r, s) = solve_voxel(&solver, &a, p, &limits, steps);
                        reached[j * grid.nx + i] = r;
                        sols[j * grid.nx + i] = s;
                    }
                }
                let d = done.fetch_add(per_layer, Ordering::Relaxed) + per_layer;
                progress(d, grid.len());
                (reached, sols)
            })
            .collect();
        let (mut reached, mut solutions) = (Vec::with_capacity(grid.len()), Vec::with_capacity(grid.len()));
        for (r, s) in layers {
            reached.extend(r);
            solutions.extend(s);
        }
        Ok(Self {
            robot: robot.name.clone(),
            fingerprint: file::Fingerprint::of(robot, params),
            params: *params,
            frame,
            grid,
            reached,
            solutions,
        })
    }

    /// Whether voxel `idx` is valid (every sampled direction reached).
    pub fn is_valid(&self, idx: usize) -> bool {
        self.reached[idx] as usize == self.params.samples
    }

    /// Whether the voxel holding robot-frame point `p` is valid (false outside the grid).
    pub fn valid_at(&self, p: DVec3) -> bool {
        self.grid.locate(p).is_some_and(|(i, j, k)| self.is_valid(self.grid.index(i, j, k)))
    }

    /// Number of valid voxels.
    pub fn valid_count(&self) -> usize {
        (0..self.grid.len()).filter(|&i| self.is_valid(i)).count()
    }

    /// Fraction of sampled directions reached at voxel `idx`.
    pub fn reached_fraction(&self, idx: usize) -> f64 {
        self.reached[idx] as f64 / self.params.samples as f64
    }

    /// Mean number of IK solutions per sampled (direction, roll) at voxel `idx`.
    pub fn mean_solutions(&self, idx: usize) -> f64 {
        let steps = roll_steps(self.params.roll_step_deg.to_radians()).unwrap_or(1);
        self.solutions[idx] as f64 / (self.params.samples * steps) as f64
    }

    /// Reachable azimuth width per base pose, `Δφ_max = 2·(j1_lim − j1_res)`, rad.
    pub fn azimuth_width(&self) -> f64 {
        2.0 * (self.frame.j1_limit - self.params.j1_res_deg.to_radians()).max(0.0)
    }
}

/// Counts, for one voxel centre `p` (robot frame), the directions reached and the solutions.
fn solve_voxel(solver: &Solver, a: &Iso3, p: DVec3, limits: &[[f64; 2]], steps: usize) -> (u8, u32) {
    let mut reached = 0u8;
    let mut total = 0u32;
    let mut direction_hit = false;
    let mut count_sample = |s: usize, n: u32| {
        if s.is_multiple_of(steps) {
            direction_hit = false;
        }
        total += n;
        if n > 0 && !direction_hit {
            direction_hit = true;
            reached += 1;
        }
    };
    match solver {
        Solver::Opw { ik, a, samples } => {
            let pa = a.transform_point(p);
            for (s, (rot, offset)) in samples.iter().enumerate() {
                let mut n = 0u32;
                ik.lean_branches(rot, pa + *offset, |q| {
                    if q.iter().zip(limits).all(|(v, l)| turn_within(*v, *l)) {
                        n += 1;
                    }
                });
                count_sample(s, n);
            }
        }
        Solver::Ur { ik, samples } => {
            let pa = a.transform_point(p);
            // Only joints narrower than a full turn need their angle (atan2) for the limits.
            let narrow: [bool; 6] =
                std::array::from_fn(|i| limits[i][1] - limits[i][0] < std::f64::consts::TAU);
            for (s, (rot, offset)) in samples.iter().enumerate() {
                // Up to 8 branches, repeated at singularities: count the distinct ones.
                let mut seen = [[[0.0; 2]; 6]; 8];
                let mut n = 0usize;
                let keep_q1 = |[s, c]: [f64; 2]| !narrow[0] || turn_within(s.atan2(c), limits[0]);
                ik.lean_branches_where(rot, pa + *offset, keep_q1, |sc| {
                    let within =
                        (1..6).all(|i| !narrow[i] || turn_within(sc[i][0].atan2(sc[i][1]), limits[i]));
                    let same = |o: &[[f64; 2]; 6]| {
                        o.iter()
                            .zip(&sc)
                            .all(|(x, y)| (x[0] - y[0]).abs() < 1e-9 && (x[1] - y[1]).abs() < 1e-9)
                    };
                    if within && n < 8 && !seen[..n].iter().any(same) {
                        seen[n] = sc;
                        n += 1;
                    }
                });
                count_sample(s, n as u32);
            }
        }
        Solver::Generic { robot, samples } => {
            for (s, r) in samples.iter().enumerate() {
                let tool = Iso3::new(r.rotation, p);
                let flange = *a * tool * robot.tool.inverse();
                let mut branches: Vec<_> = robot
                    .arm
                    .ik(&flange)
                    .into_iter()
                    .filter(|q| turn_within(q[0], limits[0]))
                    .map(|q| q.map(crate::robot::wrap_angle))
                    .collect();
                crate::robot::dedup_solutions(&mut branches);
                count_sample(s, branches.len() as u32);
            }
        }
    }
    (reached, total)
}
