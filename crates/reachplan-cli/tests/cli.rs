//! The `reachplan` binary as a user runs it: exit codes, JSON output, one-line errors.

use std::process::{Command, Output};

fn reachplan(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_reachplan")).args(args).output().expect("the binary runs")
}

fn stdout_json(out: &Output) -> serde_json::Value {
    assert!(out.status.success(), "stderr: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("stdout is JSON")
}

/// Exit code 2, one line on stderr that contains `needle`, and no panic.
fn assert_user_error(out: &Output, needle: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {err}");
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line expected: {err}");
    assert!(err.contains(needle), "expected `{needle}` in: {err}");
}

#[test]
fn robots_lists_every_preset() {
    let v = stdout_json(&reachplan(&["robots", "--json"]));
    let names: Vec<&str> =
        v["robots"].as_array().unwrap().iter().map(|r| r["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["vs087", "kr6r900sixx", "irb2400", "ur5e", "vs087-ridgeback-drill"]);
}

#[test]
fn robots_shows_the_base_limits_per_axis_and_the_home_with_its_source() {
    // A robot file with per-axis keys: those given, the rest their path limit.
    let dir = temp_dir("robots-axes");
    std::fs::create_dir_all(&dir).unwrap();
    let example = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/robot.toml");
    let text =
        std::fs::read_to_string(example).unwrap().replace("# y_velocity_m_s = 1.1", "y_velocity_m_s = 0.4");
    let file = dir.join("robot.toml");
    std::fs::write(&file, text).unwrap();
    let v = stdout_json(&reachplan(&[
        "robots",
        "--robot-file",
        file.to_str().unwrap(),
        "--json",
        "--home-base",
        "1,2,90",
    ]));
    let l = &v["base_limits"];
    assert_eq!((l["x_velocity_m_s"].as_f64(), l["y_velocity_m_s"].as_f64()), (Some(1.1), Some(0.4)), "{l}");
    assert_eq!(l["yaw_acceleration_rad_s2"].as_f64(), Some(1.0));
    assert_eq!(v["home"]["source"]["base"], serde_json::json!({"from": "flag", "flag": "--home-base"}));
    assert_eq!(v["home"]["source"]["arm"]["from"], "robot");
    let out = reachplan(&["robots", "--robot", "vs087-ridgeback-drill"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("per axis x 1.1 m/s, 2.5 m/s², y 1.1 m/s, 2.5 m/s², yaw 2 rad/s, 1 rad/s²"),
        "{text}"
    );
    assert!(text.contains("home       base (0, -2) m, yaw 90.0° (the robot)"), "{text}");
}

#[test]
fn ik_pose_json_solutions_reproduce_the_pose() {
    // Flange at (0.5, 0.1, 0.6) pointing straight down (180° about x: qw = 0, qx = 1).
    let v = stdout_json(&reachplan(&["ik", "--robot", "vs087", "--pose", "0.5,0.1,0.6,0,1,0,0", "--json"]));
    assert_eq!(v["ik"], "opw");
    let sols = v["solutions"].as_array().unwrap();
    assert!(sols.len() >= 4, "{} solutions", sols.len());
    let arm = reachplan::robot::presets::arm("vs087").unwrap();
    let want = reachplan::robot::Iso3::new(
        reachplan::glam::DQuat::from_xyzw(1.0, 0.0, 0.0, 0.0),
        reachplan::glam::DVec3::new(0.5, 0.1, 0.6),
    );
    for s in sols {
        let q: Vec<f64> = s.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
        let (dp, dr) = arm.fk(&reachplan::robot::Joints::from_slice(&q)).distance(&want);
        assert!(dp < 1e-9 && dr < 1e-9, "{q:?}");
    }
}

#[test]
fn ik_target_out_of_reach_is_an_empty_list_not_an_error() {
    let v = stdout_json(&reachplan(&[
        "ik",
        "--robot",
        "vs087-ridgeback-drill",
        "--target",
        "9,0,1,1,0,0",
        "--json",
    ]));
    assert_eq!(v["solutions"].as_array().unwrap().len(), 0);
}

#[test]
fn ik_target_table_in_degrees() {
    let out = reachplan(&[
        "ik",
        "--robot",
        "vs087-ridgeback-drill",
        "--target",
        "0.6,0,0.8,1,0,-1",
        "--base",
        "0,0,0",
    ]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("solution(s) for vs087-ridgeback-drill (opw IK)"), "{text}");
    assert!(text.contains("roll°"));
}

#[test]
fn bad_input_is_one_line_and_exit_code_2() {
    assert_user_error(
        &reachplan(&["ik", "--robot", "nope", "--pose", "0,0,1,1,0,0,0"]),
        "unknown robot `nope`",
    );
    assert_user_error(&reachplan(&["ik", "--robot", "vs087", "--pose", "0,0,1,1,0,0"]), "--pose: expected 7");
    assert_user_error(
        &reachplan(&["ik", "--robot", "vs087", "--target", "0,0,1,0,0,0"]),
        "direction (dx,dy,dz) is zero",
    );
    assert_user_error(&reachplan(&["ik", "--robot", "vs087", "--pose", "0,0,1,nan,0,0,0"]), "finite");
    assert_user_error(
        &reachplan(&["ik", "--robot-file", "/nonexistent/r.toml", "--pose", "0,0,1,1,0,0,0"]),
        "/nonexistent/r.toml",
    );
}

fn temp_dir(name: &str) -> std::path::PathBuf {
    let d = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn plan_in(dir: &std::path::Path, threads: &str, extra: &[&str]) -> Output {
    let mut args = vec!["plan", "--out", dir.to_str().unwrap()];
    args.extend_from_slice(extra);
    Command::new(env!("CARGO_BIN_EXE_reachplan"))
        .args(&args)
        .env("RAYON_NUM_THREADS", threads)
        .env("REACHPLAN_CACHE_DIR", std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("cli-cache"))
        .output()
        .unwrap()
}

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
    // The URDF written next to the plan reads back with the same kinematics.
    let urdf = reachplan::robot::SerialChain::from_urdf_file(&a.join("robot.urdf"), Some("flange")).unwrap();
    let arm = reachplan::robot::presets::preset("vs087-ridgeback-drill").unwrap().arm;
    for q in reachplan::robot::random_joints(&arm, 50, 9) {
        let (dp, dr) = urdf.fk(&q).distance(&arm.fk(&q));
        assert!(dp < 1e-12 && dr < 1e-12);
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
fn plan_refuses_bad_input_without_writing_files() {
    let dir = temp_dir("plan-bad");
    let targets = dir.with_extension("csv");
    std::fs::write(&targets, "name,x,y,z,dx,dy,dz\na,0,0,1,0,0,0\n").unwrap();
    let out = plan_in(&dir, "1", &["--targets", targets.to_str().unwrap(), "--scene", "/nonexistent.json"]);
    assert_user_error(&out, ":2: field `dx`: the direction is zero");
    assert!(!dir.exists(), "no output may be written on error");
    assert_user_error(
        &plan_in(&dir, "1", &["--grid-m", "0"]),
        "invalid parameter `bigraph.grid_m`: must be > 0, got 0",
    );
    assert_user_error(&plan_in(&dir, "1", &["--scenario", "nope"]), "unknown scenario `nope`");
    assert!(!dir.exists());
}

#[test]
fn a_move_that_cannot_be_planned_fails_the_run_unless_partial_is_asked_for() {
    // One RRT sample: the wing's moves whose straight segment collides cannot be planned.
    let dir = temp_dir("plan-unplanned");
    let out = plan_in(&dir, "2", &["--rrt-iterations", "1"]);
    assert_user_error(&out, "could not be planned collision-free: [arm move");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("RRT-Connect found no way round in 1 samples"), "{err}");
    assert!(!dir.exists(), "a failed run writes nothing: {:?}", files_under(&dir));

    // With --allow-partial: the plan marks the moves, writes no trajectory.csv, and each piece
    // file is continuous (no jump inside a piece); the jumps are exactly the unplanned moves.
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("trajectory.csv"), "stale\n").unwrap();
    let out = plan_in(&dir, "2", &["--rrt-iterations", "1", "--allow-partial"]);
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
fn a_urdf_arm_completed_by_flags_plans_like_the_robot_file_init_writes_for_it() {
    let dir = temp_dir("urdf-flags");
    std::fs::create_dir_all(&dir).unwrap();
    let (text, tip) = reachplan::robot::presets::builtin_urdf("vs087").unwrap();
    let urdf = dir.join("my_arm.urdf");
    std::fs::write(&urdf, text).unwrap();
    let urdf_s = urdf.to_str().unwrap();
    let parts = [
        "--tip-link",
        tip,
        "--mount",
        "0.2115,0,0.32",
        "--tool",
        "-0.08485,0.08485,0.15155,0,0,0",
        "--mobile-base",
        "ridgeback",
        "--home-deg",
        "0,-20,130,0,70,-45",
        "--home-base",
        "0,-2,90",
        "--acceleration-limits-deg-s2",
        "600",
    ];
    let with_flags = dir.join("flags");
    let mut args = vec!["--urdf", urdf_s, "--stage", "cluster"];
    args.extend(parts);
    let out = plan_in(&with_flags, "2", &args);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));

    // The same parts written once into a robot file, then planned from it: the same plan.
    let robot_toml = dir.join("robot.toml");
    let mut init = vec!["init", "--robot-from-urdf", urdf_s];
    init.extend(parts);
    init.push(robot_toml.to_str().unwrap());
    let out = reachplan(&init);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let toml = std::fs::read_to_string(&robot_toml).unwrap();
    assert!(toml.contains("urdf = \"my_arm.urdf\"") && toml.contains("[base]"), "{toml}");
    let from_file = dir.join("file");
    let out = plan_in(&from_file, "2", &["--robot-file", robot_toml.to_str().unwrap(), "--stage", "cluster"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let plan = |d: &std::path::Path| -> serde_json::Value {
        let mut v: serde_json::Value =
            serde_json::from_slice(&std::fs::read(d.join("plan.json")).unwrap()).unwrap();
        v["robot"]["name"] = serde_json::Value::Null; // the file stem of the URDF vs the file's `name`
        // The same home, from the flags in one and the wing scene's in the other.
        v["robot"]["home"]["source"] = serde_json::Value::Null;
        v
    };
    let (a, b) = (plan(&with_flags), plan(&from_file));
    assert_eq!(a, b, "the flags and the robot file init wrote give different plans");
    assert_eq!(a["robot"]["mount"]["xyz"], serde_json::json!([0.2115, 0.0, 0.32]));
    assert!(!a["clusters"].as_array().unwrap().is_empty());

    // The flags mean something only with --urdf; a bad base is named; without a mount, tool and
    // base the unreachable targets come with what the robot lacks.
    assert_user_error(
        &reachplan(&["plan", "--mount", "0,0,1"]),
        "--mount completes a URDF arm: it needs --urdf",
    );
    assert_user_error(
        &plan_in(&dir.join("x"), "2", &["--urdf", urdf_s, "--mobile-base", "segway"]),
        "--mobile-base: unknown base `segway`",
    );
    let bare = plan_in(
        &dir.join("bare"),
        "2",
        &[
            "--urdf",
            urdf_s,
            "--home-base",
            "0,-2,90",
            "--acceleration-limits-deg-s2",
            "600",
            "--stage",
            "cluster",
        ],
    );
    assert_user_error(&bare, "has no mount: its arm's root link stands at floor level (--mount");
    assert!(!dir.join("bare").exists());
}

/// The home through the binary: a flag (or the run configuration's `[home]`) over the scene's
/// `base_home` / `arm_home_deg` over the preset's, in plan.json, the trajectory's first and last
/// samples and the summary; a scene's arm home outside the limits is named at its key.
#[test]
fn the_home_is_the_flags_over_the_scenes_over_the_robots() {
    let dir = temp_dir("home-precedence");
    std::fs::create_dir_all(&dir).unwrap();
    let path = |f: &str| dir.join(f).to_str().unwrap().to_string();
    std::fs::write(dir.join("t.csv"), TARGETS).unwrap();
    std::fs::write(dir.join("plain.json"), SCENE).unwrap();
    let homed = r#"{"floor_region": {"x": [-2, 2], "y": [-2, 2], "grid_m": 0.1},
        "base_home": {"x": -1.0, "y": -1.5, "yaw": 0.5}, "arm_home_deg": [0, -20, 120, 0, 80, -45]}"#;
    std::fs::write(dir.join("homed.json"), homed).unwrap();
    let run = |name: &str, scene: &str, extra: &[&str]| -> (serde_json::Value, String) {
        let (t, s) = (path("t.csv"), path(scene));
        let mut args = vec!["--targets", t.as_str(), "--scene", s.as_str()];
        args.extend_from_slice(extra);
        let out = plan_in(&dir.join(name), "2", &args);
        assert!(out.status.success(), "{name}: {}", String::from_utf8_lossy(&out.stderr));
        let plan = serde_json::from_slice(&std::fs::read(dir.join(name).join("plan.json")).unwrap()).unwrap();
        (plan, String::from_utf8_lossy(&out.stdout).into_owned())
    };
    let f = |v: &serde_json::Value| -> Vec<f64> {
        v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
    };
    let close =
        |a: &[f64], b: &[f64]| a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12);
    let ends = |p: &serde_json::Value| {
        let s = p["trajectory"].as_array().unwrap();
        let (first, last) = (&s[0], &s[s.len() - 1]);
        assert_eq!(first["base"], last["base"], "the trajectory ends where it starts");
        assert_eq!(first["joints"], last["joints"]);
        (f(&first["base"]), f(&first["joints"]))
    };
    let deg = |v: [f64; 6]| v.map(f64::to_radians).to_vec();
    let preset_arm = deg([0.0, -20.0, 130.0, 0.0, 70.0, -45.0]);

    // Neither the scene nor a flag: the preset's home.
    let (p, _) = run("preset", "plain.json", &[]);
    let (base, arm) = ends(&p);
    assert!(close(&base, &[0.0, -2.0, 90f64.to_radians()]) && close(&arm, &preset_arm), "{base:?} {arm:?}");
    assert_eq!(
        p["robot"]["home"]["source"],
        serde_json::json!({"base": {"from": "robot"}, "arm": {"from": "robot"}})
    );

    // The scene's home: the trajectory starts and ends there; the summary says where it came from.
    let (p, text) = run("scene", "homed.json", &[]);
    let (base, arm) = ends(&p);
    assert!(close(&base, &[-1.0, -1.5, 0.5]), "{base:?}");
    assert!(close(&arm, &deg([0.0, -20.0, 120.0, 0.0, 80.0, -45.0])), "{arm:?}");
    assert_eq!(
        p["robot"]["home"]["source"]["base"],
        serde_json::json!({"from": "scene", "file": path("homed.json"), "field": "base_home"})
    );
    let line = format!(
        "home         base (-1.00, -1.50) m, yaw +28.6° from scene `{}` (`base_home`)",
        path("homed.json")
    );
    assert!(text.contains(&line), "{text}");

    // Flags over the scene (with a preset named: the flags serve every robot source).
    let (p, text) = run(
        "flag",
        "homed.json",
        &[
            "--robot",
            "vs087-ridgeback-drill",
            "--home-base",
            "-1.2,-1.0,45",
            "--home-deg",
            "0,-20,130,0,70,-45",
        ],
    );
    let (base, arm) = ends(&p);
    assert!(close(&base, &[-1.2, -1.0, 45f64.to_radians()]) && close(&arm, &preset_arm), "{base:?} {arm:?}");
    assert_eq!(
        p["robot"]["home"]["source"]["base"],
        serde_json::json!({"from": "flag", "flag": "--home-base"})
    );
    assert!(
        text.contains("from `--home-base`; arm (0.0, -20.0, 130.0, 0.0, 70.0, -45.0)° from `--home-deg`"),
        "{text}"
    );

    // The run configuration's `[home]` over the scene's, the arm still the scene's.
    let cfg = dir.join("run.toml");
    std::fs::write(
        &cfg,
        "[task]\ntargets = \"t.csv\"\nscene = \"homed.json\"\n\n[home]\nbase = [-0.8, -1.2, 10.0]\n\n[plan]\nstage = \"cluster\"\n",
    )
    .unwrap();
    let out = plan_in(&dir.join("config"), "2", &["--config", cfg.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let p: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("config/plan.json")).unwrap()).unwrap();
    assert!(
        close(&f(&p["robot"]["home"]["base"]), &[-0.8, -1.2, 10f64.to_radians()]),
        "{}",
        p["robot"]["home"]
    );
    assert_eq!(p["robot"]["home"]["source"]["base"]["from"], "config");
    assert_eq!(p["robot"]["home"]["source"]["arm"]["field"], "arm_home_deg");

    // A scene's arm home outside the limits: one line naming the file and the key, nothing written.
    let bad = homed.replace("[0, -20, 120, 0, 80, -45]", "[0, -20, 170, 0, 80, -45]");
    std::fs::write(dir.join("bad.json"), bad).unwrap();
    let (t, s) = (path("t.csv"), path("bad.json"));
    let out = plan_in(&dir.join("bad"), "2", &["--targets", &t, "--scene", &s, "--stage", "cluster"]);
    assert_user_error(
        &out,
        &format!("{s}: field `arm_home_deg`: the home pose puts joint `joint_3` at 170.000°"),
    );
    assert!(!dir.join("bad").exists());
    // A flag's valid arm overrides it.
    let out = plan_in(
        &dir.join("bad"),
        "2",
        &["--targets", &t, "--scene", &s, "--stage", "cluster", "--home-deg", "0,-20,130,0,70,-45"],
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}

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

fn chromium() -> Option<&'static str> {
    ["/usr/bin/chromium", "/usr/bin/chromium-browser"].into_iter().find(|p| std::path::Path::new(p).exists())
}

fn headless(args: &[&str], profile: &std::path::Path) -> Output {
    Command::new(chromium().unwrap())
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--no-first-run",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn the_report_is_self_contained_holds_the_plans_numbers_and_renders() {
    let dir = temp_dir("plan-report");
    assert!(plan_in(&dir, "2", &["--scenario", "wing-one-side"]).status.success());
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    let plan: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("plan.json")).unwrap()).unwrap();
    let clusters = plan["clusters"].as_array().unwrap().len();
    let motion = plan["metrics"]["motion_time_s"].as_f64().unwrap();
    assert!(html.contains(&format!("data-metric=\"clusters\">{clusters}<")), "cluster count missing");
    assert!(html.contains(&format!("data-metric=\"motion_time_s\">{motion:.1} s")), "motion time missing");
    assert!(
        html.contains("Planning time by stage")
            && html.contains("Motion timeline")
            && html.matches("<svg").count() >= 4
    );
    // The robot at each base pose, top and side, and the replay of every frame.
    assert_eq!(html.matches("<div class=\"views\" data-cluster=").count(), clusters);
    assert_eq!(html.matches("<figure data-view=\"top\">").count(), clusters);
    assert_eq!(html.matches("<figure data-view=\"side\">").count(), clusters);
    // The number in the first `prefix"…"` of a page.
    let number_after = |text: &str, prefix: &str| -> Option<usize> {
        text.split(prefix).nth(1).and_then(|r| r.split('"').next()).and_then(|n| n.parse().ok())
    };
    let frames = number_after(&html, "data-frames=\"").expect("the replay says how many frames it holds");
    assert!(frames > 100, "{frames} replay frames");
    // Self-contained: one inline script, no links to anything outside the file (the SVG namespace
    // is not a fetch).
    assert_eq!(html.matches("<script").count(), 1);
    assert!(!html.contains("<link") && !html.contains("src=\"") && !html.contains("<script src"));
    assert!(
        !html
            .replace("http://www.w3.org/2000/svg", "")
            .replace("http://www.w3.org/1999/xlink", "")
            .contains("http")
    );
    let Some(_) = chromium() else {
        use std::io::Write;
        let _ = writeln!(
            std::io::stderr().lock(),
            "SKIPPED report rendering: no chromium (apt-get install chromium)"
        );
        return;
    };
    let profile = temp_dir("chromium-profile");
    std::fs::create_dir_all(&profile).unwrap();
    let url = format!("file://{}", dir.join("report.html").display());
    let dom = headless(&["--dump-dom", &url], &profile);
    let dom = String::from_utf8_lossy(&dom.stdout);
    assert!(
        dom.contains(&format!("data-metric=\"clusters\">{clusters}<")),
        "the rendered DOM lacks the cluster count"
    );
    // The replay steps through its frames by itself (timers run in virtual time).
    let dom = headless(&["--virtual-time-budget=3000", "--dump-dom", &url], &profile);
    let dom = String::from_utf8_lossy(&dom.stdout);
    let frame =
        number_after(&dom, "id=\"replay-view\" data-frame=\"").expect("the replay's frame in the DOM");
    assert!(frame > 5, "the replay is at frame {frame} after 3 s");
    assert!(dom.contains("<g id=\"replay-robot\"><polygon"), "the replay draws the robot");
    // A screenshot of the report against one of an empty page of the same size: not blank.
    let blank = dir.join("blank.html");
    std::fs::write(&blank, "<!DOCTYPE html><html><body></body></html>").unwrap();
    let shot = |page: &std::path::Path, png: &std::path::Path| {
        let out = headless(
            &[
                &format!("--screenshot={}", png.display()),
                "--window-size=1100,2400",
                &format!("file://{}", page.display()),
            ],
            &profile,
        );
        assert!(png.is_file(), "no screenshot: {}", String::from_utf8_lossy(&out.stderr));
        std::fs::metadata(png).unwrap().len()
    };
    let full = shot(&dir.join("report.html"), &dir.join("report.png"));
    let empty = shot(&blank, &dir.join("blank.png"));
    assert!(
        full > 10 * empty,
        "the report screenshot ({full} bytes) looks blank (an empty page: {empty} bytes)"
    );
    // The arm shows: the same page with the arm and tool hidden renders differently.
    let armless = dir.join("armless.html");
    std::fs::write(&armless, html.replace("</style>", ".ra,.rt{display:none}</style>")).unwrap();
    let (with, without) = (dir.join("report.png"), dir.join("armless.png"));
    shot(&armless, &without);
    assert!(
        std::fs::read(&with).unwrap() != std::fs::read(&without).unwrap(),
        "the screenshot does not show the arm"
    );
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

/// One kind of bad input: the files to write, the command line (`OUT` stands for an empty output
/// folder) and what the one line on stderr must say.
struct Case {
    kind: &'static str,
    files: Vec<(&'static str, Vec<u8>)>,
    args: Vec<&'static str>,
    expect: Vec<&'static str>,
}

fn case(
    kind: &'static str,
    files: &[(&'static str, &[u8])],
    args: &[&'static str],
    expect: &[&'static str],
) -> Case {
    Case {
        kind,
        files: files.iter().map(|(n, b)| (*n, b.to_vec())).collect(),
        args: args.to_vec(),
        expect: expect.to_vec(),
    }
}

const SCENE: &[u8] = br#"{"floor_region": {"x": [-2, 2], "y": [-2, 2], "grid_m": 0.1}}"#;
const TARGETS: &[u8] = b"name,x,y,z,dx,dy,dz\na,0.8,0,0.6,1,0,-1\nb,0.8,0.2,1.0,1,0,-1\n";

/// `plan --targets T --scene S --out OUT --stage cluster`.
fn plan_files(targets: &'static str, scene: &'static str) -> Vec<&'static str> {
    vec!["plan", "--targets", targets, "--scene", scene, "--out", "OUT", "--stage", "cluster"]
}

/// A small valid database file (voxel 0.1 m) and the same bytes with a damaged tail.
fn database_bytes() -> Vec<u8> {
    let robot = reachplan::robot::presets::preset("vs087-ridgeback-drill").unwrap();
    let params = reachplan::reach::ReachParams { voxel_m: 0.1, ..Default::default() };
    reachplan::reach::ReachDatabase::build(&robot, &params, &|_, _| {}).unwrap().to_bytes()
}

/// Replaces the checksum of database bytes so that only the edited part is wrong.
fn reseal(mut bytes: Vec<u8>) -> Vec<u8> {
    let n = bytes.len() - 8;
    let sum = reachplan::reach::file::Fnv::default().bytes(&bytes[..n]).finish();
    bytes[n..].copy_from_slice(&sum.to_le_bytes());
    bytes
}

fn bad_input_cases() -> Vec<Case> {
    let db = database_bytes();
    let mut flipped = db.clone();
    let mid = flipped.len() / 2;
    flipped[mid] ^= 0x40;
    let truncated = db[..db.len() / 3].to_vec();
    // Drop one voxel's `reached` byte and reseal: a consistent checksum over inconsistent sizes.
    let hlen = u32::from_le_bytes(db[8..12].try_into().unwrap()) as usize;
    let mut short = db.clone();
    short.remove(12 + hlen + 8);
    let short = reseal(short);
    let mut version = db.clone();
    version[4..8].copy_from_slice(&7u32.to_le_bytes());
    let version = reseal(version);
    let mut stl_binary = vec![0u8; 84];
    stl_binary[80..84].copy_from_slice(&2u32.to_le_bytes());
    stl_binary.extend_from_slice(&[0u8; 60]); // 2 triangles announced, 1.2 given
    let stl_scene: &[u8] = br#"{"floor_region": {"x": [-2, 2], "y": [-2, 2], "grid_m": 0.1}, "workpiece_mesh": {"file": "part.stl"}}"#;
    let ur5e = reachplan::robot::presets::UR5E_URDF.as_bytes();
    let limits =
        "joint_limits_deg = [[-170, 170], [-120, 120], [-120, 120], [-190, 190], [-120, 120], [-360, 360]]";
    let opw_zero_c2 = format!(
        "name = \"x\"\n[arm]\nopw = {{ a1 = 0.0, a2 = -0.02, b = 0.0, c1 = 0.4, c2 = 0.0, c3 = 0.4, c4 = 0.08 }}\n{limits}\n"
    );
    let cases = vec![
        // Targets: CSV.
        case("csv row with too few fields", &[("t.csv", b"name,x,y,z,dx,dy,dz\na,0.8,0,0.8,1,0,-1\nb,0,0,1,0,0\n"), ("s.json", SCENE)],
            &plan_files("t.csv", "s.json"), &["t.csv:3: the row has 6 fields, the header 7"]),
        case("csv missing column", &[("t.csv", b"name,x,y,dx,dy,dz\na,0.8,0,1,0,-1\n"), ("s.json", SCENE)],
            &plan_files("t.csv", "s.json"), &["t.csv:1: field `z`: missing column"]),
        case("csv incomplete direction columns", &[("t.csv", b"x,y,z,dx,dy\n0,0,1,1,0\n"), ("s.json", SCENE)],
            &plan_files("t.csv", "s.json"), &["t.csv:1: field `dz`: missing column"]),
        case("csv unknown column", &[("t.csv", b"name,x,y,z,dx,dy,dz,w\na,0.8,0,0.8,1,0,-1,3\n"), ("s.json", SCENE)],
            &plan_files("t.csv", "s.json"), &["t.csv:1: field `w`: unknown column"]),
        case("csv column given twice", &[("t.csv", b"x,y,z,dx,dy,dz,x\n0,0,1,1,0,0,0\n"), ("s.json", SCENE)],
            &plan_files("t.csv", "s.json"), &["t.csv:1: field `x`: column given twice"]),
        case("csv NaN", &[("t.csv", b"name,x,y,z,dx,dy,dz\na,0.8,NaN,0.8,1,0,-1\n"), ("s.json", SCENE)],
            &plan_files("t.csv", "s.json"), &["t.csv:2: field `y`: `NaN` is not finite"]),
        case("csv infinity", &[("t.csv", b"name,x,y,z,dx,dy,dz\na,0.8,0,inf,1,0,-1\n"), ("s.json", SCENE)],
            &plan_files("t.csv", "s.json"), &["t.csv:2: field `z`: `inf` is not finite"]),
        case("csv not a number", &[("t.csv", b"name,x,y,z,dx,dy,dz\na,0.8,0,0.8,1,0,abc\n"), ("s.json", SCENE)],
            &plan_files("t.csv", "s.json"), &["t.csv:2: field `dz`: `abc` is not a number"]),
        case("csv zero direction", &[("t.csv", b"name,x,y,z,dx,dy,dz\na,0.8,0,0.8,1,0,-1\nb,0.8,0,0.8,0,0,0\n"), ("s.json", SCENE)],
            &plan_files("t.csv", "s.json"), &["t.csv:3: field `dx`: the direction is zero"]),
        case("csv zero normal", &[("t.csv", b"x,y,z,nx,ny,nz\n0.8,0,0.8,0,0,0\n"), ("s.json", SCENE)],
            &plan_files("t.csv", "s.json"), &["t.csv:2: field `nx`: the direction is zero"]),
        case("csv non-finite direction", &[("t.csv", b"name,x,y,z,dx,dy,dz\na,0.8,0,0.8,1,0,1e400\n"), ("s.json", SCENE)],
            &plan_files("t.csv", "s.json"), &["t.csv:2: field `dz`: `1e400` is not finite"]),
        case("csv empty file", &[("t.csv", b""), ("s.json", SCENE)],
            &plan_files("t.csv", "s.json"), &["t.csv:1: the file is empty"]),
        case("csv header only", &[("t.csv", b"name,x,y,z,dx,dy,dz\n"), ("s.json", SCENE)],
            &plan_files("t.csv", "s.json"), &["t.csv: no targets"]),
        case("csv duplicate target names", &[("t.csv", b"name,x,y,z,dx,dy,dz\na,0.8,0,0.8,1,0,-1\na,0.9,0,0.8,1,0,-1\n"), ("s.json", SCENE)],
            &plan_files("t.csv", "s.json"), &["t.csv:3: field `name`: duplicate target name `a` (first on line 2)"]),
        case("csv empty target name", &[("t.csv", b"name,x,y,z,dx,dy,dz\n,0.8,0,0.8,1,0,-1\n"), ("s.json", SCENE)],
            &plan_files("t.csv", "s.json"), &["t.csv:2: field `name`: empty name"]),
        case("csv no direction columns", &[("t.csv", b"x,y,z\n0,0,1\n"), ("s.json", SCENE)],
            &plan_files("t.csv", "s.json"), &["t.csv:1: no direction columns"]),
        case("csv directions disagree", &[("t.csv", b"x,y,z,dx,dy,dz,polar_deg,azimuth_deg\n0,0,1,1,0,0,45,0\n"), ("s.json", SCENE)],
            &plan_files("t.csv", "s.json"), &["t.csv:2: field `polar_deg`: disagrees with the first direction columns by 45.000°"]),
        case("csv not UTF-8", &[("t.csv", b"\xff\xfe,x\n"), ("s.json", SCENE)],
            &plan_files("t.csv", "s.json"), &["t.csv:1: not UTF-8 text"]),
        case("targets file missing", &[("s.json", SCENE)],
            &plan_files("nothere.csv", "s.json"), &["nothere.csv: No such file"]),
        // Targets: JSON.
        case("json targets syntax", &[("t.json", b"{\"targets\": [\n{\"position\": [0.8, 0, 0.8], \"direction\": [1, 0, -1]},\n]}"), ("s.json", SCENE)],
            &plan_files("t.json", "s.json"), &["t.json:3: trailing comma"]),
        case("json targets unknown field", &[("t.json", b"{\"targets\": [\n{\"position\": [0.8, 0, 0.8], \"direction\": [1, 0, -1], \"colour\": 1}]}"), ("s.json", SCENE)],
            &plan_files("t.json", "s.json"), &["t.json:2: unknown field `colour`"]),
        case("json targets zero direction", &[("t.json", b"[{\"position\": [0.8, 0, 0.8], \"direction\": [0, 0, 0]}]"), ("s.json", SCENE)],
            &plan_files("t.json", "s.json"), &["t.json: field `targets[0].direction`: the direction is zero or not finite"]),
        case("json targets both direction and normal", &[("t.json", b"[{\"position\": [0.8, 0, 0.8], \"direction\": [1, 0, 0], \"normal\": [1, 0, 0]}]"), ("s.json", SCENE)],
            &plan_files("t.json", "s.json"), &["t.json: field `targets[0].direction`: give exactly one of"]),
        // Reach.
        case("target no floor point can reach", &[("t.csv", b"name,x,y,z,dx,dy,dz\na,0.8,0,0.6,1,0,-1\nfar,50,0.2,1.0,1,0,-1\n"), ("s.json", SCENE)],
            &plan_files("t.csv", "s.json"), &["t.csv: 1 of 2 targets cannot be reached: far (no free floor point of the grid reaches it)"]),
        // Scenes.
        case("scene json syntax", &[("t.csv", TARGETS), ("s.json", b"{\"floor_region\": {\"x\": [-2, 2],\n \"y\": [-2 2], \"grid_m\": 0.1}}")],
            &plan_files("t.csv", "s.json"), &["s.json:2: expected `,` or `]` (column 11)"]),
        case("scene unknown key", &[("t.csv", TARGETS), ("s.json", b"{\"floor_region\": {\"x\": [-2, 2], \"y\": [-2, 2], \"grid_m\": 0.1},\n \"obstacle_boxes\": []}")],
            &plan_files("t.csv", "s.json"), &["s.json:2: unknown field `obstacle_boxes`"]),
        case("scene missing floor region", &[("t.csv", TARGETS), ("s.json", b"{}")],
            &plan_files("t.csv", "s.json"), &["s.json:1: missing field `floor_region`"]),
        case("scene number out of range", &[("t.csv", TARGETS), ("s.json", b"{\"floor_region\": {\"x\": [-2, 1e999], \"y\": [-2, 2], \"grid_m\": 0.1}}")],
            &plan_files("t.csv", "s.json"), &["s.json:1: number out of range"]),
        case("floor region inverted", &[("t.csv", TARGETS), ("s.json", br#"{"floor_region": {"x": [2, -2], "y": [-2, 2], "grid_m": 0.1}}"#)],
            &plan_files("t.csv", "s.json"), &["s.json: field `floor_region.x`: [2, -2] is inverted (min > max)"]),
        case("floor region empty", &[("t.csv", TARGETS), ("s.json", br#"{"floor_region": {"x": [-2, 2], "y": [1, 1], "grid_m": 0.1}}"#)],
            &plan_files("t.csv", "s.json"), &["s.json: field `floor_region.y`: [1, 1] is empty (min = max)"]),
        case("floor region blocked everywhere", &[("t.csv", TARGETS), ("s.json", br#"{"floor_region": {"x": [-2, 2], "y": [-2, 2], "grid_m": 0.1}, "obstacles_boxes": [{"name": "slab", "min": [-5, -5, 0], "max": [5, 5, 0.1]}]}"#)],
            &plan_files("t.csv", "s.json"), &["s.json: field `floor_region`: all 1681 points of the floor grid are blocked"]),
        case("obstacle box inverted", &[("t.csv", TARGETS), ("s.json", br#"{"floor_region": {"x": [-2, 2], "y": [-2, 2], "grid_m": 0.1}, "obstacles_boxes": [{"name": "crate", "min": [1, 1, 1], "max": [0, 2, 2]}]}"#)],
            &plan_files("t.csv", "s.json"), &["s.json: field `obstacles_boxes[0] (crate)`: min exceeds max"]),
        case("scene grid zero", &[("t.csv", TARGETS), ("s.json", br#"{"floor_region": {"x": [-2, 2], "y": [-2, 2], "grid_m": 0}}"#)],
            &plan_files("t.csv", "s.json"), &["s.json: field `floor_region.grid_m`: must be positive, got 0"]),
        case("scene grid too fine for memory", &[("t.csv", TARGETS), ("s.json", br#"{"floor_region": {"x": [-2, 2], "y": [-2, 2], "grid_m": 0.00001}}"#)],
            &plan_files("t.csv", "s.json"), &["s.json: field `floor_region.grid_m`: a 0.00001 m grid over [-2, 2] × [-2, 2] m gives 400001 × 400001 = 160000800001 floor points, which would need 6.5 TiB", "the limit is 50000000 points (2.1 GiB)"]),
        case("scene file missing", &[("t.csv", TARGETS)],
            &plan_files("t.csv", "nothere.json"), &["nothere.json: No such file"]),
        // Grid flags.
        case("grid flag zero", &[], &["plan", "--grid-m", "0", "--out", "OUT"], &["invalid parameter `bigraph.grid_m`: must be > 0, got 0"]),
        case("grid flag negative", &[], &["plan", "--grid-m", "-0.1", "--out", "OUT"], &["invalid parameter `bigraph.grid_m`: must be > 0, got -0.1"]),
        case("grid flag NaN", &[], &["plan", "--grid-m", "NaN", "--out", "OUT"], &["invalid parameter `bigraph.grid_m`: must be > 0, got NaN"]),
        case("grid flag too fine for memory", &[], &["plan", "--grid-m", "0.0001", "--out", "OUT"],
            &["invalid parameter `bigraph.grid_m`: a 0.0001 m grid over [-1, 1] × [-1.5, 0.5] m gives 20001 × 20001 = 400040001 floor points, which would need 16.8 GiB", "the limit is 50000000 points"]),
        // Other flags that used to hang or be ignored.
        case("band width zero", &[], &["plan", "--band-width-deg", "0", "--out", "OUT"], &["invalid parameter `region.band_width_deg`: must be ≥ 1, got 0"]),
        case("sample step zero", &[], &["plan", "--sample-dt-s", "0", "--out", "OUT"], &["invalid parameter `motion.sample_dt_s`: must be > 0, got 0"]),
        case("collision resolution zero", &[], &["plan", "--collision-resolution-m", "0", "--out", "OUT"], &["invalid parameter `collision.resolution_m`: must be > 0, got 0"]),
        case("height range inverted", &[], &["plan", "--z-min-m", "1.2", "--z-max-m", "0.4", "--out", "OUT"], &["invalid parameter `region.z_min_m`: 1.2 exceeds z_max_m = 0.4"]),
        case("voxel size zero", &[], &["plan", "--voxel-m", "0", "--out", "OUT"], &["invalid parameter `voxel_m`: must be in [0.005, 1] m, got 0"]),
        // STL.
        case("stl ascii malformed", &[("t.csv", TARGETS), ("s.json", stl_scene), ("part.stl", b"solid p\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0\nendloop\nendfacet\nendsolid\n")],
            &plan_files("t.csv", "s.json"), &["part.stl:5: a vertex needs three finite coordinates"]),
        case("stl binary truncated", &[("t.csv", TARGETS), ("s.json", stl_scene), ("part.stl", &stl_binary)],
            &plan_files("t.csv", "s.json"), &["part.stl: neither a binary STL"]),
        case("stl file missing", &[("t.csv", TARGETS), ("s.json", stl_scene)],
            &plan_files("t.csv", "s.json"), &["part.stl: No such file"]),
        case("mesh transform malformed", &[("t.csv", TARGETS), ("s.json", br#"{"floor_region": {"x": [-2, 2], "y": [-2, 2], "grid_m": 0.1}, "workpiece_mesh": {"file": "part.stl", "transform": "spin 90 deg"}}"#)],
            &plan_files("t.csv", "s.json"), &["s.json: field `workpiece_mesh.transform`: `spin 90 deg`: a step starts with `rotate` or `translate`"]),
        // OR-Library and TSPLIB.
        case("or-library column out of range", &[("scp.txt", b" 3 4 \n 1 2 3 4 \n 2 1 5\n 1 3\n 3 2 3 4 \n")],
            &["cover", "scp.txt"], &["scp.txt:3: expected a column of row 1 (1..=4), found 5: out of range"]),
        case("or-library garbage header", &[("scp.txt", b"3 x\n")],
            &["cover", "scp.txt"], &["scp.txt:1: expected the number of columns n"]),
        case("or-library ends early", &[("scp.txt", b" 3 4 \n 1 2 3 4 \n 2 1 2\n 1 3\n 3 2 3")],
            &["cover", "scp.txt"], &["scp.txt:5: ", "ends early"]),
        case("tsplib without coordinates", &[("t.tsp", b"NAME: t\nTYPE: TSP\nDIMENSION: 3\nEDGE_WEIGHT_TYPE: EUC_2D\nEOF\n")],
            &["tsp", "t.tsp"], &["t.tsp:5: EOF before NODE_COORD_SECTION"]),
        case("tsplib non-finite coordinate", &[("t.tsp", b"NAME: t\nTYPE: TSP\nDIMENSION: 3\nEDGE_WEIGHT_TYPE: EUC_2D\nNODE_COORD_SECTION\n1 0 0\n2 nan 1\n3 1 1\nEOF\n")],
            &["tsp", "t.tsp"], &["t.tsp:7: x `nan` of node 2 is not a finite number"]),
        // Run configurations (TOML).
        case("config toml syntax", &[("c.toml", b"[plan]\nseed = 1\nsolver = \"lrg\n")],
            &["plan", "--config", "c.toml", "--out", "OUT"], &["c.toml:3: invalid basic string"]),
        case("config unknown key", &[("c.toml", b"[plan]\nsolvr = \"lrg\"\n")],
            &["plan", "--config", "c.toml", "--out", "OUT"], &["c.toml:2: unknown field `solvr`"]),
        case("config wrong type", &[("c.toml", b"[plan]\nseed = \"one\"\n")],
            &["plan", "--config", "c.toml", "--out", "OUT"], &["c.toml:2: invalid type: string \"one\", expected u64"]),
        case("config parameter out of range", &[("c.toml", b"[plan.reach]\nvoxel_m = 0.0\n")],
            &["plan", "--config", "c.toml", "--out", "OUT"], &["c.toml: field `plan.reach.voxel_m`: must be in [0.005, 1] m, got 0"]),
        case("config negative sample step", &[("c.toml", b"[plan.motion]\nsample_dt_s = -1.0\n")],
            &["plan", "--config", "c.toml", "--out", "OUT"], &["c.toml: field `plan.motion.sample_dt_s`: must be > 0, got -1"]),
        case("config unknown solver", &[("c.toml", b"[plan.cluster]\nsolver = \"simplex\"\n")],
            &["plan", "--config", "c.toml", "--out", "OUT"], &["c.toml:2: unknown cover solver `simplex` (known: greedy, lpr, lrg, exact)"]),
        case("config key of the old flat layout", &[("c.toml", b"[plan]\nseed = 1\nsolver = \"lrg\"\n")],
            &["plan", "--config", "c.toml", "--out", "OUT"], &["c.toml:3: field `plan.solver`: this key moved to `plan.cluster.solver`"]),
        case("config unknown scenario", &[("c.toml", b"[task]\nscenario = \"fuselage\"\n")],
            &["plan", "--config", "c.toml", "--out", "OUT"], &["c.toml: field `task.scenario`: unknown scenario `fuselage`"]),
        case("config unknown robot preset", &[("c.toml", b"[robot]\npreset = \"r2d2\"\n")],
            &["plan", "--config", "c.toml", "--out", "OUT"], &["c.toml: field `robot.preset`: unknown robot `r2d2`"]),
        case("config targets without scene", &[("c.toml", b"[task]\ntargets = \"t.csv\"\n")],
            &["plan", "--config", "c.toml", "--out", "OUT"], &["c.toml: field `task`: targets and scene go together"]),
        // Robot description files (TOML).
        case("robot inverted joint limits", &[("r.toml", format!("name = \"inv\"\n[arm]\npreset = \"vs087\"\n{}\n", limits.replace("[-170, 170]", "[170, -170]")).as_bytes())],
            &["plan", "--robot-file", "r.toml", "--out", "OUT"], &["r.toml: field `arm.joint_limits_deg`: joint 1: [170, -170]° is inverted: lower must not exceed upper"]),
        case("robot non-OPW parameters given as OPW", &[("r.toml", opw_zero_c2.as_bytes())],
            &["plan", "--robot-file", "r.toml", "--out", "OUT"], &["r.toml: field `arm.opw`: c2 and c3 must be positive (c2 = 0, c3 = 0.4)"]),
        case("robot non-OPW URDF claimed OPW", &[("r.toml", b"name = \"ur\"\n[arm]\nurdf = \"ur5e.urdf\"\nik = \"opw\"\nacceleration_limits_deg_s2 = [300, 300, 300, 300, 300, 300]\n"), ("ur5e.urdf", ur5e)],
            &["plan", "--robot-file", "r.toml", "--out", "OUT"], &["r.toml: field `arm.ik`: `ur` is not an OPW arm: joint 4 is not perpendicular to joint 3"]),
        case("robot non-OPW preset claimed OPW", &[("r.toml", b"name = \"ur\"\n[arm]\npreset = \"ur5e\"\nik = \"opw\"\n")],
            &["plan", "--robot-file", "r.toml", "--out", "OUT"], &["r.toml: field `arm.ik`: `ur5e` is not an OPW arm"]),
        case("robot unknown arm preset", &[("r.toml", b"name = \"x\"\n[arm]\npreset = \"vs088\"\n")],
            &["plan", "--robot-file", "r.toml", "--out", "OUT"], &["r.toml: field `arm.preset`: unknown arm `vs088`"]),
        case("robot toml syntax", &[("r.toml", b"name = \"x\"\n[arm\n")],
            &["plan", "--robot-file", "r.toml", "--out", "OUT"], &["r.toml:2: invalid table header"]),
        case("robot missing name", &[("r.toml", b"[arm]\npreset = \"vs087\"\n")],
            &["plan", "--robot-file", "r.toml", "--out", "OUT"], &["r.toml", "missing field `name`"]),
        case("robot negative velocity", &[("r.toml", b"name = \"x\"\n[arm]\npreset = \"vs087\"\nvelocity_limits_deg_s = [100, 100, -1, 100, 100, 100]\n")],
            &["plan", "--robot-file", "r.toml", "--out", "OUT"], &["r.toml: field `arm.velocity_limits_deg_s`: joint 3: must be positive, got -1"]),
        case("robot URDF malformed", &[("r.toml", b"name = \"x\"\n[arm]\nurdf = \"a.urdf\"\n"), ("a.urdf", b"<robot name=\"a\"><link name=\"b\"></robot>")],
            &["plan", "--robot-file", "r.toml", "--out", "OUT"], &["a.urdf"]),
        // Presets and names.
        case("unknown robot preset", &[], &["plan", "--robot", "r2d2", "--out", "OUT"], &["unknown robot `r2d2` (known: vs087,"]),
        case("unknown scenario", &[], &["plan", "--scenario", "fuselage", "--out", "OUT"], &["unknown scenario `fuselage` (known: wing,"]),
        case("unknown set-cover format", &[("scp.txt", b"1 1\n1\n1 1\n")], &["cover", "scp.txt", "--format", "mps"], &["unknown set-cover format `mps`"]),
        // Database files.
        case("database empty file", &[("db.rpdb", b"")], &["reach", "show", "db.rpdb", "--svg", "OUT/r.svg"], &["db.rpdb: not a reachplan reachability database (bad magic bytes)"]),
        case("database not a database", &[("db.rpdb", b"name,x,y,z\n0,0,0\n".repeat(4).as_slice())], &["reach", "show", "db.rpdb", "--svg", "OUT/r.svg"], &["db.rpdb: not a reachplan reachability database"]),
        case("database truncated", &[("db.rpdb", &truncated)], &["reach", "show", "db.rpdb", "--svg", "OUT/r.svg"], &["db.rpdb: checksum mismatch: the file is damaged or truncated"]),
        case("database bit flipped", &[("db.rpdb", &flipped)], &["reach", "show", "db.rpdb", "--svg", "OUT/r.svg"], &["db.rpdb: checksum mismatch"]),
        case("database sizes mismatched", &[("db.rpdb", &short)], &["reach", "show", "db.rpdb", "--svg", "OUT/r.svg"], &["db.rpdb: size mismatch:", "data bytes follow", "expected: 5 a voxel"]),
        case("database of another format version", &[("db.rpdb", &version)], &["reach", "show", "db.rpdb", "--svg", "OUT/r.svg"], &["db.rpdb: format version 7; this reachplan reads version 1"]),
        case("database build with bad parameters", &[], &["reach", "build", "--samples", "0", "--out", "OUT/db.rpdb", "--svg", "OUT/r.svg"], &["invalid parameter `samples`: must be in 1..=360, got 0"]),
        // Command-line values.
        case("output folder is a file", &[("t.csv", TARGETS)], &["plan", "--out", "t.csv"], &["t.csv: exists and is not a folder"]),
        case("ik zero direction", &[], &["ik", "--robot", "vs087", "--target", "0,0,1,0,0,0"], &["direction (dx,dy,dz) is zero"]),
        case("ik non-finite pose", &[], &["ik", "--robot", "vs087", "--pose", "0,0,1,nan,0,0,0"], &["--pose: values must be finite"]),
    ];
    // Keep the list honest: every kind once.
    let mut kinds: Vec<&str> = cases.iter().map(|c| c.kind).collect();
    kinds.sort_unstable();
    kinds.dedup();
    assert_eq!(kinds.len(), cases.len(), "a kind is listed twice");
    cases
}

/// Every file under `dir`, relative.
fn files_under(dir: &std::path::Path) -> Vec<String> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push(p.strip_prefix(dir).unwrap().display().to_string());
            }
        }
    }
    out.sort();
    out
}

/// Fails unless the cache folder holds only complete entries: `reach-<key>.rpdb` files that load.
fn assert_cache_has_only_complete_entries(cache: &std::path::Path, what: &str) {
    for f in files_under(cache) {
        assert!(
            f.starts_with("reach-") && f.ends_with(".rpdb"),
            "{what}: the cache holds `{f}`, which is not a complete entry"
        );
        reachplan::reach::ReachDatabase::load(&cache.join(&f))
            .unwrap_or_else(|e| panic!("{what}: cache entry {f} is damaged: {e}"));
    }
}

#[test]
fn every_kind_of_bad_input_is_one_line_exit_2_and_writes_nothing() {
    let cases = bad_input_cases();
    assert!(cases.len() >= 30, "{} kinds", cases.len());
    let root = temp_dir("bad-input");
    let mut failures = Vec::new();
    for (i, c) in cases.iter().enumerate() {
        let dir = root.join(format!("{i:02}"));
        let (input, out, cache) = (dir.join("in"), dir.join("out"), dir.join("cache"));
        for d in [&input, &out, &cache] {
            std::fs::create_dir_all(d).unwrap();
        }
        for (name, bytes) in &c.files {
            std::fs::write(input.join(name), bytes).unwrap();
        }
        let out_s = out.to_str().unwrap().to_string();
        let args: Vec<String> = c.args.iter().map(|a| a.replace("OUT", &out_s)).collect();
        let o = Command::new(env!("CARGO_BIN_EXE_reachplan"))
            .args(&args)
            .current_dir(&input)
            .env("REACHPLAN_CACHE_DIR", &cache)
            .env("RAYON_NUM_THREADS", "2")
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        let mut problems = Vec::new();
        if o.status.code() != Some(2) {
            problems.push(format!("exit code {:?}", o.status.code()));
        }
        if err.contains("panicked") {
            problems.push("panicked".to_string());
        }
        if err.trim_end().lines().count() != 1 {
            problems.push(format!("{} lines on stderr", err.trim_end().lines().count()));
        }
        for e in &c.expect {
            if !err.contains(e) {
                problems.push(format!("lacks `{e}`"));
            }
        }
        let written = files_under(&out);
        if !written.is_empty() {
            problems.push(format!("wrote {written:?}"));
        }
        // Nor beside the inputs, which stay as they were.
        let mut inputs: Vec<String> = c.files.iter().map(|(n, _)| n.to_string()).collect();
        inputs.sort();
        if files_under(&input) != inputs {
            problems.push(format!("the input folder now holds {:?}", files_under(&input)));
        }
        for (name, bytes) in &c.files {
            if std::fs::read(input.join(name)).ok().as_ref() != Some(bytes) {
                problems.push(format!("{name} was changed"));
            }
        }
        assert_cache_has_only_complete_entries(&cache, c.kind);
        if problems.is_empty() {
            println!("{:<42} {}", c.kind, err.trim_end());
        } else {
            failures.push(format!(
                "{} (reachplan {}): {}\n    stderr: {}",
                c.kind,
                args.join(" "),
                problems.join("; "),
                err.trim_end()
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} cases fail:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}

/// `reachplan plan` with its own cache folder, without waiting.
fn spawn_plan(out: &std::path::Path, cache: &std::path::Path, extra: &[&str]) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_reachplan"))
        .args(["plan", "--scenario", "wing-one-side", "--stage", "cluster", "--out", out.to_str().unwrap()])
        .args(extra)
        .env("REACHPLAN_CACHE_DIR", cache)
        .env("RAYON_NUM_THREADS", "2")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap()
}

#[cfg(unix)]
#[test]
fn ctrl_c_while_the_database_builds_leaves_no_partial_file_and_the_next_run_succeeds() {
    let dir = temp_dir("ctrl-c");
    let (out, cache) = (dir.join("out"), dir.join("cache"));
    // A fine voxel: the database takes seconds to build, so the signal arrives during the build.
    let fine = ["--voxel-m", "0.025"];
    let mut child = spawn_plan(&out, &cache, &fine);
    std::thread::sleep(std::time::Duration::from_millis(700));
    assert!(
        child.try_wait().unwrap().is_none(),
        "the run ended within 0.7 s, before the signal: the test would prove nothing"
    );
    assert!(files_under(&cache).is_empty(), "the database was written before the signal");
    let kill = Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(kill.success());
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "stderr: {err}");
    assert!(err.contains("interrupted") && !err.contains("panicked"), "{err}");
    assert!(files_under(&out).is_empty(), "an interrupted run wrote {:?}", files_under(&out));
    assert!(files_under(&cache).is_empty(), "an interrupted run left {:?} in the cache", files_under(&cache));
    // The next run with the same parameters builds the database and plans.
    let o = spawn_plan(&out, &cache, &fine).wait_with_output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("(built)"));
    assert!(out.join("plan.json").is_file());
    let entries = files_under(&cache);
    assert_eq!(entries.len(), 1, "{entries:?}");
    assert_cache_has_only_complete_entries(&cache, "after the run");
}

#[test]
fn a_damaged_cache_entry_is_rebuilt_and_replaced() {
    let dir = temp_dir("damaged-cache");
    let (out, cache) = (dir.join("out"), dir.join("cache"));
    let coarse = ["--voxel-m", "0.1", "--quiet"];
    assert!(spawn_plan(&out, &cache, &coarse).wait_with_output().unwrap().status.success());
    let entries = files_under(&cache);
    assert_eq!(entries.len(), 1, "{entries:?}");
    let entry = cache.join(&entries[0]);
    let good = std::fs::read(&entry).unwrap();
    std::fs::write(&entry, &good[..good.len() / 2]).unwrap();
    // A stale temporary of a killed writer is ignored by the lookup.
    std::fs::write(cache.join(format!(".{}.tmp99999-0", entries[0])), b"partial").unwrap();
    let first = std::fs::read(out.join("plan.json")).unwrap();
    std::fs::remove_dir_all(&out).unwrap();
    let o = spawn_plan(&out, &cache, &["--voxel-m", "0.1"]).wait_with_output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("(built)"), "the damaged entry was used");
    assert_eq!(std::fs::read(&entry).unwrap(), good, "the rebuilt entry differs from the first");
    assert_eq!(std::fs::read(out.join("plan.json")).unwrap(), first);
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
