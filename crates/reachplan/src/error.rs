//! The library's one error type.
//!
//! Every variant carries what a user needs to fix the input: the file, the line and the field where
//! there is one, or the names of the offending items.

use std::fmt;
use std::path::{Path, PathBuf};

/// Where in an input something went wrong.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Location {
    /// File name (or a description such as `<built-in vs087 URDF>`).
    pub file: String,
    /// 1-based line, if known.
    pub line: Option<usize>,
    /// Column name, field or key, if known.
    pub field: Option<String>,
}

impl Location {
    /// A location naming only a file.
    pub fn file(file: impl Into<String>) -> Self {
        Self { file: file.into(), line: None, field: None }
    }

    /// The same location at a line.
    pub fn at_line(mut self, line: usize) -> Self {
        self.line = Some(line);
        self
    }

    /// The same location at a field.
    pub fn with_field(mut self, field: impl Into<String>) -> Self {
        self.field = Some(field.into());
        self
    }
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
        }
        if let Some(field) = &self.field {
            write!(f, ": field `{field}`")?;
        }
        Ok(())
    }
}

/// The library's error type.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A file could not be read or written.
    #[error("{}: {io}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error (shown in the message, not chained, so it is printed once).
        io: std::io::Error,
    },
    /// An input file is malformed.
    #[error("{location}: {message}")]
    Parse {
        /// Where.
        location: Location,
        /// What is wrong.
        message: String,
    },
    /// A parameter is out of its valid range.
    #[error("invalid parameter `{name}`: {message}")]
    InvalidParameter {
        /// Parameter name, with its unit suffix.
        name: String,
        /// What is wrong.
        message: String,
    },
    /// A robot model is inconsistent (inverted limits, wrong joint count, …).
    #[error("robot `{robot}`: {message}")]
    InvalidRobot {
        /// The robot's name.
        robot: String,
        /// What is wrong.
        message: String,
    },
    /// A preset or scenario name is not known.
    #[error("unknown {kind} `{name}` (known: {})", known.join(", "))]
    UnknownName {
        /// `robot`, `scenario`, …
        kind: &'static str,
        /// The name asked for.
        name: String,
        /// The names that exist.
        known: Vec<String>,
    },
    /// A chain claimed (or tested) to be an OPW arm is not one.
    #[error("`{robot}` is not an OPW arm: {reason}")]
    NotOpw {
        /// The robot's name.
        robot: String,
        /// Which structural condition or FK check failed.
        reason: String,
    },
}

/// The library's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// A parse error at a location.
    pub fn parse(location: Location, message: impl Into<String>) -> Self {
        Error::Parse { location, message: message.into() }
    }

    /// An I/O error on a path.
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        Error::Io { path: path.to_path_buf(), io: source }
    }

    /// An invalid parameter.
    pub fn param(name: impl Into<String>, message: impl Into<String>) -> Self {
        Error::InvalidParameter { name: name.into(), message: message.into() }
    }
}

/// Reads a whole text file, mapping failure to [`Error::Io`] (and a file that is not UTF-8 to
/// [`Error::Parse`]).
pub fn read_text(path: &Path) -> Result<String> {
    let bytes = read_bytes(path)?;
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let line = e.as_bytes()[..at].iter().filter(|b| **b == b'\n').count() + 1;
        Error::parse(Location::file(path.display().to_string()).at_line(line), "not UTF-8 text")
    })
}

/// The 1-based line of a byte offset into `text` (offsets past the end count as the last line).
pub fn line_of_offset(text: &str, offset: usize) -> usize {
    let end = offset.min(text.len());
    text.as_bytes()[..end].iter().filter(|b| **b == b'\n').count() + 1
}

/// A JSON error at its line: `file:line: message (column c)`.
pub fn json_error(e: serde_json::Error, source: &str) -> Error {
    let mut l = Location::file(source);
    let msg = e.to_string();
    if e.line() == 0 {
        return Error::parse(l, msg);
    }
    l.line = Some(e.line());
    // serde_json ends its message with " at line L column C"; the location says the line.
    let msg = match msg.rfind(" at line ") {
        Some(i) => format!("{} (column {})", &msg[..i], e.column()),
        None => msg,
    };
    Error::parse(l, msg)
}

/// A TOML error at its line: `file:line: message`.
pub fn toml_error(e: &toml::de::Error, text: &str, source: &str) -> Error {
    let mut l = Location::file(source);
    l.line = e.span().map(|s| line_of_offset(text, s.start));
    Error::parse(l, e.message().trim_end().to_string())
}

/// Reads a whole binary file, mapping failure to [`Error::Io`].
pub fn read_bytes(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|e| Error::io(path, e))
}

/// The marker in the names of [`write_atomic`]'s temporary files: `.{name}.tmp{pid}-{n}`.
pub const TEMP_MARKER: &str = ".tmp";

/// Temporary files being written now, and whether [`remove_partial_files`] has run (after which
/// no new temporary file is created).
static IN_FLIGHT: std::sync::Mutex<(Vec<PathBuf>, bool)> = std::sync::Mutex::new((Vec::new(), false));

fn in_flight() -> std::sync::MutexGuard<'static, (Vec<PathBuf>, bool)> {
    IN_FLIGHT.lock().unwrap_or_else(|e| e.into_inner())
}

/// Writes a file atomically: to a temporary name in the same directory (`.{name}.tmp{pid}-{n}`),
/// then renamed, so a reader sees the old file or the whole new one, never a part.
///
/// The temporary file is registered while it exists: a signal handler that calls
/// [`remove_partial_files`] before exiting (the `reachplan` binary does so on Ctrl-C) leaves no
/// temporary file behind.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    use std::io::Write;
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    // Unique per process and call, so concurrent writers of one path never share a temporary.
    static COUNTER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let tmp = dir.join(format!(".{name}{TEMP_MARKER}{}-{n}", std::process::id()));
    // Created and registered under the lock: either `remove_partial_files` sees it, or it has
    // already run and nothing is created.
    let file = {
        let mut guard = in_flight();
        if guard.1 {
            return Err(Error::io(path, std::io::Error::other("interrupted")));
        }
        let f = std::fs::File::create(&tmp).map_err(|e| Error::io(path, e))?;
        guard.0.push(tmp.clone());
        f
    };
    let result = (|| {
        let mut f = file;
        f.write_all(bytes)?;
        f.sync_all()?;
        drop(f);
        std::fs::rename(&tmp, path)
    })();
    in_flight().0.retain(|p| *p != tmp);
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(Error::io(path, e));
    }
    Ok(())
}

/// Removes every temporary file [`write_atomic`] is writing now and stops it from starting new
/// ones; for a signal handler that then exits. Finished files are left as they are: each is
/// complete.
pub fn remove_partial_files() {
    let mut guard = in_flight();
    guard.1 = true;
    for p in guard.0.drain(..) {
        let _ = std::fs::remove_file(p);
    }
}
