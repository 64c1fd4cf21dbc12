//! `<collision>` elements: their geometry (box, cylinder, sphere, mesh), mesh files resolved
//! (`package://`, `file://`, relative), the package search, STL read as convex hulls.
//! Uses [`parse`](super::parse).

use glam::DVec3;
use std::collections::{HashMap, HashSet, VecDeque};
use std::path::{Path, PathBuf};

use crate::error::{Error, Location, Result};
use crate::robot::transform::Iso3;

use super::parse::{Tree, parse_floats};
use super::{Reader, UrdfCollision, UrdfGeometry};

/// How many folders below a package-path entry a package is looked for.
pub(super) const SEARCH_DEPTH: usize = 4;

/// At most this many folders are read below one entry.
pub(super) const SEARCH_FOLDERS: usize = 20_000;

/// The name in `dir/package.xml`, if there is one.
pub(super) fn package_name(dir: &Path) -> Option<String> {
    let text = std::fs::read_to_string(dir.join("package.xml")).ok()?;
    let doc = roxmltree::Document::parse(&text).ok()?;
    let name = doc.root_element().children().find(|n| n.has_tag_name("name"))?;
    Some(name.text()?.trim().to_string())
}

pub(super) fn is_package(dir: &Path, pkg: &str) -> bool {
    dir.is_dir()
        && match package_name(dir) {
            Some(name) => name == pkg,
            None => dir.file_name().is_some_and(|n| n == pkg),
        }
}

/// Package `pkg` at `entry`: the entry itself, `entry/pkg`, or a folder up to `depth` levels
/// below holding a package.xml that names it (breadth first, folders in name order).
pub(super) fn package_in(entry: &Path, pkg: &str, depth: usize) -> Option<PathBuf> {
    if is_package(entry, pkg) {
        return Some(entry.to_path_buf());
    }
    let direct = entry.join(pkg);
    if direct.is_dir() {
        return Some(direct);
    }
    let mut queue = VecDeque::from([(entry.to_path_buf(), 0usize)]);
    let mut visited = 0;
    let mut seen = HashSet::new();
    while let Some((dir, d)) = queue.pop_front() {
        if d >= depth || visited >= SEARCH_FOLDERS {
            continue;
        }
        visited += 1;
        let Ok(read) = std::fs::read_dir(&dir) else { continue };
        let mut subs: Vec<PathBuf> = read
            .filter_map(|e| e.ok())
            .filter(|e| e.file_type().is_ok_and(|t| t.is_dir()))
            .map(|e| e.path())
            .filter(|p| !p.file_name().is_some_and(|n| n.to_string_lossy().starts_with('.')))
            .collect();
        subs.sort();
        for s in subs {
            if !seen.insert(s.clone()) {
                continue;
            }
            if package_name(&s).as_deref() == Some(pkg) {
                return Some(s);
            }
            queue.push_back((s, d + 1));
        }
    }
    None
}

impl<'input> Reader<'_, 'input> {
    /// The `<collision>` elements of every link connected to the chain's root, placed in their
    /// chain frames (`placed`: [`Reader::link_frames`]), their meshes resolved and read.
    pub(super) fn collisions(
        &mut self,
        tree: &Tree,
        placed: &HashMap<String, (usize, Iso3)>,
        root_link: &str,
    ) -> Result<Vec<UrdfCollision>> {
        let mut collisions = Vec::new();
        let mut packages: HashMap<String, PathBuf> = HashMap::new();
        for (n, name) in tree.link_nodes.iter().zip(&tree.link_names) {
            let elements: Vec<roxmltree::Node> =
                n.children().filter(|c| c.has_tag_name("collision")).collect();
            let Some(&(frame, pose)) = placed.get(*name) else {
                if !elements.is_empty() {
                    self.notes.push(format!(
                        "link `{name}` is not connected to the chain's root `{root_link}`: its <collision> is left out"
                    ));
                }
                continue;
            };
            for c in elements {
                let origin = pose * self.origin(c, "collision.origin")?;
                let geometry = self.geometry(c, name, &mut packages)?;
                collisions.push(UrdfCollision { link: name.to_string(), frame, origin, geometry });
            }
        }
        if collisions.is_empty() {
            self.notes.push(
                "the URDF has no <collision> elements: every link's shape falls back to a capsule".into(),
            );
        }
        // Frames with no shape are noted where the stand-in capsules are made
        // (`RobotGeometry::from_shapes`).
        Ok(collisions)
    }

    pub(super) fn geometry(
        &self,
        c: roxmltree::Node,
        link: &str,
        packages: &mut HashMap<String, PathBuf>,
    ) -> Result<UrdfGeometry> {
        let loc = self.at(c);
        let g = c.children().find(|n| n.has_tag_name("geometry")).ok_or_else(|| {
            Error::parse(
                loc.clone().with_field("collision"),
                format!("link `{link}`: a <collision> has no <geometry>"),
            )
        })?;
        let shape = g.children().find(|n| n.is_element()).ok_or_else(|| {
            Error::parse(self.at(g).with_field("geometry"), format!("link `{link}`: an empty <geometry>"))
        })?;
        match shape.tag_name().name() {
            "box" => {
                let s = self.attr(shape, "size", "box.size")?;
                let size = parse_floats::<3>(s, &self.at(shape).with_field("box.size"))?;
                if size.iter().any(|v| *v <= 0.0) {
                    return Err(Error::parse(
                        self.at(shape).with_field("box.size"),
                        format!("link `{link}`: box edges must be positive, found `{s}`"),
                    ));
                }
                Ok(UrdfGeometry::Box { size: DVec3::from_array(size) })
            }
            "cylinder" => Ok(UrdfGeometry::Cylinder {
                radius: self.positive(shape, "radius", "cylinder.radius")?,
                length: self.positive(shape, "length", "cylinder.length")?,
            }),
            "sphere" => Ok(UrdfGeometry::Sphere { radius: self.positive(shape, "radius", "sphere.radius")? }),
            "mesh" => self.mesh(shape, link, packages),
            other => Err(Error::parse(
                self.at(shape).with_field("geometry"),
                format!("link `{link}`: unknown geometry <{other}> (box, cylinder, sphere and mesh are)"),
            )),
        }
    }

    pub(super) fn mesh(
        &self,
        m: roxmltree::Node,
        link: &str,
        packages: &mut HashMap<String, PathBuf>,
    ) -> Result<UrdfGeometry> {
        let loc = self.at(m).with_field("mesh.filename");
        let filename = self.attr(m, "filename", "mesh.filename")?;
        let scale = match m.attribute("scale") {
            Some(s) => {
                let l = self.at(m).with_field("mesh.scale");
                let v = DVec3::from_array(parse_floats::<3>(s, &l)?);
                if v.min_element().abs() == 0.0 || v.abs().min_element() == 0.0 {
                    return Err(Error::parse(l, format!("link `{link}`: a zero scale `{s}`")));
                }
                v
            }
            None => DVec3::ONE,
        };
        let ext = Path::new(filename).extension().map(|e| e.to_string_lossy().to_ascii_lowercase());
        if let Some(ext) = ext.as_deref().filter(|e| *e != "stl") {
            let format = match ext {
                "dae" => "COLLADA (.dae)".to_string(),
                "obj" => "Wavefront OBJ (.obj)".to_string(),
                "ply" => "PLY (.ply)".to_string(),
                "glb" | "gltf" => format!("glTF (.{ext})"),
                "3ds" | "fbx" | "blend" | "step" | "stp" | "iges" | "igs" => format!(".{ext}"),
                other => format!("of the unknown format `.{other}`"),
            };
            return Err(Error::parse(
                loc,
                format!(
                    "link `{link}`: the collision mesh `{filename}` is {format}; reachplan reads STL only: \
                     convert it to STL (e.g. with MeshLab or Blender) and point `filename` at the .stl"
                ),
            ));
        }
        let path = self.resolve(filename, link, &loc, packages)?;
        if !path.is_file() {
            return Err(Error::parse(
                loc,
                format!(
                    "link `{link}`: the collision mesh `{filename}` is `{}`, which is not a file",
                    path.display()
                ),
            ));
        }
        let bytes = crate::io::read_bytes(&path)?;
        let mesh_source = path.display().to_string();
        let tris = crate::io::stl::read_triangles(&bytes, &mesh_source).map_err(|e| match e {
            Error::Parse { location, message } => Error::Parse {
                location,
                message: format!("{message} (the collision mesh of link `{link}`, {})", self.at(m)),
            },
            other => other,
        })?;
        // Each vertex once (an STL repeats it in every triangle around it): a third of the
        // points for quickhull.
        let mut seen = HashSet::new();
        let points: Vec<DVec3> = tris
            .iter()
            .flatten()
            .filter(|p| seen.insert([p.x.to_bits(), p.y.to_bits(), p.z.to_bits()]))
            .map(|p| *p * scale)
            .collect();
        if points.iter().any(|p| !p.is_finite()) {
            return Err(Error::parse(
                self.at(m).with_field("mesh.scale"),
                format!("link `{link}`: `{mesh_source}` scaled by {scale} has points beyond the f64 range"),
            ));
        }
        let hull = match parry3d_f64::transformation::try_convex_hull(&points) {
            Ok((vertices, _)) if !vertices.is_empty() => vertices,
            _ => {
                return Err(Error::parse(
                    loc,
                    format!(
                        "link `{link}`: the collision mesh `{mesh_source}` has no convex hull (all its points on a line?)"
                    ),
                ));
            }
        };
        let triangles = std::sync::Arc::new(tris.iter().map(|t| t.map(|p| p * scale)).collect());
        Ok(UrdfGeometry::Mesh { filename: filename.to_string(), scale, file: path, triangles, hull })
    }

    /// The file a mesh `filename` names.
    pub(super) fn resolve(
        &self,
        filename: &str,
        link: &str,
        loc: &Location,
        packages: &mut HashMap<String, PathBuf>,
    ) -> Result<PathBuf> {
        if let Some(rest) = filename.strip_prefix("package://") {
            let (pkg, rel) = rest.split_once('/').unwrap_or((rest, ""));
            if pkg.is_empty() {
                return Err(Error::parse(
                    loc.clone(),
                    format!("link `{link}`: `{filename}` names no package"),
                ));
            }
            if let Some(dir) = packages.get(pkg) {
                return Ok(dir.join(rel));
            }
            let dir = self.find_package(pkg).map_err(|searched| {
                Error::parse(
                    loc.clone(),
                    format!(
                        "link `{link}`: cannot find the package `{pkg}` of `{filename}`; searched {searched}; \
                         add the folder that holds `{pkg}` to the package path (`package_path`, `--package-path`) \
                         or to ROS_PACKAGE_PATH"
                    ),
                )
            })?;
            packages.insert(pkg.to_string(), dir.clone());
            return Ok(dir.join(rel));
        }
        if let Some(rest) = filename.strip_prefix("file://") {
            return Ok(PathBuf::from(rest));
        }
        if let Some((scheme, _)) = filename.split_once("://") {
            return Err(Error::parse(
                loc.clone(),
                format!(
                    "link `{link}`: `{filename}`: `{scheme}://` is not read (package://, file:// and paths are)"
                ),
            ));
        }
        let p = Path::new(filename);
        Ok(if p.is_absolute() { p.to_path_buf() } else { self.dir.unwrap_or(Path::new(".")).join(p) })
    }

    /// The folder of package `pkg`, or a description of where it was looked for.
    pub(super) fn find_package(&self, pkg: &str) -> std::result::Result<PathBuf, String> {
        let mut searched = Vec::new();
        let given: Vec<PathBuf> = self.options.package_path.clone();
        let env: Vec<PathBuf> = match (self.options.ros_package_path, std::env::var_os("ROS_PACKAGE_PATH")) {
            (true, Some(v)) => std::env::split_paths(&v).filter(|p| !p.as_os_str().is_empty()).collect(),
            _ => Vec::new(),
        };
        for (what, entries) in [("the package path", &given), ("ROS_PACKAGE_PATH", &env)] {
            for e in entries {
                if let Some(p) = package_in(e, pkg, SEARCH_DEPTH) {
                    return Ok(p);
                }
            }
            searched.push(if entries.is_empty() {
                format!("{what} (empty)")
            } else {
                format!(
                    "{what} ({})",
                    entries.iter().map(|p| format!("`{}`", p.display())).collect::<Vec<_>>().join(", ")
                )
            });
        }
        let ancestors: Vec<PathBuf> = match self.dir {
            Some(d) => {
                let d = d.canonicalize().unwrap_or_else(|_| d.to_path_buf());
                d.ancestors().map(Path::to_path_buf).collect()
            }
            None => Vec::new(),
        };
        for a in &ancestors {
            // The URDF's own package, or a sibling package beside one of its folders.
            if let Some(p) = package_in(a, pkg, 0) {
                return Ok(p);
            }
        }
        searched.push(match self.dir {
            Some(d) => format!("the folders above the URDF (`{}` and up)", d.display()),
            None => "no folders above the URDF (it was read from text)".to_string(),
        });
        Err(searched.join(", "))
    }
}
