//! Meshes that a program holds in memory (the Python package's
//! `Scene.add_mesh(vertices, faces, …)`), checked and built as the PLY reader
//! builds a file's vertices and faces, so that the same arrays drawn from
//! memory and from a file give the same image.
//!
//! A scene file names such a mesh `mesh = "memory:N"` ([`MEMORY_MESH_PREFIX`]):
//! a [`super::MeshLoader`] that holds the arrays answers for it, and every
//! other key of the object (material, transform, crease angle) is read as for
//! a mesh file.

use super::MeshPart;
use crate::math::Rgb;
use crate::scene::MeshBuilder;
use glam::{Vec2, Vec3};

/// How a scene file names a mesh held in memory: `memory:0`, `memory:1`, ….
/// The name is passed to the scene's [`super::MeshLoader`] as it is, never
/// looked up as a file.
pub const MEMORY_MESH_PREFIX: &str = "memory:";

/// A mesh's arrays as a program holds them: positions, and per vertex
/// optional normals, texture coordinates (OpenGL's convention, as OBJ, PLY
/// and trimesh store them: (0, 0) at the image's bottom-left) and linear
/// colours; faces as vertex indices, every face with the same corner count.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshArrays {
    /// Vertex positions, in f64 so that far coordinates keep their precision.
    pub positions: Vec<[f64; 3]>,
    /// Corners per face (3 for triangles; 4 or more are cut as a file's polygons are).
    pub corners: usize,
    /// `corners` vertex indices per face, counter-clockwise seen from the front.
    pub faces: Vec<u32>,
    /// One normal per vertex, or empty (then computed with the crease angle).
    pub normals: Vec<[f32; 3]>,
    /// One (u, v) per vertex, or empty.
    pub uvs: Vec<[f32; 2]>,
    /// One linear RGB colour per vertex, each channel ≥ 0, or empty.
    pub colors: Vec<[f32; 3]>,
}

impl MeshArrays {
    /// Refuses what no renderer could draw, saying which value and why:
    /// no faces, an index past the vertices, a non-finite position that a
    /// face uses, arrays of the wrong length, a negative or non-finite colour.
    pub fn check(&self) -> Result<(), String> {
        let n = self.positions.len();
        if self.corners < 3 {
            return Err(format!(
                "faces must have 3 or more corners each, not {}",
                self.corners
            ));
        }
        if self.faces.is_empty() {
            return Err("the mesh has no faces".into());
        }
        for (what, len) in [
            ("normals", self.normals.len()),
            ("uvs", self.uvs.len()),
            ("colors", self.colors.len()),
        ] {
            if len != 0 && len != n {
                return Err(format!(
                    "{what} has {len} rows but the mesh has {n} vertices: give one per vertex"
                ));
            }
        }
        if let Some((i, &v)) = self
            .faces
            .iter()
            .enumerate()
            .find(|&(_, &v)| v as usize >= n)
        {
            return Err(format!(
                "face {} uses vertex {v}, but the mesh has {n} vertices (0 to {})",
                i / self.corners,
                n.saturating_sub(1)
            ));
        }
        if let Some(i) = self
            .faces
            .iter()
            .find(|&&v| !self.positions[v as usize].iter().all(|c| c.is_finite()))
        {
            return Err(format!(
                "vertex {i} has a position that is not finite, and a face uses it"
            ));
        }
        if let Some(i) = self
            .colors
            .iter()
            .position(|c| !c.iter().all(|&x| x.is_finite() && x >= 0.0))
        {
            return Err(format!(
                "vertex {i}'s colour {:?} is negative or not finite",
                self.colors[i]
            ));
        }
        Ok(())
    }

    /// The mesh, built as the PLY reader builds a file of the same vertices
    /// and faces (normals from the crease angle where none are given; the
    /// first vertex is the mesh's origin when it lies far from (0, 0, 0)).
    /// The arrays must pass [`MeshArrays::check`].
    pub fn build(&self, name: &str, crease_angle_degrees: f32) -> MeshPart {
        let origin = self
            .positions
            .first()
            .and_then(|&p| crate::math::far_point(p));
        let mut b = MeshBuilder::new();
        b.positions = self
            .positions
            .iter()
            .map(|&p| crate::math::relative_to(p, origin))
            .collect();
        b.normals = self.normals.iter().map(|&n| Vec3::from(n)).collect();
        b.uvs = self
            .uvs
            .iter()
            .map(|&[u, v]| {
                let uv = Vec2::new(u, 1.0 - v);
                if uv.is_finite() { uv } else { Vec2::ZERO }
            })
            .collect();
        b.colors = self.colors.iter().map(|&c| Rgb::from(c)).collect();
        let (with_normals, with_uvs) = (!self.normals.is_empty(), !self.uvs.is_empty());
        for face in self.faces.chunks_exact(self.corners) {
            b.add_textured_polygon(
                face.iter()
                    .map(|&i| (i, with_normals.then_some(i), with_uvs.then_some(i))),
                0,
            );
        }
        MeshPart {
            name: name.to_string(),
            mesh: b.build(crease_angle_degrees).0,
            material: None,
            origin: origin.map_or(glam::DVec3::ZERO, glam::DVec3::from),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quad() -> MeshArrays {
        MeshArrays {
            positions: vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [1.0, 1.0, 0.0],
                [0.0, 1.0, 0.0],
            ],
            corners: 3,
            faces: vec![0, 1, 2, 0, 2, 3],
            ..Default::default()
        }
    }

    #[test]
    fn arrays_build_the_mesh_a_ply_file_of_them_gives() {
        let arrays = quad();
        arrays.check().unwrap();
        let part = arrays.build("quad", 60.0);
        let ply = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n\
                   property float z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n\
                   0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n";
        let dir = std::env::temp_dir().join(format!("illume-memory-mesh-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("quad.ply");
        std::fs::write(&path, ply).unwrap();
        let parts = crate::io::load_mesh(&path, 60.0, true, &crate::Warnings::new()).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        assert_eq!(parts[0].mesh.positions, part.mesh.positions);
        assert_eq!(parts[0].mesh.normals, part.mesh.normals);
        assert_eq!(parts[0].mesh.triangles, part.mesh.triangles);
        assert_eq!(part.mesh.normals[0], Vec3::Z);
    }

    #[test]
    fn check_refuses_what_cannot_be_drawn() {
        let mut bad = quad();
        bad.faces[4] = 9;
        assert!(bad.check().unwrap_err().contains("face 1 uses vertex 9"));
        let mut bad = quad();
        bad.positions[2][0] = f64::NAN;
        assert!(bad.check().unwrap_err().contains("vertex 2"));
        let mut bad = quad();
        bad.normals = vec![[0.0, 0.0, 1.0]; 3];
        assert!(bad.check().unwrap_err().contains("normals has 3 rows"));
        let mut bad = quad();
        bad.colors = vec![[0.5, -0.1, 0.0]; 4];
        assert!(bad.check().unwrap_err().contains("negative"));
        let mut bad = quad();
        bad.faces.clear();
        assert!(bad.check().unwrap_err().contains("no faces"));
    }
}
