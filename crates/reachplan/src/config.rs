//! Run configuration files (TOML): the task, the robot and every parameter of every stage.
//!
//! `reachplan init` writes [`TEMPLATE`], an annotated file with every default; `reachplan plan
//! --config FILE` runs one. Relative paths resolve against the file's folder. Unknown keys are
//! errors naming the key.
//!
//! The home pose: a top-level `[home]` table (`base = [x_m, y_m, yaw_deg]`, `arm_deg = [six
//! joints]`, either key optional) overrides the scene's `base_home` / `arm_home_deg`, which
//! override the robot's own home (its preset, the `[home]` of its robot file), base and arm
//! each on its own ([`crate::robot::home`]). [`RunConfig::robot_at_home`] resolves it.

use serde::Deserialize;
use std::path::{Path, PathBuf};

use crate::compare::Method;
use crate::error::{Error, Location, Result};
use crate::plan::PlanConfig;
use crate::plan::config::MOVED_KEYS;
use crate::plan::config::resolve_home;
use crate::robot::{BasePose, HomeOverride, HomeSource, Joints, MAX_JOINTS, Robot, description, presets};
use crate::task::{Task, scenarios};

/// The annotated template `reachplan init` writes (every value is the default).
pub const TEMPLATE: &str = include_str!("../../../examples/reachplan.toml");

/// The task: a built-in scenario or files.
#[derive(Debug, Clone, PartialEq, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct TaskSpec {
    /// `wing`, `wing-one-side` or `panel`.
    pub scenario: Option<String>,
    /// Targets of the `panel` scenario.
    pub panel_targets: Option<usize>,
    /// A targets file (CSV or JSON).
    pub targets: Option<PathBuf>,
    /// A scene file (JSON).
    pub scene: Option<PathBuf>,
}

/// The robot: a preset or a robot description file.
#[derive(Debug, Clone, PartialEq, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// A preset name.
    pub preset: Option<String>,
    /// A robot description file (TOML).
    pub file: Option<PathBuf>,
}

/// The run's home (`[home]`): each key, where given, over the scene's and the robot's.
#[derive(Debug, Clone, PartialEq, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct HomeTable {
    /// Base `[x_m, y_m, yaw_deg]`.
    pub base: Option<[f64; 3]>,
    /// Arm joints, degrees.
    pub arm_deg: Option<Vec<f64>>,
}

/// A run configuration.
#[derive(Debug, Clone, PartialEq, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RunConfig {
    /// The placement method (a top-level key, above `[task]`).
    #[serde(default)]
    pub method: Method,
    /// The task.
    #[serde(default)]
    pub task: TaskSpec,
    /// The robot.
    #[serde(default)]
    pub robot: RobotSpec,
    /// The home pose, over the scene's and the robot's.
    #[serde(default)]
    pub home: HomeTable,
    /// Every stage's parameters.
    #[serde(default)]
    pub plan: PlanConfig,
    #[serde(skip)]
    dir: PathBuf,
    #[serde(skip)]
    source: String,
}

/// Puts an error that names no file at a key of the configuration file.
fn at(source: &str, key: &str) -> impl Fn(Error) -> Error {
    let l = Location::file(source).with_field(key);
    move |e| match e {
        Error::Io { .. } | Error::Parse { .. } => e,
        Error::InvalidParameter { message, .. } => Error::parse(l.clone(), message),
        other => Error::parse(l.clone(), other.to_string()),
    }
}

/// Puts a parameter error of the `[plan]` table at its key (`plan.motion.sample_dt_s`).
fn at_plan(source: &str) -> impl Fn(Error) -> Error {
    move |e| match e {
        Error::InvalidParameter { name, message } => {
            Error::parse(Location::file(source).with_field(format!("plan.{name}")), message)
        }
        other => at(source, "plan")(other),
    }
}

/// A key of the flat `[plan]` table of reachplan 0.1 is an error saying where it went
/// ([`MOVED_KEYS`]), at its line.
fn moved_key(text: &str, source: &str) -> Result<()> {
    let mut in_plan = false;
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.starts_with('[') {
            in_plan = line.trim_end_matches(|c: char| c != ']') == "[plan]";
            continue;
        }
        let Some((key, value)) = line.split_once('=') else { continue };
        let (key, value) = (key.trim(), value.trim());
        if !in_plan || value.starts_with('{') {
            continue;
        }
        if let Some((_, to)) = MOVED_KEYS.iter().find(|(old, _)| *old == key) {
            return Err(Error::parse(
                Location::file(source).at_line(i + 1).with_field(format!("plan.{key}")),
                format!(
                    "this key moved to {to} (the [plan] table has one sub-table per stage; `reachplan init` writes the new layout)"
                ),
            ));
        }
    }
    Ok(())
}

impl RunConfig {
    /// Parses TOML (`source` names it in errors, `dir` resolves relative paths).
    pub fn parse(text: &str, source: &str, dir: &Path) -> Result<Self> {
        // Syntax first, then keys of the old layout, then the typed fields.
        toml::from_str::<toml::Table>(text).map_err(|e| crate::io::toml_error(&e, text, source))?;
        moved_key(text, source)?;
        let mut c: RunConfig = toml::from_str(text).map_err(|e| crate::io::toml_error(&e, text, source))?;
        c.dir = dir.to_path_buf();
        c.source = source.to_string();
        // Every parameter is checked now, before any database is built.
        c.plan.validate().map_err(at_plan(source))?;
        if let Some(name) = &c.task.scenario
            && !scenarios::SCENARIOS.contains(&name.as_str())
        {
            return Err(Error::parse(
                Location::file(source).with_field("task.scenario"),
                format!("unknown scenario `{name}` (known: {})", scenarios::SCENARIOS.join(", ")),
            ));
        }
        if c.task.scenario.is_some() && (c.task.targets.is_some() || c.task.scene.is_some()) {
            return Err(Error::parse(
                Location::file(source).with_field("task"),
                "give a scenario or targets + scene, not both",
            ));
        }
        if c.task.targets.is_some() != c.task.scene.is_some() {
            return Err(Error::parse(
                Location::file(source).with_field("task"),
                "targets and scene go together",
            ));
        }
        let base: &[f64] = c.home.base.as_ref().map_or(&[], |v| v.as_slice());
        let arm: &[f64] = c.home.arm_deg.as_ref().map_or(&[], |v| v.as_slice());
        for (key, v) in [("home.base", base), ("home.arm_deg", arm)] {
            if v.iter().any(|x| !x.is_finite()) {
                return Err(Error::parse(Location::file(source).with_field(key), "values must be finite"));
            }
        }
        if arm.len() > MAX_JOINTS {
            return Err(Error::parse(
                Location::file(source).with_field("home.arm_deg"),
                format!("{} joint values: an arm has at most {MAX_JOINTS}", arm.len()),
            ));
        }
        if c.robot.preset.is_some() && c.robot.file.is_some() {
            return Err(Error::parse(
                Location::file(source).with_field("robot"),
                "give a preset or a file, not both",
            ));
        }
        Ok(c)
    }

    /// Reads a configuration file.
    pub fn load(path: &Path) -> Result<Self> {
        let text = crate::io::read_text(path)?;
        Self::parse(&text, &path.display().to_string(), path.parent().unwrap_or(Path::new(".")))
    }

    /// The task it names (default: the built-in wing).
    pub fn task(&self) -> Result<Task> {
        match (&self.task.targets, &self.task.scene) {
            (Some(t), Some(s)) => Task::from_files(&self.dir.join(t), &self.dir.join(s)),
            _ => match self.task.scenario.as_deref().unwrap_or("wing") {
                "panel" => scenarios::panel(self.task.panel_targets.unwrap_or(10_000))
                    .map_err(at(&self.source, "task.panel_targets")),
                name => scenarios::scenario(name).map_err(at(&self.source, "task.scenario")),
            },
        }
    }

    /// The targets file it names, resolved (none for a built-in scenario).
    pub fn targets_path(&self) -> Option<PathBuf> {
        self.task.targets.as_ref().map(|t| self.dir.join(t))
    }

    /// The scene file it names, resolved (none for a built-in scenario).
    pub fn scene_path(&self) -> Option<PathBuf> {
        self.task.scene.as_ref().map(|s| self.dir.join(s))
    }

    /// The `[home]` table as the top layer of the home's precedence.
    pub fn home_override(&self) -> HomeOverride {
        HomeOverride {
            base: self.home.base.map(|[x, y, yaw]| {
                (BasePose::new(x, y, yaw.to_radians()), HomeSource::config(&self.source, "home.base"))
            }),
            arm: self.home.arm_deg.as_ref().map(|a| {
                (Joints::from_slice(a).map(f64::to_radians), HomeSource::config(&self.source, "home.arm_deg"))
            }),
        }
    }

    /// The robot it names at the run's home: `[home]` over the scene's (of `task`, the task it
    /// names) over the robot's own ([`resolve_home`]).
    pub fn robot_at_home(&self, task: &Task) -> Result<Robot> {
        let scene = match self.scene_path() {
            Some(p) => p.display().to_string(),
            None => format!("built-in {}", task.name),
        };
        resolve_home(self.robot()?, &task.scene, &scene, &self.home_override())
    }

    /// The robot it names (default: the paper's), at its own home.
    pub fn robot(&self) -> Result<Robot> {
        match &self.robot.file {
            Some(f) => description::load(&self.dir.join(f)),
            None => presets::preset(self.robot.preset.as_deref().unwrap_or("vs087-ridgeback-drill"))
                .map_err(at(&self.source, "robot.preset")),
        }
    }
}
