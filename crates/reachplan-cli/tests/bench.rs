//! The `bench` subcommands: `robots` (URDF files), `paper` (its tables and plots) and `scale`.

mod common;

use common::{reachplan, temp_dir};
use std::process::Command;

#[test]
fn bench_robots_reports_each_urdfs_solver_database_and_round_trip() {
    let dir = temp_dir("bench-robots");
    std::fs::create_dir_all(&dir).unwrap();
    for arm in ["vs087", "ur5e"] {
        std::fs::write(
            dir.join(format!("{arm}.urdf")),
            reachplan::robot::presets::builtin_urdf(arm).unwrap().0,
        )
        .unwrap();
    }
    std::fs::write(
        dir.join("broken.urdf"),
        "<robot name=\"x\"><xacro:include filename=\"a.xacro\"/></robot>",
    )
    .unwrap();
    let out = reachplan(&["bench", "robots", dir.to_str().unwrap(), "--trials", "50", "--voxel-m", "0.1"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    let row = |file: &str| {
        text.lines().find(|l| l.starts_with(&format!("| {file} |"))).unwrap_or_else(|| panic!("{text}"))
    };
    assert!(
        row("vs087.urdf").starts_with("| vs087.urdf | opw |") && row("vs087.urdf").contains("| 50 / 50 |"),
        "{text}"
    );
    assert!(
        row("ur5e.urdf").starts_with("| ur5e.urdf | ur |") && row("ur5e.urdf").contains("| 50 / 50 |"),
        "{text}"
    );
    assert!(row("ur5e.urdf").contains("opw: joint 4 is not perpendicular"), "{text}");
    assert!(row("broken.urdf").contains("xacro"), "{text}");
}

#[test]
fn bench_paper_writes_its_tables_and_plots() {
    let dir = temp_dir("paper");
    let out = Command::new(env!("CARGO_BIN_EXE_reachplan"))
        .args(["bench", "paper", "--out", dir.to_str().unwrap()])
        .env("REACHPLAN_CACHE_DIR", std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("cli-cache"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let md = std::fs::read_to_string(dir.join("paper.md")).unwrap();
    for needle in ["## Table I", "| 0.05 | 42864 |", "## Fig. 6a", "## Fig. 6b", "## Fig. 7", "| 336 |"] {
        assert!(md.contains(needle), "paper.md lacks `{needle}`");
    }
    for f in ["fig-6a-clusters.svg", "fig-6a-time.svg", "fig-6b-clusters.svg", "fig-6b-time.svg"] {
        assert!(std::fs::read_to_string(dir.join(f)).unwrap().contains("<polyline"), "{f} has no lines");
    }
}

#[test]
fn bench_scale_runs_each_size_in_a_child_and_reports_its_peak_memory() {
    let out = Command::new(env!("CARGO_BIN_EXE_reachplan"))
        .args(["bench", "scale", "--sizes", "1000,2000", "--json"])
        .env("REACHPLAN_CACHE_DIR", std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("cli-cache"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let rows: Vec<serde_json::Value> =
        String::from_utf8_lossy(&out.stdout).lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(rows.len(), 2);
    for (row, n) in rows.iter().zip([1000, 2000]) {
        assert_eq!(row["targets"], n);
        assert_eq!(row["unreachable"], 0);
        assert!(row["base_poses"].as_u64().unwrap() >= 1);
        assert!(row["configurations"].as_u64().unwrap() >= n, "sequencing ran: {row}");
        assert!(row["timing"]["ik_s"].as_f64().unwrap() > 0.0);
        let peak = row["peak_rss_bytes"].as_u64().unwrap();
        assert!(peak > 1 << 20 && peak < 8 << 30, "peak {peak} B");
    }
    // The greedy cover and the kick budgets make the plan reproducible.
    let again = Command::new(env!("CARGO_BIN_EXE_reachplan"))
        .args(["bench", "scale", "--sizes", "1000", "--json"])
        .env("REACHPLAN_CACHE_DIR", std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("cli-cache"))
        .output()
        .unwrap();
    let again: serde_json::Value = serde_json::from_slice(&again.stdout).unwrap();
    assert_eq!(again["plan_digest"], rows[0]["plan_digest"]);
}

/// `bench scale --stage motion` runs `plan`'s defaults through motion: every target reached
/// robustly, no unplanned move, and the plan the same run after run (the cover's work budget,
/// not the clock, decides it).
#[test]
fn bench_scale_through_motion_plans_every_target_with_plans_defaults() {
    let run = || {
        let out = Command::new(env!("CARGO_BIN_EXE_reachplan"))
            .args(["bench", "scale", "--stage", "motion", "--sizes", "1000", "--json"])
            .env(
                "REACHPLAN_CACHE_DIR",
                std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("cli-cache"),
            )
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()
    };
    let row = run();
    assert_eq!(row["targets"], 1000);
    assert_eq!(row["unreachable"], 0);
    assert_eq!(row["robust_targets"], 1000, "{row}");
    assert_eq!(row["unplanned_moves"], 0, "{row}");
    assert!(row["motion_time_s"].as_f64().unwrap() > 0.0);
    assert!(row["timing"]["motion_s"].as_f64().unwrap() > 0.0);
    assert!(row["timing"]["robust_reach_s"].as_f64().unwrap() > 0.0);
    assert_eq!(run()["plan_digest"], row["plan_digest"]);
}

/// `bench robot-files` plans the wing with each robot file of a folder at the defaults, after
/// the VS-087 preset: a URDF arm with no home of its own (mount, tool, drill, base and
/// accelerations only) plans every hole from a derived home; a file that cannot be read is a
/// row with its error, not the end of the run.
#[test]
fn bench_robot_files_plans_each_robot_file_beside_the_vs087() {
    let dir = temp_dir("bench-robot-files");
    std::fs::create_dir_all(dir.join("irb2400")).unwrap();
    let (urdf, _) = reachplan::robot::presets::builtin_urdf("irb2400").unwrap();
    std::fs::write(dir.join("irb2400/irb2400.urdf"), urdf).unwrap();
    std::fs::write(
        dir.join("irb2400/robot.toml"),
        "name = \"irb2400\"\n[arm]\nurdf = \"irb2400.urdf\"\nacceleration_limits_deg_s2 = [600]\n\
         [mount]\nxyz = [0.2115, 0, 0.32]\nrpy = [0, 0, 0]\n\
         [tool]\nxyz = [-0.08485, 0.08485, 0.15155]\nrpy = [0, 0, 0]\n\
         [base]\nfootprint_x_m = [-0.48, 0.48]\nfootprint_y_m = [-0.4, 0.4]\nheight_m = 0.32\n\
         linear_velocity_m_s = 1.1\nlinear_acceleration_m_s2 = 2.5\nangular_velocity_rad_s = 2\n\
         angular_acceleration_rad_s2 = 1\n\
         [[geometry.tool]]\nname = \"bit\"\nkind = \"capsule\"\na = [-0.08485, 0.08485, 0.10155]\n\
         b = [-0.08485, 0.08485, 0.15155]\nradius_m = 0.005\n",
    )
    .unwrap();
    std::fs::write(dir.join("broken.toml"), "name = \"x\"\n[arm]\nurdf = \"missing.urdf\"\n").unwrap();
    let out = reachplan(&["bench", "robot-files", dir.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    let row = |start: &str| text.lines().find(|l| l.starts_with(start)).unwrap_or_else(|| panic!("{text}"));
    let base =
        row("| vs087-ridgeback-drill | opw | 0° (the root link's x: the arm stands upright at zero) |");
    assert!(base.contains("from the robot | 3 | 336 |") && base.ends_with("| 1.0 |  |"), "{base}");
    let irb = row("| irb2400 | opw | 0° (where the arm reaches at zero) |");
    assert!(irb.contains("° from derived |") && irb.contains("| 336 |") && irb.ends_with("|  |"), "{irb}");
    let broken = row(&format!("| {} |", dir.join("broken.toml").display()));
    assert!(broken.contains("missing.urdf"), "{broken}");
    assert!(text.contains("2 of 3 planned"), "{text}");
}
