//! The stitcher: the parsed pieces, in order, resolved into meshes —
//! indices (relative ones too) made absolute, each corner made a vertex, each
//! polygon triangulated at once, a part per material — and the warnings and
//! errors of the whole file worded.

use super::*;

/// A part's triangles, as they are stitched.
#[derive(Default)]
pub(super) struct PartTriangles {
    pub(super) triangles: Vec<[u32; 3]>,
    /// Per triangle, the polygon it was cut from (numbered within the part);
    /// empty while every polygon is a triangle (triangle k is polygon k).
    pub(super) polygon: Vec<u32>,
    /// Per triangle, its smoothing group; empty while all are 0.
    pub(super) smoothing: Vec<u32>,
    pub(super) polygons: u32,
    pub(super) any_polygon: bool,
}

impl PartTriangles {
    pub(super) fn push(&mut self, t: [u32; 3], polygon: u32, smoothing: u32) {
        let k = self.triangles.len();
        self.triangles.push(t);
        if self.any_polygon {
            self.polygon.push(polygon);
        }
        if smoothing != 0 || !self.smoothing.is_empty() {
            self.smoothing.resize(k, 0); // the zeros not stored so far
            self.smoothing.push(smoothing);
        }
    }

    /// The first polygon that is not a triangle: from now on polygons are numbered.
    pub(super) fn start_polygons(&mut self) {
        if !self.any_polygon {
            self.any_polygon = true;
            self.polygon = (0..self.triangles.len() as u32).collect();
        }
    }

    pub(super) fn polygon(&self, k: usize) -> u32 {
        if self.any_polygon {
            self.polygon[k]
        } else {
            k as u32
        }
    }

    pub(super) fn smoothing(&self, k: usize) -> u32 {
        self.smoothing.get(k).copied().unwrap_or(0)
    }

    /// The mesh's triangles and polygon numbers (none if all are triangles).
    pub(super) fn into_mesh_arrays(self) -> (Vec<[u32; 3]>, Vec<u32>) {
        let polygons = if self.any_polygon {
            self.polygon
        } else {
            Vec::new()
        };
        (self.triangles, polygons)
    }
}

/// The state carried from piece to piece.
pub(super) struct Stitcher<'a> {
    /// Where what the file gets wrong and illume repairs is reported.
    pub(super) warnings: &'a Warnings,
    pub(super) path: &'a Path,
    pub(super) read_mtl: Option<&'a MtlReader<'a>>,
    /// Lines before the current piece.
    pub(super) line_base: usize,
    pub(super) positions: Vec<Vec3>,
    /// As long as `positions` once any vertex has a colour (`has_colors`).
    pub(super) colors: Vec<Rgb>,
    pub(super) has_colors: bool,
    pub(super) normals: Vec<Vec3>,
    pub(super) texcoords: Vec<Vec2>,
    /// Vertices: one per distinct (position, normal, texcoord) triple, chained per position.
    pub(super) head: Vec<u32>,
    pub(super) next: Vec<u32>,
    pub(super) vertex: Vec<[u32; 3]>,
    pub(super) materials: HashMap<String, Material>,
    pub(super) mtl_loaded: bool,
    /// Whether some position is not finite (then faces check theirs).
    pub(super) nonfinite: bool,
    pub(super) part_names: Vec<String>,
    pub(super) part_of: HashMap<String, usize>,
    pub(super) parts: Vec<PartTriangles>,
    pub(super) current_part: usize,
    pub(super) smoothing: u32,
    pub(super) has_smoothing_groups: bool,
    pub(super) faces: usize,
    pub(super) scratch: crate::scene::TriangulationScratch,
    pub(super) local: Vec<[u32; 3]>,
    pub(super) points: Vec<Vec3>,
    pub(super) ids: Vec<u32>,
    /// Where the positions are read relative to ([`far_origin`]), if anywhere.
    pub(super) origin: Option<[f64; 3]>,
}

impl<'a> Stitcher<'a> {
    pub(super) fn new(
        path: &'a Path,
        read_mtl: Option<&'a MtlReader<'a>>,
        warnings: &'a Warnings,
    ) -> Self {
        Stitcher {
            path,
            read_mtl,
            warnings,
            line_base: 0,
            positions: Vec::new(),
            colors: Vec::new(),
            has_colors: false,
            normals: Vec::new(),
            texcoords: Vec::new(),
            head: Vec::new(),
            next: Vec::new(),
            vertex: Vec::new(),
            materials: HashMap::new(),
            mtl_loaded: false,
            nonfinite: false,
            part_names: vec![String::new()],
            part_of: HashMap::from([(String::new(), 0)]),
            parts: vec![PartTriangles::default()],
            current_part: 0,
            smoothing: 0,
            has_smoothing_groups: false,
            faces: 0,
            scratch: Default::default(),
            local: Vec::new(),
            points: Vec::new(),
            ids: Vec::new(),
            origin: None,
        }
    }

    pub(super) fn err(&self, line: usize, message: String, fix: &str) -> FileError {
        FileError::new(self.path, Some(line), message, fix)
    }

    /// Parses a block (whole lines) in parallel and stitches its pieces in order.
    pub(super) fn block(&mut self, block: &[u8]) -> Result<(), FileError> {
        self.pieces(&parse_block(block, Vec::new(), self.origin))
    }

    /// Stitches parsed pieces, in order.
    pub(super) fn pieces(&mut self, parsed: &[Piece]) -> Result<(), FileError> {
        for piece in parsed {
            self.piece(piece)?;
        }
        Ok(())
    }

    pub(super) fn piece(&mut self, p: &Piece) -> Result<(), FileError> {
        let (v0, vt0, vn0) = (
            self.positions.len(),
            self.texcoords.len(),
            self.normals.len(),
        );
        // Vertex data first: faces refer only to what came before them.
        if !p.colors.is_empty() && !self.has_colors {
            self.colors = vec![Rgb::ONE; v0];
            self.has_colors = true;
        }
        if self.has_colors {
            if p.colors.is_empty() {
                self.colors
                    .extend(std::iter::repeat_n(Rgb::ONE, p.positions.len()));
            } else {
                self.colors.extend_from_slice(&p.colors);
            }
        }
        self.positions.extend_from_slice(&p.positions);
        self.nonfinite |= p.nonfinite;
        for n in &p.notes {
            self.warnings.add(crate::io::Warning {
                path: self.path.to_path_buf(),
                line: Some(self.line_base + n.line as usize + 1),
                kind: n.kind,
                message: n.message.clone(),
                action: n.action.to_string(),
                more: n.more,
            });
        }
        self.normals.extend_from_slice(&p.normals);
        self.texcoords.extend_from_slice(&p.texcoords);
        self.head.resize(self.positions.len(), NONE);

        let mut events = p.events.iter().peekable();
        let mut corner = 0usize;
        for (f, face) in p.faces.iter().enumerate() {
            while let Some((_, line, e)) = events.next_if(|(at, _, _)| *at as usize <= f) {
                self.event(self.line_base + *line as usize + 1, e)?;
            }
            let line = self.line_base + face.line as usize + 1;
            // The first error of the piece lies after its last whole face.
            let end = face.corners_end as usize;
            self.face(
                &p.corners[corner..end],
                [
                    v0 + face.v as usize,
                    vt0 + face.vt as usize,
                    vn0 + face.vn as usize,
                ],
                line,
            )?;
            corner = end;
        }
        for (_, line, e) in events {
            if let Some((error_line, _, _)) = &p.error
                && line > error_line
            {
                break;
            }
            self.event(self.line_base + *line as usize + 1, e)?;
        }
        if let Some((line, message, fix)) = &p.error {
            return Err(self.err(self.line_base + *line as usize + 1, message.clone(), fix));
        }
        self.line_base += p.lines as usize;
        Ok(())
    }

    pub(super) fn event(&mut self, line: usize, e: &Event) -> Result<(), FileError> {
        match e {
            Event::Smoothing(group) => {
                self.has_smoothing_groups = true;
                self.smoothing = *group;
            }
            Event::Usemtl(name) => {
                let next = self.part_names.len();
                self.current_part = *self.part_of.entry(name.clone()).or_insert_with(|| {
                    self.part_names.push(name.clone());
                    self.parts.push(PartTriangles::default());
                    next
                });
                if self.mtl_loaded && !self.materials.contains_key(name) {
                    self.warnings.warn(
                        self.path,
                        Some(line),
                        "obj-undefined-material",
                        format!("material '{name}' is not defined in the mtllib files"),
                        "its faces get the default material",
                    );
                }
            }
            Event::Mtllib(whole) => {
                let Some(read_mtl) = self.read_mtl else {
                    return Ok(());
                };
                let dir = self.path.parent().unwrap_or(Path::new(""));
                for name in mtllib_names(whole, |n| dir.join(n).is_file()) {
                    match read_mtl(&dir.join(&name)) {
                        Ok(text) => {
                            parse_mtl(&text, &dir.join(&name), &mut self.materials, self.warnings)
                        }
                        Err(e) => self.warnings.warn(
                            self.path,
                            Some(line),
                            "obj-missing-mtl",
                            format!("mtllib '{name}': {}", e.message),
                            "its materials get the default material",
                        ),
                    }
                }
                self.mtl_loaded = true;
            }
        }
        Ok(())
    }

    /// Resolves one index written `raw` (0 = absent) against `len` earlier items.
    #[inline(always)]
    pub(super) fn resolve(
        &self,
        raw: i64,
        len: usize,
        what: &str,
        line: usize,
    ) -> Result<u32, FileError> {
        if raw == 0 {
            return Ok(NONE);
        }
        let resolved = if raw > 0 { raw - 1 } else { len as i64 + raw };
        if raw == i64::MIN || resolved < 0 || resolved >= len as i64 {
            return Err(self.out_of_range(raw, len, what, line));
        }
        Ok(resolved as u32)
    }

    /// Resolves a texture-coordinate or normal index as [`Self::resolve`]
    /// does; one that points nowhere (most often: the file has no `vt` or
    /// `vn` lines at all) is dropped with a warning, as tinyobjloader and
    /// Blender drop it, and the corner has none (normals are then computed).
    #[inline(always)]
    pub(super) fn resolve_attribute(
        &self,
        raw: i64,
        len: usize,
        what: &'static str,
        line: usize,
    ) -> u32 {
        match self.resolve(raw, len, what, line) {
            Ok(i) => i,
            Err(_) => self.dropped_attribute(raw, len, what, line),
        }
    }

    #[cold]
    #[inline(never)]
    pub(super) fn dropped_attribute(
        &self,
        raw: i64,
        len: usize,
        what: &'static str,
        line: usize,
    ) -> u32 {
        let (kind, statement, action) = match what {
            "normal" => (
                "obj-bad-normal-index",
                "vn",
                "the index is ignored and the normal computed",
            ),
            _ => (
                "obj-bad-texcoord-index",
                "vt",
                "the index is ignored (no texture coordinate there)",
            ),
        };
        let shown = if raw == i64::MIN { 0 } else { raw };
        let message = match len {
            0 => format!("{what} index {shown}, but the file has no '{statement}' lines before it"),
            _ => format!(
                "{what} index {shown} is out of range: {len} {} defined before this line",
                plural(len, what)
            ),
        };
        self.warnings
            .warn(self.path, Some(line), kind, message, action);
        NONE
    }

    /// The error for a face that uses a position that is not finite.
    #[cold]
    #[inline(never)]
    pub(super) fn nonfinite_vertex(&self, p: u32, line: usize) -> FileError {
        let v = self.positions[p as usize];
        self.err(
            line,
            format!(
                "the face uses vertex {} at ({}, {}, {}), which is not a finite point",
                p + 1,
                v.x,
                v.y,
                v.z
            ),
            "fix the vertex's coordinates, or remove the faces that use it",
        )
        .kind(ErrorKind::OutOfRange)
    }

    #[cold]
    #[inline(never)]
    pub(super) fn out_of_range(&self, raw: i64, len: usize, what: &str, line: usize) -> FileError {
        let shown = if raw == i64::MIN { 0 } else { raw };
        self.err(
            line,
            format!(
                "{what} index {shown} is out of range: {len} {} defined before this line",
                plural(len, what)
            ),
            "refer only to earlier vertices (1-based, or negative counting back)",
        )
    }

    /// One face: its corners become vertices, the polygon triangles.
    pub(super) fn face(
        &mut self,
        corners: &[[i64; 3]],
        before: [usize; 3],
        line: usize,
    ) -> Result<(), FileError> {
        self.ids.clear();
        for c in corners {
            let p = self.resolve(c[0], before[0], "vertex", line)?;
            if self.nonfinite && !self.positions[p as usize].is_finite() {
                return Err(self.nonfinite_vertex(p, line));
            }
            let t = self.resolve_attribute(c[1], before[1], "texture coordinate", line);
            let n = self.resolve_attribute(c[2], before[2], "normal", line);
            // The vertex for (p, n, t): follow p's chain.
            let mut v = self.head[p as usize];
            while v != NONE && self.vertex[v as usize] != [p, n, t] {
                v = self.next[v as usize];
            }
            if v == NONE {
                v = self.vertex.len() as u32;
                self.vertex.push([p, n, t]);
                self.next.push(self.head[p as usize]);
                self.head[p as usize] = v;
            }
            self.ids.push(v);
        }
        self.faces += 1;
        let part = &mut self.parts[self.current_part];
        let polygon = part.polygons;
        part.polygons += 1;
        if self.ids.len() == 3 {
            part.push(
                [self.ids[0], self.ids[1], self.ids[2]],
                polygon,
                self.smoothing,
            );
            return Ok(());
        }
        part.start_polygons();
        self.points.clear();
        for &v in &self.ids {
            self.points
                .push(self.positions[self.vertex[v as usize][0] as usize]);
        }
        self.local.clear();
        triangulate_polygon(&self.points, &mut self.scratch, &mut self.local);
        for t in &self.local {
            part.push(t.map(|k| self.ids[k as usize]), polygon, self.smoothing);
        }
        Ok(())
    }

    /// The parts, one per material used, each a mesh of its own vertices.
    pub(super) fn finish(mut self, crease_angle_degrees: f32) -> Result<Vec<MeshPart>, FileError> {
        if self.faces == 0 {
            return Err(FileError::new(
                self.path,
                None,
                "the file has no faces",
                "export the mesh with faces ('f' lines)",
            ));
        }
        drop(std::mem::take(&mut self.head));
        drop(std::mem::take(&mut self.next));
        let mut out = Vec::new();
        let mut remap = vec![NONE; self.vertex.len()];
        let parts = std::mem::take(&mut self.parts);
        let one_part = parts.iter().filter(|p| !p.triangles.is_empty()).count() == 1;
        for (pid, part) in parts.into_iter().enumerate() {
            if part.triangles.is_empty() {
                continue;
            }
            let mesh = match one_part {
                true => self.mesh_as_read(part),
                false => Err(part),
            };
            let mesh =
                mesh.unwrap_or_else(|part| self.part_mesh(part, &mut remap, crease_angle_degrees));
            let name = &self.part_names[pid];
            out.push(MeshPart {
                name: if name.is_empty() {
                    "default".into()
                } else {
                    name.clone()
                },
                mesh,
                material: self.materials.get(name).cloned(),
                origin: self.origin.map_or(glam::DVec3::ZERO, glam::DVec3::from),
            });
        }
        Ok(out)
    }

    /// The mesh of a file of one part whose vertex k is position k with
    /// normal k (`f 1//1 2//2 3//3 …`, as many exporters write): the arrays as
    /// read are the mesh's, moved rather than gathered — the mesh of
    /// [`Self::part_mesh`] with its vertices in the file's order instead of
    /// the order of first use (so vertex k is the file's `v` number k + 1).
    /// The part back if the file is not so.
    pub(super) fn mesh_as_read(&mut self, mut part: PartTriangles) -> Result<Mesh, PartTriangles> {
        let n = self.positions.len();
        if self.vertex.len() != n || self.normals.len() != n {
            return Err(part);
        }
        // As many vertices as positions, each a position with the normal of
        // its number: every position is one vertex.
        let as_read = self.vertex.par_iter().all(|v| {
            let normal = self.normals[v[0] as usize];
            v[1] == v[0] && v[2] == NONE && normal.is_finite() && normal.length_squared() > 0.0
        });
        if !as_read {
            return Err(part);
        }
        let vertex = &self.vertex;
        part.triangles
            .par_iter_mut()
            .for_each(|t| *t = t.map(|v| vertex[v as usize][0]));
        let mut normals = std::mem::take(&mut self.normals);
        normals.par_iter_mut().for_each(|n| *n = n.normalize());
        let (triangles, polygons) = part.into_mesh_arrays();
        Ok(Mesh {
            positions: std::mem::take(&mut self.positions),
            normals,
            triangles,
            polygons,
            uvs: Vec::new(),
            colors: std::mem::take(&mut self.colors),
        })
    }

    pub(super) fn part_mesh(
        &self,
        mut part: PartTriangles,
        remap: &mut [u32],
        crease: f32,
    ) -> Mesh {
        // The part's vertices, in order of first use.
        let mut used: Vec<u32> = Vec::new();
        for t in &mut part.triangles {
            for v in t.iter_mut() {
                if remap[*v as usize] == NONE {
                    remap[*v as usize] = used.len() as u32;
                    used.push(*v);
                }
                *v = remap[*v as usize];
            }
        }
        for &v in &used {
            remap[v as usize] = NONE;
        }
        // Plain slices: the closures below run on other threads.
        let (vertices, positions, normals, texcoords, colors) = (
            &self.vertex[..],
            &self.positions[..],
            &self.normals[..],
            &self.texcoords[..],
            &self.colors[..],
        );
        let vertex = |i: u32| vertices[i as usize];
        let with_normals = used.iter().all(|&v| {
            let n = vertex(v)[1];
            n != NONE && {
                let n = normals[n as usize];
                n.is_finite() && n.length_squared() > 0.0
            }
        });
        let with_uvs = used.iter().any(|&v| vertex(v)[2] != NONE);
        let uv = |v: [u32; 3]| {
            if v[2] == NONE {
                Vec2::ZERO
            } else {
                texcoords[v[2] as usize]
            }
        };
        if with_normals {
            // Every corner has its normal: the vertices are the mesh's.
            let positions: Vec<Vec3> = used
                .par_iter()
                .map(|&v| positions[vertex(v)[0] as usize])
                .collect();
            let normals = used
                .par_iter()
                .map(|&v| normals[vertex(v)[1] as usize].normalize())
                .collect();
            let uvs = if with_uvs {
                used.par_iter().map(|&v| uv(vertex(v))).collect()
            } else {
                Vec::new()
            };
            let colors = if colors.is_empty() {
                Vec::new()
            } else {
                used.par_iter()
                    .map(|&v| colors[vertex(v)[0] as usize])
                    .collect()
            };
            let (triangles, polygons) = part.into_mesh_arrays();
            return Mesh {
                positions,
                normals,
                triangles,
                polygons,
                uvs,
                colors,
            };
        }
        // Normals to compute: the builder, one corner per vertex of each triangle.
        let mut b = MeshBuilder::new();
        if self.has_smoothing_groups {
            b.honour_smoothing_groups();
        }
        b.positions = used
            .iter()
            .map(|&v| self.positions[vertex(v)[0] as usize])
            .collect();
        if !self.colors.is_empty() {
            b.colors = used
                .iter()
                .map(|&v| self.colors[vertex(v)[0] as usize])
                .collect();
        }
        b.normals = self.normals.clone();
        if with_uvs {
            b.uvs = used.iter().map(|&v| uv(vertex(v))).collect();
        }
        for (k, t) in part.triangles.iter().enumerate() {
            let corner = |i: u32| {
                let n = vertex(used[i as usize])[1];
                (i, (n != NONE).then_some(n), with_uvs.then_some(i))
            };
            b.add_triangle_of_polygon(t.map(corner), part.smoothing(k), part.polygon(k));
        }
        b.polygons_are_triangles(!part.any_polygon);
        b.build(crease).0
    }
}

/// "1 vertex is", "3 vertices are", "0 normals are".
pub(super) fn plural(n: usize, what: &str) -> String {
    match (n, what) {
        (1, _) => format!("1 {what} is"),
        (_, "vertex") => format!("{n} vertices are"),
        _ => format!("{n} {what}s are"),
    }
}
