//! Warnings about files made by other tools (SPEC §6): what was wrong with a
//! mesh, material or texture file that a common loader reads anyway, and what
//! illume did about it.
//!
//! A loader reports each problem it repairs to a [`Warnings`] collector as it
//! goes (from any thread: the OBJ reader parses in parallel); the collector
//! keeps the first occurrence of each kind in each file — the one with the
//! lowest line, so that the report does not depend on the threads' order —
//! and counts the others. The scene that the files went into carries the
//! result ([`crate::scene::Scene::warnings`]); the front ends print it
//! (`warning: FILE:LINE: what was wrong; what illume did`), turn it into an
//! error under `--strict` (`FileError::from(&warning)`), or record it
//! (batch's report, serve's page). Plain data, below every other module.

use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// One repaired problem of a file, with the count of further ones like it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Warning {
    /// The file at fault.
    pub path: PathBuf,
    /// The 1-based line of the first occurrence, where the format has lines.
    pub line: Option<usize>,
    /// A short, stable name of the kind of problem (`mtl-value-out-of-range`,
    /// `missing-texture`, …), the key that repeats are counted under; listed in
    /// docs/scene-format.md.
    pub kind: &'static str,
    /// What was wrong.
    pub message: String,
    /// What illume did about it.
    pub action: String,
    /// How many further occurrences of this kind the file has.
    pub more: usize,
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", printable(&self.path.display().to_string()))?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
        }
        write!(
            f,
            ": {}; {}",
            printable(&self.message),
            printable(&self.action)
        )?;
        match self.more {
            0 => Ok(()),
            1 => write!(f, " (and 1 more time in this file)"),
            n => write!(f, " (and {n} more times in this file)"),
        }
    }
}

impl Warning {
    /// The warning as one JSON object (`--json-errors`, batch's report, serve):
    /// `level`, `file`, `line`, `kind`, `message`, `action`, `more`.
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "level": "warning",
            "file": self.path.display().to_string(),
            "line": self.line,
            "kind": self.kind,
            "message": self.message,
            "action": self.action,
            "more": self.more,
        })
    }
}

impl serde::Serialize for Warning {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.to_json().serialize(s)
    }
}

/// Collects [`Warning`]s from loaders, once per kind per file.
#[derive(Debug, Default)]
pub struct Warnings {
    seen: Mutex<Vec<Warning>>,
}

impl Warnings {
    /// An empty collector.
    pub fn new() -> Self {
        Self::default()
    }

    /// Reports a problem at `line` of `path`: `message` says what was wrong,
    /// `action` what illume did about it.
    pub fn warn(
        &self,
        path: &Path,
        line: Option<usize>,
        kind: &'static str,
        message: impl Into<String>,
        action: impl Into<String>,
    ) {
        self.add(Warning {
            path: path.to_path_buf(),
            line,
            kind,
            message: message.into(),
            action: action.into(),
            more: 0,
        });
    }

    /// Adds the warnings of another load (a cached mesh's): a warning equal
    /// to one already here is the same file read twice and is not counted
    /// again; others merge as repeats.
    pub fn extend(&self, warnings: impl IntoIterator<Item = Warning>) {
        let mut seen = self.seen.lock().unwrap_or_else(|p| p.into_inner());
        for w in warnings {
            if !seen.contains(&w) {
                merge(&mut seen, w);
            }
        }
    }

    /// Runs one load with a collector of its own, and gives its result with
    /// what it reported (for a cache to replay to every later caller).
    pub fn collect<T>(load: impl FnOnce(&Warnings) -> T) -> (T, Vec<Warning>) {
        let mine = Warnings::new();
        let out = load(&mine);
        (out, mine.take())
    }

    /// Reports a warning that may stand for several occurrences (`more`).
    pub fn add(&self, w: Warning) {
        merge(&mut self.seen.lock().unwrap_or_else(|p| p.into_inner()), w);
    }

    /// Whether nothing was reported.
    pub fn is_empty(&self) -> bool {
        self.seen.lock().map(|s| s.is_empty()).unwrap_or(true)
    }

    /// The warnings so far, by file and line, leaving the collector empty.
    pub fn take(&self) -> Vec<Warning> {
        let mut seen = self.seen.lock().unwrap_or_else(|p| p.into_inner());
        let mut out = std::mem::take(&mut *seen);
        // Stable: warnings without a line keep the order they came in.
        out.sort_by(|a, b| a.path.cmp(&b.path).then(a.line.cmp(&b.line)));
        out
    }
}

/// Adds `w` to `seen`: a repeat of a kind already in its file is counted
/// there, under the file's first occurrence.
fn merge(seen: &mut Vec<Warning>, w: Warning) {
    match seen
        .iter_mut()
        .find(|s| s.kind == w.kind && s.path == w.path)
    {
        Some(s) => {
            s.more += 1 + w.more;
            // The first in the file is the one shown, whatever thread saw it first.
            let earlier = match (w.line, s.line) {
                (Some(new), Some(old)) => new < old,
                (new, old) => new.is_some() && old.is_none(),
            };
            if earlier {
                s.line = w.line;
                s.message = w.message;
                s.action = w.action;
            }
        }
        None => seen.push(w),
    }
}

/// `text` with control characters escaped (`\u{1b}` for ESC), so that a file
/// cannot move the cursor or retitle the terminal through a message that
/// repeats its content.
pub fn printable(text: &str) -> std::borrow::Cow<'_, str> {
    if !text.chars().any(char::is_control) {
        return text.into();
    }
    text.chars()
        .map(|c| match c {
            c if c.is_control() => c.escape_default().to_string(),
            c => c.to_string(),
        })
        .collect::<String>()
        .into()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn repeats_are_counted_under_the_first_line() {
        let w = Warnings::new();
        let p = Path::new("a.mtl");
        w.warn(p, Some(9), "k", "nine", "did");
        w.warn(p, Some(3), "k", "three", "did");
        w.warn(p, Some(5), "k", "five", "did");
        w.warn(p, Some(4), "other", "four", "did");
        w.warn(Path::new("b.mtl"), Some(1), "k", "one", "did");
        let all = w.take();
        assert_eq!(all.len(), 3);
        assert_eq!((all[0].line, all[0].more), (Some(3), 2));
        assert_eq!(all[0].message, "three");
        assert_eq!(
            all[0].to_string(),
            "a.mtl:3: three; did (and 2 more times in this file)"
        );
        assert_eq!(all[1].to_string(), "a.mtl:4: four; did");
        assert!(w.is_empty());
    }

    #[test]
    fn json_keeps_the_line() {
        let w = Warnings::new();
        w.warn(Path::new("m.obj"), Some(7), "k", "bad", "ignored it");
        let w = &w.take()[0];
        let j = w.to_json();
        assert_eq!(j["level"], "warning");
        assert_eq!(j["line"], 7);
    }

    #[test]
    fn control_characters_are_escaped() {
        assert_eq!(printable("a\u{1b}[2Jb\u{7}"), "a\\u{1b}[2Jb\\u{7}");
        assert_eq!(printable("plain"), "plain");
    }
}
