//! Steps (7)–(8): what each base pose survives ([`robustness`]: the largest multiple of the
//! tolerance), and each pose moved to where it survives the most
//! ([`ClusterParams::maximise_margin`](super::ClusterParams::maximise_margin)). May use the
//! parent's types and `placement`.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::placement::PlacementInputs;
use super::{Cluster, Context};
use crate::robot::{BasePose, BaseTolerance, wrap_angle};

/// What one base pose survives of the base's localisation error.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PoseRobustness {
    /// The cluster (index into the plan's `clusters`).
    pub cluster: usize,
    /// The share of its targets reached (collision-free IK, footprint clear) from every check
    /// pose of the plan's tolerance ([`BaseTolerance::check_poses`]).
    pub robust_share: f64,
    /// Its targets that are not.
    pub fragile_targets: Vec<usize>,
    /// The largest multiple of the tolerance (up to [`MAX_SURVIVED_SCALE`]×, resolved to 1/8 of
    /// it; 0 when even 1/8 of it fails) at whose check poses every target is still reached.
    pub survives: BaseTolerance,
}

/// The largest multiple of the tolerance [`robustness`] looks for.
pub const MAX_SURVIVED_SCALE: f64 = 4.0;

/// The robustness of every cluster's base pose to `tolerance` (the default tolerance's shape
/// when it is zero, so that a plan made without one still says what it survives).
pub fn robustness(
    inputs: &PlacementInputs,
    clusters: &[Cluster],
    tolerance: BaseTolerance,
) -> Vec<PoseRobustness> {
    let unit = if tolerance.is_zero() { BaseTolerance::default() } else { tolerance };
    clusters
        .iter()
        .enumerate()
        .map(|(c, cl)| {
            let all_within = |k: f64| {
                let tol = unit.scaled(k);
                cl.targets.par_iter().all(|&t| inputs.reaches_within(&cl.base, t, &tol))
            };
            let fragile: Vec<usize> = cl
                .targets
                .par_iter()
                .copied()
                .filter(|&t| !inputs.reaches_within(&cl.base, t, &unit))
                .collect();
            // Doubling from 1 while it holds, then halving the bracket down to 1/8.
            let (mut lo, mut hi) = if fragile.is_empty() { (1.0, 2.0) } else { (0.0, 1.0) };
            if fragile.is_empty() {
                while hi <= MAX_SURVIVED_SCALE && all_within(hi) {
                    lo = hi;
                    hi *= 2.0;
                }
            }
            if lo < MAX_SURVIVED_SCALE {
                while hi - lo > 0.125 {
                    let m = 0.5 * (lo + hi);
                    if all_within(m) {
                        lo = m;
                    } else {
                        hi = m;
                    }
                }
            }
            let n = cl.targets.len().max(1) as f64;
            PoseRobustness {
                cluster: c,
                robust_share: 1.0 - fragile.len() as f64 / n,
                fragile_targets: fragile,
                survives: unit.scaled(lo.min(MAX_SURVIVED_SCALE)),
            }
        })
        .collect()
}

/// The margin search's first step, as a multiple of the tolerance; it halves down to
/// [`MARGIN_SCALE_STEP`].
pub(super) const MARGIN_FIRST_STEP: f64 = 0.5;

/// The margin's resolution, a multiple of the tolerance (as [`robustness`] resolves it).
pub(super) const MARGIN_SCALE_STEP: f64 = 0.125;

/// The margin search's moves in (x, y, yaw) steps: staying first, then the 6 along one axis,
/// the 12 along two, the 8 along three.
pub(super) const MARGIN_MOVES: [[i8; 3]; 27] = {
    let mut out = [[0i8; 3]; 27];
    let mut n = 0;
    let mut l1 = 0;
    while l1 <= 3 {
        let mut c = 0;
        while c < 27 {
            let o = [(c / 9) as i8 - 1, (c / 3 % 3) as i8 - 1, (c % 3) as i8 - 1];
            if (o[0].abs() + o[1].abs() + o[2].abs()) as usize == l1 {
                out[n] = o;
                n += 1;
            }
            c += 1;
        }
        l1 += 1;
    }
    out
};

/// Moves each base pose whose targets are all reached robustly (none `fragile`) to where it
/// survives a larger multiple of the plan's tolerance, up to [`MAX_SURVIVED_SCALE`]: a pattern
/// search in x, y and yaw ([`MARGIN_MOVES`], steps of 1/2, 1/4, 1/8 of the tolerance) that
/// takes the first move where the footprint is clear, every azimuth stays within the reach
/// `Δφ_max` and every target is reached from the check poses of the next multiple, 1/8 more
/// ([`PlacementInputs::reaches_within`]); so the margin grows with each move and no target
/// loses its robust reach. Nothing moves without a tolerance. Returns how many poses moved.
pub(super) fn maximise_margins(cx: &Context, clusters: &mut [Cluster], fragile: &[bool]) -> usize {
    let unit = cx.tolerance;
    if unit.is_zero() {
        return 0;
    }
    let mut moved = 0;
    for cl in clusters.iter_mut() {
        if cl.targets.iter().any(|&t| fragile[t]) {
            continue;
        }
        // The targets that failed last are asked first (the time changes, not the answer).
        let mut asked = cl.targets.clone();
        let test = |p: &BasePose, k: f64, asked: &[usize]| -> std::result::Result<(), Option<usize>> {
            if !cx.footprint_free(p) || !asked.iter().all(|&t| cx.in_window(p, t)) {
                return Err(None);
            }
            let tol = unit.scaled(k);
            asked.iter().find(|&&t| !cx.reaches_within(p, t, &tol)).map_or(Ok(()), |&t| Err(Some(t)))
        };
        let promote = |asked: &mut Vec<usize>, t: usize| {
            if let Some(k) = asked.iter().position(|&x| x == t) {
                asked[..=k].rotate_right(1);
            }
        };
        let (mut pose, mut scale, mut step) = (cl.base, 1.0, MARGIN_FIRST_STEP);
        while scale + MARGIN_SCALE_STEP <= MAX_SURVIVED_SCALE + 1e-9 && step >= MARGIN_SCALE_STEP - 1e-9 {
            let next = scale + MARGIN_SCALE_STEP;
            let (dx, dyaw) = (step * unit.xy_m, (step * unit.yaw_deg).to_radians());
            let candidates: Vec<BasePose> = MARGIN_MOVES
                .iter()
                .map(|o| {
                    let [i, j, k] = o.map(f64::from);
                    BasePose::new(pose.x + i * dx, pose.y + j * dx, wrap_angle(pose.yaw + k * dyaw))
                })
                .collect();
            // Staying and the axis moves first, then the rest: the first that holds is taken.
            let mut found = None;
            for range in [0..7, 7..27] {
                let answers: Vec<_> =
                    candidates[range.clone()].par_iter().map(|p| test(p, next, &asked)).collect();
                found = answers.iter().position(|a| a.is_ok()).map(|k| candidates[range.start + k]);
                for t in answers.into_iter().filter_map(|a| a.err().flatten()) {
                    promote(&mut asked, t);
                }
                if found.is_some() {
                    break;
                }
            }
            match found {
                Some(p) => {
                    pose = p;
                    scale = next;
                }
                None => step *= 0.5,
            }
        }
        if pose != cl.base {
            cl.base = pose;
            cl.floor_point = cx.frame.floor_point_of(&pose);
            moved += 1;
        }
    }
    moved
}
