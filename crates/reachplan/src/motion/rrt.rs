//! RRT-Connect in joint space, then shortcutting.
//!
//! - **Input**: a [`CollisionModel`], the base pose, start and goal joints, [`RrtParams`].
//! - **Output**: an [`RrtResult`]: the path (start first, goal last) when one was found, and an
//!   [`RrtStatus`] saying why the search stopped, with counts.
//! - **Algorithm** (Kuffner & LaValle 2000): two trees, rooted at the start and at the goal,
//!   grow in turn. A uniform sample within the joint limits pulls the growing tree's nearest
//!   node (Euclidean joint distance) one step of at most `step_rad` towards it; the other tree
//!   then grows greedily towards the new node, step after step, until it reaches it (the trees
//!   connect) or is blocked. Then `shortcut_iterations` times, two random path points with at
//!   least one point between them are joined when the straight segment is free, dropping the
//!   points between. When the straight segment start → goal is free, the path is just the two.
//! - **Guarantees**: every edge of the returned path passes
//!   [`CollisionModel::segment_is_free`] (the bound of [`collision`](super::collision)); every
//!   point is within the joint limits; the same inputs and seed give the same path (one
//!   ChaCha8 stream, no threads).
//! - **Complexity**: per iteration one nearest-neighbour scan (O(nodes)) and a few segment checks
//!   of `⌈step · R / resolution⌉` samples each; the budget is `max_iterations` samples.
//! - **Parameters**: `step_rad` (Euclidean joint-space step, rad), `max_iterations`,
//!   `shortcut_iterations`, `seed`.
//! - **Failure**: invalid parameters are [`Error::InvalidParameter`]; a start or goal outside
//!   the limits or in collision, or an exhausted budget, is a status with an empty path.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::collision::{CollisionModel, Contact, lerp};
use crate::error::{Error, Result};
use crate::robot::{BasePose, Joints};

/// Parameters of [`rrt_connect`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RrtParams {
    /// Largest extension of a tree per step (Euclidean joint distance), rad.
    pub step_rad: f64,
    /// Samples drawn before giving up.
    pub max_iterations: usize,
    /// Shortcut attempts on the found path.
    pub shortcut_iterations: usize,
    /// Seed of the sampler and the shortcutter.
    pub seed: u64,
}

impl Default for RrtParams {
    fn default() -> Self {
        Self { step_rad: 0.3, max_iterations: 5000, shortcut_iterations: 200, seed: 0 }
    }
}

impl RrtParams {
    /// Checks the parameters.
    pub fn validate(&self) -> Result<()> {
        if !(self.step_rad.is_finite() && self.step_rad > 0.0) {
            return Err(Error::param("step_rad", format!("must be > 0, got {}", self.step_rad)));
        }
        Ok(())
    }
}

/// Why the search stopped.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum RrtStatus {
    /// A path was found.
    Found,
    /// The start is outside the joint limits (or not finite).
    StartOutOfLimits,
    /// The goal is outside the joint limits (or not finite).
    GoalOutOfLimits,
    /// The start collides.
    StartInCollision(Contact),
    /// The goal collides.
    GoalInCollision(Contact),
    /// `max_iterations` samples did not connect the trees.
    BudgetExhausted,
}

/// What [`rrt_connect`] returns.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RrtResult {
    /// Why it stopped.
    pub status: RrtStatus,
    /// The path, start to goal, after shortcutting (empty unless `Found`).
    pub path: Vec<Joints>,
    /// Samples drawn.
    pub iterations: usize,
    /// Nodes in both trees.
    pub nodes: usize,
    /// Points of the path before shortcutting.
    pub raw_points: usize,
    /// Joint-space length before shortcutting, rad.
    pub raw_length_rad: f64,
    /// Joint-space length of `path`, rad.
    pub length_rad: f64,
}

/// The Euclidean joint-space length of a path, rad.
pub fn path_length(path: &[Joints]) -> f64 {
    path.windows(2).map(|w| dist(&w[0], &w[1])).sum()
}

fn dist(a: &Joints, b: &Joints) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>().sqrt()
}

struct Tree {
    q: Vec<Joints>,
    parent: Vec<usize>,
}

impl Tree {
    fn new(root: Joints) -> Self {
        Tree { q: vec![root], parent: vec![usize::MAX] }
    }

    fn nearest(&self, x: &Joints) -> usize {
        let d2 = |q: &Joints| q.iter().zip(x).map(|(a, b)| (a - b) * (a - b)).sum::<f64>();
        let mut best = (0, f64::INFINITY);
        for (i, q) in self.q.iter().enumerate() {
            let d = d2(q);
            if d < best.1 {
                best = (i, d);
            }
        }
        best.0
    }

    fn push(&mut self, q: Joints, parent: usize) -> usize {
        self.q.push(q);
        self.parent.push(parent);
        self.q.len() - 1
    }

    /// Root-to-node path.
    fn path_to(&self, mut i: usize) -> Vec<Joints> {
        let mut out = Vec::new();
        while i != usize::MAX {
            out.push(self.q[i]);
            i = self.parent[i];
        }
        out.reverse();
        out
    }
}

enum Extend {
    Reached(usize),
    Advanced(usize),
    Trapped,
}

struct Ctx<'a> {
    model: &'a CollisionModel,
    base: &'a BasePose,
    step: f64,
}

impl Ctx<'_> {
    fn extend(&self, tree: &mut Tree, target: &Joints) -> Extend {
        let near = tree.nearest(target);
        let from = tree.q[near];
        let d = dist(&from, target);
        let (to, reached) =
            if d <= self.step { (*target, true) } else { (lerp(&from, target, self.step / d), false) };
        if !self.model.segment_is_free(self.base, &from, &to) {
            return Extend::Trapped;
        }
        let id = tree.push(to, near);
        if reached { Extend::Reached(id) } else { Extend::Advanced(id) }
    }

    fn connect(&self, tree: &mut Tree, target: &Joints) -> Extend {
        loop {
            match self.extend(tree, target) {
                Extend::Advanced(_) => continue,
                other => return other,
            }
        }
    }
}

/// Plans a collision-free joint path from `start` to `goal` at base pose `base` (see the module
/// doc).
///
/// # Example
/// ```
/// use reachplan::motion::collision::{CollisionModel, CollisionParams};
/// use reachplan::motion::rrt::{RrtParams, RrtStatus, rrt_connect};
/// use reachplan::robot::presets;
/// use reachplan::task::scenarios;
///
/// let robot = presets::preset("vs087-ridgeback-drill")?;
/// let model = CollisionModel::new(&robot, &scenarios::wing_scene(), CollisionParams::default())?;
/// let start = robot.home.arm;
/// let goal = reachplan::robot::Joints::from([0.5, 0.2, 1.6, 0.0, 0.8, 0.0]);
/// let r = rrt_connect(&model, &robot.home.base, &start, &goal, &RrtParams::default())?;
/// assert_eq!(r.status, RrtStatus::Found);
/// assert_eq!((r.path[0], *r.path.last().unwrap()), (start, goal));
/// # Ok::<(), reachplan::Error>(())
/// ```
pub fn rrt_connect(
    model: &CollisionModel,
    base: &BasePose,
    start: &Joints,
    goal: &Joints,
    params: &RrtParams,
) -> Result<RrtResult> {
    params.validate()?;
    let limits = model.limits();
    let within =
        |q: &Joints| q.iter().zip(limits).all(|(v, [lo, hi])| v.is_finite() && *v >= *lo && *v <= *hi);
    let fail = |status| RrtResult {
        status,
        path: Vec::new(),
        iterations: 0,
        nodes: 0,
        raw_points: 0,
        raw_length_rad: 0.0,
        length_rad: 0.0,
    };
    if !within(start) {
        return Ok(fail(RrtStatus::StartOutOfLimits));
    }
    if !within(goal) {
        return Ok(fail(RrtStatus::GoalOutOfLimits));
    }
    if let Some(c) = model.collides(base, start) {
        return Ok(fail(RrtStatus::StartInCollision(c)));
    }
    if let Some(c) = model.collides(base, goal) {
        return Ok(fail(RrtStatus::GoalInCollision(c)));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
    let ctx = Ctx { model, base, step: params.step_rad };
    let mut raw = None;
    let mut iterations = 0;
    let mut nodes = 2;
    if model.segment_is_free(base, start, goal) {
        raw = Some(vec![*start, *goal]);
    } else {
        let mut a = Tree::new(*start);
        let mut b = Tree::new(*goal);
        // `a_is_start` tracks which tree grows from the start after the swaps.
        let mut a_is_start = true;
        while iterations < params.max_iterations {
            iterations += 1;
            let sample = Joints::from_fn(limits.len(), |i| rng.random_range(limits[i][0]..=limits[i][1]));
            let new = match ctx.extend(&mut a, &sample) {
                Extend::Trapped => None,
                Extend::Reached(i) | Extend::Advanced(i) => Some(i),
            };
            if let Some(ia) = new {
                let target = a.q[ia];
                if let Extend::Reached(ib) = ctx.connect(&mut b, &target) {
                    let mut pa = a.path_to(ia);
                    let mut pb = b.path_to(ib);
                    pb.pop(); // the meeting point is in both
                    pb.reverse();
                    pa.extend(pb);
                    if !a_is_start {
                        pa.reverse();
                    }
                    raw = Some(pa);
                    nodes = a.q.len() + b.q.len();
                    break;
                }
            }
            std::mem::swap(&mut a, &mut b);
            a_is_start = !a_is_start;
            nodes = a.q.len() + b.q.len();
        }
    }
    let Some(raw) = raw else {
        return Ok(RrtResult { iterations, nodes, ..fail(RrtStatus::BudgetExhausted) });
    };
    let raw_points = raw.len();
    let raw_length_rad = path_length(&raw);
    let path = shortcut(model, base, raw, params.shortcut_iterations, &mut rng);
    Ok(RrtResult {
        status: RrtStatus::Found,
        length_rad: path_length(&path),
        path,
        iterations,
        nodes,
        raw_points,
        raw_length_rad,
    })
}

/// Joins random pairs of path points `i < j − 1` whose straight segment is free, `iterations`
/// times (the path keeps its ends; every new edge passes [`CollisionModel::segment_is_free`]).
pub fn shortcut(
    model: &CollisionModel,
    base: &BasePose,
    mut path: Vec<Joints>,
    iterations: usize,
    rng: &mut ChaCha8Rng,
) -> Vec<Joints> {
    for _ in 0..iterations {
        if path.len() < 3 {
            break;
        }
        let i = rng.random_range(0..path.len() - 2);
        let j = rng.random_range(i + 2..path.len());
        if model.segment_is_free(base, &path[i], &path[j]) {
            path.drain(i + 1..j);
        }
    }
    path
}
