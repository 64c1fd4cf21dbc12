//! ⑤ Clusters: the set cover over the bigraph, the azimuth split, one base pose per cluster,
//! footprint repair and the IK post-check (paper section IV.C).
//!
//! - **Input**: [`PlacementInputs`] — the bigraph, the targets' tool-tip points, the robot, the
//!   scene and the robot frame, the one bundle that every placement method (this one and the
//!   baselines) works from — and [`ClusterParams`].
//! - **Output**: [`Clusters`]: each a floor point, a base pose (x, y, yaw) and its targets, with
//!   the cover's certified lower bound.
//! - **Steps**: (1) unit-cost set cover, rows = reachable targets, columns = floor points;
//!   (2) for every chosen set, the circular azimuth range `Δφ = 2π − largest gap`; a set with
//!   `Δφ ≤ Δφ_max` becomes a cluster whose yaw is the middle of its arc, and its targets leave
//!   every other set; when no set fits, the widest-populated arc of width `Δφ_max` among the sets
//!   becomes a cluster; repeat; (3) the base pose puts joint 1's axis on the floor point with x′
//!   at the yaw; (4) a footprint that overlaps an obstacle is turned to another yaw that keeps
//!   every azimuth within reach, or the floor point is banned and the cover solved again;
//!   (5) every target is checked by IK from its cluster's base (roll sampled) and from the
//!   corners of the localisation tolerance's box around it ([`PlacementInputs::tolerance`]); a
//!   target not reached from all of them moves to a cluster that reaches it so, else stays where
//!   it is reached at all (fragile), else moves to a cluster that reaches it or opens a new one,
//!   and is counted; (6) the refinement off the grid empties small clusters into neighbours
//!   moved to a pose that reaches both ([`ClusterParams::refine`]); (7) optionally, each base
//!   pose moves to where it survives the largest multiple of the tolerance
//!   ([`ClusterParams::maximise_margin`]); (8) [`robustness`] measures what each base pose
//!   survives. With the default azimuth-window columns, steps (1)–(2) are
//!   one cover whose columns are base poses, and with a tolerance each column holds only the
//!   targets it reaches robustly (asked lazily, `cover_robustly`), so step (5) has nothing left
//!   to check but the fragile targets.
//! - **Guarantees**: every reachable target is in exactly one cluster and has an IK solution from
//!   its base pose; no base footprint overlaps an obstacle; the targets [`robustness`] does not
//!   list as fragile are reached from every corner of the tolerance's box (the interior is
//!   sampled in the tests, not guaranteed); deterministic for a given seed.

use glam::DVec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;

use crate::bigraph::{Bigraph, Csr, Unreachable, effective_azimuth};
use crate::cover::{CoverProblem, CoverResult, Limits, SolverKind};
use crate::error::{Error, Result};
use crate::reach::{ReachDatabase, RobotFrame};
use crate::robot::{BasePose, BaseTolerance, Configuration, Joints, Robot, RollStep, wrap_angle};
use crate::task::{FloorObstacles, Scene, Target};

/// One cluster: a base pose and the targets served from it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Cluster {
    /// The base pose.
    pub base: BasePose,
    /// Joint 1's axis on the floor, m.
    pub floor_point: [f64; 2],
    /// The target indices, ascending.
    pub targets: Vec<usize>,
}

/// What the cover said.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CoverSummary {
    /// Solver name (a baseline's method name: it solves no cover).
    pub solver: String,
    /// Number of floor points chosen.
    pub cost: f64,
    /// Certified lower bound on the number of floor points (`None`: a heuristic placement
    /// certifies none).
    pub lower_bound: Option<f64>,
    /// `optimal`, `completed`, `time_limit`, ….
    pub status: String,
}

/// The clusters and how they came about.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Clusters {
    /// The clusters, in the order they were formed.
    pub clusters: Vec<Cluster>,
    /// The cover of the last solve.
    pub cover: CoverSummary,
    /// Targets that passed the bigraph but failed the IK post-check and were moved or given a
    /// new cluster.
    pub ik_repairs: usize,
    /// Clusters emptied into a neighbour moved off the grid (`refine_by_merging`).
    #[serde(default)]
    pub refined_away: usize,
    /// Base poses moved off the grid to a larger margin (`maximise_margins`).
    #[serde(default)]
    pub moved_for_margin: usize,
    /// Clusters turned to another yaw because the footprint collided.
    pub yaw_repairs: usize,
    /// Floor points banned because no allowed yaw cleared the footprint.
    pub banned_floor_points: usize,
    /// Targets lost in the post-check (no IK solution from any candidate base).
    pub unreachable: Vec<(usize, Unreachable)>,
}

/// What one base pose survives of the base's localisation error.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PoseRobustness {
    /// The cluster (index into the plan's `clusters`).
    pub cluster: usize,
    /// The share of its targets reached (collision-free IK, footprint clear) from every check
    /// pose of the plan's tolerance ([`BaseTolerance::check_poses`]).
    pub robust_share: f64,
    /// Its targets that are not.
    pub fragile_targets: Vec<usize>,
    /// The largest multiple of the tolerance (up to [`MAX_SURVIVED_SCALE`]×, resolved to 1/8 of
    /// it; 0 when even 1/8 of it fails) at whose check poses every target is still reached.
    pub survives: BaseTolerance,
}

/// The largest multiple of the tolerance [`robustness`] looks for.
pub const MAX_SURVIVED_SCALE: f64 = 4.0;

/// The robustness of every cluster's base pose to `tolerance` (the default tolerance's shape
/// when it is zero, so that a plan made without one still says what it survives).
pub fn robustness(
    inputs: &PlacementInputs,
    clusters: &[Cluster],
    tolerance: BaseTolerance,
) -> Vec<PoseRobustness> {
    let unit = if tolerance.is_zero() { BaseTolerance::default() } else { tolerance };
    clusters
        .iter()
        .enumerate()
        .map(|(c, cl)| {
            let all_within = |k: f64| {
                let tol = unit.scaled(k);
                cl.targets.par_iter().all(|&t| inputs.reaches_within(&cl.base, t, &tol))
            };
            let fragile: Vec<usize> = cl
                .targets
                .par_iter()
                .copied()
                .filter(|&t| !inputs.reaches_within(&cl.base, t, &unit))
                .collect();
            // Doubling from 1 while it holds, then halving the bracket down to 1/8.
            let (mut lo, mut hi) = if fragile.is_empty() { (1.0, 2.0) } else { (0.0, 1.0) };
            if fragile.is_empty() {
                while hi <= MAX_SURVIVED_SCALE && all_within(hi) {
                    lo = hi;
                    hi *= 2.0;
                }
            }
            if lo < MAX_SURVIVED_SCALE {
                while hi - lo > 0.125 {
                    let m = 0.5 * (lo + hi);
                    if all_within(m) {
                        lo = m;
                    } else {
                        hi = m;
                    }
                }
            }
            let n = cl.targets.len().max(1) as f64;
            PoseRobustness {
                cluster: c,
                robust_share: 1.0 - fragile.len() as f64 / n,
                fragile_targets: fragile,
                survives: unit.scaled(lo.min(MAX_SURVIVED_SCALE)),
            }
        })
        .collect()
}

/// Wall time of the cluster stage's steps, seconds (reported in `timing.json`, never in the plan).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ClusterTimings {
    /// Set cover (all solves).
    pub cover_s: f64,
    /// Azimuth split, base poses and footprint repair.
    pub split_s: f64,
    /// IK post-check and repairs.
    pub ik_check_s: f64,
    /// The columns' robust reach (with a tolerance).
    pub robust_reach_s: f64,
    /// Refinement off the grid.
    pub refine_s: f64,
    /// Moving the base poses to their largest margin.
    #[serde(default)]
    pub margin_s: f64,
}

/// How the cover and the azimuth constraint are combined.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ClusterMethod {
    /// One cover column per floor point and maximal azimuth window of width `Δφ_max` whose
    /// footprint clears the obstacles at some allowed yaw: the cover's result is a clustering,
    /// and its lower bound bounds the number of base poses.
    #[default]
    AzimuthColumns,
    /// The paper's: cover with one column per floor point, then split the chosen sets by azimuth
    /// (the bound then bounds floor points, not base poses).
    CoverThenSplit,
}

crate::choice!(ClusterMethod, "cluster method", {
    AzimuthColumns => "azimuth_columns" ["azimuth-columns"]: "Cover with (floor point, azimuth window) columns: the bound bounds base poses",
    CoverThenSplit => "cover_then_split" ["cover-then-split"]: "The paper's: cover floor points, then split the chosen sets by azimuth",
});

/// Parameters of the cluster stage.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClusterParams {
    /// How cover and azimuth split combine.
    pub method: ClusterMethod,
    /// The set-cover solver.
    pub solver: SolverKind,
    /// The cover solver's limits and seed.
    pub limits: Limits,
    /// After the cover, try to empty each cluster, smallest first, into a neighbour moved off
    /// the grid to a pose that reaches both clusters' targets as they were reached
    /// (`refine_by_merging`).
    pub refine: bool,
    /// Then move each base pose whose targets are all reached robustly, off the grid, to where
    /// it survives the largest multiple of the tolerance (`maximise_margins`).
    pub maximise_margin: bool,
}

/// The circular range of a set of angles: `(start, width)`, the arc running counter-clockwise
/// from `start` over `width = 2π − largest gap`.
pub fn circular_range(angles: &[f64]) -> (f64, f64) {
    if angles.is_empty() {
        return (0.0, 0.0);
    }
    let mut a: Vec<f64> = angles.iter().map(|x| x.rem_euclid(TAU)).collect();
    a.sort_by(f64::total_cmp);
    let mut best = (a[0] + TAU - a[a.len() - 1], 0usize); // the gap wrapping past 2π
    for k in 1..a.len() {
        let g = a[k] - a[k - 1];
        if g > best.0 {
            best = (g, k);
        }
    }
    (a[best.1], TAU - best.0)
}

/// The arc of width `w` holding the most of `angles`: `(start, members)` with member indices
/// into `angles`.
pub fn best_window(angles: &[f64], w: f64) -> (f64, Vec<usize>) {
    let mut order: Vec<usize> = (0..angles.len()).collect();
    let norm: Vec<f64> = angles.iter().map(|x| x.rem_euclid(TAU)).collect();
    order.sort_by(|&i, &j| norm[i].total_cmp(&norm[j]).then(i.cmp(&j)));
    let n = order.len();
    let at = |k: usize| norm[order[k % n]] + if k >= n { TAU } else { 0.0 };
    let (mut best, mut best_start, mut hi) = (0usize, 0usize, 0usize);
    for lo in 0..n {
        hi = hi.max(lo);
        while hi + 1 < lo + n && at(hi + 1) - at(lo) <= w + 1e-12 {
            hi += 1;
        }
        if hi - lo + 1 > best {
            best = hi - lo + 1;
            best_start = lo;
        }
    }
    let members = (best_start..best_start + best).map(|k| order[k % n]).collect();
    (at(best_start), members)
}

/// A candidate cluster of the cover: a floor point and a base pose there (its targets are a row
/// of a [`Csr`], ~2.5 · 10⁸ entries at 10⁶ targets).
struct Column {
    floor: u32,
    base: BasePose,
}

/// Accepts configuration `q` for target `t` at a base pose: `accept(base, t, q)`.
pub type Accept<'a> = &'a (dyn Fn(&BasePose, usize, &Joints) -> bool + Sync);

/// Floor points per parallel chunk of [`azimuth_columns`].
const COLUMN_CHUNK: usize = 1 << 14;

/// A yaw whose reach (`azimuth_width` wide) holds every azimuth of the arc `(start, width)` and
/// that `free` accepts: the arc's middle first, then steps of 1° outwards within the slack; with
/// whether it was turned from the middle.
pub(crate) fn free_yaw(
    start: f64,
    width: f64,
    azimuth_width: f64,
    free: impl Fn(f64) -> bool,
) -> Option<(f64, bool)> {
    let mid = start + 0.5 * width;
    let slack = 0.5 * (azimuth_width - width).max(0.0);
    let step = 1f64.to_radians();
    let n = (slack / step).floor() as i64;
    std::iter::once(0)
        .chain((1..=n).flat_map(|k| [k, -k]))
        .map(|k| (wrap_angle(mid + k as f64 * step), k != 0))
        .find(|&(yaw, _)| free(yaw))
}

/// What every placement method works from — reachplan's cover ([`assign`]) and the baselines
/// alike: the bigraph and what it was built from, with the reach and footprint queries they all
/// ask.
#[derive(Clone, Copy)]
pub struct PlacementInputs<'a> {
    /// The robot.
    pub robot: &'a Robot,
    /// The targets.
    pub targets: &'a [Target],
    /// Their tool-tip points, world frame.
    pub tips: &'a [DVec3],
    /// The bigraph (free floor points and who reaches whom).
    pub bigraph: &'a Bigraph,
    /// The reachability databases, one per band.
    pub databases: &'a [ReachDatabase],
    /// The scene.
    pub scene: &'a Scene,
    /// The scene's floor obstacles for the robot's base (footprint checks).
    pub floor: &'a FloorObstacles<'a>,
    /// The robot frame.
    pub frame: &'a RobotFrame,
    /// Reachable azimuth width per base pose `Δφ_max`, rad.
    pub azimuth_width: f64,
    /// Roll sampling of every IK query.
    pub roll_step: RollStep,
    /// Accepts a configuration for a target at a base pose (the collision model; with the
    /// drilling cycle, the hole reached from it too).
    pub accept: Accept<'a>,
    /// The base's localisation error a target's reach must survive
    /// ([`PlacementInputs::reaches_robustly`]).
    pub tolerance: BaseTolerance,
    /// Seed of every random choice.
    pub seed: u64,
    /// Whether a target that the footprint leaves in no azimuth window of any floor point is
    /// dropped as unreachable ([`Unreachable::NoFloorPoint`]) rather than an error
    /// ([`Error::InfeasibleCover`]): the run's `allow_unreachable`.
    pub allow_unreachable: bool,
    /// The answers of [`PlacementInputs::reaches_within`] so far.
    pub reach_memo: &'a ReachMemo,
}

/// The answers of [`PlacementInputs::reaches_within`], a function of the pose, the target and
/// the tolerance (for the inputs it was made with): the robustness figure asks again what the
/// placement asked of its clusters' poses.
#[derive(Debug, Default)]
pub struct ReachMemo(std::sync::Mutex<std::collections::HashMap<ReachKey, bool>>);

/// The bits of a pose, a target and a tolerance.
type ReachKey = ([u64; 3], usize, [u64; 2]);

impl ReachMemo {
    /// The answer for `(pose, t, tolerance)`, asked of `f` once.
    fn answer(&self, pose: &BasePose, t: usize, tolerance: &BaseTolerance, f: impl FnOnce() -> bool) -> bool {
        let key = (
            [pose.x, pose.y, pose.yaw].map(f64::to_bits),
            t,
            [tolerance.xy_m, tolerance.yaw_deg].map(f64::to_bits),
        );
        let known = self.0.lock().map(|m| m.get(&key).copied()).unwrap_or(None);
        if let Some(answer) = known {
            return answer;
        }
        let answer = f();
        if let Ok(mut m) = self.0.lock() {
            m.insert(key, answer);
        }
        answer
    }
}

impl std::fmt::Debug for PlacementInputs<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PlacementInputs")
            .field("targets", &self.targets.len())
            .field("floor_points", &self.bigraph.floor.points.len())
            .finish_non_exhaustive()
    }
}

impl PlacementInputs<'_> {
    /// The azimuth of target `t` seen from floor point `f` ([`effective_azimuth`]).
    pub fn azimuth(&self, t: usize, f: u32) -> f64 {
        effective_azimuth(self.bigraph.azimuth[t], self.bigraph.floor.points[f as usize], self.tips[t])
    }

    /// Whether the base footprint at `pose` clears every obstacle (true for a robot without a
    /// base).
    pub fn footprint_free(&self, pose: &BasePose) -> bool {
        self.robot.base.as_ref().is_none_or(|b| self.floor.collision(&b.footprint.corners(pose)).is_none())
    }

    /// A yaw at floor point `p` whose reach holds every azimuth of the arc `(start, width)` and
    /// whose footprint is free: the arc's middle first, then steps of 1° outwards within the
    /// slack `Δφ_max − width`; with whether it was turned from the middle.
    pub fn free_yaw(&self, p: [f64; 2], start: f64, width: f64) -> Option<(f64, bool)> {
        free_yaw(start, width, self.azimuth_width, |yaw| {
            self.footprint_free(&self.frame.base_pose_for(p, yaw))
        })
    }

    /// Whether IK reaches target `t` from `pose` within the joint limits (collisions not asked).
    pub fn reaches_ik(&self, pose: &BasePose, t: usize) -> bool {
        self.robot.reaches(pose, self.tips[t], self.targets[t].direction, self.roll_step)
    }

    /// Whether some accepted (collision-free) configuration reaches target `t` from `pose`.
    pub fn reaches(&self, pose: &BasePose, t: usize) -> bool {
        self.reaching(pose, t, None).is_some()
    }

    /// Whether target `t` is reached ([`PlacementInputs::reaches`]) from `pose` and from every
    /// check pose of `tolerance` around it ([`BaseTolerance::check_poses`]: the box's corners),
    /// and the footprint stays clear at each (asked first: it is the cheap test).
    pub fn reaches_within(&self, pose: &BasePose, t: usize, tolerance: &BaseTolerance) -> bool {
        self.reach_memo.answer(pose, t, tolerance, || self.reaches_within_asked(pose, t, tolerance))
    }

    /// [`PlacementInputs::reaches_within`], not remembered.
    fn reaches_within_asked(&self, pose: &BasePose, t: usize, tolerance: &BaseTolerance) -> bool {
        let poses = tolerance.check_poses(pose);
        if !poses[1..].iter().all(|p| self.footprint_free(p)) {
            return false;
        }
        // The configuration that reached the target from one pose is the first asked at the
        // next: the check poses are centimetres apart, so it (or its roll's nearest
        // solution) mostly reaches it again.
        let mut hint = None;
        poses.iter().all(|p| {
            hint = self.reaching(p, t, hint.as_ref());
            hint.is_some()
        })
    }

    /// [`PlacementInputs::reaches`] with the configuration that holds ([`Robot::reaching_with`]).
    fn reaching(&self, pose: &BasePose, t: usize, hint: Option<&Configuration>) -> Option<Configuration> {
        let (tip, dir) = (self.tips[t], self.targets[t].direction);
        self.robot.reaching_with(pose, tip, dir, self.roll_step, |q| (self.accept)(pose, t, q), hint)
    }

    /// [`PlacementInputs::reaches_within`] the plan's [`PlacementInputs::tolerance`].
    pub fn reaches_robustly(&self, pose: &BasePose, t: usize) -> bool {
        self.reaches_within(pose, t, &self.tolerance)
    }
}

/// The cover stage's view of its inputs: [`PlacementInputs`] and the cover's parameters.
struct Context<'a> {
    inputs: &'a PlacementInputs<'a>,
    params: &'a ClusterParams,
}

impl<'a> std::ops::Deref for Context<'a> {
    type Target = PlacementInputs<'a>;
    fn deref(&self) -> &Self::Target {
        self.inputs
    }
}

impl Context<'_> {
    /// [`PlacementInputs::free_yaw`] at floor point `f`.
    fn free_yaw(&self, f: u32, start: f64, width: f64) -> Option<(f64, bool)> {
        self.inputs.free_yaw(self.bigraph.floor.points[f as usize], start, width)
    }

    /// Whether target `t`'s azimuth is within the reach `Δφ_max` of pose `p`'s heading, as in
    /// the cover's clusters.
    fn in_window(&self, p: &BasePose, t: usize) -> bool {
        let az = effective_azimuth(self.bigraph.azimuth[t], self.frame.floor_point_of(p), self.tips[t]);
        wrap_angle(az - p.yaw - self.frame.yaw_in_base).abs() <= 0.5 * self.azimuth_width + 1e-9
    }
}

/// Solves the cover and forms the clusters.
pub fn assign(inputs: &PlacementInputs, params: &ClusterParams) -> Result<(Clusters, ClusterTimings)> {
    let mut timings = ClusterTimings::default();
    let cx = Context { inputs, params };
    let (bigraph, frame) = (inputs.bigraph, inputs.frame);
    let n = inputs.targets.len();
    let mut reachable: Vec<bool> = (0..n).map(|t| !bigraph.target_points.row(t).is_empty()).collect();
    // Targets the footprint leaves in no column (with `allow_unreachable`).
    let mut blocked: Vec<(usize, Unreachable)> = Vec::new();
    let mut banned = vec![false; bigraph.floor.points.len()];
    let (mut yaw_repairs, mut banned_count) = (0usize, 0usize);
    // Targets known to be reached robustly from their cluster's base pose.
    let mut known_robust = vec![false; n];
    let (mut clusters, summary) = match params.method {
        ClusterMethod::AzimuthColumns => {
            let t = std::time::Instant::now();
            let (columns, members) = azimuth_columns(&cx, &reachable);
            if inputs.allow_unreachable {
                let mut in_column = vec![false; n];
                for &t in &members.items {
                    in_column[t as usize] = true;
                }
                blocked = (0..n)
                    .filter(|&t| reachable[t] && !in_column[t])
                    .map(|t| (t, Unreachable::NoFloorPoint))
                    .collect();
                for &(t, _) in &blocked {
                    reachable[t] = false;
                }
            }
            timings.split_s += t.elapsed().as_secs_f64();
            let (cover, chosen, robust) = cover_robustly(&cx, &columns, members, &reachable, &mut timings)?;
            known_robust = robust;
            let t = std::time::Instant::now();
            let (clusters, repairs) =
                assign_chosen(&cx, &columns, &cover.columns, &chosen, &reachable, &known_robust);
            yaw_repairs += repairs;
            timings.split_s += t.elapsed().as_secs_f64();
            (clusters, summarize(params, &cover))
        }
        ClusterMethod::CoverThenSplit => loop {
            let t = std::time::Instant::now();
            let (cover, cols) = solve_cover(&cx, &reachable, &banned)?;
            timings.cover_s += t.elapsed().as_secs_f64();
            let t = std::time::Instant::now();
            let chosen: Vec<u32> = cover.columns.iter().map(|&c| cols[c]).collect();
            let split = split_by_azimuth(&cx, &chosen, &reachable);
            timings.split_s += t.elapsed().as_secs_f64();
            match split {
                Ok((clusters, repairs)) => {
                    yaw_repairs += repairs;
                    break (clusters, summarize(params, &cover));
                }
                Err(f) => {
                    banned[f as usize] = true;
                    banned_count += 1;
                }
            }
        },
    };
    // IK post-check: an accepted (collision-free, margins kept) configuration for every target,
    // from every check pose of the localisation tolerance around its base pose (the targets the
    // robust cover has checked there already are skipped).
    let t = std::time::Instant::now();
    let failing: Vec<(usize, usize)> = clusters
        .par_iter()
        .enumerate()
        .flat_map_iter(|(c, cl)| {
            cl.targets
                .iter()
                .filter(|&&t| !known_robust[t] && !cx.reaches_robustly(&cl.base, t))
                .map(move |&t| (c, t))
                .collect::<Vec<_>>()
        })
        .collect();
    let mut ik_repairs = 0;
    let mut lost = blocked;
    // The targets left without robust reach at their cluster's pose.
    let mut fragile = vec![false; n];
    // A target that is not reached robustly moves to another cluster that reaches it robustly;
    // where none does, it stays in its own cluster if that reaches it at all (the robustness
    // figure then counts it as fragile: the tolerance never opens a cluster here); else it
    // moves to any cluster that reaches it, or a new one.
    for &(c, t) in &failing {
        fragile[t] = true;
        if !inputs.tolerance.is_zero() {
            if let Some(other) =
                (0..clusters.len()).find(|&o| o != c && cx.reaches_robustly(&clusters[o].base, t))
            {
                clusters[c].targets.retain(|&x| x != t);
                clusters[other].targets.push(t);
                ik_repairs += 1;
                fragile[t] = false;
                continue;
            }
            if cx.reaches(&clusters[c].base, t) {
                continue;
            }
        }
        clusters[c].targets.retain(|&x| x != t);
        ik_repairs += 1;
        if let Some(other) = (0..clusters.len()).find(|&o| o != c && cx.reaches(&clusters[o].base, t)) {
            clusters[other].targets.push(t);
            continue;
        }
        // A new cluster at a floor point of the bigraph, facing the target.
        let mut ik_only = false;
        let placed = bigraph.target_points.row(t).iter().filter(|&&f| !banned[f as usize]).find_map(|&f| {
            let p = bigraph.floor.points[f as usize];
            let (yaw, _) = cx.free_yaw(f, cx.azimuth(t, f), 0.0)?;
            let base = frame.base_pose_for(p, yaw);
            ik_only |= cx.reaches_ik(&base, t);
            cx.reaches(&base, t).then_some(Cluster { base, floor_point: p, targets: vec![t] })
        });
        match placed {
            Some(cl) => clusters.push(cl),
            None if ik_only => lost.push((t, Unreachable::NoFreeConfiguration)),
            None => lost.push((t, Unreachable::NoIkSolution)),
        }
    }
    clusters.retain(|c| !c.targets.is_empty());
    timings.ik_check_s = t.elapsed().as_secs_f64();
    let t = std::time::Instant::now();
    let refined_away = if params.refine { refine_by_merging(&cx, &mut clusters, &fragile) } else { 0 };
    timings.refine_s = t.elapsed().as_secs_f64();
    let t = std::time::Instant::now();
    let moved_for_margin =
        if params.maximise_margin { maximise_margins(&cx, &mut clusters, &fragile) } else { 0 };
    timings.margin_s = t.elapsed().as_secs_f64();
    for c in &mut clusters {
        c.targets.sort_unstable();
    }
    let clusters = Clusters {
        clusters,
        cover: summary,
        ik_repairs,
        refined_away,
        moved_for_margin,
        yaw_repairs,
        banned_floor_points: banned_count,
        unreachable: lost,
    };
    Ok((clusters, timings))
}

/// How far the refinement moves a host cluster's pose: ±[`REFINE_XY_STEPS`] steps of
/// [`REFINE_XY_STEP_M`] in x and y, ±[`REFINE_YAW_STEPS`] of [`REFINE_YAW_STEP_DEG`] in yaw.
const REFINE_XY_STEP_M: f64 = 0.01;
/// See [`REFINE_XY_STEP_M`].
const REFINE_XY_STEPS: i32 = 6;
/// See [`REFINE_XY_STEP_M`].
const REFINE_YAW_STEP_DEG: f64 = 0.5;
/// See [`REFINE_XY_STEP_M`].
const REFINE_YAW_STEPS: i32 = 5;
/// The nearest clusters tried as hosts of each cluster the refinement tries to empty…
const REFINE_HOSTS: usize = 3;
/// … whose poses are at most this far from its own, m.
const REFINE_MAX_DISTANCE_M: f64 = 0.3;
/// Candidate poses tested in parallel between two updates of the order targets are asked in.
const REFINE_CHUNK: usize = 64;

/// Refinement off the grid: each cluster, smallest first, is emptied into one of its
/// [`REFINE_HOSTS`] nearest clusters within [`REFINE_MAX_DISTANCE_M`] that are at least as large
/// when a pose on a lattice around the host's, or around the middle of the two poses (nearest
/// first, up to ±6 cm and ±2.5°), clears the footprint, holds every azimuth of both within the reach `Δφ_max` and reaches their targets as they were
/// reached — robustly ([`PlacementInputs::reaches_robustly`]) unless `fragile` — and the host
/// moves there. A refinement never loses a target, nor the robust reach of one. Returns how
/// many clusters it emptied (they are removed).
fn refine_by_merging(cx: &Context, clusters: &mut Vec<Cluster>, fragile: &[bool]) -> usize {
    let mut offsets = Vec::new();
    for i in -REFINE_XY_STEPS..=REFINE_XY_STEPS {
        for j in -REFINE_XY_STEPS..=REFINE_XY_STEPS {
            for k in -REFINE_YAW_STEPS..=REFINE_YAW_STEPS {
                offsets.push([i, j, k]);
            }
        }
    }
    offsets.sort_by_key(|o| (o[0].abs() + o[1].abs() + o[2].abs(), *o));
    let holds =
        |p: &BasePose, t: usize| if fragile[t] { cx.reaches(p, t) } else { cx.reaches_robustly(p, t) };
    let mut order: Vec<usize> = (0..clusters.len()).collect();
    order.sort_by_key(|&c| (clusters[c].targets.len(), c));
    let mut emptied = 0;
    for s in order {
        let at = clusters[s].base;
        let d = |h: usize| (clusters[h].base.x - at.x).hypot(clusters[h].base.y - at.y);
        let n = clusters[s].targets.len();
        let mut hosts: Vec<usize> = (0..clusters.len())
            .filter(|&h| h != s && clusters[h].targets.len() >= n && d(h) <= REFINE_MAX_DISTANCE_M)
            .collect();
        hosts.sort_by(|&a, &b| d(a).total_cmp(&d(b)).then(a.cmp(&b)));
        hosts.truncate(REFINE_HOSTS);
        for h in hosts {
            let base = clusters[h].base;
            // Around the host's pose, then around the middle of the two.
            let middle = BasePose::new(
                0.5 * (base.x + at.x),
                0.5 * (base.y + at.y),
                wrap_angle(base.yaw + 0.5 * wrap_angle(at.yaw - base.yaw)),
            );
            let candidates: Vec<BasePose> = [base, middle]
                .iter()
                .flat_map(|c| {
                    offsets.iter().map(move |o| {
                        BasePose::new(
                            c.x + f64::from(o[0]) * REFINE_XY_STEP_M,
                            c.y + f64::from(o[1]) * REFINE_XY_STEP_M,
                            wrap_angle(c.yaw + (f64::from(o[2]) * REFINE_YAW_STEP_DEG).to_radians()),
                        )
                    })
                })
                .collect();
            let (small, host) = (&clusters[s].targets, &clusters[h].targets);
            // The cheap tests first (footprint, azimuths, the small cluster's IK), then reach;
            // the targets that failed the last candidates are asked first (which targets are
            // asked first changes the time, not the answer: the first candidate that holds).
            let mut asked: Vec<usize> = small.iter().chain(host).copied().collect();
            let test = |p: &BasePose, asked: &[usize]| -> std::result::Result<(), Option<usize>> {
                let cheap = cx.footprint_free(p)
                    && asked.iter().all(|&t| cx.in_window(p, t))
                    && small.iter().all(|&t| cx.reaches_ik(p, t));
                if !cheap {
                    return Err(None);
                }
                asked.iter().find(|&&t| !holds(p, t)).map_or(Ok(()), |&t| Err(Some(t)))
            };
            let mut found = None;
            for chunk in candidates.chunks(REFINE_CHUNK) {
                let answers: Vec<_> = chunk.par_iter().map(|p| test(p, &asked)).collect();
                if let Some(k) = answers.iter().position(|a| a.is_ok()) {
                    found = Some(chunk[k]);
                    break;
                }
                for t in answers.into_iter().filter_map(|a| a.err().flatten()) {
                    if let Some(k) = asked.iter().position(|&x| x == t) {
                        asked[..=k].rotate_right(1);
                    }
                }
            }
            if let Some(p) = found {
                let moved = std::mem::take(&mut clusters[s].targets);
                let host = &mut clusters[h];
                host.targets.extend(moved);
                host.base = p;
                host.floor_point = cx.frame.floor_point_of(&p);
                emptied += 1;
                break;
            }
        }
    }
    clusters.retain(|c| !c.targets.is_empty());
    emptied
}

/// The margin search's first step, as a multiple of the tolerance; it halves down to
/// [`MARGIN_SCALE_STEP`].
const MARGIN_FIRST_STEP: f64 = 0.5;
/// The margin's resolution, a multiple of the tolerance (as [`robustness`] resolves it).
const MARGIN_SCALE_STEP: f64 = 0.125;
/// The margin search's moves in (x, y, yaw) steps: staying first, then the 6 along one axis,
/// the 12 along two, the 8 along three.
const MARGIN_MOVES: [[i8; 3]; 27] = {
    let mut out = [[0i8; 3]; 27];
    let mut n = 0;
    let mut l1 = 0;
    while l1 <= 3 {
        let mut c = 0;
        while c < 27 {
            let o = [(c / 9) as i8 - 1, (c / 3 % 3) as i8 - 1, (c % 3) as i8 - 1];
            if (o[0].abs() + o[1].abs() + o[2].abs()) as usize == l1 {
                out[n] = o;
                n += 1;
            }
            c += 1;
        }
        l1 += 1;
    }
    out
};

/// Moves each base pose whose targets are all reached robustly (none `fragile`) to where it
/// survives a larger multiple of the plan's tolerance, up to [`MAX_SURVIVED_SCALE`]: a pattern
/// search in x, y and yaw ([`MARGIN_MOVES`], steps of 1/2, 1/4, 1/8 of the tolerance) that
/// takes the first move where the footprint is clear, every azimuth stays within the reach
/// `Δφ_max` and every target is reached from the check poses of the next multiple, 1/8 more
/// ([`PlacementInputs::reaches_within`]); so the margin grows with each move and no target
/// loses its robust reach. Nothing moves without a tolerance. Returns how many poses moved.
fn maximise_margins(cx: &Context, clusters: &mut [Cluster], fragile: &[bool]) -> usize {
    let unit = cx.tolerance;
    if unit.is_zero() {
        return 0;
    }
    let mut moved = 0;
    for cl in clusters.iter_mut() {
        if cl.targets.iter().any(|&t| fragile[t]) {
            continue;
        }
        // The targets that failed last are asked first (the time changes, not the answer).
        let mut asked = cl.targets.clone();
        let test = |p: &BasePose, k: f64, asked: &[usize]| -> std::result::Result<(), Option<usize>> {
            if !cx.footprint_free(p) || !asked.iter().all(|&t| cx.in_window(p, t)) {
                return Err(None);
            }
            let tol = unit.scaled(k);
            asked.iter().find(|&&t| !cx.reaches_within(p, t, &tol)).map_or(Ok(()), |&t| Err(Some(t)))
        };
        let promote = |asked: &mut Vec<usize>, t: usize| {
            if let Some(k) = asked.iter().position(|&x| x == t) {
                asked[..=k].rotate_right(1);
            }
        };
        let (mut pose, mut scale, mut step) = (cl.base, 1.0, MARGIN_FIRST_STEP);
        while scale + MARGIN_SCALE_STEP <= MAX_SURVIVED_SCALE + 1e-9 && step >= MARGIN_SCALE_STEP - 1e-9 {
            let next = scale + MARGIN_SCALE_STEP;
            let (dx, dyaw) = (step * unit.xy_m, (step * unit.yaw_deg).to_radians());
            let candidates: Vec<BasePose> = MARGIN_MOVES
                .iter()
                .map(|o| {
                    let [i, j, k] = o.map(f64::from);
                    BasePose::new(pose.x + i * dx, pose.y + j * dx, wrap_angle(pose.yaw + k * dyaw))
                })
                .collect();
            // Staying and the axis moves first, then the rest: the first that holds is taken.
            let mut found = None;
            for range in [0..7, 7..27] {
                let answers: Vec<_> =
                    candidates[range.clone()].par_iter().map(|p| test(p, next, &asked)).collect();
                found = answers.iter().position(|a| a.is_ok()).map(|k| candidates[range.start + k]);
                for t in answers.into_iter().filter_map(|a| a.err().flatten()) {
                    promote(&mut asked, t);
                }
                if found.is_some() {
                    break;
                }
            }
            match found {
                Some(p) => {
                    pose = p;
                    scale = next;
                }
                None => step *= 0.5,
            }
        }
        if pose != cl.base {
            cl.base = pose;
            cl.floor_point = cx.frame.floor_point_of(&pose);
            moved += 1;
        }
    }
    moved
}

fn summarize(params: &ClusterParams, cover: &CoverResult) -> CoverSummary {
    CoverSummary {
        solver: params.solver.to_string(),
        cost: cover.cost,
        lower_bound: Some(cover.lower_bound),
        status: cover.status.name().to_string(),
    }
}

/// Row numbers of the reachable targets (`u32::MAX` for the others) and their count.
fn rows_of(reachable: &[bool]) -> (Vec<u32>, usize) {
    let mut row_of = vec![u32::MAX; reachable.len()];
    let mut rows = 0u32;
    for (t, r) in reachable.iter().enumerate() {
        if *r {
            row_of[t] = rows;
            rows += 1;
        }
    }
    (row_of, rows as usize)
}

/// The unit-cost cover of the reachable targets by the sets `members(j)`, `j < n_sets` (target
/// indices).
fn solve_sets<'a>(
    cx: &Context,
    n_sets: usize,
    members: impl Fn(usize) -> &'a [u32],
    reachable: &[bool],
) -> Result<CoverResult> {
    let (row_of, rows) = rows_of(reachable);
    let mut col_start = Vec::with_capacity(n_sets + 1);
    col_start.push(0);
    let mut col_rows = Vec::with_capacity((0..n_sets).map(|j| members(j).len()).sum());
    for j in 0..n_sets {
        col_rows.extend(members(j).iter().map(|&t| row_of[t as usize]).filter(|&r| r != u32::MAX));
        col_start.push(col_rows.len());
    }
    let problem = CoverProblem::from_compressed(rows, col_start, col_rows, vec![1.0; n_sets])?;
    solve_problem(cx, &problem, &row_of)
}

/// As [`solve_sets`] with the sets given as the rows of `members`, which becomes the problem
/// without a copy; also returns the targets of each chosen set (in the result's column order).
fn cover_columns(
    cx: &Context,
    members: Csr,
    reachable: &[bool],
    (solver, limits): (SolverKind, Limits),
) -> Result<(CoverResult, Vec<Vec<u32>>)> {
    let (row_of, rows) = rows_of(reachable);
    let Csr { offsets, mut items } = members;
    let mut col_start = Vec::with_capacity(offsets.len());
    col_start.push(0);
    let mut k = 0;
    for w in offsets.windows(2) {
        for i in w[0]..w[1] {
            let r = row_of[items[i] as usize];
            if r != u32::MAX {
                items[k] = r;
                k += 1;
            }
        }
        col_start.push(k);
    }
    items.truncate(k);
    let n_sets = col_start.len() - 1;
    let problem = CoverProblem::from_compressed(rows, col_start, items, vec![1.0; n_sets])?;
    let result = solve_with(cx, &problem, &row_of, solver, limits)?;
    let mut target_of = vec![0u32; rows];
    for (t, &r) in row_of.iter().enumerate() {
        if r != u32::MAX {
            target_of[r as usize] = t as u32;
        }
    }
    let chosen = result
        .columns
        .iter()
        .map(|&j| problem.column(j).iter().map(|&r| target_of[r as usize]).collect())
        .collect();
    Ok((result, chosen))
}

/// Runs the solver; an uncoverable row is an error naming its target.
fn solve_problem(cx: &Context, problem: &CoverProblem, row_of: &[u32]) -> Result<CoverResult> {
    solve_with(cx, problem, row_of, cx.params.solver, cx.params.limits)
}

/// [`solve_problem`] with another solver and limits.
fn solve_with(
    cx: &Context,
    problem: &CoverProblem,
    row_of: &[u32],
    solver: SolverKind,
    limits: Limits,
) -> Result<CoverResult> {
    let result = solver.solver(limits).solve(problem);
    if let crate::cover::Status::Infeasible { rows: bad } = &result.status {
        // Only the footprint (dropped windows, banned points) can make rows uncoverable.
        let names: Vec<String> = bad
            .iter()
            .filter_map(|&r| row_of.iter().position(|&x| x as usize == r))
            .map(|t| cx.targets[t].name.clone())
            .collect();
        return Err(Error::InfeasibleCover { targets: names });
    }
    Ok(result)
}

/// The unit-cost cover over the free, unbanned floor points; returns the result and the floor
/// point of each column.
fn solve_cover(cx: &Context, reachable: &[bool], banned: &[bool]) -> Result<(CoverResult, Vec<u32>)> {
    let bg = cx.bigraph;
    let mut cols = Vec::new();
    for (f, _) in banned.iter().enumerate().filter(|(_, b)| !**b) {
        if bg.point_targets.row(f).iter().any(|&t| reachable[t as usize]) {
            cols.push(f as u32);
        }
    }
    Ok((solve_sets(cx, cols.len(), |j| bg.point_targets.row(cols[j] as usize), reachable)?, cols))
}

/// Every floor point's maximal azimuth windows of width `Δφ_max` that have a collision-free yaw,
/// as candidate clusters (targets ascending).
fn azimuth_columns(cx: &Context, reachable: &[bool]) -> (Vec<Column>, Csr) {
    let w = cx.azimuth_width;
    let windows_of = |f: usize| -> Vec<(Column, Vec<u32>)> {
        let f = f as u32;
        let set: Vec<usize> = cx
            .bigraph
            .point_targets
            .row(f as usize)
            .iter()
            .map(|&t| t as usize)
            .filter(|&t| reachable[t])
            .collect();
        let mut out = Vec::new();
        if set.is_empty() {
            return out;
        }
        let az: Vec<f64> = set.iter().map(|&t| cx.azimuth(t, f).rem_euclid(TAU)).collect();
        let mut windows: Vec<Vec<usize>> = Vec::new();
        let (_, width) = circular_range(&az);
        if width <= w + 1e-12 {
            windows.push(set.clone());
        } else {
            let mut order: Vec<usize> = (0..set.len()).collect();
            order.sort_by(|&i, &j| az[i].total_cmp(&az[j]).then(i.cmp(&j)));
            let n = order.len();
            // end[i]: how many consecutive angles from position i fit in the window.
            let at = |k: usize| az[order[k % n]] + if k >= n { TAU } else { 0.0 };
            let mut ends = vec![0usize; n];
            let mut hi = 0usize;
            for (lo, end) in ends.iter_mut().enumerate() {
                hi = hi.max(lo);
                while hi + 1 < lo + n && at(hi + 1) - at(lo) <= w + 1e-12 {
                    hi += 1;
                }
                *end = hi;
            }
            for lo in 0..n {
                // Window `lo` is not maximal when the previous start's window reaches as far.
                let dominated = if lo == 0 { ends[n - 1] >= ends[0] + n } else { ends[lo - 1] >= ends[lo] };
                if dominated {
                    continue;
                }
                let mut members: Vec<usize> = (lo..=ends[lo]).map(|k| set[order[k % n]]).collect();
                members.sort_unstable();
                windows.push(members);
            }
            windows.sort();
            windows.dedup();
        }
        for members in windows {
            let a: Vec<f64> = members.iter().map(|&t| cx.azimuth(t, f)).collect();
            let (start, width) = circular_range(&a);
            if let Some((yaw, _)) = cx.free_yaw(f, start, width) {
                let p = cx.bigraph.floor.points[f as usize];
                let targets = members.into_iter().map(|t| t as u32).collect();
                out.push((Column { floor: f, base: cx.frame.base_pose_for(p, yaw) }, targets));
            }
        }
        out
    };
    // A chunk of floor points at a time in parallel, appended in order: memory holds the
    // members once, in the CSR, plus one chunk's lists.
    let points = cx.bigraph.point_targets.rows();
    let mut columns = Vec::new();
    let mut members = Csr { offsets: vec![0], items: Vec::new() };
    for start in (0..points).step_by(COLUMN_CHUNK) {
        let end = (start + COLUMN_CHUNK).min(points);
        let chunk: Vec<Vec<(Column, Vec<u32>)>> = (start..end).into_par_iter().map(windows_of).collect();
        for (column, targets) in chunk.into_iter().flatten() {
            columns.push(column);
            members.items.extend(targets);
            members.offsets.push(members.items.len());
        }
    }
    (columns, members)
}

/// What is known of one column member's robust reach.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Known {
    Unchecked,
    Robust,
    Fragile,
}

/// The cover over the columns with robust reach ([`PlacementInputs::reaches_robustly`] at the
/// column's own pose) asked lazily: an unchecked member counts as robust. The chosen columns'
/// members are then checked, and every column of a target found fragile in one of them; this
/// repeats until a cover uses checked members only. A target that no column reaches robustly
/// keeps every column it had (it will be fragile: the tolerance never loses a target). The
/// bound is the last solve's, which is a relaxation of the fully checked robust cover. Returns
/// the
/// cover, the chosen columns' targets and which targets are known to be reached robustly from
/// every chosen column that holds them. Without a tolerance, one plain cover (and no target
/// known robust).
fn cover_robustly(
    cx: &Context,
    columns: &[Column],
    members: Csr,
    reachable: &[bool],
    timings: &mut ClusterTimings,
) -> Result<(CoverResult, Vec<Vec<u32>>, Vec<bool>)> {
    let n = cx.targets.len();
    if cx.tolerance.is_zero() {
        let t = std::time::Instant::now();
        let (cover, chosen) = cover_columns(cx, members, reachable, (cx.params.solver, cx.params.limits))?;
        timings.cover_s += t.elapsed().as_secs_f64();
        return Ok((cover, chosen, vec![false; n]));
    }
    let t = std::time::Instant::now();
    let column_of: Vec<u32> =
        (0..members.rows()).flat_map(|j| std::iter::repeat_n(j as u32, members.row(j).len())).collect();
    let mut lazy = LazyReach {
        known: vec![Known::Unchecked; members.items.len()],
        robust: vec![false; n],
        unchecked: vec![0; n],
    };
    for &t in &members.items {
        lazy.unchecked[t as usize] += 1;
    }
    // A column whose footprint meets an obstacle at some corner is fragile for all its members.
    let clear: Vec<bool> = columns
        .par_iter()
        .map(|c| cx.tolerance.check_poses(&c.base)[1..].iter().all(|p| cx.footprint_free(p)))
        .collect();
    let blocked: Vec<usize> = (0..columns.len())
        .filter(|&j| !clear[j])
        .flat_map(|j| members.offsets[j]..members.offsets[j + 1])
        .collect();
    lazy.record(&members, blocked.iter().map(|&i| (i, Known::Fragile)));
    timings.robust_reach_s += t.elapsed().as_secs_f64();
    let check = |lazy: &mut LazyReach, items: &[usize]| {
        let answers: Vec<(usize, Known)> = items
            .par_iter()
            .map(|&i| {
                let (j, t) = (column_of[i] as usize, members.items[i] as usize);
                (i, if cx.reaches_robustly(&columns[j].base, t) { Known::Robust } else { Known::Fragile })
            })
            .collect();
        lazy.record(&members, answers.into_iter());
    };
    // A few rounds of the configured solver (each within its own time limit; fewer on large
    // problems); then greedy rounds (cheap) until a cover of checked columns. Counted, not
    // timed, so that the plan does not depend on the machine's speed.
    let solver_rounds = (ROBUST_SOLVER_WORK / members.items.len().max(1)).clamp(1, ROBUST_SOLVER_ROUNDS);
    let rows = |lazy: &LazyReach| {
        let rows = (0..members.rows()).map(|j| {
            let span = members.offsets[j]..members.offsets[j + 1];
            span.filter(|&i| lazy.counts(i, members.items[i] as usize)).map(|i| members.items[i]).collect()
        });
        Csr::from_rows(rows.collect())
    };
    let mut round = 0;
    loop {
        round += 1;
        let t = std::time::Instant::now();
        let solver = if round <= solver_rounds { cx.params.solver } else { SolverKind::Greedy };
        let (mut cover, chosen) = cover_columns(cx, rows(&lazy), reachable, (solver, cx.params.limits))?;
        timings.cover_s += t.elapsed().as_secs_f64();
        let t = std::time::Instant::now();
        let unchecked: Vec<usize> = cover
            .columns
            .iter()
            .flat_map(|&j| members.offsets[j]..members.offsets[j + 1])
            .filter(|&i| lazy.known[i] == Known::Unchecked)
            .collect();
        if unchecked.is_empty() {
            timings.robust_reach_s += t.elapsed().as_secs_f64();
            // This last solve's bound holds for the robust cover: every target is now robust in
            // some checked column (its fragile members left out, as the fully checked cover
            // would) or checked everywhere (all its members in, as it would), and an unchecked
            // member only counts one more. (An earlier solve's need not: it leaves out the
            // fragile members of a target that may yet keep them all.)
            cover.lower_bound = cover.lower_bound.min(cover.cost);
            cover.gap = if cover.cost > 0.0 { (cover.cost - cover.lower_bound) / cover.cost } else { 0.0 };
            if cover.gap <= 0.0 {
                cover.status = crate::cover::Status::Optimal;
            } else if solver != cx.params.solver {
                cover.status = crate::cover::Status::IterationLimit;
            }
            return Ok((cover, chosen, lazy.robust));
        }
        check(&mut lazy, &unchecked);
        // A target fragile where it was chosen and robust nowhere yet has all its columns
        // checked, so that it either finds a robust one or settles as fragile.
        let mut doubtful = vec![false; n];
        for &i in &unchecked {
            let t = members.items[i] as usize;
            doubtful[t] |= lazy.known[i] == Known::Fragile && !lazy.robust[t] && lazy.unchecked[t] > 0;
        }
        let rest: Vec<usize> = (0..members.items.len())
            .filter(|&i| lazy.known[i] == Known::Unchecked && doubtful[members.items[i] as usize])
            .collect();
        check(&mut lazy, &rest);
        timings.robust_reach_s += t.elapsed().as_secs_f64();
    }
}

/// The configured solver's rounds in [`cover_robustly`] before greedy ones: this much work
/// (rounds × column members) …
const ROBUST_SOLVER_WORK: usize = 2_000_000;
/// … and between 1 and this many rounds.
const ROBUST_SOLVER_ROUNDS: usize = 8;

/// What [`cover_robustly`] knows: per column member its robust reach; per target whether some
/// member is robust and how many are unchecked.
struct LazyReach {
    known: Vec<Known>,
    robust: Vec<bool>,
    unchecked: Vec<u32>,
}

impl LazyReach {
    /// Records answers for members not known before.
    fn record(&mut self, members: &Csr, answers: impl Iterator<Item = (usize, Known)>) {
        for (i, a) in answers {
            if self.known[i] == Known::Unchecked {
                let t = members.items[i] as usize;
                self.known[i] = a;
                self.unchecked[t] -= 1;
                self.robust[t] |= a == Known::Robust;
            }
        }
    }

    /// Whether member `i` (of target `t`) counts in the cover: unless known fragile, or when
    /// every member of `t` is known fragile (it keeps them all).
    fn counts(&self, i: usize, t: usize) -> bool {
        self.known[i] != Known::Fragile || (self.unchecked[t] == 0 && !self.robust[t])
    }
}

/// Turns the chosen columns into clusters: the largest first takes its targets, the next its
/// remaining ones, …; each cluster's yaw is re-centred on the targets it kept.
fn assign_chosen(
    cx: &Context,
    columns: &[Column],
    chosen: &[usize],
    targets: &[Vec<u32>],
    reachable: &[bool],
    robust: &[bool],
) -> (Vec<Cluster>, usize) {
    // Positions into `chosen` (and `targets`), the largest set first, then the lower column.
    let mut order: Vec<usize> = (0..chosen.len()).collect();
    order.sort_by(|&a, &b| targets[b].len().cmp(&targets[a].len()).then(chosen[a].cmp(&chosen[b])));
    let mut assigned: Vec<bool> = reachable.iter().map(|r| !r).collect();
    let mut out = Vec::new();
    let mut repairs = 0;
    for k in order {
        let col = &columns[chosen[k]];
        let f = col.floor;
        let floor_point = cx.bigraph.floor.points[f as usize];
        let members: Vec<usize> = targets[k].iter().map(|&t| t as usize).filter(|&t| !assigned[t]).collect();
        if members.is_empty() {
            continue;
        }
        let a: Vec<f64> = members.iter().map(|&t| cx.azimuth(t, f)).collect();
        let (start, width) = circular_range(&a);
        // Re-centred on the targets it kept, unless that loses the robust reach of one (the
        // column's members were checked at the column's pose).
        let base = match cx.free_yaw(f, start, width) {
            Some((yaw, turned)) => {
                let base = cx.frame.base_pose_for(floor_point, yaw);
                let keeps = |t: &usize| !robust[*t] || cx.reaches_robustly(&base, *t);
                if base == col.base || members.par_iter().all(keeps) {
                    repairs += usize::from(turned);
                    base
                } else {
                    col.base
                }
            }
            None => col.base,
        };
        for &t in &members {
            assigned[t] = true;
        }
        out.push(Cluster { base, floor_point, targets: members });
    }
    (out, repairs)
}

/// Splits the chosen sets into clusters of azimuth width ≤ Δφ_max; `Err(floor point)` when a
/// cluster's footprint collides at every allowed yaw (the caller bans it and solves again).
fn split_by_azimuth(
    cx: &Context,
    chosen: &[u32],
    reachable: &[bool],
) -> std::result::Result<(Vec<Cluster>, usize), u32> {
    let w = cx.azimuth_width;
    let mut assigned: Vec<bool> = reachable.iter().map(|r| !r).collect();
    let mut sets: Vec<(u32, Vec<usize>)> = chosen
        .iter()
        .map(|&f| {
            (
                f,
                cx.bigraph
                    .point_targets
                    .row(f as usize)
                    .iter()
                    .map(|&t| t as usize)
                    .filter(|&t| reachable[t])
                    .collect(),
            )
        })
        .collect();
    let mut clusters = Vec::new();
    let mut repairs = 0;
    loop {
        for (_, s) in &mut sets {
            s.retain(|&t| !assigned[t]);
        }
        sets.retain(|(_, s)| !s.is_empty());
        if sets.is_empty() {
            break;
        }
        // A whole set that fits, the largest first (ties: the lower floor index).
        let fitting = sets
            .iter()
            .map(|(f, s)| {
                let az: Vec<f64> = s.iter().map(|&t| cx.azimuth(t, *f)).collect();
                let (start, width) = circular_range(&az);
                (*f, s.clone(), start, width)
            })
            .filter(|(_, _, _, width)| *width <= w + 1e-12)
            .max_by(|a, b| a.1.len().cmp(&b.1.len()).then(b.0.cmp(&a.0)));
        let (f, members, start, width) = match fitting {
            Some(x) => x,
            None => {
                // No set fits whole: the fullest arc of width Δφ_max among all sets.
                let (f, members) = sets
                    .iter()
                    .map(|(f, s)| {
                        let az: Vec<f64> = s.iter().map(|&t| cx.azimuth(t, *f)).collect();
                        let (_, idx) = best_window(&az, w);
                        (*f, idx.iter().map(|&i| s[i]).collect::<Vec<usize>>())
                    })
                    .max_by(|a, b| a.1.len().cmp(&b.1.len()).then(b.0.cmp(&a.0)))
                    .expect("sets is not empty");
                let az: Vec<f64> = members.iter().map(|&t| cx.azimuth(t, f)).collect();
                let (start, width) = circular_range(&az);
                (f, members, start, width)
            }
        };
        let Some((yaw, turned)) = cx.free_yaw(f, start, width) else { return Err(f) };
        repairs += usize::from(turned);
        for &t in &members {
            assigned[t] = true;
        }
        let p = cx.bigraph.floor.points[f as usize];
        clusters.push(Cluster { base: cx.frame.base_pose_for(p, yaw), floor_point: p, targets: members });
    }
    Ok((clusters, repairs))
}
