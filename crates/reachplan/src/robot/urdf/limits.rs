//! The chain's joints with their position limits (a continuous joint's ±2π) and, where required,
//! the velocity from the URDF. Uses [`parse`](super::parse).

use crate::error::{Error, Location, Result};
use crate::robot::chain::Joint;

use super::Reader;
use super::chain::ChainPath;
use super::parse::{Kind, Tree};

impl<'input> Reader<'_, 'input> {
    /// The chain's joints with their limits: a continuous joint's ±2π, a revolute joint's own
    /// (required), its velocity when the options require it.
    pub(super) fn chain_joints(&self, tree: &Tree, path: &ChainPath) -> Result<Vec<Joint>> {
        let source = self.source;
        let mut out = Vec::new();
        for &(i, origin) in &path.joints {
            let j = &tree.joints[i];
            let loc = Location::file(source).at_line(j.line);
            let limits = match (j.kind, j.limits) {
                (Kind::Continuous, _) => [-2.0 * std::f64::consts::PI, 2.0 * std::f64::consts::PI],
                (_, Some(l)) => l,
                _ => {
                    return Err(Error::parse(
                        loc.with_field("limit"),
                        format!("revolute joint `{}` has no lower/upper limit", j.name),
                    ));
                }
            };
            if self.options.velocity_required && j.velocity.is_none() {
                return Err(Error::parse(
                    Location::file(source)
                        .at_line(j.limit_line.unwrap_or(j.line))
                        .with_field("limit.velocity"),
                    format!(
                        "joint `{}` gives no velocity in its <limit>: add it there, or give the arm's \
                         velocity limits (`arm.velocity_limits_deg_s` in the robot file)",
                        j.name
                    ),
                ));
            }
            out.push(Joint { name: j.name.clone(), origin, axis: j.axis, limits, velocity: j.velocity });
        }
        Ok(out)
    }
}
