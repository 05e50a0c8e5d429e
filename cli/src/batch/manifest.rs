//! The manifest: one JSON object a line, each a job.
//!
//! Parsing checks the *shape* of every line before anything renders, so that
//! a typo in line 900 stops the run at once (exit 2) instead of after hours.
//! What can only be known by trying (a scene file that is missing or invalid,
//! an override out of range) is a failure of that job alone, found when it runs.

use illume::io::ImageFormat;
use illume::scene::Overrides;
use serde_json::{Map, Value};
use std::collections::HashMap;
use std::fmt;
use std::path::{Path, PathBuf};

/// The keys a job line may have besides the overrides of [`Overrides`].
pub const BATCH_KEYS: [&str; 4] = ["scene", "mesh", "views", "output"];
/// The most views a turntable may have.
pub const MAX_VIEWS: u32 = 3600;

/// A parsed manifest.
#[derive(Clone, Debug)]
pub struct Manifest {
    /// The manifest file (for messages).
    pub path: PathBuf,
    /// Its folder: relative paths in the manifest start here.
    pub dir: PathBuf,
    /// The jobs, in the order of their lines.
    pub jobs: Vec<Job>,
}

/// What a job renders.
#[derive(Clone, Debug, PartialEq)]
pub enum JobSource {
    /// A scene file (resolved against the manifest's folder).
    Scene(PathBuf),
    /// A mesh file on its own, with the automatic camera; `views` makes a turntable.
    Mesh {
        /// The mesh file (resolved against the manifest's folder).
        path: PathBuf,
        /// The number of turntable views, if given.
        views: Option<u32>,
    },
}

/// One line of the manifest.
#[derive(Clone, Debug, PartialEq)]
pub struct Job {
    /// k: the job's index among the non-empty lines, from 0. It decides the
    /// shard (k mod N) and the default output name.
    pub index: usize,
    /// The 1-based line of the manifest.
    pub line: usize,
    /// The scene or mesh.
    pub source: JobSource,
    /// The `output` given on the line, as written: relative to the output
    /// folder (see [`Job::outputs`]).
    pub output: Option<PathBuf>,
    /// The remaining keys of the line.
    pub overrides: Overrides,
}

/// Why a manifest cannot be used.
#[derive(Debug, thiserror::Error)]
pub struct ManifestError {
    /// The manifest file.
    pub path: PathBuf,
    /// The 1-based line, when the problem is on one.
    pub line: Option<usize>,
    /// What is wrong.
    pub kind: ManifestErrorKind,
}

/// What is wrong with a manifest.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ManifestErrorKind {
    /// The file cannot be read.
    #[error("cannot read the manifest: {0}")]
    Read(String),
    /// A line is not JSON.
    #[error("not valid JSON (column {column}): {message}")]
    Json {
        /// The 1-based column serde_json reports.
        column: usize,
        /// serde_json's message.
        message: String,
    },
    /// A line is JSON but not an object.
    #[error("a job must be a JSON object, not {0}")]
    NotObject(&'static str),
    /// Neither `scene` nor `mesh`.
    #[error("the job names neither \"scene\" nor \"mesh\"")]
    NoSource,
    /// Both `scene` and `mesh`.
    #[error("the job names both \"scene\" and \"mesh\"")]
    BothSources,
    /// A batch key of the wrong type.
    #[error("\"{key}\" must be {expected}, not {found}")]
    BadValue {
        /// The key.
        key: &'static str,
        /// What it must be.
        expected: &'static str,
        /// What it is.
        found: String,
    },
    /// `views` on a scene job.
    #[error("\"views\" belongs to mesh jobs (a turntable around the mesh), not to scene jobs")]
    ViewsWithoutMesh,
    /// An unknown key or a mistyped override.
    #[error("{0}")]
    Override(String),
    /// An output whose extension is not an image format.
    #[error("cannot tell the image format of output '{0}'")]
    OutputFormat(String),
    /// An output outside the output folder: absolute, or climbing out with `..`.
    #[error("output '{0}' lies outside the output folder")]
    OutsideOut(String),
    /// An output name longer than a file system takes.
    #[error(
        "output name is {0} bytes long; file systems take at most 255 bytes a name and 4096 a path"
    )]
    OutputTooLong(usize),
    /// Two jobs would write the same file.
    #[error("output '{path}' is also written by the job on line {first_line}")]
    DuplicateOutput {
        /// The output both would write.
        path: String,
        /// The line of the first job that writes it.
        first_line: usize,
    },
}

impl ManifestErrorKind {
    /// What to do about it.
    pub fn fix(&self) -> String {
        match self {
            Self::Read(_) => "check the manifest's path".into(),
            Self::Json { .. } | Self::NotObject(_) => {
                "write one JSON object a line, e.g. {\"scene\": \"a.toml\", \"samples\": 4}".into()
            }
            Self::NoSource | Self::BothSources => {
                "give exactly one of \"scene\": \"file.toml\" or \"mesh\": \"file.obj\"".into()
            }
            Self::BadValue { key, expected, .. } => format!("make \"{key}\" {expected}"),
            Self::ViewsWithoutMesh => {
                "remove \"views\", or render a mesh file with \"mesh\"".into()
            }
            Self::Override(m) if m.contains("unknown field") => format!(
                "remove or rename the key; a job has {} and the overrides listed in docs/batch.md",
                BATCH_KEYS.join(", ")
            ),
            Self::Override(_) => {
                "give the override the type docs/batch.md lists (e.g. \"samples\": 4)".into()
            }
            Self::OutputFormat(_) => "name the output .png (8-bit) or .pfm (HDR floats)".into(),
            Self::DuplicateOutput { .. } => "give each job its own \"output\"".into(),
            Self::OutsideOut(_) => "name the output relative to the output folder (--out), without '..'; or, if you trust the manifest, pass --allow-outside-out".into(),
            Self::OutputTooLong(_) => "give the job a shorter \"output\"".into(),
        }
    }
}

impl fmt::Display for ManifestError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.path.display())?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
        }
        write!(f, ": {}\n  fix: {}", self.kind, self.kind.fix())
    }
}

fn json_kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

impl Manifest {
    /// Reads and parses the manifest at `path`.
    pub fn load(path: &Path) -> Result<Manifest, ManifestError> {
        let text = std::fs::read_to_string(path).map_err(|e| ManifestError {
            path: path.to_path_buf(),
            line: None,
            kind: ManifestErrorKind::Read(e.to_string()),
        })?;
        Manifest::parse(&text, path)
    }

    /// Parses manifest text; `path` names it in messages, and relative paths
    /// start in its folder.
    pub fn parse(text: &str, path: &Path) -> Result<Manifest, ManifestError> {
        let dir = path.parent().unwrap_or(Path::new("")).to_path_buf();
        let mut jobs = Vec::new();
        for (i, raw) in text.lines().enumerate() {
            if raw.trim().is_empty() {
                continue;
            }
            let line = i + 1;
            let job = parse_job(raw, &dir, jobs.len(), line).map_err(|kind| ManifestError {
                path: path.to_path_buf(),
                line: Some(line),
                kind,
            })?;
            jobs.push(job);
        }
        Ok(Manifest {
            path: path.to_path_buf(),
            dir,
            jobs,
        })
    }

    /// Refuses two jobs that would write the same file into `out_dir` (a
    /// sharded run could then not give the images of one run), and, unless
    /// `allow_outside` (`--allow-outside-out`), an `output` that is absolute
    /// or climbs out of `out_dir` with `..`: a manifest from someone else
    /// must not overwrite the user's files.
    pub fn check_outputs(&self, out_dir: &Path, allow_outside: bool) -> Result<(), ManifestError> {
        let mut seen: HashMap<PathBuf, usize> = HashMap::new();
        for job in &self.jobs {
            if let Some(output) = &job.output
                && !allow_outside
                && escapes(output)
            {
                return Err(ManifestError {
                    path: self.path.clone(),
                    line: Some(job.line),
                    kind: ManifestErrorKind::OutsideOut(
                        illume::io::printable(&output.display().to_string()).into_owned(),
                    ),
                });
            }
            for out in job.outputs(out_dir) {
                let key = normalize(&out);
                if let Some(&first_line) = seen.get(&key) {
                    return Err(ManifestError {
                        path: self.path.clone(),
                        line: Some(job.line),
                        kind: ManifestErrorKind::DuplicateOutput {
                            path: out.display().to_string(),
                            first_line,
                        },
                    });
                }
                seen.insert(key, job.line);
            }
        }
        Ok(())
    }
}

/// Whether a relative output names a place outside its folder: absolute (or
/// with a drive or root), or with a `..` anywhere (even one that comes back
/// in, `a/../b`, which a symbolic link `a` would make leave).
fn escapes(output: &Path) -> bool {
    use std::path::Component;
    output.components().any(|c| {
        matches!(
            c,
            Component::ParentDir | Component::RootDir | Component::Prefix(_)
        )
    })
}

/// The path with `.` removed and `..` folded lexically, for comparing outputs.
fn normalize(path: &Path) -> PathBuf {
    use std::path::Component;
    let mut out = PathBuf::new();
    for c in path.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir
                if matches!(out.components().next_back(), Some(Component::Normal(_))) =>
            {
                out.pop();
            }
            other => out.push(other),
        }
    }
    out
}

impl Job {
    /// The number of images the job writes.
    pub fn view_count(&self) -> u32 {
        match self.source {
            JobSource::Mesh { views: Some(n), .. } => n,
            _ => 1,
        }
    }

    /// The files the job writes, one per view: `out_dir/<output>`, or
    /// `out_dir/<k>.png`; for a turntable `out_dir/<k>-<view>.png`, or the
    /// `output` with `{view}` replaced by the view's number (or, without
    /// `{view}`, `-<view>` put before the extension).
    pub fn outputs(&self, out_dir: &Path) -> Vec<PathBuf> {
        let turntable = matches!(self.source, JobSource::Mesh { views: Some(_), .. });
        let output = self.output.as_ref().map(|o| out_dir.join(o));
        if !turntable {
            return vec![output.unwrap_or_else(|| out_dir.join(format!("{}.png", self.index)))];
        }
        (0..self.view_count())
            .map(|v| match &output {
                None => out_dir.join(format!("{}-{v}.png", self.index)),
                Some(p) => {
                    let s = p.to_string_lossy();
                    if s.contains("{view}") {
                        PathBuf::from(s.replace("{view}", &v.to_string()))
                    } else {
                        let stem = p.file_stem().unwrap_or_default().to_string_lossy();
                        let name = match p.extension() {
                            Some(e) => format!("{stem}-{v}.{}", e.to_string_lossy()),
                            None => format!("{stem}-{v}"),
                        };
                        p.with_file_name(name)
                    }
                }
            })
            .collect()
    }
}

fn parse_job(raw: &str, dir: &Path, index: usize, line: usize) -> Result<Job, ManifestErrorKind> {
    let value: Value = serde_json::from_str(raw).map_err(|e| ManifestErrorKind::Json {
        column: e.column(),
        message: e
            .to_string()
            .split(" at line ")
            .next()
            .unwrap_or("")
            .to_string(),
    })?;
    let Value::Object(mut map) = value else {
        return Err(ManifestErrorKind::NotObject(json_kind(&value)));
    };
    let scene = take_string(&mut map, "scene")?;
    let mesh = take_string(&mut map, "mesh")?;
    let output = take_string(&mut map, "output")?;
    let views = match map.remove("views") {
        None => None,
        Some(v) => match v.as_u64() {
            Some(n) if (1..=MAX_VIEWS as u64).contains(&n) => Some(n as u32),
            _ => {
                return Err(ManifestErrorKind::BadValue {
                    key: "views",
                    expected: "an integer from 1 to 3600",
                    found: v.to_string(),
                });
            }
        },
    };
    let source = match (scene, mesh) {
        (Some(_), Some(_)) => return Err(ManifestErrorKind::BothSources),
        (None, None) => return Err(ManifestErrorKind::NoSource),
        (Some(_), None) if views.is_some() => return Err(ManifestErrorKind::ViewsWithoutMesh),
        (Some(s), None) => JobSource::Scene(dir.join(s)),
        (None, Some(m)) => JobSource::Mesh {
            path: dir.join(m),
            views,
        },
    };
    if let Some(o) = &output {
        let longest = Path::new(o)
            .components()
            .map(|c| c.as_os_str().len())
            .max()
            .unwrap_or(0);
        if longest > 255 || o.len() > 4096 {
            return Err(ManifestErrorKind::OutputTooLong(o.len()));
        }
        if ImageFormat::from_path(Path::new(&o.replace("{view}", "0"))).is_none() {
            return Err(ManifestErrorKind::OutputFormat(
                illume::io::printable(o).into_owned(),
            ));
        }
    }
    let overrides: Overrides = serde_json::from_value(Value::Object(map))
        .map_err(|e| ManifestErrorKind::Override(e.to_string()))?;
    Ok(Job {
        index,
        line,
        source,
        output: output.map(PathBuf::from),
        overrides,
    })
}

fn take_string(
    map: &mut Map<String, Value>,
    key: &'static str,
) -> Result<Option<String>, ManifestErrorKind> {
    match map.remove(key) {
        None => Ok(None),
        Some(Value::String(s)) if !s.is_empty() => Ok(Some(s)),
        Some(v) => Err(ManifestErrorKind::BadValue {
            key,
            expected: "a non-empty string (a path relative to the manifest)",
            found: v.to_string(),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Manifest, ManifestError> {
        Manifest::parse(text, Path::new("jobs/m.jsonl"))
    }

    fn kind(text: &str) -> (Option<usize>, ManifestErrorKind) {
        let e = parse(text).unwrap_err();
        (e.line, e.kind)
    }

    #[test]
    fn jobs_are_numbered_by_non_empty_line() {
        let m = parse(
            "{\"scene\": \"a.toml\", \"samples\": 4}\n\n  \n{\"mesh\": \"m.ply\", \"views\": 8, \"output\": \"t/{view}.png\"}\n",
        )
        .unwrap();
        assert_eq!(m.jobs.len(), 2);
        assert_eq!((m.jobs[0].index, m.jobs[0].line), (0, 1));
        assert_eq!((m.jobs[1].index, m.jobs[1].line), (1, 4));
        assert_eq!(m.jobs[0].source, JobSource::Scene("jobs/a.toml".into()));
        assert_eq!(m.jobs[0].overrides.samples, Some(4));
        assert_eq!(
            m.jobs[1].source,
            JobSource::Mesh {
                path: "jobs/m.ply".into(),
                views: Some(8)
            }
        );
        let outs = m.jobs[1].outputs(Path::new("out"));
        assert_eq!(outs.len(), 8);
        assert_eq!(outs[3], PathBuf::from("out/t/3.png"));
        assert_eq!(
            m.jobs[0].outputs(Path::new("out")),
            [PathBuf::from("out/0.png")]
        );
    }

    #[test]
    fn default_and_templated_outputs() {
        let m = parse("{\"mesh\": \"m.obj\", \"views\": 2}\n{\"mesh\": \"m.obj\", \"views\": 2, \"output\": \"x.png\"}\n{\"mesh\": \"m.obj\"}").unwrap();
        let o = |k: usize| m.jobs[k].outputs(Path::new("d"));
        assert_eq!(
            o(0),
            [PathBuf::from("d/0-0.png"), PathBuf::from("d/0-1.png")]
        );
        assert_eq!(
            o(1),
            [PathBuf::from("d/x-0.png"), PathBuf::from("d/x-1.png")]
        );
        assert_eq!(o(2), [PathBuf::from("d/2.png")]);
        m.check_outputs(Path::new("d"), false).unwrap();
    }

    #[test]
    fn outputs_stay_inside_the_output_folder_unless_allowed() {
        for (output, outside) in [
            ("a/b.png", false),
            ("./c.png", false),
            ("../x.png", true),
            ("a/../../x.png", true),
            ("a/../b.png", true),
            ("/tmp/x.png", true),
        ] {
            let m = parse(&format!(
                "{{\"scene\": \"a\"}}\n{{\"scene\": \"b\", \"output\": \"{output}\"}}"
            ))
            .unwrap();
            let e = m.check_outputs(Path::new("out"), false);
            match outside {
                false => assert!(e.is_ok(), "{output}"),
                true => {
                    let e = e.unwrap_err();
                    assert_eq!(e.line, Some(2), "{output}");
                    assert!(
                        matches!(e.kind, ManifestErrorKind::OutsideOut(_)),
                        "{output}"
                    );
                    assert!(e.to_string().contains("--allow-outside-out"), "{e}");
                    m.check_outputs(Path::new("out"), true).unwrap();
                }
            }
        }
        // An absolute output, allowed, is that path.
        let m = parse("{\"scene\": \"a\", \"output\": \"/tmp/x.png\"}").unwrap();
        assert_eq!(
            m.jobs[0].outputs(Path::new("out")),
            [PathBuf::from("/tmp/x.png")]
        );
        // A name too long for a file system is refused at once, with its line.
        let long = "x".repeat(300);
        let (line, k) = kind(&format!("{{\"scene\": \"a\", \"output\": \"{long}.png\"}}"));
        assert_eq!((line, k), (Some(1), ManifestErrorKind::OutputTooLong(304)));
    }

    #[test]
    fn malformed_lines_are_refused_with_their_line() {
        use ManifestErrorKind as K;
        let ok = "{\"scene\": \"a.toml\"}\n";
        assert!(matches!(
            kind(&format!("{ok}not json")),
            (Some(2), K::Json { .. })
        ));
        assert_eq!(
            kind(&format!("{ok}\n[1, 2]")),
            (Some(3), K::NotObject("an array"))
        );
        assert_eq!(kind("{\"samples\": 2}"), (Some(1), K::NoSource));
        assert_eq!(
            kind("{\"scene\": \"a\", \"mesh\": \"b\"}"),
            (Some(1), K::BothSources)
        );
        assert_eq!(
            kind("{\"scene\": \"a\", \"views\": 3}"),
            (Some(1), K::ViewsWithoutMesh)
        );
        assert!(matches!(
            kind("{\"mesh\": \"a.obj\", \"views\": 0}"),
            (Some(1), K::BadValue { key: "views", .. })
        ));
        assert!(matches!(
            kind("{\"scene\": 3}"),
            (Some(1), K::BadValue { key: "scene", .. })
        ));
        let (line, k) = kind("{\"scene\": \"a\", \"sampels\": 3}");
        assert_eq!(line, Some(1));
        assert!(k.to_string().contains("sampels") && k.fix().contains("remove or rename"));
        assert!(matches!(
            kind("{\"scene\": \"a\", \"output\": \"a.jpg\"}"),
            (Some(1), K::OutputFormat(_))
        ));
        let e = parse("{\"scene\": \"a\"}\n{\"scene\": \"b\", \"output\": \"./0.png\"}")
            .unwrap()
            .check_outputs(Path::new("out"), false)
            .unwrap_err();
        assert_eq!(e.line, Some(2));
        assert!(matches!(e.kind, K::DuplicateOutput { first_line: 1, .. }));
        let shown = parse("{}").unwrap_err().to_string();
        assert!(
            shown.starts_with("jobs/m.jsonl:1: ") && shown.contains("\n  fix: "),
            "{shown}"
        );
    }
}
