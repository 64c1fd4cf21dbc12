//! The robot's collision geometry: one capsule per arm link and the tool's capsules.
//!
//! - **Where it comes from**: the robot description, never the robot's name. Presets carry
//!   theirs as data ([`presets`](super::presets), with the reasons for the numbers); a robot description file
//!   (TOML) may give a `[geometry]` section (see `examples/robot.toml`); a robot file naming a
//!   preset arm takes that arm's radii; anything not given falls back to
//!   [`RobotGeometry::derived`].
//! - **Shapes**: arm link `k` is a capsule from the origin of joint frame `k − 1` (the arm root
//!   for `k = 0`) to the origin of joint frame `k`, the last one to the tip frame, of radius
//!   `link_radii_m[k]` ([`LINK_NAMES`] names them). Tool capsules are segments fixed in the arm's
//!   tip (flange) frame grown by their radius; the last one holds the tool tip at its `b` end.
//!   The mobile base's box is its footprint × [`MobileBase::height_m`](super::MobileBase::height_m).
//! - **Derived default** ([`RobotGeometry::derived`]): the VS-087's link radii
//!   ([`REFERENCE_LINK_RADII_M`]) scaled by the arm's length / [`REFERENCE_ARM_LENGTH_M`]
//!   (the length being the sum of the chain's joint offsets from joint 2 out and the tip
//!   offset), and one capsule of radius [`DERIVED_TOOL_RADIUS_M`] from the flange centre to the
//!   tool tip (none when the tool tip is the flange).
//! - **Validation** ([`RobotGeometry::validate`]): every radius positive and finite, every
//!   capsule end finite, at most [`MAX_TOOL_CAPSULES`] tool capsules.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use super::{Arm, Iso3, SerialChain};
use crate::error::{Error, Result};

/// The most tool capsules a geometry may have.
pub const MAX_TOOL_CAPSULES: usize = 10;

/// The names of the six link capsules.
pub const LINK_NAMES: [&str; 6] = ["base column", "shoulder", "upper arm", "forearm", "wrist", "flange"];

/// The arm length the derived radii are scaled against: the VS-087's, m.
pub const REFERENCE_ARM_LENGTH_M: f64 = 0.905;

/// The link radii the derived ones are scaled from: the VS-087's (the preset's, see
/// [`VS087_LINK_RADII_M`](super::presets::VS087_LINK_RADII_M) for where the numbers come from), m.
pub const REFERENCE_LINK_RADII_M: [f64; 6] = [0.08, 0.07, 0.06, 0.05, 0.045, 0.04];

/// The radius of the derived tool capsule, m.
pub const DERIVED_TOOL_RADIUS_M: f64 = 0.02;

/// A capsule fixed in a frame: the segment `a`–`b` grown by `radius_m`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameCapsule {
    /// Name used in contacts.
    pub name: String,
    /// One end, m.
    pub a: DVec3,
    /// The other end, m.
    pub b: DVec3,
    /// Radius, m.
    pub radius_m: f64,
}

/// The robot's collision shapes before the margin.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotGeometry {
    /// Radii of the six link capsules, m (base column, shoulder, upper arm, forearm, wrist,
    /// flange).
    pub link_radii_m: [f64; 6],
    /// Tool capsules in the arm's tip (flange) frame; the last one holds the tool tip.
    pub tool: Vec<FrameCapsule>,
}

impl RobotGeometry {
    /// The documented default for a robot whose description gives no geometry: the link radii of
    /// [`RobotGeometry::derived_link_radii`] and the tool of [`RobotGeometry::derived_tool`].
    pub fn derived(arm: &Arm, tool: &Iso3) -> Self {
        Self { link_radii_m: Self::derived_link_radii(&arm.chain), tool: Self::derived_tool(tool) }
    }

    /// The VS-087's link radii scaled by the chain's length / [`REFERENCE_ARM_LENGTH_M`] (a chain
    /// of zero length keeps them as they are).
    pub fn derived_link_radii(chain: &SerialChain) -> [f64; 6] {
        let length = arm_length(chain);
        let s = if length > 0.0 { length / REFERENCE_ARM_LENGTH_M } else { 1.0 };
        REFERENCE_LINK_RADII_M.map(|r| r * s)
    }

    /// One capsule named `tool` of radius [`DERIVED_TOOL_RADIUS_M`] from the flange centre to the
    /// tool tip (`tool`, in the flange frame); none when the tip is within 1 µm of the flange.
    pub fn derived_tool(tool: &Iso3) -> Vec<FrameCapsule> {
        let tip = tool.translation;
        if tip.length() > 1e-6 {
            vec![FrameCapsule {
                name: "tool".into(),
                a: DVec3::ZERO,
                b: tip,
                radius_m: DERIVED_TOOL_RADIUS_M,
            }]
        } else {
            Vec::new()
        }
    }

    /// Checks every radius (positive, finite), every capsule end (finite) and the number of tool
    /// capsules (at most [`MAX_TOOL_CAPSULES`]); the error's parameter names the field
    /// (`link_radii_m`, `tool`, `tool[i].radius_m`, `tool[i].a`, `tool[i].b`, `i` from 0).
    pub fn validate(&self) -> Result<()> {
        for (k, r) in self.link_radii_m.iter().enumerate() {
            if !(r.is_finite() && *r > 0.0) {
                return Err(Error::param(
                    "link_radii_m",
                    format!("link {} ({}): must be positive and finite, got {r}", k + 1, LINK_NAMES[k]),
                ));
            }
        }
        if self.tool.len() > MAX_TOOL_CAPSULES {
            return Err(Error::param(
                "tool",
                format!("at most {MAX_TOOL_CAPSULES} tool capsules, got {}", self.tool.len()),
            ));
        }
        for (i, c) in self.tool.iter().enumerate() {
            if !(c.radius_m.is_finite() && c.radius_m > 0.0) {
                return Err(Error::param(
                    format!("tool[{i}].radius_m"),
                    format!("`{}`: must be positive and finite, got {}", c.name, c.radius_m),
                ));
            }
            for (end, p) in [("a", c.a), ("b", c.b)] {
                if !p.is_finite() {
                    return Err(Error::param(
                        format!("tool[{i}].{end}"),
                        format!("`{}`: must be finite, got {p}", c.name),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// Sum of the joint offsets (from joint 2 out) and the tip offset: an upper bound on the arm's
/// reach from joint 1.
fn arm_length(chain: &SerialChain) -> f64 {
    chain.joints.iter().skip(1).map(|j| j.origin.translation.length()).sum::<f64>()
        + chain.tip.translation.length()
}
