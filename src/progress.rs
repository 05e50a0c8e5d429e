//! Progress reporting: how a long render tells a progress bar how far it is.

/// Receives the progress of a render; a progress bar implements it.
pub trait Progress: Sync {
    /// Called once, before any work, with the number of work units.
    fn start(&self, total: u64);
    /// Called as units finish, from any thread.
    fn advance(&self, done: u64);
}

/// Reports nothing.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoProgress;

impl Progress for NoProgress {
    fn start(&self, _: u64) {}
    fn advance(&self, _: u64) {}
}
