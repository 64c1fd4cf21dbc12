//! Sequencing a clustered plan (paper section V): the base tour, the target tour, and the
//! configuration path.
//!
//! - **Input**: the clusters (base poses and targets), the targets' tool-tip points, the robot and
//!   its home, [`SequenceParams`].
//! - **Output**: a [`Sequence`]: the clusters in visiting order, one [`Visit`] per target in
//!   execution order (grouped by cluster in base-tour order) with its joint vector, and metrics.
//! - **Base tour**: home → every cluster's base pose → home, edge cost = the base's travel time
//!   under its limits ([`super::base_motion::travel_time`]); exact Held–Karp up to 15 clusters,
//!   iterated local search beyond.
//! - **Target tour**: per cluster (default), a closed tour through the tool tip's home point and
//!   the cluster's targets in the base frame, cut at home — the arm leaves home, drills, returns;
//!   or the paper's single open path over all targets, each cluster shifted by `s·h` along x
//!   (`s` its place in the base tour, `h = h_scale · the largest distance between two targets of
//!   one cluster`), from the home point at `s = 0` to the home point at `s = p + 1`.
//! - **Configuration path**: per cluster, layers `home, IK(t_1), …, IK(t_m), home` with every IK
//!   configuration (roll sampled, all branches; the turns in [`TURN_WINDOW_RAD`] of the home)
//!   that `accept` keeps, edges
//!   `max_j |Δq_j| / v_max,j`, shortest path by [`super::config_path::shortest_path`]; then,
//!   with [`SequenceParams::roll_refine`] `r > 1`, each layer gains the solution nearest its
//!   chosen configuration at the rolls between the chosen roll and its neighbouring samples
//!   (steps of `1/r` of the roll step) and the path is found again: a finer roll where it
//!   matters, at a few configurations per target. The first path is still in the graph, so the
//!   second costs no more.
//! - **Configuration-space search** ([`SequenceParams::config_search_per_target`] > 0): per
//!   cluster, [`super::config_tour::improve`] chooses the order and the configurations together
//!   from that path (never costlier), while [`super::config_tour::lower_bound`], beside it, bounds
//!   the cost of every order over every configuration of the layers.
//! - **Checked**: each chosen configuration is tested in full by `check` (the drilling line
//!   planned); one it refuses leaves its layer and the path is found again
//!   (`keep_checked`).
//! - **Failure**: a target with no accepted configuration, or none left that `check` passes, is
//!   an error naming it.

use glam::DVec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::base_motion::travel_time;
use super::config_path::{JointMetric, shortest_path};
use super::tsp::{Euclidean, FnMetric, HeldKarp, IteratedLocalSearch, Matrix, TourProblem, TourSolver};
use crate::cluster::{Accept, Cluster};
use crate::error::{Error, Result};
use crate::robot::{BaseLimits, BasePose, Configuration, Joints, Robot, RollStep, in_turn_window};
use crate::task::Target;

/// How the targets are ordered.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TargetTour {
    /// One closed tour per cluster through the home point (default).
    #[default]
    PerCluster,
    /// The paper's single open path with clusters kept apart by the virtual distance `h`.
    Global,
}

crate::choice!(TargetTour, "target tour", {
    PerCluster => "per_cluster" ["per-cluster"]: "One closed tour per cluster through the tool's home point",
    Global => "global" []: "The paper's single open path with clusters kept apart by a virtual distance",
});

/// Parameters of sequencing.
#[derive(Debug, Clone, PartialEq)]
pub struct SequenceParams {
    /// Target tour mode.
    pub target_tour: TargetTour,
    /// `h_scale ≥ 1` of the global target tour.
    pub h_scale: f64,
    /// Roll sampling of the IK configurations.
    pub roll_step: RollStep,
    /// Subdivisions of the roll step around the chosen rolls: with `r > 1`, each target's layer
    /// also gets, at the rolls `k·step/r` (`0 < |k| < r`) from its chosen configuration's roll,
    /// the IK solution nearest that configuration (if `accept` keeps it), and the configuration
    /// path is found again (1: no refinement).
    pub roll_refine: usize,
    /// The joint-space metric of the configuration path.
    pub metric: JointMetric,
    /// Seed of the tour searches.
    pub seed: u64,
    /// Iterated-local-search kicks per node of a target tour (the budget is reproducible, unlike
    /// a time limit).
    pub tour_kicks_per_node: u64,
    /// Iterations per target of the configuration-space search from the configuration path
    /// ([`super::config_tour`]; 0: off).
    pub config_search_per_target: u64,
}

/// One target visit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Visit {
    /// Target index.
    pub target: usize,
    /// Cluster index (into the plan's clusters).
    pub cluster: usize,
    /// The configuration, rad.
    pub joints: Joints,
    /// The drilling cycle run at the visit (motion stage, with a cycle).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cycle: Option<crate::task::cycle::VisitCycle>,
}

/// Numbers about a sequence.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SequenceMetrics {
    /// Tool-tip path length within the clusters, home to home, m.
    pub task_path_m: f64,
    /// Summed configuration-path cost (s for the default metric).
    pub configuration_cost: f64,
    /// The metric of the configuration path.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub configuration_metric: Option<JointMetric>,
    /// Base path length of the base tour (straight lines), m.
    pub base_travel_m: f64,
    /// Base travel time of the base tour, s.
    pub base_travel_s: f64,
    /// IK configurations in the layered graphs.
    pub configurations: usize,
    /// A lower bound on `configuration_cost` over every order and every configuration of the
    /// layered graphs ([`super::config_tour::lower_bound`], summed over the clusters): the
    /// sequence is within `configuration_cost − this` of the best possible.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub configuration_lower_bound: Option<f64>,
    /// Chosen configurations that the full check refused (their drilling line collides or
    /// cannot be followed), each replaced by another of its layer (`keep_checked`).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub refused_configurations: usize,
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

/// Wall time of sequencing's steps, s (for `timing.json`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct SequenceTimings {
    /// Base and target tours.
    pub tours_s: f64,
    /// IK configurations of every target.
    pub ik_s: f64,
    /// The layered-graph shortest paths.
    pub config_path_s: f64,
    /// The configuration-space search and, beside it, the lower bound.
    pub config_search_s: f64,
}

/// The sequencing result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sequence {
    /// Cluster indices in visiting order.
    pub base_tour: Vec<usize>,
    /// Visits in execution order.
    pub visits: Vec<Visit>,
    /// Metrics.
    pub metrics: SequenceMetrics,
}

/// The robot, the targets and their tool-tip points.
type TaskRef<'a> = (&'a Robot, &'a [Target], &'a [DVec3]);

/// One cluster's layers: each target's accepted configurations, in visiting order.
type Layers = Vec<Vec<Configuration>>;

/// A configuration path: the chosen configuration of each layer and the graph's size.
type ChosenPath = (Vec<usize>, usize);

/// Tours of up to this many nodes search a precomputed distance matrix (≤ 32 MiB).
const MATRIX_NODES: usize = 2048;

/// A closed tour over `n` nodes by `dist`, rotated to start at node 0.
fn closed_tour(
    n: usize,
    dist: impl Fn(usize, usize) -> f64,
    seed: u64,
    kicks_per_node: u64,
) -> Result<Vec<usize>> {
    if n <= 2 {
        return Ok((0..n).collect());
    }
    let result = if n <= 16 {
        HeldKarp.solve(&TourProblem::closed(FnMetric::new(n, dist)))?
    } else if n <= MATRIX_NODES {
        // The same distances, each computed once: the search asks for them many times.
        let matrix = Matrix::from_metric(&FnMetric::new(n, dist));
        ils(n, seed, kicks_per_node).solve(&TourProblem::closed(matrix))?
    } else {
        ils(n, seed, kicks_per_node).solve(&TourProblem::closed(FnMetric::new(n, dist)))?
    };
    let mut tour = result.tour;
    let at = tour.iter().position(|&v| v == 0).unwrap_or(0);
    tour.rotate_left(at);
    Ok(tour)
}

fn ils(n: usize, seed: u64, kicks_per_node: u64) -> IteratedLocalSearch {
    IteratedLocalSearch::default().with_seed(seed).with_iterations((kicks_per_node * n as u64).max(200))
}

/// The base tour: clusters in visiting order (home excluded) and its travel time, s.
pub fn base_tour(
    home: &BasePose,
    clusters: &[Cluster],
    limits: &BaseLimits,
    seed: u64,
) -> Result<Vec<usize>> {
    let poses: Vec<BasePose> = std::iter::once(*home).chain(clusters.iter().map(|c| c.base)).collect();
    let tour = closed_tour(poses.len(), |i, j| travel_time(&poses[i], &poses[j], limits), seed, 50)?;
    Ok(tour.into_iter().filter(|&v| v != 0).map(|v| v - 1).collect())
}

/// Targets per chunk of the IK and configuration-path steps (see [`sequence`]).
const CHUNK_TARGETS: usize = 20_000;

/// The half-width of the turn window around the arm's home in which the configuration path
/// takes its IK solutions, rad ([`crate::robot::in_turn_window`]): 5π/4, so that a joint with
/// a range of two turns (a UR's six, the VS-087's joint 6) keeps one turn of each solution, or
/// two where it lies within a quarter turn of the half-turn from home, instead of both (2⁶ per
/// branch on a UR); a joint whose every turn lies within 225° of the home keeps all. Measured
/// (wing, same run): the UR10's configuration path 3.7 s → 0.04 s and its IK stage 4.6 → 0.9 s;
/// the VS-087's wing motion 368.0 → 366.4 s (transfers 73.3 → 70.1 s), Table II's unchanged.
pub const TURN_WINDOW_RAD: f64 = 1.25 * std::f64::consts::PI;

/// The inner layers of one cluster's configuration path: the IK configurations of each target
/// in tour order (roll sampled by `roll`) in the turn window around `home`
/// ([`TURN_WINDOW_RAD`]) that `accept` keeps (a layer may be empty).
fn ik_layers(
    (robot, targets, tips): (&Robot, &[Target], &[DVec3]),
    cl: &Cluster,
    tour: &[usize],
    (roll, home): (RollStep, &Joints),
    accept: Accept,
) -> Vec<Vec<Configuration>> {
    let limits = robot.arm.limits();
    tour.par_iter()
        .map(|&t| {
            let mut configs = robot.ik_target(&cl.base, tips[t], targets[t].direction, roll);
            configs.retain(|c| {
                in_turn_window(&c.joints, home, &limits, TURN_WINDOW_RAD) && accept(&cl.base, t, &c.joints)
            });
            configs
        })
        .collect()
}

/// The layered graph of inner layers `inner`: home, their joints, home.
fn with_home(inner: &[Vec<Configuration>], home: Joints) -> Vec<Vec<Joints>> {
    let mut layers = Vec::with_capacity(inner.len() + 2);
    layers.push(vec![home]);
    layers.extend(inner.iter().map(|l| l.iter().map(|c| c.joints).collect()));
    layers.push(vec![home]);
    layers
}

/// The configuration path over `inner` (home at both ends): the chosen configuration of each
/// inner layer and the graph's size.
fn shortest_inner(inner: &[Vec<Configuration>], home: Joints, metric: &JointMetric) -> (Vec<usize>, usize) {
    let layers = with_home(inner, home);
    let path = shortest_path(&layers, metric).expect("no layer is empty");
    (path.choice[1..layers.len() - 1].to_vec(), layers.iter().map(Vec::len).sum())
}

/// The rolls [`SequenceParams::roll_refine`] adds around a chosen roll `roll` for roll sampling
/// `step`: `roll + k·step/r` for `0 < |k| < r`, between the chosen sample and its neighbours.
fn finer_rolls(roll: f64, step: RollStep, r: usize) -> impl Iterator<Item = f64> {
    let d = std::f64::consts::TAU / step.samples() as f64 / r.max(1) as f64;
    let r = r as i64;
    (1 - r..r).filter(|&k| k != 0).map(move |k| (roll + k as f64 * d).rem_euclid(std::f64::consts::TAU))
}

/// Per target of `tour`, the IK solutions nearest its `chosen` configuration at the
/// [`finer_rolls`] around its roll that `accept` keeps.
fn nearest_at_finer_rolls(
    (robot, targets, tips): (&Robot, &[Target], &[DVec3]),
    cl: &Cluster,
    tour: &[usize],
    chosen: &[&Configuration],
    params: &SequenceParams,
    accept: Accept,
) -> Vec<Vec<Configuration>> {
    tour.par_iter()
        .zip(chosen)
        .map(|(&t, c)| {
            finer_rolls(c.roll, params.roll_step, params.roll_refine)
                .filter_map(|roll| {
                    robot.ik_target_nearest(&cl.base, tips[t], targets[t].direction, roll, &c.joints)
                })
                .filter(|n| accept(&cl.base, t, &n.joints))
                .collect()
        })
        .collect()
}

/// The full test of a chosen configuration of a target at a base pose (in a plan through
/// motion with a drilling cycle: its line to the hole planned and free), or why it is refused.
pub type Check<'a> = &'a (dyn Fn(&BasePose, usize, &Joints) -> std::result::Result<(), String> + Sync);

/// Sequences the clusters. `accept` filters IK configurations (e.g. collision-free ones), and
/// `check` tests those a path chooses (see the module doc: `keep_checked`).
pub fn sequence(
    robot: &Robot,
    targets: &[Target],
    tips: &[DVec3],
    clusters: &[Cluster],
    params: &SequenceParams,
    (accept, check): (Accept, Check),
) -> Result<(Sequence, SequenceTimings)> {
    if !(params.h_scale.is_finite() && params.h_scale >= 1.0) {
        return Err(Error::param("h_scale", format!("must be ≥ 1, got {}", params.h_scale)));
    }
    let home = robot.home;
    let limits = base_limits(robot);
    let mut timings = SequenceTimings::default();
    let t0 = std::time::Instant::now();
    let order = base_tour(&home.base, clusters, &limits, params.seed)?;
    // The tool tip's home point in the base frame.
    let home_tip = robot.tool_pose(&BasePose::default(), &home.arm).translation;
    let local = |c: &Cluster, t: usize| c.base.iso().inverse().transform_point(tips[t]);
    // Target order per cluster, in base-tour order.
    let mut orders: Vec<Vec<usize>> = match params.target_tour {
        TargetTour::PerCluster => order
            .par_iter()
            .map(|&c| {
                let cl = &clusters[c];
                let pts: Vec<[f64; 3]> = std::iter::once(home_tip)
                    .chain(cl.targets.iter().map(|&t| local(cl, t)))
                    .map(|p| p.to_array())
                    .collect();
                let e = Euclidean::new(pts.clone());
                let tour = closed_tour(
                    pts.len(),
                    |i, j| super::tsp::Metric::dist(&e, i, j),
                    params.seed,
                    params.tour_kicks_per_node,
                )?;
                Ok(tour.into_iter().skip(1).map(|k| cl.targets[k - 1]).collect())
            })
            .collect::<Result<_>>()?,
        TargetTour::Global => global_target_order(clusters, &order, home_tip, &local, params)?,
    };
    timings.tours_s = t0.elapsed().as_secs_f64();
    // IK layers, then configuration paths, one per cluster. Clusters go in chunks of about
    // `CHUNK_TARGETS` targets so that only one chunk's layers live at a time (every IK
    // configuration of every target would take ~4 GB at 10⁶ targets); each cluster is computed
    // the same way whatever the chunking, so the result does not depend on it.
    let mut per_cluster: Vec<(Vec<Joints>, usize)> = Vec::with_capacity(order.len());
    let (mut lower_bound, mut refused) = (0.0, 0);
    let mut k = 0;
    while k < order.len() {
        let mut end = k;
        let mut size = 0;
        while end < order.len() && (end == k || size + orders[end].len() <= CHUNK_TARGETS) {
            size += orders[end].len();
            end += 1;
        }
        let t0 = std::time::Instant::now();
        let task = (robot, targets, tips);
        let mut layers: Vec<Vec<Vec<Configuration>>> = order[k..end]
            .par_iter()
            .zip(&orders[k..end])
            .map(|(&c, tour)| ik_layers(task, &clusters[c], tour, (params.roll_step, &home.arm), accept))
            .collect();
        for (tour, inner) in orders[k..end].iter().zip(&layers) {
            if let Some(l) = inner.iter().position(Vec::is_empty) {
                return Err(Error::NoConfiguration { target: targets[tour[l]].name.clone() });
            }
        }
        timings.ik_s += t0.elapsed().as_secs_f64();
        let t0 = std::time::Instant::now();
        let mut paths: Vec<(Vec<usize>, usize)> =
            layers.par_iter().map(|inner| shortest_inner(inner, home.arm, &params.metric)).collect();
        timings.config_path_s += t0.elapsed().as_secs_f64();
        if params.roll_refine > 1 {
            let chunk = (&order[k..end], &orders[k..end]);
            refine_rolls((task, clusters, accept), chunk, (&mut layers, &mut paths), params, &mut timings);
        }
        // Per cluster, the search beside the bound (one cluster's search is sequential; the
        // bound is over the layers, whatever the search chooses from them).
        let t0 = std::time::Instant::now();
        // (The bound holds after `keep_checked` too: it only takes configurations away.)
        let bounds: Vec<(f64, usize)> = layers
            .par_iter_mut()
            .zip(paths.par_iter_mut())
            .zip(orders[k..end].par_iter_mut())
            .zip(&order[k..end])
            .map(|(((inner, path), tour), &c)| {
                let (found, bound) = rayon::join(
                    || search_cluster(inner, &path.0, tour, tips, &home.arm, params),
                    || super::config_tour::lower_bound(inner, &path.0, &home.arm, &params.metric),
                );
                if let Some((visit, choice)) = found {
                    reorder((inner, tour), &visit);
                    path.0 = choice;
                }
                let task = (targets, tips, &clusters[c].base);
                let refused = keep_checked((inner, &mut path.0, tour), task, (&home.arm, params), check)?;
                Ok((bound, refused))
            })
            .collect::<Result<_>>()?;
        lower_bound += bounds.iter().map(|b| b.0).sum::<f64>();
        refused += bounds.iter().map(|b| b.1).sum::<usize>();
        timings.config_search_s += t0.elapsed().as_secs_f64();
        per_cluster.extend(layers.iter().zip(paths).map(|(inner, (choice, _))| {
            let size = inner.iter().map(Vec::len).sum::<usize>() + 2;
            (inner.iter().zip(&choice).map(|(l, &i)| l[i].joints).collect(), size)
        }));
        k = end;
    }
    let mut visits = Vec::with_capacity(targets.len());
    let mut configurations = 0;
    for ((&c, tour), (joints, configs)) in order.iter().zip(&orders).zip(&per_cluster) {
        for (&t, q) in tour.iter().zip(joints) {
            visits.push(Visit { target: t, cluster: c, joints: *q, cycle: None });
        }
        configurations += configs;
    }
    let mut metrics = sequence_metrics(robot, tips, clusters, &order, &visits, &params.metric);
    metrics.configurations = configurations;
    metrics.configuration_lower_bound = Some(lower_bound);
    metrics.refused_configurations = refused;
    Ok((Sequence { base_tour: order, visits, metrics }, timings))
}

/// The configuration-space search of one cluster from its configuration path (`inner`, with
/// `choice` per layer, for the targets `tour`): the layers in their new visiting order and the
/// configuration chosen in each; `None` with the search off or under three targets.
fn search_cluster(
    inner: &[Vec<Configuration>],
    choice: &[usize],
    tour: &[usize],
    tips: &[DVec3],
    home: &Joints,
    params: &SequenceParams,
) -> Option<(Vec<usize>, Vec<usize>)> {
    let per = params.config_search_per_target;
    if per == 0 || tour.len() < 3 {
        return None;
    }
    let points: Vec<DVec3> = tour.iter().map(|&t| tips[t]).collect();
    let budget = (per.saturating_mul(tour.len() as u64), params.seed);
    let c = super::config_tour::improve(inner, choice, home, &params.metric, &points, budget);
    Some((c.order, c.choice))
}

/// The layers and the targets of a cluster put in the order `visit` (layer indices).
fn reorder((inner, tour): (&mut Layers, &mut Vec<usize>), visit: &[usize]) {
    *inner = visit.iter().map(|&l| std::mem::take(&mut inner[l])).collect();
    *tour = visit.iter().map(|&l| tour[l]).collect();
}

/// Tests each chosen configuration of a cluster (`inner[l][choice[l]]` for the target
/// `tour[l]`) with `check`. A refused one leaves its layer, and the configuration path and the
/// search are done again over what is left, until every chosen configuration passes (each round
/// takes one away at least, so this ends). Returns how many were refused; a layer left empty is
/// an error naming its target and why its last configuration was refused.
fn keep_checked(
    (inner, choice, tour): (&mut Layers, &mut Vec<usize>, &mut Vec<usize>),
    (targets, tips, base): (&[Target], &[DVec3], &BasePose),
    (home, params): (&Joints, &SequenceParams),
    check: Check,
) -> Result<usize> {
    let mut count = 0;
    loop {
        let refused: Vec<(usize, String)> = (0..tour.len())
            .into_par_iter()
            .filter_map(|l| check(base, tour[l], &inner[l][choice[l]].joints).err().map(|why| (l, why)))
            .collect();
        if refused.is_empty() {
            return Ok(count);
        }
        count += refused.len();
        for (l, why) in refused {
            inner[l].remove(choice[l]);
            if inner[l].is_empty() {
                return Err(Error::NoCheckedConfiguration { target: targets[tour[l]].name.clone(), why });
            }
        }
        *choice = shortest_inner(inner, *home, &params.metric).0;
        if let Some((visit, found)) = search_cluster(inner, choice, tour, tips, home, params) {
            reorder((inner, tour), &visit);
            *choice = found;
        }
    }
}

/// With [`SequenceParams::roll_refine`] `r > 1`, at the rolls between each chosen
/// configuration's roll and its neighbouring samples, the solution nearest it joins its layer
/// (the same branch, turned a little: with every solution there instead, the wing tasks got
/// the same motion times at r = 3 and the one-sided one at r = 6), and each chunk cluster's
/// path (`clusters[order[c]]`, targets `orders[c]`) is found again over `layers`; the first
/// path is still in the graph, so the second costs no more.
fn refine_rolls(
    (task, clusters, accept): (TaskRef, &[Cluster], Accept),
    (order, orders): (&[usize], &[Vec<usize>]),
    (layers, paths): (&mut [Layers], &mut [ChosenPath]),
    params: &SequenceParams,
    timings: &mut SequenceTimings,
) {
    let t0 = std::time::Instant::now();
    let finer: Vec<Vec<Vec<Configuration>>> = order
        .par_iter()
        .zip(orders)
        .zip(layers.par_iter().zip(paths.par_iter()))
        .map(|((&c, tour), (inner, (choice, _)))| {
            let chosen: Vec<&Configuration> = choice.iter().enumerate().map(|(l, &i)| &inner[l][i]).collect();
            nearest_at_finer_rolls(task, &clusters[c], tour, &chosen, params, accept)
        })
        .collect();
    for (inner, more) in layers.iter_mut().zip(finer) {
        for (l, m) in inner.iter_mut().zip(more) {
            l.extend(m);
        }
    }
    timings.ik_s += t0.elapsed().as_secs_f64();
    let t0 = std::time::Instant::now();
    let home = task.0.home.arm;
    layers.par_iter().zip(paths.par_iter_mut()).for_each(|(inner, path)| {
        *path = shortest_inner(inner, home, &params.metric);
    });
    timings.config_path_s += t0.elapsed().as_secs_f64();
}

/// The paper's global target tour: an open path over all targets, each cluster's targets in its
/// base frame shifted by `s·h` along x, from the home point at `s = 0` to the home point at
/// `s = p + 1`; returns each cluster's targets in tour order (base-tour order).
fn global_target_order(
    clusters: &[Cluster],
    order: &[usize],
    home_tip: DVec3,
    local: &(dyn Fn(&Cluster, usize) -> DVec3 + Sync),
    params: &SequenceParams,
) -> Result<Vec<Vec<usize>>> {
    let mut h = 0.0f64;
    for c in clusters {
        let pts: Vec<DVec3> = c.targets.iter().map(|&t| local(c, t)).collect();
        for (i, a) in pts.iter().enumerate() {
            for b in &pts[i + 1..] {
                h = h.max((*a - *b).length());
            }
        }
    }
    let h = params.h_scale * h.max(1e-3);
    let mut nodes: Vec<[f64; 3]> = vec![home_tip.to_array()];
    let mut owner: Vec<usize> = vec![usize::MAX];
    for (s, &c) in order.iter().enumerate() {
        let shift = DVec3::X * (h * (s + 1) as f64);
        for &t in &clusters[c].targets {
            nodes.push((local(&clusters[c], t) + shift).to_array());
            owner.push(s);
        }
    }
    nodes.push((home_tip + DVec3::X * (h * (order.len() + 1) as f64)).to_array());
    owner.push(usize::MAX);
    let end = nodes.len() - 1;
    let problem = TourProblem::open(Euclidean::new(nodes), Some(0), Some(end))?;
    let tour = if problem.len() <= 16 {
        HeldKarp.solve(&problem)?
    } else {
        ils(problem.len(), params.seed, params.tour_kicks_per_node).solve(&problem)?
    }
    .tour;
    // Targets per cluster in tour order; node k ≥ 1 maps back through `owner` and a running index.
    let mut index_of = Vec::with_capacity(owner.len());
    index_of.push(usize::MAX);
    for &c in order {
        index_of.extend(clusters[c].targets.iter().copied());
    }
    index_of.push(usize::MAX);
    let mut out = vec![Vec::new(); order.len()];
    for k in tour {
        if owner[k] != usize::MAX {
            out[owner[k]].push(index_of[k]);
        }
    }
    Ok(out)
}

/// The metrics of a sequence (`configurations` left 0) whose visits come grouped by cluster: per
/// cluster, the tool-tip path and the
/// configuration cost from home through the visits back to home; the base tour's straight length
/// and travel time from home back to home.
pub fn sequence_metrics(
    robot: &Robot,
    tips: &[DVec3],
    clusters: &[Cluster],
    base_tour: &[usize],
    visits: &[Visit],
    metric: &JointMetric,
) -> SequenceMetrics {
    let home = robot.home;
    let limits = base_limits(robot);
    let home_tip = robot.tool_pose(&BasePose::default(), &home.arm).translation;
    let mut m = SequenceMetrics {
        task_path_m: 0.0,
        configuration_cost: 0.0,
        configuration_metric: Some(metric.clone()),
        base_travel_m: 0.0,
        base_travel_s: 0.0,
        configurations: 0,
        configuration_lower_bound: None,
        refused_configurations: 0,
    };
    // Visits come grouped by cluster.
    for group in visits.chunk_by(|a, b| a.cluster == b.cluster) {
        let inv = clusters[group[0].cluster].base.iso().inverse();
        let (mut cost, mut tip_path) = (0.0, 0.0);
        let (mut q_prev, mut p_prev) = (home.arm, home_tip);
        for v in group {
            cost += metric.cost(&q_prev, &v.joints);
            let p = inv.transform_point(tips[v.target]);
            tip_path += (p - p_prev).length();
            (q_prev, p_prev) = (v.joints, p);
        }
        m.configuration_cost += cost + metric.cost(&q_prev, &home.arm);
        m.task_path_m += tip_path + (home_tip - p_prev).length();
    }
    let mut prev = home.base;
    for next in base_tour.iter().map(|&c| clusters[c].base).chain(std::iter::once(home.base)) {
        m.base_travel_m += (next.x - prev.x).hypot(next.y - prev.y);
        m.base_travel_s += travel_time(&prev, &next, &limits);
        prev = next;
    }
    m
}

/// The base's limits (unit limits for a robot without a base).
fn base_limits(robot: &Robot) -> BaseLimits {
    robot.base.map(|b| b.limits).unwrap_or(BaseLimits::new(1.0, 1.0, 1.0, 1.0))
}
