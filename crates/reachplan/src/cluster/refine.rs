//! Step (6): the refinement off the grid, emptying small clusters into neighbours moved up to
//! ±6 cm, ±2.5° to a pose that reaches both robustly. May use the parent's types and
//! [`Context`](super::Context).

use rayon::prelude::*;

use super::{Cluster, Context};
use crate::robot::{BasePose, wrap_angle};

/// How far the refinement moves a host cluster's pose: ±[`REFINE_XY_STEPS`] steps of
/// [`REFINE_XY_STEP_M`] in x and y, ±[`REFINE_YAW_STEPS`] of [`REFINE_YAW_STEP_DEG`] in yaw.
pub(super) const REFINE_XY_STEP_M: f64 = 0.01;

/// See [`REFINE_XY_STEP_M`].
pub(super) const REFINE_XY_STEPS: i32 = 6;

/// See [`REFINE_XY_STEP_M`].
pub(super) const REFINE_YAW_STEP_DEG: f64 = 0.5;

/// See [`REFINE_XY_STEP_M`].
pub(super) const REFINE_YAW_STEPS: i32 = 5;

/// The nearest clusters tried as hosts of each cluster the refinement tries to empty…
pub(super) const REFINE_HOSTS: usize = 3;

/// … whose poses are at most this far from its own, m.
pub(super) const REFINE_MAX_DISTANCE_M: f64 = 0.3;

/// Candidate poses tested in parallel between two updates of the order targets are asked in.
pub(super) const REFINE_CHUNK: usize = 64;

/// Refinement off the grid: each cluster, smallest first, is emptied into one of its
/// [`REFINE_HOSTS`] nearest clusters within [`REFINE_MAX_DISTANCE_M`] that are at least as large
/// when a pose on a lattice around the host's, or around the middle of the two poses (nearest
/// first, up to ±6 cm and ±2.5°), clears the footprint, holds every azimuth of both within the reach `Δφ_max` and reaches their targets as they were
/// reached — robustly ([`PlacementInputs::reaches_robustly`]) unless `fragile` — and the host
/// moves there. A refinement never loses a target, nor the robust reach of one. Returns how
/// many clusters it emptied (they are removed).
pub(super) fn refine_by_merging(cx: &Context, clusters: &mut Vec<Cluster>, fragile: &[bool]) -> usize {
    let mut offsets = Vec::new();
    for i in -REFINE_XY_STEPS..=REFINE_XY_STEPS {
        for j in -REFINE_XY_STEPS..=REFINE_XY_STEPS {
            for k in -REFINE_YAW_STEPS..=REFINE_YAW_STEPS {
                offsets.push([i, j, k]);
            }
        }
    }
    offsets.sort_by_key(|o| (o[0].abs() + o[1].abs() + o[2].abs(), *o));
    let holds =
        |p: &BasePose, t: usize| if fragile[t] { cx.reaches(p, t) } else { cx.reaches_robustly(p, t) };
    let mut order: Vec<usize> = (0..clusters.len()).collect();
    order.sort_by_key(|&c| (clusters[c].targets.len(), c));
    let mut emptied = 0;
    for s in order {
        let at = clusters[s].base;
        let d = |h: usize| (clusters[h].base.x - at.x).hypot(clusters[h].base.y - at.y);
        let n = clusters[s].targets.len();
        let mut hosts: Vec<usize> = (0..clusters.len())
            .filter(|&h| h != s && clusters[h].targets.len() >= n && d(h) <= REFINE_MAX_DISTANCE_M)
            .collect();
        hosts.sort_by(|&a, &b| d(a).total_cmp(&d(b)).then(a.cmp(&b)));
        hosts.truncate(REFINE_HOSTS);
        for h in hosts {
            let base = clusters[h].base;
            // Around the host's pose, then around the middle of the two.
            let middle = BasePose::new(
                0.5 * (base.x + at.x),
                0.5 * (base.y + at.y),
                wrap_angle(base.yaw + 0.5 * wrap_angle(at.yaw - base.yaw)),
            );
            let candidates: Vec<BasePose> = [base, middle]
                .iter()
                .flat_map(|c| {
                    offsets.iter().map(move |o| {
                        BasePose::new(
                            c.x + f64::from(o[0]) * REFINE_XY_STEP_M,
                            c.y + f64::from(o[1]) * REFINE_XY_STEP_M,
                            wrap_angle(c.yaw + (f64::from(o[2]) * REFINE_YAW_STEP_DEG).to_radians()),
                        )
                    })
                })
                .collect();
            let (small, host) = (&clusters[s].targets, &clusters[h].targets);
            // The cheap tests first (footprint, azimuths, the small cluster's IK), then reach;
            // the targets that failed the last candidates are asked first (which targets are
            // asked first changes the time, not the answer: the first candidate that holds).
            let mut asked: Vec<usize> = small.iter().chain(host).copied().collect();
            let test = |p: &BasePose, asked: &[usize]| -> std::result::Result<(), Option<usize>> {
                let cheap = cx.footprint_free(p)
                    && asked.iter().all(|&t| cx.in_window(p, t))
                    && small.iter().all(|&t| cx.reaches_ik(p, t));
                if !cheap {
                    return Err(None);
                }
                asked.iter().find(|&&t| !holds(p, t)).map_or(Ok(()), |&t| Err(Some(t)))
            };
            let mut found = None;
            for chunk in candidates.chunks(REFINE_CHUNK) {
                let answers: Vec<_> = chunk.par_iter().map(|p| test(p, &asked)).collect();
                if let Some(k) = answers.iter().position(|a| a.is_ok()) {
                    found = Some(chunk[k]);
                    break;
                }
                for t in answers.into_iter().filter_map(|a| a.err().flatten()) {
                    if let Some(k) = asked.iter().position(|&x| x == t) {
                        asked[..=k].rotate_right(1);
                    }
                }
            }
            if let Some(p) = found {
                let moved = std::mem::take(&mut clusters[s].targets);
                let host = &mut clusters[h];
                host.targets.extend(moved);
                host.base = p;
                host.floor_point = cx.frame.floor_point_of(&p);
                emptied += 1;
                break;
            }
        }
    }
    clusters.retain(|c| !c.targets.is_empty());
    emptied
}
