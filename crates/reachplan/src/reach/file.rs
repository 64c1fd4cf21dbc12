//! The database file and the cache.
//!
//! Layout (little-endian): `b"RPDB"`, format version `u32`, header length `u32`, header JSON
//! (robot, fingerprint fields, parameters, frame, grid), voxel count `u64`, `reached: [u8; n]`,
//! `solutions: [u32; n]`, then an FNV-1a 64 checksum `u64` of everything before it. Loading checks
//! the magic, version, sizes and checksum (a damaged or truncated file is an error, never a
//! panic), and [`ReachDatabase::check_compatible`] names the field that differs from the robot
//! and parameters asked for.

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

use super::{ReachDatabase, ReachParams, RobotFrame, VoxelGrid};
use crate::error::{Error, Location, Result};
use crate::robot::{Iso3, Robot};

const MAGIC: &[u8; 4] = b"RPDB";
/// The file format version.
pub const FORMAT_VERSION: u32 = 1;
/// Bumped whenever the database's algorithm changes what it computes.
const ALGORITHM_VERSION: u32 = 1;

/// 64-bit FNV-1a: small, stable across platforms and releases.
#[derive(Debug, Clone, Copy)]
pub struct Fnv(u64);

impl Default for Fnv {
    fn default() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv {
    /// Feeds bytes.
    pub fn bytes(&mut self, b: &[u8]) -> &mut Self {
        for x in b {
            self.0 ^= u64::from(*x);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
        self
    }
    /// Feeds numbers.
    pub fn f64s(&mut self, v: &[f64]) -> &mut Self {
        for x in v {
            // Normalise −0 to 0 so equal values hash equally.
            let x = if *x == 0.0 { 0.0 } else { *x };
            self.bytes(&x.to_le_bytes());
        }
        self
    }
    /// The hash.
    pub fn finish(&self) -> u64 {
        self.0
    }
}

fn hash_iso(h: &mut Fnv, t: &Iso3) {
    h.f64s(&t.translation.to_array()).f64s(&t.rotation.to_array());
}

/// Everything a database's content depends on, field by field (hex hashes for the robot parts).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Fingerprint {
    /// The arm's chain geometry (joint origins, axes, tip) and IK back-end.
    pub kinematics: String,
    /// The joint position limits.
    pub joint_limits: String,
    /// The tool transform.
    pub tool: String,
    /// The arm mount.
    pub mount: String,
    /// The parameters, in their units.
    pub voxel_m: String,
    /// Polar band, degrees.
    pub polar_deg: String,
    /// Polar samples.
    pub samples: String,
    /// Roll step, degrees.
    pub roll_step_deg: String,
    /// J1 restriction, degrees.
    pub j1_res_deg: String,
    /// The algorithm version.
    pub algorithm: String,
}

impl Fingerprint {
    /// The fingerprint of a robot and parameters.
    pub fn of(robot: &Robot, p: &ReachParams) -> Self {
        let hex = |h: &Fnv| format!("{:016x}", h.finish());
        let mut kin = Fnv::default();
        for j in &robot.arm.chain.joints {
            hash_iso(&mut kin, &j.origin);
            kin.f64s(&j.axis.to_array());
        }
        hash_iso(&mut kin, &robot.arm.chain.tip);
        kin.bytes(robot.arm.ik.kind().as_bytes());
        if let crate::robot::IkBackend::Redundant(r) = &robot.arm.ik {
            // The held joint and its grid decide which configurations exist.
            kin.bytes(r.inner_kind().as_bytes());
            kin.f64s(&[r.joint() as f64, r.step_rad()]);
        }
        let mut lim = Fnv::default();
        for l in robot.arm.limits() {
            lim.f64s(&l);
        }
        let mut tool = Fnv::default();
        hash_iso(&mut tool, &robot.tool);
        let mut mount = Fnv::default();
        hash_iso(&mut mount, &robot.mount);
        Fingerprint {
            kinematics: hex(&kin),
            joint_limits: hex(&lim),
            tool: hex(&tool),
            mount: hex(&mount),
            voxel_m: format!("{}", p.voxel_m),
            polar_deg: format!("{:?}", p.polar_deg),
            samples: format!("{}", p.samples),
            roll_step_deg: format!("{}", p.roll_step_deg),
            j1_res_deg: format!("{}", p.j1_res_deg),
            algorithm: format!("{ALGORITHM_VERSION}"),
        }
    }

    /// One hash of all fields (the cache key).
    pub fn key(&self) -> String {
        let mut h = Fnv::default();
        for f in self.fields() {
            h.bytes(f.0.as_bytes()).bytes(b"=").bytes(f.1.as_bytes()).bytes(b";");
        }
        format!("{:016x}", h.finish())
    }

    fn fields(&self) -> [(&'static str, &str); 10] {
        [
            ("kinematics", &self.kinematics),
            ("joint_limits", &self.joint_limits),
            ("tool", &self.tool),
            ("mount", &self.mount),
            ("voxel_m", &self.voxel_m),
            ("polar_deg", &self.polar_deg),
            ("samples", &self.samples),
            ("roll_step_deg", &self.roll_step_deg),
            ("j1_res_deg", &self.j1_res_deg),
            ("algorithm", &self.algorithm),
        ]
    }

    /// The names of the fields that differ, with both values.
    pub fn differences(&self, other: &Fingerprint) -> Vec<String> {
        self.fields()
            .iter()
            .zip(other.fields())
            .filter(|(a, b)| a.1 != b.1)
            .map(|(a, b)| format!("{} (file {}, asked {})", a.0, a.1, b.1))
            .collect()
    }
}

#[derive(Serialize, Deserialize)]
struct Header {
    robot: String,
    fingerprint: Fingerprint,
    params: ReachParams,
    frame: RobotFrame,
    grid: VoxelGrid,
}

impl ReachDatabase {
    /// Serialises to the file format.
    pub fn to_bytes(&self) -> Vec<u8> {
        let header = serde_json::to_vec(&Header {
            robot: self.robot.clone(),
            fingerprint: self.fingerprint.clone(),
            params: self.params,
            frame: self.frame,
            grid: self.grid,
        })
        .expect("the header serialises");
        let n = self.reached.len();
        let mut out = Vec::with_capacity(24 + header.len() + 5 * n);
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        out.extend_from_slice(&(header.len() as u32).to_le_bytes());
        out.extend_from_slice(&header);
        out.extend_from_slice(&(n as u64).to_le_bytes());
        out.extend_from_slice(&self.reached);
        for s in &self.solutions {
            out.extend_from_slice(&s.to_le_bytes());
        }
        let sum = Fnv::default().bytes(&out).finish();
        out.extend_from_slice(&sum.to_le_bytes());
        out
    }

    /// Parses the file format (`source` names the file in errors).
    pub fn from_bytes(bytes: &[u8], source: &str) -> Result<Self> {
        let bad = |m: String| Error::parse(Location::file(source), m);
        if bytes.len() < 4 || &bytes[..4] != MAGIC {
            return Err(bad("not a reachplan reachability database (bad magic bytes)".into()));
        }
        if bytes.len() < 12 + 8 + 8 {
            return Err(bad(format!("truncated: {} bytes", bytes.len())));
        }
        let (body, tail) = bytes.split_at(bytes.len() - 8);
        let stored = u64::from_le_bytes(tail.try_into().expect("8 bytes"));
        let version = u32::from_le_bytes(bytes[4..8].try_into().expect("4 bytes"));
        if version != FORMAT_VERSION {
            return Err(bad(format!(
                "format version {version}; this reachplan reads version {FORMAT_VERSION}"
            )));
        }
        if Fnv::default().bytes(body).finish() != stored {
            return Err(bad("checksum mismatch: the file is damaged or truncated".into()));
        }
        let hlen = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes")) as usize;
        let rest = &body[12..];
        if rest.len() < hlen + 8 {
            return Err(bad("truncated header".into()));
        }
        let header: Header =
            serde_json::from_slice(&rest[..hlen]).map_err(|e| bad(format!("damaged header: {e}")))?;
        let n = u64::from_le_bytes(rest[hlen..hlen + 8].try_into().expect("8 bytes")) as usize;
        let data = &rest[hlen + 8..];
        let g = header.grid;
        // Checked: a damaged header may claim a grid whose voxel count overflows.
        let Some(grid_len) = g.nx.checked_mul(g.ny).and_then(|v| v.checked_mul(g.nz)) else {
            return Err(bad(format!("damaged grid: {} × {} × {} voxels", g.nx, g.ny, g.nz)));
        };
        if n != grid_len || data.len() != n.saturating_mul(5) {
            return Err(bad(format!(
                "size mismatch: {n} voxels announced, the header's grid has {grid_len}, and {} data bytes \
                 follow ({} expected: 5 a voxel)",
                data.len(),
                grid_len.saturating_mul(5)
            )));
        }
        header.params.validate().map_err(|e| bad(format!("damaged parameters: {e}")))?;
        let (reached, sols) = data.split_at(n);
        if reached.iter().any(|r| *r as usize > header.params.samples) {
            return Err(bad("damaged voxel data: more directions reached than sampled".into()));
        }
        Ok(ReachDatabase {
            robot: header.robot,
            fingerprint: header.fingerprint,
            params: header.params,
            frame: header.frame,
            grid: header.grid,
            reached: reached.to_vec(),
            solutions: sols
                .chunks_exact(4)
                .map(|c| u32::from_le_bytes(c.try_into().expect("4 bytes")))
                .collect(),
        })
    }

    /// Writes the file atomically.
    pub fn save(&self, path: &Path) -> Result<()> {
        crate::io::write_atomic(path, &self.to_bytes())
    }

    /// Reads a file.
    pub fn load(path: &Path) -> Result<Self> {
        Self::from_bytes(&crate::io::read_bytes(path)?, &path.display().to_string())
    }

    /// An error naming every field where this database differs from what `robot` and `params`
    /// would build.
    pub fn check_compatible(&self, robot: &Robot, params: &ReachParams, source: &str) -> Result<()> {
        let want = Fingerprint::of(robot, params);
        let diff = self.fingerprint.differences(&want);
        if diff.is_empty() {
            return Ok(());
        }
        Err(Error::parse(
            Location::file(source),
            format!("the database was built for another robot or parameters: {}", diff.join("; ")),
        ))
    }
}

/// The cache folder: `$REACHPLAN_CACHE_DIR`, else `$XDG_CACHE_HOME/reachplan`, else
/// `~/.cache/reachplan`, else `.reachplan-cache`.
pub fn cache_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("REACHPLAN_CACHE_DIR") {
        return PathBuf::from(d);
    }
    if let Some(d) = std::env::var_os("XDG_CACHE_HOME") {
        return PathBuf::from(d).join("reachplan");
    }
    if let Some(h) = std::env::var_os("HOME") {
        return PathBuf::from(h).join(".cache/reachplan");
    }
    PathBuf::from(".reachplan-cache")
}

/// Where a database lives in the cache.
pub fn cache_path(dir: &Path, fp: &Fingerprint) -> PathBuf {
    dir.join(format!("reach-{}.rpdb", fp.key()))
}

/// Whether a database came from the cache or was built.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CacheOutcome {
    /// Loaded from the cache.
    Hit,
    /// Built (and stored).
    Built,
}

/// Loads the database for `robot` and `params` from the cache folder, or builds and stores it. A
/// damaged cache entry is rebuilt and replaced.
pub fn load_or_build(
    robot: &Robot,
    params: &ReachParams,
    dir: &Path,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<(ReachDatabase, CacheOutcome)> {
    let path = cache_path(dir, &Fingerprint::of(robot, params));
    if let Ok(db) = ReachDatabase::load(&path)
        && db.check_compatible(robot, params, &path.display().to_string()).is_ok()
    {
        return Ok((db, CacheOutcome::Hit));
    }
    let db = ReachDatabase::build(robot, params, progress)?;
    db.save(&path)?;
    remove_stale_temporaries(dir);
    Ok((db, CacheOutcome::Built))
}

/// How old a temporary file in the cache must be to count as left behind by a killed writer
/// (a database is written in well under a second).
pub const STALE_TEMPORARY_S: u64 = 3600;

/// Removes the temporary files of cache entries (`.reach-….rpdb.tmp…`, see
/// [`crate::io::write_atomic`]) older than [`STALE_TEMPORARY_S`]: what a writer killed
/// outright (power loss, `kill -9`) leaves. Lookups never read them; this only frees the space.
pub fn remove_stale_temporaries(dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let temporary =
            name.starts_with(".reach-") && name.contains(&format!(".rpdb{}", crate::io::TEMP_MARKER));
        let old = e
            .metadata()
            .and_then(|m| m.modified())
            .ok()
            .and_then(|t| t.elapsed().ok())
            .is_some_and(|age| age.as_secs() >= STALE_TEMPORARY_S);
        if temporary && old {
            let _ = std::fs::remove_file(e.path());
        }
    }
}
