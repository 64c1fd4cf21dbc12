//! Planning flags beside `plan --config FILE`: each one given on the command line overrides the
//! file's value for its key; a flag that chooses what the file chooses (the task, the robot, the
//! home) is refused rather than ignored.

use std::collections::BTreeSet;

use reachplan::plan::PlanConfig;

/// Each planning flag (its clap id) and the keys of [`PlanConfig`] it sets, as JSON paths.
pub const FLAG_KEYS: &[(&str, &[&[&str]])] = &[
    ("stage", &[&["stage"]]),
    ("seed", &[&["seed"], &["rrt", "seed"]]),
    ("ik_roll_step_deg", &[&["ik_roll_step_deg"]]),
    ("standoff_m", &[&["standoff_m"]]),
    ("allow_unreachable", &[&["allow_unreachable"]]),
    ("base_tolerance", &[&["base_tolerance"]]),
    ("voxel_m", &[&["reach", "voxel_m"]]),
    ("polar_deg", &[&["reach", "polar_deg"]]),
    ("samples", &[&["reach", "samples"]]),
    ("roll_step_deg", &[&["reach", "roll_step_deg"]]),
    ("j1_res_deg", &[&["reach", "j1_res_deg"]]),
    ("band_width_deg", &[&["region", "band_width_deg"]]),
    ("z_min_m", &[&["region", "z_min_m"]]),
    ("z_max_m", &[&["region", "z_max_m"]]),
    ("x_min_m", &[&["region", "x_min_m"]]),
    ("grid_m", &[&["bigraph", "grid_m"]]),
    ("bigraph", &[&["bigraph", "mode"]]),
    ("paper_region", &[&["bigraph", "mode"]]),
    ("solver", &[&["cluster", "solver"]]),
    ("cover_time_limit_s", &[&["cluster", "cover_time_limit_s"]]),
    ("cover_work", &[&["cluster", "cover_work"]]),
    ("paper_split", &[&["cluster", "method"]]),
    ("refine", &[&["cluster", "refine"]]),
    ("maximise_margin", &[&["cluster", "maximise_margin"]]),
    ("target_tour", &[&["sequence", "target_tour"]]),
    ("h_scale", &[&["sequence", "h_scale"]]),
    ("tour_kicks_per_node", &[&["sequence", "tour_kicks_per_node"]]),
    ("roll_refine", &[&["sequence", "roll_refine"]]),
    ("config_search_per_target", &[&["sequence", "config_search_per_target"]]),
    ("motion_limits", &[&["motion", "limits"]]),
    ("dwell_s", &[&["motion", "dwell_s"]]),
    ("sample_dt_s", &[&["motion", "sample_dt_s"]]),
    ("topp_grid_points", &[&["motion", "topp_grid_points"]]),
    ("allow_partial", &[&["motion", "allow_partial"]]),
    ("drill_cycle", &[&["motion", "drill_cycle"]]),
    ("whole_body", &[&["motion", "whole_body"]]),
    ("approach_speed_m_s", &[&["motion", "approach_speed_m_s"]]),
    ("r_plane_m", &[&["motion", "r_plane_m"]]),
    ("depth_m", &[&["motion", "depth_m"]]),
    ("peck_m", &[&["motion", "peck_m"]]),
    ("blend_transfers", &[&["motion", "blend_transfers"]]),
    ("margin_m", &[&["collision", "margin_m"]]),
    ("self_margin_m", &[&["collision", "self_margin_m"]]),
    ("base_margin_m", &[&["collision", "base_margin_m"]]),
    ("hole_radius_m", &[&["collision", "hole_radius_m"]]),
    ("collision_resolution_m", &[&["collision", "resolution_m"]]),
    ("rrt_iterations", &[&["rrt", "max_iterations"]]),
    ("rrt_step_rad", &[&["rrt", "step_rad"]]),
];

/// Flags that mean the same with or without `--config` (output, the method, mesh folders, the
/// fleet).
pub const BESIDE_CONFIG: &[&str] = &[
    "config",
    "out",
    "json",
    "quiet",
    "compare",
    "method",
    "package_path",
    "robots",
    "robot_separation_m",
    "home_spacing_m",
];

/// `plan`'s arguments: each one's clap id and its flag (`grid_m` → `--grid-m`).
fn plan_flags() -> Vec<(String, String)> {
    let cmd = <crate::Cli as clap::CommandFactory>::command();
    let Some(plan) = cmd.find_subcommand("plan") else { return Vec::new() };
    plan.get_arguments()
        .map(|a| {
            let id = a.get_id().to_string();
            let flag = a.get_long().map_or_else(|| id.clone(), |l| format!("--{l}"));
            (id, flag)
        })
        .collect()
}

/// The ids of `plan`'s arguments given on the command line (not defaults; the argument
/// groups clap makes of flattened structs left out).
pub fn given(m: &clap::ArgMatches) -> BTreeSet<String> {
    let args = plan_flags();
    m.ids()
        .filter(|id| m.value_source(id.as_str()) == Some(clap::parser::ValueSource::CommandLine))
        .map(|id| id.to_string())
        .filter(|id| args.iter().any(|(a, _)| a == id))
        .collect()
}

/// The file's configuration with every flag of `given` taken from `flags` (the configuration
/// the flags alone make), and what came from where (`--grid-m (bigraph.grid_m)`, …); a flag
/// that neither sets a key nor means the same beside a file is an error naming it.
pub fn overlay(
    file: &PlanConfig,
    flags: &PlanConfig,
    given: &BTreeSet<String>,
    source: &str,
) -> anyhow::Result<(PlanConfig, Vec<String>)> {
    let mut out = serde_json::to_value(file)?;
    let from = serde_json::to_value(flags)?;
    let names = plan_flags();
    let flag =
        |id: &str| names.iter().find(|(a, _)| a == id).map_or_else(|| id.to_string(), |(_, f)| f.clone());
    let mut said = Vec::new();
    for id in given {
        if BESIDE_CONFIG.contains(&id.as_str()) {
            continue;
        }
        let Some((_, paths)) = FLAG_KEYS.iter().find(|(k, _)| k == id) else {
            anyhow::bail!(
                "{} is not used with --config: `{source}` sets the task, the robot and the home (edit it there)",
                flag(id)
            );
        };
        for path in paths.iter() {
            let value = path.iter().try_fold(&from, |v, k| v.get(k)).cloned();
            let slot = path.iter().try_fold(&mut out, |v, k| v.get_mut(k));
            if let (Some(value), Some(slot)) = (value, slot) {
                *slot = value;
            }
        }
        let keys: Vec<String> = paths.iter().map(|p| p.join(".")).collect();
        said.push(format!("{} ({})", flag(id), keys.join(", ")));
    }
    let mut config: PlanConfig = serde_json::from_value(out)?;
    config.cache_dir = file.cache_dir.clone();
    config.validate()?;
    Ok((config, said))
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn a_flag_overrides_its_keys_and_nothing_else() {
        let mut file = PlanConfig::default();
        file.bigraph.grid_m = Some(0.2);
        file.seed = 7;
        file.rrt.seed = 7;
        file.motion.dwell_s = 1.5;
        let flags = PlanConfig {
            stage: reachplan::plan::Stage::Cluster,
            seed: 3,
            rrt: reachplan::motion::rrt::RrtParams { seed: 3, ..Default::default() },
            ..PlanConfig::default()
        };
        // Nothing given: the file's, bit for bit.
        let (same, said) = overlay(&file, &flags, &BTreeSet::new(), "c.toml").unwrap();
        assert_eq!((same, said.len()), (file.clone(), 0));
        let given: BTreeSet<String> = ["stage", "seed", "out"].map(String::from).into();
        let (c, said) = overlay(&file, &flags, &given, "c.toml").unwrap();
        assert_eq!((c.stage, c.seed, c.rrt.seed), (reachplan::plan::Stage::Cluster, 3, 3));
        assert_eq!((c.bigraph.grid_m, c.motion.dwell_s), (Some(0.2), 1.5));
        assert_eq!(said, ["--seed (seed, rrt.seed)", "--stage (stage)"]);
        let e = overlay(&file, &flags, &["mount".to_string()].into(), "c.toml").unwrap_err().to_string();
        assert!(e.starts_with("--mount is not used with --config: `c.toml` sets"), "{e}");
    }

    #[test]
    fn every_planning_flag_sets_keys_that_exist_and_none_is_left_out() {
        let value = serde_json::to_value(PlanConfig::default()).unwrap();
        for (id, paths) in FLAG_KEYS {
            for path in paths.iter() {
                assert!(path.iter().try_fold(&value, |v, k| v.get(k)).is_some(), "{id}: no key {path:?}");
            }
        }
        // Every argument of `plan` is a planning flag, means the same beside a file, or is
        // refused with `--config` (clap's conflicts, or the task's and the robot's flags).
        let cmd = crate::Cli::command();
        let plan = cmd.find_subcommand("plan").unwrap();
        let refused = [
            "scenario",
            "panel_targets",
            "targets",
            "scene",
            "robot",
            "urdf",
            "robot_file",
            // The URDF arm's parts and the home.
            "tip_link",
            "mount",
            "tool",
            "mobile_base",
            "redundant_joint",
            "redundant_step_deg",
            "home_deg",
            "home_base",
            "velocity_limits_deg_s",
            "acceleration_limits_deg_s2",
            "drill",
        ];
        for arg in plan.get_arguments() {
            let id = arg.get_id().as_str();
            let known = FLAG_KEYS.iter().any(|(k, _)| *k == id)
                || BESIDE_CONFIG.contains(&id)
                || refused.contains(&id)
                || matches!(id, "help" | "version");
            assert!(known, "`plan --{id}`: neither a planning flag nor handled beside --config");
        }
    }
}
