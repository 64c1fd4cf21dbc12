//! Planning before sampling: every leg between stops ([`Leg`]), every arm move at a cluster
//! ([`ArmMove`]) and every visit's drilling cycle ([`Cycle`]), in parallel where they are
//! independent, gathered in a [`Plan`].
//!
//! May use the parent's parameters and planners and the motion planners (base paths, splines,
//! TOPP-RA, whole-body paths); it takes no samples (that is [`super::pieces`]).

use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;

use super::{ApproachPlanner, ArmPlanner, DrillCycle, MotionParams, Planners, SamplePhase};
use crate::cluster::Cluster;
use crate::error::Result;
use crate::motion::base_path;
use crate::motion::drill::ApproachPath;
use crate::motion::spline::{JointSpline, Stretch};
use crate::motion::topp;
use crate::motion::whole_body::BodyPath;
use crate::robot::{BaseLimits, BasePose, Home, Joints, Robot};
use crate::sequence::plan::Visit;
use crate::task::Scene;

/// One visit's drilling cycle, timed: the approach path (pre-pose to the hole's bottom), its
/// spline, and its steps in order.
pub(super) struct Cycle {
    pub(super) path: ApproachPath,
    pub(super) spline: Option<JointSpline>,
    pub(super) steps: Vec<CycleStep>,
    /// The R-plane's distance from the pre-pose along the approach, m.
    pub(super) r_plane_at: f64,
}

/// A step of a drilling cycle.
pub(super) enum CycleStep {
    /// A straight stroke along the hole's axis, from rest to rest.
    Stroke(Stroke),
    /// The dwell at the bottom.
    Dwell,
}

/// A stroke of a cycle: from `from` to `to` (the tip's distance from the pre-pose along the
/// approach, m), timed by `tp` over the distance from `from`; in `phases.0` until the distance
/// `switch` (where the feed zone starts or, out of the hole, ends), in `phases.1` after it.
pub(super) struct Stroke {
    pub(super) from: f64,
    pub(super) to: f64,
    pub(super) tp: topp::Parameterisation,
    pub(super) switch: f64,
    pub(super) phases: (SamplePhase, SamplePhase),
    /// Where the feed holds, in the distance from `from` (none for a rapid stroke).
    pub(super) zone: Option<(f64, f64)>,
}

impl Stroke {
    /// The distance it covers in a feed phase, m.
    pub(super) fn feed_length(&self) -> f64 {
        let length = (self.to - self.from).abs();
        let before = self.switch.clamp(0.0, length);
        let of = |p: SamplePhase, d: f64| if p.is_feed() { d } else { 0.0 };
        of(self.phases.0, before) + of(self.phases.1, length - before)
    }

    /// The stroke from `from` to `to` along `spline`, the tip's speed at most `feed` where the
    /// distance from `from` lies in `feed_zone`.
    fn timed(
        spline: &JointSpline,
        (from, to): (f64, f64),
        feed_zone: Option<(f64, (f64, f64))>,
        switch: f64,
        phases: (SamplePhase, SamplePhase),
        (vel, acc, grid): (&[f64], &[f64], usize),
    ) -> std::result::Result<Stroke, String> {
        let stretch = Stretch::new(spline, from, to);
        let ranges: Vec<(f64, f64)> = feed_zone.map(|z| z.1).into_iter().collect();
        let tp =
            topp::parameterise_with_speed_in(&stretch, vel, acc, grid, feed_zone.map(|z| (z.0, &ranges[..])))
                .map_err(|e| format!("the drilling cycle cannot be timed: {e}"))?;
        Ok(Stroke { from, to, tp, switch, phases, zone: feed_zone.map(|z| z.1) })
    }
}

impl Cycle {
    fn plan(
        planner: ApproachPlanner,
        at: &BasePose,
        visit: &Visit,
        (vel, acc): (&[f64], &[f64]),
        params: &MotionParams,
    ) -> std::result::Result<Cycle, String> {
        let path = planner(at, visit)?;
        let Some(spline) = path.spline() else {
            return Ok(Cycle { path, spline: None, steps: vec![], r_plane_at: 0.0 });
        };
        let steps = cycle_steps(&spline, params, (vel, acc))?;
        let r_plane_at = (spline.span() - params.depth_m - params.r_plane_m).max(0.0);
        Ok(Cycle { path, spline: Some(spline), steps, r_plane_at })
    }
}

/// The steps of `params.drill_cycle` along `spline` (pre-pose at 0, the hole's bottom at its
/// end; the R-plane `r_plane_m + depth_m` before the end).
fn cycle_steps(
    spline: &JointSpline,
    params: &MotionParams,
    (vel, acc): (&[f64], &[f64]),
) -> std::result::Result<Vec<CycleStep>, String> {
    use SamplePhase::{Feed, FeedRetract, RapidApproach, Retract};
    let bottom = spline.span();
    let r = (bottom - params.depth_m - params.r_plane_m).max(0.0);
    let feed = params.approach_speed_m_s;
    let limits = (vel, acc, params.topp_grid_points);
    // Down from `from` to `to`, the feed from `start` on.
    let down = |from: f64, start: f64, to: f64| {
        let zone = Some((feed, (start - from, to - from)));
        Stroke::timed(spline, (from, to), zone, start - from, (RapidApproach, Feed), limits)
    };
    let rapid_up =
        |from: f64, to: f64| Stroke::timed(spline, (from, to), None, from - to, (Retract, Retract), limits);
    let mut steps = Vec::new();
    match params.drill_cycle {
        DrillCycle::Peck => {
            let (mut depth, mut start) = (r, 0.0);
            loop {
                let next = (depth + params.peck_m).min(bottom);
                steps.push(CycleStep::Stroke(down(start, depth, next)?));
                if next >= bottom - 1e-12 {
                    break;
                }
                steps.push(CycleStep::Stroke(rapid_up(next, r)?));
                (depth, start) = (next, r);
            }
        }
        _ => steps.push(CycleStep::Stroke(down(0.0, r, bottom)?)),
    }
    steps.push(CycleStep::Dwell);
    steps.push(CycleStep::Stroke(if params.drill_cycle == DrillCycle::Ream {
        let out = bottom - r;
        Stroke::timed(spline, (bottom, 0.0), Some((feed, (0.0, out))), out, (FeedRetract, Retract), limits)?
    } else {
        rapid_up(bottom, 0.0)?
    }));
    Ok(steps)
}

/// How the robot goes from one stop (home, or a cluster's base pose with the arm at its last
/// visit there) to the next.
pub(super) enum Leg {
    /// No mobile base: the base never moves (the arm goes home between clusters).
    Fixed,
    /// The base and the arm together along one path, timed as one piece.
    WholeBody(BodyPath, topp::Parameterisation),
    /// The arm at its travel pose (home), the base along one smooth path timed as one piece.
    Smooth(BodyPath, topp::Parameterisation),
    /// The arm at home, the base stopping at every waypoint of its straight pieces (where the
    /// smooth path through them collides).
    StopAndGo(Vec<BasePose>),
    /// No collision-free base path on the floor grid.
    NoPath,
}

impl Leg {
    /// Whether the arm goes to its travel pose for this leg.
    pub(super) fn folds(&self) -> bool {
        !matches!(self, Leg::WholeBody(..))
    }

    /// How good a leg is, the lower the better: whole-body before folded, smooth before
    /// stop-and-go, then the quicker.
    fn rank(&self) -> (u8, f64) {
        match self {
            Leg::WholeBody(_, t) => (0, t.duration()),
            Leg::Smooth(_, t) => (1, t.duration()),
            Leg::StopAndGo(_) => (2, 0.0),
            Leg::Fixed | Leg::NoPath => (3, 0.0),
        }
    }
}

/// How often a smooth base or whole-body path is pulled towards its straight pieces before it
/// is given up (see [`BodyPath::through`]).
const MAX_REFINEMENT: u32 = 3;

/// The spacing of the states a whole-body path is checked at (the check interpolates between
/// them at the collision model's resolution): base translation, m; yaw, rad; joints, rad.
const BODY_STATE_STEPS: (f64, f64, f64) = (0.02, 0.0175, 0.02);

/// The leg from `from` to `to`: whole-body where that is collision-free (and asked for), else
/// folded with the smoothest free base path.
#[allow(clippy::too_many_arguments)]
fn plan_leg(
    robot: &Robot,
    scene: &Scene,
    base_limits: Option<&BaseLimits>,
    (from, q_from): (BasePose, Joints),
    (to, q_to): (BasePose, Joints),
    (vel, acc): (&[f64], &[f64]),
    params: &MotionParams,
    planners: &Planners,
) -> Leg {
    let (Some(mb), Some(lim)) = (robot.base.as_ref(), base_limits) else { return Leg::Fixed };
    let home = robot.home.arm;
    let transit_free = |p: &BasePose| (planners.robot_free)(p, &home);
    let arm = (&q_from, &q_to, &home);
    let along = |path: &[BasePose]| leg_along(path, lim, arm, (vel, acc), params, planners);
    if base_path::segment_free(scene, mb, &from, &to, &transit_free) {
        return along(&[from, to]);
    }
    // A path around obstacles is searched and shortcut from its start: the one searched from
    // the other end, reversed, may be quicker (the legs there and back of one base pose differ
    // by seconds). Both are searched (in parallel); the quicker leg of the two, the first where
    // they tie (or where the paths are the same).
    let (there, back) = rayon::join(
        || base_path::search(scene, mb, &from, &to, &transit_free),
        || {
            base_path::search(scene, mb, &to, &from, &transit_free).map(|mut p| {
                p.reverse();
                p
            })
        },
    );
    match (there, back) {
        (None, _) => Leg::NoPath,
        (Some(path), Some(other)) if other != path => {
            let (leg, other) = rayon::join(|| along(&path), || along(&other));
            if other.rank() < leg.rank() { other } else { leg }
        }
        (Some(path), _) => along(&path),
    }
}

/// The leg along the base path `path` (see [`plan_leg`]).
fn leg_along(
    path: &[BasePose],
    lim: &BaseLimits,
    (q_from, q_to, home): (&Joints, &Joints, &Joints),
    (vel, acc): (&[f64], &[f64]),
    params: &MotionParams,
    planners: &Planners,
) -> Leg {
    let (db, dy, dq) = BODY_STATE_STEPS;
    // Refinement changes nothing on a straight path.
    let refinements = if path.len() > 2 { MAX_REFINEMENT } else { 0 };
    let smooth = |q0: &Joints, q1: &Joints, checked: bool| {
        (0..=refinements).find_map(|r| {
            let body = BodyPath::through(path, q0, q1, lim, r).ok()?;
            if checked && !(planners.move_free)(&body.states(db, dy, dq)) {
                return None;
            }
            let grid = params.topp_grid_points.max(100 * body.knot_count()).min(4000);
            let timed = body.parameterise(vel, acc, lim, grid).ok()?;
            Some((body, timed))
        })
    };
    if params.whole_body
        && let Some((body, timed)) = smooth(q_from, q_to, true)
    {
        return Leg::WholeBody(body, timed);
    }
    // Straight (two waypoints), the base path's own check covers the smooth path.
    match smooth(home, home, path.len() > 2) {
        Some((body, timed)) => Leg::Smooth(body, timed),
        None => Leg::StopAndGo(path.to_vec()),
    }
}

/// An arm move at a fixed base, planned and time-parameterised: whether it detours (more than
/// one straight piece), and each straight piece with its timing.
pub(super) struct ArmMove {
    pub(super) detour: bool,
    pub(super) pieces: Vec<(Joints, Joints, topp::Parameterisation)>,
}

/// An arm move, or why the arm planner found none.
pub(super) type PlannedMove = std::result::Result<ArmMove, String>;

/// A cluster's arm moves planned before the legs: from the travel pose to its first visit,
/// between its visits, from its last visit to the travel pose.
struct ClusterMoves {
    fold_in: PlannedMove,
    between: Vec<PlannedMove>,
    fold_out: PlannedMove,
}

/// An arm stop at a cluster: the visit (index into the plan's `visits`; `None` for home, the
/// travel pose) and its configuration.
pub(super) type ArmStop = (Option<usize>, Joints);

/// A visit's drilling cycle (`None` without [`MotionParams::drill_cycle`]), or why the approach
/// planner found none.
pub(super) type PlannedCycle = Option<std::result::Result<Cycle, String>>;

/// Where the robot stops: each cluster's visits in tour order, and the base poses.
pub(super) struct Stops {
    /// Each cluster's visits in order, `(visit, configuration)`, the clusters in tour order.
    cluster_visits: Vec<Vec<(usize, Joints)>>,
    /// The stops: every cluster's base pose in tour order, then home.
    pub(super) poses: Vec<BasePose>,
}

impl Stops {
    /// Each cluster's visits in order, and the stops: every cluster's base pose, then home.
    pub(super) fn new(clusters: &[Cluster], base_tour: &[usize], visits: &[Visit], home: &Home) -> Self {
        let cluster_visits: Vec<Vec<(usize, Joints)>> = base_tour
            .iter()
            .map(|&c| {
                visits
                    .iter()
                    .enumerate()
                    .filter(|(_, v)| v.cluster == c)
                    .map(|(k, v)| (k, v.joints))
                    .collect()
            })
            .collect();
        let poses: Vec<BasePose> =
            base_tour.iter().map(|&c| clusters[c].base).chain(std::iter::once(home.base)).collect();
        Self { cluster_visits, poses }
    }
}

/// Everything the samples are taken from.
pub(super) struct Plan {
    /// The leg to each stop.
    pub(super) legs: Vec<Leg>,
    /// Each visit's drilling cycle.
    pub(super) cycles: Vec<PlannedCycle>,
    /// Each cluster's arm stops: home where a leg folds, then the visits.
    pub(super) arm_stops: Vec<Vec<ArmStop>>,
    /// Each cluster's arm moves in execution order, from each arm stop to the next.
    pub(super) arm_moves: Vec<Vec<PlannedMove>>,
}

/// Plans what the samples are taken from. Every leg (in parallel, each is independent): from the previous stop with the arm at
/// its last visit there (home at the start) to the next with the arm at its first visit (home
/// at the end). The arm moves and the drilling cycles do not wait for the legs: they are
/// planned alongside (one long leg around an obstacle would leave a core idle), each
/// cluster's moves to and from the travel pose too, kept where its legs fold.
#[allow(clippy::too_many_arguments)]
pub(super) fn plan_all(
    robot: &Robot,
    scene: &Scene,
    clusters: &[Cluster],
    visits: &[Visit],
    stops: &Stops,
    (vel, acc, base_limits): (&Joints, &Joints, Option<&BaseLimits>),
    params: &MotionParams,
    planners: &Planners,
) -> Result<Plan> {
    let home = robot.home;
    // Moves and stops; until the legs say which fold, every cluster is counted with both folds.
    let total: usize = stops.cluster_visits.iter().map(|v| v.len() + 1).sum::<usize>() + stops.poses.len();
    let arm = MovePlanner {
        arm: planners.arm,
        vel,
        acc,
        grid_points: params.topp_grid_points,
        progress: planners.progress,
        done: AtomicUsize::new(0),
        total,
    };
    let (legs, (own, cycles)) = rayon::join(
        || plan_legs(robot, scene, base_limits, stops, (vel, acc), params, planners),
        || {
            rayon::join(
                || plan_cluster_moves(&arm, stops, &home.arm),
                || plan_cycles(planners.approach, clusters, visits, (vel, acc), params),
            )
        },
    );
    let arm_stops = arm_stops(stops, &legs, &home.arm);
    let arm_moves = arm_moves_in_order(own?, &arm_stops, &stops.poses, &arm)?;
    Ok(Plan { legs, cycles, arm_stops, arm_moves })
}

/// The leg to each stop (see [`plan_all`]).
fn plan_legs(
    robot: &Robot,
    scene: &Scene,
    base_limits: Option<&BaseLimits>,
    stops: &Stops,
    (vel, acc): (&[f64], &[f64]),
    params: &MotionParams,
    planners: &Planners,
) -> Vec<Leg> {
    let home = robot.home;
    let Stops { cluster_visits, poses } = stops;
    (0..poses.len())
        .into_par_iter()
        .map(|s| {
            let from = if s == 0 {
                (home.base, home.arm)
            } else {
                (poses[s - 1], cluster_visits[s - 1].last().map_or(home.arm, |v| v.1))
            };
            let to = (poses[s], cluster_visits.get(s).and_then(|v| v.first()).map_or(home.arm, |v| v.1));
            plan_leg(robot, scene, base_limits, from, to, (vel, acc), params, planners)
        })
        .collect()
}

/// Plans arm moves at a fixed base and times their straight pieces, reporting progress as
/// `(done, total)` moves.
struct MovePlanner<'a> {
    arm: ArmPlanner<'a>,
    vel: &'a [f64],
    acc: &'a [f64],
    grid_points: usize,
    progress: &'a (dyn Fn(usize, usize) + Sync),
    done: AtomicUsize,
    total: usize,
}

impl MovePlanner<'_> {
    /// The arm move from `a` to `b` at the base pose `at`, or why the arm planner found none;
    /// an error where a piece cannot be timed.
    fn plan(&self, at: &BasePose, a: &Joints, b: &Joints) -> Result<PlannedMove> {
        let planned = match (self.arm)(at, a, b) {
            Ok(waypoints) => {
                let pieces = waypoints
                    .windows(2)
                    .filter(|w| w[0] != w[1])
                    .map(|w| {
                        let path = JointSpline::uniform(&[w[0], w[1]])?;
                        Ok((w[0], w[1], topp::parameterise(&path, self.vel, self.acc, self.grid_points)?))
                    })
                    .collect::<Result<Vec<_>>>()?;
                Ok(ArmMove { detour: waypoints.len() > 2, pieces })
            }
            Err(why) => Err(why),
        };
        (self.progress)(self.done.fetch_add(1, Ordering::Relaxed) + 1, self.total);
        Ok(planned)
    }
}

/// The moves of each cluster that do not wait for the legs: between its visits, and from and
/// to the travel pose (whether the legs fold decides which of those two are kept); `None` for
/// a cluster without visits.
fn plan_cluster_moves(arm: &MovePlanner, stops: &Stops, home: &Joints) -> Result<Vec<Option<ClusterMoves>>> {
    let moves: Vec<(usize, &Joints, &Joints)> = stops
        .cluster_visits
        .iter()
        .enumerate()
        .flat_map(|(s, vs)| {
            let fold_in = vs.first().map(|v| (s, home, &v.1));
            let fold_out = vs.last().map(|v| (s, &v.1, home));
            fold_in.into_iter().chain(vs.windows(2).map(move |w| (s, &w[0].1, &w[1].1))).chain(fold_out)
        })
        .collect();
    let planned: Vec<PlannedMove> =
        moves.par_iter().map(|&(s, a, b)| arm.plan(&stops.poses[s], a, b)).collect::<Result<_>>()?;
    let mut planned = planned.into_iter();
    Ok(stops
        .cluster_visits
        .iter()
        .map(|vs| {
            let mut next = || planned.next().expect("one plan per move");
            (!vs.is_empty()).then(|| ClusterMoves {
                fold_in: next(),
                between: (1..vs.len()).map(|_| next()).collect(),
                fold_out: next(),
            })
        })
        .collect())
}

/// Each visit's drilling cycle where [`MotionParams::drill_cycle`] (in parallel).
fn plan_cycles(
    approach: ApproachPlanner,
    clusters: &[Cluster],
    visits: &[Visit],
    (vel, acc): (&[f64], &[f64]),
    params: &MotionParams,
) -> Vec<PlannedCycle> {
    visits
        .par_iter()
        .map(|v| {
            params
                .drill_cycle
                .is_on()
                .then(|| Cycle::plan(approach, &clusters[v.cluster].base, v, (vel, acc), params))
        })
        .collect()
}

/// Each cluster's arm stops: home where a leg folds, then the visits.
fn arm_stops(stops: &Stops, legs: &[Leg], home: &Joints) -> Vec<Vec<ArmStop>> {
    stops
        .cluster_visits
        .iter()
        .enumerate()
        .map(|(i, vs)| {
            let fold_in = legs[i].folds().then_some((None, *home));
            let fold_out = legs[i + 1].folds().then_some((None, *home));
            fold_in.into_iter().chain(vs.iter().map(|&(k, q)| (Some(k), q))).chain(fold_out).collect()
        })
        .collect()
}

/// Every arm move in execution order, cluster by cluster: the moves planned alongside the legs,
/// those to and from the travel pose kept where a leg folds (a cluster without visits folding
/// in and out: home to home, planned now).
fn arm_moves_in_order(
    own: Vec<Option<ClusterMoves>>,
    arm_stops: &[Vec<ArmStop>],
    poses: &[BasePose],
    arm: &MovePlanner,
) -> Result<Vec<Vec<PlannedMove>>> {
    own.into_iter()
        .zip(arm_stops)
        .enumerate()
        .map(|(s, (m, seq))| -> Result<Vec<PlannedMove>> {
            let Some(ClusterMoves { fold_in, between, fold_out }) = m else {
                return (1..seq.len()).map(|e| arm.plan(&poses[s], &seq[e - 1].1, &seq[e].1)).collect();
            };
            let fold_in = seq[0].0.is_none().then_some(fold_in);
            let fold_out = seq.last().is_some_and(|l| l.0.is_none()).then_some(fold_out);
            Ok(fold_in.into_iter().chain(between).chain(fold_out).collect())
        })
        .collect::<Result<_>>()
}
