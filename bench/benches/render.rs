//! Criterion benchmarks: rasterizing and tracing scenes, building and
//! querying the BVH against a linear scan (the naive baseline), and the
//! smooth normals of an indexed mesh without them (as a scanner's PLY is).
//!
//! `cargo bench`; the dragon benchmarks run only when ../shared is present.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use glam::Vec3;
use illume::Bvh;
use illume::NoProgress;
use illume::math::{Aabb, Ray};
use illume::scene::{Backend, Scene, Shading};
use std::hint::black_box;
use std::path::Path;

fn load(path: &str) -> Scene {
    illume::io::load_scene(
        Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
            .join(path)
            .as_path(),
    )
    .unwrap()
}

fn dragon() -> Option<Scene> {
    let model = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
        .join("../shared/data/models/stanford-dragon/dragon_vrip_res2.ply");
    if !model.exists() {
        eprintln!("skipping dragon benchmarks: ../shared is absent");
        return None;
    }
    let text = format!(
        "[image]\nwidth = 1920\nheight = 1080\n[camera]\neye = [-0.02, 0.17, 0.28]\ntarget = [-0.005, 0.125, 0.0]\nfov = 40.0\nnear = 0.01\nfar = 10.0\n[render]\nshading = \"gouraud\"\n[[lights]]\nposition = [1.0, 1.0, 1.0]\n[[lights]]\nposition = [-1.0, 0.5, 1.0]\nintensity = [0.3, 0.4, 0.8]\n[materials.m]\nks = 0.4\n[[objects]]\nmesh = {:?}\nmaterial = \"m\"\n",
        model.display().to_string()
    );
    Some(illume::io::parse_scene(&text, Path::new("dragon"), Some(Path::new("/"))).unwrap())
}

fn rasterize(c: &mut Criterion) {
    let mut group = c.benchmark_group("raster");
    group.sample_size(10);
    let mut grid = load("scenes/spheres.toml");
    for shading in [Shading::Flat, Shading::Gouraud, Shading::Phong] {
        grid.render.shading = shading;
        group.bench_with_input(
            BenchmarkId::new("sphere_grid", format!("{shading:?}")),
            &grid,
            |b, s| b.iter(|| illume::render(black_box(s), &NoProgress)),
        );
    }
    if let Some(d) = dragon() {
        group.bench_function("dragon_res2_gouraud_1080p", |b| {
            b.iter(|| illume::render(black_box(&d), &NoProgress))
        });
    }
    group.finish();
}

fn trace(c: &mut Criterion) {
    let mut group = c.benchmark_group("trace");
    group.sample_size(10);
    let mut grid = load("scenes/spheres.toml");
    grid.render.backend = Backend::Trace;
    group.bench_function("sphere_grid", |b| {
        b.iter(|| illume::render(black_box(&grid), &NoProgress))
    });
    let mut mirror = load("scenes/mirror.toml");
    mirror.image.samples = 1;
    group.bench_function("mirror_shadows", |b| {
        b.iter(|| illume::render(black_box(&mirror), &NoProgress))
    });
    group.finish();
}

/// Deterministic pseudo-random triangles in a unit cube.
fn soup(n: usize) -> Vec<[Vec3; 3]> {
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 40) as f32 / (1u64 << 24) as f32
    };
    (0..n)
        .map(|_| {
            let c = Vec3::new(next(), next(), next());
            let d1 = Vec3::new(next(), next(), next()) * 0.05;
            let d2 = Vec3::new(next(), next(), next()) * 0.05;
            [c, c + d1, c + d2]
        })
        .collect()
}

fn bvh(c: &mut Criterion) {
    let mut group = c.benchmark_group("bvh");
    group.sample_size(10);
    let tris = soup(200_000);
    let bounds: Vec<Aabb> = tris
        .iter()
        .map(|t| Aabb::EMPTY.grow(t[0]).grow(t[1]).grow(t[2]))
        .collect();
    group.bench_function("build_200k", |b| b.iter(|| Bvh::build(black_box(&bounds))));

    let small = soup(2_000);
    let small_bounds: Vec<Aabb> = small
        .iter()
        .map(|t| Aabb::EMPTY.grow(t[0]).grow(t[1]).grow(t[2]))
        .collect();
    let tree = Bvh::build(&small_bounds);
    let rays: Vec<Ray> = (0..256)
        .map(|i| {
            let a = i as f32 * 0.1;
            Ray::new(
                Vec3::new(0.5, 0.5, -2.0),
                Vec3::new(a.sin() * 0.2, a.cos() * 0.2, 1.0).normalize(),
            )
        })
        .collect();
    group.bench_function("closest_hit_2k_bvh", |b| {
        b.iter(|| {
            let mut hits = 0;
            for r in &rays {
                let mut best = f32::INFINITY;
                tree.traverse(r, 0.0, f32::INFINITY, |p, t_max| {
                    if let Some((t, _, _)) = {
                        let c = &small[p as usize];
                        r.intersect_triangle(c[0], c[1] - c[0], c[2] - c[0], 0.0, *t_max)
                    } {
                        *t_max = t;
                        best = t;
                    }
                    false
                });
                hits += best.is_finite() as u32;
            }
            hits
        })
    });
    group.bench_function("closest_hit_2k_linear_scan", |b| {
        b.iter(|| {
            let mut hits = 0;
            for r in &rays {
                let mut best = f32::INFINITY;
                for t in &small {
                    if let Some((d, _, _)) =
                        r.intersect_triangle(t[0], t[1] - t[0], t[2] - t[0], 0.0, best)
                    {
                        best = d;
                    }
                }
                hits += best.is_finite() as u32;
            }
            hits
        })
    });
    // Coherent primary-like rays into the 200k soup: the 4-wide traversal's
    // common case (one origin, neighbouring directions).
    let big = Bvh::build(&bounds);
    let edges: Vec<(Vec3, Vec3, Vec3)> = big
        .order()
        .iter()
        .map(|&i| {
            let c = &tris[i as usize];
            (c[0], c[1] - c[0], c[2] - c[0])
        })
        .collect();
    let fan: Vec<Ray> = (0..64 * 64)
        .map(|i| {
            let (x, y) = ((i % 64) as f32 / 64.0 - 0.5, (i / 64) as f32 / 64.0 - 0.5);
            Ray::new(
                Vec3::new(0.5, 0.5, -2.0),
                Vec3::new(x * 0.5, y * 0.5, 1.0).normalize(),
            )
        })
        .collect();
    group.bench_function("closest_hit_200k_coherent_4096_rays", |b| {
        b.iter(|| {
            let mut hits = 0;
            for r in &fan {
                let mut t_max = f32::INFINITY;
                big.traverse_positions(r, 0.0, &mut t_max, |k, t_max| {
                    let (p0, e1, e2) = edges[k as usize];
                    if let Some((t, _, _)) = r.intersect_triangle(p0, e1, e2, 0.0, *t_max) {
                        *t_max = t;
                    }
                    false
                });
                hits += t_max.is_finite() as u32;
            }
            hits
        })
    });
    group.finish();
}

/// `mktorus`'s bumpy torus with about `target` triangles, indexed, without
/// normals.
fn torus(target: usize) -> illume::scene::IndexedTriangles {
    use std::f64::consts::PI;
    let nv = ((target as f64 / 6.0).sqrt().round() as usize).max(3);
    let nu = 3 * nv;
    let positions = (0..nv * nu)
        .map(|k| {
            let (u, v) = (
                2.0 * PI * (k % nu) as f64 / nu as f64,
                2.0 * PI * (k / nu) as f64 / nv as f64,
            );
            let r = 0.25 * (1.0 + 0.12 * (7.0 * u).sin() * (5.0 * v).sin());
            let rr = 0.7 + r * v.cos();
            Vec3::new(
                (rr * u.cos()) as f32,
                (r * v.sin()) as f32,
                (-rr * u.sin()) as f32,
            )
        })
        .collect();
    let index = |j: usize, i: usize| ((j % nv) * nu + (i % nu)) as u32;
    let triangles = (0..nv * nu)
        .flat_map(|k| {
            let (j, i) = (k / nu, k % nu);
            let (a, b, c, d) = (
                index(j, i),
                index(j, i + 1),
                index(j + 1, i),
                index(j + 1, i + 1),
            );
            [[a, b, d], [a, d, c]]
        })
        .collect();
    illume::scene::IndexedTriangles {
        positions,
        triangles,
        ..Default::default()
    }
}

/// Smooth, crease-aware normals of an indexed mesh (the target is 50M
/// triangles/s on two cores: 0.2 s for the 10M here). The command line's
/// allocator backs large buffers with transparent huge pages; run as
/// `GLIBC_TUNABLES=glibc.malloc.hugetlb=1 cargo bench -p illume-bench -- normals`
/// for glibc to do the same here (page faults are a third of the time).
fn normals(c: &mut Criterion) {
    let mut group = c.benchmark_group("normals");
    group.sample_size(10);
    let mesh = torus(10_000_000);
    group.throughput(criterion::Throughput::Elements(mesh.triangles.len() as u64));
    group.bench_function("torus_10m", |b| {
        b.iter_batched(
            || mesh.clone(),
            |m| m.build(black_box(60.0)),
            criterion::BatchSize::LargeInput,
        )
    });
    group.finish();
}

criterion_group!(benches, rasterize, trace, bvh, normals);
criterion_main!(benches);
