//! Progress reporting: how a long render tells a progress bar how far it is.

/// Receives the progress of a render; a progress bar implements it. It can
/// also stop the render: the renderers ask [`Progress::cancelled`] before
/// each tile and skip the rest once it says yes.
pub trait Progress: Sync {
    /// Called once, before any work, with the number of work units.
    fn start(&self, total: u64);
    /// Called as units finish, from any thread.
    fn advance(&self, done: u64);
    /// Whether the render should stop (asked before each tile, from any
    /// thread). A render stopped so is incomplete: [`crate::try_render`]
    /// returns [`crate::RenderError::Cancelled`] instead of it.
    fn cancelled(&self) -> bool {
        false
    }
}

/// A switch that cancels a render from another thread (a newer request in
/// `illume serve`, a Ctrl-C), reporting no progress.
///
/// ```
/// let scene = illume::io::parse_scene(illume::io::DEFAULT_SCENE, "d".as_ref(), None).unwrap();
/// let cancel = illume::Cancel::default();
/// cancel.cancel();
/// assert!(matches!(illume::try_render(&scene, &cancel), Err(illume::RenderError::Cancelled)));
/// ```
#[derive(Debug, Default)]
pub struct Cancel(std::sync::atomic::AtomicBool);

impl Cancel {
    /// Asks the render to stop.
    pub fn cancel(&self) {
        self.0.store(true, std::sync::atomic::Ordering::Relaxed);
    }
}

impl Progress for Cancel {
    fn start(&self, _: u64) {}
    fn advance(&self, _: u64) {}
    fn cancelled(&self) -> bool {
        self.0.load(std::sync::atomic::Ordering::Relaxed)
    }
}

/// Reports nothing.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoProgress;

impl Progress for NoProgress {
    fn start(&self, _: u64) {}
    fn advance(&self, _: u64) {}
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicU64, Ordering};

    /// Cancels once `after` tiles are done, and counts the tiles done.
    struct CancelAfter {
        total: AtomicU64,
        done: AtomicU64,
        after: u64,
    }

    impl Progress for CancelAfter {
        fn start(&self, total: u64) {
            self.total.store(total, Ordering::Relaxed);
        }
        fn advance(&self, done: u64) {
            self.done.fetch_add(done, Ordering::Relaxed);
        }
        fn cancelled(&self) -> bool {
            self.done.load(Ordering::Relaxed) >= self.after
        }
    }

    /// Both backends stop within a tile or two a thread of being told, and
    /// `try_render` gives no image then; an uncancelled render is whole.
    #[test]
    fn a_cancelled_render_stops_and_gives_no_image() {
        let mut scene =
            crate::io::parse_scene(crate::io::DEFAULT_SCENE, "d".as_ref(), None).unwrap();
        scene.image.samples = 1;
        for backend in [crate::scene::Backend::Raster, crate::scene::Backend::Trace] {
            scene.render.backend = backend;
            let p = CancelAfter {
                total: AtomicU64::new(0),
                done: AtomicU64::new(0),
                after: 3,
            };
            let r = crate::try_render(&scene, &p);
            assert!(
                matches!(r, Err(crate::RenderError::Cancelled)),
                "{backend:?}"
            );
            let (done, total) = (p.done.into_inner(), p.total.into_inner());
            let threads = rayon::current_num_threads() as u64;
            assert!(
                total > 50 && done <= 3 + 2 * threads,
                "{backend:?}: {done} of {total} tiles"
            );
            let whole = CancelAfter {
                total: AtomicU64::new(0),
                done: AtomicU64::new(0),
                after: u64::MAX,
            };
            assert!(crate::try_render(&scene, &whole).is_ok());
            assert_eq!(whole.done.into_inner(), whole.total.into_inner());
        }
    }
}
