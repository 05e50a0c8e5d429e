//! Rendering, explain, plots' data and the ambient fit for Python.
//!
//! A render runs on a thread of its own while the calling thread, the GIL
//! released, waits for it; every 50 ms it takes the GIL back to let Python
//! handle signals (Ctrl-C cancels the render through the core's
//! [`illume::Progress::cancelled`]) and to call the progress callback.

use crate::document::Inner2;
use crate::errors::Raise;
use illume::film::Encoding;
use illume::io::{self, ImageFormat};
use illume::scene::{Aov, Backend, Overrides, Projection, Shading, SpecularModel};
use illume::{Choice, Progress, RenderOutput, Scene};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// A render's progress, read by the waiting thread.
#[derive(Default)]
struct Watch {
    cancel: AtomicBool,
    total: AtomicU64,
    done: AtomicU64,
}

impl Progress for Watch {
    fn start(&self, total: u64) {
        self.total.store(total, Ordering::Relaxed);
    }
    fn advance(&self, done: u64) {
        self.done.fetch_add(done, Ordering::Relaxed);
    }
    fn cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }
}

/// Runs `work` on its own thread with the GIL released, handling signals
/// and calling `progress(done, total)` every 50 ms until it ends.
fn run<T: Send>(
    py: Python<'_>,
    progress: Option<&Bound<'_, PyAny>>,
    work: impl FnOnce(&Watch) -> T + Send,
) -> PyResult<T> {
    let watch = Watch::default();
    std::thread::scope(|s| {
        let handle = s.spawn(|| work(&watch));
        let mut reported = (u64::MAX, u64::MAX);
        loop {
            py.detach(|| {
                let until = Instant::now() + Duration::from_millis(50);
                while !handle.is_finished() && Instant::now() < until {
                    std::thread::sleep(Duration::from_millis(2));
                }
            });
            let stop = |e: PyErr| {
                watch.cancel.store(true, Ordering::Relaxed);
                // The render stops at its next tile; its result is dropped.
                py.detach(|| {
                    while !handle.is_finished() {
                        std::thread::sleep(Duration::from_millis(2));
                    }
                });
                e
            };
            // Read before the report, so that the last report after the
            // render ends has the final count.
            let finished = handle.is_finished();
            if let Some(cb) = progress {
                let now = (
                    watch.done.load(Ordering::Relaxed),
                    watch.total.load(Ordering::Relaxed),
                );
                if now != reported && now.1 > 0 {
                    reported = now;
                    if let Err(e) = cb.call1(now) {
                        return Err(stop(e));
                    }
                }
            }
            if finished {
                break;
            }
            if let Err(e) = py.check_signals() {
                return Err(stop(e));
            }
        }
        handle
            .join()
            .map_err(|_| pyo3::exceptions::PyRuntimeError::new_err("the render panicked"))
    })
}

fn overrides(json: &str) -> PyResult<Overrides> {
    let o: Overrides = serde_json::from_str(json).map_err(|e| {
        Raise::input(
            format!("bad render setting: {e}"),
            "use the keyword arguments of illume.render's documentation (a batch manifest's keys)",
        )
    })?;
    o.validate()
        .map_err(|m| Raise::input(m, "use a value in the range the message gives"))?;
    Ok(o)
}

/// The scene a render draws: the document's with the overrides, refused as
/// `illume render` refuses it (no objects, too big for memory).
fn scene_for(doc: &Inner2, o: &Overrides) -> PyResult<Arc<Scene>> {
    let scene = doc.with_overrides(o).map_err(|e| Raise::file(&e, false))?;
    if scene.objects.is_empty() {
        return Err(Raise::input(
            "the scene has no objects, so the image would be only the background",
            "add an object: scene.add_mesh(...), or an [[objects]] entry (a mesh, a sphere or a plane)",
        )
        .into());
    }
    scene
        .validate()
        .map_err(|e| Raise::input(e.to_string(), "").key(e.place.clone()))?;
    illume::memory::Estimate::of(&scene, None)
        .check(None)
        .map_err(|e| {
            Raise::resource(
                e.message,
                "render fewer pixels (width, height), fewer term images or a smaller mesh, \
                 or give the process more memory",
            )
        })?;
    Ok(Arc::new(scene))
}

pub fn render(
    py: Python<'_>,
    doc: Inner2,
    overrides_json: &str,
    progress: Option<Bound<'_, PyAny>>,
) -> PyResult<RenderResult> {
    let o = overrides(overrides_json)?;
    let scene = scene_for(&doc, &o)?;
    let s = Arc::clone(&scene);
    let started = Instant::now();
    let output = run(py, progress.as_ref(), move |watch| {
        illume::try_render(&s, watch)
    })?;
    let seconds = started.elapsed().as_secs_f64();
    match output {
        Ok(output) => Ok(RenderResult {
            output,
            scene,
            seconds,
        }),
        Err(illume::RenderError::Cancelled) => Err(pyo3::exceptions::PyKeyboardInterrupt::new_err(
            "the render was cancelled",
        )),
        Err(illume::RenderError::Scene(e)) => Err(Raise::input(e.to_string(), "").into()),
    }
}

pub fn explain(
    py: Python<'_>,
    doc: Inner2,
    x: u32,
    y: u32,
    overrides_json: &str,
) -> PyResult<String> {
    let o = overrides(overrides_json)?;
    let scene = scene_for(&doc, &o)?;
    let s = Arc::clone(&scene);
    let e = run(py, None, move |_| illume::explain(&s, x, y))?.map_err(|e| match e {
        illume::ExplainError::Outside { width, height, .. } => Raise::input(
            e.to_string(),
            format!(
                "give x from 0 to {} and y from 0 to {}",
                width - 1,
                height - 1
            ),
        ),
        other => Raise::input(other.to_string(), ""),
    })?;
    Ok(e.to_json(&scene).to_string())
}

/// `illume plot`'s chart as plain data: title, and per panel its title,
/// axes (label, min, max, log), guides, series (label, colour, width,
/// stroke, points) and notes.
pub fn chart<'py>(
    py: Python<'py>,
    doc: Inner2,
    kind: &str,
    overrides_json: &str,
    row: Option<u32>,
) -> PyResult<Bound<'py, PyDict>> {
    use illume::plot;
    let o = overrides(overrides_json)?;
    let scene = doc.with_overrides(&o).map_err(|e| Raise::file(&e, false))?;
    let name = doc.name().display().to_string();
    let chart = match kind {
        "attenuation" => plot::scene_attenuation_chart(&scene, &name),
        "depth-cue" => plot::depth_cue_chart(&scene, &name).map_err(|e| {
            Raise::input(
                e.to_string(),
                "add a depth cue: scene.depth_cue = {\"front\": …, \"back\": …}",
            )
        })?,
        "scanline" => {
            let height = scene.image.height;
            let row = row.unwrap_or(height / 2);
            if row >= height {
                return Err(Raise::input(
                    format!(
                        "row {row} is outside the image, whose rows are 0 to {}",
                        height - 1
                    ),
                    "give a row below the image height",
                )
                .into());
            }
            let scene = scene_for(&doc, &o)?;
            let s = Arc::clone(&scene);
            let output = run(py, None, move |watch| illume::try_render(&s, watch))?
                .map_err(|e| Raise::input(e.to_string(), ""))?;
            plot::scanline_chart(&output.film, row, &name)
                .map_err(|e| Raise::input(e.to_string(), ""))?
        }
        other => {
            return Err(Raise::input(
                format!("there is no plot '{other}'"),
                "plot attenuation, depth-cue or scanline",
            )
            .into());
        }
    };
    let d = PyDict::new(py);
    d.set_item("title", &chart.title)?;
    d.set_item("width", chart.width)?;
    d.set_item("height", chart.height)?;
    let panels = PyList::empty(py);
    for p in &chart.panels {
        let panel = PyDict::new(py);
        panel.set_item("title", &p.title)?;
        for (name, axis) in [("x", &p.x), ("y", &p.y)] {
            panel.set_item(name, (&axis.label, axis.min, axis.max, axis.log))?;
        }
        let guides: Vec<(bool, f64, &str)> = p
            .guides
            .iter()
            .map(|g| (g.vertical, g.value, g.label.as_str()))
            .collect();
        panel.set_item("guides", guides)?;
        let series = PyList::empty(py);
        for s in &p.series {
            let item = PyDict::new(py);
            item.set_item("label", &s.label)?;
            item.set_item("color", &s.color)?;
            item.set_item("width", s.width)?;
            item.set_item(
                "stroke",
                match s.stroke {
                    plot::Stroke::Solid => "solid",
                    plot::Stroke::Dashed => "dashed",
                    plot::Stroke::Dotted => "dotted",
                    plot::Stroke::Markers => "markers",
                },
            )?;
            item.set_item(
                "points",
                s.points.iter().map(|p| (p[0], p[1])).collect::<Vec<_>>(),
            )?;
            series.append(item)?;
        }
        panel.set_item("series", series)?;
        panel.set_item("notes", &p.notes)?;
        panels.append(panel)?;
    }
    d.set_item("panels", panels)?;
    Ok(d)
}

/// The shortest decimal that reads back as `v` (so 0.2f32 is 0.2, not 0.20000000298).
fn short(v: f32) -> f64 {
    format!("{v}").parse().unwrap_or(v as f64)
}

fn rgb(v: glam::Vec3) -> Vec<f64> {
    v.to_array().iter().map(|&c| short(c)).collect()
}

/// The built scene's value of an `[image]`, `[render]` or `[camera]` key.
pub fn effective<'py>(
    py: Python<'py>,
    scene: &Scene,
    table: &str,
    key: &str,
) -> PyResult<Option<Bound<'py, PyAny>>> {
    let (i, r, c) = (&scene.image, &scene.render, &scene.camera);
    let o = scene.origin;
    let value: Bound<'py, PyAny> = match (table, key) {
        ("image", "width") => i.width.into_pyobject(py)?.into_any(),
        ("image", "height") => i.height.into_pyobject(py)?.into_any(),
        ("image", "samples") => i.samples.into_pyobject(py)?.into_any(),
        ("image", "background") => rgb(i.background).into_pyobject(py)?.into_any(),
        ("image", "encoding") => encoding_name(i.encoding).into_pyobject(py)?.into_any(),
        ("render", "backend") => r.backend.name().into_pyobject(py)?.into_any(),
        ("render", "shading") => r.shading.name().into_pyobject(py)?.into_any(),
        ("render", "specular") => r.specular.name().into_pyobject(py)?.into_any(),
        ("render", "cull_backfaces") => r.cull_backfaces.into_pyobject(py)?.to_owned().into_any(),
        ("render", "shadows") => r.shadows.into_pyobject(py)?.to_owned().into_any(),
        ("render", "max_depth") => r.max_depth.into_pyobject(py)?.into_any(),
        ("render", "terms") => {
            let t = &r.terms;
            let d = PyDict::new(py);
            for (k, v) in [
                ("ambient", t.ambient),
                ("diffuse", t.diffuse),
                ("specular", t.specular),
                ("attenuation", t.attenuation),
                ("depth_cue", t.depth_cue),
                ("mirror", t.mirror),
                ("emission", t.emission),
            ] {
                d.set_item(k, v)?;
            }
            d.into_any()
        }
        ("camera", "eye") => (c.eye.as_dvec3() + o)
            .to_array()
            .into_pyobject(py)?
            .into_any(),
        ("camera", "target") => (c.target.as_dvec3() + o)
            .to_array()
            .into_pyobject(py)?
            .into_any(),
        ("camera", "up") => rgb(c.up).into_pyobject(py)?.into_any(),
        ("camera", "fov") => short(c.fov_y_degrees).into_pyobject(py)?.into_any(),
        ("camera", "near") => short(c.near).into_pyobject(py)?.into_any(),
        ("camera", "far") => short(c.far).into_pyobject(py)?.into_any(),
        ("camera", "projection") => match c.projection {
            Projection::Perspective => "perspective",
            Projection::Orthographic { .. } => "orthographic",
        }
        .into_pyobject(py)?
        .into_any(),
        ("camera", "view_height") => match c.projection {
            Projection::Orthographic { view_height } => {
                short(view_height).into_pyobject(py)?.into_any()
            }
            Projection::Perspective => return Ok(None),
        },
        _ => return Ok(None),
    };
    Ok(Some(value))
}

fn encoding_name(e: Encoding) -> &'static str {
    match e {
        Encoding::Linear => "linear",
        Encoding::Srgb => "srgb",
    }
}

fn encoding_of(name: Option<&str>, default: Encoding) -> PyResult<Encoding> {
    match name {
        None => Ok(default),
        Some("linear") => Ok(Encoding::Linear),
        Some("srgb") => Ok(Encoding::Srgb),
        Some(other) => Err(Raise::input(
            format!("there is no encoding '{other}'"),
            "use encoding=\"linear\" (0.5 → 128) or \"srgb\"",
        )
        .into()),
    }
}

/// A render's image, term images and counters (`illume.RenderResult` wraps it).
#[pyclass(module = "illume._illume", frozen)]
pub struct RenderResult {
    output: RenderOutput,
    scene: Arc<Scene>,
    seconds: f64,
}

impl RenderResult {
    fn film_array<'py>(
        py: Python<'py>,
        film: &illume::Film,
        channels: usize,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (w, h) = (film.width as usize, film.height as usize);
        let mut data = Vec::with_capacity(w * h * channels);
        for p in &film.pixels {
            for &c in &p.to_array()[..channels] {
                data.push(io::finite_for_file(c));
            }
        }
        let shape: Vec<usize> = if channels == 1 {
            vec![h, w]
        } else {
            vec![h, w, channels]
        };
        Ok(PyArray1::from_vec(py, data).reshape(shape)?.into_any())
    }
}

#[pymethods]
impl RenderResult {
    /// The image: (height, width, 3) float32, linear and unclamped — the
    /// numbers of the PFM `illume render -o out.pfm` writes.
    fn image<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        RenderResult::film_array(py, &self.output.film, 3)
    }

    /// The term images' names, in the order asked.
    fn term_names(&self) -> Vec<&'static str> {
        self.output.aovs.iter().map(|(a, _)| a.name()).collect()
    }

    /// One term image: (H, W, 3) float32, or (H, W) for depth, depth-cue and object-id.
    fn term<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        let (aov, film) = self
            .output
            .aovs
            .iter()
            .find(|(a, _)| a.name() == name)
            .ok_or_else(|| {
                Raise::input(
                    format!("the render has no term image '{name}'"),
                    format!("render with aovs=[\"{name}\"]"),
                )
            })?;
        RenderResult::film_array(py, film, aov.channels())
    }

    /// The 8-bit codes of the PNG: (H, W, 3) uint8, in the scene's encoding
    /// or the one named.
    #[pyo3(signature = (encoding=None))]
    fn to_uint8<'py>(
        &self,
        py: Python<'py>,
        encoding: Option<&str>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let e = encoding_of(encoding, self.scene.image.encoding)?;
        let film = &self.output.film;
        let bytes = film.to_rgb8(e);
        Ok(PyArray1::from_vec(py, bytes)
            .reshape(vec![film.height as usize, film.width as usize, 3])?
            .into_any())
    }

    /// The PNG file's bytes.
    #[pyo3(signature = (encoding=None))]
    fn png<'py>(&self, py: Python<'py>, encoding: Option<&str>) -> PyResult<Bound<'py, PyBytes>> {
        let e = encoding_of(encoding, self.scene.image.encoding)?;
        let bytes = io::png_bytes(&self.output.film, e)
            .map_err(|err| Raise::resource(format!("cannot encode the PNG: {err}"), ""))?;
        Ok(PyBytes::new(py, &bytes))
    }

    /// Writes the image (and its term images, `OUT.TERM.EXT` or EXR layers)
    /// as `illume render -o path` does: PNG, PFM or OpenEXR by extension or `format`.
    #[pyo3(signature = (path, format=None))]
    fn save(&self, py: Python<'_>, path: PathBuf, format: Option<&str>) -> PyResult<()> {
        let format = match format {
            Some(name) => ImageFormat::from_name(name).ok_or_else(|| {
                Raise::input(
                    format!("there is no image format '{name}'"),
                    "use png, pfm or exr",
                )
            })?,
            None => ImageFormat::from_path(&path).ok_or_else(|| {
                Raise::input(
                    format!("cannot tell the image format of '{}'", path.display()),
                    "name the file .png (8-bit), or .pfm or .exr (HDR floats), or give format=",
                )
            })?,
        };
        let aovs: Vec<Aov> = self.output.aovs.iter().map(|(a, _)| *a).collect();
        py.detach(|| {
            io::Outputs::create(&path, format)
                .and_then(|o| o.with_terms(&aovs))
                .and_then(|o| o.write(&self.output, &self.scene))
        })
        .map_err(|e| Raise::output(&e).into())
    }

    /// What the backend did, as `--stats` prints it.
    fn stats_text(&self) -> String {
        self.output.stats.to_string()
    }

    /// The counters as a dict: backend, seconds, pixels, samples, triangles.
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let s = &self.scene;
        d.set_item("backend", s.render.backend.name())?;
        d.set_item("shading", s.render.shading.name())?;
        d.set_item("seconds", self.seconds)?;
        d.set_item("width", s.image.width)?;
        d.set_item("height", s.image.height)?;
        d.set_item("samples", s.image.samples)?;
        d.set_item("triangles", s.triangle_count())?;
        d.set_item("objects", s.objects.len())?;
        d.set_item("lights", s.lights.len())?;
        d.set_item("text", self.output.stats.to_string())?;
        Ok(d)
    }

    /// The image's encoding for 8-bit output.
    fn encoding(&self) -> &'static str {
        encoding_name(self.scene.image.encoding)
    }
}

/// Fits I_a(x, y, z) to samples (rows x, y, z, r, g, b): (coefficients per
/// channel, rms per channel, max |error| per channel, count).
#[pyfunction]
#[allow(clippy::type_complexity)]
pub fn fit_ambient_samples(
    samples: Vec<[f64; 6]>,
    fit: &str,
) -> PyResult<(Vec<Vec<f64>>, Vec<f64>, Vec<f64>, usize)> {
    use illume::illumination::{AmbientSample, fit_ambient_field};
    let kind = fit_kind(fit)?;
    let samples: Vec<AmbientSample> = samples
        .iter()
        .enumerate()
        .map(|(i, s)| {
            if !s.iter().all(|v| v.is_finite()) || s[3..].iter().any(|&v| v < 0.0) {
                return Err(PyErr::from(Raise::input(
                    format!("sample {i} ({s:?}) is not finite or has a negative intensity"),
                    "give finite positions and intensities ≥ 0",
                )));
            }
            Ok(AmbientSample {
                position: glam::DVec3::new(s[0], s[1], s[2]).as_vec3(),
                intensity: glam::DVec3::new(s[3], s[4], s[5]).as_vec3(),
            })
        })
        .collect::<PyResult<_>>()?;
    let f = fit_ambient_field(&samples, kind).map_err(|e| Raise::input(e.to_string(), e.fix()))?;
    Ok(fit_parts(&f))
}

/// [`fit_ambient_samples`] of a CSV file (header x,y,z,r,g,b), as `illume fit-ambient` reads it.
#[pyfunction]
#[allow(clippy::type_complexity)]
pub fn fit_ambient_csv(
    path: PathBuf,
    fit: &str,
) -> PyResult<(Vec<Vec<f64>>, Vec<f64>, Vec<f64>, usize)> {
    let kind = fit_kind(fit)?;
    let f = io::fit_ambient_file(&path, kind).map_err(|e| Raise::file(&e, true))?;
    Ok(fit_parts(&f))
}

fn fit_kind(fit: &str) -> PyResult<illume::illumination::FitKind> {
    illume::illumination::FitKind::from_name(fit).ok_or_else(|| {
        Raise::input(
            format!("there is no fit '{fit}'"),
            "use fit=\"linear\" or \"quadratic\"",
        )
        .into()
    })
}

fn fit_parts(f: &illume::illumination::AmbientFit) -> (Vec<Vec<f64>>, Vec<f64>, Vec<f64>, usize) {
    let row = |c: &[f32]| c.iter().map(|&v| short(v)).collect::<Vec<f64>>();
    let channels: Vec<Vec<f64>> = match &f.field {
        illume::scene::AmbientField::Linear(c) => c.iter().map(|c| row(c)).collect(),
        illume::scene::AmbientField::Quadratic(c) => c.iter().map(|c| row(c)).collect(),
    };
    let r = &f.residual;
    (channels, rgb(r.rms), rgb(r.max_abs), r.samples)
}

/// Every named value of each setting: backend, shading, specular, format, aov, fit.
#[pyfunction]
pub fn choices<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
    use crate::document::choice_names;
    let d = PyDict::new(py);
    d.set_item("backend", choice_names::<Backend>())?;
    d.set_item("shading", choice_names::<Shading>())?;
    d.set_item("specular", choice_names::<SpecularModel>())?;
    d.set_item("format", choice_names::<ImageFormat>())?;
    d.set_item("fit", choice_names::<illume::illumination::FitKind>())?;
    d.set_item("aov", Aov::ALL.iter().map(|a| a.name()).collect::<Vec<_>>())?;
    Ok(d)
}

/// Which SIMD paths the renderer takes on this machine (`ILLUME_SIMD=scalar` turns them off).
#[pyfunction]
pub fn simd() -> (bool, bool, bool, bool) {
    use illume::simd;
    (simd::simd_allowed(), simd::avx2(), simd::avx(), simd::sse())
}
