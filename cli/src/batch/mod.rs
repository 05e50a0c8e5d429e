//! `illume batch`: many renders from one manifest, on one machine or shared
//! out over a cluster.
//!
//! A manifest (JSON lines) lists jobs: a scene file with overrides, or a mesh
//! file on its own with the automatic camera and an optional turntable.
//! [`Manifest`] checks every line's shape first, with its line number; a
//! [`Shard`] picks the jobs k with k mod N = I; [`run()`] skips jobs whose
//! outputs exist, renders the others in parallel with parsed meshes shared
//! through a [`MeshCache`](illume::io::MeshCache), and appends one [`JobReport`] per job to
//! `report.jsonl`. A failing job is reported and the others go on.
//!
//! The module sits above the backends (it calls [`illume::render`]) and below
//! the command line, which only adds the progress bar and the exit code.

mod manifest;
mod run;
mod shard;

pub use manifest::{Job, Manifest};
pub use run::{BatchError, JobReport, JobStatus, REPORT_FILE, RunOptions, run, shard_jobs};
pub use shard::Shard;
