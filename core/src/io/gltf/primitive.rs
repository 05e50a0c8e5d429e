//! A mesh's primitives as triangles in world space.
//!
//! Each primitive's attributes are read through [`Reader`] and checked
//! against the component types that glTF 2.0 and KHR_mesh_quantization allow
//! for their semantic. Morph targets are applied with the node's `weights`,
//! else the mesh's (the default pose; no animation is played). A skinned
//! mesh is drawn in the pose its joint nodes hold in the file — for a file
//! saved at rest, its bind pose — by linear blend skinning:
//!
//! ```text
//! p′ = Σ_k w_k · (J_{j_k} · IBM_{j_k}) · p   (w normalized to sum 1)
//! ```
//!
//! with J the joint node's world transform and IBM its inverse bind matrix;
//! the skinned mesh node's own transform is ignored, as the specification
//! requires (§3.7.3). Points and lines (modes 0–3) are left out with a
//! warning.

use super::super::{ErrorKind, FileError, MeshPart};
use super::accessor::{Component, Floats, Reader};
use super::json::{self, DRACO, Mesh, Primitive, invalid};
use super::material::UvTransform;
use super::{Loader, error};
use crate::math::Rgb;
use crate::scene::MeshBuilder;
use glam::{Mat3, Mat4, Vec2, Vec3};

/// The attributes illume reads, with the component types each may have.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Semantic {
    Position,
    Normal,
    TexCoord,
    Color,
    Joints,
    Weights,
    TargetPosition,
    TargetNormal,
}

/// Whether a component type is allowed for a semantic: by glTF 2.0 itself
/// (`Core`), only under KHR_mesh_quantization (`Quantized`), or not at all.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Allowed {
    Core,
    Quantized,
    No,
}

impl Semantic {
    fn allows(self, c: Component, normalized: bool) -> Allowed {
        use Allowed::*;
        use Component::*;
        match (self, c, normalized) {
            (_, F32, _) if self != Semantic::Joints => Core,
            (Semantic::Position | Semantic::TargetPosition, I8 | U8 | I16 | U16, _) => Quantized,
            (Semantic::Normal | Semantic::TargetNormal, I8 | I16, true) => Quantized,
            (Semantic::TexCoord, U8 | U16, true) => Core,
            (Semantic::TexCoord, I8 | I16, _) | (Semantic::TexCoord, U8 | U16, false) => Quantized,
            (Semantic::Color | Semantic::Weights, U8 | U16, true) => Core,
            (Semantic::Joints, U8 | U16, false) => Core,
            _ => No,
        }
    }
}

const MODE_NAMES: [&str; 4] = ["POINTS", "LINES", "LINE_LOOP", "LINE_STRIP"];

impl Loader<'_> {
    fn reader(&self) -> Reader<'_> {
        Reader {
            path: self.path,
            model: self.model,
            buffers: self.buffers,
        }
    }

    /// Accessor `index` for `semantic`, its shape among `shapes`, its
    /// component type allowed (KHR_mesh_quantization's types warn when the
    /// file does not list the extension).
    fn attribute(
        &self,
        index: usize,
        place: &str,
        semantic: Semantic,
        shapes: &[&str],
    ) -> Result<Floats, FileError> {
        let reader = self.reader();
        let (shape, component, normalized) = reader.kind(index, place)?;
        let what = format!(
            "{place} (accessors[{index}]) is {} of {}{}",
            shape.name,
            component.name(),
            if normalized { ", normalized" } else { "" }
        );
        if !shapes.contains(&shape.name) {
            return Err(invalid(
                self.path,
                format!("{what}; it must be {}", shapes.join(" or ")),
            ));
        }
        match semantic.allows(component, normalized) {
            Allowed::Core => {}
            Allowed::Quantized => {
                if !self.model.uses("KHR_mesh_quantization") {
                    self.warnings.warn(
                        self.path,
                        None,
                        "gltf-quantized-without-extension",
                        format!("{what}, which needs KHR_mesh_quantization, not in extensionsUsed"),
                        "read it as KHR_mesh_quantization defines",
                    );
                }
            }
            Allowed::No => {
                return Err(invalid(
                    self.path,
                    format!("{what}, a component type glTF does not allow for it"),
                ));
            }
        }
        reader.floats(index, place)
    }

    /// The vertices of `count` elements of `semantic`, as `N`-vectors.
    fn vectors<const N: usize>(
        &self,
        index: usize,
        place: &str,
        semantic: Semantic,
        shapes: &[&str],
        count: usize,
    ) -> Result<Vec<[f32; N]>, FileError> {
        let f = self.attribute(index, place, semantic, shapes)?;
        if f.count() != count {
            return Err(invalid(
                self.path,
                format!(
                    "{place} has {} elements, and the primitive's POSITION {count}",
                    f.count()
                ),
            ));
        }
        let n = f.shape.components;
        Ok(f.values
            .chunks_exact(n)
            .map(|c| {
                let mut v = [0.0; N];
                let k = N.min(n);
                v[..k].copy_from_slice(&c[..k]);
                if N == 4 && n == 3 {
                    v[3] = 1.0;
                }
                v
            })
            .collect())
    }

    /// Every triangle primitive of `meshes[mesh_index]` at `nodes[node]`.
    pub(super) fn mesh(
        &mut self,
        node: usize,
        mesh_index: usize,
        world: Mat4,
    ) -> Result<(), FileError> {
        let model = self.model;
        let mesh = model.meshes.get(mesh_index).ok_or_else(|| {
            invalid(
                self.path,
                format!("nodes[{node}].mesh refers to meshes[{mesh_index}], which does not exist"),
            )
        })?;
        let refs = model.nodes.get(node);
        let weights = refs
            .and_then(|r| r.weights.as_deref())
            .or(mesh.weights.as_deref())
            .unwrap_or(&[]);
        let skin = match refs.and_then(|r| r.skin) {
            Some(s) => Some(self.skin(node, s)?),
            None => None,
        };
        for (k, p) in mesh.primitives.iter().enumerate() {
            self.primitive(mesh_index, mesh, k, p, world, weights, skin.as_deref())?;
        }
        Ok(())
    }

    /// `J · IBM` for each joint of `skins[index]`.
    fn skin(&mut self, node: usize, index: usize) -> Result<Vec<Mat4>, FileError> {
        let model = self.model;
        let skin = model.skins.get(index).ok_or_else(|| {
            invalid(
                self.path,
                format!("nodes[{node}].skin refers to skins[{index}], which does not exist"),
            )
        })?;
        let ibm: Vec<Mat4> = match skin.inverse_bind_matrices {
            None => vec![Mat4::IDENTITY; skin.joints.len()],
            Some(a) => {
                let place = format!("skins[{index}].inverseBindMatrices");
                let f = self.reader().floats(a, &place)?;
                if f.shape.name != "MAT4" || f.count() < skin.joints.len() {
                    return Err(invalid(
                        self.path,
                        format!(
                            "{place} must be {} MAT4s; it is {} {}",
                            skin.joints.len(),
                            f.count(),
                            f.shape.name
                        ),
                    ));
                }
                f.values
                    .chunks_exact(16)
                    .map(Mat4::from_cols_slice)
                    .collect()
            }
        };
        let path = self.path;
        let worlds = self.worlds()?;
        skin.joints
            .iter()
            .zip(&ibm)
            .map(|(&j, &ibm)| {
                let joint = worlds.get(j).ok_or_else(|| {
                    invalid(
                        path,
                        format!("skins[{index}].joints names nodes[{j}], which does not exist"),
                    )
                })?;
                let m = *joint * ibm;
                if m.is_finite() {
                    Ok(m)
                } else {
                    Err(invalid(
                        path,
                        format!("skins[{index}]: joint nodes[{j}] has a non-finite transform"),
                    ))
                }
            })
            .collect()
    }

    /// Each vertex's skinning matrix, from JOINTS_n and WEIGHTS_n.
    fn skinning(
        &self,
        place: &str,
        p: &Primitive,
        joints: &[Mat4],
        count: usize,
        world: Mat4,
    ) -> Result<Vec<Mat4>, FileError> {
        let mut sum = vec![Mat4::ZERO; count];
        let mut total = vec![0.0f32; count];
        for set in 0.. {
            let (Some(&j), Some(&w)) = (
                p.attributes.get(&format!("JOINTS_{set}")),
                p.attributes.get(&format!("WEIGHTS_{set}")),
            ) else {
                break;
            };
            let jp = format!("{place}.attributes.JOINTS_{set}");
            let js: Vec<[f32; 4]> = self.vectors(j, &jp, Semantic::Joints, &["VEC4"], count)?;
            let wp = format!("{place}.attributes.WEIGHTS_{set}");
            let ws: Vec<[f32; 4]> = self.vectors(w, &wp, Semantic::Weights, &["VEC4"], count)?;
            for (v, (jv, wv)) in js.iter().zip(&ws).enumerate() {
                for (&joint, &weight) in jv.iter().zip(wv) {
                    if !weight.is_finite() || weight <= 0.0 {
                        continue;
                    }
                    let m = joints.get(joint as usize).ok_or_else(|| {
                        invalid(
                            self.path,
                            format!("{jp} names joint {joint} of a skin with {}", joints.len()),
                        )
                        .kind(ErrorKind::OutOfRange)
                    })?;
                    sum[v] += *m * weight;
                    total[v] += weight;
                }
            }
        }
        // Weights that do not sum to 1 are normalized, as three.js does; a
        // vertex with none stays where its node puts it.
        Ok(sum
            .into_iter()
            .zip(total)
            .map(|(m, t)| if t > 0.0 { m * (1.0 / t) } else { world })
            .collect())
    }

    /// Whether the primitive is drawn as triangles (modes 4 to 6): points and
    /// lines are left out with a warning; an undefined mode is refused.
    fn triangles_mode(&mut self, place: &str, p: &Primitive) -> Result<bool, FileError> {
        match p.mode {
            0..=3 => {
                self.warnings.warn(
                    self.path,
                    None,
                    "gltf-primitive-not-triangles",
                    format!(
                        "{place} is drawn as {} (mode {})",
                        MODE_NAMES[p.mode as usize], p.mode
                    ),
                    "left it out: illume draws triangles only",
                );
                return Ok(false);
            }
            4..=6 => {}
            other => {
                return Err(invalid(
                    self.path,
                    format!("{place} has mode {other}, which glTF 2.0 does not define"),
                ));
            }
        }
        Ok(true)
    }

    /// The texture coordinates of the set the base colour texture uses, with
    /// its KHR_texture_transform applied (a non-finite pair becomes (0, 0)).
    fn uvs(
        &mut self,
        place: &str,
        p: &Primitive,
        count: usize,
    ) -> Result<Option<Vec<Vec2>>, FileError> {
        let base = p.material.and_then(|m| self.base_texture(m));
        Ok(match &base {
            Some(b) => match p.attributes.get(&format!("TEXCOORD_{}", b.set)) {
                Some(&a) => {
                    let tp = format!("{place}.attributes.TEXCOORD_{}", b.set);
                    let t: Vec<[f32; 2]> =
                        self.vectors(a, &tp, Semantic::TexCoord, &["VEC2"], count)?;
                    let transform: Option<UvTransform> = b.transform;
                    Some(
                        t.into_iter()
                            .map(|uv| {
                                let uv = Vec2::from(uv);
                                let uv = if uv.is_finite() { uv } else { Vec2::ZERO };
                                transform.map_or(uv, |t| t.apply(uv))
                            })
                            .collect(),
                    )
                }
                None => None,
            },
            None => None,
        })
    }

    /// COLOR_0 as linear RGB (alpha dropped, negatives clamped to 0, a
    /// non-finite colour white).
    fn colors(
        &mut self,
        place: &str,
        p: &Primitive,
        count: usize,
    ) -> Result<Option<Vec<Rgb>>, FileError> {
        Ok(match p.attributes.get("COLOR_0") {
            Some(&a) => {
                let cp = format!("{place}.attributes.COLOR_0");
                let c: Vec<[f32; 4]> =
                    self.vectors(a, &cp, Semantic::Color, &["VEC3", "VEC4"], count)?;
                Some(
                    c.into_iter()
                        .map(|[r, g, b, _]| {
                            let v = Rgb::new(r, g, b);
                            if v.is_finite() {
                                v.max(Rgb::ZERO)
                            } else {
                                Rgb::ONE
                            }
                        })
                        .collect(),
                )
            }
            None => None,
        })
    }

    /// The vertices placed in the world by the node's transform or the skin's
    /// joints (normals by the inverse transpose), and whether each vertex's
    /// transform mirrors (one entry for a whole node).
    #[allow(clippy::too_many_arguments)]
    fn place_vertices(
        &mut self,
        place: &str,
        p: &Primitive,
        positions: &[Vec3],
        normals: Option<&[Vec3]>,
        world: Mat4,
        skin: Option<&[Mat4]>,
        count: usize,
    ) -> Result<(MeshBuilder, Vec<bool>), FileError> {
        let mut b = MeshBuilder::new();
        // Whether each vertex's transform mirrors (and so turns its triangles' winding).
        let mirrored: Vec<bool>;
        match skin {
            None => {
                let normal_matrix = Mat3::from_mat4(world).inverse().transpose();
                mirrored = vec![world.determinant() < 0.0];
                b.positions = positions
                    .iter()
                    .map(|&p| world.transform_point3(p))
                    .collect();
                if let Some(n) = &normals {
                    b.normals = n
                        .iter()
                        .map(|&v| (normal_matrix * v).try_normalize().unwrap_or(Vec3::Y))
                        .collect();
                }
            }
            Some(joints) => {
                let m = self.skinning(place, p, joints, count, world)?;
                mirrored = m.iter().map(|m| m.determinant() < 0.0).collect();
                b.positions = positions
                    .iter()
                    .zip(&m)
                    .map(|(&p, m)| m.transform_point3(p))
                    .collect();
                if let Some(n) = &normals {
                    b.normals = n
                        .iter()
                        .zip(&m)
                        .map(|(&v, m)| {
                            (Mat3::from_mat4(*m).inverse().transpose() * v)
                                .try_normalize()
                                .unwrap_or(Vec3::Y)
                        })
                        .collect();
                }
            }
        }
        Ok((b, mirrored))
    }

    #[allow(clippy::too_many_arguments)]
    fn primitive(
        &mut self,
        mesh_index: usize,
        mesh: &Mesh,
        k: usize,
        p: &Primitive,
        world: Mat4,
        weights: &[f32],
        skin: Option<&[Mat4]>,
    ) -> Result<(), FileError> {
        let place = format!("meshes[{mesh_index}].primitives[{k}]");
        if !self.triangles_mode(&place, p)? {
            return Ok(());
        }
        let Some(&position) = p.attributes.get("POSITION") else {
            self.warnings.warn(
                self.path,
                None,
                "gltf-primitive-without-positions",
                format!("{place} has no POSITION attribute"),
                "left it out, as the specification says",
            );
            return Ok(());
        };
        if p.extensions.contains_key(DRACO) && !self.reader().has_data(position) {
            return Err(FileError::new(
                self.path,
                None,
                format!(
                    "{place} is compressed with {DRACO}, which illume does not implement, and has \
                     no uncompressed fallback"
                ),
                json::fix_for(DRACO),
            )
            .kind(ErrorKind::Unsupported));
        }
        let pp = format!("{place}.attributes.POSITION");
        let positions = self.attribute(position, &pp, Semantic::Position, &["VEC3"])?;
        let count = positions.count();
        let mut positions: Vec<Vec3> = positions
            .values
            .chunks_exact(3)
            .map(Vec3::from_slice)
            .collect();
        let mut normals: Option<Vec<Vec3>> = match p.attributes.get("NORMAL") {
            None => None,
            Some(&a) => {
                let np = format!("{place}.attributes.NORMAL");
                let n: Vec<[f32; 3]> = self.vectors(a, &np, Semantic::Normal, &["VEC3"], count)?;
                Some(n.into_iter().map(Vec3::from).collect())
            }
        };
        self.morph(&place, p, weights, count, &mut positions, normals.as_mut())?;
        if let Some(n) = &normals
            && !n.iter().all(|v| v.is_finite() && v.length_squared() > 0.0)
        {
            self.warnings.warn(
                self.path,
                None,
                "gltf-normal-invalid",
                format!("{place}.attributes.NORMAL has a zero or non-finite normal"),
                "computed the primitive's normals from its faces",
            );
            normals = None;
        }
        let uvs = self.uvs(&place, p, count)?;
        let colors = self.colors(&place, p, count)?;
        let indices: Vec<u32> = match p.indices {
            None => (0..count as u32).collect(),
            Some(a) => {
                let i = self.reader().indices(a, &format!("{place}.indices"))?;
                if let Some(bad) = i.iter().find(|&&i| i as usize >= count) {
                    return Err(error(
                        self.path,
                        format!("{place} has index {bad}, past its {count} vertices"),
                        "re-export the mesh; every index must be below the vertex count",
                    )
                    .kind(ErrorKind::OutOfRange));
                }
                i
            }
        };
        let triangles = triangles(p.mode, &indices);
        if triangles.is_empty() {
            return Ok(());
        }
        if triangles
            .iter()
            .flatten()
            .any(|&i| !positions[i as usize].is_finite())
        {
            return Err(error(
                self.path,
                format!("{place} has a NaN or infinite position in a triangle"),
                "re-export the mesh",
            )
            .kind(ErrorKind::OutOfRange));
        }

        let (mut b, mirrored) = self.place_vertices(
            &place,
            p,
            &positions,
            normals.as_deref(),
            world,
            skin,
            count,
        )?;
        if let Some(bad) = triangles
            .iter()
            .flatten()
            .find(|&&i| !b.positions[i as usize].is_finite())
        {
            return Err(error(
                self.path,
                format!("{place}: vertex {bad} has a non-finite position once transformed"),
                "check the node and skin transforms",
            )
            .kind(ErrorKind::OutOfRange));
        }
        for &p in &b.positions {
            self.bounds = self.bounds.grow(p);
        }
        let with_normals = normals.is_some();
        let with_uvs = uvs.is_some();
        b.uvs = uvs.unwrap_or_default();
        b.colors = colors.unwrap_or_default();
        for [a, c1, c2] in triangles {
            let flip = mirrored
                .get(a as usize)
                .or(mirrored.first())
                .copied()
                .unwrap_or(false);
            let [a, c1, c2] = if flip { [a, c2, c1] } else { [a, c1, c2] };
            b.add_textured_polygon(
                [a, c1, c2].map(|i| (i, with_normals.then_some(i), with_uvs.then_some(i))),
                0,
            );
        }
        let (built, _) = b.build(self.crease);
        let material = match p.material {
            Some(m) => self.material(m)?,
            None => None,
        };
        let name = match (&mesh.name, mesh.primitives.len()) {
            (Some(n), 1) => n.clone(),
            (Some(n), _) => format!("{n} #{k}"),
            (None, _) => format!("mesh {mesh_index} primitive {k}"),
        };
        self.out.parts.push(MeshPart {
            name,
            mesh: built,
            material,
            origin: glam::DVec3::ZERO,
        });
        Ok(())
    }

    /// Adds each morph target's displacements, times its weight, to the
    /// positions and normals (a weight of 0 reads nothing).
    fn morph(
        &self,
        place: &str,
        p: &Primitive,
        weights: &[f32],
        count: usize,
        positions: &mut [Vec3],
        mut normals: Option<&mut Vec<Vec3>>,
    ) -> Result<(), FileError> {
        for (t, target) in p.targets.iter().enumerate() {
            let w = weights.get(t).copied().unwrap_or(0.0);
            if w == 0.0 || !w.is_finite() {
                continue;
            }
            if let Some(&a) = target.get("POSITION") {
                let tp = format!("{place}.targets[{t}].POSITION");
                let d: Vec<[f32; 3]> =
                    self.vectors(a, &tp, Semantic::TargetPosition, &["VEC3"], count)?;
                for (p, d) in positions.iter_mut().zip(d) {
                    *p += w * Vec3::from(d);
                }
            }
            if let (Some(&a), Some(n)) = (target.get("NORMAL"), normals.as_deref_mut()) {
                let tp = format!("{place}.targets[{t}].NORMAL");
                let d: Vec<[f32; 3]> =
                    self.vectors(a, &tp, Semantic::TargetNormal, &["VEC3"], count)?;
                for (n, d) in n.iter_mut().zip(d) {
                    *n += w * Vec3::from(d);
                }
            }
        }
        Ok(())
    }
}

/// Vertex-index triples of a triangle list (mode 4), strip (5) or fan (6),
/// counter-clockwise as glTF defines them.
fn triangles(mode: u32, indices: &[u32]) -> Vec<[u32; 3]> {
    match mode {
        5 => (0..indices.len().saturating_sub(2))
            .map(|i| {
                // glTF: {v_i, v_(i + 1 + i%2), v_(i + 2 − i%2)}.
                let odd = i % 2;
                [indices[i], indices[i + 1 + odd], indices[i + 2 - odd]]
            })
            .collect(),
        6 => (1..indices.len().saturating_sub(1))
            .map(|i| [indices[i], indices[i + 1], indices[0]])
            .collect(),
        _ => indices
            .chunks_exact(3)
            .map(|t| [t[0], t[1], t[2]])
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strips_and_fans_become_counter_clockwise_triangles() {
        let i = [0, 1, 2, 3, 4];
        assert_eq!(triangles(5, &i), vec![[0, 1, 2], [1, 3, 2], [2, 3, 4]]);
        assert_eq!(triangles(6, &i), vec![[1, 2, 0], [2, 3, 0], [3, 4, 0]]);
        assert_eq!(
            triangles(4, &[0, 1, 2, 3, 4, 5, 6]),
            vec![[0, 1, 2], [3, 4, 5]]
        );
        assert!(triangles(5, &[0, 1]).is_empty());
    }

    #[test]
    fn the_component_types_of_each_semantic() {
        use Component::*;
        assert_eq!(Semantic::Position.allows(F32, false), Allowed::Core);
        assert_eq!(Semantic::Position.allows(I16, true), Allowed::Quantized);
        assert_eq!(Semantic::Position.allows(U8, false), Allowed::Quantized);
        assert_eq!(Semantic::Position.allows(U32, false), Allowed::No);
        assert_eq!(Semantic::Normal.allows(I8, true), Allowed::Quantized);
        assert_eq!(Semantic::Normal.allows(I8, false), Allowed::No);
        assert_eq!(Semantic::TexCoord.allows(U16, true), Allowed::Core);
        assert_eq!(Semantic::TexCoord.allows(U16, false), Allowed::Quantized);
        assert_eq!(Semantic::Joints.allows(F32, false), Allowed::No);
        assert_eq!(Semantic::Joints.allows(U16, false), Allowed::Core);
        assert_eq!(Semantic::Weights.allows(U8, true), Allowed::Core);
        assert_eq!(Semantic::Color.allows(I16, true), Allowed::No);
    }
}
