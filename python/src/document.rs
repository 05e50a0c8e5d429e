//! `Document`: a scene as its TOML document (what `Scene.to_toml()` gives),
//! the meshes a program added from numpy, and the scene the document builds.
//!
//! Every change goes through the scene file's own builder before it is kept,
//! so an assignment is refused with the message a scene file with that value
//! gets. A mesh file loaded on its own (`Scene.load("dragon.ply")`) is kept as
//! the file plus its image and render settings, and framed as `illume render
//! dragon.ply` frames it.

use crate::errors::Raise;
use crate::render::{self, RenderResult};
use illume::io::{self, FileError, MeshArrays, MeshFile, MeshPart};
use illume::scene::{Overrides, Turntable};
use illume::{Choice, Scene, Warnings};
use numpy::{PyArray2, PyReadonlyArray2, ToPyArray};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use toml::{Table, Value};

/// What the document is built from.
#[derive(Clone)]
enum Source {
    /// A scene file's document; relative paths start at `dir` (none: only
    /// the embedded meshes, as in the default scene).
    Toml { doc: Table, dir: Option<PathBuf> },
    /// A mesh or glTF file on its own, its contents read once; `settings`
    /// holds the `[image]` and `[render]` keys set on it.
    MeshFile {
        path: PathBuf,
        file: Arc<MeshFile>,
        settings: Table,
        /// The last framed scene, by the settings and the render's overrides
        /// it was framed for (a render at the same size and settings reuses it).
        framed: Arc<Mutex<Option<Framed>>>,
    },
}

/// A mesh file's scene framed for these settings and overrides.
type Framed = (Table, Overrides, Arc<Scene>);

/// A scene for the Python package (`illume.Scene` wraps it).
#[pyclass(module = "illume._illume", frozen)]
pub struct Document {
    inner: Mutex<Inner>,
}

#[derive(Clone)]
struct Inner {
    source: Source,
    /// How the scene is named in messages.
    name: PathBuf,
    /// Meshes added from arrays, named `memory:N` in the document.
    meshes: Vec<Arc<MeshArrays>>,
    /// Those meshes built, by (index, crease angle's bits).
    built: Arc<Mutex<HashMap<(usize, u32), MeshPart>>>,
    /// Mesh files the document names, read once.
    cache: Arc<io::MeshCache>,
    /// The scene the source builds (without a render's overrides).
    scene: Arc<Scene>,
}

impl Inner {
    fn new(
        source: Source,
        name: PathBuf,
        meshes: Vec<Arc<MeshArrays>>,
    ) -> Result<Inner, FileError> {
        let mut inner = Inner {
            source,
            name,
            meshes,
            built: Arc::default(),
            cache: Arc::default(),
            scene: Arc::new(placeholder()),
        };
        inner.scene = Arc::new(inner.build(&Overrides::default())?);
        Ok(inner)
    }

    /// The scene of the source, with `overrides` applied (a mesh file is
    /// framed after them, for the final image size).
    fn build(&self, overrides: &Overrides) -> Result<Scene, FileError> {
        match &self.source {
            Source::Toml { doc, dir } => {
                let text = toml::to_string(doc).map_err(|e| {
                    FileError::new(&self.name, None, format!("cannot write the scene: {e}"), "")
                })?;
                let mut scene = self.parse(&text, dir.as_deref())?;
                overrides.apply(&mut scene);
                Ok(scene)
            }
            Source::MeshFile {
                path,
                file,
                settings,
                ..
            } => {
                let (mut o, background) = settings_overrides(settings, &self.name)?;
                merge(&mut o, overrides);
                let mut scene =
                    io::mesh_file_scene(MeshFile::clone(file), path, Turntable::STILL, &o);
                if let Some(bg) = background {
                    scene.image.background = bg;
                }
                Ok(scene)
            }
        }
    }

    /// [`Inner::build`] after a change to the table `changed`, reusing the
    /// previous scene's materials and objects (its meshes) when the change
    /// cannot alter them: a camera, light, image, render, ambient or depth-cue
    /// key, the scene's origin unchanged (and for the camera, no spheres,
    /// whose precision warning depends on the eye). The changed tables are
    /// checked by the same builder, on the document without its materials and
    /// objects, so the messages are the scene file's.
    fn rebuild(&self, previous: &Scene, changed: &str) -> Result<Scene, FileError> {
        let reusable = matches!(
            changed,
            "image" | "render" | "lights" | "ambient" | "depth_cue" | "camera"
        ) && !(changed == "camera"
            && previous
                .objects
                .iter()
                .any(|o| matches!(o.shape, illume::scene::Shape::Sphere { .. })));
        let Source::Toml { doc, dir } = &self.source else {
            return self.build(&Overrides::default());
        };
        if !reusable {
            return self.build(&Overrides::default());
        }
        let mut settings = doc.clone();
        settings.remove("materials");
        settings.remove("objects");
        let text = toml::to_string(&settings).map_err(|e| {
            FileError::new(&self.name, None, format!("cannot write the scene: {e}"), "")
        })?;
        let s = self.parse(&text, dir.as_deref())?;
        if s.origin != previous.origin {
            return self.build(&Overrides::default());
        }
        let mut warnings = previous.warnings.clone();
        for w in s.warnings {
            if !warnings.contains(&w) {
                warnings.push(w);
            }
        }
        Ok(Scene {
            image: s.image,
            camera: s.camera,
            render: s.render,
            ambient: s.ambient,
            depth_cue: s.depth_cue,
            lights: s.lights,
            materials: previous.materials.clone(),
            objects: previous.objects.clone(),
            warnings,
            origin: s.origin,
        })
    }

    fn parse(&self, text: &str, dir: Option<&Path>) -> Result<Scene, FileError> {
        let load = |path: &Path, crease: f32, materials: bool, warnings: &Warnings| {
            let name = path.to_string_lossy();
            match name.strip_prefix(io::MEMORY_MESH_PREFIX) {
                Some(index) => self.memory_mesh(index, crease).map(|part| vec![part]),
                None => self.cache.load(path, crease, materials, warnings),
            }
        };
        io::parse_program_scene(text, &self.name, dir, &load)
    }

    fn memory_mesh(&self, index: &str, crease: f32) -> Result<MeshPart, FileError> {
        let i: usize = index
            .parse()
            .ok()
            .filter(|&i| i < self.meshes.len())
            .ok_or_else(|| {
                FileError::new(
                    &self.name,
                    None,
                    format!(
                        "mesh 'memory:{index}' is not one of this scene's {} in-memory meshes",
                        self.meshes.len()
                    ),
                    "name meshes added with add_mesh: memory:0, memory:1, …",
                )
                .kind(io::ErrorKind::Undefined)
            })?;
        let mut built = self.built.lock().unwrap_or_else(|e| e.into_inner());
        let part = built
            .entry((i, crease.to_bits()))
            .or_insert_with(|| self.meshes[i].build(&format!("memory:{i}"), crease));
        Ok(part.clone())
    }
}

/// A scene that is never rendered, until the first build replaces it.
fn placeholder() -> Scene {
    io::parse_scene("", Path::new("<empty>"), None).expect("an empty scene file is valid")
}

/// The overrides a mesh file's `[image]` and `[render]` keys make, and the
/// background if they set one, checked as a scene file's keys are (so with
/// the scene file's messages).
fn settings_overrides(
    settings: &Table,
    name: &Path,
) -> Result<(Overrides, Option<illume::math::Rgb>), FileError> {
    let scene = settings_scene(settings, name)?;
    let mut o = Overrides::default();
    let has = |table: &str, key: &str| {
        settings
            .get(table)
            .and_then(Value::as_table)
            .is_some_and(|t| t.contains_key(key))
    };
    let (i, r) = (&scene.image, &scene.render);
    o.width = has("image", "width").then_some(i.width);
    o.height = has("image", "height").then_some(i.height);
    o.samples = has("image", "samples").then_some(i.samples);
    o.encoding = has("image", "encoding").then_some(i.encoding);
    o.backend = has("render", "backend").then_some(r.backend);
    o.shading = has("render", "shading").then_some(r.shading);
    o.specular = has("render", "specular").then_some(r.specular);
    o.cull_backfaces = has("render", "cull_backfaces").then_some(r.cull_backfaces);
    o.shadows = has("render", "shadows").then_some(r.shadows);
    o.max_depth = has("render", "max_depth").then_some(r.max_depth);
    if let Some(terms) = settings
        .get("render")
        .and_then(|r| r.get("terms"))
        .and_then(Value::as_table)
    {
        let t = &r.terms;
        let term = |key: &str, v: bool| terms.contains_key(key).then_some(v);
        o.terms.ambient = term("ambient", t.ambient);
        o.terms.diffuse = term("diffuse", t.diffuse);
        o.terms.specular = term("specular", t.specular);
        o.terms.attenuation = term("attenuation", t.attenuation);
        o.terms.depth_cue = term("depth_cue", t.depth_cue);
        o.terms.mirror = term("mirror", t.mirror);
        o.terms.emission = term("emission", t.emission);
    }
    let background = has("image", "background").then_some(scene.image.background);
    Ok((o, background))
}

/// The settings as a scene file of their own, checked by its builder.
fn settings_scene(settings: &Table, name: &Path) -> Result<Scene, FileError> {
    for key in settings.keys() {
        if key != "image" && key != "render" {
            return Err(FileError::new(
                name,
                None,
                format!("a mesh file's scene has no [{key}] to set"),
                "set [image] and [render] keys, or write a scene file that names the mesh \
                 (mesh = \"…\") to change its camera, lights and materials",
            )
            .kind(io::ErrorKind::Unsupported));
        }
    }
    let text = toml::to_string(settings).unwrap_or_default();
    io::parse_scene(&text, name, None)
}

/// `later`'s settings over `o`'s.
fn merge(o: &mut Overrides, later: &Overrides) {
    macro_rules! pick {
        ($($f:ident),*) => { $( if later.$f.is_some() { o.$f = later.$f; } )* };
    }
    pick!(
        width,
        height,
        samples,
        encoding,
        backend,
        shading,
        specular,
        cull_backfaces,
        shadows,
        max_depth
    );
    macro_rules! pick_term {
        ($($f:ident),*) => { $( if later.terms.$f.is_some() { o.terms.$f = later.terms.$f; } )* };
    }
    pick_term!(
        ambient,
        diffuse,
        specular,
        attenuation,
        depth_cue,
        mirror,
        emission
    );
    if let Some(aovs) = &later.aovs {
        o.aovs
            .get_or_insert_with(Vec::new)
            .extend(aovs.iter().copied());
    }
}

/// A key path as the user writes it: `materials.gold.ks`, `lights[0].position`.
fn dotted(path: &[PathKey]) -> String {
    let mut s = String::new();
    for k in path {
        match k {
            PathKey::Key(key) => {
                if !s.is_empty() {
                    s.push('.');
                }
                s.push_str(key);
            }
            PathKey::Index(i) => s.push_str(&format!("[{i}]")),
        }
    }
    s
}

#[derive(Clone, Debug, FromPyObject)]
pub enum PathKey {
    Index(usize),
    Key(String),
}

fn to_toml(value: &Bound<'_, PyAny>, path: &str) -> PyResult<Value> {
    if value.is_instance_of::<PyBool>() {
        return Ok(Value::Boolean(value.extract()?));
    }
    if value.is_instance_of::<PyInt>() {
        return Ok(Value::Integer(value.extract().map_err(|_| {
            Raise::input(format!("{path}: the integer {value} is out of range"), "")
        })?));
    }
    if value.is_instance_of::<PyFloat>() {
        return Ok(Value::Float(value.extract()?));
    }
    if value.is_instance_of::<PyString>() {
        return Ok(Value::String(value.extract()?));
    }
    if let Ok(d) = value.cast::<PyDict>() {
        let mut t = Table::new();
        for (k, v) in d.iter() {
            let key: String = k.extract().map_err(|_| {
                Raise::input(
                    format!("{path}: a table's keys must be strings, not {k}"),
                    "",
                )
            })?;
            let inner = format!("{path}.{key}");
            if !v.is_none() {
                t.insert(key, to_toml(&v, &inner)?);
            }
        }
        return Ok(Value::Table(t));
    }
    if value.cast::<PyList>().is_ok() || value.cast::<PyTuple>().is_ok() {
        let items: Vec<Bound<'_, PyAny>> = value.try_iter()?.collect::<PyResult<_>>()?;
        return Ok(Value::Array(
            items
                .iter()
                .enumerate()
                .map(|(i, v)| to_toml(v, &format!("{path}[{i}]")))
                .collect::<PyResult<_>>()?,
        ));
    }
    // numpy arrays and scalars, and other sequences.
    if let Ok(list) = value.call_method0("tolist")
        && !list.is(value)
    {
        return to_toml(&list, path);
    }
    Err(Raise::input(
        format!(
            "{path}: a {} cannot be a scene value",
            value.get_type().name()?
        ),
        "give a number, a string, a bool, a sequence of numbers or a dict",
    )
    .into())
}

fn to_python<'py>(py: Python<'py>, value: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match value {
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Integer(i) => i.into_pyobject(py)?.into_any(),
        Value::Float(f) => f.into_pyobject(py)?.into_any(),
        Value::Boolean(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Datetime(d) => d.to_string().into_pyobject(py)?.into_any(),
        Value::Array(a) => {
            let list = PyList::empty(py);
            for v in a {
                list.append(to_python(py, v)?)?;
            }
            list.into_any()
        }
        Value::Table(t) => {
            let d = PyDict::new(py);
            for (k, v) in t {
                d.set_item(k, to_python(py, v)?)?;
            }
            d.into_any()
        }
    })
}

/// The value at `path` in the document, if any.
fn lookup<'a>(doc: &'a Table, path: &[PathKey]) -> Option<&'a Value> {
    let (first, rest) = path.split_first()?;
    let PathKey::Key(k) = first else { return None };
    let mut v = doc.get(k)?;
    for key in rest {
        v = match key {
            PathKey::Key(k) => v.as_table()?.get(k)?,
            PathKey::Index(i) => v.as_array()?.get(*i)?,
        };
    }
    Some(v)
}

/// Sets (or with `None` removes) the value at `path`, making the tables on
/// the way; an array index must exist or be the array's length (appends).
fn assign(doc: &mut Table, path: &[PathKey], value: Option<Value>) -> Result<(), String> {
    let Some((PathKey::Key(first), rest)) = path.split_first() else {
        return Err("a key path starts with a table's name".into());
    };
    if rest.is_empty() {
        match value {
            Some(v) => doc.insert(first.clone(), v),
            None => doc.remove(first),
        };
        return Ok(());
    }
    let mut slot = doc
        .entry(first.clone())
        .or_insert_with(|| Value::Table(Table::new()));
    for (n, key) in rest.iter().enumerate() {
        let last = n + 1 == rest.len();
        match key {
            PathKey::Key(k) => {
                let table = slot
                    .as_table_mut()
                    .ok_or_else(|| format!("{} is not a table", dotted(&path[..=n])))?;
                if last {
                    match value {
                        Some(v) => table.insert(k.clone(), v),
                        None => table.remove(k),
                    };
                    return Ok(());
                }
                slot = table
                    .entry(k.clone())
                    .or_insert_with(|| Value::Table(Table::new()));
            }
            PathKey::Index(i) => {
                let array = slot
                    .as_array_mut()
                    .ok_or_else(|| format!("{} is not a list", dotted(&path[..=n])))?;
                if *i > array.len() {
                    return Err(format!(
                        "{} has {} entries, so there is no [{i}]",
                        dotted(&path[..=n]),
                        array.len()
                    ));
                }
                if last {
                    match value {
                        Some(v) if *i == array.len() => array.push(v),
                        Some(v) => array[*i] = v,
                        None if *i < array.len() => {
                            array.remove(*i);
                        }
                        None => {}
                    }
                    return Ok(());
                }
                if *i == array.len() {
                    array.push(Value::Table(Table::new()));
                }
                slot = &mut array[*i];
            }
        }
    }
    Ok(())
}

fn array2<'py, T: numpy::Element + Copy, const N: usize>(
    a: Option<PyReadonlyArray2<'py, T>>,
    what: &str,
) -> PyResult<Vec<[T; N]>> {
    let Some(a) = a else { return Ok(Vec::new()) };
    let view = a.as_array();
    if view.ncols() != N {
        return Err(Raise::input(
            format!("{what} must have {N} columns, not {}", view.ncols()),
            format!("give an (N, {N}) array"),
        )
        .into());
    }
    Ok(view
        .rows()
        .into_iter()
        .map(|r| std::array::from_fn(|i| r[i]))
        .collect())
}

impl Document {
    fn with(inner: Inner) -> Document {
        Document {
            inner: Mutex::new(inner),
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Inner> {
        self.inner.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The scene as last built, and the document it came from.
    pub fn snapshot(&self) -> Inner2 {
        let inner = self.lock();
        Inner2(inner.clone())
    }

    /// Changes the source with `change`, keeps it only if the scene builds.
    fn change(
        &self,
        key: &str,
        change: impl FnOnce(&mut Inner) -> Result<(), String>,
    ) -> PyResult<()> {
        let mut next = self.lock().clone();
        change(&mut next).map_err(|m| Raise::input(m, "").key(key))?;
        let table = key.split(['.', '[']).next().unwrap_or("");
        let scene = next
            .rebuild(&next.scene, table)
            .map_err(|e| Raise::file(&e, false).key(key))?;
        next.scene = Arc::new(scene);
        *self.lock() = next;
        Ok(())
    }
}

/// A copy of a document's state, to render without holding its lock.
pub struct Inner2(Inner);

impl Inner2 {
    pub fn scene(&self) -> &Arc<Scene> {
        &self.0.scene
    }

    /// The scene with a render's overrides: the built scene itself when they
    /// change nothing a mesh file's framing depends on.
    pub fn with_overrides(&self, o: &Overrides) -> Result<Scene, FileError> {
        match &self.0.source {
            Source::Toml { .. } => {
                let mut scene = Scene::clone(&self.0.scene);
                o.apply(&mut scene);
                Ok(scene)
            }
            Source::MeshFile {
                settings, framed, ..
            } => {
                let mut last = framed.lock().unwrap_or_else(|e| e.into_inner());
                if let Some((s, seen, scene)) = last.as_ref()
                    && s == settings
                    && seen == o
                {
                    return Ok(Scene::clone(scene));
                }
                let scene = self.0.build(o)?;
                *last = Some((settings.clone(), o.clone(), Arc::new(scene.clone())));
                Ok(scene)
            }
        }
    }

    pub fn name(&self) -> &Path {
        &self.0.name
    }
}

#[pymethods]
impl Document {
    /// Reads a scene file (TOML), or a mesh or glTF file on its own (framed
    /// and lit as `illume render FILE` does).
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Document> {
        let inner = py
            .detach(|| -> Result<Inner, FileError> {
                if io::is_mesh_path(&path) {
                    let file = io::load_mesh_file(&path)?;
                    let source = Source::MeshFile {
                        path: path.clone(),
                        file: Arc::new(file),
                        settings: Table::new(),
                        framed: Arc::default(),
                    };
                    return Inner::new(source, path.clone(), Vec::new());
                }
                let text = io::read_text(&path)?;
                // Absolute, so that a later os.chdir does not move the meshes.
                let parent = path.parent().filter(|p| !p.as_os_str().is_empty());
                let parent = parent.unwrap_or(Path::new("."));
                let dir = std::path::absolute(parent).unwrap_or_else(|_| parent.to_path_buf());
                from_text(&text, &path, Some(dir))
            })
            .map_err(|e| Raise::file(&e, true))?;
        Ok(Document::with(inner))
    }

    /// A scene from TOML text; mesh and texture paths relative to `dir`
    /// (none: only the embedded teapot.obj).
    #[staticmethod]
    #[pyo3(signature = (text, name, dir=None))]
    fn from_toml(text: &str, name: PathBuf, dir: Option<PathBuf>) -> PyResult<Document> {
        let inner = from_text(text, &name, dir).map_err(|e| Raise::file(&e, true))?;
        Ok(Document::with(inner))
    }

    /// The embedded default scene.
    #[staticmethod]
    fn default() -> PyResult<Document> {
        Document::from_toml(
            io::DEFAULT_SCENE,
            PathBuf::from(io::DEFAULT_SCENE_NAME),
            None,
        )
    }

    /// The scene as TOML (a mesh file's scene: its settings, and the file as
    /// the one object).
    fn to_toml(&self) -> String {
        let inner = self.lock();
        match &inner.source {
            Source::Toml { doc, .. } => toml::to_string(doc).unwrap_or_default(),
            Source::MeshFile { path, settings, .. } => {
                let mut t = settings.clone();
                let mut object = Table::new();
                object.insert("mesh".into(), Value::String(path.display().to_string()));
                t.insert("objects".into(), Value::Array(vec![Value::Table(object)]));
                format!(
                    "# {} on its own is framed and lit automatically; this file names it with\n\
                     # the scene file's defaults instead\n{}",
                    path.display(),
                    toml::to_string(&t).unwrap_or_default()
                )
            }
        }
    }

    /// Whether the scene is a mesh file on its own.
    fn is_mesh_file(&self) -> bool {
        matches!(self.lock().source, Source::MeshFile { .. })
    }

    /// The value at a key path, or None where the document leaves it to the default.
    fn get<'py>(&self, py: Python<'py>, path: Vec<PathKey>) -> PyResult<Option<Bound<'py, PyAny>>> {
        let inner = self.lock();
        let doc = match &inner.source {
            Source::Toml { doc, .. } => doc,
            Source::MeshFile { settings, .. } => settings,
        };
        lookup(doc, &path).map(|v| to_python(py, v)).transpose()
    }

    /// How many entries the list at `path` has (lights, objects); 0 if none.
    fn len(&self, path: Vec<PathKey>) -> usize {
        let inner = self.lock();
        let doc = match &inner.source {
            Source::Toml { doc, .. } => doc,
            Source::MeshFile { settings, .. } => settings,
        };
        match lookup(doc, &path) {
            Some(Value::Array(a)) => a.len(),
            Some(Value::Table(t)) => t.len(),
            _ => 0,
        }
    }

    /// The keys of the table at `path` (materials' names).
    fn keys(&self, path: Vec<PathKey>) -> Vec<String> {
        let inner = self.lock();
        let doc = match &inner.source {
            Source::Toml { doc, .. } => doc,
            Source::MeshFile { settings, .. } => settings,
        };
        match lookup(doc, &path) {
            Some(Value::Table(t)) => t.keys().cloned().collect(),
            _ => Vec::new(),
        }
    }

    /// Sets the value at a key path (None removes it), checked as a scene
    /// file with that value is checked; refused, the scene is unchanged.
    #[pyo3(signature = (path, value))]
    fn set(&self, path: Vec<PathKey>, value: Option<Bound<'_, PyAny>>) -> PyResult<()> {
        let key = dotted(&path);
        let value = value
            .filter(|v| !v.is_none())
            .map(|v| to_toml(&v, &key))
            .transpose()?;
        self.change(&key, |inner| match &mut inner.source {
            Source::Toml { doc, .. } => assign(doc, &path, value),
            Source::MeshFile {
                settings,
                path: file,
                ..
            } => match path.first() {
                Some(PathKey::Key(t)) if t == "image" || t == "render" => {
                    assign(settings, &path, value)
                }
                _ => Err(format!(
                    "{} is a mesh file on its own, framed and lit automatically: only its \
                     [image] and [render] keys can be set; to change its camera, lights or \
                     materials, write a scene file that names it (mesh = \"{}\")",
                    file.display(),
                    file.display()
                )),
            },
        })
    }

    /// Replaces the whole document with a dict of the scene file's shape,
    /// checked as one scene file.
    fn replace(&self, value: Bound<'_, PyDict>) -> PyResult<()> {
        let Value::Table(table) = to_toml(value.as_any(), "scene")? else {
            unreachable!("a dict converts to a table")
        };
        self.change("scene", move |inner| match &mut inner.source {
            Source::Toml { doc, .. } => {
                *doc = table;
                Ok(())
            }
            Source::MeshFile { settings, .. } => {
                *settings = table;
                Ok(())
            }
        })
    }

    /// Adds a mesh from arrays as an object `{ mesh = "memory:N", … }` with
    /// the object keys `object` gives (material, transform, crease_angle, name).
    #[pyo3(signature = (vertices, faces, normals=None, uvs=None, colors=None, object=None))]
    fn add_mesh(
        &self,
        vertices: PyReadonlyArray2<'_, f64>,
        faces: PyReadonlyArray2<'_, u32>,
        normals: Option<PyReadonlyArray2<'_, f32>>,
        uvs: Option<PyReadonlyArray2<'_, f32>>,
        colors: Option<PyReadonlyArray2<'_, f32>>,
        object: Option<Bound<'_, PyDict>>,
    ) -> PyResult<usize> {
        let faces_view = faces.as_array();
        let corners = faces_view.ncols();
        let arrays = MeshArrays {
            positions: array2::<f64, 3>(Some(vertices), "vertices")?,
            corners,
            faces: faces_view.iter().copied().collect(),
            normals: array2::<f32, 3>(normals, "normals")?,
            uvs: array2::<f32, 2>(uvs, "uvs")?,
            colors: array2::<f32, 3>(colors, "colors")?,
        };
        arrays
            .check()
            .map_err(|m| Raise::input(m, "give finite vertices and faces that index them"))?;
        let mut table = match &object {
            Some(o) => match to_toml(o.as_any(), "object")? {
                Value::Table(t) => t,
                _ => Table::new(),
            },
            None => Table::new(),
        };
        let index = self.lock().meshes.len();
        table.insert(
            "mesh".into(),
            Value::String(format!("{}{index}", io::MEMORY_MESH_PREFIX)),
        );
        let arrays = Arc::new(arrays);
        self.change("objects", move |inner| {
            let Source::Toml { doc, .. } = &mut inner.source else {
                return Err("a mesh file's scene takes no further meshes; \
                     start from illume.Scene.from_dict({...}) or a scene file"
                    .into());
            };
            inner.meshes.push(arrays);
            let objects = doc
                .entry("objects")
                .or_insert_with(|| Value::Array(Vec::new()));
            objects
                .as_array_mut()
                .ok_or("objects is not a list")?
                .push(Value::Table(table));
            Ok(())
        })?;
        Ok(index)
    }

    /// The in-memory meshes' arrays, for pickling: per mesh (vertices,
    /// faces, normals, uvs, colors), absent ones None.
    #[allow(clippy::type_complexity)]
    fn mesh_arrays<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyTuple>>> {
        let inner = self.lock();
        inner
            .meshes
            .iter()
            .map(|m| {
                let rows = |v: &[[f32; 3]]| {
                    (!v.is_empty()).then(|| {
                        PyArray2::from_vec2(py, &v.iter().map(|r| r.to_vec()).collect::<Vec<_>>())
                    })
                };
                let positions = PyArray2::from_vec2(
                    py,
                    &m.positions.iter().map(|r| r.to_vec()).collect::<Vec<_>>(),
                )
                .map_err(|e| Raise::input(e.to_string(), ""))?;
                let faces = numpy::ndarray::Array2::from_shape_vec(
                    (m.faces.len() / m.corners, m.corners),
                    m.faces.clone(),
                )
                .map_err(|e| Raise::input(e.to_string(), ""))?
                .to_pyarray(py);
                let uvs = (!m.uvs.is_empty()).then(|| {
                    PyArray2::from_vec2(py, &m.uvs.iter().map(|r| r.to_vec()).collect::<Vec<_>>())
                });
                PyTuple::new(
                    py,
                    [
                        positions.into_any(),
                        faces.into_any(),
                        option_any(py, rows(&m.normals).transpose()?),
                        option_any(py, uvs.transpose()?),
                        option_any(py, rows(&m.colors).transpose()?),
                    ],
                )
            })
            .collect()
    }

    /// The folder relative paths start from, if any.
    fn dir(&self) -> Option<PathBuf> {
        match &self.lock().source {
            Source::Toml { dir, .. } => dir.clone(),
            Source::MeshFile { path, .. } => path.parent().map(Path::to_path_buf),
        }
    }

    /// How the scene is named in messages.
    fn name(&self) -> PathBuf {
        self.lock().name.clone()
    }

    /// Rebuilds a document from its TOML, name, folder and in-memory meshes
    /// (what pickling keeps).
    #[staticmethod]
    #[pyo3(signature = (text, name, dir, meshes))]
    #[allow(clippy::type_complexity)]
    fn restore(
        text: &str,
        name: PathBuf,
        dir: Option<PathBuf>,
        meshes: Vec<(
            PyReadonlyArray2<'_, f64>,
            PyReadonlyArray2<'_, u32>,
            Option<PyReadonlyArray2<'_, f32>>,
            Option<PyReadonlyArray2<'_, f32>>,
            Option<PyReadonlyArray2<'_, f32>>,
        )>,
    ) -> PyResult<Document> {
        let mut arrays = Vec::with_capacity(meshes.len());
        for (v, f, n, t, c) in meshes {
            let corners = f.as_array().ncols();
            arrays.push(Arc::new(MeshArrays {
                positions: array2::<f64, 3>(Some(v), "vertices")?,
                corners,
                faces: f.as_array().iter().copied().collect(),
                normals: array2::<f32, 3>(n, "normals")?,
                uvs: array2::<f32, 2>(t, "uvs")?,
                colors: array2::<f32, 3>(c, "colors")?,
            }));
        }
        let doc: Table = toml::from_str(text)
            .map_err(|e| Raise::input(format!("the pickled scene's TOML: {e}"), ""))?;
        let inner = Inner::new(Source::Toml { doc, dir }, name, arrays)
            .map_err(|e| Raise::file(&e, false))?;
        Ok(Document::with(inner))
    }

    /// A mesh file's scene, rebuilt from its path and settings (pickling).
    #[staticmethod]
    fn restore_mesh_file(py: Python<'_>, path: PathBuf, settings: &str) -> PyResult<Document> {
        let doc = Document::load(py, path)?;
        let settings: Table = toml::from_str(settings)
            .map_err(|e| Raise::input(format!("the pickled settings: {e}"), ""))?;
        doc.change("settings", |inner| {
            if let Source::MeshFile { settings: s, .. } = &mut inner.source {
                *s = settings;
            }
            Ok(())
        })?;
        Ok(doc)
    }

    /// A mesh file's `[image]` and `[render]` settings as TOML (pickling).
    fn settings_toml(&self) -> String {
        match &self.lock().source {
            Source::MeshFile { settings, .. } => toml::to_string(settings).unwrap_or_default(),
            Source::Toml { doc, .. } => toml::to_string(doc).unwrap_or_default(),
        }
    }

    /// The value the built scene uses for an `[image]`, `[render]` or
    /// `[camera]` key the document leaves to its default.
    fn effective<'py>(
        &self,
        py: Python<'py>,
        table: &str,
        key: &str,
    ) -> PyResult<Option<Bound<'py, PyAny>>> {
        let scene = self.lock().scene.clone();
        render::effective(py, &scene, table, key)
    }

    /// What the loaders repaired: (text, kind) per warning.
    fn warnings(&self) -> Vec<(String, String)> {
        self.lock()
            .scene
            .warnings
            .iter()
            .map(|w| (w.to_string(), w.kind.to_string()))
            .collect()
    }

    /// The number of triangles, spheres, planes and lights.
    fn counts(&self) -> (usize, usize, usize) {
        let inner = self.lock();
        (
            inner.scene.triangle_count(),
            inner.scene.objects.len(),
            inner.scene.lights.len(),
        )
    }

    /// Renders with overrides (a manifest line's keys, as JSON), the GIL
    /// released; `progress(done, total)` is called now and then; Ctrl-C
    /// stops the render (KeyboardInterrupt).
    #[pyo3(signature = (overrides, progress=None))]
    fn render(
        &self,
        py: Python<'_>,
        overrides: &str,
        progress: Option<Bound<'_, PyAny>>,
    ) -> PyResult<RenderResult> {
        render::render(py, self.snapshot(), overrides, progress)
    }

    /// Explains a pixel: the explain JSON, as text.
    fn explain(&self, py: Python<'_>, x: u32, y: u32, overrides: &str) -> PyResult<String> {
        render::explain(py, self.snapshot(), x, y, overrides)
    }

    /// The chart `illume plot KIND` draws, as plain data.
    #[pyo3(signature = (kind, overrides, row=None))]
    fn chart<'py>(
        &self,
        py: Python<'py>,
        kind: &str,
        overrides: &str,
        row: Option<u32>,
    ) -> PyResult<Bound<'py, PyDict>> {
        render::chart(py, self.snapshot(), kind, overrides, row)
    }
}

fn option_any<'py>(py: Python<'py>, a: Option<Bound<'py, PyArray2<f32>>>) -> Bound<'py, PyAny> {
    match a {
        Some(a) => a.into_any(),
        None => py.None().into_bound(py),
    }
}

fn from_text(text: &str, name: &Path, dir: Option<PathBuf>) -> Result<Inner, FileError> {
    // The file's own text is built first, so that its errors name its lines.
    let probe = Inner {
        source: Source::Toml {
            doc: Table::new(),
            dir: dir.clone(),
        },
        name: name.to_path_buf(),
        meshes: Vec::new(),
        built: Arc::default(),
        cache: Arc::default(),
        scene: Arc::new(placeholder()),
    };
    let scene = probe.parse(text, dir.as_deref())?;
    let doc: Table = toml::from_str(text)
        .map_err(|e| FileError::new(name, None, e.message().to_string(), "fix the TOML syntax"))?;
    Ok(Inner {
        source: Source::Toml { doc, dir },
        scene: Arc::new(scene),
        ..probe
    })
}

/// Every name a setting may take, by setting (for the Python stubs and checks).
pub fn choice_names<T: Choice>() -> Vec<&'static str> {
    T::ALL.iter().map(|c| c.name()).collect()
}
