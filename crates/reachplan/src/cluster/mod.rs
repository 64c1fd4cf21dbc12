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

//!
//! The files: `placement` (the inputs and their reach questions), `columns` (the cover),
//! `robust` (robust reach, asked lazily), `split` (the azimuth split), `refine` (the refinement
//! off the grid) and `margin` (robustness and its maximisation); this one holds the types and
//! [`assign`], the steps in order.

mod columns;
mod margin;
mod placement;
mod refine;
mod robust;
mod split;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::bigraph::{Unreachable, effective_azimuth};
use crate::cover::{Limits, SolverKind};
use crate::error::Result;
use crate::robot::{BasePose, wrap_angle};
use columns::{assign_chosen, azimuth_columns, solve_cover, summarize};
use margin::maximise_margins;
pub use margin::{MAX_SURVIVED_SCALE, PoseRobustness, robustness};
pub use placement::{Accept, PlacementInputs};
use refine::refine_by_merging;
pub use robust::ReachMemo;
use robust::cover_robustly;
use split::split_by_azimuth;
pub use split::{best_window, circular_range};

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

    /// The configured cover solver with the configured limits.
    fn solver(&self) -> Box<dyn crate::cover::CoverSolver + Send + Sync> {
        self.params.solver.solver(self.params.limits)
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
