//! The trajectory built one piece kind at a time: the [`Builder`] takes the samples of each
//! leg (a whole-body move, a smooth or stop-and-go base move, or a jump over a base move with no
//! path), each transfer and each drilling cycle (approach, dwell, retract), and adds up the
//! times, the unplanned moves and the timeline as it goes.
//!
//! May use the parent's output types, the [`Sampler`] and what [`super::plan`] planned (a
//! [`Plan`](super::plan::Plan)); it plans nothing itself.

use super::blend::Blend;
use super::plan::{ArmMove, ArmStop, Cycle, CycleStep, Leg, PlannedCycle, PlannedMove, Stroke};
use super::sampling::{Motion, Sampler};
use super::{Phase, SamplePhase, Trajectory, UnplannedMove};
use crate::error::{Error, Result};
use crate::motion::spline::{JointPath, JointSpline, Stretch};
use crate::motion::topp;
use crate::motion::whole_body::BodyPath;
use crate::robot::{BaseLimits, BasePose, Home, Joints, wrap_angle};
use crate::sequence::base_motion::{profile_limits, trapezoid_position, trapezoid_time};
use crate::sequence::plan::Visit;

/// The trajectory as it is built: the samples and the clock, the times per kind, the unplanned
/// moves, the detours and the timeline so far.
pub(super) struct Builder {
    out: Sampler,
    arm_time: f64,
    base_time: f64,
    dwell_time: f64,
    approach_time: f64,
    feed_time: f64,
    whole_body_time: f64,
    max_line_deviation: f64,
    unplanned: Vec<UnplannedMove>,
    detours: usize,
    timeline: Vec<Phase>,
    /// Where the current phase of the timeline started, s.
    phase_start: f64,
}

impl Builder {
    /// No samples yet, at time zero, samples at most `dt` apart.
    pub(super) fn new(dt: f64) -> Self {
        Self {
            out: Sampler::new(dt),
            arm_time: 0.0,
            base_time: 0.0,
            dwell_time: 0.0,
            approach_time: 0.0,
            feed_time: 0.0,
            whole_body_time: 0.0,
            max_line_deviation: 0.0,
            unplanned: Vec::new(),
            detours: 0,
            timeline: Vec::new(),
            phase_start: 0.0,
        }
    }

    /// The first sample: the robot at home at time zero.
    pub(super) fn start(&mut self, home: &Home) {
        self.out.push(0.0, &home.base, Motion::at_rest(home.arm), SamplePhase::Transfer, None);
    }

    /// The trajectory, or [`Error::UnplannedMoves`] where a move could not be planned (unless
    /// `allow_partial`).
    pub(super) fn finish(self, allow_partial: bool, lower_bound_s: f64) -> Result<Trajectory> {
        if !self.unplanned.is_empty() && !allow_partial {
            return Err(Error::UnplannedMoves {
                moves: self.unplanned.iter().map(UnplannedMove::describe).collect(),
            });
        }
        Ok(Trajectory {
            samples: self.out.samples,
            arm_time_s: self.arm_time,
            approach_time_s: self.approach_time,
            feed_time_s: self.feed_time,
            lower_bound_s,
            max_line_deviation_m: self.max_line_deviation,
            base_time_s: self.base_time,
            whole_body_time_s: self.whole_body_time,
            dwell_time_s: self.dwell_time,
            unplanned: self.unplanned,
            detours: self.detours,
            timeline: self.timeline,
        })
    }

    /// Lists the move `name` as unplanned, the jump at the current time and sample.
    fn mark_unplanned(&mut self, name: String, reason: String) {
        self.unplanned.push(UnplannedMove { name, reason, at_s: self.out.t, sample: self.out.samples.len() });
    }

    /// The leg to the stop `to` (named by `name` should it be unplanned; `arm_after` the arm's
    /// first stop there), and its phase of the timeline.
    pub(super) fn leg(
        &mut self,
        leg: &Leg,
        to: &BasePose,
        name: impl FnOnce() -> String,
        arm_after: Joints,
        base_limits: Option<&BaseLimits>,
        home: Joints,
    ) {
        let leg_phase = if leg.folds() { SamplePhase::Base } else { SamplePhase::WholeBody };
        match leg {
            Leg::Fixed => {}
            Leg::NoPath => {
                self.mark_unplanned(name(), "no collision-free base path on the floor grid".into());
                self.out.jump(to, arm_after, SamplePhase::Base);
            }
            Leg::WholeBody(body, tp) | Leg::Smooth(body, tp) => self.body_move(body, tp, leg_phase),
            Leg::StopAndGo(path) => {
                let lim = base_limits.expect("a leg with a path has base limits");
                self.stop_and_go(path, lim, home);
            }
        }
        if self.out.t > self.phase_start {
            self.timeline.push(Phase {
                kind: leg_phase.name().into(),
                cluster: None,
                start_s: self.phase_start,
                end_s: self.out.t,
            });
        }
        self.phase_start = self.out.t;
    }

    /// A leg along one body path timed as one piece, ending exactly on its stop: base and arm
    /// together ([`SamplePhase::WholeBody`]) or the base with the arm at home
    /// ([`SamplePhase::Base`]).
    fn body_move(&mut self, body: &BodyPath, tp: &topp::Parameterisation, leg_phase: SamplePhase) {
        let d = tp.duration();
        self.out.piece(d, leg_phase, None, |tau| {
            let (s, sd, sdd) = tp.motion_at(tau);
            let (base, q) = body.state(s);
            let (_, dp, ddp) = body.joint_derivatives(s);
            (base, Motion::along(q, dp, ddp, (sd, sdd)))
        });
        // The piece ends exactly on its stop.
        if let Some(last) = self.out.samples.last_mut() {
            let (end, q) = body.state(body.length());
            last.base = [end.x, end.y, end.yaw];
            last.joints = q;
        }
        if leg_phase == SamplePhase::WholeBody {
            self.whole_body_time += d;
        } else {
            self.base_time += d;
        }
    }

    /// A base move with the arm at `home` stopping at every waypoint of `path`: one trapezoidal
    /// profile per straight piece, translation and rotation together.
    fn stop_and_go(&mut self, path: &[BasePose], lim: &BaseLimits, home: Joints) {
        for w in path.windows(2) {
            let (p0, p1) = (w[0], w[1]);
            let (v, a) = profile_limits(&p0, &p1, lim);
            if v.is_infinite() {
                continue;
            }
            let turn = wrap_angle(p1.yaw - p0.yaw);
            let d = trapezoid_time(1.0, v, a);
            self.out.piece(d, SamplePhase::Base, None, |tau| {
                let u = trapezoid_position(tau, v, a);
                (
                    BasePose::new(p0.x + u * (p1.x - p0.x), p0.y + u * (p1.y - p0.y), p0.yaw + u * turn),
                    Motion::at_rest(home),
                )
            });
            self.base_time += d;
        }
    }

    /// The arm's work at cluster `c` (index into the clusters) with the base at `at`: (home →)
    /// visits (→ home), each visit's cycle after the move to it, `arm_moves` giving the moves
    /// in order; and its phase of the timeline.
    pub(super) fn cluster(
        &mut self,
        c: usize,
        at: &BasePose,
        seq: &[ArmStop],
        arm_moves: &mut impl Iterator<Item = PlannedMove>,
        (cycles, visits, blends): (&[PlannedCycle], &[Visit], &[Option<Blend>]),
        dwell_s: f64,
    ) {
        for (e, &(visit, goal)) in seq.iter().enumerate() {
            let blend_in = e.checked_sub(1).and_then(|i| blends.get(i)?.as_ref());
            let blend_out = blends.get(e).and_then(Option::as_ref);
            if e > 0 {
                let previous = seq[e - 1].0;
                let planned = arm_moves.next().expect("one plan per move");
                match (blend_in, previous, visit) {
                    (Some(blend), Some(a), Some(b)) => self.blend(at, blend, (a, b)),
                    _ => self.arm_move(at, planned, || arm_move_name(previous, visit, c), goal),
                }
            }
            let Some(k) = visit else { continue };
            let name = || approach_name(k, &visits[k], c);
            let blended = (blend_in.is_some(), blend_out.is_some());
            self.drilling_cycle(at, (k, goal), cycles[k].as_ref(), name, dwell_s, blended);
        }
        self.timeline.push(Phase {
            kind: "arm".into(),
            cluster: Some(c),
            start_s: self.phase_start,
            end_s: self.out.t,
        });
        self.phase_start = self.out.t;
    }

    /// A blended transfer from visit `a`'s hole to the end of visit `b`'s first stroke: `a`'s
    /// retract to its cut, the cubic (a transfer), `b`'s line from its cut, each in its phases.
    fn blend(&mut self, at: &BasePose, blend: &Blend, (a, b): (usize, usize)) {
        let tp = &blend.tp;
        let d = tp.duration();
        let (l1, h, _) = blend.parts();
        let time = |s: f64| tp.time_at(s).clamp(0.0, d);
        let (t_a, t1, t2) = (time(blend.first.2.min(l1)), time(l1), time(l1 + h));
        let t_b = time(blend.next.2.max(l1 + h));
        let at_time = |tau: f64| {
            let (u, ud, udd) = tp.motion_at(tau);
            let (p, dp, ddp) = blend.path.eval(u);
            (*at, Motion::along(p, dp, ddp, (ud, udd)))
        };
        let parts = [
            (0.0, t_a, blend.first.0, Some(a)),
            (t_a, t1, blend.first.1, Some(a)),
            (t1, t2, SamplePhase::Transfer, None),
            (t2, t_b, blend.next.0, Some(b)),
            (t_b, d, blend.next.1, Some(b)),
        ];
        for (start, end, phase, visit) in parts {
            if end <= start {
                continue;
            }
            self.out.piece(end - start, phase, visit, |tau| at_time(start + tau));
            if phase == SamplePhase::Transfer {
                self.arm_time += end - start;
            } else {
                self.approach_time += end - start;
                self.feed_time += if phase.is_feed() { end - start } else { 0.0 };
            }
        }
        if let Some(last) = self.out.samples.last_mut() {
            last.joints = blend.path.eval(blend.path.length()).0;
        }
    }

    /// An arm move at the base pose `at` to `goal`: its transfer pieces, or a jump over it where
    /// it was not planned.
    fn arm_move(&mut self, at: &BasePose, planned: PlannedMove, name: impl FnOnce() -> String, goal: Joints) {
        let arm_move = match planned {
            Ok(m) => m,
            Err(why) => {
                self.mark_unplanned(name(), why);
                self.out.jump(at, goal, SamplePhase::Transfer);
                ArmMove { detour: false, pieces: Vec::new() }
            }
        };
        self.detours += usize::from(arm_move.detour);
        for (q0, q1, tp) in arm_move.pieces {
            self.transfer_piece(at, q0, q1, &tp);
        }
    }

    /// One straight joint-space piece of a transfer, `q0` to `q1`, ending exactly on `q1`.
    fn transfer_piece(&mut self, at: &BasePose, q0: Joints, q1: Joints, tp: &topp::Parameterisation) {
        let d = tp.duration();
        self.out.piece(d, SamplePhase::Transfer, None, |tau| {
            let (s, sd, sdd) = tp.motion_at(tau);
            let dp = q1.zip_map(&q0, |a, b| a - b);
            let p = q0.zip_map(&dp, |a, d| a + s * d);
            (*at, Motion::along(p, dp, Joints::zeros(dp.len()), (sd, sdd)))
        });
        // The piece ends exactly on its waypoint.
        if let Some(last) = self.out.samples.last_mut() {
            last.joints = q1;
        }
        self.arm_time += d;
    }

    /// Visit `k` at its configuration `goal` (the pre-pose with a drilling cycle): the cycle's
    /// strokes and dwell where there is a cycle, else the dwell at `goal`; nothing but the
    /// unplanned move `name` where the cycle could not be planned.
    fn drilling_cycle(
        &mut self,
        at: &BasePose,
        (k, goal): (usize, Joints),
        cycle: Option<&std::result::Result<Cycle, String>>,
        name: impl FnOnce() -> String,
        dwell_s: f64,
        (blended_in, blended_out): (bool, bool),
    ) {
        let cycle = match cycle {
            None => return self.dwell(at, k, goal, dwell_s),
            Some(Ok(cycle)) => cycle,
            Some(Err(why)) => {
                self.mark_unplanned(name(), why.clone());
                return;
            }
        };
        self.max_line_deviation = self.max_line_deviation.max(cycle.path.max_deviation_m);
        let Some(spline) = &cycle.spline else { return self.dwell(at, k, cycle.path.hole(), dwell_s) };
        let first = cycle.steps.iter().find_map(|s| match s {
            CycleStep::Stroke(st) => Some(if st.switch > 0.0 { st.phases.0 } else { st.phases.1 }),
            CycleStep::Dwell => None,
        });
        // A blend before ran the first stroke, one after runs the last.
        if !blended_in {
            self.out.hold(at, goal, first.unwrap_or(SamplePhase::Dwell), Some(k));
        }
        let n = cycle.steps.len();
        for (i, step) in cycle.steps.iter().enumerate() {
            if (i == 0 && blended_in) || (i + 1 == n && blended_out) {
                continue;
            }
            match step {
                CycleStep::Stroke(stroke) => self.stroke(at, k, spline, stroke),
                CycleStep::Dwell => self.dwell(at, k, cycle.path.hole(), dwell_s),
            }
        }
        // The cycle ends exactly on its pre-pose.
        if !blended_out && let Some(last) = self.out.samples.last_mut() {
            last.joints = goal;
        }
    }

    /// A stroke of visit `k`'s cycle along `spline`: its samples in its first phase until its
    /// switch, in its second after, ending exactly on the spline's point at its end.
    fn stroke(&mut self, at: &BasePose, k: usize, spline: &JointSpline, stroke: &Stroke) {
        let stretch = Stretch::new(spline, stroke.from, stroke.to);
        let tp = &stroke.tp;
        let d = tp.duration();
        let switch =
            if stroke.switch >= stretch.length() { d } else { tp.time_at(stroke.switch).clamp(0.0, d) };
        let at_time = |tau: f64| {
            let (u, ud, udd) = tp.motion_at(tau);
            let (p, dp, ddp) = stretch.eval(u);
            (*at, Motion::along(p, dp, ddp, (ud, udd)))
        };
        if switch > 0.0 {
            self.out.piece(switch, stroke.phases.0, Some(k), at_time);
            self.feed_time += if stroke.phases.0.is_feed() { switch } else { 0.0 };
        }
        if d > switch {
            self.out.piece(d - switch, stroke.phases.1, Some(k), |tau| at_time(switch + tau));
            self.feed_time += if stroke.phases.1.is_feed() { d - switch } else { 0.0 };
        }
        if let Some(last) = self.out.samples.last_mut() {
            last.joints = stretch.eval(stretch.length()).0;
        }
        self.approach_time += d;
    }

    /// At the hole: its own sample, then the dwell.
    fn dwell(&mut self, at: &BasePose, k: usize, hole: Joints, dwell_s: f64) {
        self.out.hold(at, hole, SamplePhase::Dwell, Some(k));
        if dwell_s > 0.0 {
            self.out.piece(dwell_s, SamplePhase::Dwell, Some(k), |_| (*at, Motion::at_rest(hole)));
            self.dwell_time += dwell_s;
        }
    }
}

/// The name of the leg to stop `s` of `tour`'s stops: `base move cluster 1 → cluster 2`.
pub(super) fn leg_name(s: usize, tour: &[usize]) -> String {
    format!("base move {} → {}", stop_name(s, tour, true), stop_name(s, tour, false))
}

/// The name of the arm move at cluster `c` (index into the clusters) from the arm stop `from`
/// to `to`: `arm move visit 11 → visit 12 at cluster 3`.
fn arm_move_name(from: Option<usize>, to: Option<usize>, c: usize) -> String {
    format!("arm move {} → {} at cluster {}", arm_stop_name(from), arm_stop_name(to), c + 1)
}

/// The name of visit `k`'s approach at cluster `c`: `approach of visit 4 (target 17) at cluster 2`.
fn approach_name(k: usize, visit: &Visit, c: usize) -> String {
    let target = visit.target;
    format!("approach of visit {k} (target {target}) at cluster {}", c + 1)
}

fn arm_stop_name(visit: Option<usize>) -> String {
    visit.map_or("home".to_string(), |k| format!("visit {k}"))
}

fn stop_name(s: usize, tour: &[usize], from: bool) -> String {
    let idx = if from { s.checked_sub(1) } else { Some(s) };
    match idx.and_then(|i| tour.get(i)) {
        Some(c) => format!("cluster {}", c + 1),
        None => "home".into(),
    }
}
