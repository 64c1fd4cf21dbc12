//! Baseline 2: Cluster-RTSP (Wong, Mineo, Yang, Vezzetti, Pham 2020; public code
//! `Cuebong/Cluster-RTSP`, BSD-3), written anew from its description and code, and adapted to a
//! mobile base.
//!
//! - **Input**: [`PlacementInputs`], [`RtspParams`], the joint metric of the configuration cost.
//! - **Output**: [`Clusters`] and a [`Sequence`] (base tour and visits with their configurations)
//!   for reachplan's motion stage, and [`RtspStats`].
//! - **Steps** (Cluster-RTSP):
//!   1. every IK configuration of every target, roll step π/3;
//!   2. configuration selection: X-means (k 8…100) over the remaining configurations (home
//!      included); per target, each configuration's similarity
//!      `S = 0.9·Σ_k n_k·|w∘(c_k − q)|² / N + 0.1·|w∘(q − q_home)|²`; beyond the best
//!      `max(2, round(ln m))` of a target's `m` configurations (beyond the best one when `m = 2`),
//!      those whose `S` exceeds the best by more than a threshold (0.5 at first, lowered by
//!      0.002 at each that does not) are dropped; repeat until one configuration per target;
//!   3. X-means (k 3…40, weights 6·w) of the selected configurations: the clusters;
//!   4. a global 2-opt path over the clusters from home to home, the cost between two clusters
//!      their closest pair of configurations;
//!   5. inside each cluster a fixed-endpoint 2-opt over joint-space distance.
//! - **Mobile base** (our adaptation; Cluster-RTSP plans for a fixed arm):
//!   - step 1 needs a base pose per target: its [`super::reference_pose`] (the free floor point
//!     of its bigraph row nearest the row's centroid, facing its azimuth);
//!   - after step 3, each cluster gets base poses from the bigraph by
//!     [`super::split_by_floor_points`] (the floor point reaching most of it, preferring the one
//!     nearest its targets' reference floor points; the rest split off the same way);
//!   - reach tests and a target's configuration from its cluster's base sample the roll at the
//!     pipeline's step (30° by default, a superset of π/3's rolls): the configuration is the IK
//!     solution nearest (weights `w`) to the selected one; a target without a collision-free
//!     configuration at π/3 (none on the built-in wing tasks) enters step 1 with
//!     its configurations at the pipeline's step (counted in [`RtspStats::finer_roll_targets`]); step 5's path runs from home to home inside each base pose, because
//!     the arm folds home whenever the base moves; base poses follow step 4's cluster order.
//! - The reference code skips target 0 in the selection loop (its loop starts at 1); here every
//!   target takes part.
//! - **Deterministic** for a seed (the k-means seeding).

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::xmeans::{Clustering, Point, xmeans};
use super::{reference_pose, split_by_floor_points, summary};
use crate::bigraph::Unreachable;
use crate::cluster::PlacementInputs;
use crate::cluster::{Cluster, Clusters};
use crate::error::{Error, Result};
use crate::robot::{BasePose, Joints, Robot, RollStep};
use crate::sequence::config_path::JointMetric;
use crate::sequence::plan::{Sequence, Visit, sequence_metrics};
use crate::sequence::tsp::{FnMetric, LocalSearch, TourProblem};

/// Cluster-RTSP's parameters (defaults: the reference code's).
#[derive(Debug, Clone, PartialEq)]
pub struct RtspParams {
    /// Roll sampling of the IK configurations (π/3: 6 rolls).
    pub roll_step: RollStep,
    /// Joint weights of the similarity score.
    pub weights: [f64; 6],
    /// X-means bounds during selection.
    pub select_k: [usize; 2],
    /// X-means bounds of the final clustering.
    pub cluster_k: [usize; 2],
}

impl Default for RtspParams {
    fn default() -> Self {
        Self {
            roll_step: RollStep::with_samples(6),
            weights: [0.2676, 0.3232, 0.2576, 0.0303, 0.0917, 0.0296],
            select_k: [8, 100],
            cluster_k: [3, 40],
        }
    }
}

/// What Cluster-RTSP did.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct RtspStats {
    /// IK configurations of step 1.
    pub configurations: usize,
    /// Selection rounds (X-means fits) of step 2.
    pub selection_rounds: usize,
    /// Clusters of step 3.
    pub configuration_clusters: usize,
    /// Targets without a collision-free configuration at step 1's roll step, given the finer one.
    pub finer_roll_targets: usize,
}

/// A target's reference floor point, its configurations there, and whether they needed the finer
/// roll step.
type Reference = ([f64; 2], Vec<Joints>, bool);

/// Base poses of one cluster and the targets none of them serves.
type Split = (Vec<Cluster>, Vec<(usize, Unreachable)>);

/// The weighted squared distance.
fn wd2(w: &[f64; 6], a: &Point, b: &Point) -> f64 {
    (0..6).map(|j| (w[j] * (a[j] - b[j])).powi(2)).sum()
}

fn dist(a: &Point, b: &Point) -> f64 {
    (0..6).map(|j| (a[j] - b[j]).powi(2)).sum::<f64>().sqrt()
}

/// Step 2's similarity of `q` to the clustering (lower is more typical).
pub fn similarity(q: &Point, xm: &Clustering, home: &Point, w: &[f64; 6]) -> f64 {
    let n: usize = xm.counts.iter().sum();
    let spread: f64 = xm.centres.iter().zip(&xm.counts).map(|(c, &k)| k as f64 * wd2(w, c, q)).sum();
    0.9 * spread / n as f64 + 0.1 * wd2(w, q, home)
}

/// Step 2: one configuration per target from `configs[t]` (each non-empty); returns the chosen
/// index per target and the number of X-means fits.
pub fn select(configs: &[Vec<Point>], home: &Point, params: &RtspParams, seed: u64) -> (Vec<usize>, usize) {
    let mut active: Vec<Vec<bool>> = configs.iter().map(|c| vec![true; c.len()]).collect();
    let mut threshold = 0.5;
    let mut rounds = 0;
    while active.iter().any(|a| a.iter().filter(|&&x| x).count() > 1) {
        let mut points: Vec<Point> = vec![*home];
        for (c, a) in configs.iter().zip(&active) {
            points.extend(c.iter().zip(a).filter(|(_, on)| **on).map(|(q, _)| *q));
        }
        let xm = xmeans(&points, params.select_k[0], params.select_k[1], None, seed);
        rounds += 1;
        for (c, a) in configs.iter().zip(active.iter_mut()) {
            let live: Vec<usize> = (0..c.len()).filter(|&i| a[i]).collect();
            if live.len() <= 1 {
                continue;
            }
            let mut scored: Vec<(usize, f64)> =
                live.iter().map(|&i| (i, similarity(&c[i], &xm, home, &params.weights))).collect();
            scored.sort_by(|x, y| x.1.total_cmp(&y.1).then(x.0.cmp(&y.0)));
            let keep =
                if scored.len() > 2 { ((scored.len() as f64).ln().round() as usize).max(2) } else { 1 };
            let best = scored[0].1;
            for &(i, s) in &scored[keep..] {
                if s - best > threshold {
                    a[i] = false;
                } else {
                    threshold -= 0.002;
                }
            }
        }
    }
    let chosen = active.iter().map(|a| a.iter().position(|&x| x).unwrap_or(0)).collect();
    (chosen, rounds)
}

/// Step 4/5's 2-opt over an open path with fixed ends `0` and `n − 1`, from the identity order.
fn two_opt_path(n: usize, d: impl Fn(usize, usize) -> f64) -> Result<Vec<usize>> {
    let identity: Vec<usize> = (0..n).collect();
    if n <= 3 {
        return Ok(identity);
    }
    let problem = TourProblem::open(FnMetric::new(n, d), Some(0), Some(n - 1))?;
    Ok(LocalSearch::two_opt().with_neighbours(n - 1)?.improve(&problem, &identity)?.tour)
}

/// Baseline 2: clusters, sequence and statistics.
pub fn plan(
    inputs: &PlacementInputs,
    params: &RtspParams,
    metric: &JointMetric,
    method: &str,
) -> Result<(Clusters, Sequence, RtspStats)> {
    let robot = inputs.robot;
    let n = inputs.targets.len();
    check_six_joints(robot)?;
    let home: Point = point(&robot.home.arm);
    // Step 1: a reference base per target and its configurations there.
    let reference = references(inputs, params);
    let planned: Vec<usize> = (0..n).filter(|&t| reference[t].is_some()).collect();
    let mut lost = unreferenced(inputs, &reference);
    let configs: Vec<Vec<Point>> = planned
        .iter()
        .map(|&t| reference[t].as_ref().map(|r| r.1.iter().map(point).collect()).unwrap_or_default())
        .collect();
    let mut stats = RtspStats {
        configurations: configs.iter().map(Vec::len).sum(),
        finer_roll_targets: reference.iter().flatten().filter(|r| r.2).count(),
        ..RtspStats::default()
    };
    // Steps 2 and 3.
    let (chosen, rounds) = select(&configs, &home, params, inputs.seed);
    stats.selection_rounds = rounds;
    let selected: Vec<Point> = configs.iter().zip(&chosen).map(|(c, &i)| c[i]).collect();
    let groups = configuration_clusters(&selected, params, inputs.seed);
    stats.configuration_clusters = groups.len();
    // Step 4: the global path over the clusters, home at both ends.
    let global = cluster_path(&groups, &selected, home)?;
    // The base poses of each cluster, in global order.
    let (mut clusters, split_lost) = base_poses(inputs, &global, &groups, &planned, &reference);
    lost.extend(split_lost);
    lost.sort_by_key(|x| x.0);
    // Step 5 inside each base pose, from the configurations nearest the selected ones.
    let mut selected_of: Vec<Option<Point>> = vec![None; n];
    for (i, &t) in planned.iter().enumerate() {
        selected_of[t] = Some(selected[i]);
    }
    let tours: Vec<Vec<(usize, Joints)>> = clusters
        .par_iter()
        .map(|cl| cluster_tour(inputs, params, cl, &selected_of, home))
        .collect::<Result<_>>()?;
    let base_tour: Vec<usize> = (0..clusters.len()).collect();
    let visits: Vec<Visit> = tours
        .iter()
        .enumerate()
        .flat_map(|(c, tour)| {
            tour.iter().map(move |&(target, joints)| Visit { target, cluster: c, joints, cycle: None })
        })
        .collect();
    let mut metrics = sequence_metrics(robot, inputs.tips, &clusters, &base_tour, &visits, metric);
    metrics.configurations = stats.configurations;
    for c in &mut clusters {
        c.targets.sort_unstable();
    }
    let summary = summary(method, clusters.len());
    let clusters = Clusters {
        clusters,
        cover: summary,
        ik_repairs: 0,
        refined_away: 0,
        moved_for_margin: 0,
        yaw_repairs: 0,
        banned_floor_points: 0,
        unreachable: lost,
    };
    Ok((clusters, Sequence { base_tour, visits, metrics }, stats))
}

/// Cluster-RTSP's similarity weights are one per joint of a six-joint arm: any other arm is
/// refused.
fn check_six_joints(robot: &Robot) -> Result<()> {
    if robot.arm.dof() == 6 {
        return Ok(());
    }
    Err(Error::param(
        "method",
        format!(
            "Baseline 2 (Cluster-RTSP) is defined for six-joint arms (its similarity weights are the \
             paper's, one per joint); `{}` has {}",
            robot.arm.name,
            robot.arm.dof()
        ),
    ))
}

/// A six-joint configuration as an X-means point.
fn point(q: &Joints) -> Point {
    std::array::from_fn(|i| q[i])
}

/// Target `t`'s IK configurations from `pose` at `roll_step` that the inputs accept.
fn accepted_ik(inputs: &PlacementInputs, pose: &BasePose, t: usize, roll_step: RollStep) -> Vec<Joints> {
    inputs
        .robot
        .ik_target(pose, inputs.tips[t], inputs.targets[t].direction, roll_step)
        .into_iter()
        .map(|c| c.joints)
        .filter(|q| (inputs.accept)(pose, t, q))
        .collect()
}

/// Step 1: per target its reference floor point and configurations there (at the finer roll
/// step when the coarse one gives none); `None` without a reference pose.
fn references(inputs: &PlacementInputs, params: &RtspParams) -> Vec<Option<Reference>> {
    (0..inputs.targets.len())
        .into_par_iter()
        .map(|t| {
            let (floor, pose) = reference_pose(inputs, t)?;
            let coarse = accepted_ik(inputs, &pose, t, params.roll_step);
            if coarse.is_empty() {
                return Some((floor, accepted_ik(inputs, &pose, t, inputs.roll_step), true));
            }
            Some((floor, coarse, false))
        })
        .collect()
}

/// The targets without a reference pose, and why: no floor point reaches them, or none with an
/// IK solution.
fn unreferenced(inputs: &PlacementInputs, reference: &[Option<Reference>]) -> Vec<(usize, Unreachable)> {
    (0..reference.len())
        .filter(|&t| reference[t].is_none())
        .map(|t| {
            let why = if inputs.bigraph.target_points.row(t).is_empty() {
                Unreachable::NoFloorPoint
            } else {
                Unreachable::NoIkSolution
            };
            (t, why)
        })
        .collect()
}

/// Step 3: X-means (weights 6·w) of the selected configurations; the non-empty clusters, as
/// indices into `selected`.
fn configuration_clusters(selected: &[Point], params: &RtspParams, seed: u64) -> Vec<Vec<usize>> {
    if selected.is_empty() {
        return Vec::new();
    }
    let weights6 = params.weights.map(|w| 6.0 * w);
    let xm = xmeans(selected, params.cluster_k[0], params.cluster_k[1], Some(&weights6), seed);
    let mut g = vec![Vec::new(); xm.k()];
    for (i, &l) in xm.labels.iter().enumerate() {
        g[l].push(i);
    }
    g.retain(|m| !m.is_empty());
    g
}

/// Step 4: the 2-opt path over the clusters with home at both ends (nodes `0` and `k + 1`,
/// cluster `i` node `i + 1`), the cost between two nodes their closest pair of configurations.
fn cluster_path(groups: &[Vec<usize>], selected: &[Point], home: Point) -> Result<Vec<usize>> {
    let k = groups.len();
    let node_configs = |v: usize| -> Vec<Point> {
        if v == 0 || v == k + 1 { vec![home] } else { groups[v - 1].iter().map(|&i| selected[i]).collect() }
    };
    let all: Vec<Vec<Point>> = (0..k + 2).map(node_configs).collect();
    let closest = |a: usize, b: usize| {
        let mut best = f64::INFINITY;
        for p in &all[a] {
            for q in &all[b] {
                best = best.min(dist(p, q));
            }
        }
        best
    };
    let cost: Vec<f64> =
        (0..(k + 2) * (k + 2)).into_par_iter().map(|x| closest(x / (k + 2), x % (k + 2))).collect();
    two_opt_path(k + 2, |a, b| cost[a * (k + 2) + b])
}

/// Each cluster's base poses by [`split_by_floor_points`], in the order of the path `global`
/// (its home nodes skipped), and the targets none serves.
fn base_poses(
    inputs: &PlacementInputs,
    global: &[usize],
    groups: &[Vec<usize>],
    planned: &[usize],
    reference: &[Option<Reference>],
) -> Split {
    let k = groups.len();
    let mut clusters = Vec::new();
    let mut lost = Vec::new();
    for &v in global.iter().filter(|&&v| v != 0 && v != k + 1) {
        let members: Vec<usize> = groups[v - 1].iter().map(|&i| planned[i]).collect();
        let (c, l) = split_by_floor_points(inputs, &members, Some(mean_reference(&members, reference)));
        clusters.extend(c);
        lost.extend(l);
    }
    (clusters, lost)
}

/// The mean of the reference floor points of `members`: where their base pose is preferred.
fn mean_reference(members: &[usize], reference: &[Option<Reference>]) -> [f64; 2] {
    let refs: Vec<[f64; 2]> = members.iter().filter_map(|&t| reference[t].as_ref().map(|r| r.0)).collect();
    [
        refs.iter().map(|p| p[0]).sum::<f64>() / refs.len() as f64,
        refs.iter().map(|p| p[1]).sum::<f64>() / refs.len() as f64,
    ]
}

/// Step 5 at base pose `cl`: each target's configuration nearest (weights `w`) its selected one
/// (`selected_of`), in the order of a 2-opt path from home to home.
fn cluster_tour(
    inputs: &PlacementInputs,
    params: &RtspParams,
    cl: &Cluster,
    selected_of: &[Option<Point>],
    home: Point,
) -> Result<Vec<(usize, Joints)>> {
    let mut visits = Vec::with_capacity(cl.targets.len());
    for &t in &cl.targets {
        let want = selected_of[t].unwrap_or(home);
        let q = accepted_ik(inputs, &cl.base, t, inputs.roll_step).into_iter().min_by(|a, b| {
            wd2(&params.weights, &point(a), &want).total_cmp(&wd2(&params.weights, &point(b), &want))
        });
        // The split kept only targets reached from this pose by an accepted configuration.
        let q = q.ok_or_else(|| Error::NoConfiguration { target: inputs.targets[t].name.clone() })?;
        visits.push((t, q));
    }
    let pts: Vec<Point> = std::iter::once(home)
        .chain(visits.iter().map(|v| point(&v.1)))
        .chain(std::iter::once(home))
        .collect();
    let path = two_opt_path(pts.len(), |a, b| dist(&pts[a], &pts[b]))?;
    Ok(path.into_iter().filter(|&v| v != 0 && v != pts.len() - 1).map(|v| visits[v - 1]).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn selection_leaves_one_configuration_per_target() {
        let home = [0.0; 6];
        // Three targets; each has a configuration near home and others far away.
        let configs: Vec<Vec<Point>> = (0..3)
            .map(|t| {
                let near = [0.1 * t as f64, 0.1, 0.0, 0.0, 0.0, 0.0];
                vec![[3.0, 3.0, 3.0, 0.0, 0.0, 0.0], near, [-3.0, 2.0, -3.0, 1.0, 0.0, 0.0]]
            })
            .collect();
        let (chosen, rounds) = select(&configs, &home, &RtspParams::default(), 0);
        assert!(rounds >= 1);
        assert_eq!(chosen, vec![1, 1, 1], "the configurations near the others and near home win");
    }

    #[test]
    fn two_opt_path_keeps_its_ends_and_never_lengthens() {
        let x: [f64; 7] = [0.0, 5.0, 1.0, 4.0, 2.0, 3.0, 6.0];
        let d = |a: usize, b: usize| (x[a] - x[b]).abs();
        let p = two_opt_path(7, d).unwrap();
        assert_eq!((p[0], p[6]), (0, 6));
        let len = |p: &[usize]| p.windows(2).map(|w| d(w[0], w[1])).sum::<f64>();
        assert!(len(&p) <= len(&[0, 1, 2, 3, 4, 5, 6]));
        assert!((len(&p) - 6.0).abs() < 1e-12, "a line is sorted by 2-opt: {p:?}");
    }
}
