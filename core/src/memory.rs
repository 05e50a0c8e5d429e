//! Memory: what a render will hold at its peak, estimated before it starts,
//! and what this process may hold.
//!
//! The estimate adds up what each part allocates, with the costs measured
//! once with `--stats`' peak (VmHWM) and stated here, in one place
//! (bench/RESULTS.md, "Memory", has the table they come from and the cases
//! the estimate is checked on, within ±25 %):
//!
//! | part | cost |
//! |---|---|
//! | the process (code, thread pool, allocator) | [`PROCESS`] |
//! | an object of a scene file | [`PER_OBJECT`] |
//! | a mesh's own arrays | their exact size |
//! | the rasterizer, a mesh triangle | [`RASTER_PER_TRIANGLE`] beyond the mesh |
//! | the rasterizer, a triangle of a tessellated sphere or plane | [`TESSELLATED_PER_TRIANGLE`], its mesh included |
//! | the ray tracer, a triangle | [`TRACE_PER_TRIANGLE`] beyond the mesh |
//! | the image | [`FILM_PER_PIXEL`], and [`TRACE_PER_PIXEL`] more in the ray tracer |
//! | a term image | [`FILM_PER_PIXEL`] |
//! | writing: PNG, PFM, OpenEXR | [`PNG_PER_PIXEL`] (and a converted copy of a term image), [`PFM_PER_PIXEL`], [`EXR_PER_CHANNEL`] a channel |
//!
//! Loading is estimated apart, from the file before it is read
//! ([`load_estimate`]): a mesh whose normals are computed holds about
//! [`LOAD_PER_TRIANGLE`] a triangle while its builder runs; an OBJ file whose
//! every corner has its own normal is kept as read ([`KEPT_LOAD_PER_TRIANGLE`]);
//! a PLY file of triangles is read straight into an indexed mesh, its bytes
//! held with [`PLY_BINARY_LOAD_PER_TRIANGLE`] or [`PLY_ASCII_LOAD_PER_TRIANGLE`]
//! a triangle (binary: when the file's size is exactly its header's
//! triangles; ASCII: when the face lines at its end are triangles).
//! The whole process peaks at the larger of the load and the render.

use crate::io::ImageFormat;
use crate::scene::{Backend, Scene, Shape};
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};

/// What the process holds with a small scene: code, the thread pool's
/// stacks, the allocator's arenas (the default scene at 16 × 16: 10.9 MiB).
pub const PROCESS: u64 = 11 << 20;
/// An object of a scene file: what reading its TOML leaves behind (10,000
/// spheres: 40 MiB more than one, in both backends).
pub const PER_OBJECT: u64 = 4 << 10;
/// The rasterizer's own cost a mesh triangle: clip positions, set-up and
/// bins (41 bytes measured from five to ten dragons, less the 28 of the mesh).
pub const RASTER_PER_TRIANGLE: u64 = 13;
/// A triangle of a sphere the rasterizer tessellates, its mesh included
/// (1,000 and 10,000 spheres at 640 × 480).
pub const TESSELLATED_PER_TRIANGLE: u64 = 64;
/// The ray tracer's own cost a triangle: the BVH's nodes, its leaf blocks
/// of four triangles' corners and their ids (measured in all: ten dragons
/// 123 bytes less one dragon's, the 10M- and 100M-triangle tori 109 and
/// 116; less the 28 of the mesh).
pub const TRACE_PER_TRIANGLE: u64 = 88;
/// A mesh as loaded, a triangle: positions and normals (about half a vertex
/// a triangle), the index triple and its polygon number.
pub const MESH_PER_TRIANGLE: u64 = 28;
/// Loading a mesh whose normals are computed, a triangle, while the builder
/// runs (the mesh included): the dragon's ASCII PLY 166, a 2M-triangle OBJ
/// and a binary PLY 148 to 158.
pub const LOAD_PER_TRIANGLE: u64 = 155;
/// Loading a binary PLY file of triangles, a triangle beyond the file's
/// bytes (held while it is read): its vertices and index triples, read
/// straight into an indexed mesh whose normals are computed by vertex (the
/// 10M-triangle torus without normals: 365 MB, 17.5 beyond its 190 MB).
pub const PLY_BINARY_LOAD_PER_TRIANGLE: u64 = 18;
/// Loading an ASCII PLY file of triangles, a triangle beyond the file's
/// bytes: the parsed pieces and the indexed mesh (the dragon: 35.7).
pub const PLY_ASCII_LOAD_PER_TRIANGLE: u64 = 37;
/// Loading an OBJ file whose every corner has its own normal, a triangle:
/// its arrays are kept as read, with the parser's blocks beside them (a
/// 2M-triangle torus with `v//vn` corners: 59 in all).
pub const KEPT_LOAD_PER_TRIANGLE: u64 = 56;
/// The image and each term image: linear RGB in `f32`.
pub const FILM_PER_PIXEL: u64 = 12;
/// The ray tracer's per-pixel buffers beyond the film (the default scene
/// at 640² to 4096²: 24 bytes a pixel in all, 15.5 in the rasterizer).
pub const TRACE_PER_PIXEL: u64 = 9;
/// Encoding a PNG: the 8-bit copy and the compressed file (2048²: 3.9).
pub const PNG_PER_PIXEL: u64 = 4;
/// Writing a PFM (rows are written as they are converted).
pub const PFM_PER_PIXEL: u64 = 2;
/// Writing an OpenEXR file: each channel is copied as `f32` (the file
/// itself is written block by block).
pub const EXR_PER_CHANNEL: u64 = 4;

/// What a render is expected to hold at its peak, part by part, in bytes.
#[derive(Clone, Debug, PartialEq)]
pub struct Estimate {
    /// The parts, named for messages (`meshes`, `rasterizer`, `image`, …).
    pub parts: Vec<(&'static str, u64)>,
}

impl Estimate {
    /// The estimate for rendering `scene` and writing it as `output` (`None`
    /// when nothing is written, as for `illume serve`'s previews).
    pub fn of(scene: &Scene, output: Option<ImageFormat>) -> Estimate {
        let pixels = scene.image.width as u64 * scene.image.height as u64;
        let mut meshes = 0;
        let mut mesh_triangles = 0;
        let mut seen: Vec<*const crate::scene::Mesh> = Vec::new();
        for object in &scene.objects {
            if let Shape::Mesh(m) = &object.shape {
                mesh_triangles += m.triangles.len() as u64;
                let p = std::sync::Arc::as_ptr(m);
                if !seen.contains(&p) {
                    seen.push(p);
                    meshes += m.heap_bytes() as u64;
                }
            }
        }
        let mut parts = vec![
            ("process", PROCESS),
            ("objects", scene.objects.len() as u64 * PER_OBJECT),
            ("meshes", meshes),
        ];
        match scene.render.backend {
            Backend::Raster => {
                let tessellated = crate::raster::tessellated_triangles(scene);
                parts.push((
                    "rasterizer",
                    mesh_triangles * RASTER_PER_TRIANGLE + tessellated * TESSELLATED_PER_TRIANGLE,
                ));
                parts.push(("image", pixels * FILM_PER_PIXEL));
            }
            Backend::Trace => {
                parts.push(("ray tracer", mesh_triangles * TRACE_PER_TRIANGLE));
                parts.push(("image", pixels * (FILM_PER_PIXEL + TRACE_PER_PIXEL)));
            }
        }
        let aovs = &scene.render.aovs;
        if !aovs.is_empty() {
            parts.push(("term images", aovs.len() as u64 * pixels * FILM_PER_PIXEL));
        }
        let writing = match output {
            None => 0,
            Some(ImageFormat::Png) => {
                // Term images are written one after another, each from an 8-bit-ready copy.
                pixels * PNG_PER_PIXEL
                    + if aovs.is_empty() {
                        0
                    } else {
                        pixels * FILM_PER_PIXEL
                    }
            }
            Some(ImageFormat::Pfm) => pixels * PFM_PER_PIXEL,
            Some(ImageFormat::Exr) => {
                let channels: u64 = 3 + aovs.iter().map(|a| a.channels() as u64).sum::<u64>();
                pixels * channels * EXR_PER_CHANNEL
            }
        };
        if writing > 0 {
            parts.push(("writing", writing));
        }
        Estimate { parts }
    }

    /// The whole estimate, in bytes.
    pub fn total(&self) -> u64 {
        self.parts.iter().map(|p| p.1).sum()
    }

    /// Refuses (an [`Exhausted`]) if the estimate exceeds `limit`, or without
    /// one what this process may hold ([`limit`]).
    pub fn check(&self, limit: Option<u64>) -> Result<(), Exhausted> {
        let Some((limit, what)) = limit_or(limit) else {
            return Ok(());
        };
        if self.total() <= limit {
            return Ok(());
        }
        Err(Exhausted {
            message: format!(
                "the render would need about {} ({self}), more than {what}, {}",
                size(self.total()),
                size(limit)
            ),
        })
    }
}

impl std::fmt::Display for Estimate {
    /// `process 11.0 MiB + meshes 23.4 MiB + …`, leaving out parts of 0.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut first = true;
        for &(name, bytes) in self.parts.iter().filter(|p| p.1 > 0) {
            if !first {
                f.write_str(" + ")?;
            }
            first = false;
            write!(f, "{name} {}", size(bytes))?;
        }
        Ok(())
    }
}

/// A render or a load that would need more memory than the process may hold.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Exhausted {
    /// What would be needed and what limits it.
    pub message: String,
}

impl std::fmt::Display for Exhausted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for Exhausted {}

/// What loading a mesh file is expected to hold at its peak beyond what
/// the process holds already, from the file before it is read: the PLY
/// header's counts, an OBJ file's size and the lines at its start and end,
/// a glTF file's size. `None` if the file cannot be examined (the loader
/// then says why).
pub fn load_estimate(path: &Path) -> Option<u64> {
    let size = std::fs::metadata(path).ok()?.len();
    match crate::io::extension(path).as_str() {
        "ply" => ply_load_estimate(path, size),
        "obj" => obj_load_estimate(path, size),
        // The file is read whole; its meshes mostly carry normals.
        "gltf" | "glb" => Some(size + size / GLTF_BYTES_PER_TRIANGLE * MESH_PER_TRIANGLE),
        _ => None,
    }
}

/// A glTF mesh's bytes a triangle: u32 indices and half a vertex of
/// position and normal.
const GLTF_BYTES_PER_TRIANGLE: u64 = 24;

/// From the header's face count, and from the file's size and last lines
/// whether its faces are triangles read straight into an indexed mesh
/// ([`PLY_BINARY_LOAD_PER_TRIANGLE`], [`PLY_ASCII_LOAD_PER_TRIANGLE`] beyond
/// the file's bytes) or polygons ([`LOAD_PER_TRIANGLE`]).
fn ply_load_estimate(path: &Path, size: u64) -> Option<u64> {
    use crate::io::ply::FacesAhead;
    use std::io::{Read, Seek, SeekFrom};
    const SAMPLE: u64 = 64 << 10;
    let mut file = std::fs::File::open(path).ok()?;
    let mut head = Vec::with_capacity(SAMPLE as usize);
    (&mut file).take(SAMPLE).read_to_end(&mut head).ok()?;
    // Not a PLY file: the loader says so (bad input, not memory).
    let magic = head.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(&head);
    if !magic.starts_with(b"ply") {
        return None;
    }
    let mut tail = Vec::with_capacity(SAMPLE as usize);
    file.seek(SeekFrom::Start(size.saturating_sub(SAMPLE)))
        .ok()?;
    file.take(SAMPLE).read_to_end(&mut tail).ok()?;
    Some(match crate::io::ply::faces_ahead(&head, &tail, size) {
        Some((faces, FacesAhead::BinaryTriangles)) => size + faces * PLY_BINARY_LOAD_PER_TRIANGLE,
        Some((faces, FacesAhead::AsciiTriangles)) => size + faces * PLY_ASCII_LOAD_PER_TRIANGLE,
        Some((faces, FacesAhead::Unknown)) => faces * LOAD_PER_TRIANGLE,
        // Without a face count (a damaged header), the ASCII worst case by size.
        None => size / 20 * LOAD_PER_TRIANGLE,
    })
}

/// An OBJ file's triangles from its size and the lines of its first and
/// last 256 KB: a closed mesh has about half a vertex a triangle, so a
/// triangle takes its `f` line's bytes and half of a `v` (and `vn`, `vt`)
/// line's. Normals given at every corner of the sampled faces: the file is
/// kept as read; otherwise they are computed.
fn obj_load_estimate(path: &Path, size: u64) -> Option<u64> {
    use std::io::{Read, Seek, SeekFrom};
    const SAMPLE: u64 = 256 << 10;
    let mut file = std::fs::File::open(path).ok()?;
    let mut head = Vec::new();
    (&mut file).take(SAMPLE).read_to_end(&mut head).ok()?;
    let mut tail = Vec::new();
    if size > SAMPLE {
        file.seek(SeekFrom::Start(size.saturating_sub(SAMPLE).max(SAMPLE)))
            .ok()?;
        file.take(SAMPLE).read_to_end(&mut tail).ok()?;
    }
    #[derive(Default)]
    struct Lines {
        count: [u64; 4],
        bytes: [u64; 4],
        triangles: u64,
        faces_with_normals: u64,
        faces_with_texcoords: u64,
    }
    let mut lines = Lines::default();
    for sample in [&head, &tail] {
        // The first and last lines of a sample may be cut: leave them out.
        let mut it = sample.split(|&b| b == b'\n').skip(1).peekable();
        while let Some(line) = it.next() {
            if it.peek().is_none() {
                break;
            }
            let kind = match line {
                [b'v', b' ' | b'\t', ..] => 0,
                [b'v', b'n', ..] => 1,
                [b'v', b't', ..] => 2,
                [b'f', b' ' | b'\t', ..] => 3,
                _ => continue,
            };
            lines.count[kind] += 1;
            lines.bytes[kind] += line.len() as u64 + 1;
            if kind == 3 {
                let corners: Vec<&[u8]> = line[2..]
                    .split(|b| b.is_ascii_whitespace())
                    .filter(|c| !c.is_empty())
                    .collect();
                lines.triangles += corners.len().saturating_sub(2) as u64;
                let field = |c: &&[u8], k: usize| {
                    c.split(|&b| b == b'/')
                        .nth(k)
                        .is_some_and(|n| !n.is_empty())
                };
                if corners.iter().all(|c| field(c, 2)) {
                    lines.faces_with_normals += 1;
                }
                if corners.iter().all(|c| field(c, 1)) {
                    lines.faces_with_texcoords += 1;
                }
            }
        }
    }
    let mean = |k: usize, default: f64| {
        if lines.count[k] == 0 {
            default
        } else {
            lines.bytes[k] as f64 / lines.count[k] as f64
        }
    };
    let (faces, triangles_per_face) = if lines.count[3] == 0 {
        (1, 1.0)
    } else {
        (
            lines.count[3],
            lines.triangles as f64 / lines.count[3] as f64,
        )
    };
    // `vn` and `vt` lines may lie between the samples: the faces' corners
    // say whether there are any (about as many as vertices, as long as a `v` line).
    let v = mean(0, 30.0);
    let has = |k: usize, faces_with: u64| lines.count[k] > 0 || 2 * faces_with > faces;
    let per_triangle = mean(3, 24.0) / triangles_per_face.max(1.0)
        + 0.5 * v
        + if has(1, lines.faces_with_normals) {
            0.5 * mean(1, v)
        } else {
            0.0
        }
        + if has(2, lines.faces_with_texcoords) {
            0.5 * mean(2, v * 0.7)
        } else {
            0.0
        };
    let triangles = (size as f64 / per_triangle) as u64;
    let kept_as_read = lines.count[3] > 0 && lines.faces_with_normals == faces;
    let per = if kept_as_read {
        KEPT_LOAD_PER_TRIANGLE
    } else {
        LOAD_PER_TRIANGLE
    };
    Some(triangles * per)
}

/// The largest load estimated so far in this process, with what the
/// process held when it began: the load's side of the whole peak.
static LOAD_PEAK: AtomicU64 = AtomicU64::new(0);

/// A limit set for this process (`--max-memory`), 0 for none.
static SET_LIMIT: AtomicU64 = AtomicU64::new(0);

/// Sets the most this process may hold, for the checks before loading a
/// mesh and before a render (`--max-memory`); `None` for what the machine
/// and the process's limits allow ([`limit`]).
pub fn set_limit(bytes: Option<u64>) {
    SET_LIMIT.store(bytes.unwrap_or(0), Ordering::Relaxed);
}

/// The limit [`set_limit`] set, if any.
pub fn set_limit_bytes() -> Option<u64> {
    Some(SET_LIMIT.load(Ordering::Relaxed)).filter(|&l| l > 0)
}

/// Before a mesh file is read: refuses it if what loading it is expected to
/// hold ([`load_estimate`]), with what the process holds now, exceeds the
/// limit; records the estimate for [`load_peak`].
pub fn check_load(path: &Path) -> Result<(), Exhausted> {
    let Some(estimate) = load_estimate(path) else {
        return Ok(());
    };
    let held = resident();
    LOAD_PEAK.fetch_max(held + estimate, Ordering::Relaxed);
    let Some((limit, what)) = limit_or(set_limit_bytes()) else {
        return Ok(());
    };
    if held + estimate <= limit {
        return Ok(());
    }
    Err(Exhausted {
        message: format!(
            "loading {} would need about {} more (with the {} already held), more than {what}, {}",
            path.display(),
            size(estimate),
            size(held),
            size(limit)
        ),
    })
}

/// The limit a check holds to, and what sets it: `set` (`--max-memory`)
/// when given, else what the process may hold ([`limit`]); `None` without
/// either.
fn limit_or(set: Option<u64>) -> Option<(u64, &'static str)> {
    match set {
        Some(l) => Some((l, "the --max-memory limit")),
        None => limit(),
    }
}

/// The largest load estimate of this process so far ([`check_load`]), with
/// what the process held when it began; 0 if no mesh file was loaded.
pub fn load_peak() -> u64 {
    LOAD_PEAK.load(Ordering::Relaxed)
}

/// What this process holds now (VmRSS), 0 where /proc is not there.
pub fn resident() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status_kb(&status, "VmRSS:").unwrap_or(0) * 1024
}

/// The most this process has held (VmHWM), `None` where /proc is not there.
pub fn peak() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    Some(status_kb(&status, "VmHWM:")? * 1024)
}

/// A size for messages, in the unit that shows it (`512 bytes`, `1.0 KiB`,
/// `3.2 GiB`): a small limit must not read "0.0 MiB".
pub fn size(bytes: u64) -> String {
    const UNITS: [&str; 4] = ["KiB", "MiB", "GiB", "TiB"];
    if bytes < 1024 {
        return format!("{bytes} bytes");
    }
    let mut v = bytes as f64 / 1024.0;
    let mut unit = 0;
    while v >= 1024.0 && unit + 1 < UNITS.len() {
        v /= 1024.0;
        unit += 1;
    }
    format!("{v:.1} {}", UNITS[unit])
}

/// What this process may hold in all, and what sets it: the smallest of the
/// machine's available memory, the process's address-space limit
/// (`ulimit -v`) and its memory cgroup's limit (v1 or v2, as Slurm and
/// Kubernetes set them), each counted with what the process already holds
/// (the loaded scene, which the estimate counts too).
pub fn limit() -> Option<(u64, &'static str)> {
    let read = |file: &str| std::fs::read_to_string(file).ok();
    let status = read("/proc/self/status").unwrap_or_default();
    let resident = status_kb(&status, "VmRSS:").unwrap_or(0) * 1024;
    let mapped = status_kb(&status, "VmSize:").unwrap_or(0) * 1024;
    let mut limits: Vec<(u64, &'static str)> = Vec::new();
    if let Some(kb) = read("/proc/meminfo").and_then(|m| status_kb(&m, "MemAvailable:")) {
        limits.push((
            kb * 1024 + resident,
            "the memory available on this machine (MemAvailable)",
        ));
    }
    if let Some(limit) = read("/proc/self/limits").and_then(|l| address_space_limit(&l)) {
        // What is mapped but not resident (code, reserved stacks and arenas)
        // stays mapped, and each rendering thread reserves an arena of its own.
        let threads = std::thread::available_parallelism().map_or(2, |n| n.get() as u64);
        let reserve = (64u64 << 20) * threads;
        let room = limit.saturating_sub(mapped.saturating_sub(resident) + reserve);
        limits.push((room, "the address-space limit of this process (ulimit -v)"));
    }
    if let Some((limit, usage)) =
        read("/proc/self/cgroup").and_then(|c| cgroup_memory(&c, |f| read(f)))
    {
        limits.push((
            limit.saturating_sub(usage) + resident,
            "the memory limit of this process's cgroup (memory.max, as Slurm and Kubernetes set it)",
        ));
    }
    limits.into_iter().min_by_key(|l| l.0)
}

/// A `KEY: N kB` value of /proc/self/status or /proc/meminfo, in kB.
fn status_kb(text: &str, key: &str) -> Option<u64> {
    let line = text.lines().find(|l| l.starts_with(key))?;
    line.split_whitespace().nth(1)?.parse::<u64>().ok()
}

/// The soft "Max address space" of /proc/self/limits, in bytes; `None` when unlimited.
fn address_space_limit(limits: &str) -> Option<u64> {
    let line = limits
        .lines()
        .find(|l| l.starts_with("Max address space"))?;
    line["Max address space".len()..]
        .split_whitespace()
        .next()?
        .parse::<u64>()
        .ok()
}

/// The memory cgroup's limit and usage in bytes, from /proc/self/cgroup and
/// the files `read` gives: cgroup v2 (`0::/path`, memory.max and
/// memory.current) or v1 (`N:memory:/path`, memory.limit_in_bytes and
/// memory.usage_in_bytes); `None` without a limit. The limit of the nearest
/// limited ancestor counts, as the kernel applies it.
fn cgroup_memory(cgroup: &str, read: impl Fn(&str) -> Option<String>) -> Option<(u64, u64)> {
    let number = |s: Option<String>| s.and_then(|t| t.trim().parse::<u64>().ok());
    for line in cgroup.lines() {
        let mut parts = line.splitn(3, ':');
        let (_, controllers, path) = (parts.next()?, parts.next()?, parts.next()?);
        let (root, limit_file, usage_file) = match controllers {
            "" => ("/sys/fs/cgroup", "memory.max", "memory.current"),
            c if c.split(',').any(|c| c == "memory") => (
                "/sys/fs/cgroup/memory",
                "memory.limit_in_bytes",
                "memory.usage_in_bytes",
            ),
            _ => continue,
        };
        // From the process's own group up to the root: the nearest limit.
        let mut dir = std::path::PathBuf::from(format!("{root}{}", path.trim_end_matches('/')));
        loop {
            let at = |f: &str| dir.join(f).display().to_string();
            // v1 writes "no limit" as a huge number (2^63 rounded to pages).
            if let Some(limit) = number(read(&at(limit_file))).filter(|&l| l < 1 << 62)
                && let Some(usage) = number(read(&at(usage_file)))
            {
                return Some((limit, usage));
            }
            if dir.as_os_str().len() <= root.len() || !dir.pop() {
                break;
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An OBJ grid of `n`×`n` quads cut in two, `v//vn` corners or plain.
    fn grid_obj(n: usize, normals: bool) -> (std::path::PathBuf, u64) {
        use std::fmt::Write as _;
        let mut text = String::new();
        for i in 0..=n {
            for j in 0..=n {
                let _ = writeln!(
                    text,
                    "v {:.6} {:.6} 0.000000",
                    i as f32 * 0.01,
                    j as f32 * 0.01
                );
            }
        }
        if normals {
            for _ in 0..(n + 1) * (n + 1) {
                text.push_str("vn 0.000000 0.000000 1.000000\n");
            }
        }
        let corner = |k: usize| {
            if normals {
                format!("{k}//{k}")
            } else {
                k.to_string()
            }
        };
        for i in 0..n {
            for j in 0..n {
                let a = i * (n + 1) + j + 1;
                let (b, c, d) = (a + 1, a + n + 1, a + n + 2);
                let _ = writeln!(text, "f {} {} {}", corner(a), corner(c), corner(b));
                let _ = writeln!(text, "f {} {} {}", corner(b), corner(c), corner(d));
            }
        }
        let path = std::env::temp_dir().join(format!(
            "illume-memory-{}-{n}-{normals}.obj",
            std::process::id()
        ));
        std::fs::write(&path, text).unwrap();
        (path, 2 * (n * n) as u64)
    }

    #[test]
    fn an_obj_file_s_triangles_are_estimated_from_its_size_and_ends() {
        for normals in [false, true] {
            // 400² quads: 320,000 triangles, files of about 10 and 24 MB.
            let (path, triangles) = grid_obj(400, normals);
            let per = if normals {
                KEPT_LOAD_PER_TRIANGLE
            } else {
                LOAD_PER_TRIANGLE
            };
            let ratio = load_estimate(&path).unwrap() as f64 / (triangles * per) as f64;
            let _ = std::fs::remove_file(&path);
            assert!((0.8..1.25).contains(&ratio), "normals {normals}: {ratio}");
        }
    }

    #[test]
    fn a_ply_file_s_faces_come_from_its_header() {
        let path = std::env::temp_dir().join(format!("illume-memory-{}.ply", std::process::id()));
        std::fs::write(
            &path,
            "ply\nformat binary_little_endian 1.0\nelement vertex 500\nproperty float x\n\
             element face 1234\nproperty list uchar int vertex_indices\nend_header\n",
        )
        .unwrap();
        let estimate = load_estimate(&path);
        let _ = std::fs::remove_file(&path);
        assert_eq!(estimate, Some(1234 * LOAD_PER_TRIANGLE));
        assert_eq!(load_estimate(Path::new("/nonexistent/m.ply")), None);
        // Not PLY at all: no estimate (the loader refuses it for what it is).
        std::fs::write(&path, [0u8; 64]).unwrap();
        let estimate = load_estimate(&path);
        let _ = std::fs::remove_file(&path);
        assert_eq!(estimate, None);
    }

    /// A PLY file whose size is exactly its header's triangles (binary), or
    /// whose last lines are triangles (ASCII), is estimated as the indexed
    /// read holds it: its bytes and a few more a triangle; anything else as
    /// polygons. A billion triangles are refused on any machine this runs
    /// on, from a sparse file of the exact size.
    #[test]
    fn a_ply_file_of_triangles_is_estimated_as_read_into_an_indexed_mesh() {
        let path =
            std::env::temp_dir().join(format!("illume-memory-tri-{}.ply", std::process::id()));
        let header = |format: &str, faces: u64| {
            format!(
                "ply\nformat {format} 1.0\nelement vertex 4\nproperty float x\nproperty float y\n\
                 property float z\nelement face {faces}\nproperty list uchar uint vertex_indices\nend_header\n"
            )
        };
        let mut bytes = header("binary_little_endian", 2).into_bytes();
        bytes.extend_from_slice(&[0u8; 4 * 12]);
        for t in [[0u32, 1, 2], [0, 2, 3]] {
            bytes.push(3);
            t.iter()
                .for_each(|i| bytes.extend_from_slice(&i.to_le_bytes()));
        }
        let size = bytes.len() as u64;
        let estimate = |bytes: &[u8]| {
            std::fs::write(&path, bytes).unwrap();
            load_estimate(&path)
        };
        assert_eq!(
            estimate(&bytes),
            Some(size + 2 * PLY_BINARY_LOAD_PER_TRIANGLE)
        );
        // One byte more (or less) than triangles take: polygons, or damaged.
        bytes.push(0);
        assert_eq!(estimate(&bytes), Some(2 * LOAD_PER_TRIANGLE));
        bytes.truncate(bytes.len() - 2);
        assert_eq!(estimate(&bytes), Some(2 * LOAD_PER_TRIANGLE));
        let ascii = header("ascii", 2) + "0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n";
        assert_eq!(
            estimate(ascii.as_bytes()),
            Some(ascii.len() as u64 + 2 * PLY_ASCII_LOAD_PER_TRIANGLE)
        );
        let quad = header("ascii", 1) + "0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n";
        assert_eq!(estimate(quad.as_bytes()), Some(LOAD_PER_TRIANGLE));
        // 10^9 triangles over 5 * 10^8 vertices, binary: 19.5 GB of file.
        let big = "ply\nformat binary_little_endian 1.0\nelement vertex 500000000\nproperty float x\n\
                   property float y\nproperty float z\nelement face 1000000000\n\
                   property list uchar uint vertex_indices\nend_header\n";
        let size = big.len() as u64 + 500_000_000 * 12 + 1_000_000_000 * 13;
        {
            let f = std::fs::File::create(&path).unwrap();
            use std::io::Write as _;
            (&f).write_all(big.as_bytes()).unwrap();
            f.set_len(size).unwrap();
        }
        let estimate = load_estimate(&path).unwrap();
        assert_eq!(
            estimate,
            size + 1_000_000_000 * PLY_BINARY_LOAD_PER_TRIANGLE
        );
        set_limit(Some(24 << 30));
        let refused = check_load(&path);
        set_limit(None);
        let _ = std::fs::remove_file(&path);
        let message = refused
            .expect_err("a billion triangles do not fit in 24 GiB")
            .to_string();
        assert!(
            message.contains(&format!("would need about {} more", super::size(estimate)))
                && message.contains("more than the --max-memory limit, 24.0 GiB"),
            "{message}"
        );
    }

    #[test]
    fn the_estimate_counts_each_part_by_its_measured_cost() {
        use crate::scene::Aov;
        let mut scene =
            crate::io::parse_scene(crate::io::DEFAULT_SCENE, "default".as_ref(), None).unwrap();
        scene.image.width = 100;
        scene.image.height = 50;
        scene.render.aovs = Aov::ALL.to_vec();
        let pixels = 5000;
        let part = |e: &Estimate, name: &str| e.parts.iter().find(|p| p.0 == name).map(|p| p.1);
        let exr = Estimate::of(&scene, Some(ImageFormat::Exr));
        // 3 of the image, 7 RGB term images and 3 of one value.
        assert_eq!(
            part(&exr, "writing"),
            Some(pixels * (3 + 7 * 3 + 3) * EXR_PER_CHANNEL)
        );
        assert_eq!(
            part(&exr, "term images"),
            Some(10 * pixels * FILM_PER_PIXEL)
        );
        let png = Estimate::of(&scene, Some(ImageFormat::Png));
        assert_eq!(
            part(&png, "writing"),
            Some(pixels * (PNG_PER_PIXEL + FILM_PER_PIXEL))
        );
        assert_eq!(part(&png, "image"), Some(pixels * FILM_PER_PIXEL));
        // The teapot's arrays exactly, its triangles at the rasterizer's cost.
        let teapot = scene
            .objects
            .iter()
            .find_map(|o| match &o.shape {
                Shape::Mesh(m) => Some(m.clone()),
                _ => None,
            })
            .unwrap();
        assert_eq!(part(&png, "meshes"), Some(teapot.heap_bytes() as u64));
        let tessellated = crate::raster::tessellated_triangles(&scene);
        assert!(tessellated > 0);
        assert_eq!(
            part(&png, "rasterizer"),
            Some(
                teapot.triangles.len() as u64 * RASTER_PER_TRIANGLE
                    + tessellated * TESSELLATED_PER_TRIANGLE
            )
        );
        scene.render.backend = Backend::Trace;
        let trace = Estimate::of(&scene, None);
        assert_eq!(
            part(&trace, "ray tracer"),
            Some(teapot.triangles.len() as u64 * TRACE_PER_TRIANGLE)
        );
        assert_eq!(part(&trace, "writing"), None);
        assert_eq!(trace.total(), trace.parts.iter().map(|p| p.1).sum::<u64>());
        assert!(trace.check(Some(trace.total())).is_ok());
        let refused = trace.check(Some(trace.total() - 1)).unwrap_err();
        assert!(
            refused.message.contains("ray tracer"),
            "{}",
            refused.message
        );
    }

    #[test]
    fn the_address_space_limit_is_read_from_proc_limits() {
        let limited = "Limit                     Soft Limit           Hard Limit           Units     \n\
                       Max address space         4096000000           unlimited            bytes     \n";
        assert_eq!(address_space_limit(limited), Some(4_096_000_000));
        let free =
            "Max address space         unlimited            unlimited            bytes     \n";
        assert_eq!(address_space_limit(free), None);
    }

    #[test]
    fn cgroup_limits_of_v1_and_v2_and_their_ancestors() {
        let files = |pairs: &'static [(&'static str, &'static str)]| {
            move |f: &str| {
                pairs
                    .iter()
                    .find(|(p, _)| *p == f)
                    .map(|(_, v)| v.to_string())
            }
        };
        // v2: the job's own group says "max", its parent the limit (as Slurm nests them).
        let v2 = files(&[
            ("/sys/fs/cgroup/slurm/job_7/step_0/memory.max", "max\n"),
            ("/sys/fs/cgroup/slurm/job_7/step_0/memory.current", "1000\n"),
            ("/sys/fs/cgroup/slurm/job_7/memory.max", "3221225472\n"),
            ("/sys/fs/cgroup/slurm/job_7/memory.current", "2000\n"),
        ]);
        assert_eq!(
            cgroup_memory("0::/slurm/job_7/step_0\n", v2),
            Some((3_221_225_472, 2000))
        );
        // v1, with other controllers listed first.
        let v1 = files(&[
            (
                "/sys/fs/cgroup/memory/k8s/pod/memory.limit_in_bytes",
                "1073741824\n",
            ),
            (
                "/sys/fs/cgroup/memory/k8s/pod/memory.usage_in_bytes",
                "52428800\n",
            ),
        ]);
        let text = "5:cpu,cpuacct:/k8s/pod\n4:memory:/k8s/pod\n0::/\n";
        assert_eq!(cgroup_memory(text, v1), Some((1 << 30, 50 << 20)));
        // No limit: v1's huge number, v2's "max".
        let none = files(&[
            (
                "/sys/fs/cgroup/memory/memory.limit_in_bytes",
                "9223372036854771712\n",
            ),
            ("/sys/fs/cgroup/memory/memory.usage_in_bytes", "1\n"),
            ("/sys/fs/cgroup/memory.max", "max\n"),
        ]);
        assert_eq!(cgroup_memory("4:memory:/\n0::/\n", none), None);
    }

    #[test]
    fn sizes_are_printed_in_their_own_unit() {
        assert_eq!(size(512), "512 bytes");
        assert_eq!(size(1024), "1.0 KiB");
        assert_eq!(size(3 << 30), "3.0 GiB");
    }
}
