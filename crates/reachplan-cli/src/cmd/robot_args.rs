//! The robot-selecting options shared by several commands.

use reachplan::robot::{self, IkChoice, Robot};
use std::path::PathBuf;

/// `--robot NAME | --urdf FILE | --robot-file FILE.toml`.
#[derive(Debug, Clone, clap::Args)]
pub struct RobotArgs {
    /// A preset (see `reachplan robots`).
    #[arg(long, conflicts_with_all = ["urdf", "robot_file"])]
    pub robot: Option<String>,
    /// An arm from a URDF file (fixed arm, no tool).
    #[arg(long, conflicts_with = "robot_file")]
    pub urdf: Option<PathBuf>,
    /// The URDF's tip link (default `tool0`, else `flange`).
    #[arg(long, requires = "urdf")]
    pub tip_link: Option<String>,
    /// A robot description file (TOML; `reachplan init` writes an annotated one).
    #[arg(long)]
    pub robot_file: Option<PathBuf>,
}

impl RobotArgs {
    /// Loads the robot, `default` when nothing is given.
    pub fn load(&self, default: &str) -> anyhow::Result<Robot> {
        if let Some(path) = &self.urdf {
            let chain = robot::SerialChain::from_urdf_file(path, self.tip_link.as_deref())?;
            let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
            let vel = std::array::from_fn(|i| chain.joints[i].velocity.unwrap_or(1.0));
            let arm = robot::Arm::new(
                name.clone(),
                chain,
                vel,
                [robot::presets::DEFAULT_ACCELERATION_RAD_S2; 6],
                IkChoice::Auto,
            )?;
            // A URDF carries no collision geometry here: the documented default from the chain.
            let geometry = robot::RobotGeometry::derived(&arm, &robot::Iso3::IDENTITY);
            return Ok(Robot {
                name,
                arm,
                mount: robot::Iso3::IDENTITY,
                tool: robot::Iso3::IDENTITY,
                base: None,
                home: robot::Home { base: robot::BasePose::default(), arm: [0.0; 6] },
                geometry,
            });
        }
        if let Some(path) = &self.robot_file {
            // The library's errors name the file and the field.
            return Ok(robot::description::load(path)?);
        }
        Ok(robot::presets::preset(self.robot.as_deref().unwrap_or(default))?)
    }
}
