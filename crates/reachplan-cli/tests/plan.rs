//! `reachplan plan` and `init` as a user runs them: the files a run writes (byte-identical
//! across thread counts), partial plans, run configurations, `--quiet` and `--compare`.

mod common;

use common::{assert_user_error, files_under, plan_in, reachplan, stdout_json, temp_dir};
use std::process::Command;

#[test]
fn plan_writes_its_files_and_is_byte_identical_across_thread_counts() {
    let (a, b) = (temp_dir("plan-1"), temp_dir("plan-2"));
    let out = plan_in(&a, "1", &[]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("wing on vs087-ridgeback-drill: 336 targets, 0 unreachable"), "{text}");
    for f in ["plan.json", "timing.json", "clusters.svg", "reach.svg", "robot.urdf", "trajectory.csv"] {
        assert!(a.join(f).is_file(), "{f} missing");
    }
    assert!(plan_in(&b, "2", &[]).status.success());
    let pa = std::fs::read(a.join("plan.json")).unwrap();
    assert_eq!(pa, std::fs::read(b.join("plan.json")).unwrap(), "plan.json differs between 1 and 2 threads");
    assert_complete_plan(&pa, 336);
    // Another seed: byte-identical across thread counts and repeated runs too, and again a
    // complete plan (whether it equals seed 0's depends on the instance, so that is not asserted).
    let (c, d, e) = (temp_dir("plan-seed7-1"), temp_dir("plan-seed7-2"), temp_dir("plan-seed7-2b"));
    for (dir, threads) in [(&c, "1"), (&d, "2"), (&e, "2")] {
        let out = plan_in(dir, threads, &["--seed", "7"]);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    }
    let pc = std::fs::read(c.join("plan.json")).unwrap();
    assert_eq!(
        pc,
        std::fs::read(d.join("plan.json")).unwrap(),
        "seed 7: plan.json differs between 1 and 2 threads"
    );
    assert_eq!(pc, std::fs::read(e.join("plan.json")).unwrap(), "seed 7: plan.json differs between two runs");
    assert_complete_plan(&pc, 336);
    // The seed may change the tours (here it does; not asserted), never what is proved: both covers are
    // optimal (cost = lower bound), so both plans have the same number of base poses.
    let (p0, p7): (serde_json::Value, serde_json::Value) =
        (serde_json::from_slice(&pa).unwrap(), serde_json::from_slice(&pc).unwrap());
    for p in [&p0, &p7] {
        assert_eq!(p["cover"]["cost"], p["cover"]["lower_bound"], "{}", p["cover"]);
    }
    assert_eq!(p0["clusters"].as_array().unwrap().len(), p7["clusters"].as_array().unwrap().len());
    // The URDF written next to the plan reads back with the same kinematics: from the base link
    // (its root) to the flange, the mount and then the arm.
    let urdf = reachplan::robot::SerialChain::from_urdf_file(&a.join("robot.urdf"), Some("flange")).unwrap();
    assert_eq!(urdf.root_link, "base_footprint");
    let robot = reachplan::robot::presets::preset("vs087-ridgeback-drill").unwrap();
    for q in reachplan::robot::random_joints(&robot.arm, 50, 9) {
        let (dp, dr) = urdf.fk(&q).distance(&(robot.mount * robot.arm.fk(&q)));
        assert!(dp < 1e-12 && dr < 1e-12, "{dp} m, {dr} rad");
    }
}

/// A plan file that visits every one of `n` targets exactly once, in clusters that partition
/// them, with a trajectory and no planning failure.
fn assert_complete_plan(bytes: &[u8], n: usize) {
    let plan: serde_json::Value = serde_json::from_slice(bytes).unwrap();
    assert_eq!(plan["format"], "reachplan.plan/1");
    assert_eq!(plan["targets"].as_array().unwrap().len(), n);
    assert!(plan["unreachable"].as_array().unwrap().is_empty());
    let mut in_clusters: Vec<u64> = plan["clusters"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|c| c["targets"].as_array().unwrap().iter().map(|t| t.as_u64().unwrap()))
        .collect();
    in_clusters.sort_unstable();
    assert_eq!(in_clusters, (0..n as u64).collect::<Vec<_>>(), "the clusters do not partition the targets");
    let mut visited: Vec<u64> =
        plan["visits"].as_array().unwrap().iter().map(|v| v["target"].as_u64().unwrap()).collect();
    visited.sort_unstable();
    assert_eq!(visited, (0..n as u64).collect::<Vec<_>>(), "the visits do not cover every target once");
    assert!(plan["trajectory"].as_array().is_some_and(|t| t.len() > 1));
    assert_eq!(plan["metrics"]["unplanned_moves"].as_array().map(Vec::len), Some(0));
}

#[test]
fn a_move_that_cannot_be_planned_fails_the_run_unless_partial_is_asked_for() {
    // One RRT sample: the wing's moves whose straight segment collides cannot be planned (without
    // the drilling cycle the wing has one such transfer).
    let dir = temp_dir("plan-unplanned");
    // (On the task-space tour: its sequence has that transfer; the configuration-space
    // search's has none.)
    let out = plan_in(
        &dir,
        "2",
        &["--rrt-iterations", "1", "--drill-cycle", "off", "--config-search-per-target", "0"],
    );
    assert_user_error(&out, "could not be planned collision-free: [arm move");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("RRT-Connect found no way round in 1 samples"), "{err}");
    assert!(!dir.exists(), "a failed run writes nothing: {:?}", files_under(&dir));

    // With --allow-partial: the plan marks the moves, writes no trajectory.csv, and each piece
    // file is continuous (no jump inside a piece); the jumps are exactly the unplanned moves.
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("trajectory.csv"), "stale\n").unwrap();
    let out = plan_in(
        &dir,
        "2",
        &[
            "--rrt-iterations",
            "1",
            "--drill-cycle",
            "off",
            "--config-search-per-target",
            "0",
            "--allow-partial",
        ],
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stdout).contains("PARTIAL"));
    assert!(!dir.join("trajectory.csv").exists(), "a partial plan must not leave a trajectory.csv");
    let plan: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("plan.json")).unwrap()).unwrap();
    let unplanned = plan["metrics"]["unplanned_moves"].as_array().unwrap();
    assert!(!unplanned.is_empty());
    let samples = plan["trajectory"].as_array().unwrap();
    let joints = |i: usize| -> Vec<f64> {
        samples[i]["joints"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect()
    };
    let jumps: Vec<u64> = unplanned.iter().map(|u| u["sample"].as_u64().unwrap()).collect();
    let mut rows = 0;
    for k in 1..=jumps.len() + 1 {
        let text = std::fs::read_to_string(dir.join(format!("trajectory.part{k}.csv"))).unwrap();
        rows += text.lines().count() - 1;
    }
    assert!(!dir.join(format!("trajectory.part{}.csv", jumps.len() + 2)).exists());
    assert_eq!(rows, samples.len(), "the pieces hold every sample once");
    for i in 1..samples.len() {
        let step = joints(i).iter().zip(joints(i - 1)).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        let is_jump = jumps.contains(&(i as u64));
        // Within a piece, 20 ms samples move a joint by far less than 0.2 rad.
        assert!(is_jump || step < 0.2, "sample {i} moves {step} rad with no unplanned move there");
    }
    assert!(jumps.iter().any(|&i| {
        let i = i as usize;
        joints(i).iter().zip(joints(i - 1)).any(|(a, b)| (a - b).abs() > 0.2)
    }));
    // trajectory.yaml says so, lists the moves, and no segment runs across a jump (its points
    // move less than 0.2 rad per sample, as the pieces do).
    let yaml = std::fs::read_to_string(dir.join("trajectory.yaml")).unwrap();
    let doc = &yaml_rust2::YamlLoader::load_from_str(&yaml).unwrap()[0];
    assert_eq!(doc["complete"].as_bool(), Some(false));
    assert_eq!(doc["unplanned"].as_vec().map(Vec::len), Some(unplanned.len()));
    let mut points = 0;
    for seg in doc["segments"].as_vec().unwrap() {
        let q: Vec<Vec<f64>> = seg["joint_trajectory"]["points"]
            .as_vec()
            .unwrap()
            .iter()
            .map(|p| p["positions"].as_vec().unwrap().iter().map(|v| v.as_f64().unwrap()).collect())
            .collect();
        points += q.len();
        for w in q.windows(2) {
            let step = w[0].iter().zip(&w[1]).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            assert!(step < 0.2, "a segment of trajectory.yaml jumps {step} rad");
        }
    }
    assert!(points >= samples.len());
    // A complete plan written into the same folder removes the pieces of the partial one.
    assert!(plan_in(&dir, "2", &[]).status.success());
    assert!(dir.join("trajectory.csv").is_file() && !dir.join("trajectory.part1.csv").exists());
}

#[test]
fn init_writes_a_configuration_that_plan_runs_and_quiet_is_silent() {
    let dir = temp_dir("init");
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = dir.join("reachplan.toml");
    assert!(reachplan(&["init", cfg.to_str().unwrap()]).status.success());
    assert_user_error(&reachplan(&["init", cfg.to_str().unwrap()]), "exists");
    let text = std::fs::read_to_string(&cfg)
        .unwrap()
        .replace("scenario = \"wing\" ", "scenario = \"wing-one-side\" ")
        .replace("stage = \"motion\"", "stage = \"cluster\"");
    std::fs::write(&cfg, text).unwrap();
    let out_dir = dir.join("out");
    let out = plan_in(&out_dir, "2", &["--config", cfg.to_str().unwrap(), "--quiet"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(out.stdout.is_empty(), "--quiet prints nothing: {}", String::from_utf8_lossy(&out.stdout));
    let plan: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out_dir.join("plan.json")).unwrap()).unwrap();
    assert_eq!(plan["targets"].as_array().unwrap().len(), 264);
    assert!(plan.get("visits").is_none(), "stage = cluster stops before sequencing");
    std::fs::write(&cfg, "[plan]\nsolvr = \"lrg\"\n").unwrap();
    assert_user_error(&plan_in(&dir.join("bad"), "1", &["--config", cfg.to_str().unwrap()]), "solvr");
}

#[test]
fn plan_compare_writes_table_ii_and_bench_compare_prints_it() {
    let dir = temp_dir("plan-compare");
    let out = plan_in(&dir, "2", &["--scenario", "wing-one-side", "--compare", "--quiet"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let rows: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("compare.json")).unwrap()).unwrap();
    let rows = rows["rows"].as_array().unwrap();
    let methods: Vec<&str> = rows.iter().map(|r| r["method"].as_str().unwrap()).collect();
    assert_eq!(methods, ["reachplan", "baseline1", "baseline2"]);
    for r in rows {
        assert!(r["base_poses"].as_u64().unwrap() >= 1);
        assert!(r["planning_time_s"].as_f64().unwrap() > 0.0);
        assert!(r["motion_time_s"].as_f64().unwrap() > 0.0);
    }
    // The plan itself is reachplan's: the same base poses as its row.
    let plan: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("plan.json")).unwrap()).unwrap();
    assert_eq!(plan["clusters"].as_array().unwrap().len() as u64, rows[0]["base_poses"].as_u64().unwrap());
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    assert!(html.contains("<table id=\"compare\">"));
    for m in methods {
        assert!(html.contains(&format!("data-method=\"{m}\"")), "{m} row missing from the report");
    }
    // `bench compare --json` prints the same shape.
    let out = Command::new(env!("CARGO_BIN_EXE_reachplan"))
        .args(["bench", "compare", "--json", "--motion-limits", "full"])
        .env("REACHPLAN_CACHE_DIR", std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("cli-cache"))
        .output()
        .unwrap();
    let v = stdout_json(&out);
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 3);
    assert!(rows.iter().all(|r| r["paper"]["base_poses"].as_u64().is_some()));
}

#[test]
fn plan_with_two_robots_writes_the_fleet_and_each_robot_s_files() {
    let dir = temp_dir("plan-fleet");
    let panel = ["--scenario", "panel", "--panel-targets", "200", "--robots", "2"];
    let out = plan_in(&dir, "2", &panel);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("panel-200: 200 targets, 0 unreachable; 2 robots"), "{text}");
    assert!(text.contains("makespan") && text.contains("separation   footprints at least"), "{text}");
    let plan: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("plan.json")).unwrap()).unwrap();
    assert_eq!(plan["format"], "reachplan.fleet/1");
    let fleet = plan["fleet"].as_array().unwrap();
    assert_eq!(fleet.len(), 2);
    let shares: usize = fleet.iter().map(|e| e["task_targets"].as_array().unwrap().len()).sum();
    assert_eq!(shares, 200);
    for (k, entry) in fleet.iter().enumerate() {
        for f in ["plan.json", "plan.mcap", "report.html", "robot.urdf", "trajectory.csv"] {
            assert!(dir.join(format!("robot_{k}")).join(f).is_file(), "robot_{k}/{f} missing");
        }
        // The robot's own plan file holds its trajectory on the shared clock, waits included.
        let own: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.join(format!("robot_{k}/plan.json"))).unwrap())
                .unwrap();
        assert_eq!(own["trajectory"], entry["trajectory"], "robot {k}");
    }
    // The same run again (on one thread) writes the same fleet plan and recording.
    let again = temp_dir("plan-fleet-again");
    assert!(plan_in(&again, "1", &panel).status.success());
    for f in ["plan.json", "plan.mcap"] {
        assert_eq!(std::fs::read(dir.join(f)).unwrap(), std::fs::read(again.join(f)).unwrap(), "{f}");
    }
    // The fleet plans with reachplan's own method only.
    let e = plan_in(&temp_dir("plan-fleet-method"), "2", &[&panel[..], &["--method", "baseline1"]].concat());
    assert_user_error(&e, "--robots plans with reachplan's own method");
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(&again);
}
