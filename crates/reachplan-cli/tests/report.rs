//! `report.html`: self-contained, holding the plan's numbers, and (with Chromium installed)
//! rendering the robot and its replay.

mod common;

use common::{plan_in, temp_dir};
use std::process::{Command, Output};

/// The Chromium binary, when installed.
fn chromium() -> Option<&'static str> {
    ["/usr/bin/chromium", "/usr/bin/chromium-browser"].into_iter().find(|p| std::path::Path::new(p).exists())
}

/// Headless Chromium run with `args` in the profile folder `profile`.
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
