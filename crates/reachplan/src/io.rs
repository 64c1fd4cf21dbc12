//! Files: reading with locations, parse errors at their line, atomic writes and their
//! temporaries.
//!
//! Every reader maps failure to [`Error::Io`] naming the path; parse helpers put a JSON or TOML
//! error at its file and line ([`Error::Parse`]). Every output of the library and the binary goes
//! through [`write_atomic`]: a reader sees the old file or the whole new one, never a part, and a
//! Ctrl-C handler that calls [`remove_partial_files`] leaves no temporary behind.

pub mod stl;

use std::path::{Path, PathBuf};

use crate::error::{Error, Location, Result};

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
