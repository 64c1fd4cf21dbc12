//! Baseline 1: RoboTSP extended with sphere clustering (MoboTSP, Adrian and Pham).
//!
//! - **Input**: [`PlacementInputs`] (with the reachability database of each band).
//! - **Output**: [`Clusters`], one base pose each, for reachplan's sequencing and motion.
//! - **Ball**: every valid voxel's clearance is its distance to the nearest centre of a voxel that
//!   is not valid (or lies just outside the grid), less half a voxel; the largest clearance is the
//!   ball's radius `r` ([`largest_ball`]).
//! - **Clusters**: two targets conflict when no ball of radius `r` holds both (`|p_i − p_j| > 2r`),
//!   when they fall in different bands, or when their azimuths differ by more than the reachable
//!   width `Δφ_max` (the robot frame faces one azimuth; MoboTSP's targets all faced one way). The
//!   conflict graph is coloured greedily in connected-sequential BFS order (networkx's
//!   `connected_sequential_bfs`: components in order of their lowest target, breadth first from
//!   it, neighbours ascending); each colour is a cluster.
//! - **Base pose**: yaw = the middle of the cluster's azimuth arc; the ball's centre is placed on
//!   the cluster's centroid: among the valid voxels at the centroid's height whose base pose
//!   clears the obstacles, by clearance (largest first), the first that reaches every target by
//!   IK (collision-free), else the one of the first [`CANDIDATES`] reaching most.
//! - **Repair** (not in MoboTSP, which does not check IK): targets that the chosen pose does not
//!   reach are coloured again in a later round (at most [`ROUNDS`]); what is left then is served
//!   from the bigraph ([`super::split_by_floor_points`]). Their number is `ik_repairs`.
//! - **Complexity**: O(V·B) for the clearances (valid × blocking voxels), O(n²) for the colouring.

use glam::DVec3;
use rayon::prelude::*;
use std::collections::VecDeque;

use super::{split_by_floor_points, summary};
use crate::bigraph::Unreachable;
use crate::cluster::PlacementInputs;
use crate::cluster::{Cluster, Clusters, circular_range};
use crate::error::{Error, Result};
use crate::reach::ReachDatabase;

/// Colouring rounds before the bigraph serves what is left.
pub const ROUNDS: usize = 4;

/// Voxel centres (with a free footprint) tried per cluster, by clearance.
pub const CANDIDATES: usize = 24;

/// A ball in the robot frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ball {
    /// Centre, robot frame, m.
    pub centre: DVec3,
    /// Radius, m.
    pub radius_m: f64,
}

/// Every valid voxel's centre (robot frame) and clearance, m; largest clearance first (ties by
/// voxel index).
pub fn clearances(db: &ReachDatabase) -> Vec<(DVec3, f64)> {
    let g = db.grid;
    let valid = |i: i64, j: i64, k: i64| {
        i >= 0
            && j >= 0
            && k >= 0
            && (i as usize) < g.nx
            && (j as usize) < g.ny
            && (k as usize) < g.nz
            && db.is_valid(g.index(i as usize, j as usize, k as usize))
    };
    let centre = |i: i64, j: i64, k: i64| {
        let v = g.voxel_m;
        DVec3::new((i as f64 + 0.5) * v, (j as f64 - (g.ny / 2) as f64) * v, (k as f64 + 0.5) * v)
    };
    let mut inside = Vec::new();
    let mut blockers = Vec::new();
    for k in -1..=g.nz as i64 {
        for j in -1..=g.ny as i64 {
            for i in -1..=g.nx as i64 {
                if valid(i, j, k) {
                    inside.push(centre(i, j, k));
                } else if [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)]
                    .iter()
                    .any(|(a, b, c)| valid(i + a, j + b, k + c))
                {
                    blockers.push(centre(i, j, k));
                }
            }
        }
    }
    let half = 0.5 * g.voxel_m;
    let mut out: Vec<(usize, DVec3, f64)> = inside
        .par_iter()
        .enumerate()
        .map(|(n, c)| {
            let d = blockers.iter().map(|b| (*b - *c).length_squared()).fold(f64::INFINITY, f64::min);
            (n, *c, (d.sqrt() - half).max(0.0))
        })
        .collect();
    out.sort_by(|a, b| b.2.total_cmp(&a.2).then(a.0.cmp(&b.0)));
    out.into_iter().map(|(_, c, r)| (c, r)).collect()
}

/// The largest ball inside the database's valid voxels (`None` without valid voxels).
pub fn largest_ball(db: &ReachDatabase) -> Option<Ball> {
    clearances(db).first().map(|&(centre, radius_m)| Ball { centre, radius_m })
}

/// The greedy colouring of the conflict graph over `nodes` in connected-sequential BFS order:
/// one colour per node (colours count from 0).
pub fn colour(nodes: usize, conflict: impl Fn(usize, usize) -> bool + Sync) -> Vec<usize> {
    let adjacency: Vec<Vec<usize>> = (0..nodes)
        .into_par_iter()
        .map(|i| (0..nodes).filter(|&j| j != i && conflict(i, j)).collect())
        .collect();
    let mut order = Vec::with_capacity(nodes);
    let mut seen = vec![false; nodes];
    for s in 0..nodes {
        if seen[s] {
            continue;
        }
        seen[s] = true;
        let mut queue = VecDeque::from([s]);
        while let Some(v) = queue.pop_front() {
            order.push(v);
            for &w in &adjacency[v] {
                if !std::mem::replace(&mut seen[w], true) {
                    queue.push_back(w);
                }
            }
        }
    }
    let mut colours = vec![usize::MAX; nodes];
    let mut used = Vec::new();
    for v in order {
        used.clear();
        used.extend(adjacency[v].iter().map(|&w| colours[w]).filter(|&c| c != usize::MAX));
        used.sort_unstable();
        used.dedup();
        colours[v] = used.iter().enumerate().find(|&(k, &c)| k != c).map_or(used.len(), |(k, _)| k);
    }
    colours
}

fn angle_diff(a: f64, b: f64) -> f64 {
    crate::robot::wrap_angle(a - b).abs()
}

/// Baseline 1's clusters.
pub fn cluster(inputs: &PlacementInputs, method: &str) -> Result<Clusters> {
    let databases = inputs.databases;
    let n = inputs.targets.len();
    let bands: Vec<Vec<(DVec3, f64)>> = databases.iter().map(clearances).collect();
    let radius: Vec<f64> = bands.iter().map(|c| c.first().map_or(0.0, |x| x.1)).collect();
    // Azimuth of each target (a vertical one counts as 0: it has none of its own).
    let azimuth: Vec<f64> = inputs.bigraph.azimuth.iter().map(|a| a.unwrap_or(0.0)).collect();
    let band: Vec<Option<u32>> = inputs.bigraph.band.clone();
    let mut pool: Vec<usize> = (0..n).filter(|&t| !inputs.bigraph.target_points.row(t).is_empty()).collect();
    let mut clusters = Vec::new();
    let mut repairs = 0;
    for round in 0..ROUNDS {
        if pool.is_empty() {
            break;
        }
        let conflict = |a: usize, b: usize| {
            let (ta, tb) = (pool[a], pool[b]);
            let Some(k) = band[ta].filter(|&k| Some(k) == band[tb]) else { return true };
            (inputs.tips[ta] - inputs.tips[tb]).length() > 2.0 * radius[k as usize]
                || angle_diff(azimuth[ta], azimuth[tb]) > inputs.azimuth_width
        };
        let colours = colour(pool.len(), conflict);
        let k = colours.iter().max().map_or(0, |c| c + 1);
        let mut classes = vec![Vec::new(); k];
        for (i, &c) in colours.iter().enumerate() {
            classes[c].push(pool[i]);
        }
        let placed: Vec<(Option<Cluster>, Vec<usize>)> = classes
            .par_iter()
            .map(|members| {
                let b = band[members[0]].expect("reachable targets have a band") as usize;
                place(inputs, &bands[b], databases[b].grid.voxel_m, members, &azimuth)
            })
            .collect();
        let mut next = Vec::new();
        for (c, failed) in placed {
            clusters.extend(c);
            next.extend(failed);
        }
        next.sort_unstable();
        if round == 0 {
            repairs = next.len();
        }
        pool = next;
    }
    let (rest, mut lost) = split_by_floor_points(inputs, &pool, None);
    clusters.extend(rest);
    for t in (0..n).filter(|&t| inputs.bigraph.target_points.row(t).is_empty()) {
        lost.push((t, Unreachable::NoFloorPoint));
    }
    lost.sort_by_key(|x| x.0);
    if clusters.is_empty() && n > 0 && lost.len() < n {
        return Err(Error::param("targets", "sphere clustering formed no cluster"));
    }
    Ok(Clusters {
        cover: summary(method, clusters.len()),
        clusters,
        ik_repairs: repairs,
        refined_away: 0,
        moved_for_margin: 0,
        yaw_repairs: 0,
        banned_floor_points: 0,
        unreachable: lost,
    })
}

/// Places one colour class: the base pose and the members it does not reach.
fn place(
    inputs: &PlacementInputs,
    clearance: &[(DVec3, f64)],
    voxel_m: f64,
    members: &[usize],
    azimuth: &[f64],
) -> (Option<Cluster>, Vec<usize>) {
    let m = members.iter().map(|&t| inputs.tips[t]).sum::<DVec3>() / members.len() as f64;
    let (start, width) = circular_range(&members.iter().map(|&t| azimuth[t]).collect::<Vec<_>>());
    let yaw = crate::robot::wrap_angle(start + 0.5 * width);
    let (s, c) = yaw.sin_cos();
    let mut best: Option<(Cluster, Vec<usize>)> = None;
    let layer = clearance.iter().filter(|(p, _)| (p.z - m.z).abs() <= 0.5 * voxel_m);
    let poses = layer.filter_map(|(centre, _)| {
        let floor = [m.x - (c * centre.x - s * centre.y), m.y - (s * centre.x + c * centre.y)];
        let pose = inputs.frame.base_pose_for(floor, yaw);
        inputs.footprint_free(&pose).then_some((floor, pose))
    });
    for (floor, pose) in poses.take(CANDIDATES) {
        let mut ok: Vec<usize> = members.par_iter().copied().filter(|&t| inputs.reaches(&pose, t)).collect();
        ok.sort_unstable();
        if best.as_ref().is_none_or(|(b, _)| ok.len() > b.targets.len()) {
            let done = ok.len() == members.len();
            best = Some((Cluster { base: pose, floor_point: floor, targets: ok.clone() }, ok));
            if done {
                break;
            }
        }
    }
    match best {
        Some((cluster, ok)) if !ok.is_empty() => {
            let failed = members.iter().copied().filter(|t| ok.binary_search(t).is_err()).collect();
            (Some(cluster), failed)
        }
        _ => (None, members.to_vec()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colouring_is_proper_and_greedy() {
        // Points on a line 1 apart; conflict beyond distance 2.5: classes hold at most 3 in a row.
        let x: Vec<f64> = (0..10).map(f64::from).collect();
        let conflict = |a: usize, b: usize| (x[a] - x[b]).abs() > 2.5;
        let c = colour(10, conflict);
        for a in 0..10 {
            for b in 0..10 {
                if a != b && conflict(a, b) {
                    assert_ne!(c[a], c[b], "{a} and {b} conflict but share a colour");
                }
            }
        }
        // Greedy: every node with colour k > 0 has a conflicting neighbour of each colour below k.
        for v in 0..10 {
            for lower in 0..c[v] {
                assert!((0..10).any(|w| conflict(v, w) && c[w] == lower), "{v} could take {lower}");
            }
        }
    }

    #[test]
    fn colouring_without_conflicts_is_one_colour() {
        assert_eq!(colour(5, |_, _| false), vec![0; 5]);
        assert_eq!(colour(4, |a, b| a != b), vec![0, 1, 2, 3]);
    }
}
