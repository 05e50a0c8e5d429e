//! Writes the benchmarks' bumpy torus as a binary PLY without normals, as a
//! scanner writes a mesh: float x, y, z per vertex and a uchar-counted list of
//! uint indices per triangle. The torus is `../shared/peers/povray/mkmesh.py`'s
//! (major radius 0.7, minor radius 0.25 modulated by 1 + 0.12 sin 7u sin 5v,
//! a grid of nu = 3 nv by nv with 2 nu nv triangles), so its renders frame as
//! the OBJ rows of `bench/run` do.
//!
//! ```text
//! cargo run --profile dist -p illume-bench --bin mktorus -- 100000000 target/peers/torus_100000000.ply
//! ```
//!
//! 100M triangles (1.9 GB) take a few seconds; the file is written beside
//! its final name and renamed, so an interrupted run leaves no partial mesh.

use std::f64::consts::PI;
use std::io::{BufWriter, Write};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let (Some(target), Some(out)) = (args.get(1).and_then(|t| t.parse::<f64>().ok()), args.get(2))
    else {
        eprintln!("usage: mktorus TRIANGLES OUT.ply   (e.g. mktorus 100000000 torus.ply)");
        std::process::exit(2);
    };
    let nv = ((target / 6.0).sqrt().round() as usize).max(3);
    let nu = 3 * nv;
    let (vertices, triangles) = (nu * nv, 2 * nu * nv);
    if triangles > u32::MAX as usize {
        eprintln!("mktorus: {triangles} triangles is more than a PLY uint index can count");
        std::process::exit(2);
    }
    let partial = format!("{out}.partial");
    let write = || -> std::io::Result<()> {
        let mut w = BufWriter::with_capacity(1 << 22, std::fs::File::create(&partial)?);
        write!(
            w,
            "ply\nformat binary_little_endian 1.0\ncomment mktorus nu={nu} nv={nv}\n\
             element vertex {vertices}\nproperty float x\nproperty float y\nproperty float z\n\
             element face {triangles}\nproperty list uchar uint vertex_indices\nend_header\n"
        )?;
        let (major, minor, amp) = (0.7, 0.25, 0.12);
        let mut row = Vec::with_capacity(12 * nu);
        for j in 0..nv {
            let v = 2.0 * PI * j as f64 / nv as f64;
            row.clear();
            for i in 0..nu {
                let u = 2.0 * PI * i as f64 / nu as f64;
                let r = minor * (1.0 + amp * (7.0 * u).sin() * (5.0 * v).sin());
                let rr = major + r * v.cos();
                for c in [rr * u.cos(), r * v.sin(), -rr * u.sin()] {
                    row.extend_from_slice(&(c as f32).to_le_bytes());
                }
            }
            w.write_all(&row)?;
        }
        let index = |j: usize, i: usize| ((j % nv) * nu + (i % nu)) as u32;
        let mut face = [0u8; 13];
        face[0] = 3;
        for j in 0..nv {
            row.clear();
            for i in 0..nu {
                let (a, b) = (index(j, i), index(j, i + 1));
                let (c, d) = (index(j + 1, i), index(j + 1, i + 1));
                for t in [[a, b, d], [a, d, c]] {
                    for (k, x) in t.iter().enumerate() {
                        face[1 + 4 * k..5 + 4 * k].copy_from_slice(&x.to_le_bytes());
                    }
                    row.extend_from_slice(&face);
                }
            }
            w.write_all(&row)?;
        }
        w.into_inner().map_err(|e| e.into_error())?.sync_all()?;
        std::fs::rename(&partial, out)
    };
    if let Err(e) = write() {
        let _ = std::fs::remove_file(&partial);
        eprintln!("mktorus: cannot write {out}: {e}");
        std::process::exit(1);
    }
    eprintln!("{out}: torus, {vertices} vertices, {triangles} triangles");
}
