//! Parsed mesh files, kept for the whole run, so that a mesh that several
//! jobs use is read and parsed once per process and cloned for each job (a
//! job's scene transforms its meshes in place).
//!
//! The cache never makes a thread wait for another's load. Jobs run on
//! rayon's pool, and a worker waiting inside a load's parallel loop may pick
//! up another job that wants the same mesh; a blocking "load once" cell would
//! then deadlock on itself. Instead a miss loads outside the lock and the
//! first result stored wins. The runner loads the mesh files of mesh jobs
//! before the jobs start, one task per file, so those are never read twice;
//! a mesh named only inside scene files can be read by as many jobs as start
//! at the same moment (at most one per thread), and then once.

use crate::io::{FileError, MeshPart, load_mesh};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

type Key = (PathBuf, u32, bool);

/// A cache of parsed mesh files keyed by canonical path, crease angle and
/// whether materials were read. Failed loads are not kept.
#[derive(Default)]
pub struct MeshCache {
    meshes: Mutex<HashMap<Key, Arc<Vec<MeshPart>>>>,
    loads: AtomicUsize,
}

impl MeshCache {
    /// An empty cache.
    pub fn new() -> Self {
        Self::default()
    }

    /// The mesh file's parts, as [`load_mesh`] gives them, read at most once
    /// for every later call (see the module docs for simultaneous first calls).
    pub fn load(
        &self,
        path: &Path,
        crease_angle_degrees: f32,
        materials: bool,
    ) -> Result<Vec<MeshPart>, FileError> {
        let canonical = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
        let key = (canonical, crease_angle_degrees.to_bits(), materials);
        if let Some(parts) = self.lock().get(&key) {
            return Ok(parts.as_ref().clone());
        }
        let parts = Arc::new(load_mesh(path, crease_angle_degrees, materials)?);
        self.loads.fetch_add(1, Ordering::Relaxed);
        let parts = Arc::clone(self.lock().entry(key).or_insert(parts));
        Ok(parts.as_ref().clone())
    }

    /// How many times a mesh file was actually read and parsed.
    pub fn loads(&self) -> usize {
        self.loads.load(Ordering::Relaxed)
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, HashMap<Key, Arc<Vec<MeshPart>>>> {
        // A panic while holding the lock cannot leave the map half-changed
        // (insertions are single calls), so a poisoned lock is still usable.
        self.meshes.lock().unwrap_or_else(|e| e.into_inner())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_mesh_is_parsed_once_and_cloned() {
        let dir = std::env::temp_dir().join(format!("illume-cache-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("tri.obj");
        std::fs::write(&path, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
        let cache = MeshCache::new();
        let a = cache.load(&path, 60.0, true).unwrap();
        let b = cache
            .load(&dir.join(".").join("tri.obj"), 60.0, true)
            .unwrap();
        assert_eq!(cache.loads(), 1, "the same file through another path");
        assert_eq!(a[0].mesh.positions, b[0].mesh.positions);
        cache.load(&path, 30.0, true).unwrap();
        assert_eq!(cache.loads(), 2, "another crease angle is another mesh");
        assert!(cache.load(&dir.join("missing.obj"), 60.0, true).is_err());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
