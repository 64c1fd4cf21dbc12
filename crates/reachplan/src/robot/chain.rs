//! Serial chains of six revolute joints (read from a URDF by [`super::urdf`]).
//!
//! Forward kinematics is a pure function of the chain and the joint vector: `T = Π origin_i ·
//! Rot(axis_i, q_i)`, then the fixed tip transform. Fixed (and locked) joints between movable ones
//! are folded into the next movable joint's origin.

use glam::{DQuat, DVec3};

use super::transform::Iso3;

/// Six joint values, radians.
pub type Joints = [f64; 6];

/// One revolute joint.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// Joint name (from the URDF, or `joint_1` … for generated chains).
    pub name: String,
    /// Transform from the parent link frame to this joint's frame at q = 0.
    pub origin: Iso3,
    /// Unit rotation axis in the joint frame.
    pub axis: DVec3,
    /// Position limits `[lower, upper]`, radians.
    pub limits: [f64; 2],
    /// Velocity limit, rad/s, when the source gives one.
    pub velocity: Option<f64>,
}

/// A chain of six revolute joints from a root link to a tip frame (the flange or `tool0`).
#[derive(Debug, Clone, PartialEq)]
pub struct SerialChain {
    /// The six joints from the root.
    pub joints: Vec<Joint>,
    /// Fixed transform from the last joint's frame to the tip frame.
    pub tip: Iso3,
    /// Name of the root link.
    pub root_link: String,
    /// Name of the tip link.
    pub tip_link: String,
}

impl SerialChain {
    /// Forward kinematics of the tip frame in the root frame.
    pub fn fk(&self, q: &Joints) -> Iso3 {
        let mut t = Iso3::IDENTITY;
        for (j, &qi) in self.joints.iter().zip(q) {
            t = t * j.origin * Iso3::from_rotation(DQuat::from_axis_angle(j.axis, qi));
        }
        t * self.tip
    }

    /// The frames of the six joint (child link) frames, then the tip frame, in the root frame.
    pub fn link_frames(&self, q: &Joints) -> [Iso3; 7] {
        let mut out = [Iso3::IDENTITY; 7];
        let mut t = Iso3::IDENTITY;
        for (i, (j, &qi)) in self.joints.iter().zip(q).enumerate() {
            t = t * j.origin * Iso3::from_rotation(DQuat::from_axis_angle(j.axis, qi));
            out[i] = t;
        }
        out[6] = t * self.tip;
        out
    }

    /// Joint axes (unit, root frame) and the joint frame origins (points on the axes) at `q`.
    pub fn axes(&self, q: &Joints) -> [(DVec3, DVec3); 6] {
        let frames = self.link_frames(q);
        std::array::from_fn(|i| (frames[i].transform_vector(self.joints[i].axis), frames[i].translation))
    }

    /// Geometric Jacobian of the tip (rows: linear velocity, angular velocity) at `q`.
    pub fn jacobian(&self, q: &Joints) -> [[f64; 6]; 6] {
        let frames = self.link_frames(q);
        let pe = frames[6].translation;
        let mut jac = [[0.0; 6]; 6];
        for i in 0..6 {
            let a = frames[i].transform_vector(self.joints[i].axis);
            let v = a.cross(pe - frames[i].translation);
            for r in 0..3 {
                jac[r][i] = v[r];
                jac[r + 3][i] = a[r];
            }
        }
        jac
    }

    /// The position limits of every joint.
    pub fn limits(&self) -> [[f64; 2]; 6] {
        std::array::from_fn(|i| self.joints[i].limits)
    }
}

impl SerialChain {
    /// The links of [`SerialChain::to_urdf`]'s text: the root, the child of each of the six
    /// joints, then the tip. The joints' children are `link_1` … `link_6`, with a longer prefix
    /// where one of those is the root's or the tip's own name (a chain read up to `link_6` has
    /// tip `link_6`).
    pub fn urdf_link_names(&self) -> [String; 8] {
        let mut prefix = "link_".to_string();
        while (1..=6).any(|i| [&self.root_link, &self.tip_link].contains(&&format!("{prefix}{i}"))) {
            prefix.insert_str(0, "rp_");
        }
        std::array::from_fn(|i| match i {
            0 => self.root_link.clone(),
            7 => self.tip_link.clone(),
            i => format!("{prefix}{i}"),
        })
    }

    /// The chain as URDF text (kinematics only): root link, six revolute joints with their
    /// limits, and the tip link. Reading it back gives the same forward kinematics.
    pub fn to_urdf(&self, robot_name: &str, velocity: &[f64; 6]) -> String {
        let f = |v: [f64; 3]| format!("{} {} {}", v[0], v[1], v[2]);
        let mut s = format!(
            "<?xml version=\"1.0\"?>\n<!-- written by reachplan: kinematic chain only -->\n<robot name=\"{}\">\n",
            xml_escape(robot_name)
        );
        let links = self.urdf_link_names();
        let link = |i: usize| links[i].clone();
        for name in &links {
            s += &format!("  <link name=\"{}\"/>\n", xml_escape(name));
        }
        for (i, j) in self.joints.iter().enumerate() {
            s += &format!(
                "  <joint name=\"{}\" type=\"revolute\">\n    <parent link=\"{}\"/>\n    <child link=\"{}\"/>\n    \
                 <origin xyz=\"{}\" rpy=\"{}\"/>\n    <axis xyz=\"{}\"/>\n    \
                 <limit lower=\"{}\" upper=\"{}\" velocity=\"{}\" effort=\"0\"/>\n  </joint>\n",
                xml_escape(&j.name),
                xml_escape(&link(i)),
                xml_escape(&link(i + 1)),
                f(j.origin.xyz()),
                f(j.origin.rpy()),
                f(j.axis.to_array()),
                j.limits[0],
                j.limits[1],
                velocity[i]
            );
        }
        s += &format!(
            "  <joint name=\"tip\" type=\"fixed\">\n    <parent link=\"{}\"/>\n    <child link=\"{}\"/>\n    \
             <origin xyz=\"{}\" rpy=\"{}\"/>\n  </joint>\n</robot>\n",
            xml_escape(&link(6)),
            xml_escape(&self.tip_link),
            f(self.tip.xyz()),
            f(self.tip.rpy())
        );
        s
    }
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}
