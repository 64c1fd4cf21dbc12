//! ROS 2 messages without ROS: the definitions of the message types `plan.mcap` records, their
//! `ros2msg` schema text (what rosbag2 writes into an MCAP file), and CDR encoding (XCDR1, little
//! endian, the encapsulation header `00 01 00 00`) of a message given as JSON, walking its
//! definition. A decoder reads it back (for the tests and for users of this module).
//!
//! - **Definitions** ([`DEFINITIONS`]): each type's own fields, as a `.msg` file lists them
//!   (`type name`, `type[] name` for a sequence), types named `package/Type`; the message types
//!   of ROS 2 Humble and Jazzy (the same for these). Constants are left out (not part of the
//!   encoding).
//! - **Schema text** ([`schema_text`]): the type's own definition, then every type it uses, each
//!   once, depth first, after a line of 80 `=` and `MSG: package/Type`.
//! - **Encoding** ([`encode`]): primitives aligned to their size from the start of the data after
//!   the header; a string as a `uint32` length counting its closing NUL, its bytes and the NUL; a
//!   sequence as a `uint32` count and its elements. A field missing from the JSON is its zero
//!   (0, `false`, `""`, empty), so a message may give only what it uses.

use serde_json::{Map, Value, json};

/// What went wrong, in words (the caller names the file: `plan.mcap`'s writer does).
pub type Result<T> = std::result::Result<T, String>;

/// The message types (`package/Type`) and their fields.
pub const DEFINITIONS: &[(&str, &str)] = &[
    ("builtin_interfaces/Time", "int32 sec\nuint32 nanosec"),
    ("builtin_interfaces/Duration", "int32 sec\nuint32 nanosec"),
    ("std_msgs/Header", "builtin_interfaces/Time stamp\nstring frame_id"),
    ("std_msgs/String", "string data"),
    ("std_msgs/ColorRGBA", "float32 r\nfloat32 g\nfloat32 b\nfloat32 a"),
    ("geometry_msgs/Vector3", "float64 x\nfloat64 y\nfloat64 z"),
    ("geometry_msgs/Point", "float64 x\nfloat64 y\nfloat64 z"),
    ("geometry_msgs/Quaternion", "float64 x\nfloat64 y\nfloat64 z\nfloat64 w"),
    ("geometry_msgs/Pose", "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation"),
    ("geometry_msgs/PoseStamped", "std_msgs/Header header\ngeometry_msgs/Pose pose"),
    ("geometry_msgs/Transform", "geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation"),
    (
        "geometry_msgs/TransformStamped",
        "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform",
    ),
    ("tf2_msgs/TFMessage", "geometry_msgs/TransformStamped[] transforms"),
    (
        "sensor_msgs/JointState",
        "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort",
    ),
    ("sensor_msgs/CompressedImage", "std_msgs/Header header\nstring format\nuint8[] data"),
    ("visualization_msgs/UVCoordinate", "float32 u\nfloat32 v"),
    ("visualization_msgs/MeshFile", "string filename\nuint8[] data"),
    (
        "visualization_msgs/Marker",
        "std_msgs/Header header\nstring ns\nint32 id\nint32 type\nint32 action\ngeometry_msgs/Pose pose\n\
         geometry_msgs/Vector3 scale\nstd_msgs/ColorRGBA color\nbuiltin_interfaces/Duration lifetime\n\
         bool frame_locked\ngeometry_msgs/Point[] points\nstd_msgs/ColorRGBA[] colors\nstring texture_resource\n\
         sensor_msgs/CompressedImage texture\nvisualization_msgs/UVCoordinate[] uv_coordinates\nstring text\n\
         string mesh_resource\nvisualization_msgs/MeshFile mesh_file\nbool mesh_use_embedded_materials",
    ),
    ("visualization_msgs/MarkerArray", "visualization_msgs/Marker[] markers"),
    (
        "trajectory_msgs/JointTrajectoryPoint",
        "float64[] positions\nfloat64[] velocities\nfloat64[] accelerations\nfloat64[] effort\n\
         builtin_interfaces/Duration time_from_start",
    ),
    (
        "trajectory_msgs/JointTrajectory",
        "std_msgs/Header header\nstring[] joint_names\ntrajectory_msgs/JointTrajectoryPoint[] points",
    ),
    ("nav_msgs/Path", "std_msgs/Header header\ngeometry_msgs/PoseStamped[] poses"),
];

/// `package/msg/Type` → `package/Type`.
fn short(name: &str) -> String {
    name.replacen("/msg/", "/", 1)
}

fn definition(name: &str) -> Result<&'static str> {
    let n = short(name);
    DEFINITIONS
        .iter()
        .find(|(t, _)| *t == n)
        .map(|(_, d)| *d)
        .ok_or_else(|| format!("no definition of the message type `{name}`"))
}

/// One field: its type, whether a sequence, its name.
fn fields(name: &str) -> Result<Vec<(&'static str, bool, &'static str)>> {
    Ok(definition(name)?
        .lines()
        .map(|line| {
            let (ty, field) = line.split_once(' ').expect("a definition line is `type name`");
            match ty.strip_suffix("[]") {
                Some(t) => (t, true, field),
                None => (ty, false, field),
            }
        })
        .collect())
}

fn primitive_size(ty: &str) -> Option<usize> {
    match ty {
        "bool" | "uint8" | "int8" => Some(1),
        "int32" | "uint32" | "float32" => Some(4),
        "float64" | "int64" | "uint64" => Some(8),
        _ => None,
    }
}

/// The `ros2msg` schema text of message type `name` (`package/msg/Type` or `package/Type`).
pub fn schema_text(name: &str) -> Result<String> {
    let mut text = definition(name)?.to_string() + "\n";
    let mut done = vec![short(name)];
    let mut stack: Vec<String> = Vec::new();
    let push_uses = |n: &str, stack: &mut Vec<String>| -> Result<()> {
        let mut used: Vec<String> = fields(n)?
            .iter()
            .filter(|(t, _, _)| primitive_size(t).is_none() && *t != "string")
            .map(|(t, _, _)| t.to_string())
            .collect();
        used.reverse();
        stack.extend(used);
        Ok(())
    };
    push_uses(name, &mut stack)?;
    while let Some(t) = stack.pop() {
        if done.contains(&t) {
            continue;
        }
        text += &format!("{}\nMSG: {t}\n{}\n", "=".repeat(80), definition(&t)?);
        push_uses(&t, &mut stack)?;
        done.push(t);
    }
    Ok(text)
}

struct Writer {
    out: Vec<u8>,
}

impl Writer {
    fn align(&mut self, n: usize) {
        while !(self.out.len() - 4).is_multiple_of(n) {
            self.out.push(0);
        }
    }

    fn primitive(&mut self, ty: &str, v: &Value) {
        let f = v.as_f64().unwrap_or(0.0);
        let n = primitive_size(ty).expect("a primitive");
        self.align(n);
        match ty {
            "bool" => self.out.push(u8::from(v.as_bool().unwrap_or(f != 0.0))),
            "uint8" => self.out.push(v.as_u64().unwrap_or(0) as u8),
            "int8" => self.out.push(v.as_i64().unwrap_or(0) as i8 as u8),
            "int32" => self.out.extend((v.as_i64().unwrap_or(0) as i32).to_le_bytes()),
            "uint32" => self.out.extend((v.as_u64().unwrap_or(0) as u32).to_le_bytes()),
            "float32" => self.out.extend((f as f32).to_le_bytes()),
            "float64" => self.out.extend(f.to_le_bytes()),
            "int64" => self.out.extend(v.as_i64().unwrap_or(0).to_le_bytes()),
            _ => self.out.extend(v.as_u64().unwrap_or(0).to_le_bytes()),
        }
    }

    fn string(&mut self, s: &str) {
        self.align(4);
        self.out.extend((s.len() as u32 + 1).to_le_bytes());
        self.out.extend(s.as_bytes());
        self.out.push(0);
    }

    fn value(&mut self, ty: &str, v: &Value) -> Result<()> {
        match ty {
            "string" => self.string(v.as_str().unwrap_or("")),
            t if primitive_size(t).is_some() => self.primitive(t, v),
            t => {
                for (fty, seq, name) in fields(t)? {
                    let f = v.get(name).unwrap_or(&Value::Null);
                    if seq {
                        let items = f.as_array().map_or(&[][..], Vec::as_slice);
                        self.align(4);
                        self.out.extend((items.len() as u32).to_le_bytes());
                        for item in items {
                            self.value(fty, item)?;
                        }
                    } else {
                        self.value(fty, f)?;
                    }
                }
            }
        }
        Ok(())
    }
}

/// The CDR bytes of `message` (JSON shaped as the message) of type `name`.
pub fn encode(name: &str, message: &Value) -> Result<Vec<u8>> {
    let mut w = Writer { out: vec![0, 1, 0, 0] };
    w.value(&short(name), message)?;
    Ok(w.out)
}

struct Reader<'a> {
    data: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn bad(&self, what: &str) -> String {
        format!("CDR: {what} at byte {}", self.at)
    }

    fn take(&mut self, n: usize, align: bool) -> Result<&[u8]> {
        if align {
            while !(self.at - 4).is_multiple_of(n) {
                self.at += 1;
            }
        }
        let end = self.at + n;
        let bytes = self.data.get(self.at..end).ok_or_else(|| self.bad("the message ends"))?;
        self.at = end;
        Ok(bytes)
    }

    fn u32(&mut self) -> Result<u32> {
        Ok(u32::from_le_bytes(self.take(4, true)?.try_into().expect("four bytes")))
    }

    fn value(&mut self, ty: &str) -> Result<Value> {
        Ok(match ty {
            "string" => {
                let n = self.u32()? as usize;
                let bytes = self.take(n, false)?;
                Value::String(String::from_utf8_lossy(&bytes[..n.saturating_sub(1)]).into_owned())
            }
            t if primitive_size(t).is_some() => {
                let n = primitive_size(t).expect("a primitive");
                let b = self.take(n, true)?;
                match t {
                    "bool" => json!(b[0] != 0),
                    "uint8" => json!(b[0]),
                    "int8" => json!(b[0] as i8),
                    "int32" => json!(i32::from_le_bytes(b.try_into().expect("4"))),
                    "uint32" => json!(u32::from_le_bytes(b.try_into().expect("4"))),
                    "float32" => json!(f32::from_le_bytes(b.try_into().expect("4"))),
                    "float64" => json!(f64::from_le_bytes(b.try_into().expect("8"))),
                    "int64" => json!(i64::from_le_bytes(b.try_into().expect("8"))),
                    _ => json!(u64::from_le_bytes(b.try_into().expect("8"))),
                }
            }
            t => {
                let mut m = Map::new();
                for (fty, seq, name) in fields(t)? {
                    let v = if seq {
                        let n = self.u32()? as usize;
                        if n > self.data.len() {
                            return Err(self.bad("a sequence longer than the message"));
                        }
                        Value::Array((0..n).map(|_| self.value(fty)).collect::<Result<_>>()?)
                    } else {
                        self.value(fty)?
                    };
                    m.insert(name.to_string(), v);
                }
                Value::Object(m)
            }
        })
    }
}

/// The message of type `name` in CDR bytes `data`, as JSON (every field present).
pub fn decode(name: &str, data: &[u8]) -> Result<Value> {
    let mut r = Reader { data, at: 4 };
    if data.get(..2) != Some(&[0, 1][..]) {
        return Err(r.bad("not little-endian CDR (header 00 01)"));
    }
    r.value(&short(name))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_joint_state_encodes_as_cdr_and_decodes_back() {
        let m = json!({
            "header": { "stamp": { "sec": 3, "nanosec": 500 }, "frame_id": "ab" },
            "name": ["j1", "joint_2"],
            "position": [0.5, -1.25],
            "velocity": [],
            "effort": [],
        });
        let bytes = encode("sensor_msgs/msg/JointState", &m).unwrap();
        // Header 4, sec 4, nanosec 4, frame_id 4 + 3 (+1 pad), names: count 4, "j1" 4 + 3 (+1),
        // "joint_2" 4 + 8, positions: count 4 (+4 pad to 8), 2 × 8, two empty sequences 4 + 4.
        assert_eq!(bytes[..4], [0, 1, 0, 0]);
        assert_eq!(bytes.len(), 4 + 4 + 4 + 8 + 4 + 8 + 12 + 8 + 16 + 8);
        assert_eq!(decode("sensor_msgs/msg/JointState", &bytes).unwrap(), m);
    }

    #[test]
    fn the_schema_text_lists_each_type_it_uses_once() {
        let t = schema_text("tf2_msgs/msg/TFMessage").unwrap();
        assert!(t.starts_with("geometry_msgs/TransformStamped[] transforms\n====="), "{t}");
        for ty in [
            "TransformStamped",
            "std_msgs/Header",
            "builtin_interfaces/Time",
            "Transform\n",
            "Vector3",
            "Quaternion",
        ] {
            assert_eq!(
                t.matches(&format!(
                    "MSG: {}",
                    if ty.contains('/') { ty.to_string() } else { format!("geometry_msgs/{ty}") }
                ))
                .count(),
                1,
                "{ty}: {t}"
            );
        }
        assert!(
            schema_text("visualization_msgs/msg/MarkerArray")
                .unwrap()
                .contains("MSG: visualization_msgs/MeshFile")
        );
        assert!(encode("no_msgs/msg/Nothing", &json!({})).is_err());
    }
}
