//! Several mobile manipulators on one clock: how close they come to each other, and the timed
//! waits that keep them apart (the verifier a fleet's plan is checked with, #39).
//!
//! - **Input**: one [`Member`] per robot — its robot, its collision model and its trajectory's
//!   samples, their times on the shared clock — and [`SeparationParams`].
//! - **Output**: [`separation`]: the smallest distance met between two robots' footprints and
//!   between their bodies, and the first moment either is below its bound ([`Conflict`]);
//!   [`resolve_waits`]: the later robots' trajectories with timed waits ([`SamplePhase::Wait`])
//!   at moments they are at rest, so that none comes nearer an earlier robot than the bounds, or
//!   an error naming the moves that still meet.
//! - **What is measured**: footprints: the distance between the two rectangles on the floor
//!   ([`Footprint`](crate::robot::Footprint) at the base pose); bodies: every shape of one
//!   robot's arm and tool, as the capsule enclosing it
//!   ([`CollisionModel::world_capsules`]), against every such capsule and the base box of the
//!   other (so a distance is never more than the shapes' own). A robot stands at its first
//!   sample before it and at its last after it (parked).
//! - **Clock**: both robots' states on a grid of `step_s` (base and joints interpolated
//!   linearly between samples, the yaw the short way round, as a controller replays them). Between two grid times the
//!   distance is held to `(d₀ + d₁ − Δ) / 2`, where `Δ` is the sum of the two robots' largest
//!   displacement of a capsule end or footprint corner over the step: a point moving at most
//!   `Δ` in all closes a gap by at most that, from either end.
//! - **Waits**: robots are taken in order; robot `k` is checked against robots `0..k` as they
//!   stand (with their waits). At its first conflict it waits at its last rest (arm still, base
//!   still) before that moment, [`WAIT_QUANTUM_S`] at a time, and at an earlier rest where
//!   waiting at that one only holds it in the conflict; a conflict that no rest before it
//!   clears within the others' whole time is an error naming both robots' moves.
//! - **Complexity**: per grid time, one forward kinematics per robot, a distance per two
//!   capsules of different robots and one per capsule and the other's base box.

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

/// The most waits [`resolve_waits`] inserts for one robot.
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

/// A robot's state at one time: base pose, capsules, footprint corners, the sample it is in.
struct State {
    capsules: Vec<(DVec3, DVec3, f64)>,
    base_box: Option<(crate::robot::Iso3, DVec3)>,
    corners: Option<[[f64; 2]; 4]>,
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
    Some(State { capsules, base_box, corners, doing: (s.phase, s.visit) })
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

/// The separation of robot `k` from robots `others` over `[from, until]` (clipped to the last
/// robot's end).
fn separation_of(
    members: &[Member],
    k: usize,
    others: &[usize],
    params: &SeparationParams,
    (from, until): (f64, f64),
) -> Separation {
    let end = members.iter().filter_map(|m| m.samples.last()).map(|s| s.t).fold(0.0, f64::max).min(until);
    let steps = ((end - from).max(0.0) / params.step_s).ceil() as usize + 1;
    let mut out = Separation { footprint_m: f64::INFINITY, body_m: f64::INFINITY, conflict: None };
    let mut prev: Vec<Option<(State, f64, f64)>> = others.iter().map(|_| None).collect();
    let mut prev_k: Option<State> = None;
    for s in 0..steps {
        let t = (from + s as f64 * params.step_s).min(end);
        let Some(me) = state(&members[k], t) else { return out };
        let moved = prev_k.as_ref().map(|pk| displacement(pk, &me));
        for (slot, &j) in others.iter().enumerate() {
            let Some(other) = state(&members[j], t) else { continue };
            let fd = match (&me.corners, &other.corners) {
                (Some(a), Some(b)) => footprint_distance(a, b),
                _ => FAR_M,
            };
            let bd = body_distance(&me, &other, FAR_M);
            // Between this grid time and the one before.
            let (fh, bh) = match (&prev[slot], moved) {
                (Some((po, pf, pb)), Some(moved)) => {
                    let delta = moved + displacement(po, &other);
                    (((pf + fd - delta) / 2.0).min(fd), ((pb + bd - delta) / 2.0).min(bd))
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
                    let (robots, doing) = if j < k {
                        ([j, k], [other.doing, me.doing])
                    } else {
                        ([k, j], [me.doing, other.doing])
                    };
                    out.conflict = Some(Conflict { robots, t, between, distance_m, doing });
                }
            }
            prev[slot] = Some((other, fd, bd));
        }
        prev_k = Some(me);
        if t >= end {
            break;
        }
    }
    out
}

/// The smallest distances between every two robots on the shared clock, and the first conflict
/// (the earliest robot pair first where two come at one time).
pub fn separation(members: &[Member], params: &SeparationParams) -> Separation {
    let mut out = Separation { footprint_m: f64::INFINITY, body_m: f64::INFINITY, conflict: None };
    for k in 1..members.len() {
        let others: Vec<usize> = (0..k).collect();
        let s = separation_of(members, k, &others, params, (0.0, f64::INFINITY));
        out.footprint_m = out.footprint_m.min(s.footprint_m);
        out.body_m = out.body_m.min(s.body_m);
        out.conflict = match (out.conflict, s.conflict) {
            (Some(a), Some(b)) => Some(if b.t < a.t { b } else { a }),
            (a, b) => a.or(b),
        };
    }
    out
}

/// Whether sample `i` is at rest: the arm's joints still and the base where a neighbour has it.
fn at_rest(samples: &[Sample], i: usize) -> bool {
    let s = &samples[i];
    let still = |k: Option<usize>| k.and_then(|k| samples.get(k)).is_some_and(|o| o.base == s.base);
    s.velocities.iter().all(|v| v.abs() < 1e-9)
        && (i == 0 || i + 1 == samples.len() || still(i.checked_sub(1)) || still(Some(i + 1)))
}

/// `samples` with a wait of `wait_s` after sample `i` (a copy of it, phase
/// [`SamplePhase::Wait`], then every later sample that much later).
pub fn with_wait(samples: &[Sample], i: usize, wait_s: f64) -> Vec<Sample> {
    let mut out = Vec::with_capacity(samples.len() + 1);
    out.extend_from_slice(&samples[..=i]);
    let mut hold = samples[i].clone();
    hold.t += wait_s;
    hold.phase = SamplePhase::Wait;
    hold.accelerations = Joints::zeros(hold.joints.len());
    out.push(hold);
    out.extend(samples[i + 1..].iter().map(|s| Sample { t: s.t + wait_s, ..s.clone() }));
    out
}

/// A wait inserted by [`resolve_waits`].
#[derive(Debug, Clone, PartialEq)]
pub struct Wait {
    /// The robot.
    pub robot: usize,
    /// When it starts, s (on the shared clock, with the waits before it).
    pub at_s: f64,
    /// How long, s.
    pub wait_s: f64,
}

/// The trajectories with waits so that no robot comes nearer an earlier one than the bounds
/// (see the module doc), and the waits; an error naming the conflict no wait clears.
pub fn resolve_waits(
    robots: &[(&Robot, &CollisionModel)],
    trajectories: &[Vec<Sample>],
    params: &SeparationParams,
) -> Result<(Vec<Vec<Sample>>, Vec<Wait>)> {
    let mut out: Vec<Vec<Sample>> = trajectories.to_vec();
    let mut waits: Vec<Wait> = Vec::new();
    for k in 1..out.len() {
        let others: Vec<usize> = (0..k).collect();
        let horizon = others.iter().filter_map(|&j| out[j].last()).map(|s| s.t).fold(0.0, f64::max);
        let mut from = 0.0;
        for _ in 0..MAX_WAITS {
            let members: Vec<Member> = robots
                .iter()
                .zip(&out)
                .map(|(&(robot, model), samples)| Member { robot, model, samples })
                .collect();
            let Some(c) = separation_of(&members, k, &others, params, (from, f64::INFINITY)).conflict else {
                break;
            };
            let samples = &out[k];
            // The last rest before the conflict at which waiting does not hold the robot in it.
            let before = samples.partition_point(|s| s.t < c.t).min(samples.len());
            let pick = (0..before).rev().filter(|&i| at_rest(samples, i)).find(|&i| {
                let frozen = Member { robot: robots[k].0, model: robots[k].1, samples: &samples[i..=i] };
                let members: Vec<Member> = others
                    .iter()
                    .map(|&j| Member { robot: robots[j].0, model: robots[j].1, samples: &out[j] })
                    .chain(std::iter::once(frozen))
                    .collect();
                separation_of(&members, others.len(), &others, params, (c.t, c.t)).conflict.is_none()
            });
            let total: f64 = waits.iter().filter(|w| w.robot == k).map(|w| w.wait_s).sum();
            let Some(i) = pick.filter(|_| total <= horizon) else {
                return Err(unresolved(&c));
            };
            out[k] = with_wait(&out[k], i, WAIT_QUANTUM_S);
            match waits.last_mut() {
                Some(w) if w.robot == k && (w.at_s - out[k][i].t).abs() < 1e-12 => w.wait_s += WAIT_QUANTUM_S,
                _ => waits.push(Wait { robot: k, at_s: out[k][i].t, wait_s: WAIT_QUANTUM_S }),
            }
            from = out[k][i].t;
        }
    }
    Ok((out, waits))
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
            "robots {} and {} meet at t = {:.2} s ({what} {:.3} m apart; robot {} in its {}, robot {} in its {}) and no wait of robot {} at a rest before clears it",
            c.robots[0],
            c.robots[1],
            c.t,
            c.distance_m,
            c.robots[0],
            doing(c.doing[0]),
            c.robots[1],
            doing(c.doing[1]),
            c.robots[1]
        ),
    )
}
