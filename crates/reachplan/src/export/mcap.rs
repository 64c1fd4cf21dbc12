//! `plan.mcap`: the plan as a ROS 2 bag — an MCAP file of profile `ros2`, CDR messages with
//! `ros2msg` schemas ([`cdr`](super::cdr)), as `ros2 bag record` writes one — for `ros2 bag
//! play`, RViz, Foxglove or any MCAP reader (rosbags reads it).
//!
//! | topic | type | when |
//! |---|---|---|
//! | `/robot_description` | `std_msgs/msg/String` | once, at 0: `robot.urdf` (with the robot's geometry) |
//! | `/tf_static` | `tf2_msgs/msg/TFMessage` | once: base → arm root (the mount), arm tip → `tool_tip` |
//! | `/markers` | `visualization_msgs/msg/MarkerArray` | once: each target (an arrow from its pre-pose, coloured by cluster), each base pose's footprint, the obstacles, the workpiece ([`WorkpieceMarker`]) |
//! | `/joint_states` | `sensor_msgs/msg/JointState` | every trajectory sample: positions and velocities |
//! | `/tf` | `tf2_msgs/msg/TFMessage` | `map` → base and every arm link, as `robot_state_publisher` would: at the first and last sample, after every jump, and at most every [`TF_PERIOD_S`] in between |
//! | `/joint_trajectory` | `trajectory_msgs/msg/JointTrajectory` | at each segment's start: the segment of [`ros::segments`](super::ros::segments) as `trajectory.yaml` gives it |
//! | `/base_path` | `nav_msgs/msg/Path` | at each segment's start: the base's poses over the segment |
//!
//! A fleet's recording ([`fleet_mcap`]) holds every robot: robot `k`'s own topics under
//! `/robot_k` (`/robot_k/joint_states`, …, its targets and base poses in `/robot_k/markers`), its
//! frames prefixed `robot_k/` in the shared `/tf` and `/tf_static`, the scene's obstacles and
//! workpiece in `/markers`; the messages in time order.
//!
//! Log and publish times are the samples' times since the plan's start in nanoseconds (rounded
//! once); a message's `header.stamp` is the same time. Chunks are not compressed (the `mcap`
//! crate's LZ4 and Zstd codecs are C libraries, which the default build does not link).

use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::Path;

use glam::{DQuat, DVec3};
use serde_json::{Value, json};

use super::{Frames, nanoseconds, sec_nanosec};
use crate::error::{Error, Result};
use crate::motion::trajectory::Sample;
use crate::plan::Plan;
use crate::robot::{Iso3, Robot};
use crate::task::Task;
use crate::task::scene::Scene;
use crate::task::stl::TriMesh;

/// The file's name.
pub const FILE: &str = "plan.mcap";

/// The longest time between two `/tf` messages, s (the joint states come at every sample).
pub const TF_PERIOD_S: f64 = 0.1;

fn time(ns: u64) -> Value {
    let (sec, nanosec) = sec_nanosec(ns);
    json!({ "sec": sec, "nanosec": nanosec })
}

fn header(ns: u64, frame: &str) -> Value {
    json!({ "stamp": time(ns), "frame_id": frame })
}

fn transform(ns: u64, parent: &str, child: &str, iso: &Iso3) -> Value {
    let (t, q) = (iso.translation, iso.rotation);
    json!({
        "header": header(ns, parent),
        "child_frame_id": child,
        "transform": {
            "translation": { "x": t.x, "y": t.y, "z": t.z },
            "rotation": { "x": q.x, "y": q.y, "z": q.z, "w": q.w },
        },
    })
}

fn point(p: DVec3) -> Value {
    json!({ "x": p.x, "y": p.y, "z": p.z })
}

/// A `visualization_msgs/msg/Marker` in `map`.
fn marker(ns: &str, id: usize, kind: u8, points: Vec<Value>, scale: [f64; 3], rgba: [f64; 4]) -> Value {
    json!({
        "header": header(0, "map"),
        "ns": ns,
        "id": id,
        "type": kind,
        "action": 0,
        "pose": { "position": point(DVec3::ZERO), "orientation": { "x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0 } },
        "scale": { "x": scale[0], "y": scale[1], "z": scale[2] },
        "color": { "r": rgba[0], "g": rgba[1], "b": rgba[2], "a": rgba[3] },
        "lifetime": time(0),
        "frame_locked": false,
        "points": points,
        "colors": [],
        "text": "",
        "mesh_resource": "",
        "mesh_use_embedded_materials": false,
    })
}

/// How the recording shows the workpiece.
#[derive(Debug, Clone, PartialEq)]
pub enum WorkpieceMarker<'a> {
    /// The scene has none.
    None,
    /// A `TRIANGLE_LIST` marker with the mesh's triangles (up to
    /// [`EMBEDDED_TRIANGLES_MAX`](super::EMBEDDED_TRIANGLES_MAX)).
    Triangles(&'a TriMesh),
    /// A `MESH_RESOURCE` marker naming the mesh's file (`file://` and its absolute path, as RViz's
    /// resource retriever and Foxglove read it): the triangles are written once, beside the
    /// recording.
    File(String),
}

impl<'a> WorkpieceMarker<'a> {
    /// The scene's workpiece as triangles, or past `EMBEDDED_TRIANGLES_MAX` as the file `file`
    /// (an absolute path).
    pub fn for_scene(scene: &'a Scene, file: &Path) -> Self {
        match &scene.workpiece {
            None => Self::None,
            Some(w) if w.mesh.triangles.len() <= super::EMBEDDED_TRIANGLES_MAX => Self::Triangles(&w.mesh),
            Some(_) => Self::File(file_uri(file)),
        }
    }
}

/// The `file://` URI of an absolute path: each byte outside RFC 3986's unreserved characters
/// and `/` percent-encoded (a space, `#` or `%` in a folder's name stays a path).
pub fn file_uri(path: &Path) -> String {
    let text = path.to_string_lossy();
    let mut out = String::from("file://");
    for b in text.bytes() {
        if b.is_ascii_alphanumeric() || b"-._~/".contains(&b) {
            out.push(char::from(b));
        } else {
            out += &format!("%{b:02X}");
        }
    }
    out
}

/// The colour of cluster `c`, as the report draws it (`[r, g, b]` in 0–1).
fn cluster_rgb(c: usize) -> [f64; 3] {
    let p = crate::report::svg::cluster_colour(c);
    [p.0, p.1, p.2].map(|v| f64::from(v) / 255.0)
}

struct Recorder {
    writer: ::mcap::Writer<Cursor<Vec<u8>>>,
    channels: BTreeMap<String, (u16, u32, &'static str)>,
}

/// The topics and their message types.
pub const TOPICS: [(&str, &str); 7] = [
    ("/robot_description", "std_msgs/msg/String"),
    ("/tf_static", "tf2_msgs/msg/TFMessage"),
    ("/markers", "visualization_msgs/msg/MarkerArray"),
    ("/joint_states", "sensor_msgs/msg/JointState"),
    ("/tf", "tf2_msgs/msg/TFMessage"),
    ("/joint_trajectory", "trajectory_msgs/msg/JointTrajectory"),
    ("/base_path", "nav_msgs/msg/Path"),
];

/// The topics shared by every robot of a fleet's recording: the transforms (each robot's frames
/// prefixed) and the scene's markers.
const SHARED: [&str; 3] = ["/tf_static", "/markers", "/tf"];

/// The transforms' topics: shared in a fleet's recording, no robot's own.
const TF: [&str; 2] = ["/tf_static", "/tf"];

fn cdr_error(message: String) -> Error {
    Error::Export { file: FILE.into(), message }
}

fn mcap_error(e: ::mcap::McapError) -> Error {
    Error::Export { file: FILE.into(), message: e.to_string() }
}

impl Recorder {
    /// A recording of `topics` (name, message type, in channel order) with `metadata`.
    fn new(topics: &[(String, &'static str)], metadata: BTreeMap<String, String>) -> Result<Self> {
        let options = ::mcap::WriteOptions::new().compression(None).profile("ros2");
        let mut writer = options.create(Cursor::new(Vec::new())).map_err(mcap_error)?;
        let mut ids: BTreeMap<&str, u16> = BTreeMap::new();
        let mut channels = BTreeMap::new();
        for (topic, schema) in topics {
            let id = match ids.get(schema) {
                Some(id) => *id,
                None => {
                    let text = super::cdr::schema_text(schema).map_err(cdr_error)?;
                    let id = writer.add_schema(schema, "ros2msg", text.as_bytes()).map_err(mcap_error)?;
                    ids.insert(schema, id);
                    id
                }
            };
            let id = writer.add_channel(id, topic, "cdr", &BTreeMap::new()).map_err(mcap_error)?;
            channels.insert(topic.clone(), (id, 0, *schema));
        }
        let metadata = ::mcap::records::Metadata { name: "reachplan".into(), metadata };
        writer.write_metadata(&metadata).map_err(mcap_error)?;
        Ok(Self { writer, channels })
    }

    fn write(&mut self, topic: &str, ns: u64, message: &Value) -> Result<()> {
        let (channel_id, sequence, schema) = self.channels.get_mut(topic).expect("every topic has a channel");
        let header = ::mcap::records::MessageHeader {
            channel_id: *channel_id,
            sequence: *sequence,
            log_time: ns,
            publish_time: ns,
        };
        *sequence += 1;
        let bytes = super::cdr::encode(schema, message).map_err(cdr_error)?;
        self.writer.write_to_known_channel(&header, &bytes).map_err(mcap_error)
    }

    fn finish(mut self) -> Result<Vec<u8>> {
        self.writer.finish().map_err(mcap_error)?;
        Ok(self.writer.into_inner().into_inner())
    }
}

/// A robot's markers: its targets, its base poses' footprints.
fn robot_markers(plan: &Plan, robot: &Robot) -> Vec<Value> {
    let mut out = Vec::new();
    let cluster_of: BTreeMap<usize, usize> = plan
        .clusters
        .iter()
        .enumerate()
        .flat_map(|(c, cl)| cl.targets.iter().map(move |&t| (t, c)))
        .collect();
    for (k, t) in plan.targets.iter().enumerate() {
        let (p, d) = (DVec3::from(t.position), DVec3::from(t.direction));
        let rgb = cluster_of.get(&k).map_or([0.3, 0.3, 0.3], |&c| cluster_rgb(c));
        let from = p - plan.standoff_m.max(0.02) * d;
        out.push(marker(
            "targets",
            k,
            0,
            vec![point(from), point(p)],
            [0.003, 0.008, 0.01],
            [rgb[0], rgb[1], rgb[2], 1.0],
        ));
    }
    if let Some(base) = robot.base.as_ref() {
        let f = base.footprint;
        for (c, cl) in plan.clusters.iter().enumerate() {
            let iso = cl.base.iso();
            let corners = [
                [f.x_m[0], f.y_m[0]],
                [f.x_m[1], f.y_m[0]],
                [f.x_m[1], f.y_m[1]],
                [f.x_m[0], f.y_m[1]],
                [f.x_m[0], f.y_m[0]],
            ];
            let points =
                corners.iter().map(|&[x, y]| point(iso.transform_point(DVec3::new(x, y, 0.01)))).collect();
            let rgb = cluster_rgb(c);
            out.push(marker("base_poses", c, 4, points, [0.01, 0.0, 0.0], [rgb[0], rgb[1], rgb[2], 1.0]));
        }
    }
    out
}

/// The scene's markers: the obstacles, the workpiece.
fn scene_markers(scene: &Scene, workpiece: &WorkpieceMarker) -> Vec<Value> {
    let mut out = Vec::new();
    for (k, b) in scene.obstacles.iter().enumerate() {
        let size = (2.0 * b.half_extents()).to_array();
        let mut m = marker("obstacles", k, 1, Vec::new(), size, [0.6, 0.6, 0.6, 0.5]);
        let (at, q) = (b.pose().translation, b.pose().rotation);
        m["pose"]["position"] = point(at);
        m["pose"]["orientation"] = json!({ "x": q.x, "y": q.y, "z": q.z, "w": q.w });
        out.push(m);
    }
    let colour = [0.75, 0.75, 0.8, 0.6];
    match workpiece {
        WorkpieceMarker::None => {}
        WorkpieceMarker::Triangles(mesh) => {
            let points = mesh
                .triangles
                .iter()
                .flat_map(|t| t.iter().map(|&i| point(mesh.vertices[i as usize])))
                .collect();
            out.push(marker("workpiece", 0, 11, points, [1.0, 1.0, 1.0], colour));
        }
        WorkpieceMarker::File(uri) => {
            let mut m = marker("workpiece", 0, 10, Vec::new(), [1.0, 1.0, 1.0], colour);
            m["mesh_resource"] = json!(uri);
            out.push(m);
        }
    }
    out
}

/// A segment's `JointTrajectory` (times from its start) and the base's `Path` over it (one pose
/// for an arm segment), as `trajectory.yaml` gives them.
fn segment_messages(part: &[Sample], seg: &super::ros::Segment, frames: &Frames) -> (Value, Value) {
    let t0 = nanoseconds(part[0].t);
    let points: Vec<Value> = part
        .iter()
        .map(|s| {
            json!({
                "positions": s.joints,
                "velocities": s.velocities,
                "accelerations": s.accelerations,
                "time_from_start": time(nanoseconds(s.t) - t0),
            })
        })
        .collect();
    let trajectory =
        json!({ "header": header(t0, &frames.links[0]), "joint_names": frames.joints, "points": points });
    let poses = if seg.kind == super::ros::SegmentKind::Arm { &part[..1] } else { part };
    let poses: Vec<Value> = poses
        .iter()
        .map(|s| {
            let q = DQuat::from_rotation_z(s.base[2]);
            json!({
                "header": header(nanoseconds(s.t), &frames.world),
                "pose": {
                    "position": point(DVec3::new(s.base[0], s.base[1], 0.0)),
                    "orientation": { "x": q.x, "y": q.y, "z": q.z, "w": q.w },
                },
            })
        })
        .collect();
    (trajectory, json!({ "header": header(t0, &frames.world), "poses": poses }))
}

/// One robot's part of a recording: its topics (`{topics}/joint_states`, …), its frames, and
/// where its trajectory has got to.
struct Stream<'a> {
    topics: String,
    robot: &'a Robot,
    frames: Frames,
    samples: &'a [Sample],
    segments: Vec<super::ros::Segment>,
    next_segment: usize,
    jumps: Vec<usize>,
    last_tf: Option<f64>,
    next: usize,
}

impl<'a> Stream<'a> {
    /// `plan`'s stream, its topics under `topics` (`""` for a plan's own), its frames prefixed by
    /// `frame_prefix`.
    fn new(plan: &'a Plan, robot: &'a Robot, topics: &str, frame_prefix: &str) -> Self {
        Stream {
            topics: topics.to_string(),
            robot,
            frames: Frames::of(robot).prefixed(frame_prefix),
            samples: plan.trajectory.as_deref().unwrap_or(&[]),
            segments: super::ros::segments(plan),
            next_segment: 0,
            jumps: plan
                .metrics
                .motion
                .as_ref()
                .map_or_else(Vec::new, |m| m.unplanned_moves.iter().map(|u| u.sample).collect()),
            last_tf: None,
            next: 0,
        }
    }

    /// The messages at time 0: the description, the static transforms, the markers (with
    /// `scene`'s before the robot's, or none when they go elsewhere).
    fn write_start(&self, rec: &mut Recorder, plan: &Plan, scene: Option<Vec<Value>>) -> Result<()> {
        let (topics, frames, robot) = (&self.topics, &self.frames, self.robot);
        let urdf = super::urdf::robot_urdf(robot);
        rec.write(&format!("{topics}/robot_description"), 0, &json!({ "data": urdf }))?;
        let links = &frames.links;
        let chain = &robot.arm.chain;
        let statics = vec![
            transform(0, &frames.base, &links[0], &robot.mount),
            transform(0, &links[chain.dof()], &links[chain.dof() + 1], &chain.tip),
            transform(0, &links[chain.dof() + 1], &frames.tool, &robot.tool),
        ];
        rec.write("/tf_static", 0, &json!({ "transforms": statics }))?;
        let mut markers = robot_markers(plan, robot);
        let markers_topic = match scene {
            Some(s) => {
                markers.extend(s);
                "/markers".to_string()
            }
            None => format!("{topics}/markers"),
        };
        rec.write(&markers_topic, 0, &json!({ "markers": markers }))
    }

    /// When its next sample is, ns (`None` after its last).
    fn next_ns(&self) -> Option<u64> {
        self.samples.get(self.next).map(|s| nanoseconds(s.t))
    }

    /// Writes its next sample's messages: the segments starting there, the joint state, the
    /// transforms when due.
    fn write_next(&mut self, rec: &mut Recorder) -> Result<()> {
        let (i, samples, frames, topics) = (self.next, self.samples, &self.frames, &self.topics);
        let s = &samples[i];
        let ns = nanoseconds(s.t);
        // The segments in the order they start (ros::segments gives them so).
        while let Some(seg) = self.segments.get(self.next_segment).filter(|g| g.first == i) {
            let (trajectory, path) = segment_messages(&samples[seg.first..=seg.last], seg, frames);
            rec.write(&format!("{topics}/joint_trajectory"), ns, &trajectory)?;
            rec.write(&format!("{topics}/base_path"), ns, &path)?;
            self.next_segment += 1;
        }
        let state = json!({
            "header": header(ns, ""),
            "name": frames.joints,
            "position": s.joints,
            "velocity": s.velocities,
            "effort": [],
        });
        rec.write(&format!("{topics}/joint_states"), ns, &state)?;
        let due = self.last_tf.is_none_or(|t| s.t - t >= TF_PERIOD_S - 1e-9)
            || i + 1 == samples.len()
            || self.jumps.contains(&i);
        if due {
            let (links, chain) = (&frames.links, &self.robot.arm.chain);
            let base = Iso3::new(DQuat::from_rotation_z(s.base[2]), DVec3::new(s.base[0], s.base[1], 0.0));
            let mut tfs = vec![transform(ns, &frames.world, &frames.base, &base)];
            for (j, (joint, &q)) in chain.joints.iter().zip(&s.joints).enumerate() {
                let iso = joint.origin * Iso3::from_rotation(DQuat::from_axis_angle(joint.axis, q));
                tfs.push(transform(ns, &links[j], &links[j + 1], &iso));
            }
            rec.write("/tf", ns, &json!({ "transforms": tfs }))?;
            self.last_tf = Some(s.t);
        }
        self.next += 1;
        Ok(())
    }
}

/// `plan.mcap` for a plan with a trajectory (see the module's documentation), the workpiece shown
/// as `workpiece` says.
pub fn plan_mcap(plan: &Plan, task: &Task, robot: &Robot, workpiece: &WorkpieceMarker) -> Result<Vec<u8>> {
    let topics: Vec<(String, &str)> = TOPICS.iter().map(|&(t, ty)| (t.to_string(), ty)).collect();
    let metadata = BTreeMap::from([
        ("format".to_string(), crate::plan::file::PLAN_FORMAT.to_string()),
        ("task".to_string(), plan.task.clone()),
        ("robot".to_string(), plan.robot.name.clone()),
    ]);
    let mut rec = Recorder::new(&topics, metadata)?;
    let mut stream = Stream::new(plan, robot, "", "");
    stream.write_start(&mut rec, plan, Some(scene_markers(&task.scene, workpiece)))?;
    while stream.next_ns().is_some() {
        stream.write_next(&mut rec)?;
    }
    rec.finish()
}

/// A fleet's `plan.mcap`: every robot's plan on the shared clock, robot `k`'s own topics under
/// `/robot_k` (`/robot_k/joint_states`, `/robot_k/robot_description`, its targets and base
/// poses in `/robot_k/markers`, …) and its frames prefixed `robot_k/` in the shared `/tf` and
/// `/tf_static` (`map` shared); the scene's obstacles and workpiece in `/markers`. Messages are
/// written in time order (robot order at one time).
pub fn fleet_mcap(plans: &[(&Plan, &Robot)], scene: &Scene, workpiece: &WorkpieceMarker) -> Result<Vec<u8>> {
    let names = |k: usize| (format!("/robot_{k}"), format!("robot_{k}/"));
    // The transforms and the scene's markers shared; every other topic each robot's own.
    let mut topics: Vec<(String, &str)> =
        TOPICS.iter().filter(|(t, _)| SHARED.contains(t)).map(|&(t, ty)| (t.to_string(), ty)).collect();
    for k in 0..plans.len() {
        let own = TOPICS.iter().filter(|(t, _)| !TF.contains(t));
        topics.extend(own.map(|&(t, ty)| (format!("{}{t}", names(k).0), ty)));
    }
    let robots: Vec<&str> = plans.iter().map(|(p, _)| p.robot.name.as_str()).collect();
    let metadata = BTreeMap::from([
        ("format".to_string(), crate::fleet::FLEET_FORMAT.to_string()),
        ("task".to_string(), plans.first().map_or(String::new(), |(p, _)| p.task.clone())),
        ("robots".to_string(), robots.join(", ")),
    ]);
    let mut rec = Recorder::new(&topics, metadata)?;
    rec.write("/markers", 0, &json!({ "markers": scene_markers(scene, workpiece) }))?;
    let mut streams: Vec<Stream> = Vec::with_capacity(plans.len());
    for (k, &(plan, robot)) in plans.iter().enumerate() {
        let (topics, frames) = names(k);
        let stream = Stream::new(plan, robot, &topics, &frames);
        stream.write_start(&mut rec, plan, None)?;
        streams.push(stream);
    }
    // The stream whose next sample comes first (the lowest robot at a tie).
    while let Some(k) =
        (0..streams.len()).filter(|&k| streams[k].next_ns().is_some()).min_by_key(|&k| streams[k].next_ns())
    {
        streams[k].write_next(&mut rec)?;
    }
    rec.finish()
}
