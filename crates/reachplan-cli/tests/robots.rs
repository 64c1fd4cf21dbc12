//! Robots as a user gives them: the presets and description files (`robots`), IK (`ik`), a URDF
//! arm completed by flags, and where the home comes from.

mod common;

use common::{
    SCENE, TARGETS, assert_user_error, plan_in, plans_by_flags_and_by_init_file, reachplan, stdout_json,
    temp_dir,
};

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
    // The same parts written once into a robot file, then planned from it: the same plan.
    let (a, b, toml) = plans_by_flags_and_by_init_file(&dir, urdf_s, &parts, &["--stage", "cluster"]);
    assert!(toml.contains("urdf = \"my_arm.urdf\"") && toml.contains("[base]"), "{toml}");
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

/// The home through the binary, in plan.json, the trajectory's first and last samples and the
/// summary: a flag (or the run configuration's `[home]`) first; then the scene's `base_home`
/// over the robot's, and the robot's own arm home over the scene's `arm_home_deg` (a scene is
/// written for one arm), which only a robot without a home of its own takes, and skips (noted)
/// where it does not fit the arm.
#[test]
fn the_arm_home_is_the_robots_over_the_scenes_and_the_base_home_the_scenes_over_the_robots() {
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

    // The scene's base home: the trajectory starts and ends there; the summary says where it
    // came from. The preset keeps its own arm home.
    let (p, text) = run("scene", "homed.json", &[]);
    let (base, arm) = ends(&p);
    assert!(close(&base, &[-1.0, -1.5, 0.5]), "{base:?}");
    assert!(close(&arm, &preset_arm), "{arm:?}");
    assert_eq!(p["robot"]["home"]["source"]["arm"], serde_json::json!({"from": "robot"}));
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

    // The run configuration's `[home]` over the scene's, the arm still the robot's.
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
    assert_eq!(p["robot"]["home"]["source"]["arm"], serde_json::json!({"from": "robot"}));

    // An arm with no home of its own (a URDF completed by flags, no --home-deg) takes the
    // scene's; one outside its limits is skipped, the derived home saying so.
    let (text, tip) = reachplan::robot::presets::builtin_urdf("vs087").unwrap();
    std::fs::write(dir.join("arm.urdf"), text).unwrap();
    let urdf = path("arm.urdf");
    let arm_flags =
        ["--urdf", urdf.as_str(), "--tip-link", tip, "--mount", "0.2115,0,0.32", "--stage", "cluster"];
    let (p, _) = run("urdf-scene", "homed.json", &arm_flags);
    assert!(close(&f(&p["robot"]["home"]["arm"]), &deg([0.0, -20.0, 120.0, 0.0, 80.0, -45.0])));
    assert_eq!(p["robot"]["home"]["source"]["arm"]["field"], "arm_home_deg");
    let bad = homed.replace("[0, -20, 120, 0, 80, -45]", "[0, -20, 170, 0, 80, -45]");
    std::fs::write(dir.join("bad.json"), bad).unwrap();
    let (p, text) = run("urdf-bad-scene", "bad.json", &arm_flags);
    assert!(close(&f(&p["robot"]["home"]["arm"]), &[0.0; 6]), "{}", p["robot"]["home"]);
    let note = p["robot"]["home"]["source"]["arm"]["note"].as_str().unwrap();
    assert!(
        note.starts_with("no home given: every joint at zero; scene `")
            && note
                .ends_with("(`arm_home_deg`) skipped: puts joint `joint_3` at 170.000°, outside its limits"),
        "{note}"
    );
    assert!(text.contains(&format!("arm (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)° from derived: {note}")), "{text}");
    // With the preset, the bad scene's arm home is not asked at all.
    let (p, _) = run("preset-bad-scene", "bad.json", &["--stage", "cluster"]);
    assert!(close(&f(&p["robot"]["home"]["arm"]), &preset_arm));
    // A flag's arm home, outside the limits, is an error naming the flag.
    let (t, s) = (path("t.csv"), path("bad.json"));
    let out = plan_in(
        &dir.join("bad-flag"),
        "2",
        &["--targets", &t, "--scene", &s, "--stage", "cluster", "--home-deg", "0,-20,170,0,70,-45"],
    );
    assert_user_error(&out, "--home-deg");
    assert!(!dir.join("bad-flag").exists());
}
