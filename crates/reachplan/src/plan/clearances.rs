//! The trajectory's clearances ([`clearances`]): the smallest at every sample and a bound
//! between neighbouring samples, per pair class.

use rayon::prelude::*;
use std::collections::{BTreeSet, HashMap};

use super::hole_of;
use crate::motion::collision::{CLEARANCE_CAP_M, Clearance, CollisionModel, Hole, lerp};
use crate::motion::trajectory::Sample;
use crate::robot::{BasePose, Joints};
use crate::sequence::plan::Visit;
use crate::task::Target;

/// The smallest clearances along a trajectory, per pair class.
#[derive(Debug, Clone, Copy)]
pub(super) struct Clearances {
    pub(super) at_samples: Clearance,
    pub(super) between_samples: Clearance,
}

/// The smallest clearance at every sample (the bit at its own hole left out during its cycle),
/// and a lower bound between neighbouring samples: the smaller of their clearances less half the
/// farthest a robot point moves from one to the other (the arm's swept bound plus the base's),
/// the interval halved (joints and base interpolated linearly) where that bound falls below
/// half a class's margin, up to [`BETWEEN_SAMPLES_DEPTH`] times. `near` is the cap the scene
/// class is first measured to (the figures do not depend on it, only the time).
pub(super) fn clearances(
    model: &CollisionModel,
    samples: &[Sample],
    visits: &[Visit],
    targets: &[Target],
    near: f64,
) -> Clearances {
    let hole = |s: &Sample| match (s.phase, s.visit) {
        (phase, Some(k)) if phase.in_cycle() => Some(hole_of(&targets[visits[k].target], model)),
        _ => None,
    };
    let pose = BasePose::from;
    // Each distinct sample is measured once: a retract passes through its approach's
    // configurations (and a dwell holds one), and the clearance is a function of the base,
    // the joints and the hole.
    let mut first: HashMap<(Option<usize>, Vec<u64>), usize> = HashMap::new();
    let of: Vec<usize> = samples
        .iter()
        .enumerate()
        .map(|(k, s)| {
            let visit = hole(s).and(s.visit);
            let bits = s.base.iter().chain(s.joints.iter()).map(|v| v.to_bits()).collect();
            *first.entry((visit, bits)).or_insert(k)
        })
        .collect();
    let distinct: Vec<usize> = (0..of.len()).filter(|&k| of[k] == k).collect();
    let p = model.params();
    let wanted =
        Clearance { scene_m: 0.5 * p.margin_m, self_m: 0.5 * p.self_margin_m, base_m: 0.5 * p.base_margin_m };
    let full = CLEARANCE_CAP_M;
    // The scene class is measured first only up to a nearer cap: a workpiece part farther than
    // it is refused at the hierarchy's first nodes. A capped value stands for one at least the
    // cap; the figures are those of the full cap as long as every bound a capped value enters
    // stays above half the margin (so that no interval is halved for it) and above the smallest
    // bound (so that no minimum changes). The intervals where that cannot be shown are measured
    // again with the full cap, their ends too, until none is left.
    let measure = |ks: &[usize], cap: f64| -> Vec<Clearance> {
        ks.par_iter()
            .map(|&k| {
                let s = &samples[k];
                model.clearance_within(&pose(s.base), &s.joints, hole(s).as_ref(), cap)
            })
            .collect()
    };
    // Every sample takes the value of its first twin.
    let mirror = |at: &mut [Clearance]| {
        for k in 0..of.len() {
            at[k] = at[of[k]];
        }
    };
    let at_all = |cap: f64| {
        let mut at = vec![Clearance::CAP; of.len()];
        for (&k, c) in distinct.iter().zip(measure(&distinct, cap)) {
            at[k] = c;
        }
        mirror(&mut at);
        let smallest = at.iter().fold(Clearance::CAP, |a, c| a.min(*c));
        (at, smallest)
    };
    let (mut at, mut at_samples) = at_all(near);
    let mut near = near;
    if at_samples.scene_m >= near {
        // Nothing nearer than the near cap: all in full.
        (at, at_samples) = at_all(full);
        near = full;
    }
    // Whether a distinct sample's value is the full cap's.
    let mut exact = vec![near >= full; of.len()];
    let n = samples.len().saturating_sub(1);
    let capped = |at: &[Clearance], exact: &[bool], k: usize| !exact[of[k]] && at[k].scene_m >= near;
    let width: Vec<f64> = (0..n)
        .into_par_iter()
        .map(|k| {
            let (a, b) = (&samples[k], &samples[k + 1]);
            model.swept_bound_m(&a.joints, &b.joints) + model.base_swept_bound_m(&pose(a.base), &pose(b.base))
        })
        .collect();
    let interval = |at: &[Clearance], k: usize, cap: f64| {
        let (a, b) = (&samples[k], &samples[k + 1]);
        // The hole of the interval: the one both ends share (none at a cycle's edge).
        let h = hole(a).filter(|_| a.visit == b.visit);
        interval_bound(
            model,
            (h.as_ref(), cap),
            (a.base, a.joints, at[k]),
            (b.base, b.joints, at[k + 1]),
            &wanted,
            0,
        )
    };
    let mut cap_of = vec![near; n];
    let mut bounds: Vec<(Clearance, bool)> = (0..n).into_par_iter().map(|k| interval(&at, k, near)).collect();
    // Each distinct sample's twins (itself first): the samples that take its value.
    let mut twins: Vec<Vec<usize>> = vec![Vec::new(); of.len()];
    for (k, &d) in of.iter().enumerate() {
        twins[d].push(k);
    }
    // The intervals that may be redone (touched, not yet at the full cap), widest first: those
    // wide enough for the current need are a prefix.
    let touched = |at: &[Clearance], exact: &[bool], b: &(Clearance, bool), k: usize| {
        b.1 || capped(at, exact, k) || capped(at, exact, k + 1)
    };
    let key = |k: usize| (std::cmp::Reverse(width[k].to_bits()), k);
    let mut open: BTreeSet<(std::cmp::Reverse<u64>, usize)> =
        (0..n).filter(|&k| touched(&at, &exact, &bounds[k], k)).map(key).collect();
    let mut smallest = MinTree::new(bounds.iter().map(|b| b.0).collect());
    loop {
        let smallest_now = at_samples.min(smallest.min());
        let need = wanted.scene_m.max(smallest_now.scene_m);
        // Widths are ≥ 0, so their bits order as the widths do.
        let mut redo: Vec<usize> =
            open.iter().take_while(|(w, _)| near - 0.5 * f64::from_bits(w.0) <= need).map(|e| e.1).collect();
        if redo.is_empty() {
            return Clearances { at_samples, between_samples: smallest_now };
        }
        redo.sort_unstable();
        // Their capped ends measured in full, and every interval either touches recomputed.
        let mut ends: Vec<usize> =
            redo.iter().flat_map(|&k| [of[k], of[k + 1]]).filter(|&d| capped(&at, &exact, d)).collect();
        ends.sort_unstable();
        ends.dedup();
        for (&d, c) in ends.iter().zip(measure(&ends, full)) {
            exact[d] = true;
            for &k in &twins[d] {
                at[k] = c;
            }
        }
        for &k in &redo {
            cap_of[k] = full;
        }
        let mut again: Vec<usize> = redo.clone();
        // The intervals on both sides of each twin of a sample just measured.
        let sides = |k: usize| [k.checked_sub(1), (k < n).then_some(k)];
        again.extend(ends.iter().flat_map(|&d| twins[d].iter().flat_map(|&k| sides(k))).flatten());
        again.sort_unstable();
        again.dedup();
        let fresh: Vec<(Clearance, bool)> = again.par_iter().map(|&k| interval(&at, k, cap_of[k])).collect();
        for (&k, b) in again.iter().zip(fresh) {
            bounds[k] = b;
            smallest.set(k, b.0);
            open.remove(&key(k));
            if cap_of[k] < full && touched(&at, &exact, &bounds[k], k) {
                open.insert(key(k));
            }
        }
    }
}

/// The component-wise minimum of a list of clearances under updates: a segment tree.
struct MinTree {
    size: usize,
    nodes: Vec<Clearance>,
}

impl MinTree {
    fn new(values: Vec<Clearance>) -> Self {
        let size = values.len().next_power_of_two();
        let mut nodes = vec![Clearance::CAP; 2 * size];
        nodes[size..size + values.len()].copy_from_slice(&values);
        for i in (1..size).rev() {
            nodes[i] = nodes[2 * i].min(nodes[2 * i + 1]);
        }
        Self { size, nodes }
    }

    fn set(&mut self, k: usize, c: Clearance) {
        let mut i = self.size + k;
        self.nodes[i] = c;
        while i > 1 {
            i /= 2;
            self.nodes[i] = self.nodes[2 * i].min(self.nodes[2 * i + 1]);
        }
    }

    /// The minimum ([`Clearance::CAP`] for an empty list).
    fn min(&self) -> Clearance {
        self.nodes[1]
    }
}

/// How far above the scene margin the plan's [`clearances`] first measures the scene class, m.
pub(super) const NEAR_CAP_ABOVE_MARGIN_M: f64 = 0.02;

/// How often [`clearances`] may halve an interval between samples.
const BETWEEN_SAMPLES_DEPTH: u32 = 6;

type State = ([f64; 3], Joints, Clearance);

fn interval_bound(
    model: &CollisionModel,
    (hole, cap): (Option<&Hole>, f64),
    (ba, qa, ca): State,
    (bb, qb, cb): State,
    wanted: &Clearance,
    depth: u32,
) -> (Clearance, bool) {
    let pose = BasePose::from;
    let d = model.swept_bound_m(&qa, &qb) + model.base_swept_bound_m(&pose(ba), &pose(bb));
    let bound = ca.min(cb).less(0.5 * d);
    let enough =
        bound.scene_m >= wanted.scene_m && bound.self_m >= wanted.self_m && bound.base_m >= wanted.base_m;
    if enough || depth >= BETWEEN_SAMPLES_DEPTH {
        return (bound, false);
    }
    let bm =
        [0.5 * (ba[0] + bb[0]), 0.5 * (ba[1] + bb[1]), ba[2] + 0.5 * crate::robot::wrap_angle(bb[2] - ba[2])];
    let qm = lerp(&qa, &qb, 0.5);
    let cm = model.clearance_within(&pose(bm), &qm, hole, cap);
    let capped = cap < CLEARANCE_CAP_M && cm.scene_m >= cap;
    let (l, x) = interval_bound(model, (hole, cap), (ba, qa, ca), (bm, qm, cm), wanted, depth + 1);
    let (r, y) = interval_bound(model, (hole, cap), (bm, qm, cm), (bb, qb, cb), wanted, depth + 1);
    (l.min(r), capped || x || y)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_min_tree_is_the_minimum_under_updates() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for n in [1usize, 2, 3, 7, 64, 100] {
            let mut c = || Clearance {
                scene_m: rng.random_range(0.0..0.05),
                self_m: rng.random_range(0.0..0.05),
                base_m: rng.random_range(0.0..0.05),
            };
            let mut values: Vec<Clearance> = (0..n).map(|_| c()).collect();
            let mut tree = MinTree::new(values.clone());
            for step in 0..3 * n {
                let brute = values.iter().fold(Clearance::CAP, |a, v| a.min(*v));
                assert_eq!(tree.min(), brute, "n {n} step {step}");
                let k = step * 7 % n;
                values[k] = c();
                tree.set(k, values[k]);
            }
        }
    }
}
