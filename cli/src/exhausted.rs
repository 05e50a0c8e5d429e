//! The global allocator of the `illume` program: the system's, except that
//! an allocation it cannot satisfy ends the process as a resource failure
//! (exit 1, a message, no partial file), and that large buffers are backed
//! by transparent huge pages. With `main.rs`'s `mallopt` call, the only
//! `unsafe` outside the core's `wide/`.

use crate::JSON_ERRORS;
use illume::io;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// The system's allocator, except that an allocation it cannot satisfy (the
/// address-space limit of `ulimit -v`, an exhausted machine) ends the process
/// as a resource failure: a message, exit 1, no partial output file (SPEC §5)
/// — not Rust's abort (exit 134, a core dump, the temporary file left). The
/// memory check before a render (`memory::Estimate`) refuses what would not
/// fit; this is for what slips past it. A memory cgroup does not fail
/// allocations (its OOM killer ends the process, which nothing can catch), so
/// there only the check helps.
struct ExitWhenExhausted;

use std::alloc::GlobalAlloc;

/// Buffers from this size on ask for transparent huge pages.
const HUGE_FROM: usize = 8 << 20;

/// Asks the kernel to back the 2 MiB-aligned interior of a large buffer
/// with transparent huge pages (where the system's setting is `madvise`, as
/// on Debian, they are otherwise never used). A first touch then maps 2 MiB
/// at once instead of 4 KiB: the faults of a 100M-triangle mesh's arrays
/// (gigabytes, each page zeroed by the kernel on its fault) cost a fraction.
/// Where the kernel has no huge pages free it maps small ones, as before; an
/// error is ignored (the advice changes speed, never contents).
fn huge_pages(p: *mut u8, size: usize) {
    #[cfg(target_os = "linux")]
    if size >= HUGE_FROM {
        const HUGE: usize = 2 << 20;
        let start = (p as usize).next_multiple_of(HUGE);
        let end = (p as usize + size) / HUGE * HUGE;
        if end > start {
            // SAFETY: madvise changes how the kernel backs pages this process
            // owns (the range lies inside the buffer just allocated); it
            // reads and writes no memory.
            unsafe {
                libc::madvise(start as *mut libc::c_void, end - start, libc::MADV_HUGEPAGE);
            }
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = (p, size);
}

#[global_allocator]
static ALLOCATOR: ExitWhenExhausted = ExitWhenExhausted;

// SAFETY: every call is passed to `System` unchanged; a null result ends the
// process instead of being returned, which the GlobalAlloc contract allows
// (an allocator may diverge on failure).
unsafe impl GlobalAlloc for ExitWhenExhausted {
    unsafe fn alloc(&self, layout: std::alloc::Layout) -> *mut u8 {
        // SAFETY: the caller's layout, as GlobalAlloc::alloc requires.
        let p = unsafe { std::alloc::System.alloc(layout) };
        if p.is_null() {
            exhausted(layout.size());
        }
        huge_pages(p, layout.size());
        p
    }

    unsafe fn alloc_zeroed(&self, layout: std::alloc::Layout) -> *mut u8 {
        // SAFETY: as for alloc.
        let p = unsafe { std::alloc::System.alloc_zeroed(layout) };
        if p.is_null() {
            exhausted(layout.size());
        }
        huge_pages(p, layout.size());
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: std::alloc::Layout) {
        // SAFETY: `ptr` came from this allocator, that is from System, with `layout`.
        unsafe { std::alloc::System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: std::alloc::Layout, new_size: usize) -> *mut u8 {
        // SAFETY: as for dealloc, with the caller's new size.
        let p = unsafe { std::alloc::System.realloc(ptr, layout, new_size) };
        if p.is_null() {
            exhausted(new_size);
        }
        huge_pages(p, new_size);
        p
    }
}

/// Ends the process after a failed allocation of `size` bytes: removes the
/// partial output files (if no other thread holds their list), prints the
/// error (as JSON with `--json-errors`) without allocating, and exits 1.
fn exhausted(size: usize) -> ! {
    use std::fmt::Write as _;
    static ONCE: AtomicBool = AtomicBool::new(false);
    if ONCE.swap(true, Ordering::SeqCst) {
        // Another thread is reporting and will end the process.
        loop {
            std::thread::sleep(Duration::from_secs(1));
        }
    }
    {
        // Held until the process ends, so that no output is renamed into place.
        std::mem::forget(io::try_remove_partial_files());
        let mut text = StackText::<640>::new();
        let mib = size as u64 >> 20;
        let message = "out of memory: an allocation of";
        let fix = "render fewer pixels (--width, --height), fewer term images or a smaller mesh, \
                   or give the process more memory (ulimit -v, the job's memory request); \
                   --max-memory makes illume refuse such a render before it starts";
        let _ = if JSON_ERRORS.load(Ordering::Relaxed) {
            writeln!(
                text,
                "{{\"file\":null,\"line\":null,\"column\":null,\"key\":null,\"message\":\"{message} {mib} MiB failed\",\"fix\":\"{fix}\",\"kind\":\"failure\"}}"
            )
        } else {
            writeln!(text, "error: {message} {mib} MiB failed\n  fix: {fix}")
        };
        let bytes = text.as_bytes();
        // SAFETY: writes `bytes.len()` initialised bytes from a live buffer to fd 2.
        unsafe {
            libc::write(2, bytes.as_ptr().cast(), bytes.len());
        }
    }
    // SAFETY: _exit ends the process at once, running no destructors or
    // atexit handlers (which could allocate).
    unsafe { libc::_exit(1) }
}

/// Text formatted into a fixed buffer, cut off when full: formatting that
/// cannot allocate.
struct StackText<const N: usize> {
    buf: [u8; N],
    len: usize,
}

impl<const N: usize> StackText<N> {
    fn new() -> Self {
        StackText {
            buf: [0; N],
            len: 0,
        }
    }

    fn as_bytes(&self) -> &[u8] {
        &self.buf[..self.len]
    }
}

impl<const N: usize> std::fmt::Write for StackText<N> {
    fn write_str(&mut self, s: &str) -> std::fmt::Result {
        let n = s.len().min(N - self.len);
        self.buf[self.len..self.len + n].copy_from_slice(&s.as_bytes()[..n]);
        self.len += n;
        Ok(())
    }
}
