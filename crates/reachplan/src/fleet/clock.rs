//! Several mobile manipulators on one clock: how close they come to each other, and the timed
//! waits that keep them apart (the verifier a fleet's plan is checked with, #39).
//!
//! - **Input**: one [`Member`] per robot — its robot, its collision model and its trajectory's
//!   samples, their times on the shared clock — and [`SeparationParams`].
//! - **Output**: [`separation`]: the smallest distance met between two robots' footprints and
//!   between their bodies, and the first moment either is below its bound ([`Conflict`]);
//!   [`resolve_waits`]: the trajectories with timed waits ([`SamplePhase::Wait`]) at moments
//!   the robots are at rest, so that no two come nearer than the bounds, or an error naming the
//!   moves that still meet.
//! - **What is measured**: footprints: the distance between the two rectangles on the floor
//!   ([`Footprint`](crate::robot::Footprint) at the base pose); bodies: every shape of one
//!   robot's arm and tool, as the capsule enclosing it
//!   ([`CollisionModel::world_capsules`]), against every such capsule and the base box of the
//!   other (so a distance is never more than the shapes' own). Robots whose bounding boxes are
//!   more than [`BODY_EXACT_WITHIN_M`] apart are not measured shape by shape: the boxes' gap
//!   stands for the distance (a lower bound). A robot stands at its first sample before it and
//!   at its last after it (parked).
//! - **Clock**: every robot's state on a grid of `step_s` (base and joints interpolated
//!   linearly between samples, the yaw the short way round, as a controller replays them).
//!   Between two grid times the distance is held to `(d₀ + d₁ − Δ) / 2`, where `Δ` is the sum
//!   of the two robots' largest displacement of a capsule end or footprint corner over the
//!   step: a point moving at most `Δ` in all closes a gap by at most that, from either end.
//! - **Waits**: the robots in an order of priority; each waits for those before it in the
//!   order (their trajectories, with their own waits, fixed) and never for those after. At the
//!   first conflict with one before it, the robot waits at its latest rest (arm still, base
//!   still) before that moment where, frozen, it is clear of them at the conflict's time: the
//!   fewest [`WAIT_QUANTUM_S`] after which that rest no longer answers the first conflict
//!   (doubling, then halving), taken from its waits after that rest where it has them (it
//!   still leaves those rests when it did, so what was clear after them stays clear). The
//!   clock is then read again from that rest. Two orders are tried, the later robots first
//!   (robot N − 1 never waits), then robot 0 first; the plan of the shorter makespan is kept
//!   (the first at a tie; the second order gives up once it cannot be shorter). A conflict no
//!   rest clears in either order (or after a robot has waited as long as those before it
//!   take) is an error naming both robots' moves.
//! - **Complexity**: per grid time, one forward kinematics per robot and, for two robots within
//!   [`BODY_EXACT_WITHIN_M`], a distance per two capsules of different robots and one per
//!   capsule and the other's base box.

use std::collections::BTreeMap;

use glam::DVec3;
use parry3d_f64::math::Pose;
use parry3d_f64::query;
use parry3d_f64::shape::{Capsule, Cuboid};

use crate::error::{Error, Result};
use crate::motion::collision::{CollisionModel, segment_distance};
use crate::motion::trajectory::{Sample, SamplePhase};
use crate::robot::{BasePose, Joints, Robot, wrap_angle};

/// One wait is this long, s; waits grow by it until a conflict clears.
pub const WAIT_QUANTUM_S: f64 = 0.25;

/// The most conflicts [`resolve_waits`] answers per robot and order, each with one wait.
pub const MAX_WAITS: usize = 4000;

/// One robot on the shared clock.
#[derive(Debug, Clone, Copy)]
pub struct Member<'a> {
    /// The robot (its footprint).
    pub robot: &'a Robot,
    /// Its collision model (its shapes).
    pub model: &'a CollisionModel,
    /// Its trajectory, times on the shared clock.
    pub samples: &'a [Sample],
}

/// The bounds robots keep from each other.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeparationParams {
    /// Between two footprints, m.
    pub footprint_m: f64,
    /// Between two robots' bodies (arm, tool, base box), m.
    pub body_m: f64,
    /// The grid of the shared clock, s.
    pub step_s: f64,
}

impl Default for SeparationParams {
    fn default() -> Self {
        SeparationParams { footprint_m: 0.3, body_m: 0.01, step_s: 0.02 }
    }
}

/// What came too near.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Between {
    /// The two footprints.
    Footprints,
    /// The two robots' bodies.
    Bodies,
}

/// The first moment two robots are nearer than a bound.
#[derive(Debug, Clone, PartialEq)]
pub struct Conflict {
    /// The two robots (the earlier first).
    pub robots: [usize; 2],
    /// Time on the shared clock, s.
    pub t: f64,
    /// What came near.
    pub between: Between,
    /// The distance held there, m: 0 when overlapping at a grid time, below 0 where only the
    /// bound between grid times is below the separation (they may overlap between them).
    pub distance_m: f64,
    /// What each robot was doing (its sample's phase and visit).
    pub doing: [(SamplePhase, Option<usize>); 2],
}

/// The smallest distances met on the shared clock.
#[derive(Debug, Clone, PartialEq)]
pub struct Separation {
    /// Between two footprints, m (infinite for one robot; below 0 as [`Conflict::distance_m`]).
    pub footprint_m: f64,
    /// Between two robots' bodies, m (as `footprint_m`).
    pub body_m: f64,
    /// The first conflict, if any.
    pub conflict: Option<Conflict>,
}

/// A robot's state at one time: capsules, base box, footprint corners, the box around its
/// body, the sample it is in.
struct State {
    capsules: Vec<(DVec3, DVec3, f64)>,
    base_box: Option<(crate::robot::Iso3, DVec3)>,
    corners: Option<[[f64; 2]; 4]>,
    bounds: (DVec3, DVec3),
    doing: (SamplePhase, Option<usize>),
}

/// The sample state at `t`: base and joints interpolated between the samples around it.
pub fn state_at(samples: &[Sample], t: f64) -> Option<(BasePose, Joints, usize)> {
    let first = samples.first()?;
    let last = samples.last()?;
    if t <= first.t {
        return Some((first.base.into(), first.joints, 0));
    }
    if t >= last.t {
        return Some((last.base.into(), last.joints, samples.len() - 1));
    }
    let i = samples.partition_point(|s| s.t <= t) - 1;
    let (a, b) = (&samples[i], &samples[i + 1]);
    let s = if b.t > a.t { (t - a.t) / (b.t - a.t) } else { 0.0 };
    // The yaw the short way round (a trajectory's yaw is wrapped to (−π, π]).
    let step = |k: usize| if k == 2 { wrap_angle(b.base[2] - a.base[2]) } else { b.base[k] - a.base[k] };
    let base: [f64; 3] = std::array::from_fn(|k| a.base[k] + s * step(k));
    let joints = Joints::from_fn(a.joints.len(), |k| a.joints[k] + s * (b.joints[k] - a.joints[k]));
    Some((base.into(), joints, i))
}

fn state(m: &Member, t: f64) -> Option<State> {
    let (base, q, i) = state_at(m.samples, t)?;
    let capsules = m.model.world_capsules(&base, &q);
    let base_box = m.model.base_box_at(&base);
    let corners = m.robot.base.as_ref().map(|b| b.footprint.corners(&base));
    let s = &m.samples[i];
    let bounds = bounds(&capsules, base_box.as_ref());
    Some(State { capsules, base_box, corners, bounds, doing: (s.phase, s.visit) })
}

/// The largest displacement of a capsule end or footprint corner between two states.
fn displacement(a: &State, b: &State) -> f64 {
    let ends =
        a.capsules.iter().zip(&b.capsules).map(|(p, q)| (p.0 - q.0).length().max((p.1 - q.1).length()));
    let corners = a
        .corners
        .iter()
        .zip(&b.corners)
        .flat_map(|(p, q)| p.iter().zip(q).map(|(u, v)| (u[0] - v[0]).hypot(u[1] - v[1])));
    let boxes = a.base_box.iter().zip(&b.base_box).map(|(p, q)| {
        // A box corner moves at most its centre's move plus its turn times its half diagonal.
        let turn = p.0.rotation.angle_between(q.0.rotation);
        (p.0.translation - q.0.translation).length() + turn * p.1.length()
    });
    ends.chain(corners).chain(boxes).fold(0.0, f64::max)
}

/// The distance between two footprints, counter-clockwise rectangles (0 when they overlap: no
/// edge of either has the other wholly outside it).
fn footprint_distance(a: &[[f64; 2]; 4], b: &[[f64; 2]; 4]) -> f64 {
    let outside = |p: &[[f64; 2]; 4], q: &[[f64; 2]; 4]| {
        (0..4).any(|i| {
            let (u, v) = (p[i], p[(i + 1) % 4]);
            q.iter().all(|w| (v[0] - u[0]) * (w[1] - u[1]) - (v[1] - u[1]) * (w[0] - u[0]) < 0.0)
        })
    };
    if !outside(a, b) && !outside(b, a) {
        return 0.0;
    }
    let to_edge = |w: [f64; 2], u: [f64; 2], v: [f64; 2]| {
        let (dx, dy) = (v[0] - u[0], v[1] - u[1]);
        let s = (((w[0] - u[0]) * dx + (w[1] - u[1]) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
        (w[0] - u[0] - s * dx).hypot(w[1] - u[1] - s * dy)
    };
    let mut d = f64::INFINITY;
    for (p, q) in [(a, b), (b, a)] {
        for &w in p {
            for i in 0..4 {
                d = d.min(to_edge(w, q[i], q[(i + 1) % 4]));
            }
        }
    }
    d
}

/// The distance between two robots' bodies (at most `cap`).
fn body_distance(a: &State, b: &State, cap: f64) -> f64 {
    let mut d = cap;
    for p in &a.capsules {
        for q in &b.capsules {
            d = d.min(segment_distance(p.0, p.1, q.0, q.1) - p.2 - q.2);
        }
    }
    let capsule_box = |c: &(DVec3, DVec3, f64), bx: &(crate::robot::Iso3, DVec3)| {
        let mid = 0.5 * (c.0 + c.1);
        let half = 0.5 * (c.1 - c.0);
        let len = half.length();
        let rot = if len > 0.0 {
            glam::DQuat::from_rotation_arc(DVec3::Y, half / len)
        } else {
            glam::DQuat::IDENTITY
        };
        let cap_pose = Pose::from_parts(mid, rot);
        let box_pose = Pose::from_parts(bx.0.translation, bx.0.rotation);
        query::distance(&cap_pose, &Capsule::new_y(len, c.2), &box_pose, &Cuboid::new(bx.1)).unwrap_or(0.0)
    };
    for (s, o) in [(a, b), (b, a)] {
        if let Some(bx) = &o.base_box {
            for c in &s.capsules {
                d = d.min(capsule_box(c, bx));
            }
        }
    }
    d.max(0.0)
}

/// Far enough not to matter, m.
const FAR_M: f64 = 1e3;

/// Bodies whose bounding boxes are farther apart than this are not measured shape by shape:
/// the boxes' gap stands for their distance (never more than it), m.
pub const BODY_EXACT_WITHIN_M: f64 = 0.5;

/// The box around capsules and a base box.
fn bounds(
    capsules: &[(DVec3, DVec3, f64)],
    base_box: Option<&(crate::robot::Iso3, DVec3)>,
) -> (DVec3, DVec3) {
    let mut lo = DVec3::splat(f64::INFINITY);
    let mut hi = DVec3::splat(f64::NEG_INFINITY);
    for c in capsules {
        lo = lo.min(c.0.min(c.1) - DVec3::splat(c.2));
        hi = hi.max(c.0.max(c.1) + DVec3::splat(c.2));
    }
    if let Some((iso, h)) = base_box {
        let r = DVec3::splat(h.length());
        lo = lo.min(iso.translation - r);
        hi = hi.max(iso.translation + r);
    }
    (lo, hi)
}

/// The gap between two boxes (0 when they overlap).
fn box_gap(a: (DVec3, DVec3), b: (DVec3, DVec3)) -> f64 {
    (b.0 - a.1).max(a.0 - b.1).max(DVec3::ZERO).length()
}

/// Two robots' distances at a grid time: footprints, bodies (a lower bound past
/// [`BODY_EXACT_WITHIN_M`]).
fn distances(a: &State, b: &State) -> (f64, f64) {
    let fd = match (&a.corners, &b.corners) {
        (Some(p), Some(q)) => footprint_distance(p, q),
        _ => FAR_M,
    };
    let gap = box_gap(a.bounds, b.bounds);
    let bd = if gap > BODY_EXACT_WITHIN_M { gap } else { body_distance(a, b, FAR_M) };
    (fd, bd)
}

/// The separation of the robot pairs `pairs` (`(j, k)`, `j < k`) over `[from, until]` (clipped
/// to the last robot's end), every robot's state computed once per grid time; with `first`, it
/// stops at the first conflict (the minima then cover the time up to it).
fn scan(
    members: &[Member],
    pairs: &[(usize, usize)],
    params: &SeparationParams,
    (from, until): (f64, f64),
    first: bool,
) -> Separation {
    let end = members.iter().filter_map(|m| m.samples.last()).map(|s| s.t).fold(0.0, f64::max).min(until);
    let steps = ((end - from).max(0.0) / params.step_s).ceil() as usize + 1;
    let mut out = Separation { footprint_m: f64::INFINITY, body_m: f64::INFINITY, conflict: None };
    let used: Vec<bool> = (0..members.len()).map(|r| pairs.iter().any(|&(j, k)| j == r || k == r)).collect();
    // The grid time before: every robot's state, every pair's (footprint, body) distances.
    let mut prev: Option<Grid> = None;
    for s in 0..steps {
        let t = (from + s as f64 * params.step_s).min(end);
        let now: Vec<Option<State>> =
            members.iter().zip(&used).map(|(m, &u)| if u { state(m, t) } else { None }).collect();
        // Each robot's largest move since the grid time before, once per robot.
        let moved: Vec<Option<f64>> = match &prev {
            Some((states, _)) => {
                states.iter().zip(&now).map(|(p, n)| Some(displacement(p.as_ref()?, n.as_ref()?))).collect()
            }
            None => vec![None; now.len()],
        };
        let mut dist = Vec::with_capacity(pairs.len());
        for (slot, &(j, k)) in pairs.iter().enumerate() {
            let (Some(a), Some(b)) = (&now[j], &now[k]) else {
                dist.push((FAR_M, FAR_M));
                continue;
            };
            let (fd, bd) = distances(a, b);
            dist.push((fd, bd));
            // Between this grid time and the one before.
            let (fh, bh) = match (&prev, moved[j], moved[k]) {
                (Some((_, d)), Some(mj), Some(mk)) => {
                    let (delta, (pf, pbd)) = (mj + mk, d[slot]);
                    (((pf + fd - delta) / 2.0).min(fd), ((pbd + bd - delta) / 2.0).min(bd))
                }
                _ => (fd, bd),
            };
            out.footprint_m = out.footprint_m.min(fh);
            out.body_m = out.body_m.min(bh);
            if out.conflict.is_none() {
                let between = if fh < params.footprint_m {
                    Some((Between::Footprints, fh))
                } else if bh < params.body_m {
                    Some((Between::Bodies, bh))
                } else {
                    None
                };
                if let Some((between, distance_m)) = between {
                    let doing = [a.doing, b.doing];
                    out.conflict = Some(Conflict { robots: [j, k], t, between, distance_m, doing });
                }
            }
        }
        if (first && out.conflict.is_some()) || t >= end {
            break;
        }
        prev = Some((now, dist));
    }
    out
}

/// The robots' states at one grid time and each pair's distances (footprints, bodies).
type Grid = (Vec<Option<State>>, Vec<(f64, f64)>);

/// Every pair of `n` robots, the earlier first.
fn all_pairs(n: usize) -> Vec<(usize, usize)> {
    (0..n).flat_map(|k| (0..k).map(move |j| (j, k))).collect()
}

/// The smallest distances between every two robots on the shared clock, and the first conflict
/// (the earliest robot pair first where two come at one time).
pub fn separation(members: &[Member], params: &SeparationParams) -> Separation {
    scan(members, &all_pairs(members.len()), params, (0.0, f64::INFINITY), false)
}

/// Whether sample `i` is at rest — the arm's joints still and the base where a neighbour has
/// it — and outside a drilling cycle (a cycle's first or last sample counts as outside).
fn at_rest(samples: &[Sample], i: usize) -> bool {
    let s = &samples[i];
    let still = |k: Option<usize>| k.and_then(|k| samples.get(k)).is_some_and(|o| o.base == s.base);
    let visit = |k: Option<usize>| k.and_then(|k| samples.get(k)).and_then(|o| o.visit);
    let outside = s.visit.is_none() || visit(i.checked_sub(1)) != s.visit || visit(Some(i + 1)) != s.visit;
    outside
        && s.velocities.iter().all(|v| v.abs() < 1e-9)
        && (i == 0 || i + 1 == samples.len() || still(i.checked_sub(1)) || still(Some(i + 1)))
}

/// `samples` with a wait of `wait_s` at sample `i`: a copy of it (phase [`SamplePhase::Wait`],
/// no visit) held for `wait_s` before it, or after it where it ends a drilling cycle (so the
/// cycle's samples stay together), and every later sample that much later.
pub fn with_wait(samples: &[Sample], i: usize, wait_s: f64) -> Vec<Sample> {
    with_waits(samples, &BTreeMap::from([(i, wait_s)])).0
}

/// A wait inserted by [`resolve_waits`].
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Wait {
    /// The robot.
    pub robot: usize,
    /// When it starts, s (on the shared clock, with the waits before it).
    pub at_s: f64,
    /// How long, s.
    pub wait_s: f64,
}

/// The trajectories with waits so that no two robots come nearer than the bounds (see the
/// module doc), and the waits; an error naming the conflict no wait clears.
pub fn resolve_waits(
    robots: &[(&Robot, &CollisionModel)],
    trajectories: &[Vec<Sample>],
    params: &SeparationParams,
) -> Result<(Vec<Vec<Sample>>, Vec<Wait>)> {
    let n = trajectories.len();
    let orders: Vec<Vec<usize>> = vec![(0..n).rev().collect(), (0..n).collect()];
    let mut best: Option<(f64, Waited)> = None;
    let mut error = None;
    for order in orders.iter().take(if n < 2 { 1 } else { 2 }) {
        let bound = best.as_ref().map_or(f64::INFINITY, |b| b.0);
        match waits_in_order(robots, trajectories, params, order, bound) {
            Ok(Some(w)) => best = Some((makespan(&w.0), w)),
            Ok(None) => {}
            Err(e) => {
                error.get_or_insert(e);
            }
        }
    }
    match (best, error) {
        (Some((_, w)), _) => Ok(w),
        (None, Some(e)) => Err(e),
        (None, None) => Ok((trajectories.to_vec(), Vec::new())),
    }
}

/// The trajectories with their waits, and the waits.
type Waited = (Vec<Vec<Sample>>, Vec<Wait>);

/// The last robot's finish, s.
fn makespan(out: &[Vec<Sample>]) -> f64 {
    out.iter().filter_map(|s| s.last()).map(|s| s.t).fold(0.0, f64::max)
}

/// [`resolve_waits`] with the robots in `order`: each waits for those before it in the order,
/// their trajectories fixed, and never for those after.
fn waits_in_order(
    robots: &[(&Robot, &CollisionModel)],
    trajectories: &[Vec<Sample>],
    params: &SeparationParams,
    order: &[usize],
    bound: f64,
) -> Result<Option<Waited>> {
    let mut out: Vec<Vec<Sample>> = trajectories.to_vec();
    let mut waits: Vec<Wait> = Vec::new();
    if makespan(&out) >= bound {
        return Ok(None);
    }
    for (slot, &k) in order.iter().enumerate().skip(1) {
        let pairs: Vec<(usize, usize)> = order[..slot].iter().map(|&j| (j.min(k), j.max(k))).collect();
        let Some(at) = waits_of(robots, &mut out, (k, &trajectories[k]), &pairs, (params, bound))? else {
            return Ok(None);
        };
        // A wait starts at its sample's time plus the waits before it.
        let mut before = 0.0;
        for (&i, &wait_s) in &at {
            waits.push(Wait { robot: k, at_s: trajectories[k][i].t + before, wait_s });
            before += wait_s;
        }
    }
    waits.sort_by(|a, b| a.robot.cmp(&b.robot).then(a.at_s.total_cmp(&b.at_s)));
    Ok(Some((out, waits)))
}

/// Robot `k`'s waits (seconds at its own samples, `own` its trajectory without them) against
/// the robots of `pairs`, their trajectories in `out` fixed; `out[k]` left with them. At each
/// conflict, the latest rest that clears it ([`rest_that_clears`]) waits the fewest quanta
/// after which that rest no longer answers the first conflict (found by doubling, then
/// halving), taken from the waits after it where it has them (the robot leaves those rests
/// when it did, so what was clear after them stays clear).
fn waits_of(
    robots: &[(&Robot, &CollisionModel)],
    out: &mut [Vec<Sample>],
    (k, own): (usize, &[Sample]),
    pairs: &[(usize, usize)],
    (params, bound): (&SeparationParams, f64),
) -> Result<Option<BTreeMap<usize, f64>>> {
    let horizon = pairs.iter().map(|&(a, b)| if a == k { b } else { a });
    let horizon = horizon.filter_map(|j| out[j].last()).map(|s| s.t).fold(0.0, f64::max);
    let most = (horizon / WAIT_QUANTUM_S).ceil() as u32;
    let seconds = |at: &BTreeMap<usize, u32>| -> BTreeMap<usize, f64> {
        at.iter().map(|(&i, &q)| (i, f64::from(q) * WAIT_QUANTUM_S)).collect()
    };
    // Quanta at each of robot k's own samples.
    let mut at: BTreeMap<usize, u32> = BTreeMap::new();
    let mut from = 0.0;
    // The first conflict with robot k as `at` has it, and the rest (own index) that clears it.
    let first = |out: &mut [Vec<Sample>], at: &BTreeMap<usize, u32>, from: f64| {
        let (samples, held) = with_waits(own, &seconds(at));
        out[k] = samples;
        let c = scan(&members_of(robots, out), pairs, params, (from, f64::INFINITY), true).conflict?;
        let i = rest_that_clears(robots, out, k, pairs, &c, params);
        Some((c, i.map(|i| (i, held[i]))))
    };
    for _ in 0..MAX_WAITS {
        let Some((c, rest)) = first(out, &at, from) else { return Ok(Some(seconds(&at))) };
        let waited = at.values().sum::<u32>();
        let Some((i, rest)) = rest.filter(|_| waited <= most) else {
            return Err(unresolved(&c));
        };
        // No better than a plan already found: given up.
        if own.last().map_or(0.0, |s| s.t) + f64::from(waited) * WAIT_QUANTUM_S >= bound {
            return Ok(None);
        }
        // Nothing before this rest changes.
        from = out[k][i].t;
        let with = |extra: u32| {
            let mut trial = at.clone();
            *trial.entry(rest).or_insert(0) += extra;
            let mut left = extra;
            for (_, q) in trial.range_mut(rest + 1..) {
                let d = left.min(*q);
                (*q, left) = (*q - d, left - d);
                if left == 0 {
                    break;
                }
            }
            trial.retain(|_, q| *q > 0);
            trial
        };
        let mut again = |extra: u32| {
            first(out, &with(extra), from).is_some_and(|(_, r)| r.is_some_and(|(_, j)| j == rest))
        };
        let (mut lo, mut hi) = (0, 1);
        while again(hi) && hi < most {
            (lo, hi) = (hi, 2 * hi);
        }
        while hi - lo > 1 {
            let mid = (lo + hi) / 2;
            if again(mid) { lo = mid } else { hi = mid }
        }
        at = with(hi);
    }
    match first(out, &at, from) {
        Some((c, _)) => Err(unresolved(&c)),
        None => Ok(Some(seconds(&at))),
    }
}

/// `samples` with the waits `at` (seconds at a sample's index), each as [`with_wait`] puts it;
/// and for each sample of the result, the index of the sample it is or holds.
fn with_waits(samples: &[Sample], at: &BTreeMap<usize, f64>) -> (Vec<Sample>, Vec<usize>) {
    let mut out = Vec::with_capacity(samples.len() + at.len());
    let mut held = Vec::with_capacity(samples.len() + at.len());
    let mut shift = 0.0;
    for (i, s) in samples.iter().enumerate() {
        let Some(&wait_s) = at.get(&i) else {
            out.push(Sample { t: s.t + shift, ..s.clone() });
            held.push(i);
            continue;
        };
        let ends_cycle = s.visit.is_some() && samples.get(i + 1).and_then(|n| n.visit) != s.visit;
        let mut hold = s.clone();
        hold.phase = SamplePhase::Wait;
        hold.visit = None;
        hold.accelerations = Joints::zeros(hold.joints.len());
        if ends_cycle {
            out.push(Sample { t: s.t + shift, ..s.clone() });
            shift += wait_s;
            out.push(Sample { t: s.t + shift, ..hold });
        } else {
            out.push(Sample { t: s.t + shift, ..hold });
            shift += wait_s;
            out.push(Sample { t: s.t + shift, ..s.clone() });
        }
        held.extend([i, i]);
    }
    (out, held)
}

fn members_of<'a>(robots: &[(&'a Robot, &'a CollisionModel)], out: &'a [Vec<Sample>]) -> Vec<Member<'a>> {
    robots.iter().zip(out).map(|(&(robot, model), samples)| Member { robot, model, samples }).collect()
}

/// Robot `r`'s latest rest before conflict `c` where waiting does not hold it in the conflict:
/// frozen there, it is clear of the robots before it at the conflict's time and over the grid
/// step before it (the bound between grid times included).
fn rest_that_clears(
    robots: &[(&Robot, &CollisionModel)],
    out: &[Vec<Sample>],
    r: usize,
    pairs: &[(usize, usize)],
    c: &Conflict,
    params: &SeparationParams,
) -> Option<usize> {
    let samples = &out[r];
    let before = samples.partition_point(|s| s.t < c.t).min(samples.len());
    let mut members = members_of(robots, out);
    (0..before).rev().filter(|&i| at_rest(samples, i)).find(|&i| {
        members[r].samples = &samples[i..=i];
        let from = (c.t - params.step_s).max(samples[i].t);
        scan(&members, pairs, params, (from, c.t), true).conflict.is_none()
    })
}

fn unresolved(c: &Conflict) -> Error {
    let what = match c.between {
        Between::Footprints => "footprints",
        Between::Bodies => "bodies",
    };
    let doing = |(phase, visit): (SamplePhase, Option<usize>)| match visit {
        Some(v) => format!("{} of visit {v}", phase.name()),
        None => phase.name().to_string(),
    };
    Error::param(
        "robots",
        format!(
            "robots {} and {} meet at t = {:.2} s ({what} {:.3} m apart; robot {} in its {}, robot {} in its {}) and no wait of either at a rest before clears it",
            c.robots[0],
            c.robots[1],
            c.t,
            c.distance_m,
            c.robots[0],
            doing(c.doing[0]),
            c.robots[1],
            doing(c.doing[1]),
        ),
    )
}
