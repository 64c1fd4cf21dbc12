//! The library's one error type.
//!
//! Every variant carries what a user needs to fix the input: the file, the line and the field where
//! there is one, or the names of the offending items.

use std::fmt;
use std::path::{Path, PathBuf};

/// Where in an input something went wrong.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Location {
    /// File name (or a description such as `<built-in vs087 URDF>`).
    pub file: String,
    /// 1-based line, if known.
    pub line: Option<usize>,
    /// Column name, field or key, if known.
    pub field: Option<String>,
}

impl Location {
    /// A location naming only a file.
    pub fn file(file: impl Into<String>) -> Self {
        Self { file: file.into(), line: None, field: None }
    }

    /// The same location at a line.
    pub fn at_line(mut self, line: usize) -> Self {
        self.line = Some(line);
        self
    }

    /// The same location at a field.
    pub fn with_field(mut self, field: impl Into<String>) -> Self {
        self.field = Some(field.into());
        self
    }
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
        }
        if let Some(field) = &self.field {
            write!(f, ": field `{field}`")?;
        }
        Ok(())
    }
}

/// The library's error type.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A file could not be read or written.
    #[error("{}: {io}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error (shown in the message, not chained, so it is printed once).
        io: std::io::Error,
    },
    /// An input file is malformed.
    #[error("{location}: {message}")]
    Parse {
        /// Where.
        location: Location,
        /// What is wrong.
        message: String,
    },
    /// A parameter is out of its valid range.
    #[error("invalid parameter `{name}`: {message}")]
    InvalidParameter {
        /// Parameter name, with its unit suffix.
        name: String,
        /// What is wrong.
        message: String,
    },
    /// A robot model is inconsistent (inverted limits, wrong joint count, …).
    #[error("robot `{robot}`: {message}")]
    InvalidRobot {
        /// The robot's name.
        robot: String,
        /// What is wrong.
        message: String,
    },
    /// A robot lacks the velocity or acceleration limits that timing its moves needs (a
    /// URDF gives no acceleration limits; older URDFs no velocities).
    #[error("robot `{robot}` {message}")]
    MissingRates {
        /// The robot's name.
        robot: String,
        /// What it lacks, what needs it and how to give it.
        message: String,
    },
    /// A preset or scenario name is not known.
    #[error("unknown {kind} `{name}` (known: {})", known.join(", "))]
    UnknownName {
        /// `robot`, `scenario`, …
        kind: &'static str,
        /// The name asked for.
        name: String,
        /// The names that exist.
        known: Vec<String>,
    },
    /// Some targets cannot be reached (and the run does not allow it).
    #[error(
        "{} of {total} targets cannot be reached: {}; pass --allow-unreachable to plan the rest{}",
        targets.len(),
        listed(targets, |t| format!("{} ({})", t.name, t.why)),
        robot_hint.as_deref().map(|h| format!(" ({h})")).unwrap_or_default()
    )]
    UnreachableTargets {
        /// How many targets the task has.
        total: usize,
        /// The unreachable ones, ascending, with their reasons.
        targets: Vec<UnreachableTarget>,
        /// What the robot lacks that may be why (no mount, no tool, no mobile base), if anything.
        robot_hint: Option<String>,
    },
    /// The base footprint overlaps an obstacle or the workpiece at every yaw of every floor point.
    #[error(
        "all {points} points of the floor grid are blocked: the base footprint overlaps an obstacle or the \
         workpiece at every yaw"
    )]
    BlockedFloor {
        /// Points of the floor grid.
        points: usize,
    },
    /// The cover has uncoverable rows: targets that the bigraph reaches only from floor points
    /// where no yaw clears the footprint.
    #[error("where the footprint clears the obstacles, no floor point reaches: {}", targets.join(", "))]
    InfeasibleCover {
        /// The targets' names.
        targets: Vec<String>,
    },
    /// A target of a cluster has no accepted (collision-free, within limits) configuration from
    /// its cluster's base pose.
    #[error("target `{target}` has no accepted IK configuration from its cluster's base")]
    NoConfiguration {
        /// The target's name.
        target: String,
    },
    /// A target none of whose accepted configurations passed the sequence's full test (its
    /// drilling line planned and free).
    #[error(
        "target `{target}`: no configuration from its cluster's base has a drilling line the motion can take (the last refused: {why})"
    )]
    NoCheckedConfiguration {
        /// The target's name.
        target: String,
        /// Why its last configuration was refused.
        why: String,
    },
    /// Moves of the motion stage that could not be planned collision-free (and the run does not
    /// allow a partial plan). Nothing that looks like a plan is written.
    #[error(
        "{} move(s) could not be planned collision-free: {}; no trajectory was written (pass --allow-partial \
         to write the plan with these moves marked unplanned)",
        moves.len(),
        listed(moves, |m| format!("[{m}]"))
    )]
    UnplannedMoves {
        /// The moves, in execution order: which move, and why.
        moves: Vec<String>,
    },
    /// An output file could not be encoded.
    #[error("{file}: {message}")]
    Export {
        /// The file's name.
        file: String,
        /// What went wrong.
        message: String,
    },
    /// The robot's home pose is unusable: outside a joint's limits, or in collision.
    #[error("robot `{robot}`: the home pose {message}")]
    BadHome {
        /// The robot's name.
        robot: String,
        /// What is wrong, naming the joint or the colliding pair.
        message: String,
    },
    /// A chain claimed (or tested) to be an OPW arm is not one.
    #[error("`{robot}` is not an OPW arm: {reason}")]
    NotOpw {
        /// The robot's name.
        robot: String,
        /// Which structural condition or FK check failed.
        reason: String,
    },
    /// A chain claimed to have the UR geometry (J2 ∥ J3 ∥ J4, J5 and J6 intersecting) does not.
    #[error("`{robot}` does not have the UR geometry (J2 ∥ J3 ∥ J4, J5 meeting J6): {reason}")]
    NotUr {
        /// The robot's name.
        robot: String,
        /// Which structural condition or FK check failed.
        reason: String,
    },
}

/// Why a target cannot be planned.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "reason", rename_all = "snake_case")]
pub enum Unreachable {
    /// The polar angle lies outside every database band.
    PolarOutsideBands {
        /// The target's polar angle, degrees.
        polar_deg: f64,
    },
    /// The height lies outside the region's `[Z_min, Z_max]`.
    HeightOutsideRegion {
        /// The tool tip's height, m.
        z_m: f64,
        /// The region's range, m.
        range_m: [f64; 2],
    },
    /// No floor point of the grid reaches it (or all that do are blocked by obstacles).
    NoFloorPoint,
    /// The region promised reach, but IK fails from every candidate base pose.
    NoIkSolution,
    /// IK reaches it, but from every candidate base pose each configuration collides (the
    /// margins kept) or, with the drilling cycle, cannot reach the hole from its pre-pose.
    NoFreeConfiguration,
}

impl fmt::Display for Unreachable {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Unreachable::PolarOutsideBands { polar_deg } => {
                write!(f, "polar angle {polar_deg:.1}° is outside every database band")
            }
            Unreachable::HeightOutsideRegion { z_m, range_m } => {
                write!(
                    f,
                    "height {z_m:.3} m is outside the region's [{:.3}, {:.3}] m",
                    range_m[0], range_m[1]
                )
            }
            Unreachable::NoFloorPoint => write!(f, "no free floor point of the grid reaches it"),
            Unreachable::NoIkSolution => write!(f, "no IK solution from any candidate base pose"),
            Unreachable::NoFreeConfiguration => write!(
                f,
                "no configuration from any candidate base pose keeps the collision margins \
                 (or reaches the hole straight from its pre-pose)"
            ),
        }
    }
}

/// One unreachable target and why.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct UnreachableTarget {
    /// Target index.
    pub target: usize,
    /// Target name.
    pub name: String,
    /// Why.
    #[serde(flatten)]
    pub why: Unreachable,
}

/// How many culprits an error message lists before it says how many more there are.
const SHOWN: usize = 20;

/// `a, b, c and 3 more`: the first [`SHOWN`] items of a list.
fn listed<T>(items: &[T], show: impl Fn(&T) -> String) -> String {
    let shown: Vec<String> = items.iter().take(SHOWN).map(show).collect();
    let more = if items.len() > SHOWN { format!(" and {} more", items.len() - SHOWN) } else { String::new() };
    format!("{}{more}", shown.join(", "))
}

/// The library's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// A parse error at a location.
    pub fn parse(location: Location, message: impl Into<String>) -> Self {
        Error::Parse { location, message: message.into() }
    }

    /// An I/O error on a path.
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        Error::Io { path: path.to_path_buf(), io: source }
    }

    /// An invalid parameter.
    pub fn param(name: impl Into<String>, message: impl Into<String>) -> Self {
        Error::InvalidParameter { name: name.into(), message: message.into() }
    }
}
