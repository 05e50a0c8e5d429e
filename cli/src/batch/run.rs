//! Running a shard of a manifest: skip what is done, render the rest in
//! parallel, and append one report line per job.
//!
//! Every image goes through [`io::Outputs`], which renames a complete
//! temporary file into place, so an output that exists is a finished one:
//! that is what makes skipping safe, and a run that is killed and started
//! again (or a shard run twice, on two machines sharing the folder) ends
//! with the images of one clean run.

use super::manifest::{Job, JobSource, Manifest, ManifestError};
use super::shard::Shard;
use illume::NoProgress;
use illume::io::MeshCache;
use illume::io::{self, FileError, ImageFormat, MESH_CREASE_ANGLE_DEGREES, Warning, Warnings};
use illume::scene::{Scene, Turntable};
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// How many jobs run at once: `ILLUME_BATCH_JOBS` (a whole number ≥ 1), or
/// four per rayon thread.
fn job_threads() -> Result<usize, BatchError> {
    match std::env::var("ILLUME_BATCH_JOBS") {
        Err(_) => Ok(4 * rayon::current_num_threads()),
        Ok(v) => match v.trim().parse::<usize>() {
            Ok(n) if n > 0 => Ok(n),
            _ => Err(BatchError::Setting(format!(
                "ILLUME_BATCH_JOBS={} is not a number of jobs ≥ 1\n  fix: set it to a whole number such as 4, or unset it (four jobs per core)",
                illume::io::printable(&v)
            ))),
        },
    }
}

/// The name of the report file in the output folder.
pub const REPORT_FILE: &str = "report.jsonl";

/// How to run a manifest.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// DIR: default outputs and `report.jsonl` go here (created if missing).
    pub out_dir: PathBuf,
    /// The jobs this process renders.
    pub shard: Shard,
    /// Render even when the outputs exist.
    pub force: bool,
    /// Fail a job whose files have warnings (`--strict`).
    pub strict: bool,
    /// Let `output`s be absolute or climb out of `out_dir` (`--allow-outside-out`).
    pub allow_outside_out: bool,
}

/// How a job ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum JobStatus {
    /// Rendered and written.
    Ok,
    /// Its outputs existed already.
    Skipped,
    /// It could not be rendered; see `error`.
    Failed,
}

/// One line of `report.jsonl`.
#[derive(Clone, Debug, serde::Serialize)]
pub struct JobReport {
    /// k, the job's index (the same k as in `<k>.png` and the shard rule).
    pub line: usize,
    /// The 1-based line of the manifest.
    pub manifest_line: usize,
    /// Ok, skipped or failed.
    pub status: JobStatus,
    /// Wall-clock seconds the job took.
    pub seconds: f64,
    /// The message of a failed job.
    pub error: Option<String>,
    /// What the job's mesh, material and texture files got wrong and illume
    /// repaired (SPEC §6), each as `--json-errors` prints it.
    pub warnings: Vec<Warning>,
    /// The files the job writes.
    pub outputs: Vec<String>,
    /// The shard that ran it, `I/N`.
    pub shard: String,
}

/// Why one job failed (the others go on).
#[derive(Debug, thiserror::Error)]
pub enum JobError {
    /// The scene or mesh file is missing or invalid.
    #[error(transparent)]
    File(#[from] FileError),
    /// An override is out of range.
    #[error("bad override: {0}\n  fix: change the value on this line of the manifest")]
    Override(String),
    /// The image cannot be written.
    #[error("cannot write '{}': {source}\n  fix: {}", illume::io::printable(&path.display().to_string()), write_fix(source))]
    Write {
        /// The output.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The render would need more memory than the process may hold.
    #[error(
        "{0}\n  fix: give this job fewer pixels or a smaller mesh, run fewer jobs at once (ILLUME_BATCH_JOBS), or give the batch more memory"
    )]
    Memory(#[from] illume::memory::Exhausted),
    /// A bug: the renderer panicked on this job.
    #[error("internal error: the renderer panicked ({0})\n  fix: please report this job as a bug")]
    Panic(String),
}

/// What to do about an output that cannot be written, by its cause.
fn write_fix(e: &std::io::Error) -> &'static str {
    use std::io::ErrorKind as K;
    match e.kind() {
        K::PermissionDenied | K::ReadOnlyFilesystem => {
            "make the output folder writable, or give another one with --out"
        }
        K::StorageFull | K::QuotaExceeded => "free some space, or give another folder with --out",
        K::InvalidFilename => "give the job a shorter \"output\" (at most 255 bytes a name)",
        K::NotADirectory => "a part of the output's path is a file, not a folder: rename it",
        _ => "check the output's path and the folder's permissions and free space",
    }
}

/// The longest error message a report line repeats.
const MAX_REPORTED_ERROR: usize = 2000;

/// `text` cut to at most `MAX_REPORTED_ERROR` bytes (at a character), with
/// how much was left out.
fn capped(text: String) -> String {
    if text.len() <= MAX_REPORTED_ERROR {
        return text;
    }
    let mut end = MAX_REPORTED_ERROR;
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    format!("{}… ({} more bytes)", &text[..end], text.len() - end)
}

/// Why a run could not start.
#[derive(Debug, thiserror::Error)]
pub enum BatchError {
    /// The manifest is malformed (exit 2).
    #[error(transparent)]
    Manifest(#[from] ManifestError),
    /// A setting from the environment is malformed (exit 2).
    #[error("{0}")]
    Setting(String),
    /// The output folder or the report cannot be written (exit 1).
    #[error("cannot {what} '{}': {source}\n  fix: check the path given to --out and its permissions", path.display())]
    Io {
        /// What was being done.
        what: &'static str,
        /// The folder or file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
}

/// The totals of a run of one shard.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Summary {
    /// Jobs this shard owns.
    pub jobs: usize,
    /// Rendered.
    pub ok: usize,
    /// Already done.
    pub skipped: usize,
    /// Failed.
    pub failed: usize,
    /// Mesh files read and parsed (each once per process).
    pub mesh_loads: usize,
    /// Temporary files of killed runs removed before rendering.
    pub partials_removed: usize,
}

/// The jobs of `manifest` that `shard` owns.
pub fn shard_jobs(manifest: &Manifest, shard: Shard) -> Vec<&Job> {
    manifest
        .jobs
        .iter()
        .filter(|j| shard.owns(j.index))
        .collect()
}

/// Runs the shard's jobs: the ones whose outputs all exist are skipped
/// (unless `force`), the others rendered in parallel. `on_job` hears of
/// every job as it ends, from any thread, after its report line is written.
pub fn run(
    manifest: &Manifest,
    options: &RunOptions,
    on_job: &(dyn Fn(&Job, &JobReport) + Sync),
) -> Result<Summary, BatchError> {
    manifest.check_outputs(&options.out_dir, options.allow_outside_out)?;
    let job_threads = job_threads()?;
    std::fs::create_dir_all(&options.out_dir).map_err(|source| BatchError::Io {
        what: "create the output folder",
        path: options.out_dir.clone(),
        source,
    })?;
    let report_path = options.out_dir.join(REPORT_FILE);
    let report = OpenOptions::new()
        .create(true)
        .append(true)
        .open(&report_path)
        .map_err(|source| BatchError::Io {
            what: "open the report",
            path: report_path.clone(),
            source,
        })?;
    let report = Mutex::new(report);
    let shard = options.shard;
    let record = |job: &Job,
                  status,
                  seconds,
                  error: Option<String>,
                  outputs: &[PathBuf],
                  warnings: Vec<Warning>| {
        let line = JobReport {
            line: job.index,
            manifest_line: job.line,
            status,
            seconds,
            error: error.map(capped),
            warnings,
            outputs: outputs.iter().map(|p| p.display().to_string()).collect(),
            shard: shard.to_string(),
        };
        append_report(&report, &line);
        on_job(job, &line);
        status
    };

    let mut todo = Vec::new();
    let mut summary = Summary::default();
    for job in shard_jobs(manifest, shard) {
        summary.jobs += 1;
        let outputs = job.outputs(&options.out_dir);
        // What a killed run of this shard left beside its outputs.
        for output in &outputs {
            summary.partials_removed += io::remove_stale_partials(output).len();
        }
        let missing: Vec<u32> = (0..outputs.len() as u32)
            .filter(|&v| options.force || !outputs[v as usize].exists())
            .collect();
        if missing.is_empty() {
            record(job, JobStatus::Skipped, 0.0, None, &outputs, Vec::new());
            summary.skipped += 1;
        } else {
            todo.push((job, outputs, missing));
        }
    }

    let cache = MeshCache::new();
    let run_one = |(job, outputs, missing): &(&Job, Vec<PathBuf>, Vec<u32>)| {
        let start = Instant::now();
        let warnings = Warnings::new();
        let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            run_job(job, outputs, missing, &cache, &warnings, options.strict)
        }))
        .unwrap_or_else(|panic| {
            let message = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_default();
            Err(JobError::Panic(message))
        });
        let seconds = start.elapsed().as_secs_f64();
        let warnings = warnings.take();
        match result {
            Ok(()) => record(job, JobStatus::Ok, seconds, None, outputs, warnings),
            Err(e) => record(
                job,
                JobStatus::Failed,
                seconds,
                Some(e.to_string()),
                outputs,
                warnings,
            ),
        }
    };
    // Jobs are taken in order by a few plain threads, and each render runs
    // on rayon's pool across all cores. More job threads than cores keep the
    // cores busy while other jobs wait on the disk (the outputs sync every
    // file): on 2 vCPU, 1,000 64 × 64 thumbnails took 2.4 s as rayon tasks
    // (one job per core) and 0.3 to 0.8 s with eight job threads (two were
    // slower, sixteen no faster; bench/batch.sh). Plain threads rather than
    // rayon tasks also because a rayon worker waiting inside a render may
    // start another job on its own stack, without bound, and the mesh cache
    // must not wait on such a worker (cache.rs).
    let workers = job_threads.min(todo.len());
    let next = AtomicUsize::new(0);
    let statuses = Mutex::new(Vec::with_capacity(todo.len()));
    std::thread::scope(|scope| {
        for _ in 0..workers {
            scope.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(item) = todo.get(i) else { break };
                    let status = run_one(item);
                    statuses
                        .lock()
                        .unwrap_or_else(|e| e.into_inner())
                        .push(status);
                }
            });
        }
    });
    let statuses = statuses.into_inner().unwrap_or_else(|e| e.into_inner());
    summary.ok = statuses.iter().filter(|s| **s == JobStatus::Ok).count();
    summary.failed = statuses.iter().filter(|s| **s == JobStatus::Failed).count();
    summary.mesh_loads = cache.loads();
    Ok(summary)
}

fn append_report(report: &Mutex<File>, line: &JobReport) {
    let mut text = serde_json::to_string(line).unwrap_or_default();
    text.push('\n');
    let mut file = report.lock().unwrap_or_else(|e| e.into_inner());
    // One write per line: with O_APPEND, processes sharing a local folder
    // then never interleave their lines. A report that cannot be written
    // must not fail the images, so the error is said once per line.
    if let Err(e) = file.write_all(text.as_bytes()) {
        eprintln!("warning: cannot append to {REPORT_FILE}: {e}");
    }
}

/// Renders the views `missing` of `job` to their `outputs`; the warnings of
/// its files go to `warnings`, and with `strict` the first one fails the job.
fn run_job(
    job: &Job,
    outputs: &[PathBuf],
    missing: &[u32],
    cache: &MeshCache,
    warnings: &Warnings,
    strict: bool,
) -> Result<(), JobError> {
    let refuse_if_strict = |said: &[Warning]| match said.first() {
        Some(first) if strict => Err(JobError::File(FileError::from(first))),
        _ => Ok(()),
    };
    job.overrides.validate().map_err(JobError::Override)?;
    let (JobSource::Scene(input) | JobSource::Mesh { path: input, .. }) = &job.source;
    if !input.is_file() {
        return Err(JobError::File(FileError::new(
            input,
            None,
            "the file does not exist",
            "check the path; paths in a manifest are relative to the manifest",
        )));
    }
    match &job.source {
        JobSource::Scene(path) => {
            let loader = |p: &Path, crease: f32, materials: bool, w: &Warnings| {
                cache.load(p, crease, materials, w)
            };
            let mut scene = io::load_scene_with_meshes(path, &loader)?;
            warnings.extend(scene.warnings.iter().cloned());
            refuse_if_strict(&scene.warnings)?;
            job.overrides.apply(&mut scene);
            render_to(&scene, &outputs[0])
        }
        JobSource::Mesh { path, .. } => {
            let (parts, said) =
                Warnings::collect(|w| cache.load(path, MESH_CREASE_ANGLE_DEGREES, true, w));
            warnings.extend(said.iter().cloned());
            let parts = parts?;
            refuse_if_strict(&said)?;
            let mut scene = io::mesh_scene(parts, Turntable::STILL);
            scene.warnings = said;
            job.overrides.apply(&mut scene);
            let count = job.view_count();
            for &index in missing {
                io::reframe(&mut scene, Turntable { index, count });
                render_to(&scene, &outputs[index as usize])?;
            }
            Ok(())
        }
    }
}

/// Renders `scene` to `path`, with its term images (the scene's `[render]
/// aovs`) beside it as `illume render` writes them.
fn render_to(scene: &Scene, path: &Path) -> Result<(), JobError> {
    let write_error = |e: io::OutputError| JobError::Write {
        path: e.path,
        source: e.source,
    };
    // The manifest parser refused other extensions; default names are .png.
    let format = ImageFormat::from_path(path).unwrap_or(ImageFormat::Png);
    illume::memory::Estimate::of(scene, Some(format)).check(illume::memory::set_limit_bytes())?;
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|source| JobError::Write {
            path: path.to_path_buf(),
            source,
        })?;
    }
    let outputs = io::Outputs::create(path, format)
        .and_then(|o| o.with_terms(&scene.render.aovs))
        .map_err(write_error)?;
    let output = illume::render(scene, &NoProgress);
    outputs.write(&output, scene).map_err(write_error)
}
