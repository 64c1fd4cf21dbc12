//! How each hole is drilled: the canned cycle ([`DrillCycle`]) and, per visit of a plan, the
//! cycle with its numbers ([`VisitCycle`]). The motion stage times the cycles
//! ([`crate::motion::trajectory`]); the plan file names each visit's.

use serde::{Deserialize, Serialize};

/// The drilling cycle at each visit, after the machine tools' canned cycles: from the pre-pose
/// (`standoff_m` before the surface) rapid along the hole's axis to the R-plane
/// (`motion.r_plane_m` above the surface), feed at `motion.approach_speed_m_s`
/// to the hole's depth (`motion.depth_m` below it), dwell (`motion.dwell_s`),
/// and back to the pre-pose.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DrillCycle {
    /// No cycle: point-to-point visits at the standoff (the paper's composition).
    Off,
    /// G81: feed to depth, rapid retract.
    #[default]
    Drill,
    /// G82: as `drill`, with the dwell at the bottom required (`dwell_s` > 0).
    Dwell,
    /// G83: feed in pecks of `motion.peck_m`, back to the R-plane at rapid after each,
    /// rapid down to the last depth; rapid retract.
    Peck,
    /// G85: feed to depth, feed back to the R-plane, then rapid.
    Ream,
}

crate::choice!(DrillCycle, "drilling cycle", {
    Off => "off" ["false", "no", "none"]: "Point-to-point visits at the standoff (the paper's composition)",
    Drill => "drill" ["on", "true", "yes", "g81"]: "Rapid to the R-plane, feed to depth, rapid retract (G81)",
    Dwell => "dwell" ["g82"]: "As drill, with a dwell at the bottom (dwell_s > 0; G82)",
    Peck => "peck" ["g83"]: "Feed in pecks of peck_m, back to the R-plane after each (G83)",
    Ream => "ream" ["g85"]: "Feed to depth and back to the R-plane, then rapid (G85)",
});

impl DrillCycle {
    /// Whether visits have a cycle (anything but [`DrillCycle::Off`]).
    pub fn is_on(self) -> bool {
        self != DrillCycle::Off
    }
}

/// A visit's drilling cycle as planned (each visit's `cycle` in the plan file).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VisitCycle {
    /// The cycle (`drill`, `dwell`, `peck`, `ream`).
    pub kind: DrillCycle,
    /// The R-plane's clearance above the surface, m.
    pub r_plane_m: f64,
    /// The hole's depth below the surface, m.
    pub depth_m: f64,
    /// The feed, m/s.
    pub feed_m_s: f64,
    /// Each peck's depth, m (pecking only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub peck_m: Option<f64>,
    /// The dwell at the bottom, s.
    pub dwell_s: f64,
}

/// A [`DrillCycle`] from its name or, as configuration files before the canned cycles wrote
/// it, a boolean (`true`: [`DrillCycle::Drill`], `false`: [`DrillCycle::Off`]).
pub(crate) fn drill_cycle_or_bool<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> std::result::Result<DrillCycle, D::Error> {
    #[derive(Deserialize)]
    #[serde(untagged)]
    enum Either {
        Bool(bool),
        Name(String),
    }
    match Either::deserialize(d)? {
        Either::Bool(on) => Ok(if on { DrillCycle::Drill } else { DrillCycle::Off }),
        Either::Name(name) => name.parse().map_err(serde::de::Error::custom),
    }
}
