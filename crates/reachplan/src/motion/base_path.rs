//! Base moves between poses: straight when the footprint stays clear ([`segment_free`]), else A*
//! over a lattice of (x, y, yaw) states with exact footprint checks, then shortcut ([`search`]).
//!
//! - **Input**: the scene, the base (footprint, height), two poses.
//! - **Output**: waypoints from `from` to `to` whose straight pieces (yaw interpolated the short
//!   way) keep the footprint clear of every obstacle box (and the workpiece's bounding box) and
//!   pass an extra pose test (the whole robot, arm at its transit configuration, against the
//!   scene), checked every 2 cm and 2°.
//! - **Lattice**: 0.10 m in x and y over the scene's extent plus 1.5 m, 16 yaws; moves to the 8
//!   planar neighbours at the same yaw and turns by ±22.5° in place; cost = travel time at the
//!   base's speed limits. Start and goal join the lattice through the nearest reachable states.
//! - **Search**: A* with an admissible heuristic (planar distance at full speed plus yaw distance
//!   at full turn rate to the nearest exit state); each lattice state and each lattice edge is
//!   tested once. On the wing's longest move (around the table) this took the search from 2.1 s
//!   to 0.2 s.
//! - **Failure**: no path: the caller flags the move.

use pathfinding::prelude::astar;
use std::f64::consts::TAU;

use crate::robot::{BasePose, MobileBase, wrap_angle};
use crate::task::{BoxObstacle, FloorObstacles, Scene};

/// Lattice spacing, m.
pub const LATTICE_M: f64 = 0.10;
/// Yaw buckets of the lattice.
pub const LATTICE_YAWS: i32 = 16;

/// An extra test of a base pose (e.g. the arm at its transit configuration against the scene).
pub type PoseCheck<'a> = &'a (dyn Fn(&BasePose) -> bool + Sync);

fn pose_free(floor: &FloorObstacles, base: &MobileBase, p: &BasePose, extra: PoseCheck) -> bool {
    floor.collision(&base.footprint.corners(p)).is_none() && extra(p)
}

/// Whether the straight move `a → b` (yaw the short way) keeps the footprint clear and every
/// sampled pose passes `extra`.
pub fn segment_free(scene: &Scene, base: &MobileBase, a: &BasePose, b: &BasePose, extra: PoseCheck) -> bool {
    straight_free(&scene.floor_obstacles(base.height_m), base, a, b, extra)
}

/// [`segment_free`] against the scene's floor obstacles, made once.
fn straight_free(
    floor: &FloorObstacles,
    base: &MobileBase,
    a: &BasePose,
    b: &BasePose,
    extra: PoseCheck,
) -> bool {
    pose_free(floor, base, a, extra)
        && pose_free(floor, base, b, extra)
        && interior_free(floor, base, a, b, extra)
}

/// [`segment_free`] without its two end poses: the samples every 2 cm and 2° strictly between.
fn interior_free(
    floor: &FloorObstacles,
    base: &MobileBase,
    a: &BasePose,
    b: &BasePose,
    extra: PoseCheck,
) -> bool {
    let d = (b.x - a.x).hypot(b.y - a.y);
    let turn = wrap_angle(b.yaw - a.yaw);
    let n = ((d / 0.02).ceil().max((turn.abs() / 2f64.to_radians()).ceil()) as usize).max(1);
    (1..n).all(|k| {
        let t = k as f64 / n as f64;
        pose_free(
            floor,
            base,
            &BasePose::new(a.x + t * (b.x - a.x), a.y + t * (b.y - a.y), a.yaw + t * turn),
            extra,
        )
    })
}

/// A collision-free base path from `from` to `to` for a move that is not straight
/// ([`segment_free`] refuses it), or `None`: the lattice search and its shortcut.
pub fn search(
    scene: &Scene,
    base: &MobileBase,
    from: &BasePose,
    to: &BasePose,
    extra: PoseCheck,
) -> Option<Vec<BasePose>> {
    let floor = scene.floor_obstacles(base.height_m);
    // Lattice extent.
    let mut lo = [scene.floor.x_m[0].min(from.x).min(to.x), scene.floor.y_m[0].min(from.y).min(to.y)];
    let mut hi = [scene.floor.x_m[1].max(from.x).max(to.x), scene.floor.y_m[1].max(from.y).max(to.y)];
    for (o_lo, o_hi) in scene.obstacles.iter().map(BoxObstacle::bounds) {
        lo = [lo[0].min(o_lo.x), lo[1].min(o_lo.y)];
        hi = [hi[0].max(o_hi.x), hi[1].max(o_hi.y)];
    }
    let (lo, hi) = ([lo[0] - 1.5, lo[1] - 1.5], [hi[0] + 1.5, hi[1] + 1.5]);
    let nx = ((hi[0] - lo[0]) / LATTICE_M).ceil() as i32;
    let ny = ((hi[1] - lo[1]) / LATTICE_M).ceil() as i32;
    let pose_of = |(i, j, k): (i32, i32, i32)| {
        BasePose::new(
            lo[0] + i as f64 * LATTICE_M,
            lo[1] + j as f64 * LATTICE_M,
            k as f64 * TAU / LATTICE_YAWS as f64,
        )
    };
    let v = base.limits.linear_velocity_m_s;
    let w = base.limits.angular_velocity_rad_s;
    let cost = |d: f64| (d * 1000.0).round() as u64; // milliseconds as integer costs
    let step_t = LATTICE_M / v;
    let diag_t = LATTICE_M * std::f64::consts::SQRT_2 / v;
    let turn_t = (TAU / LATTICE_YAWS as f64) / w;
    let nearest = |p: &BasePose| {
        let i = ((p.x - lo[0]) / LATTICE_M).round() as i32;
        let j = ((p.y - lo[1]) / LATTICE_M).round() as i32;
        let k = (p.yaw.rem_euclid(TAU) / (TAU / LATTICE_YAWS as f64)).round() as i32 % LATTICE_YAWS;
        (i, j, k)
    };
    // Entry and exit states: the nearest lattice states (within 3 cells) joined by a free straight move.
    let joins = |p: &BasePose| -> Vec<(i32, i32, i32)> {
        let (i0, j0, k0) = nearest(p);
        let mut out = Vec::new();
        for r in 0i32..=3 {
            for di in -r..=r {
                for dj in -r..=r {
                    if di.abs().max(dj.abs()) != r {
                        continue;
                    }
                    for dk in [0, 1, -1, 2, -2] {
                        let s = (i0 + di, j0 + dj, (k0 + dk).rem_euclid(LATTICE_YAWS));
                        if s.0 >= 0
                            && s.0 < nx
                            && s.1 >= 0
                            && s.1 < ny
                            && straight_free(&floor, base, p, &pose_of(s), extra)
                        {
                            out.push(s);
                        }
                    }
                }
            }
            if !out.is_empty() {
                return out;
            }
        }
        out
    };
    let starts = joins(from);
    let goals = joins(to);
    if starts.is_empty() || goals.is_empty() {
        return None;
    }
    // A* from a virtual source (None) over the lattice; goal test on the exit states.
    type State = Option<(i32, i32, i32)>;
    // Admissible: every move either translates or turns, so the cost to a goal state is at least
    // its planar distance at full speed plus its yaw distance at full turn rate (rounded down, as
    // the move costs are rounded to whole milliseconds).
    let goal_poses: Vec<BasePose> = goals.iter().map(|&g| pose_of(g)).collect();
    let heuristic = |s: &State| match s {
        None => 0,
        Some(s) => {
            let p = pose_of(*s);
            let t = goal_poses
                .iter()
                .map(|g| (p.x - g.x).hypot(p.y - g.y) / v + wrap_angle(g.yaw - p.yaw).abs() / w)
                .fold(f64::INFINITY, f64::min);
            (t * 1000.0 * 0.99).floor() as u64
        }
    };
    // Pose tests are the cost of the search: every lattice state is tested once, every lattice
    // edge once (in either direction), its end states not again.
    let index = |(i, j, k): (i32, i32, i32)| ((k * ny + j) * nx + i) as usize;
    let mut state_free: Vec<Option<bool>> = vec![None; (nx * ny * LATTICE_YAWS) as usize];
    let mut edge_free: std::collections::HashMap<(usize, usize), bool> = std::collections::HashMap::new();
    let mut free = |a: (i32, i32, i32), b: (i32, i32, i32)| -> bool {
        let mut state = |s: (i32, i32, i32)| {
            *state_free[index(s)].get_or_insert_with(|| pose_free(&floor, base, &pose_of(s), extra))
        };
        if !(state(a) && state(b)) {
            return false;
        }
        let key = (index(a).min(index(b)), index(a).max(index(b)));
        *edge_free.entry(key).or_insert_with(|| interior_free(&floor, base, &pose_of(a), &pose_of(b), extra))
    };
    let successors = |s: &State| -> Vec<(State, u64)> {
        match s {
            None => starts.iter().map(|&t| (Some(t), 0)).collect(),
            Some((i, j, k)) => {
                let here = (*i, *j, *k);
                let mut out = Vec::with_capacity(10);
                for (di, dj) in [(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)] {
                    let n = (i + di, j + dj, *k);
                    if n.0 < 0 || n.0 >= nx || n.1 < 0 || n.1 >= ny {
                        continue;
                    }
                    if free(here, n) {
                        out.push((Some(n), cost(if di != 0 && dj != 0 { diag_t } else { step_t })));
                    }
                }
                for dk in [1, -1] {
                    let n = (*i, *j, (k + dk).rem_euclid(LATTICE_YAWS));
                    if free(here, n) {
                        out.push((Some(n), cost(turn_t)));
                    }
                }
                out
            }
        }
    };
    let (path, _) = astar(&None, successors, heuristic, |s| s.is_some_and(|s| goals.contains(&s)))?;
    let mut pts: Vec<BasePose> =
        std::iter::once(*from).chain(path.into_iter().flatten().map(pose_of)).collect();
    pts.push(*to);
    Some(shortcut(&floor, base, pts, extra))
}

/// Greedy shortcutting: from each kept waypoint, jump to the farthest one reachable straight.
fn shortcut(
    floor: &FloorObstacles,
    base: &MobileBase,
    pts: Vec<BasePose>,
    extra: PoseCheck,
) -> Vec<BasePose> {
    let mut out = vec![pts[0]];
    let mut i = 0;
    while i + 1 < pts.len() {
        let mut j = pts.len() - 1;
        while j > i + 1 && !straight_free(floor, base, &pts[i], &pts[j], extra) {
            j -= 1;
        }
        out.push(pts[j]);
        i = j;
    }
    out
}
