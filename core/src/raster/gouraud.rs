//! Gouraud's lighting: the model evaluated once per vertex, for a whole
//! mesh before the scan (eight vertices at a time with `wide::shade` where
//! the material allows, [`lit_in_batches`]) or, on the resolve's short path,
//! for each vertex when a visible sample first needs it ([`LitVertex`]).

use super::*;

/// A vertex intensity computed on first use, by whichever tile needs it
/// first: the bits of r, g, b, then 1 once they are stored. Two tiles may
/// compute the same vertex at once; both store the same bits.
#[derive(Default)]
pub(super) struct LitVertex(pub(super) [AtomicU32; 4]);

impl LitVertex {
    #[inline]
    pub(super) fn get_or(&self, compute: impl FnOnce() -> Rgb) -> Rgb {
        let c = &self.0;
        if c[3].load(Ordering::Acquire) != 0 {
            let bits = [0, 1, 2].map(|k| f32::from_bits(c[k].load(Ordering::Relaxed)));
            return Rgb::from_array(bits);
        }
        let v = compute();
        for (cell, x) in c.iter().zip(v.to_array()) {
            cell.store(x.to_bits(), Ordering::Relaxed);
        }
        c[3].store(1, Ordering::Release);
        v
    }
}

/// Evaluates the model where flat and Gouraud shading need it: once per vertex
/// (Gouraud) or per polygon (flat, at its centroid), for the front and, with
/// culling off, the back side, but only for the vertices and polygons of
/// triangles that reached the tiles. The rest are never looked up.
#[allow(clippy::too_many_arguments)]
pub(super) fn light_vertices(
    parts: &mut [Part],
    ranges: &TriangleRanges,
    bins: &[Bins],
    jobs: &[(usize, usize)],
    shading: Shading,
    two_sided: bool,
    with_terms: bool,
    view: &View,
    lighting: &Lighting,
) {
    let per_vertex = shading == Shading::Gouraud;
    let size = |p: &Part| {
        if per_vertex {
            p.mesh.positions.len()
        } else {
            p.mesh.triangles.len()
        }
    };
    let masks: Vec<[Mask; 2]> = parts
        .iter()
        .map(|p| {
            let n = if p.on_demand.is_some() { 0 } else { size(p) };
            [Mask::new(n), Mask::new(n)]
        })
        .collect();
    bins.par_iter().zip(jobs).for_each(|(b, &(i, _))| {
        let (p, m) = (&parts[i], &masks[i]);
        if p.on_demand.is_some() {
            return;
        }
        for t in &b.tris {
            let side = &m[(t.id & BACK_FACE != 0) as usize];
            let local = ((t.id & !BACK_FACE) - ranges.first(i)) as usize;
            if per_vertex {
                p.mesh.triangles[local]
                    .iter()
                    .for_each(|&v| side.insert(v as usize));
            } else {
                side.insert(local);
            }
        }
    });
    for (part, [front, back]) in parts.iter_mut().zip(&masks) {
        if part.on_demand.is_some() {
            continue;
        }
        let material = part.material;
        // A textured material keeps its terms apart: the texture multiplies
        // them per pixel (see `Resolver::shade_sample`).
        let with_terms = with_terms || material.maps.any();
        let mesh = &part.mesh;
        let tint = |i: usize| vertex_tint(mesh, i, per_vertex);
        let points: Vec<(Vec3, Vec3)> = if per_vertex {
            Vec::new()
        } else {
            mesh.flat_anchors()
        };
        let point = |i: usize| {
            if per_vertex {
                (mesh.positions[i], mesh.normals[i])
            } else {
                points[i]
            }
        };
        let intensities = |mask: &Mask, sign: f32| -> Vec<Rgb> {
            (0..size(part))
                .into_par_iter()
                .map(|i| {
                    if !mask.contains(i) {
                        Rgb::ZERO
                    } else if per_vertex {
                        vertex_intensity(mesh, material, i, sign, view, lighting)
                    } else {
                        let (p, n) = point(i);
                        shade(
                            &vertex_sample(view, p, sign * n, material, tint(i)),
                            lighting,
                            &AlwaysVisible,
                        )
                    }
                })
                .collect()
        };
        let table = |mask: &Mask, sign: f32| -> Vec<TermContributions> {
            (0..size(part))
                .into_par_iter()
                .map(|i| {
                    if mask.contains(i) {
                        let (p, n) = point(i);
                        shade_terms(
                            &vertex_sample(view, p, sign * n, material, tint(i)),
                            lighting,
                            &AlwaysVisible,
                        )
                    } else {
                        TermContributions::default()
                    }
                })
                .collect()
        };
        let totals =
            |t: &[TermContributions]| -> Vec<Rgb> { t.par_iter().map(|t| t.total()).collect() };
        let (mut front_terms, mut back_terms) = (Vec::new(), Vec::new());
        let batched = (per_vertex && !with_terms)
            .then(|| gouraud_model(part, lighting))
            .flatten();
        let (f, b) = if let Some(model) = &batched {
            let b = if two_sided {
                lit_in_batches(mesh, model, back, -1.0, view)
            } else {
                Vec::new()
            };
            (lit_in_batches(mesh, model, front, 1.0, view), b)
        } else if with_terms {
            front_terms = table(front, 1.0);
            if two_sided {
                back_terms = table(back, -1.0);
            }
            (totals(&front_terms), totals(&back_terms))
        } else {
            let b = if two_sided {
                intensities(back, -1.0)
            } else {
                Vec::new()
            };
            (intensities(front, 1.0), b)
        };
        part.front = f;
        part.back = b;
        part.front_terms = front_terms;
        part.back_terms = back_terms;
    }
}

/// The model for Gouraud's vertices of `part` 8 at a time, where
/// [`batch_model`] has one and the vertices have no colours of their own.
pub(super) fn gouraud_model(part: &Part, lighting: &Lighting) -> Option<wide::Model> {
    if !part.mesh.colors.is_empty() || part.material.maps.any() {
        return None;
    }
    batch_model(lighting, part.material)
}

/// [`vertex_intensity`] of every vertex of `mesh` in `mask` (zero elsewhere),
/// with [`wide::shade`] 8 vertices at a time: the same bits.
pub(super) fn lit_in_batches(
    mesh: &Mesh,
    model: &wide::Model,
    mask: &Mask,
    sign: f32,
    view: &View,
) -> Vec<Rgb> {
    const PIECE: usize = 4096;
    // Zeroed on all cores (60 MB at 5M vertices, a serial stretch otherwise).
    let mut out: Vec<Rgb> = (0..mesh.positions.len())
        .into_par_iter()
        .with_min_len(PIECE)
        .map(|_| Rgb::ZERO)
        .collect();
    out.par_chunks_mut(PIECE)
        .enumerate()
        .for_each(|(c, piece)| {
            let mut points = wide::Points::default();
            let mut lanes = [0usize; wide::LANES];
            let mut len = 0;
            let flush = |points: &wide::Points, lanes: &[usize], piece: &mut [Rgb]| {
                let lit = wide::shade(model, points);
                for (i, &j) in lanes.iter().enumerate() {
                    piece[j] = Rgb::new(lit[0][i], lit[1][i], lit[2][i]);
                }
            };
            for j in 0..piece.len() {
                let i = c * PIECE + j;
                if !mask.contains(i) {
                    continue;
                }
                let position = mesh.positions[i];
                // As `vertex_sample` makes them for `vertex_intensity`.
                let (normal, to_viewer) = (sign * mesh.normals[i], view.to_viewer(position));
                for k in 0..3 {
                    points.p[k][len] = position[k];
                    points.n[k][len] = normal[k];
                    points.v[k][len] = to_viewer[k];
                }
                lanes[len] = j;
                len += 1;
                if len == wide::LANES {
                    flush(&points, &lanes, piece);
                    len = 0;
                }
            }
            flush(&points, &lanes[..len], piece);
        });
    out
}

/// Gouraud's intensity at vertex `i` of `mesh`, with the normal times
/// `sign` (−1 for back faces): what `light_vertices` computes for its table.
#[inline]
pub(super) fn vertex_intensity(
    mesh: &Mesh,
    material: &Material,
    i: usize,
    sign: f32,
    view: &View,
    lighting: &Lighting,
) -> Rgb {
    let (p, n) = (mesh.positions[i], mesh.normals[i]);
    let tint = vertex_tint(mesh, i, true);
    shade(
        &vertex_sample(view, p, sign * n, material, tint),
        lighting,
        &AlwaysVisible,
    )
}

/// The surface sample at a vertex or polygon anchor, seen from the eye.
#[inline]
pub(super) fn vertex_sample<'m>(
    view: &View,
    position: Vec3,
    normal: Vec3,
    material: &'m Material,
    tint: Tint,
) -> SurfaceSample<'m> {
    SurfaceSample {
        position,
        normal,
        to_viewer: view.to_viewer(position),
        material,
        tint,
    }
}

/// The vertex colour where flat and Gouraud shading evaluate the model:
/// vertex `i`'s own (Gouraud), or the mean of triangle `i`'s three (flat).
#[inline]
pub(super) fn vertex_tint(mesh: &Mesh, i: usize, per_vertex: bool) -> Tint {
    if mesh.colors.is_empty() {
        Tint::NONE
    } else if per_vertex {
        Tint::color(mesh.colors[i])
    } else {
        let c = mesh.triangles[i].map(|v| mesh.colors[v as usize]);
        Tint::color((c[0] + c[1] + c[2]) / 3.0)
    }
}
