//! Where the home pose comes from, and its resolution before a run.
//!
//! Precedence, base and arm each on its own: a value **given** for the run (a command-line
//! flag, `--home-base` / `--home-deg`, or the run configuration's `[home]` table) first; then,
//! for the base, the **scene**'s (`base_home`, [`crate::task::Scene::home_override`]) over the
//! **robot**'s own; for the arm, the robot's own (its preset, the `[home]` of its robot file)
//! over the scene's `arm_home_deg` (a scene is written for one arm: its arm home is taken only
//! by a robot with none of its own, and skipped where it does not fit the arm), and where
//! neither gives one, a home **derived** from the limits ([`HomeSource::Derived`]).
//! [`crate::plan::config::resolve_home`] applies them once, before [`crate::plan::run`], so that
//! every stage (the home check, the sequence, the trajectory's start and end, the plan file)
//! sees one home; the robot remembers where each part came from ([`Robot::home_source`]).

use serde::{Deserialize, Serialize};

use super::{BasePose, Joints, Robot};
use crate::error::{Error, Location, Result};

/// Where one part of the home pose (the base's or the arm's) came from.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(tag = "from", rename_all = "lowercase")]
pub enum HomeSource {
    /// The robot's own home: its preset, the `[home]` of its robot file, or `--urdf`'s flags.
    #[default]
    Robot,
    /// A scene's key (`base_home`, `arm_home_deg`); `file` is the scene file or the built-in
    /// scenario.
    Scene {
        /// The scene file (or `built-in wing`, …).
        file: String,
        /// The key.
        field: String,
    },
    /// A key of a run configuration file (`home.base`, `home.arm_deg`).
    Config {
        /// The configuration file.
        file: String,
        /// The key.
        field: String,
    },
    /// A command-line flag (`--home-base`, `--home-deg`).
    Flag {
        /// The flag.
        flag: String,
    },
    /// Nobody gave one: each joint's zero moved into its limits (`note` says what was moved or
    /// skipped).
    Derived {
        /// How it was made.
        note: String,
    },
}

impl HomeSource {
    /// A scene's key.
    pub fn scene(file: impl Into<String>, field: &str) -> Self {
        Self::Scene { file: file.into(), field: field.into() }
    }

    /// A run configuration's key.
    pub fn config(file: impl Into<String>, field: &str) -> Self {
        Self::Config { file: file.into(), field: field.into() }
    }

    /// A command-line flag.
    pub fn flag(flag: &str) -> Self {
        Self::Flag { flag: flag.into() }
    }

    /// An error about the value this source gave, located where the user can fix it: the file
    /// and key, the flag, or (the robot's own) [`Error::BadHome`].
    fn error(&self, robot: &str, message: String) -> Error {
        match self {
            HomeSource::Robot | HomeSource::Derived { .. } => Error::BadHome { robot: robot.into(), message },
            HomeSource::Scene { file, field } | HomeSource::Config { file, field } => {
                Error::parse(Location::file(file).with_field(field), format!("the home pose {message}"))
            }
            HomeSource::Flag { flag } => Error::param(flag, format!("the home pose {message}")),
        }
    }
}

impl std::fmt::Display for HomeSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            HomeSource::Robot => write!(f, "the robot"),
            HomeSource::Scene { file, field } => write!(f, "scene `{file}` (`{field}`)"),
            HomeSource::Config { file, field } => write!(f, "`{field}` of `{file}`"),
            HomeSource::Flag { flag } => write!(f, "`{flag}`"),
            HomeSource::Derived { note } => write!(f, "derived: {note}"),
        }
    }
}

/// Where the robot's home base pose and home arm configuration came from.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct HomeSources {
    /// The base pose's.
    pub base: HomeSource,
    /// The arm configuration's.
    pub arm: HomeSource,
}

/// A home pose given in part by one layer of the precedence (either part may be absent), each
/// part with its source.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct HomeOverride {
    /// The base pose.
    pub base: Option<(BasePose, HomeSource)>,
    /// The arm configuration, radians.
    pub arm: Option<(Joints, HomeSource)>,
}

impl HomeOverride {
    /// Whether it gives neither part.
    pub fn is_empty(&self) -> bool {
        self.base.is_none() && self.arm.is_none()
    }

    /// This layer over `lower`: each part from `self` where it gives one, else from `lower`.
    pub fn over(self, lower: HomeOverride) -> Self {
        Self { base: self.base.or(lower.base), arm: self.arm.or(lower.arm) }
    }
}

/// The arm home derived where nobody gives one: each joint's zero, moved to the nearer limit
/// where zero is outside them (a Franka Panda's joint 4), and how it was made.
pub fn derived_arm_home(arm: &super::Arm) -> (Joints, HomeSource) {
    let limits = arm.limits();
    let q = Joints::from_fn(arm.dof(), |i| 0f64.clamp(limits[i][0], limits[i][1]));
    let moved: Vec<String> = arm
        .chain
        .joints
        .iter()
        .zip(q.iter())
        .filter(|(_, v)| **v != 0.0)
        .map(|(j, v)| format!("`{}` at {:.3}°", j.name, v.to_degrees()))
        .collect();
    let note = if moved.is_empty() {
        "no home given: every joint at zero".to_string()
    } else {
        format!("no home given: every joint at zero but {} (its nearer limit)", moved.join(", "))
    };
    (q, HomeSource::Derived { note })
}

impl Robot {
    /// The robot with the parts of its home that `layer` gives replaced (and their sources
    /// recorded), the arm's checked against the joint limits with an error naming the source
    /// ([`Robot::check_home_limits`]).
    ///
    /// # Example
    /// ```
    /// use reachplan::robot::{BasePose, HomeOverride, HomeSource, presets};
    ///
    /// let robot = presets::preset("vs087-ridgeback-drill")?;
    /// let layer = HomeOverride {
    ///     base: Some((BasePose::new(1.0, -2.0, 0.0), HomeSource::flag("--home-base"))),
    ///     arm: None,
    /// };
    /// let moved = robot.clone().with_home(&layer)?;
    /// assert_eq!(moved.home.base.x, 1.0);
    /// assert_eq!(moved.home.arm, robot.home.arm);
    /// assert_eq!(moved.home_source.base, HomeSource::flag("--home-base"));
    /// assert_eq!(moved.home_source.arm, HomeSource::Robot);
    /// # Ok::<(), reachplan::Error>(())
    /// ```
    pub fn with_home(mut self, layer: &HomeOverride) -> Result<Self> {
        if let Some((b, source)) = &layer.base {
            if !(b.x.is_finite() && b.y.is_finite() && b.yaw.is_finite()) {
                return Err(source.error(&self.name, "must be finite".into()));
            }
            self.home.base = *b;
            self.home_source.base = source.clone();
        }
        if let Some((a, source)) = &layer.arm {
            if a.len() != self.arm.dof() {
                let message = format!(
                    "gives {} joint values; the arm has {} joints (give its home with `--home-deg`, or \
                     `arm_deg` in a `[home]` table)",
                    a.len(),
                    self.arm.dof()
                );
                return Err(source.error(&self.name, message));
            }
            self.home.arm = *a;
            self.home_source.arm = source.clone();
        }
        self.check_home_limits()?;
        Ok(self)
    }

    /// Checks that the home configuration is within the joint limits, naming the first joint
    /// that is not and where the home came from: [`Error::BadHome`] for the robot's own home,
    /// [`Error::Parse`] at the scene's or the configuration's key, [`Error::InvalidParameter`]
    /// naming a flag. Collision at home is checked by the collision model
    /// ([`crate::motion::collision::CollisionModel::check_home`]).
    pub fn check_home_limits(&self) -> Result<()> {
        let Some(i) = self.arm.first_outside_limits(&self.home.arm) else { return Ok(()) };
        let [lo, hi] = self.arm.limits()[i];
        let message = format!(
            "puts joint `{}` at {:.3}°, outside its limits [{:.3}°, {:.3}°]",
            self.arm.chain.joints[i].name,
            self.home.arm[i].to_degrees(),
            lo.to_degrees(),
            hi.to_degrees()
        );
        Err(self.home_source.arm.error(&self.name, message))
    }
}
