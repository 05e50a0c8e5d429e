//! Loads a mesh file and prints its size and the time taken: for profiling
//! the loaders (`cargo run --release --example load_mesh -- FILE`).

fn main() {
    let path = std::env::args().nth(1).expect("usage: load_mesh FILE");
    let start = std::time::Instant::now();
    let warnings = illume::Warnings::new();
    match illume::io::load_mesh(std::path::Path::new(&path), 60.0, true, &warnings) {
        Ok(parts) => {
            for w in warnings.take() {
                eprintln!("warning: {w}");
            }
            let tris: usize = parts.iter().map(|p| p.mesh.triangles.len()).sum();
            let verts: usize = parts.iter().map(|p| p.mesh.positions.len()).sum();
            let bytes = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
            let s = start.elapsed().as_secs_f64();
            println!(
                "{path}: {} parts, {verts} vertices, {tris} triangles in {s:.3} s ({:.0} MB/s)",
                parts.len(),
                bytes as f64 / 1e6 / s
            );
        }
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(1);
        }
    }
}
