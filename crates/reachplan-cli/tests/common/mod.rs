//! Helpers the CLI test binaries share: running `reachplan`, reading its output and errors,
//! temporary folders, and the small scene and targets files.

// Each test binary uses only some of these.
#![allow(dead_code)]

use std::process::{Command, Output};

/// Runs the binary with `args` and waits for it.
pub fn reachplan(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_reachplan")).args(args).output().expect("the binary runs")
}

/// The JSON on stdout of a run that must have succeeded.
pub fn stdout_json(out: &Output) -> serde_json::Value {
    assert!(out.status.success(), "stderr: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("stdout is JSON")
}

/// Exit code 2, one line on stderr that contains `needle`, and no panic.
pub fn assert_user_error(out: &Output, needle: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {err}");
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line expected: {err}");
    assert!(err.contains(needle), "expected `{needle}` in: {err}");
}

/// Folder `name` under the tests' temporary folder, removed (not created).
pub fn temp_dir(name: &str) -> std::path::PathBuf {
    let d = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// `reachplan plan --out DIR EXTRA…` on `threads` threads, with the tests' shared database cache.
pub fn plan_in(dir: &std::path::Path, threads: &str, extra: &[&str]) -> Output {
    let mut args = vec!["plan", "--out", dir.to_str().unwrap()];
    args.extend_from_slice(extra);
    Command::new(env!("CARGO_BIN_EXE_reachplan"))
        .args(&args)
        .env("RAYON_NUM_THREADS", threads)
        .env("REACHPLAN_CACHE_DIR", std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("cli-cache"))
        .output()
        .unwrap()
}

/// Every file under `dir`, relative.
pub fn files_under(dir: &std::path::Path) -> Vec<String> {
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

/// A scene of a 4 m × 4 m floor, nothing on it.
pub const SCENE: &[u8] = br#"{"floor_region": {"x": [-2, 2], "y": [-2, 2], "grid_m": 0.1}}"#;
/// Two targets within reach from that floor.
pub const TARGETS: &[u8] = b"name,x,y,z,dx,dy,dz\na,0.8,0,0.6,1,0,-1\nb,0.8,0.2,1.0,1,0,-1\n";

/// Plans `task` (more `plan` arguments) twice under `dir`: with the URDF at `urdf` completed by
/// the flags `parts`, and from the robot file `init --robot-from-urdf` writes from the same flags
/// (`dir/robot.toml`). Returns both plan.json files, with what may differ between them blanked
/// (the robot's name: the URDF's stem vs the file's `name`; the home's source: the flags vs the
/// file), and the robot file's text.
pub fn plans_by_flags_and_by_init_file(
    dir: &std::path::Path,
    urdf: &str,
    parts: &[&str],
    task: &[&str],
) -> (serde_json::Value, serde_json::Value, String) {
    let mut args = vec!["--urdf", urdf];
    args.extend(parts);
    args.extend(task);
    let out = plan_in(&dir.join("flags"), "2", &args);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let robot_toml = dir.join("robot.toml");
    let mut init = vec!["init", "--robot-from-urdf", urdf];
    init.extend(parts);
    init.push(robot_toml.to_str().unwrap());
    let out = reachplan(&init);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let mut args = vec!["--robot-file", robot_toml.to_str().unwrap()];
    args.extend(task);
    let out = plan_in(&dir.join("file"), "2", &args);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let plan = |d: &str| -> serde_json::Value {
        let mut v: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.join(d).join("plan.json")).unwrap()).unwrap();
        v["robot"]["name"] = serde_json::Value::Null;
        v["robot"]["home"]["source"] = serde_json::Value::Null;
        v
    };
    (plan("flags"), plan("file"), std::fs::read_to_string(&robot_toml).unwrap())
}
