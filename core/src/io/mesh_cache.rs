//! Parsed mesh files, kept while the cache lives, so that a mesh that
//! several users name is read and parsed once and cloned for each (a scene
//! transforms its meshes in place): the one mesh cache, used by a scene
//! file's objects that share a mesh and by `illume batch` for a whole run.
//!
//! The first caller to ask for a file loads it; the others that ask
//! meanwhile wait for that load rather than repeat it. Waiting is safe when
//! the callers are plain threads (batch's job threads) or one thread (a scene
//! file's builder), never rayon tasks: a rayon worker that waits can run
//! other tasks on its stack, and one of them could wait for the very load it
//! sits on.

use super::{FileError, MeshPart, Warning, Warnings, load_mesh};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, OnceLock};

type Key = (PathBuf, u32, bool);
type Slot = Arc<OnceLock<Result<Arc<(Vec<MeshPart>, Vec<Warning>)>, FileError>>>;

/// A cache of parsed mesh files keyed by canonical path, crease angle and
/// whether materials were read. A failed load is kept too (the same file
/// fails the same way for every job that names it).
#[derive(Default)]
pub struct MeshCache {
    slots: Mutex<HashMap<Key, Slot>>,
    loads: AtomicUsize,
}

impl MeshCache {
    /// An empty cache.
    pub fn new() -> Self {
        Self::default()
    }

    /// The mesh file's parts, as [`load_mesh`] gives them; the file is read
    /// and parsed by the first call only, and its warnings are given to every
    /// caller. Not to be called from inside a rayon task (see the module
    /// docs): a wait there may deadlock.
    pub fn load(
        &self,
        path: &Path,
        crease_angle_degrees: f32,
        materials: bool,
        warnings: &Warnings,
    ) -> Result<Vec<MeshPart>, FileError> {
        let canonical = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
        let key = (canonical, crease_angle_degrees.to_bits(), materials);
        let slot = Arc::clone(
            self.slots
                .lock()
                // A panic while holding the lock cannot leave the map
                // half-changed (insertions are single calls).
                .unwrap_or_else(|e| e.into_inner())
                .entry(key)
                .or_default(),
        );
        let parts = slot.get_or_init(|| {
            self.loads.fetch_add(1, Ordering::Relaxed);
            let (parts, said) =
                Warnings::collect(|w| load_mesh(path, crease_angle_degrees, materials, w));
            parts.map(|parts| Arc::new((parts, said)))
        });
        match parts {
            Ok(loaded) => {
                warnings.extend(loaded.1.iter().cloned());
                Ok(loaded.0.clone())
            }
            Err(e) => Err(e.clone()),
        }
    }

    /// How many times a mesh file was actually read and parsed.
    pub fn loads(&self) -> usize {
        self.loads.load(Ordering::Relaxed)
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
        let a = cache.load(&path, 60.0, true, &Warnings::new()).unwrap();
        let b = cache
            .load(&dir.join(".").join("tri.obj"), 60.0, true, &Warnings::new())
            .unwrap();
        assert_eq!(cache.loads(), 1, "the same file through another path");
        assert_eq!(a[0].mesh.positions, b[0].mesh.positions);
        cache.load(&path, 30.0, true, &Warnings::new()).unwrap();
        assert_eq!(cache.loads(), 2, "another crease angle is another mesh");
        assert!(
            cache
                .load(&dir.join("missing.obj"), 60.0, true, &Warnings::new())
                .is_err()
        );
        assert!(
            cache
                .load(&dir.join("missing.obj"), 60.0, true, &Warnings::new())
                .is_err()
        );
        assert_eq!(cache.loads(), 3, "a failure is kept");
        // Threads asking at once share one load.
        let cache = MeshCache::new();
        std::thread::scope(|s| {
            for _ in 0..8 {
                s.spawn(|| cache.load(&path, 60.0, true, &Warnings::new()).unwrap());
            }
        });
        assert_eq!(cache.loads(), 1);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
