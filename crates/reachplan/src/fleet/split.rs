//! A fleet's plan: the targets shared among the robots, each robot planned by the one-robot
//! pipeline ([`crate::plan::run`]) with the places of the others kept out, then all of them on
//! one clock ([`resolve_waits`]) and checked there ([`separation`]).
//!
//! - **Shares**: the targets ordered by where one robot would stand for them — their cluster's
//!   base pose in a one-robot plan to the cluster stage — projected on the targets' principal
//!   horizontal axis (the direction of their positions' largest spread on the floor), then by
//!   their own projection; cut into one contiguous share per robot of equal count. So a
//!   cluster stays whole but for the one a cut runs through: on the wing, the far side's 48
//!   holes go with the near side's nearer half, and no robot drives round the table while the
//!   other works in its way.
//! - **Which robot takes which share**: the assignment (Kuhn–Munkres) of least total distance
//!   from the robots' homes to the middle of where one robot stands for each share; the shares
//!   are planned in their order along the axis, far end first.
//! - **Where each robot may stand** (keep-out areas, [`Scene::keep_out`](crate::task::Scene::keep_out): a base may drive
//!   through them, not stand in them to work): robot `k` keeps the separation (its footprint
//!   grown by it) from every base pose of robots `0..k` (not from their homes: a robot parked
//!   by another's home makes one of them wait at the start or the end); and,
//!   but for the last robot, its footprint stays beyond the line `separation − w/2` past its
//!   share's cut (`w` the footprint's narrower side: a base turned along the cut stands the
//!   separation beyond it), which leaves room for the robots after it; where that leaves it
//!   nowhere to plan from, it is planned without that line. A robot before it left with
//!   nothing to do stays home all along: its home (grown by the separation) is an obstacle,
//!   neither stood in nor driven through.
//! - **Passes**: a target that robot `k` cannot reach from where it may stand goes to the
//!   nearest robot that has not refused it yet (robot `k − 1` first, robot 0's to robot 1), and
//!   the robots from the first one changed are planned again, at most [`MAX_PASSES`] times. A
//!   target every robot refused, or one still moving after the last pass, is unreachable:
//!   [`Error::UnreachableTargets`] unless `allow_unreachable`.
//! - **Clock**: through the motion stage, [`resolve_waits`] (robots in an order of priority,
//!   each waiting for those before it); [`separation`] then checks the trajectories with their
//!   waits; a conflict left is an error.
//! - **Lower bound**: the makespan is at least the largest of the robots' motion lower bounds
//!   (`metrics.motion_lower_bound_s`: each robot's own moves, at its limits); and a split of the
//!   same moves can do no better than their sum over the robot count.
//! - **Deterministic**: every choice is by index; the same input gives the same plan.

use std::time::Instant;

use glam::DVec3;

use super::clock::{Member, SeparationParams, Wait, resolve_waits, separation};
use super::file::{FleetEntry, FleetMetrics, FleetPlan};
use crate::error::{Error, Result, Unreachable, UnreachableTarget};
use crate::motion::collision::CollisionModel;
use crate::motion::trajectory::{Phase, Sample};
use crate::plan::{self, CoverPlacement, Outcome, PlanConfig, Progress, Stage};
use crate::robot::{BasePose, Robot};
use crate::task::{BoxObstacle, Task};

/// Robots in a fleet at most.
pub const MAX_ROBOTS: usize = 64;

/// Planning passes at most: the first, and those after targets changed robots.
pub const MAX_PASSES: usize = 4;

/// Half the side of the keep-out box standing for a half-plane of floor, m.
const FAR_M: f64 = 1.0e3;

/// What a fleet's plan keeps.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FleetParams {
    /// The separations kept between robots and the clock they are checked on.
    pub separation: SeparationParams,
}

/// A fleet's plan and what it was made of.
#[derive(Debug, Clone)]
pub struct FleetOutcome {
    /// The plan file's content.
    pub plan: FleetPlan,
    /// Each robot's own plan (its targets numbered in its share), with its waits in its
    /// trajectory and timeline.
    pub outcomes: Vec<Outcome>,
    /// Each robot's task: its share of the targets, the scene with its keep-out areas.
    pub tasks: Vec<Task>,
    /// Wall time of the whole fleet's planning, s.
    pub planning_s: f64,
}

/// The distance between neighbouring robots' homes that lets each turn on the spot at home
/// without coming within `separation_m` of the next: its footprint's diagonal plus the
/// separation (0 without a base).
pub fn default_spacing(robot: &Robot, separation_m: f64) -> f64 {
    robot.base.as_ref().map_or(0.0, |b| {
        let f = &b.footprint;
        let r = |lo: f64, hi: f64| lo.abs().max(hi.abs());
        2.0 * r(f.x_m[0], f.x_m[1]).hypot(r(f.y_m[0], f.y_m[1])) + separation_m
    })
}

/// `n` copies of `robot`, copy `k`'s home base moved `k × spacing_m` to the home's right (its
/// base frame's −y).
pub fn spaced_homes(robot: &Robot, n: usize, spacing_m: f64) -> Vec<Robot> {
    (0..n)
        .map(|k| {
            let mut r = robot.clone();
            let h = r.home.base;
            let d = k as f64 * spacing_m;
            r.home.base = BasePose::new(h.x + d * h.yaw.sin(), h.y - d * h.yaw.cos(), h.yaw);
            r
        })
        .collect()
}

/// The unit direction of the targets' largest spread on the floor, its larger component
/// positive (the x axis when they spread alike every way).
fn principal_axis(task: &Task) -> [f64; 2] {
    let n = task.targets.len().max(1) as f64;
    let mean =
        task.targets.iter().fold([0.0, 0.0], |m, t| [m[0] + t.position.x / n, m[1] + t.position.y / n]);
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for t in &task.targets {
        let (dx, dy) = (t.position.x - mean[0], t.position.y - mean[1]);
        (sxx, sxy, syy) = (sxx + dx * dx, sxy + dx * dy, syy + dy * dy);
    }
    let angle = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let (s, c) = angle.sin_cos();
    let sign = if c.abs() >= s.abs() { c.signum() } else { s.signum() };
    [sign * c, sign * s]
}

/// Each robot's share (task target indices, ascending) and the cut below each share but the
/// last, along `axis`: the targets ordered by where one robot stands for them (`stands`, else
/// the target itself), then by the target's own place, both projected on `axis`; robot 0 takes
/// the largest. The cut is between the targets' own places on either side of it.
fn shares(task: &Task, n: usize, axis: [f64; 2], stands: &[Option<[f64; 2]>]) -> (Vec<Vec<usize>>, Vec<f64>) {
    let on_axis = |p: [f64; 2]| axis[0] * p[0] + axis[1] * p[1];
    let own = |i: usize| on_axis([task.targets[i].position.x, task.targets[i].position.y]);
    let stand = |i: usize| stands[i].map_or_else(|| own(i), on_axis);
    let mut order: Vec<usize> = (0..task.targets.len()).collect();
    order.sort_by(|&a, &b| stand(b).total_cmp(&stand(a)).then(own(b).total_cmp(&own(a))).then(a.cmp(&b)));
    let m = order.len();
    let bounds: Vec<usize> = (0..=n).map(|k| k * m / n).collect();
    let shares = bounds.windows(2).map(|w| sorted(order[w[0]..w[1]].to_vec())).collect();
    let cuts = bounds[1..n].iter().map(|&b| 0.5 * (own(order[b - 1]) + own(order[b]))).collect();
    (shares, cuts)
}

fn sorted(mut v: Vec<usize>) -> Vec<usize> {
    v.sort_unstable();
    v
}

/// The floor rectangle of `robot`'s footprint at `pose` grown by `m`, as a keep-out area.
fn footprint_area(name: String, robot: &Robot, pose: &BasePose, m: f64) -> Option<BoxObstacle> {
    let b = robot.base.as_ref()?;
    let f = b.footprint.grown(m);
    let mid = DVec3::new(0.5 * (f.x_m[0] + f.x_m[1]), 0.5 * (f.y_m[0] + f.y_m[1]), 0.5 * b.height_m);
    let centre = pose.iso().transform_point(mid);
    let half = DVec3::new(0.5 * (f.x_m[1] - f.x_m[0]), 0.5 * (f.y_m[1] - f.y_m[0]), 0.5 * b.height_m);
    Some(BoxObstacle { yaw: pose.yaw, ..BoxObstacle::new(name, centre - half, centre + half) })
}

/// The floor whose projection on `axis` is below `at`, as a keep-out area.
fn half_plane(name: String, axis: [f64; 2], at: f64) -> BoxObstacle {
    let c = (at - FAR_M) * DVec3::new(axis[0], axis[1], 0.0);
    let half = DVec3::new(FAR_M, FAR_M, 0.0);
    BoxObstacle { yaw: axis[1].atan2(axis[0]), ..BoxObstacle::new(name, c - half, c + half) }
}

/// Robot `k`'s keep-out areas (see the module doc); `robots` in share order, `ids` their numbers
/// in the fleet (for the areas' names).
fn keep_outs(
    k: usize,
    (robots, ids): (&[Robot], &[usize]),
    before: &[Outcome],
    (axis, cuts): ([f64; 2], &[f64]),
    sep: f64,
) -> Vec<BoxObstacle> {
    let mut out = Vec::new();
    for (j, o) in before.iter().enumerate() {
        for (c, cl) in o.plan.clusters.iter().enumerate() {
            let name = format!("robot {}'s base pose {c}", ids[j]);
            out.extend(footprint_area(name, &robots[j], &cl.base, sep));
        }
    }
    if let (Some(&cut), Some(b)) = (cuts.get(k), robots[k].base.as_ref()) {
        let f = &b.footprint;
        let half_width = 0.5 * (f.x_m[1] - f.x_m[0]).min(f.y_m[1] - f.y_m[0]);
        out.push(half_plane(format!("robot {}'s side", ids[k]), axis, cut + sep - half_width));
    }
    out
}

/// Robot `k`'s task: its share of the targets, the scene with its keep-out areas.
fn sub_task(task: &Task, share: &[usize], keep_out: Vec<BoxObstacle>) -> Task {
    let mut scene = task.scene.clone();
    scene.keep_out.extend(keep_out);
    Task { name: task.name.clone(), targets: share.iter().map(|&i| task.targets[i].clone()).collect(), scene }
}

/// Plans `robots` (their homes as given) on `task`: see the module doc.
pub fn plan(
    robots: &[Robot],
    task: &Task,
    config: &PlanConfig,
    params: &FleetParams,
    progress: Progress,
) -> Result<FleetOutcome> {
    let t0 = Instant::now();
    let n = robots.len();
    let most = task.targets.len().min(MAX_ROBOTS);
    if n == 0 || n > most {
        return Err(Error::param(
            "robots",
            format!(
                "a fleet needs 1 to {most} robots (at most {MAX_ROBOTS}, one target each at least), got {n}"
            ),
        ));
    }
    if let Some(r) = robots.iter().find(|r| r.base.is_none()) {
        return Err(Error::param(
            "robots",
            format!("robot `{}` has no mobile base: a fleet shares floor", r.name),
        ));
    }
    let axis = principal_axis(task);
    // Where one robot would stand for each target: its cluster's base pose in a one-robot plan.
    let mut stands: Vec<Option<[f64; 2]>> = vec![None; task.targets.len()];
    if n > 1 {
        let alone = PlanConfig { stage: Stage::Cluster, allow_unreachable: true, ..config.clone() };
        let one = plan::run(&robots[0], task, &alone, &CoverPlacement, progress)
            .map_err(|e| Error::param("robots", format!("the one-robot clusters the shares follow: {e}")))?;
        for c in &one.plan.clusters {
            for &t in &c.targets {
                stands[t] = Some([c.base.x, c.base.y]);
            }
        }
    }
    let (share, cuts) = shares(task, n, axis, &stands);
    // Share s goes to robot by_share[s]: the nearest homes, all told (they do not cross).
    let by_share = assign_homes(task, robots, &share, &stands);
    let in_share_order: Vec<Robot> = by_share.iter().map(|&k| robots[k].clone()).collect();
    let sep = params.separation.footprint_m;
    let planned =
        plan_shares((&in_share_order, &by_share), task, config, (share, (axis, &cuts)), (sep, progress));
    let (share, outcomes, tasks, passes) =
        planned.map_err(|(s, e)| {
            let why = if s == 0 {
                String::new()
            } else {
                format!(" (planned after {s} robot(s) whose base poses it keeps {sep} m clear of: fewer robots may fit)")
            };
            Error::param("robots", format!("robot {} of {n}: {e}{why}", by_share[s]))
        })?;
    // Back in the robots' own order.
    let mut slots: Vec<Option<(Vec<usize>, Outcome, Task)>> = (0..n).map(|_| None).collect();
    for (s, ((sh, o), t)) in share.into_iter().zip(outcomes).zip(tasks).enumerate() {
        slots[by_share[s]] = Some((sh, o, t));
    }
    let (mut share, mut outcomes, mut tasks) = (Vec::new(), Vec::new(), Vec::new());
    for (sh, o, t) in slots.into_iter().flatten() {
        share.push(sh);
        outcomes.push(o);
        tasks.push(t);
    }
    let unreachable = unreachable_of(task, &share, &outcomes);
    if !config.allow_unreachable && !unreachable.is_empty() {
        return Err(Error::UnreachableTargets {
            total: task.targets.len(),
            targets: unreachable,
            robot_hint: Some(format!(
                "a fleet of {n}: each robot stands {sep} m from the base poses of the robots planned before it and, but the last, on its side of its share's cut"
            )),
        });
    }
    let clocked = if config.stage >= Stage::Motion {
        Some(on_one_clock(robots, task, config, params, &outcomes)?)
    } else {
        None
    };
    let planning_s = t0.elapsed().as_secs_f64();
    Ok(assemble(task, (share, outcomes, tasks), unreachable, clocked, (passes, planning_s)))
}

/// Which robot takes each share: the assignment (Kuhn–Munkres) of least total distance, mm,
/// from a robot's home to the middle of where one robot stands for the share's targets
/// (`stands`, else the targets themselves).
fn assign_homes(
    task: &Task,
    robots: &[Robot],
    share: &[Vec<usize>],
    stands: &[Option<[f64; 2]>],
) -> Vec<usize> {
    let n = robots.len();
    let middle = |sh: &[usize]| {
        let m = sh.len().max(1) as f64;
        sh.iter().fold([0.0, 0.0], |acc, &t| {
            let p = stands[t].unwrap_or([task.targets[t].position.x, task.targets[t].position.y]);
            [acc[0] + p[0] / m, acc[1] + p[1] / m]
        })
    };
    let mut cost = Vec::with_capacity(n * n);
    for sh in share {
        let c = middle(sh);
        for r in robots {
            let h = r.home.base;
            cost.push(((h.x - c[0]).hypot(h.y - c[1]) * 1e3).round() as i64);
        }
    }
    match pathfinding::matrix::Matrix::from_vec(n, n, cost) {
        Ok(m) => pathfinding::kuhn_munkres::kuhn_munkres_min(&m).1,
        Err(_) => (0..n).collect(),
    }
}

/// The robots' plans in share order (robot `s` takes share `s`, planned after those before it;
/// `ids` their numbers in the fleet):
/// the shares as planned, the plans, their tasks and the passes; or the share whose robot could
/// not be planned and why.
#[allow(clippy::type_complexity)]
fn plan_shares(
    (robots, ids): (&[Robot], &[usize]),
    task: &Task,
    config: &PlanConfig,
    (mut share, (axis, cuts)): (Vec<Vec<usize>>, ([f64; 2], &[f64])),
    (sep, progress): (f64, Progress),
) -> std::result::Result<(Vec<Vec<usize>>, Vec<Outcome>, Vec<Task>, usize), (usize, Error)> {
    let n = robots.len();
    let sub_config = PlanConfig { allow_unreachable: true, ..config.clone() };
    let mut refused = vec![0u64; task.targets.len()];
    let (mut outcomes, mut tasks): (Vec<Outcome>, Vec<Task>) = (Vec::new(), Vec::new());
    let mut from = 0;
    let mut passes = 0;
    while passes < MAX_PASSES {
        passes += 1;
        outcomes.truncate(from);
        tasks.truncate(from);
        for k in from..n {
            // On its side of its cut; where that leaves it nowhere to plan from, anywhere.
            let mut planned = Err(Error::param("robots", "not planned"));
            for side in [true, false].into_iter().take(if k + 1 < n { 2 } else { 1 }) {
                let cut = if side { cuts } else { &[] };
                let mut sub =
                    sub_task(task, &share[k], keep_outs(k, (robots, ids), &outcomes, (axis, cut), sep));
                // A robot before it with nothing to do stays at home all along: an obstacle.
                for (j, _) in outcomes.iter().enumerate().filter(|(_, o)| o.plan.clusters.is_empty()) {
                    let name = format!("robot {}'s home", ids[j]);
                    let home = footprint_area(name, &robots[j], &robots[j].home.base, sep);
                    sub.scene.obstacles.extend(home);
                }
                match plan::run(&robots[k], &sub, &sub_config, &CoverPlacement, progress) {
                    Ok(o) => {
                        planned = Ok((o, sub));
                        break;
                    }
                    Err(e) if side => planned = Err(e),
                    Err(_) => {}
                }
            }
            let (o, sub) = planned.map_err(|e| (k, e))?;
            outcomes.push(o);
            tasks.push(sub);
        }
        let moves = hand_overs(&share, &outcomes, &mut refused);
        if moves.is_empty() || passes == MAX_PASSES {
            break;
        }
        from = apply(&mut share, moves);
    }
    Ok((share, outcomes, tasks, passes))
}

/// Where each robot's unreachable targets go: `(target, from, to)`, to the nearest robot that
/// has not refused it yet (`refused`: a bit per robot, updated here).
fn hand_overs(share: &[Vec<usize>], outcomes: &[Outcome], refused: &mut [u64]) -> Vec<(usize, usize, usize)> {
    let n = share.len();
    let mut moves = Vec::new();
    for (k, o) in outcomes.iter().enumerate() {
        for &local in &o.plan.unreachable {
            let t = share[k][local];
            refused[t] |= 1 << k;
            let nearest = (1..n).flat_map(|d| [k.checked_sub(d), Some(k + d)]).flatten();
            if let Some(to) = nearest.filter(|&j| j < n).find(|&j| refused[t] & (1 << j) == 0) {
                moves.push((t, k, to));
            }
        }
    }
    moves
}

/// `moves` (not empty) applied to the shares; the first robot whose share changed.
fn apply(share: &mut [Vec<usize>], moves: Vec<(usize, usize, usize)>) -> usize {
    let first = moves.iter().map(|&(_, k, to)| k.min(to)).min().unwrap_or(0);
    for (t, k, to) in moves {
        share[k].retain(|&x| x != t);
        share[to].push(t);
        share[to].sort_unstable();
    }
    first
}

/// The targets left unreachable, by task index, with the reason their last robot gave.
fn unreachable_of(task: &Task, share: &[Vec<usize>], outcomes: &[Outcome]) -> Vec<UnreachableTarget> {
    let mut out: Vec<UnreachableTarget> = Vec::new();
    for (k, o) in outcomes.iter().enumerate() {
        for &local in &o.plan.unreachable {
            let t = share[k][local];
            let why = o.plan.unreachable_reasons.iter().find(|u| u.target == local).map(|u| u.why.clone());
            out.push(UnreachableTarget {
                target: t,
                name: task.targets[t].name.clone(),
                why: why.unwrap_or(Unreachable::NoFloorPoint),
            });
        }
    }
    out.sort_by_key(|u| u.target);
    out
}

/// The trajectories on one clock with their waits, and the smallest distances met.
struct Clocked {
    trajectories: Vec<Vec<Sample>>,
    waits: Vec<Wait>,
    footprint_m: f64,
    body_m: f64,
}

/// The waits resolved ([`resolve_waits`]), then the result checked ([`separation`]).
fn on_one_clock(
    robots: &[Robot],
    task: &Task,
    config: &PlanConfig,
    params: &FleetParams,
    outcomes: &[Outcome],
) -> Result<Clocked> {
    let models: Vec<CollisionModel> = robots
        .iter()
        .map(|r| CollisionModel::new(r, &task.scene, config.collision))
        .collect::<Result<_>>()?;
    let trajectories: Vec<Vec<Sample>> =
        outcomes.iter().map(|o| o.plan.trajectory.clone().unwrap_or_default()).collect();
    let n = robots.len();
    let pair: Vec<(&Robot, &CollisionModel)> = robots.iter().zip(&models).collect();
    let (trajectories, waits) = resolve_waits(&pair, &trajectories, &params.separation)?;
    let members: Vec<Member> =
        (0..n).map(|k| Member { robot: &robots[k], model: &models[k], samples: &trajectories[k] }).collect();
    let s = separation(&members, &params.separation);
    if let Some(c) = s.conflict {
        return Err(Error::param(
            "robots",
            format!(
                "the fleet's check finds robots {} and {} within the separation at t = {:.2} s",
                c.robots[0], c.robots[1], c.t
            ),
        ));
    }
    Ok(Clocked { trajectories, waits, footprint_m: s.footprint_m, body_m: s.body_m })
}

/// The plan file and each robot's outcome with its waits.
fn assemble(
    task: &Task,
    (share, mut outcomes, tasks): (Vec<Vec<usize>>, Vec<Outcome>, Vec<Task>),
    unreachable: Vec<UnreachableTarget>,
    mut clocked: Option<Clocked>,
    (passes, planning_s): (usize, f64),
) -> FleetOutcome {
    let n = outcomes.len();
    debug_assert!(
        (0..n).all(|k| outcomes[k].plan.targets.len() == share[k].len()),
        "shares planned as they are"
    );
    let mut entries = Vec::with_capacity(n);
    for (k, o) in outcomes.iter_mut().enumerate() {
        let waits: Vec<Wait> = clocked
            .as_ref()
            .map(|c| c.waits.iter().filter(|w| w.robot == k).cloned().collect())
            .unwrap_or_default();
        if let Some(c) = clocked.as_mut() {
            let samples = std::mem::take(&mut c.trajectories[k]);
            shift_timeline(&mut o.timeline, &waits);
            if let Some(m) = o.plan.metrics.motion.as_mut() {
                m.motion_time_s = samples.last().map_or(0.0, |s| s.t);
            }
            o.plan.trajectory = Some(samples);
        }
        entries.push(FleetEntry { task_targets: share[k].clone(), waits, plan: o.plan.clone() });
    }
    let clock = clocked.as_ref().map(|c| (c.footprint_m, c.body_m));
    let metrics = FleetMetrics::of(&entries, clock, passes);
    let plan = FleetPlan::new(task, unreachable.iter().map(|u| u.target).collect(), entries, metrics);
    FleetOutcome { plan, outcomes, tasks, planning_s }
}

/// `timeline` with `waits` (of one robot, in the order they were made) put in: what starts at or
/// after a wait starts that much later, and what spans it lasts that much longer.
fn shift_timeline(timeline: &mut [Phase], waits: &[Wait]) {
    for w in waits {
        for p in timeline.iter_mut() {
            if p.start_s >= w.at_s - 1e-12 {
                p.start_s += w.wait_s;
            }
            if p.end_s > w.at_s + 1e-12 {
                p.end_s += w.wait_s;
            }
        }
    }
}
