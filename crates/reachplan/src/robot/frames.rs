//! The frames a plan's exports name ([`Frames`]): `map`, the mobile base, the arm's own links,
//! the tool tip. Here, not in `export`, because the plan file names them too.

use super::Robot;

/// The frames the exports use.
#[derive(Debug, Clone, PartialEq)]
pub struct Frames {
    /// The scene's frame (`map`).
    pub world: String,
    /// The mobile base (`base_footprint`, prefixed by `reachplan_` until it names no link of
    /// the arm's description).
    pub base: String,
    /// The arm's links as `robot.urdf` names them: root, each joint's child, the tip.
    pub links: Vec<String>,
    /// The tool tip (`tool_tip`, prefixed as the base's), fixed in the arm's tip frame.
    pub tool: String,
    /// The arm's joint names, from the robot description.
    pub joints: Vec<String>,
}

impl Frames {
    /// The frames of `robot`.
    pub fn of(robot: &Robot) -> Self {
        let links = robot.arm.chain.urdf_link_names();
        let free = |name: &str| {
            let mut n = name.to_string();
            while links.contains(&n) || n == "map" {
                n.insert_str(0, "reachplan_");
            }
            n
        };
        Self {
            world: "map".into(),
            base: free("base_footprint"),
            tool: free("tool_tip"),
            joints: robot.arm.chain.joints.iter().map(|j| j.name.clone()).collect(),
            links,
        }
    }

    /// These frames with `prefix` before every frame of the robot's own (base, links, tool):
    /// several robots in one `/tf` tree, `map` shared. Joint names stay as the description
    /// names them (each robot's `joint_states` topic is its own).
    pub fn prefixed(&self, prefix: &str) -> Self {
        let p = |n: &String| format!("{prefix}{n}");
        Self {
            world: self.world.clone(),
            base: p(&self.base),
            links: self.links.iter().map(p).collect(),
            tool: p(&self.tool),
            joints: self.joints.clone(),
        }
    }
}
