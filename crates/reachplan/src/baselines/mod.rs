//! The paper's comparison methods (Table II), on the same robot, limits and collision model as
//! reachplan's own pipeline, so that the comparison is measured rather than quoted.
//!
//! - [`sphere`] — **Baseline 1**, RoboTSP extended with sphere clustering (MoboTSP, Adrian and
//!   Pham): the largest ball inside the database's cloud of valid voxels, a conflict graph
//!   (targets farther apart than the ball's diameter), greedy colouring in connected-sequential
//!   BFS order, one base pose per colour that puts the ball's centre on the cluster, then
//!   reachplan's sequencing (RoboTSP) and motion.
//! - [`cluster_rtsp`] — **Baseline 2**, Cluster-RTSP (Wong et al. 2020): IK for every target,
//!   configuration selection by a similarity score over X-means clusters, X-means clusters of the
//!   selected configurations, a global 2-opt over clusters and a fixed-endpoint 2-opt inside each;
//!   its mobile-base adaptation (a base pose per configuration cluster from the bigraph, split when
//!   no floor point reaches all of it) is described in that module and in DESIGN.md.
//!
//! Each is a [`PlacementMethod`] ([`SphereClustering`], [`ClusterRtsp`]): the pipeline
//! ([`crate::plan::run`]) swaps its placement stage (and, for Cluster-RTSP, the sequence stage)
//! and keeps everything else; [`crate::compare`] chooses among the methods by name.

use rayon::prelude::*;

use crate::bigraph::{Unreachable, effective_azimuth};
use crate::cluster::{Cluster, CoverSummary, PlacementInputs, best_window, circular_range};
use crate::error::Result;
use crate::plan::{MethodFigures, Placement, PlacementMethod, PlanConfig};
use crate::robot::{BasePose, wrap_angle};
use crate::sequence::config_path::JointMetric;

pub mod cluster_rtsp;
pub mod sphere;
pub mod xmeans;

/// Baseline 1, RoboTSP + sphere clustering, as a placement method ([`sphere`]).
#[derive(Debug, Clone, Copy, Default)]
pub struct SphereClustering;

impl PlacementMethod for SphereClustering {
    fn name(&self) -> &'static str {
        "baseline1"
    }

    fn place(&self, inputs: &PlacementInputs, _config: &PlanConfig) -> Result<Placement> {
        let clusters = sphere::cluster(inputs, self.name())?;
        let mut figures = serde_json::Map::new();
        if let Some(ball) = inputs.databases.iter().find_map(sphere::largest_ball) {
            figures.insert("ball_radius_m".into(), ball.radius_m.into());
        }
        Ok(Placement {
            clusters,
            sequence: None,
            figures: Some(MethodFigures { method: self.name().into(), figures }),
            timing: Default::default(),
        })
    }
}

/// Baseline 2, Cluster-RTSP with a base pose per configuration cluster, as a placement method
/// that also sequences ([`cluster_rtsp`]).
#[derive(Debug, Clone, Default)]
pub struct ClusterRtsp {
    /// Its parameters.
    pub params: cluster_rtsp::RtspParams,
}

impl PlacementMethod for ClusterRtsp {
    fn name(&self) -> &'static str {
        "baseline2"
    }

    fn place(&self, inputs: &PlacementInputs, _config: &PlanConfig) -> Result<Placement> {
        let metric = JointMetric::max_time(inputs.robot)?;
        let (clusters, sequence, stats) = cluster_rtsp::plan(inputs, &self.params, &metric, self.name())?;
        let mut figures = serde_json::Map::new();
        figures.insert("cluster_rtsp".into(), serde_json::to_value(stats).expect("the statistics serialise"));
        Ok(Placement {
            clusters,
            sequence: Some(sequence),
            figures: Some(MethodFigures { method: self.name().into(), figures }),
            timing: Default::default(),
        })
    }
}

/// A base pose that reaches target `t` alone: of the floor points of its bigraph row, nearest
/// the row's centroid first (the middle of where the base may stand), the first whose pose
/// facing the target's azimuth — or turned from it in 10° steps within `Δφ_max / 2` — has a
/// free footprint and an accepted configuration.
pub fn reference_pose(inputs: &PlacementInputs, t: usize) -> Option<([f64; 2], BasePose)> {
    let row = inputs.bigraph.target_points.row(t);
    let pts: Vec<[f64; 2]> = row.iter().map(|&f| inputs.bigraph.floor.points[f as usize]).collect();
    let n = pts.len().max(1) as f64;
    let c = pts.iter().fold([0.0, 0.0], |a, p| [a[0] + p[0] / n, a[1] + p[1] / n]);
    let d = |k: usize| (pts[k][0] - c[0]).hypot(pts[k][1] - c[1]);
    let mut order: Vec<usize> = (0..pts.len()).collect();
    order.sort_by(|&a, &b| d(a).total_cmp(&d(b)).then(a.cmp(&b)));
    let step = 10f64.to_radians();
    let turns = (0.5 * inputs.azimuth_width / step).floor() as i64;
    order.into_iter().find_map(|k| {
        let yaw = effective_azimuth(inputs.bigraph.azimuth[t], pts[k], inputs.tips[t]);
        std::iter::once(0).chain((1..=turns).flat_map(|i| [i, -i])).find_map(|i| {
            let pose = inputs.frame.base_pose_for(pts[k], wrap_angle(yaw + i as f64 * step));
            (inputs.footprint_free(&pose) && inputs.reaches(&pose, t)).then_some((pts[k], pose))
        })
    })
}

/// Splits `members` into clusters the bigraph can serve: repeatedly the floor point that
/// geometrically reaches most of the rest (ties: nearest to `prefer`, then lowest index), its
/// widest azimuth window, a free yaw, and the members IK reaches from there; when none of the
/// candidates serves any, the first target's [`reference_pose`]. Targets that nothing
/// serves are returned as unreachable.
pub fn split_by_floor_points(
    inputs: &PlacementInputs,
    members: &[usize],
    prefer: Option<[f64; 2]>,
) -> (Vec<Cluster>, Vec<(usize, Unreachable)>) {
    const CANDIDATES: usize = 12;
    let floor = &inputs.bigraph.floor;
    let mut remaining: Vec<usize> = members.to_vec();
    remaining.sort_unstable();
    let mut out = Vec::new();
    let mut lost = Vec::new();
    let mut count = vec![0u32; floor.points.len()];
    while let Some(&first) = remaining.first() {
        let mut touched = Vec::new();
        for &t in &remaining {
            for &f in inputs.bigraph.target_points.row(t) {
                if count[f as usize] == 0 {
                    touched.push(f);
                }
                count[f as usize] += 1;
            }
        }
        let dist = |f: u32| {
            prefer.map_or(0.0, |p| {
                let q = floor.points[f as usize];
                (q[0] - p[0]).hypot(q[1] - p[1])
            })
        };
        touched.sort_by(|&a, &b| {
            count[b as usize].cmp(&count[a as usize]).then(dist(a).total_cmp(&dist(b))).then(a.cmp(&b))
        });
        let mut served: Option<(Cluster, Vec<usize>)> = None;
        for &f in touched.iter().take(CANDIDATES) {
            let fp = floor.points[f as usize];
            let row = inputs.bigraph.point_targets.row(f as usize);
            let geo: Vec<usize> =
                remaining.iter().copied().filter(|t| row.binary_search(&(*t as u32)).is_ok()).collect();
            let az: Vec<f64> = geo
                .iter()
                .map(|&t| effective_azimuth(inputs.bigraph.azimuth[t], fp, inputs.tips[t]))
                .collect();
            let (_, window) = best_window(&az, inputs.azimuth_width);
            let in_window: Vec<usize> = window.iter().map(|&k| geo[k]).collect();
            let (start, width) = circular_range(&window.iter().map(|&k| az[k]).collect::<Vec<_>>());
            let Some((yaw, _)) = inputs.free_yaw(fp, start, width) else { continue };
            let pose = inputs.frame.base_pose_for(fp, yaw);
            let mut ok: Vec<usize> =
                in_window.par_iter().copied().filter(|&t| inputs.reaches(&pose, t)).collect();
            // The window lists its members by azimuth; the cluster keeps them ascending.
            ok.sort_unstable();
            if !ok.is_empty() {
                served = Some((Cluster { base: pose, floor_point: fp, targets: ok.clone() }, ok));
                break;
            }
        }
        for f in touched {
            count[f as usize] = 0;
        }
        // No candidate serves any: the first target's own reference pose serves it and what
        // else it reaches.
        let served = served.or_else(|| {
            let (fp, pose) = reference_pose(inputs, first)?;
            let ok: Vec<usize> =
                remaining.par_iter().copied().filter(|&t| inputs.reaches(&pose, t)).collect();
            (!ok.is_empty()).then(|| (Cluster { base: pose, floor_point: fp, targets: ok.clone() }, ok))
        });
        match served {
            Some((cluster, ok)) => {
                remaining.retain(|t| ok.binary_search(t).is_err());
                out.push(cluster);
            }
            None => {
                lost.push((first, Unreachable::NoIkSolution));
                remaining.remove(0);
            }
        }
    }
    (out, lost)
}

/// The summary a baseline gives in place of a cover: no lower bound is certified.
pub(crate) fn summary(method: &str, clusters: usize) -> CoverSummary {
    CoverSummary {
        solver: method.into(),
        cost: clusters as f64,
        lower_bound: None,
        status: "heuristic".into(),
    }
}
