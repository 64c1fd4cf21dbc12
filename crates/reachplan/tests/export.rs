//! The ROS-shaped exports read back: every trajectory sample is in `trajectory.yaml` and in
//! `plan.mcap` with its time and joints, and the recording's transforms put the tool where FK
//! does.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::OnceLock;

use reachplan::export::{self, OutputFile};
use reachplan::glam::{DQuat, DVec3};
use reachplan::plan::{Outcome, Stage};
use reachplan::robot::Iso3;
use reachplan::task::{Task, scenarios};
use yaml_rust2::{Yaml, YamlLoader};

use crate::common;

/// The one-sided wing through motion, its task and its output files.
pub fn planned() -> &'static (Outcome, Task, Vec<OutputFile>) {
    static PLAN: OnceLock<(Outcome, Task, Vec<OutputFile>)> = OnceLock::new();
    PLAN.get_or_init(|| {
        let task = scenarios::scenario("wing-one-side").unwrap();
        let outcome = common::plan(&task, &common::config_to(Stage::Motion));
        let files = export::files(&outcome, &task, &common::drill_robot(), None, Path::new("out")).unwrap();
        (outcome, task, files)
    })
}

fn file<'a>(files: &'a [OutputFile], name: &str) -> &'a [u8] {
    &files.iter().find(|f| f.name == name).unwrap_or_else(|| panic!("{name} is written")).bytes
}

fn f(y: &Yaml) -> f64 {
    y.as_f64().unwrap_or_else(|| panic!("a float, got {y:?}"))
}

fn ns_of(stamp: &Yaml) -> u64 {
    stamp["sec"].as_i64().unwrap() as u64 * 1_000_000_000 + stamp["nanosec"].as_i64().unwrap() as u64
}

fn floats(y: &Yaml) -> Vec<f64> {
    y.as_vec().unwrap().iter().map(f).collect()
}

fn yaw_of(q: &Yaml) -> f64 {
    DQuat::from_xyzw(f(&q["x"]), f(&q["y"]), f(&q["z"]), f(&q["w"]))
        .to_euler(reachplan::glam::EulerRot::ZYX)
        .0
}

#[test]
fn every_sample_is_in_trajectory_yaml_with_its_time_joints_and_base() {
    let (outcome, _, files) = planned();
    let samples = outcome.plan.trajectory.as_ref().unwrap();
    let text = std::str::from_utf8(file(files, "trajectory.yaml")).unwrap();
    let doc = &YamlLoader::load_from_str(text).unwrap()[0];
    assert_eq!(doc["format"].as_str(), Some("reachplan.ros/1"));
    assert_eq!(doc["complete"].as_bool(), Some(true));
    let names: Vec<&str> = doc["joint_names"].as_vec().unwrap().iter().map(|n| n.as_str().unwrap()).collect();
    let robot = common::drill_robot();
    let expected: Vec<&str> = robot.arm.chain.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, expected);
    // Every point, by time: joints and base.
    let mut points: BTreeMap<u64, (Vec<f64>, Option<[f64; 3]>)> = BTreeMap::new();
    let segments = doc["segments"].as_vec().unwrap();
    assert!(segments.len() >= 3, "base moves and arm work: {} segments", segments.len());
    for seg in segments {
        let jt = &seg["joint_trajectory"];
        let stamp = ns_of(&jt["header"]["stamp"]);
        assert_eq!(jt["joint_names"].as_vec().unwrap().len(), 6);
        for p in jt["points"].as_vec().unwrap() {
            let t = stamp + ns_of(&p["time_from_start"]);
            assert_eq!(floats(&p["velocities"]).len(), 6);
            assert_eq!(floats(&p["accelerations"]).len(), 6);
            points.entry(t).or_insert((floats(&p["positions"]), None));
        }
        let poses = seg["base_path"]["poses"].as_vec().unwrap();
        assert!(!poses.is_empty());
        if seg["kind"].as_str() == Some("arm") {
            assert_eq!(poses.len(), 1, "an arm segment's base stands still");
        }
        for p in poses {
            let t = ns_of(&p["header"]["stamp"]);
            let pos = &p["pose"]["position"];
            let base = [f(&pos["x"]), f(&pos["y"]), yaw_of(&p["pose"]["orientation"])];
            points.get_mut(&t).expect("each pose is at a point's time").1 = Some(base);
        }
    }
    assert_eq!(points.len(), samples.len(), "every sample once by time (boundaries are shared)");
    for (s, (&t, (q, base))) in samples.iter().zip(&points) {
        assert!((t as f64 * 1e-9 - s.t).abs() <= 1e-9, "time {} vs {}", t as f64 * 1e-9, s.t);
        for (a, b) in q.iter().zip(&s.joints) {
            assert!((a - b).abs() <= 1e-9, "joint {a} vs {b} at t = {}", s.t);
        }
        if let Some(b) = base {
            assert!((b[0] - s.base[0]).abs() <= 1e-9 && (b[1] - s.base[1]).abs() <= 1e-9);
            let dyaw = reachplan::robot::wrap_angle(b[2] - s.base[2]);
            assert!(dyaw.abs() <= 1e-9, "yaw {} vs {}", b[2], s.base[2]);
        }
    }
    // Every base pose the base moves through is in some base path.
    let moving =
        samples.iter().filter(|s| s.phase.name() == "base" || s.phase.name() == "whole_body").count();
    let with_base = points.values().filter(|(_, b)| b.is_some()).count();
    assert!(with_base >= moving, "{with_base} poses for {moving} moving samples");
}

#[test]
#[allow(clippy::needless_range_loop)] // six joints of parallel arrays
fn the_velocities_and_accelerations_are_the_trajectorys_own_derivatives() {
    let (outcome, _, _) = planned();
    let samples = outcome.plan.trajectory.as_ref().unwrap();
    let robot = common::drill_robot();
    // TOPP-RA holds the limits at its grid points; between them they may be exceeded by the
    // path's curvature over a grid step (the verifier's `RATE_TOL`).
    let acc = robot.arm.acceleration_limits.unwrap().map(|a| a * (1.0 + crate::verify::checks::RATE_TOL));
    // Between two samples the velocity changes at most as fast as the acceleration limit, so the
    // trapezoid of the velocities is within A·dt²/4 of the step; where the acceleration is
    // smooth over the step (most steps), Δq = (v0 + v1)·dt/2 + (a0 − a1)·dt²/12 to rounding.
    let (mut steps, mut exact, mut worst) = (0usize, 0usize, 0.0f64);
    // The exact formula is asked of the moves between stops (straight joint pieces, whole-body
    // and base paths; this plan blends no transfer), whose acceleration switches a few times
    // per piece. A drilling cycle's strokes (a 35 mm rapid in about 0.15 s, on a path curved in
    // joint space) switch it at every TOPP-RA grid segment, about every 1.5 ms: a 20 ms step
    // sees many switches there (40–55 % of their steps are exact on the wing), and only the
    // trapezoid bound applies.
    let smooth = |p: reachplan::motion::trajectory::SamplePhase| {
        matches!(p.name(), "transfer" | "whole_body" | "base")
    };
    let mut smooth_steps = 0usize;
    for w in samples.windows(2) {
        let dt = w[1].t - w[0].t;
        if dt < 1e-4 || w[0].phase != w[1].phase {
            continue;
        }
        steps += 1;
        let mut all_exact = true;
        for j in 0..6 {
            let (v0, v1, a0, a1) =
                (w[0].velocities[j], w[1].velocities[j], w[0].accelerations[j], w[1].accelerations[j]);
            let dq = w[1].joints[j] - w[0].joints[j];
            let trapezoid = (dq - 0.5 * (v0 + v1) * dt).abs();
            worst = worst.max(trapezoid / (acc[j] * dt * dt / 4.0));
            all_exact &= (dq - 0.5 * (v0 + v1) * dt - (a0 - a1) * dt * dt / 12.0).abs() < 1e-7;
        }
        if smooth(w[0].phase) {
            smooth_steps += 1;
            exact += usize::from(all_exact);
        }
    }
    assert!(steps > samples.len() / 2, "{steps} of {} sample pairs compared", samples.len());
    assert!(worst <= 1.0 + 1e-6, "the velocities do not integrate to the positions: {worst:.3} of A·dt²/4");
    assert!(smooth_steps * 4 > steps, "{smooth_steps} of {steps} steps between stops");
    assert!(exact * 10 >= smooth_steps * 7, "only {exact} of {smooth_steps} steps are exact where smooth");
    // They keep the limits the trajectory was timed with.
    for s in samples {
        for j in 0..6 {
            let v = robot.arm.velocity_limits.unwrap()[j] * (1.0 + crate::verify::checks::RATE_TOL);
            assert!(s.velocities[j].abs() <= v, "{:?} at {}", s.velocities, s.t);
            assert!(s.accelerations[j].abs() <= acc[j], "{:?} at {}", s.accelerations, s.t);
        }
    }
    // At rest where the trajectory holds still: at the holes and at the ends.
    for s in
        samples.iter().filter(|s| s.phase.name() == "dwell").chain([&samples[0], samples.last().unwrap()])
    {
        assert!(s.velocities.iter().all(|v| v.abs() < 1e-6), "moving at rest: {:?}", s.velocities);
    }
}

/// The messages of an MCAP file.
fn bytes_count(bytes: &[u8]) -> u64 {
    mcap::MessageStream::new(bytes).unwrap().count() as u64
}

/// A transform message's pose.
fn tf_iso(tf: &serde_json::Value) -> Iso3 {
    let (t, r) = (&tf["transform"]["translation"], &tf["transform"]["rotation"]);
    let g = |v: &serde_json::Value, k: &str| v[k].as_f64().unwrap();
    Iso3::new(
        DQuat::from_xyzw(g(r, "x"), g(r, "y"), g(r, "z"), g(r, "w")),
        DVec3::new(g(t, "x"), g(t, "y"), g(t, "z")),
    )
}

/// The transforms of `messages` (`tf2_msgs/TFMessage`s) as child → (parent, pose).
pub fn tf_edges(messages: &[(u64, serde_json::Value)]) -> BTreeMap<String, (String, Iso3)> {
    let mut edges = BTreeMap::new();
    for (_, m) in messages {
        for tf in m["transforms"].as_array().unwrap() {
            edges.insert(
                tf["child_frame_id"].as_str().unwrap().into(),
                (tf["header"]["frame_id"].as_str().unwrap().into(), tf_iso(tf)),
            );
        }
    }
    edges
}

/// `frame`'s pose in `map`: `msg`'s transforms over `edges`.
pub fn in_map(edges: &BTreeMap<String, (String, Iso3)>, msg: &serde_json::Value, frame: &str) -> Iso3 {
    let mut e = edges.clone();
    e.extend(tf_edges(&[(0, msg.clone())]));
    let mut frame = frame.to_string();
    let mut pose = Iso3::IDENTITY;
    while frame != "map" {
        let (parent, step) = e.get(&frame).unwrap_or_else(|| panic!("no transform to {frame}"));
        pose = *step * pose;
        frame = parent.clone();
    }
    pose
}

/// An MCAP file's messages decoded, by topic: (log time, message), in the file's order.
pub fn decoded(bytes: &[u8]) -> BTreeMap<String, Vec<(u64, serde_json::Value)>> {
    let mut by_topic: BTreeMap<String, Vec<(u64, serde_json::Value)>> = BTreeMap::new();
    for m in mcap::MessageStream::new(bytes).unwrap() {
        let m = m.unwrap();
        let schema = m.channel.schema.as_ref().expect("every channel has a schema");
        let v = export::cdr::decode(&schema.name, &m.data).unwrap();
        by_topic.entry(m.channel.topic.clone()).or_default().push((m.log_time, v));
    }
    by_topic
}

#[test]
fn plan_mcap_replays_every_sample_and_its_transforms_put_the_tool_where_fk_does() {
    let (outcome, task, files) = planned();
    let plan = &outcome.plan;
    let samples = plan.trajectory.as_ref().unwrap();
    let robot = common::drill_robot();
    let bytes = file(files, "plan.mcap");
    let mut by_topic: BTreeMap<String, Vec<(u64, serde_json::Value)>> = BTreeMap::new();
    let summary = mcap::Summary::read(bytes).unwrap().expect("a summary");
    assert_eq!(summary.stats.as_ref().map(|s| s.message_count), Some(bytes_count(bytes)));
    for m in mcap::MessageStream::new(bytes).unwrap() {
        let m = m.unwrap();
        assert_eq!(m.channel.message_encoding, "cdr");
        let schema = m.channel.schema.as_ref().expect("every channel has a schema");
        assert_eq!(schema.encoding, "ros2msg");
        let text = std::str::from_utf8(&schema.data).unwrap();
        assert_eq!(text, export::cdr::schema_text(&schema.name).unwrap());
        assert_eq!(m.log_time, m.publish_time);
        let v = export::cdr::decode(&schema.name, &m.data).unwrap();
        // What decodes encodes to the same bytes.
        assert_eq!(export::cdr::encode(&schema.name, &v).unwrap(), &m.data[..]);
        by_topic.entry(m.channel.topic.clone()).or_default().push((m.log_time, v));
    }
    // A ROS 2 bag: the header's profile.
    assert_eq!(bytes[8], 0x01, "the header record first");
    let profile_len = u32::from_le_bytes(bytes[17..21].try_into().unwrap()) as usize;
    assert_eq!(&bytes[21..21 + profile_len], b"ros2");
    // The plan's own segments, as trajectory.yaml cuts them.
    let segments = export::ros::segments(plan);
    assert_eq!(by_topic["/joint_trajectory"].len(), segments.len());
    assert_eq!(by_topic["/base_path"].len(), segments.len());
    for ((_, jt), seg) in by_topic["/joint_trajectory"].iter().zip(&segments) {
        assert_eq!(jt["points"].as_array().unwrap().len(), seg.last - seg.first + 1);
    }
    // Joint states: one per sample, same time and joints.
    let states = &by_topic["/joint_states"];
    assert_eq!(states.len(), samples.len());
    for ((t, v), s) in states.iter().zip(samples) {
        assert!((*t as f64 * 1e-9 - s.t).abs() <= 1e-9);
        let stamp = &v["header"]["stamp"];
        let ns = stamp["sec"].as_u64().unwrap() * 1_000_000_000 + stamp["nanosec"].as_u64().unwrap();
        assert_eq!(ns, *t);
        let q: Vec<f64> = v["position"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
        assert_eq!(q.len(), 6);
        for (a, b) in q.iter().zip(&s.joints) {
            assert!((a - b).abs() <= 1e-9);
        }
        assert_eq!(v["name"].as_array().unwrap().len(), 6);
    }
    // Markers: a marker per target, per base pose, per obstacle, and the workpiece.
    let markers = &by_topic["/markers"][0].1["markers"];
    let count = |ns: &str| markers.as_array().unwrap().iter().filter(|m| m["ns"] == ns).count();
    assert_eq!(count("targets"), plan.targets.len());
    assert_eq!(count("base_poses"), plan.clusters.len());
    assert_eq!(count("obstacles"), task.scene.obstacles.len());
    assert_eq!(count("workpiece"), usize::from(task.scene.workpiece.is_some()));
    assert!(by_topic["/robot_description"][0].1["data"].as_str().unwrap().contains("<robot"));
    // The transforms: every /tf, composed with /tf_static, gives the tool pose of FK.
    let edges = tf_edges(&by_topic["/tf_static"]);
    let tfs = &by_topic["/tf"];
    // At most a period and a sample step apart, and at the first and last sample.
    assert_eq!(tfs[0].0, 0);
    assert_eq!(tfs.last().unwrap().0, export::nanoseconds(samples.last().unwrap().t));
    for w in tfs.windows(2) {
        let gap = (w[1].0 - w[0].0) as f64 * 1e-9;
        assert!(gap <= export::mcap::TF_PERIOD_S + 0.02 + 1e-9, "/tf {gap} s apart");
    }
    let by_time: BTreeMap<u64, usize> =
        samples.iter().enumerate().map(|(i, s)| (export::nanoseconds(s.t), i)).collect();
    for (t, msg) in tfs {
        let pose = in_map(&edges, msg, "tool_tip");
        let s = &samples[by_time[t]];
        let base = reachplan::robot::BasePose::new(s.base[0], s.base[1], s.base[2]);
        let fk = robot.tool_pose(&base, &s.joints);
        let (dp, da) = pose.distance(&fk);
        assert!(dp < 1e-9 && da < 1e-9, "the recording's tool is {dp} m, {da} rad from FK at t = {}", s.t);
    }
}

#[test]
fn the_files_are_the_same_bytes_for_the_same_plan() {
    let (outcome, task, files) = planned();
    let again = export::files(outcome, task, &common::drill_robot(), None, Path::new("out")).unwrap();
    for (a, b) in files.iter().zip(&again) {
        assert_eq!(a.name, b.name);
        assert!(a.bytes == b.bytes, "{} differs", a.name);
    }
}

/// The `/markers` message of a recording, decoded.
fn markers_of(bytes: &[u8]) -> serde_json::Value {
    let m =
        mcap::MessageStream::new(bytes).unwrap().map(|m| m.unwrap()).find(|m| m.channel.topic == "/markers");
    let m = m.expect("a /markers message");
    export::cdr::decode(&m.channel.schema.as_ref().unwrap().name, &m.data).unwrap()["markers"].clone()
}

#[test]
fn a_cad_size_workpiece_is_written_once_and_the_recording_refers_to_its_file() {
    let (outcome, coarse, files) = planned();
    // The coarse wing rides in the recording as its own triangles.
    let workpiece = |markers: &serde_json::Value| {
        markers.as_array().unwrap().iter().find(|m| m["ns"] == "workpiece").unwrap().clone()
    };
    let small = workpiece(&markers_of(file(files, "plan.mcap")));
    let mesh = &coarse.scene.workpiece.as_ref().unwrap().mesh;
    assert_eq!(small["type"], 11);
    assert_eq!(small["points"].as_array().unwrap().len(), 3 * mesh.triangles.len());
    // The same plan in a scene whose workpiece is the same surface at 53 248 triangles.
    let mut fine = coarse.clone();
    let w = fine.scene.workpiece.as_mut().unwrap();
    w.mesh = w.mesh.subdivided(3);
    assert!(w.mesh.triangles.len() > export::EMBEDDED_TRIANGLES_MAX);
    let folder = Path::new("some out/cad #1");
    let big = export::files(outcome, &fine, &common::drill_robot(), None, folder).unwrap();
    let m = workpiece(&markers_of(file(&big, "plan.mcap")));
    assert_eq!(m["type"], 10, "a MESH_RESOURCE marker");
    assert!(m["points"].as_array().unwrap().is_empty());
    let expected = std::path::absolute(folder).unwrap().join(export::WORKPIECE_FILE);
    let uri = m["mesh_resource"].as_str().unwrap();
    assert!(uri.starts_with("file:///") && uri.ends_with("/some%20out/cad%20%231/workpiece.stl"), "{uri}");
    assert_eq!(uri, reachplan::export::mcap::file_uri(&expected));
    // The file it names holds the mesh (binary STL: single precision), in the scene's frame.
    let stl = reachplan::task::stl::parse_stl(file(&big, export::WORKPIECE_FILE), "workpiece.stl").unwrap();
    let fine_mesh = &fine.scene.workpiece.as_ref().unwrap().mesh;
    assert_eq!(stl.triangles.len(), fine_mesh.triangles.len());
    for (a, b) in stl.triangles.iter().zip(&fine_mesh.triangles) {
        for (&i, &j) in a.iter().zip(b) {
            assert!(stl.vertices[i as usize].distance(fine_mesh.vertices[j as usize]) < 1e-6);
        }
    }
    // Written once: the recording does not grow with the mesh (the 64× finer mesh adds nothing
    // but the URI); the other files are the coarse run's, bytes for bytes.
    let grown = file(&big, "plan.mcap").len() as f64 / file(files, "plan.mcap").len() as f64;
    assert!(grown < 1.0, "plan.mcap {grown:.3}× the coarse one's");
    for name in ["plan.json", "trajectory.yaml", "robot.urdf"] {
        assert!(file(&big, name) == file(files, name), "{name} differs");
    }
}
