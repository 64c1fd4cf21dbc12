//! Step (2) of the cover-then-split method: the chosen sets split by azimuth into clusters of
//! width ≤ Δφ_max, each pose's footprint turned free; and the circular range and the fullest
//! window of a set of azimuths. May use the parent's types and [`Context`](super::Context).

use std::f64::consts::TAU;

use super::{Cluster, Context};

/// The circular range of a set of angles: `(start, width)`, the arc running counter-clockwise
/// from `start` over `width = 2π − largest gap`.
pub fn circular_range(angles: &[f64]) -> (f64, f64) {
    if angles.is_empty() {
        return (0.0, 0.0);
    }
    let mut a: Vec<f64> = angles.iter().map(|x| x.rem_euclid(TAU)).collect();
    a.sort_by(f64::total_cmp);
    let mut best = (a[0] + TAU - a[a.len() - 1], 0usize); // the gap wrapping past 2π
    for k in 1..a.len() {
        let g = a[k] - a[k - 1];
        if g > best.0 {
            best = (g, k);
        }
    }
    (a[best.1], TAU - best.0)
}

/// The arc of width `w` holding the most of `angles`: `(start, members)` with member indices
/// into `angles`.
pub fn best_window(angles: &[f64], w: f64) -> (f64, Vec<usize>) {
    let mut order: Vec<usize> = (0..angles.len()).collect();
    let norm: Vec<f64> = angles.iter().map(|x| x.rem_euclid(TAU)).collect();
    order.sort_by(|&i, &j| norm[i].total_cmp(&norm[j]).then(i.cmp(&j)));
    let n = order.len();
    let at = |k: usize| norm[order[k % n]] + if k >= n { TAU } else { 0.0 };
    let (mut best, mut best_start, mut hi) = (0usize, 0usize, 0usize);
    for lo in 0..n {
        hi = hi.max(lo);
        while hi + 1 < lo + n && at(hi + 1) - at(lo) <= w + 1e-12 {
            hi += 1;
        }
        if hi - lo + 1 > best {
            best = hi - lo + 1;
            best_start = lo;
        }
    }
    let members = (best_start..best_start + best).map(|k| order[k % n]).collect();
    (at(best_start), members)
}

/// Splits the chosen sets into clusters of azimuth width ≤ Δφ_max; `Err(floor point)` when a
/// cluster's footprint collides at every allowed yaw (the caller bans it and solves again).
pub(super) fn split_by_azimuth(
    cx: &Context,
    chosen: &[u32],
    reachable: &[bool],
) -> std::result::Result<(Vec<Cluster>, usize), u32> {
    let w = cx.azimuth_width;
    let mut assigned: Vec<bool> = reachable.iter().map(|r| !r).collect();
    let mut sets: Vec<(u32, Vec<usize>)> = chosen
        .iter()
        .map(|&f| {
            (
                f,
                cx.bigraph
                    .point_targets
                    .row(f as usize)
                    .iter()
                    .map(|&t| t as usize)
                    .filter(|&t| reachable[t])
                    .collect(),
            )
        })
        .collect();
    let mut clusters = Vec::new();
    let mut repairs = 0;
    loop {
        for (_, s) in &mut sets {
            s.retain(|&t| !assigned[t]);
        }
        sets.retain(|(_, s)| !s.is_empty());
        if sets.is_empty() {
            break;
        }
        // A whole set that fits, the largest first (ties: the lower floor index).
        let fitting = sets
            .iter()
            .map(|(f, s)| {
                let az: Vec<f64> = s.iter().map(|&t| cx.azimuth(t, *f)).collect();
                let (start, width) = circular_range(&az);
                (*f, s.clone(), start, width)
            })
            .filter(|(_, _, _, width)| *width <= w + 1e-12)
            .max_by(|a, b| a.1.len().cmp(&b.1.len()).then(b.0.cmp(&a.0)));
        let (f, members, start, width) = match fitting {
            Some(x) => x,
            None => {
                // No set fits whole: the fullest arc of width Δφ_max among all sets.
                let (f, members) = sets
                    .iter()
                    .map(|(f, s)| {
                        let az: Vec<f64> = s.iter().map(|&t| cx.azimuth(t, *f)).collect();
                        let (_, idx) = best_window(&az, w);
                        (*f, idx.iter().map(|&i| s[i]).collect::<Vec<usize>>())
                    })
                    .max_by(|a, b| a.1.len().cmp(&b.1.len()).then(b.0.cmp(&a.0)))
                    .expect("sets is not empty");
                let az: Vec<f64> = members.iter().map(|&t| cx.azimuth(t, f)).collect();
                let (start, width) = circular_range(&az);
                (f, members, start, width)
            }
        };
        let Some((yaw, turned)) = cx.free_yaw(f, start, width) else { return Err(f) };
        repairs += usize::from(turned);
        for &t in &members {
            assigned[t] = true;
        }
        let p = cx.bigraph.floor.points[f as usize];
        clusters.push(Cluster { base: cx.frame.base_pose_for(p, yaw), floor_point: p, targets: members });
    }
    Ok((clusters, repairs))
}
