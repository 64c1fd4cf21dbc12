//! The arm's chain found in the link tree: the tip link, the path from the root with fixed and
//! locked joints folded, mimic joints refused on it and placed off it, every link's frame.
//! Uses [`parse`](super::parse).

use std::collections::{HashMap, VecDeque};

use crate::error::{Error, Location, Result};
use crate::robot::chain::MAX_JOINTS;
use crate::robot::transform::Iso3;

use super::Reader;
use super::parse::{Kind, RawJoint, Tree, list};

/// The arm's chain in the tree: its joints with the fixed and locked ones before each folded into
/// its origin, the rest as the tip transform, the locks folded, the root link.
pub(super) struct ChainPath {
    /// (independent joint, its origin with the folded part).
    pub(super) joints: Vec<(usize, Iso3)>,
    pub(super) tip: Iso3,
    pub(super) locked: Vec<(String, f64)>,
    pub(super) root_link: String,
}

impl<'input> Reader<'_, 'input> {
    /// Locks name existing, independent joints, within their limits.
    pub(super) fn check_locks(&self, tree: &Tree) -> Result<()> {
        let (source, joints) = (self.source, &tree.joints);
        for (name, &v) in &self.options.lock_joints {
            let Some(&i) = tree.joint_index.get(name) else {
                let movable: Vec<&str> =
                    joints.iter().filter(|j| j.kind != Kind::Fixed).map(|j| j.name.as_str()).collect();
                return Err(Error::parse(
                    Location::file(source).with_field("lock_joints"),
                    format!("no joint named `{name}` to lock (the movable joints: {})", list(&movable)),
                ));
            };
            let j = &joints[i];
            let loc = Location::file(source).at_line(j.line).with_field("lock_joints");
            if !v.is_finite() {
                return Err(Error::parse(loc, format!("joint `{name}`: the lock value {v} is not finite")));
            }
            if !matches!(j.kind, Kind::Revolute | Kind::Continuous | Kind::Prismatic) {
                return Err(Error::parse(
                    loc,
                    format!(
                        "joint `{name}` is {}: only revolute, continuous and prismatic joints can be locked",
                        j.kind.name()
                    ),
                ));
            }
            if let Some(m) = &j.mimic {
                return Err(Error::parse(
                    loc,
                    format!("joint `{name}` mimics `{}`: lock `{}` instead", m.joint, m.joint),
                ));
            }
            if let (Kind::Revolute | Kind::Prismatic, Some([lo, hi])) = (j.kind, j.limits)
                && !(lo - 1e-12..=hi + 1e-12).contains(&v)
            {
                return Err(Error::parse(
                    loc,
                    format!("joint `{name}`: the lock value {v} is outside its limits [{lo}, {hi}]"),
                ));
            }
        }
        Ok(())
    }

    /// The tip link: the one asked for, else `tool0` or `flange`, else the one deepest link
    /// reached through six or more revolute joints (noted).
    pub(super) fn tip_link(&mut self, tree: &Tree) -> Result<String> {
        let file = || Location::file(self.source);
        if let Some(t) = &self.options.tip_link {
            if !tree.link_index.contains_key(t.as_str()) {
                return Err(Error::parse(file().with_field("tip_link"), format!("no link named `{t}`")));
            }
            self.notes.push(format!("tip link `{t}` (as asked)"));
            return Ok(t.clone());
        }
        let found: Vec<&str> =
            ["tool0", "flange"].into_iter().filter(|c| tree.link_index.contains_key(c)).collect();
        if let Some(t) = found.first() {
            self.notes.push(format!("tip link `{t}` (the first of tool0, flange found)"));
            return Ok(t.to_string());
        }
        // Links reached through revolute and fixed joints only, six or more of them revolute
        // and not mimic; the deepest of them (no such child).
        let joints = &tree.joints;
        let arm_like = |l: &str| {
            let p = tree.path_to_root(l);
            p.iter().all(|&i| joints[i].kind.rotates() || joints[i].kind == Kind::Fixed)
                && p.iter().filter(|&&i| joints[i].kind.rotates() && joints[i].mimic.is_none()).count() >= 6
        };
        let candidates: Vec<&str> = tree
            .link_names
            .iter()
            .copied()
            .filter(|l| arm_like(l))
            .filter(|l| !joints.iter().any(|j| j.parent == *l && arm_like(&j.child)))
            .collect();
        match candidates.as_slice() {
            [one] => {
                self.notes.push(format!(
                    "tip link `{one}` (no tool0 or flange: the deepest link reached through revolute joints)"
                ));
                Ok(one.to_string())
            }
            [] => Err(Error::parse(
                file(),
                "no link is reached through six revolute joints (and there is no `tool0` or `flange`)",
            )),
            many => Err(Error::parse(
                file().with_field("tip_link"),
                format!("several possible tip links ({}); name one", list(many)),
            )),
        }
    }

    /// The chain from the root to `tip_link`: fixed and locked joints folded, mimic and
    /// non-revolute joints on it refused.
    pub(super) fn chain_path(&self, tree: &Tree, tip_link: &str) -> Result<ChainPath> {
        let source = self.source;
        let joints = &tree.joints;
        let path = tree.path_to_root(tip_link);
        let root_link =
            path.first().map(|&i| joints[i].parent.clone()).unwrap_or_else(|| tip_link.to_string());
        let mut chain_joints: Vec<(usize, Iso3)> = Vec::new();
        let mut locked_on_chain = Vec::new();
        let mut pending = Iso3::IDENTITY;
        for &i in &path {
            let j = &joints[i];
            let loc = Location::file(source).at_line(j.line);
            if let Some(m) = &j.mimic {
                return Err(Error::parse(
                    Location::file(source).at_line(m.line).with_field("mimic"),
                    format!(
                        "joint `{}` on the arm's chain mimics `{}`: coupled joints on the chain (parallelogram \
                         linkages) are not supported; reachplan's arms have six or seven independent joints",
                        j.name, m.joint
                    ),
                ));
            }
            match j.kind {
                Kind::Fixed => pending = pending * j.origin,
                Kind::Revolute | Kind::Continuous => {
                    if let Some(v) = self.options.lock_joints.get(&j.name).copied() {
                        pending = pending * j.origin * j.motion(v);
                        locked_on_chain.push((j.name.clone(), v));
                    } else {
                        chain_joints.push((i, pending * j.origin));
                        pending = Iso3::IDENTITY;
                    }
                }
                other => {
                    return Err(Error::parse(
                        loc.with_field("type"),
                        format!(
                            "joint `{}` is of type `{}`; only revolute arms are supported",
                            j.name,
                            other.name()
                        ),
                    ));
                }
            }
        }
        Ok(ChainPath { joints: chain_joints, tip: pending, locked: locked_on_chain, root_link })
    }

    /// Six or [`MAX_JOINTS`] independent joints, else an error listing them (with an example
    /// lock when there are too many).
    pub(super) fn check_joint_count(&self, tree: &Tree, path: &ChainPath, tip_link: &str) -> Result<()> {
        let file = || Location::file(self.source);
        let (joints, chain_joints, root_link) = (&tree.joints, &path.joints, &path.root_link);
        let names: Vec<&str> = chain_joints.iter().map(|&(i, _)| joints[i].name.as_str()).collect();
        match chain_joints.len() {
            6 | MAX_JOINTS => Ok(()),
            n if n > MAX_JOINTS => {
                // The example: the joint nearest the middle whose range holds 0.
                let mut order: Vec<usize> = (0..n).collect();
                order.sort_by_key(|&k| (k.abs_diff(n / 2), k));
                let holds_zero = |k: &usize| {
                    let j = &joints[chain_joints[*k].0];
                    j.kind == Kind::Continuous || j.limits.is_some_and(|[lo, hi]| lo <= 0.0 && 0.0 <= hi)
                };
                let example = names[order.iter().copied().find(holds_zero).unwrap_or(n / 2)];
                Err(Error::parse(
                    file(),
                    format!(
                        "the chain from `{root_link}` to `{tip_link}` has {n} independent revolute joints ({}); \
                         reachplan plans with 6 or {MAX_JOINTS}: lock {} of them at a value, e.g. \
                         `arm.lock_joints_deg = {{ {example} = 0.0 }}` in the robot file (degrees; \
                         `UrdfOptions::lock_joints` in radians)",
                        list(&names),
                        n - MAX_JOINTS
                    ),
                ))
            }
            n => Err(Error::parse(
                file(),
                format!(
                    "the chain from `{root_link}` to `{tip_link}` has {n} independent revolute joints{}; 6 or {MAX_JOINTS} are needed",
                    if n == 0 { String::new() } else { format!(" ({})", list(&names)) }
                ),
            )),
        }
    }

    /// Every link's frame (the chain frame it rides on, its pose there), walking the tree down
    /// from the chain's root; off-chain joints placed at [`Reader::value`].
    pub(super) fn link_frames(
        &mut self,
        tree: &Tree,
        path: &ChainPath,
    ) -> Result<HashMap<String, (usize, Iso3)>> {
        let joints = &tree.joints;
        let independent: HashMap<usize, usize> =
            path.joints.iter().enumerate().map(|(k, &(i, _))| (i, k + 1)).collect();
        let mut children: HashMap<&str, Vec<usize>> = HashMap::new();
        for (i, j) in joints.iter().enumerate() {
            children.entry(j.parent.as_str()).or_default().push(i);
        }
        let mut placed: HashMap<String, (usize, Iso3)> = HashMap::new();
        placed.insert(path.root_link.clone(), (0, Iso3::IDENTITY));
        let mut queue = VecDeque::from([path.root_link.clone()]);
        while let Some(link) = queue.pop_front() {
            let (frame, pose) = placed[&link];
            for &i in children.get(link.as_str()).map(Vec::as_slice).unwrap_or(&[]) {
                let j = &joints[i];
                let at = match independent.get(&i) {
                    Some(&k) => (k, Iso3::IDENTITY),
                    None => (
                        frame,
                        pose * j.origin * j.motion(self.value(joints, &tree.joint_index, i, &independent)?),
                    ),
                };
                if placed.insert(j.child.clone(), at).is_none() {
                    queue.push_back(j.child.clone());
                }
            }
        }
        Ok(placed)
    }
}

impl<'input> Reader<'_, 'input> {
    /// The value an off-chain joint is placed at: its lock, its mimic value, else 0 (noted).
    pub(super) fn value(
        &mut self,
        joints: &[RawJoint],
        index: &HashMap<String, usize>,
        i: usize,
        independent: &HashMap<usize, usize>,
    ) -> Result<f64> {
        let mut factor = 1.0;
        let mut sum = 0.0;
        let mut k = i;
        let mut how = Vec::new();
        for _ in 0..=joints.len() {
            let j = &joints[k];
            if j.kind == Kind::Fixed {
                return Ok(0.0);
            }
            if let Some(v) = self.options.lock_joints.get(&j.name) {
                let v = factor * v + sum;
                if k != i {
                    self.notes.push(format!("joint `{}` {}: placed at {v}", joints[i].name, how.join(", ")));
                }
                return Ok(v);
            }
            match &j.mimic {
                Some(m) => {
                    how.push(format!("mimics `{}` (× {} + {})", m.joint, m.multiplier, m.offset));
                    sum += factor * m.offset;
                    factor *= m.multiplier;
                    k = index[&m.joint];
                }
                None => {
                    let why = if independent.contains_key(&k) {
                        format!("`{}` is an arm joint, which its shapes do not follow: taken as 0", j.name)
                    } else {
                        format!(
                            "`{}` is not on the arm's chain: taken as 0 (lock it to choose a value)",
                            j.name
                        )
                    };
                    if k == i {
                        self.notes.push(format!("{} joint {why}", j.kind.name()));
                    } else {
                        self.notes.push(format!(
                            "joint `{}` {}; {why}; placed at {sum}",
                            joints[i].name,
                            how.join(", ")
                        ));
                    }
                    return Ok(sum);
                }
            }
        }
        Err(Error::parse(
            Location::file(self.source).at_line(joints[i].line).with_field("mimic"),
            format!("joint `{}`: its mimic joints form a cycle", joints[i].name),
        ))
    }
}
