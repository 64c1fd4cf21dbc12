//! Bringing one's own robot (#34): URDFs written the way real ones are (`package://` collision
//! meshes absent, a joint without a velocity, no acceleration limits anywhere, a Panda's joint-4
//! range), each command asking only for what it uses; `--package-path`; flags beside `--config`.

mod common;

use common::{
    SCENE, TARGETS, assert_user_error, plan_in, plans_by_flags_and_by_init_file, reachplan, stdout_json,
    temp_dir,
};
use std::path::Path;

/// The VS-087's URDF as a vendor package would write it: a `package://` collision mesh on
/// `J1`, and `joint_3` without a velocity in its `<limit>` (older files).
fn vendor_urdf() -> String {
    let (text, _) = reachplan::robot::presets::builtin_urdf("vs087").unwrap();
    let mesh = "<link name=\"J1\">\n    <collision><geometry><mesh filename=\"package://vendor_support/meshes/j1.stl\"/>\
                </geometry></collision>\n  </link>";
    let text = text.replacen("<link name=\"J1\"/>", mesh, 1);
    let j3 = text.find("<joint name=\"joint_3\"").unwrap();
    let (head, tail) = text.split_at(j3);
    let tail = tail.replacen(" velocity=\"", " xvelocity=\"", 1);
    // `xvelocity` is no URDF attribute: the joint gives no velocity.
    assert!(tail.contains("xvelocity"));
    format!("{head}{tail}")
}

/// A binary STL of the box `[-h, h]³`.
fn box_stl(h: f32) -> Vec<u8> {
    let c = |i: usize| {
        [if i & 1 == 0 { -h } else { h }, if i & 2 == 0 { -h } else { h }, if i & 4 == 0 { -h } else { h }]
    };
    let faces = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
    let mut out = vec![0u8; 80];
    out.extend(12u32.to_le_bytes());
    for f in faces {
        for t in [[f[0], f[1], f[2]], [f[0], f[2], f[3]]] {
            out.extend([0f32; 3].iter().flat_map(|v| v.to_le_bytes()));
            for i in t {
                out.extend(c(i).iter().flat_map(|v| v.to_le_bytes()));
            }
            out.extend(0u16.to_le_bytes());
        }
    }
    out
}

/// `DIR/vendor.urdf` and, under `DIR/ws/vendor_support`, the package with its mesh.
fn vendor_files(dir: &Path) -> (String, String) {
    std::fs::create_dir_all(dir.join("ws/vendor_support/meshes")).unwrap();
    std::fs::write(dir.join("vendor.urdf"), vendor_urdf()).unwrap();
    std::fs::write(
        dir.join("ws/vendor_support/package.xml"),
        "<?xml version=\"1.0\"?>\n<package format=\"2\"><name>vendor_support</name></package>\n",
    )
    .unwrap();
    std::fs::write(dir.join("ws/vendor_support/meshes/j1.stl"), box_stl(0.05)).unwrap();
    (dir.join("vendor.urdf").display().to_string(), dir.join("ws").display().to_string())
}

#[test]
fn ik_robots_and_reach_build_ask_for_the_chain_and_its_limits_only() {
    let dir = temp_dir("own-robot-kinematics");
    let (urdf, _) = vendor_files(&dir);
    // No acceleration limits, a joint without a velocity, a mesh on no package path: none of
    // them is asked by IK, `robots` or the reachability database.
    let v = stdout_json(&reachplan(&[
        "ik",
        "--urdf",
        &urdf,
        "--tip-link",
        "flange",
        "--pose",
        "0.45,0,0.5,0,1,0,0",
        "--json",
    ]));
    let solutions = v["solutions"].as_array().unwrap_or_else(|| panic!("{v}"));
    assert!(!solutions.is_empty(), "{v}");
    let v = stdout_json(&reachplan(&["robots", "--urdf", &urdf, "--tip-link", "flange", "--json"]));
    assert_eq!(v["ik"], "opw", "{v}");
    // `robots` shows the home `plan` would derive, folded with the meshes where they load, and
    // says why not where they do not.
    let note =
        |v: &serde_json::Value| v["home"]["source"]["arm"]["note"].as_str().unwrap_or_default().to_string();
    let unfolded = note(&v);
    assert!(
        unfolded.contains("not folded: its collision shapes do not load")
            && unfolded.contains("vendor_support"),
        "{v}"
    );
    let ws = dir.join("ws").display().to_string();
    let v = stdout_json(&reachplan(&[
        "robots",
        "--urdf",
        &urdf,
        "--tip-link",
        "flange",
        "--package-path",
        &ws,
        "--json",
    ]));
    assert!(note(&v).starts_with("no home given") && !note(&v).contains("not folded"), "{v}");
    let db = dir.join("db.rpdb");
    let out = reachplan(&[
        "reach",
        "build",
        "--urdf",
        &urdf,
        "--tip-link",
        "flange",
        "--voxel-m",
        "0.1",
        "--out",
        db.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(db.is_file());
}

#[test]
fn plan_asks_for_meshes_where_it_checks_collisions_and_for_rates_where_it_times_moves() {
    let dir = temp_dir("own-robot-plan");
    let (urdf, ws) = vendor_files(&dir);
    std::fs::write(dir.join("t.csv"), TARGETS).unwrap();
    std::fs::write(dir.join("s.json"), SCENE).unwrap();
    let (t, s) = (dir.join("t.csv").display().to_string(), dir.join("s.json").display().to_string());
    let arm = |extra: &[&str]| -> Vec<String> {
        let mut v: Vec<String> = [
            "--targets",
            &t,
            "--scene",
            &s,
            "--urdf",
            &urdf,
            "--tip-link",
            "flange",
            "--mount",
            "0.2115,0,0.32",
        ]
        .iter()
        .map(|x| x.to_string())
        .collect();
        v.extend(extra.iter().map(|x| x.to_string()));
        v
    };
    let run = |name: &str, args: &[String]| {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        plan_in(&dir.join(name), "2", &args)
    };
    // The mesh is needed for collisions: its package is named, with the flag that finds it.
    let out = run("no-mesh", &arm(&["--stage", "cluster"]));
    assert_user_error(&out, "cannot find the package `vendor_support`");
    assert!(String::from_utf8_lossy(&out.stderr).contains("--package-path"));
    assert!(!dir.join("no-mesh").exists());
    // With it, the placement runs without any velocity or acceleration limit.
    let out = run("cluster", &arm(&["--package-path", &ws, "--stage", "cluster"]));
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let plan: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("cluster/plan.json")).unwrap()).unwrap();
    assert!(!plan["clusters"].as_array().unwrap().is_empty());
    assert_eq!(
        (&plan["robot"]["velocity_limits"], &plan["robot"]["acceleration_limits"]),
        (&serde_json::Value::Null, &serde_json::Value::Null)
    );
    // Sequencing and motion time the moves: the joint without a velocity is named, and the flag.
    let out = run("motion", &arm(&["--package-path", &ws]));
    assert_user_error(&out, "has no velocity limits (no velocity in the <limit> of `joint_3`)");
    assert!(String::from_utf8_lossy(&out.stderr).contains("--velocity-limits-deg-s"));
    let out = run("motion", &arm(&["--package-path", &ws, "--velocity-limits-deg-s", "100"]));
    assert_user_error(&out, "has no acceleration limits");
    assert!(String::from_utf8_lossy(&out.stderr).contains("--acceleration-limits-deg-s2"));
    assert!(!dir.join("motion").exists());
    // A folder that is not one is named.
    let out = run("bad-path", &arm(&["--package-path", "/no/such/folder", "--stage", "cluster"]));
    assert_user_error(&out, "--package-path: `/no/such/folder` is not a folder");
}

/// A 7-axis arm whose joint 4 range excludes zero, as every Franka Panda's does.
fn panda_like_urdf() -> String {
    let joint = |i: usize, xyz: &str, rpy: &str, lo: f64, hi: f64| {
        format!(
            "  <joint name=\"j{i}\" type=\"revolute\"><origin xyz=\"{xyz}\" rpy=\"{rpy}\"/><parent link=\"l{}\"/>\
             <child link=\"l{i}\"/><axis xyz=\"0 0 1\"/><limit lower=\"{lo}\" upper=\"{hi}\" velocity=\"2.175\" effort=\"87\"/></joint>\n",
            i - 1
        )
    };
    let mut s = "<robot name=\"panda_like\">\n".to_string();
    for i in 0..=7 {
        s += &format!("  <link name=\"l{i}\"/>\n");
    }
    s += &joint(1, "0 0 0.333", "0 0 0", -2.8973, 2.8973);
    s += &joint(2, "0 0 0", "-1.5707963267948966 0 0", -1.7628, 1.7628);
    s += &joint(3, "0 -0.316 0", "1.5707963267948966 0 0", -2.8973, 2.8973);
    s += &joint(4, "0.0825 0 0", "1.5707963267948966 0 0", -3.0718, -0.0698);
    s += &joint(5, "-0.0825 0.384 0", "-1.5707963267948966 0 0", -2.8973, 2.8973);
    s += &joint(6, "0 0 0", "1.5707963267948966 0 0", -0.0175, 3.7525);
    s += &joint(7, "0.088 0 0", "1.5707963267948966 0 0", -2.8973, 2.8973);
    s + "</robot>\n"
}

#[test]
fn an_arm_whose_zero_is_outside_its_limits_gets_a_derived_home_not_an_error() {
    let dir = temp_dir("own-robot-panda");
    std::fs::create_dir_all(&dir).unwrap();
    let urdf = dir.join("panda_like.urdf");
    std::fs::write(&urdf, panda_like_urdf()).unwrap();
    let urdf = urdf.to_str().unwrap();
    let v = stdout_json(&reachplan(&["robots", "--urdf", urdf, "--tip-link", "l7", "--json"]));
    // The home `plan` would take, as `robots` shows it: derived from zero with `j4` at its nearer
    // limit, then folded (no meshes to read: the stand-in capsules), within every limit.
    let arm: Vec<f64> = v["home"]["arm"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    let limits = [[-2.8973, 2.8973], [-1.7628, 1.7628], [-2.8973, 2.8973], [-3.0718, -0.0698]];
    assert!(arm.iter().zip(limits).all(|(q, [lo, hi])| (lo..=hi).contains(q)), "{v}");
    let note = v["home"]["source"]["arm"]["note"].as_str().unwrap();
    assert!(note.starts_with("no home given: the most compact collision-free of 2000"), "{note}");
    let out = reachplan(&["ik", "--urdf", urdf, "--tip-link", "l7", "--pose", "0.4,0,0.5,0,1,0,0"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    // A home given by the user and outside the limits is still an error, naming the flag.
    let out = reachplan(&["robots", "--urdf", urdf, "--tip-link", "l7", "--home-deg", "0,0,0,0,0,0,0"]);
    assert_user_error(&out, "--home-deg: the home pose puts joint `j4` at 0.000°");
}

#[test]
fn planning_flags_beside_config_override_its_keys_and_the_summary_says_so() {
    let dir = temp_dir("own-robot-config");
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = dir.join("run.toml");
    std::fs::write(&cfg, "[task]\nscenario = \"wing-one-side\"\n\n[plan]\nstage = \"motion\"\n\n[plan.bigraph]\ngrid_m = 0.2\n")
        .unwrap();
    let cfg = cfg.to_str().unwrap();
    let out = plan_in(&dir.join("o"), "2", &["--config", cfg, "--stage", "cluster", "--grid-m", "0.1"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains(&format!(
            "config       {cfg}; from the command line: --grid-m (bigraph.grid_m), --stage (stage)"
        )),
        "{text}"
    );
    // The cluster stage, no trajectory; the very plan of a file that gives both values itself.
    assert!(!dir.join("o/trajectory.csv").exists());
    let same = dir.join("same.toml");
    std::fs::write(&same, "[task]\nscenario = \"wing-one-side\"\n\n[plan]\nstage = \"cluster\"\n\n[plan.bigraph]\ngrid_m = 0.1\n")
        .unwrap();
    let out = plan_in(&dir.join("same"), "2", &["--config", same.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(
        std::fs::read(dir.join("o/plan.json")).unwrap(),
        std::fs::read(dir.join("same/plan.json")).unwrap()
    );
    // And not the file's own values' plan (its 0.2 m grid).
    let out = plan_in(&dir.join("file"), "2", &["--config", cfg, "--stage", "cluster"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_ne!(
        std::fs::read(dir.join("o/plan.json")).unwrap(),
        std::fs::read(dir.join("file/plan.json")).unwrap()
    );
    // A flag that the file decides instead is refused, not ignored.
    let out = plan_in(&dir.join("x"), "2", &["--config", cfg, "--panel-targets", "10"]);
    assert_user_error(&out, "--panel-targets is not used with --config");
    assert!(!dir.join("x").exists());
}

#[test]
fn a_drill_flag_gives_a_bare_urdf_the_shapes_to_drill_with_and_init_writes_the_same() {
    let dir = temp_dir("own-robot-drill");
    std::fs::create_dir_all(&dir).unwrap();
    let (text, tip) = reachplan::robot::presets::builtin_urdf("vs087").unwrap();
    let urdf = dir.join("arm.urdf");
    std::fs::write(&urdf, text).unwrap();
    let urdf = urdf.to_str().unwrap();
    let parts = [
        "--tip-link",
        tip,
        "--mount",
        "0.2115,0,0.32",
        "--tool",
        "-0.08485,0.08485,0.15155,0,0,0",
        "--mobile-base",
        "ridgeback",
        "--acceleration-limits-deg-s2",
        "600",
        "--home-deg",
        "0,-20,130,0,70,-45",
        "--home-base",
        "0,-2,90",
        "--drill",
        "0.05,0.005",
    ];
    // Through motion with the drilling cycle, every hole drilled; the robot file `init` writes
    // from the same flags holds the same shapes: the same plan.
    let (a, b, toml) = plans_by_flags_and_by_init_file(&dir, urdf, &parts, &["--scenario", "wing-one-side"]);
    assert_eq!(toml.matches("[[geometry.tool]]  # from --drill").count(), 3, "{toml}");
    assert!(a == b, "the flags and the robot file init wrote give different plans");
    assert_eq!(a["visits"].as_array().unwrap().len(), 264);
    // A bad drill is named.
    let mut bad = vec!["--scenario", "wing-one-side", "--urdf", urdf];
    bad.extend(&parts[..parts.len() - 1]);
    bad.push("0.05");
    assert_user_error(&plan_in(&dir.join("bad"), "2", &bad), "--drill: expected BIT_LENGTH_M,BIT_RADIUS_M");
}
