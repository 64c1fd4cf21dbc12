//! Serial chains of six (or seven) revolute joints (read from a URDF by [`super::urdf`]).
//!
//! Forward kinematics is a pure function of the chain and the joint vector: `T = Π origin_i ·
//! Rot(axis_i, q_i)`, then the fixed tip transform. Fixed (and locked) joints between movable ones
//! are folded into the next movable joint's origin.

use glam::{DQuat, DVec3};

use super::transform::Iso3;

/// The most joints an arm may have (a redundant 7-axis arm: Panda, iiwa, SIA, Gen3).
pub const MAX_JOINTS: usize = 7;

/// One value per arm joint (radians, rad/s, …): six for a 6-axis arm, seven for a redundant one.
///
/// A small copyable vector: it reads and writes as a slice of its length (`q[i]`, `q.iter()`,
/// `q.len()`), and is made from an array (`Joints::from([0.0; 6])`) or a slice
/// ([`Joints::from_slice`]). The unused capacity is always zero, so equality and hashing of
/// bytes see only the values. It serialises as a list of its values.
#[derive(Clone, Copy, PartialEq, Default)]
pub struct Joints {
    len: u8,
    values: [f64; MAX_JOINTS],
}

impl Joints {
    /// `n` zeros (`n` ≤ [`MAX_JOINTS`]).
    pub fn zeros(n: usize) -> Self {
        assert!(n <= MAX_JOINTS, "{n} joints: at most {MAX_JOINTS}");
        Self { len: n as u8, values: [0.0; MAX_JOINTS] }
    }

    /// The values of a slice (at most [`MAX_JOINTS`] of them).
    pub fn from_slice(v: &[f64]) -> Self {
        let mut out = Self::zeros(v.len());
        out.values[..v.len()].copy_from_slice(v);
        out
    }

    /// The first `n` of `values`, whose others are zero (as [`Joints::padded`] gives them).
    pub(crate) fn from_padded(values: [f64; MAX_JOINTS], n: usize) -> Self {
        debug_assert!(n <= MAX_JOINTS && values[n..].iter().all(|v| *v == 0.0));
        Self { len: n as u8, values }
    }

    /// `n` values `f(0)`, …, `f(n − 1)`.
    pub fn from_fn(n: usize, mut f: impl FnMut(usize) -> f64) -> Self {
        let mut out = Self::zeros(n);
        for i in 0..n {
            out.values[i] = f(i);
        }
        out
    }

    /// `f` applied to each value.
    pub fn map(&self, mut f: impl FnMut(f64) -> f64) -> Self {
        Self::from_fn(self.len(), |i| f(self[i]))
    }

    /// `f` applied to each pair of values of `self` and `other` (of the same length).
    pub fn zip_map(&self, other: &Joints, mut f: impl FnMut(f64, f64) -> f64) -> Self {
        debug_assert_eq!(self.len(), other.len());
        Self::from_fn(self.len(), |i| f(self[i], other[i]))
    }

    /// The values as a slice.
    pub fn as_slice(&self) -> &[f64] {
        &self.values[..self.len as usize]
    }
}

impl std::ops::Deref for Joints {
    type Target = [f64];
    fn deref(&self) -> &[f64] {
        &self.values[..self.len as usize]
    }
}

impl std::ops::DerefMut for Joints {
    fn deref_mut(&mut self) -> &mut [f64] {
        &mut self.values[..self.len as usize]
    }
}

impl Joints {
    /// The values padded with zeros to [`MAX_JOINTS`] (for fixed-size numerical kernels; the
    /// padding stays zero through linear operations).
    pub fn padded(&self) -> [f64; MAX_JOINTS] {
        self.values
    }
}

impl<const N: usize> From<[f64; N]> for Joints {
    fn from(v: [f64; N]) -> Self {
        Self::from_slice(&v)
    }
}

impl IntoIterator for Joints {
    type Item = f64;
    type IntoIter = std::iter::Take<std::array::IntoIter<f64, MAX_JOINTS>>;
    fn into_iter(self) -> Self::IntoIter {
        self.values.into_iter().take(self.len as usize)
    }
}

impl<'a> IntoIterator for &'a Joints {
    type Item = &'a f64;
    type IntoIter = std::slice::Iter<'a, f64>;
    fn into_iter(self) -> Self::IntoIter {
        self.as_slice().iter()
    }
}

impl std::fmt::Debug for Joints {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.as_slice().fmt(f)
    }
}

impl serde::Serialize for Joints {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        self.as_slice().serialize(s)
    }
}

impl<'de> serde::Deserialize<'de> for Joints {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        let v = Vec::<f64>::deserialize(d)?;
        if v.len() > MAX_JOINTS {
            return Err(serde::de::Error::custom(format!("{} joint values: at most {MAX_JOINTS}", v.len())));
        }
        Ok(Self::from_slice(&v))
    }
}

/// One revolute joint.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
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

/// A chain of six (or seven) revolute joints from a root link to a tip frame (the flange or `tool0`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SerialChain {
    /// The joints from the root.
    pub joints: Vec<Joint>,
    /// Fixed transform from the last joint's frame to the tip frame.
    pub tip: Iso3,
    /// Name of the root link.
    pub root_link: String,
    /// Name of the tip link.
    pub tip_link: String,
}

/// The joint (child link) frames of a chain at some `q`, root first, then the tip frame: `n + 1`
/// frames for `n` joints (a slice of them by deref; [`LinkFrames::tip`] is the last).
#[derive(Debug, Clone, Copy)]
pub struct LinkFrames {
    len: u8,
    frames: [Iso3; MAX_JOINTS + 1],
}

impl LinkFrames {
    /// The tip frame.
    pub fn tip(&self) -> Iso3 {
        self.frames[self.len as usize - 1]
    }
}

impl std::ops::Deref for LinkFrames {
    type Target = [Iso3];
    fn deref(&self) -> &[Iso3] {
        &self.frames[..self.len as usize]
    }
}

impl SerialChain {
    /// The number of joints (6, or 7 for a redundant arm).
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// Forward kinematics of the tip frame in the root frame.
    pub fn fk(&self, q: &Joints) -> Iso3 {
        let mut t = Iso3::IDENTITY;
        for (j, &qi) in self.joints.iter().zip(q) {
            t = t * j.origin * Iso3::from_rotation(DQuat::from_axis_angle(j.axis, qi));
        }
        t * self.tip
    }

    /// The frames of the joint (child link) frames, then the tip frame, in the root frame.
    pub fn link_frames(&self, q: &Joints) -> LinkFrames {
        let n = self.joints.len();
        let mut out = LinkFrames { len: (n + 1) as u8, frames: [Iso3::IDENTITY; MAX_JOINTS + 1] };
        let mut t = Iso3::IDENTITY;
        for (i, (j, &qi)) in self.joints.iter().zip(q).enumerate() {
            t = t * j.origin * Iso3::from_rotation(DQuat::from_axis_angle(j.axis, qi));
            out.frames[i] = t;
        }
        out.frames[n] = t * self.tip;
        out
    }

    /// Joint axes (unit, root frame) and the joint frame origins (points on the axes) at `q`, for
    /// the first six joints (the analytic solvers' chains have six).
    pub fn axes(&self, q: &Joints) -> [(DVec3, DVec3); 6] {
        let frames = self.link_frames(q);
        std::array::from_fn(|i| (frames[i].transform_vector(self.joints[i].axis), frames[i].translation))
    }

    /// Geometric Jacobian of the tip (rows: linear velocity, angular velocity) at `q`, of a
    /// six-joint chain.
    pub fn jacobian(&self, q: &Joints) -> [[f64; 6]; 6] {
        let frames = self.link_frames(q);
        let pe = frames.tip().translation;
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
    pub fn limits(&self) -> Vec<[f64; 2]> {
        self.joints.iter().map(|j| j.limits).collect()
    }
}

impl SerialChain {
    /// The links of [`SerialChain::to_urdf`]'s text: the root, the child of each joint, then
    /// the tip. The joints' children are `link_1` … `link_n`, with a longer prefix where one of
    /// those is the root's or the tip's own name (a chain read up to `link_6` has tip `link_6`).
    pub fn urdf_link_names(&self) -> Vec<String> {
        let n = self.joints.len();
        let mut prefix = "link_".to_string();
        while (1..=n).any(|i| [&self.root_link, &self.tip_link].contains(&&format!("{prefix}{i}"))) {
            prefix.insert_str(0, "rp_");
        }
        (0..n + 2)
            .map(|i| match i {
                0 => self.root_link.clone(),
                i if i == n + 1 => self.tip_link.clone(),
                i => format!("{prefix}{i}"),
            })
            .collect()
    }

    /// The chain as URDF text (kinematics only): root link, the revolute joints with their
    /// limits (the velocity from `velocity`, else the joint's own, else none), and the tip
    /// link. Reading it back gives the same forward kinematics.
    pub fn to_urdf(&self, robot_name: &str, velocity: Option<&Joints>) -> String {
        let mut s = format!(
            "<?xml version=\"1.0\"?>\n<!-- written by reachplan: kinematic chain only -->\n<robot name=\"{}\">\n",
            xml_escape(robot_name)
        );
        for name in &self.urdf_link_names() {
            s += &format!("  <link name=\"{}\"/>\n", xml_escape(name));
        }
        s += &self.urdf_joints(velocity);
        s + "</robot>\n"
    }

    /// The `<joint>` elements of [`SerialChain::to_urdf`]: the revolute joints, then the fixed
    /// `tip` joint, between the links of [`SerialChain::urdf_link_names`].
    pub fn urdf_joints(&self, velocity: Option<&Joints>) -> String {
        let f = |v: [f64; 3]| format!("{} {} {}", v[0], v[1], v[2]);
        let links = self.urdf_link_names();
        let link = |i: usize| links[i].clone();
        let mut s = String::new();
        for (i, j) in self.joints.iter().enumerate() {
            s += &format!(
                "  <joint name=\"{}\" type=\"revolute\">\n    <parent link=\"{}\"/>\n    <child link=\"{}\"/>\n    \
                 <origin xyz=\"{}\" rpy=\"{}\"/>\n    <axis xyz=\"{}\"/>\n    \
                 <limit lower=\"{}\" upper=\"{}\"{} effort=\"0\"/>\n  </joint>\n",
                xml_escape(&j.name),
                xml_escape(&link(i)),
                xml_escape(&link(i + 1)),
                f(j.origin.xyz()),
                f(j.origin.rpy()),
                f(j.axis.to_array()),
                j.limits[0],
                j.limits[1],
                velocity.map(|v| v[i]).or(j.velocity).map_or(String::new(), |v| format!(" velocity=\"{v}\""))
            );
        }
        s + &format!(
            "  <joint name=\"tip\" type=\"fixed\">\n    <parent link=\"{}\"/>\n    <child link=\"{}\"/>\n    \
             <origin xyz=\"{}\" rpy=\"{}\"/>\n  </joint>\n",
            xml_escape(&link(self.joints.len())),
            xml_escape(&self.tip_link),
            f(self.tip.xyz()),
            f(self.tip.rpy())
        )
    }
}

/// `s` with XML's special characters escaped (for attribute values).
pub fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}
