//! Taking samples: the [`Sampler`] (the samples so far and the clock) and the arm's
//! [`Motion`] at a sample.
//!
//! May use only the parent's [`Sample`] and [`SamplePhase`] and the robot's poses and joints; it
//! knows nothing of legs, visits or planners.

use super::{Sample, SamplePhase};
use crate::robot::{BasePose, Joints};

/// The samples taken so far and the clock.
pub(super) struct Sampler {
    /// Samples in time order.
    pub(super) samples: Vec<Sample>,
    /// The current time, s: the end of the last piece.
    pub(super) t: f64,
    /// Largest time between samples, s.
    dt: f64,
}

impl Sampler {
    /// No samples yet, at time zero, samples at most `dt` apart.
    pub(super) fn new(dt: f64) -> Self {
        Self { samples: Vec::new(), t: 0.0, dt }
    }

    /// A sample at `t` (none when the last sample is at `t` already).
    pub(super) fn push(
        &mut self,
        t: f64,
        base: &BasePose,
        m: Motion,
        phase: SamplePhase,
        visit: Option<usize>,
    ) {
        if let Some(last) = self.samples.last()
            && (t - last.t).abs() < 1e-9
        {
            return;
        }
        let Motion { q, dq, ddq } = m;
        self.samples.push(Sample {
            t,
            base: [base.x, base.y, base.yaw],
            joints: q,
            velocities: dq,
            accelerations: ddq,
            phase,
            visit,
        });
    }

    /// Samples `f(τ)` for τ ∈ (0, duration] every ≤ dt, the end exactly.
    pub(super) fn piece(
        &mut self,
        duration: f64,
        phase: SamplePhase,
        visit: Option<usize>,
        mut f: impl FnMut(f64) -> (BasePose, Motion),
    ) {
        let n = (duration / self.dt).ceil().max(1.0) as usize;
        let at = |k: usize| duration * k as f64 / n as f64;
        for k in 1..=n {
            let (b, m) = f(at(k));
            self.push(self.t + at(k), &b, m, phase, visit);
        }
        self.t += duration;
    }

    /// The far side of a jump over an unplanned move, at the current time: the next piece
    /// starts there.
    pub(super) fn jump(&mut self, base: &BasePose, q: Joints, phase: SamplePhase) {
        self.samples.push(Sample {
            t: self.t,
            base: [base.x, base.y, base.yaw],
            joints: q,
            velocities: Joints::zeros(q.len()),
            accelerations: Joints::zeros(q.len()),
            phase,
            visit: None,
        });
    }

    /// A sample at the current time holding `q` (turning the last sample into it when that is
    /// at the current time already).
    pub(super) fn hold(&mut self, base: &BasePose, q: Joints, phase: SamplePhase, visit: Option<usize>) {
        match self.samples.last_mut() {
            Some(last) if (last.t - self.t).abs() < 1e-9 => {
                last.joints = q;
                last.phase = phase;
                last.visit = visit;
            }
            _ => self.samples.push(Sample {
                t: self.t,
                base: [base.x, base.y, base.yaw],
                joints: q,
                velocities: Joints::zeros(q.len()),
                accelerations: Joints::zeros(q.len()),
                phase,
                visit,
            }),
        }
    }
}

/// The arm's joints and their first two time derivatives at a sample.
#[derive(Debug, Clone, Copy)]
pub(super) struct Motion {
    q: Joints,
    dq: Joints,
    ddq: Joints,
}

impl Motion {
    /// Held still at `q`.
    pub(super) fn at_rest(q: Joints) -> Self {
        let zero = Joints::zeros(q.len());
        Self { q, dq: zero, ddq: zero }
    }

    /// Along a path `p(s)` with derivatives `p'`, `p''`, timed by `(ṡ, s̈)`: `q̇ = p'ṡ`,
    /// `q̈ = p''ṡ² + p's̈`.
    pub(super) fn along(p: Joints, dp: Joints, ddp: Joints, (sd, sdd): (f64, f64)) -> Self {
        Self { q: p, dq: dp.map(|v| v * sd), ddq: ddp.zip_map(&dp, |dd, d| dd * sd * sd + d * sdd) }
    }
}
