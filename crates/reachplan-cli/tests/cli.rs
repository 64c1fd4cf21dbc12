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
        let (dp, dr) = arm.fk(&std::array::from_fn(|i| q[i])).distance(&want);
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
    let plan: serde_json::Value = serde_json::from_slice(&pa).unwrap();
    assert_eq!(plan["format"], "reachplan.plan/1");
    assert_eq!(plan["targets"].as_array().unwrap().len(), 336);
    assert!(!plan["clusters"].as_array().unwrap().is_empty());
    // The URDF written next to the plan reads back with the same kinematics.
    let urdf = reachplan::robot::SerialChain::from_urdf_file(&a.join("robot.urdf"), Some("flange")).unwrap();
    let arm = reachplan::robot::presets::preset("vs087-ridgeback-drill").unwrap().arm;
    for q in reachplan::robot::random_joints(&arm, 50, 9) {
        let (dp, dr) = urdf.fk(&q).distance(&arm.fk(&q));
        assert!(dp < 1e-12 && dr < 1e-12);
    }
}

#[test]
fn plan_refuses_bad_input_without_writing_files() {
    let dir = temp_dir("plan-bad");
    let targets = dir.with_extension("csv");
    std::fs::write(&targets, "name,x,y,z,dx,dy,dz\na,0,0,1,0,0,0\n").unwrap();
    let out = plan_in(&dir, "1", &["--targets", targets.to_str().unwrap(), "--scene", "/nonexistent.json"]);
    assert_user_error(&out, ":2: field `dx`: the direction is zero");
    assert!(!dir.exists(), "no output may be written on error");
    assert_user_error(&plan_in(&dir, "1", &["--grid-m", "0"]), "floor_region.grid_m");
    assert_user_error(&plan_in(&dir, "1", &["--scenario", "nope"]), "unknown scenario `nope`");
    assert!(!dir.exists());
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
    // Self-contained: no scripts, no links to anything outside the file (the SVG namespace is not a fetch).
    assert!(!html.contains("<script") && !html.contains("<link") && !html.contains("src=\""));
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
