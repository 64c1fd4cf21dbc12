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
//! [`Method`] selects one in [`crate::plan::PlanConfig`]; the pipeline ([`crate::plan::run`]) then
//! swaps the cluster stage (and, for Cluster-RTSP, the sequence stage) and keeps everything else.

use glam::DVec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::bigraph::{Bigraph, Unreachable, effective_azimuth};
use crate::cluster::{Cluster, best_window, circular_range};
use crate::reach::RobotFrame;
use crate::robot::{BasePose, Joints, Robot, wrap_angle};
use crate::task::{Scene, Target};

pub mod cluster_rtsp;
pub mod sphere;
pub mod xmeans;

/// Which method plans the base poses and the sequence.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Method {
    /// reachplan's own: set cover over the bigraph, azimuth windows, RoboTSP-style sequencing.
    #[default]
    #[serde(rename = "reachplan")]
    Reachplan,
    /// Baseline 1: sphere clustering by graph colouring, then the same sequencing.
    #[serde(rename = "baseline1")]
    SphereClustering,
    /// Baseline 2: Cluster-RTSP's joint-space clustering and sequencing.
    #[serde(rename = "baseline2")]
    ClusterRtsp,
}

impl Method {
    /// Every method, in Table II's order.
    pub const ALL: [Method; 3] = [Method::Reachplan, Method::SphereClustering, Method::ClusterRtsp];

    /// The name in plan files and `bench compare` (`reachplan`, `baseline1`, `baseline2`).
    pub fn name(self) -> &'static str {
        match self {
            Method::Reachplan => "reachplan",
            Method::SphereClustering => "baseline1",
            Method::ClusterRtsp => "baseline2",
        }
    }

    /// A description for tables.
    pub fn describe(self) -> &'static str {
        match self {
            Method::Reachplan => "reachplan (set cover + azimuth windows)",
            Method::SphereClustering => "Baseline 1: RoboTSP + sphere clustering",
            Method::ClusterRtsp => "Baseline 2: Cluster-RTSP",
        }
    }

    /// The paper's Table II row for this method on the one-sided wing: base poses, planning time
    /// (s), motion time (s).
    pub fn paper_table_ii(self) -> (usize, f64, f64) {
        match self {
            Method::Reachplan => (2, 49.7, 225.4),
            Method::SphereClustering => (8, 51.8, 265.0),
            Method::ClusterRtsp => (70, 368.1, 323.5),
        }
    }
}

/// What the baselines need from the pipeline.
#[derive(Clone, Copy)]
pub struct Inputs<'a> {
    /// The robot.
    pub robot: &'a Robot,
    /// The targets.
    pub targets: &'a [Target],
    /// Their tool-tip points, world frame.
    pub tips: &'a [DVec3],
    /// The bigraph (free floor points and who reaches whom).
    pub bigraph: &'a Bigraph,
    /// The scene (footprint checks).
    pub scene: &'a Scene,
    /// The robot frame.
    pub frame: &'a RobotFrame,
    /// Reachable azimuth width per base pose, rad.
    pub azimuth_width: f64,
    /// Roll step of every IK call, rad.
    pub roll_step: f64,
    /// Accepts a configuration at a base pose (the collision model).
    pub accept: &'a (dyn Fn(&BasePose, &Joints) -> bool + Sync),
    /// Seed of every random choice.
    pub seed: u64,
}

impl std::fmt::Debug for Inputs<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Inputs").field("targets", &self.targets.len()).finish_non_exhaustive()
    }
}

impl Inputs<'_> {
    /// Whether some accepted configuration reaches target `t` from `pose`.
    pub fn reaches(&self, pose: &BasePose, t: usize) -> bool {
        self.robot
            .reaches_with(pose, self.tips[t], self.targets[t].direction, self.roll_step, |q| {
                (self.accept)(pose, q)
            })
            .unwrap_or(false)
    }

    /// Whether the base footprint at `pose` clears every obstacle.
    pub fn footprint_free(&self, pose: &BasePose) -> bool {
        crate::cluster::footprint_free(self.robot, self.scene, pose)
    }

    /// A free base pose at floor point `f` for the arc `(start, width)` ([`crate::cluster`]'s
    /// yaw search).
    fn free_pose(&self, f: [f64; 2], start: f64, width: f64) -> Option<BasePose> {
        crate::cluster::free_yaw(start, width, self.azimuth_width, |yaw| {
            self.footprint_free(&self.frame.base_pose_for(f, yaw))
        })
        .map(|(yaw, _)| self.frame.base_pose_for(f, yaw))
    }

    /// A base pose that reaches target `t` alone: of the floor points of its bigraph row, nearest
    /// the row's centroid first (the middle of where the base may stand), the first whose pose
    /// facing the target's azimuth — or turned from it in 10° steps within `Δφ_max / 2` — has a
    /// free footprint and an accepted configuration.
    pub fn reference_pose(&self, t: usize) -> Option<([f64; 2], BasePose)> {
        let row = self.bigraph.target_points.row(t);
        let pts: Vec<[f64; 2]> = row.iter().map(|&f| self.bigraph.floor.points[f as usize]).collect();
        let n = pts.len().max(1) as f64;
        let c = pts.iter().fold([0.0, 0.0], |a, p| [a[0] + p[0] / n, a[1] + p[1] / n]);
        let d = |k: usize| (pts[k][0] - c[0]).hypot(pts[k][1] - c[1]);
        let mut order: Vec<usize> = (0..pts.len()).collect();
        order.sort_by(|&a, &b| d(a).total_cmp(&d(b)).then(a.cmp(&b)));
        let step = 10f64.to_radians();
        let turns = (0.5 * self.azimuth_width / step).floor() as i64;
        order.into_iter().find_map(|k| {
            let yaw = effective_azimuth(self.bigraph.azimuth[t], pts[k], self.tips[t]);
            std::iter::once(0).chain((1..=turns).flat_map(|i| [i, -i])).find_map(|i| {
                let pose = self.frame.base_pose_for(pts[k], wrap_angle(yaw + i as f64 * step));
                (self.footprint_free(&pose) && self.reaches(&pose, t)).then_some((pts[k], pose))
            })
        })
    }

    /// Splits `members` into clusters the bigraph can serve: repeatedly the floor point that
    /// geometrically reaches most of the rest (ties: nearest to `prefer`, then lowest index), its
    /// widest azimuth window, a free yaw, and the members IK reaches from there; when none of the
    /// candidates serves any, the first target's [`Inputs::reference_pose`]. Targets that nothing
    /// serves are returned as unreachable.
    pub fn split_by_floor_points(
        &self,
        members: &[usize],
        prefer: Option<[f64; 2]>,
    ) -> (Vec<Cluster>, Vec<(usize, Unreachable)>) {
        const CANDIDATES: usize = 12;
        let floor = &self.bigraph.floor;
        let mut remaining: Vec<usize> = members.to_vec();
        remaining.sort_unstable();
        let mut out = Vec::new();
        let mut lost = Vec::new();
        let mut count = vec![0u32; floor.points.len()];
        while let Some(&first) = remaining.first() {
            let mut touched = Vec::new();
            for &t in &remaining {
                for &f in self.bigraph.target_points.row(t) {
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
                let row = self.bigraph.point_targets.row(f as usize);
                let geo: Vec<usize> =
                    remaining.iter().copied().filter(|t| row.binary_search(&(*t as u32)).is_ok()).collect();
                let az: Vec<f64> = geo
                    .iter()
                    .map(|&t| effective_azimuth(self.bigraph.azimuth[t], fp, self.tips[t]))
                    .collect();
                let (_, window) = best_window(&az, self.azimuth_width);
                let in_window: Vec<usize> = window.iter().map(|&k| geo[k]).collect();
                let (start, width) = circular_range(&window.iter().map(|&k| az[k]).collect::<Vec<_>>());
                let Some(pose) = self.free_pose(fp, start, width) else { continue };
                let mut ok: Vec<usize> =
                    in_window.par_iter().copied().filter(|&t| self.reaches(&pose, t)).collect();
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
                let (fp, pose) = self.reference_pose(first)?;
                let ok: Vec<usize> =
                    remaining.par_iter().copied().filter(|&t| self.reaches(&pose, t)).collect();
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
}

/// The summary a baseline gives in place of a cover: no lower bound is certified.
pub(crate) fn summary(method: Method, clusters: usize) -> crate::cluster::CoverSummary {
    crate::cluster::CoverSummary {
        solver: method.name().into(),
        cost: clusters as f64,
        lower_bound: 0.0,
        status: "heuristic".into(),
    }
}

/// One row of Table II: a method's result on a task.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CompareRow {
    /// The method (`reachplan`, `baseline1`, `baseline2`).
    pub method: Method,
    /// Base poses (clusters).
    pub base_poses: usize,
    /// Wall time of everything after the (offline, cached) database: clusters, sequence, motion, s.
    pub planning_time_s: f64,
    /// The trajectory's duration, s.
    pub motion_time_s: f64,
    /// The sequence's configuration cost (s at full joint speed).
    pub configuration_cost: f64,
    /// Base travel of the base tour, m.
    pub base_travel_m: f64,
    /// The limits the motion obeys.
    pub motion_limits: crate::motion::trajectory::MotionLimits,
}

/// Runs every method of Table II through the motion stage with `config` otherwise unchanged;
/// `done`, an outcome of `config` itself that went through motion, stands for its own method's
/// run instead of planning it again.
pub fn compare(
    robot: &Robot,
    task: &crate::task::Task,
    config: &crate::plan::PlanConfig,
    progress: crate::plan::Progress,
    done: Option<&crate::plan::Outcome>,
) -> crate::error::Result<Vec<CompareRow>> {
    Method::ALL
        .iter()
        .map(|&method| {
            let c = crate::plan::PlanConfig { method, stage: crate::plan::Stage::Motion, ..config.clone() };
            let reused = done.filter(|o| method == config.method && o.plan.metrics.motion.is_some());
            let planned;
            let o = match reused {
                Some(o) => o,
                None => {
                    planned = crate::plan::run(robot, task, &c, progress)?;
                    &planned
                }
            };
            let m = &o.plan.metrics;
            Ok(CompareRow {
                method,
                base_poses: o.plan.clusters.len(),
                planning_time_s: o.timing.planning_s,
                motion_time_s: m.motion.as_ref().map_or(0.0, |x| x.motion_time_s),
                configuration_cost: m.sequence.as_ref().map_or(0.0, |s| s.configuration_cost),
                base_travel_m: m.sequence.as_ref().map_or(0.0, |s| s.base_travel_m),
                motion_limits: c.motion.limits,
            })
        })
        .collect()
}
