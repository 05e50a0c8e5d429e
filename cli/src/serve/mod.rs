//! `illume serve`: a local web page to change a scene's parameters and watch
//! the image follow, explain a pixel, plot f_att(d) and s_o(z), and save the
//! edited scene and image.
//!
//! This module is thin on purpose. The page (`web/`, embedded) holds no model
//! of its own: it sends the values of its controls, and every request turns
//! them into the scene file's TOML ([`controls`]), parses that with the same
//! loader as `illume render` (all but the camera and the objects, which no
//! control edits and which come from the scene as loaded, [`Served::scene`]),
//! and calls the same functions the command line does ([`illume::render`],
//! [`illume::explain()`], [`illume::plot`]). So the saved TOML renders, with
//! `illume render`, exactly the image the page shows.
//!
//! # Guarantees
//!
//! - It reads only the scene file it was started with and the files that
//!   scene names; no request carries a path (the objects, and so the mesh
//!   paths, are not editable).
//! - One render runs at a time; a client's newer request supersedes its older
//!   one, requests without a client share one lane, and at most
//!   [`Limits::max_waiting`] requests wait at all: one more gets 429 (the
//!   `lanes` module). Bodies are limited to [`MAX_BODY_BYTES`], images to
//!   [`MAX_SERVE_SIZE`] pixels a side and [`MAX_SERVE_SAMPLES`] samples.
//! - Connections are capped, and a client must send its request within the
//!   [`Limits`]' timeouts (the `connections` module).
//! - A malformed request gets a 4xx status and a one-line message.
//! - The scene's meshes are loaded once and shared by every request's scene
//!   ([`Served`]); a request holds only its parameters.

mod connections;
pub mod controls;
mod lanes;

pub use connections::Limits;
pub use controls::{Controls, MAX_SERVE_SAMPLES};

use axum::Router;
use axum::extract::rejection::JsonRejection;
use axum::extract::{Path as UrlPath, State};
use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use illume::io::{self, FileError};
use illume::scene::{Aov, Scene};
use serde::Deserialize;
use serde_json::{Value as Json, json};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

/// The largest request body accepted.
pub const MAX_BODY_BYTES: usize = 256 * 1024;
/// The largest image side the server renders.
pub const MAX_SERVE_SIZE: u32 = 4096;
/// The preview renders about this many pixels, one sample each.
pub const PREVIEW_PIXELS: u32 = 480 * 270;

const INDEX_HTML: &str = include_str!("../../../web/index.html");
const APP_JS: &str = include_str!("../../../web/app.js");
const STYLE_CSS: &str = include_str!("../../../web/style.css");

/// Why the server cannot start.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    /// The scene does not load.
    #[error("{0}")]
    Scene(#[from] FileError),
    /// The scene is not one the server can show.
    #[error("{0}")]
    Unsupported(String),
    /// The address cannot be bound, or the server failed.
    #[error("{0}")]
    Io(#[from] std::io::Error),
}

/// How the server stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stop {
    /// Ctrl-C.
    Interrupt,
    /// SIGTERM.
    Terminate,
}

/// The scene being served: its file, its TOML and controls, and the scene
/// as loaded, whose camera and objects every request's scene shares.
pub struct Served {
    /// The scene file, or `None` for the embedded default scene.
    pub path: Option<PathBuf>,
    /// A name for titles and messages.
    pub name: String,
    /// The controls and the TOML they edit.
    pub controls: Controls,
    /// What the loaders repaired in the scene's files (shown on the page).
    pub warnings: Vec<io::Warning>,
    /// The scene as loaded. No control edits the camera or the objects, so
    /// a request's scene takes them (and the materials the mesh files
    /// bring) from here, the meshes shared, and parses only the rest.
    base: Scene,
}

impl Served {
    /// Loads a scene file (or the embedded default) to serve.
    pub fn load(path: Option<&Path>) -> Result<Served, ServeError> {
        if path.is_some_and(io::is_mesh_path) {
            return Err(ServeError::Unsupported(
                "`illume serve` takes a scene file, not a mesh\n  fix: write a scene that names the mesh (`mesh = \"model.obj\"` in an [[objects]] table)".into(),
            ));
        }
        let (text, name) = match path {
            Some(p) => (
                io::read_text(p)?.trim_start_matches('\u{feff}').to_string(),
                p.display().to_string(),
            ),
            None => (
                io::DEFAULT_SCENE.to_string(),
                "the default scene".to_string(),
            ),
        };
        let display = Path::new(&name).to_path_buf();
        let table: toml::Table = text.parse().map_err(|e: toml::de::Error| {
            FileError::new(
                &display,
                None,
                e.message().to_string(),
                "fix the TOML syntax",
            )
        })?;
        // The scene as `illume render` loads it, refused now (with the
        // file's own lines) rather than on every request.
        let base = match path {
            Some(p) => io::load_scene(p)?,
            None => io::parse_scene(&text, &display, None)?,
        };
        let (w, h) = (base.image.width, base.image.height);
        if w > MAX_SERVE_SIZE || h > MAX_SERVE_SIZE {
            return Err(ServeError::Unsupported(format!(
                "the image is {w} × {h}; the server renders at most {MAX_SERVE_SIZE} × {MAX_SERVE_SIZE}\n  fix: make [image] width and height smaller"
            )));
        }
        let served = Served {
            path: path.map(Path::to_path_buf),
            name,
            controls: Controls::from_toml(table),
            warnings: base.warnings.clone(),
            base,
        };
        served
            .scene(&Default::default())
            .map_err(ServeError::Unsupported)?;
        Ok(served)
    }

    /// The edited scene file's text: `values` applied to the loaded TOML.
    pub fn toml(&self, values: &serde_json::Map<String, Json>) -> Result<String, String> {
        let doc = self.controls.apply(values)?;
        Ok(controls::scene_text(&doc))
    }

    /// The edited scene: the scene [`Served::toml`]'s text loads as with
    /// `illume render`. Its parameters (every table but `[camera]` and
    /// `[[objects]]`, which no control edits) are parsed by the same loader;
    /// the camera, the objects and the materials the mesh files bring are
    /// the loaded scene's, its meshes shared rather than copied.
    pub fn scene(&self, values: &serde_json::Map<String, Json>) -> Result<Scene, String> {
        let mut doc = self.controls.apply(values)?;
        doc.remove("camera");
        doc.remove("objects");
        let text = controls::scene_text(&doc);
        let name = Path::new("edited scene");
        let dir = self
            .path
            .as_deref()
            .map(|p| p.parent().unwrap_or(Path::new("")));
        let mut scene = io::parse_scene(&text, name, dir)
            .map_err(|e| e.to_string().replace("edited scene: ", ""))?;
        let (w, h) = (scene.image.width, scene.image.height);
        if w > MAX_SERVE_SIZE || h > MAX_SERVE_SIZE || scene.image.samples > MAX_SERVE_SAMPLES {
            return Err(format!(
                "the server renders at most {MAX_SERVE_SIZE} × {MAX_SERVE_SIZE} pixels and {MAX_SERVE_SAMPLES} samples"
            ));
        }
        // The scene file's own materials come first, the mesh files' after
        // them (io::scene_file::objects); no control adds or removes one.
        debug_assert!(scene.materials.len() <= self.base.materials.len());
        let from_meshes = self.base.materials.get(scene.materials.len()..);
        scene
            .materials
            .extend(from_meshes.unwrap_or_default().iter().cloned());
        scene.camera = self.base.camera.clone();
        scene.objects = self.base.objects.clone();
        scene.warnings = self.base.warnings.clone();
        Ok(scene)
    }
}

/// What the server needs: the scene and the render lanes.
struct App {
    served: Served,
    lanes: lanes::Lanes,
}

type Shared = Arc<App>;

/// A refusal: a status and a message.
struct Refusal(StatusCode, String);

impl IntoResponse for Refusal {
    fn into_response(self) -> Response {
        let body = json!({ "error": self.1 }).to_string();
        (self.0, [(header::CONTENT_TYPE, "application/json")], body).into_response()
    }
}

fn bad(message: impl Into<String>) -> Refusal {
    Refusal(StatusCode::BAD_REQUEST, message.into())
}

fn body<T>(json: Result<axum::Json<T>, JsonRejection>) -> Result<T, Refusal> {
    json.map(|j| j.0).map_err(|e| {
        let status = if e.status() == StatusCode::PAYLOAD_TOO_LARGE {
            StatusCode::PAYLOAD_TOO_LARGE
        } else {
            StatusCode::BAD_REQUEST
        };
        Refusal(status, format!("malformed request: {}", e.body_text()))
    })
}

/// The router of every endpoint, for [`run`] and for tests.
fn router(app: Shared, limits: Limits) -> Router {
    Router::new()
        .route(
            "/",
            get(|| async { page(INDEX_HTML, "text/html; charset=utf-8") }),
        )
        .route(
            "/app.js",
            get(|| async { page(APP_JS, "text/javascript; charset=utf-8") }),
        )
        .route(
            "/style.css",
            get(|| async { page(STYLE_CSS, "text/css; charset=utf-8") }),
        )
        .route("/api/scene", get(scene_info))
        .route("/api/render", post(render))
        .route("/api/explain", post(explain))
        .route("/api/plot/{kind}", post(plot))
        .route("/api/scene.toml", post(save_toml))
        .fallback(|| async { Refusal(StatusCode::NOT_FOUND, "no such page".into()) })
        .layer(axum::middleware::from_fn_with_state(
            limits,
            connections::read_body,
        ))
        .with_state(app)
}

fn page(text: &'static str, kind: &'static str) -> Response {
    (
        [
            (header::CONTENT_TYPE, kind),
            (header::CACHE_CONTROL, "no-cache"),
        ],
        text,
    )
        .into_response()
}

async fn scene_info(State(app): State<Shared>) -> Response {
    let s = &app.served;
    let scene = s.scene(&Default::default()).ok();
    let (w, h) = scene
        .as_ref()
        .map_or((0, 0), |s| (s.image.width, s.image.height));
    let images: Vec<&str> = std::iter::once("image")
        .chain(Aov::ALL.iter().map(|a| a.name()))
        .collect();
    // What the loaders repaired in the scene's files, each as --json-errors
    // prints it, with the text `illume render` prints.
    let warnings: Vec<Json> = scene
        .iter()
        .flat_map(|s| &s.warnings)
        .map(|w| {
            let mut j = w.to_json();
            j["text"] = Json::String(w.to_string());
            j
        })
        .collect();
    axum::Json(json!({
        "name": s.name,
        "width": w,
        "height": h,
        "images": images,
        "controls": s.controls.list,
        "warnings": warnings,
    }))
    .into_response()
}

/// The body of every request that edits the scene.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Edit {
    #[serde(default)]
    values: serde_json::Map<String, Json>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RenderRequest {
    #[serde(default)]
    values: serde_json::Map<String, Json>,
    /// A name the page picks, for its lane.
    #[serde(default)]
    client: String,
    /// Increases with every request of the client.
    #[serde(default)]
    generation: u64,
    /// A reduced-size, one-sample image.
    #[serde(default)]
    preview: bool,
    /// `image` or a term image's name.
    #[serde(default)]
    image: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ExplainRequest {
    #[serde(default)]
    values: serde_json::Map<String, Json>,
    x: u32,
    y: u32,
}

fn edited(app: &App, values: &serde_json::Map<String, Json>) -> Result<Scene, Refusal> {
    app.served.scene(values).map_err(bad)
}

/// Runs `work` on a blocking thread while holding `permit`, so that a
/// dropped request does not let a second render start beside it.
async fn blocking<T: Send + 'static>(
    permit: tokio::sync::OwnedSemaphorePermit,
    work: impl FnOnce() -> T + Send + 'static,
) -> Result<T, Refusal> {
    tokio::task::spawn_blocking(move || {
        let out = work();
        drop(permit);
        out
    })
    .await
    .map_err(|_| {
        Refusal(
            StatusCode::INTERNAL_SERVER_ERROR,
            "the render failed".into(),
        )
    })
}

/// 429 with `Retry-After`: [`Limits::max_waiting`] requests wait already.
fn too_many(app: &App) -> Response {
    let mut response = Refusal(
        StatusCode::TOO_MANY_REQUESTS,
        format!(
            "the server is busy: {} requests are waiting for a render already; try again in a second, or send one request at a time",
            app.lanes.max_waiting()
        ),
    )
    .into_response();
    response
        .headers_mut()
        .insert(header::RETRY_AFTER, HeaderValue::from_static("1"));
    response
}

/// The scene reduced for a preview: about [`PREVIEW_PIXELS`], one sample.
pub fn preview(scene: &mut Scene) {
    let (w, h) = (scene.image.width, scene.image.height);
    let area = w as f64 * h as f64;
    if area > PREVIEW_PIXELS as f64 {
        let f = (PREVIEW_PIXELS as f64 / area).sqrt();
        scene.image.width = ((w as f64 * f).round() as u32).max(1);
        scene.image.height = ((h as f64 * f).round() as u32).max(1);
    }
    scene.image.samples = 1;
}

/// Renders the image or one term image as the PNG `illume render` writes.
/// `progress` may cancel it (a superseded request's): the image is then
/// incomplete, and the caller drops it.
pub fn render_png(
    scene: &Scene,
    image: Option<Aov>,
    progress: &dyn illume::Progress,
) -> std::io::Result<Vec<u8>> {
    let mut scene = scene.clone();
    scene.render.aovs = image.into_iter().collect();
    let out = illume::render(&scene, progress);
    match out.aovs.first() {
        Some((aov, film)) => io::png_bytes(
            &io::aov_for_8bit(*aov, film, scene.camera.far),
            illume::film::Encoding::Linear,
        ),
        None => io::png_bytes(&out.film, scene.image.encoding),
    }
}

fn term_image(name: Option<&str>) -> Result<Option<Aov>, Refusal> {
    match name {
        None | Some("image") => Ok(None),
        Some(n) => Aov::ALL
            .iter()
            .find(|a| a.name() == n)
            .map(|a| Some(*a))
            .ok_or_else(|| {
                bad(format!(
                    "'{n}' is not an image; use image or a term image name"
                ))
            }),
    }
}

async fn render(
    State(app): State<Shared>,
    req: Result<axum::Json<RenderRequest>, JsonRejection>,
) -> Result<Response, Refusal> {
    let req = body(req)?;
    let aov = term_image(req.image.as_deref())?;
    if req.client.len() > 64
        || !req
            .client
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
    {
        return Err(bad("client must be up to 64 letters, digits, '-' or '_'"));
    }
    let mut scene = edited(&app, &req.values)?;
    if req.preview {
        preview(&mut scene);
    }
    let stale = || {
        (
            StatusCode::NO_CONTENT,
            [("x-stale", HeaderValue::from_static("1"))],
        )
            .into_response()
    };
    let refused = |why| match why {
        lanes::Refused::Superseded => stale(),
        lanes::Refused::Full => too_many(&app),
    };
    let mut ticket = match app.lanes.enter(&req.client, req.generation) {
        Ok(ticket) => ticket,
        Err(why) => return Ok(refused(why)),
    };
    let permit = match ticket.wait().await {
        Ok(permit) => permit,
        Err(why) => return Ok(refused(why)),
    };
    let (w, h) = (scene.image.width, scene.image.height);
    let t = Instant::now();
    let cancel = ticket.canceller();
    let png = blocking(permit, move || render_png(&scene, aov, &cancel)).await?;
    let ms = t.elapsed().as_secs_f64() * 1000.0;
    if ticket.drops_result() {
        return Ok(stale());
    }
    let png = png.map_err(|e| Refusal(StatusCode::INTERNAL_SERVER_ERROR, e.to_string()))?;
    Ok((
        [
            (header::CONTENT_TYPE, "image/png".to_string()),
            (header::CACHE_CONTROL, "no-store".to_string()),
            (
                header::HeaderName::from_static("x-render-ms"),
                format!("{ms:.1}"),
            ),
            (
                header::HeaderName::from_static("x-image-size"),
                format!("{w}x{h}"),
            ),
            (
                header::HeaderName::from_static("x-generation"),
                req.generation.to_string(),
            ),
        ],
        png,
    )
        .into_response())
}

async fn explain(
    State(app): State<Shared>,
    req: Result<axum::Json<ExplainRequest>, JsonRejection>,
) -> Result<Response, Refusal> {
    let req = body(req)?;
    let scene = edited(&app, &req.values)?;
    let permit = match app.lanes.wait_any().await {
        Ok(permit) => permit,
        Err(_) => return Ok(too_many(&app)),
    };
    let out = blocking(permit, move || {
        illume::explain(&scene, req.x, req.y)
            .map(|e| json!({ "explanation": e.to_json(&scene), "text": e.to_text(&scene) }))
            .map_err(|e| e.to_string())
    })
    .await?;
    out.map(|j| axum::Json(j).into_response()).map_err(bad)
}

async fn plot(
    State(app): State<Shared>,
    UrlPath(kind): UrlPath<String>,
    req: Result<axum::Json<Edit>, JsonRejection>,
) -> Result<Response, Refusal> {
    let req = body(req)?;
    let scene = edited(&app, &req.values)?;
    let name = app.served.name.clone();
    let chart = match kind.as_str() {
        "attenuation" => illume::plot::scene_attenuation_chart(&scene, &name),
        "depth-cue" => illume::plot::depth_cue_chart(&scene, &name)
            .map_err(|e| Refusal(StatusCode::NOT_FOUND, e.to_string()))?,
        other => {
            return Err(Refusal(
                StatusCode::NOT_FOUND,
                format!("there is no plot '{other}'; use attenuation or depth-cue"),
            ));
        }
    };
    Ok(([(header::CONTENT_TYPE, "image/svg+xml")], chart.to_svg()).into_response())
}

async fn save_toml(
    State(app): State<Shared>,
    req: Result<axum::Json<Edit>, JsonRejection>,
) -> Result<Response, Refusal> {
    let req = body(req)?;
    let text = app.served.toml(&req.values).map_err(bad)?;
    // Loaded too, so that a scene that would not load is never saved.
    app.served.scene(&req.values).map_err(bad)?;
    let stem = app
        .served
        .path
        .as_deref()
        .and_then(|p| p.file_stem())
        .and_then(|s| s.to_str())
        .filter(|s| {
            s.chars()
                .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c))
        })
        .unwrap_or("default");
    let from = match &app.served.path {
        Some(p) => format!(
            "# Saved by `illume serve` from {}.\n# Paths are relative to that file's folder: save this file beside it.\n\n",
            p.display()
        ),
        None => "# Saved by `illume serve` from the embedded default scene.\n# Its mesh path is relative to the repository's scenes/ folder: save this file there.\n\n".to_string(),
    };
    Ok((
        [
            (
                header::CONTENT_TYPE,
                "application/toml; charset=utf-8".to_string(),
            ),
            (
                header::CONTENT_DISPOSITION,
                format!("attachment; filename=\"{stem}-edited.toml\""),
            ),
        ],
        from + text.trim_start(),
    )
        .into_response())
}

/// Where and what to serve.
pub struct Options {
    /// The scene file, or `None` for the embedded default.
    pub scene: Option<PathBuf>,
    /// The address to listen on.
    pub addr: SocketAddr,
    /// Refuse a scene whose files have warnings (`--strict`).
    pub strict: bool,
    /// Timeouts, the connection cap and the bound on waiting requests.
    pub limits: Limits,
}

/// Serves until Ctrl-C or SIGTERM; `on_ready` gets the bound address (the
/// port is chosen by the system when it is 0) and the warnings of the
/// scene's files, which the page shows too.
pub fn run(
    options: &Options,
    on_ready: impl FnOnce(SocketAddr, &[io::Warning]),
) -> Result<Stop, ServeError> {
    let served = Served::load(options.scene.as_deref())?;
    if options.strict
        && let Some(first) = served.warnings.first()
    {
        return Err(ServeError::Scene(FileError::from(first)));
    }
    let limits = options.limits;
    let app = Arc::new(App {
        served,
        lanes: lanes::Lanes::new(limits.max_waiting),
    });
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    runtime.block_on(async move {
        let listener = tokio::net::TcpListener::bind(options.addr).await?;
        // The handlers are in place before the URL is printed, so that a
        // signal sent as soon as it appears still stops the server cleanly.
        let signals = Signals::install()?;
        on_ready(listener.local_addr()?, &app.served.warnings);
        let (tx, rx) = tokio::sync::oneshot::channel();
        let signal = async move {
            let _ = tx.send(signals.wait().await);
        };
        connections::serve(listener, router(app, limits), limits, signal).await?;
        Ok(rx.await.unwrap_or(Stop::Interrupt))
    })
}

/// SIGINT and SIGTERM, listened for from the moment they are installed.
struct Signals {
    #[cfg(unix)]
    interrupt: tokio::signal::unix::Signal,
    #[cfg(unix)]
    terminate: tokio::signal::unix::Signal,
}

impl Signals {
    fn install() -> std::io::Result<Signals> {
        #[cfg(unix)]
        {
            use tokio::signal::unix::{SignalKind, signal};
            Ok(Signals {
                interrupt: signal(SignalKind::interrupt())?,
                terminate: signal(SignalKind::terminate())?,
            })
        }
        #[cfg(not(unix))]
        Ok(Signals {})
    }

    async fn wait(self) -> Stop {
        #[cfg(unix)]
        {
            let Signals {
                mut interrupt,
                mut terminate,
            } = self;
            tokio::select! {
                _ = interrupt.recv() => Stop::Interrupt,
                _ = terminate.recv() => Stop::Terminate,
            }
        }
        #[cfg(not(unix))]
        {
            let _ = tokio::signal::ctrl_c().await;
            Stop::Interrupt
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use illume::scene::Shape;

    fn meshes(scene: &Scene) -> Vec<&Arc<illume::scene::Mesh>> {
        scene
            .objects
            .iter()
            .filter_map(|o| match &o.shape {
                Shape::Mesh(m) => Some(m),
                _ => None,
            })
            .collect()
    }

    /// A request's scene is the scene its TOML loads as, with the loaded
    /// meshes shared rather than copied.
    #[test]
    fn requests_share_the_meshes_and_load_as_their_toml() {
        let served = Served::load(None).unwrap();
        let values: serde_json::Map<String, Json> = serde_json::from_str(
            r#"{"materials.gold.ks": 0.3, "lights.0.position": [1.0, 2.0, 3.0],
                "depth_cue.curve": "smoothstep", "image.samples": 2}"#,
        )
        .unwrap();
        let a = served.scene(&values).unwrap();
        let b = served.scene(&Default::default()).unwrap();
        let (ma, mb) = (meshes(&a), meshes(&b));
        assert!(!ma.is_empty());
        assert!(ma.iter().zip(&mb).all(|(x, y)| Arc::ptr_eq(x, y)));
        let base = meshes(&served.base);
        assert!(ma.iter().zip(&base).all(|(x, y)| Arc::ptr_eq(x, y)));

        let full = io::parse_scene(&served.toml(&values).unwrap(), Path::new("t"), None).unwrap();
        assert_eq!(a.image, full.image);
        assert_eq!(a.camera, full.camera);
        assert_eq!(a.render, full.render);
        assert_eq!(a.lights, full.lights);
        assert_eq!(a.depth_cue, full.depth_cue);
        assert_eq!(a.materials, full.materials);
        assert_eq!(a.objects.len(), full.objects.len());
        for (x, y) in a.objects.iter().zip(&full.objects) {
            assert_eq!((&x.name, x.material), (&y.name, y.material));
            match (&x.shape, &y.shape) {
                (Shape::Mesh(m), Shape::Mesh(n)) => {
                    assert_eq!(m.positions, n.positions);
                    assert_eq!(m.normals, n.normals);
                    assert_eq!(m.triangles, n.triangles);
                }
                (Shape::Mesh(_), _) | (_, Shape::Mesh(_)) => panic!("{} changed kind", x.name),
                _ => assert_eq!(format!("{:?}", x.shape), format!("{:?}", y.shape)),
            }
        }
        let bad: serde_json::Map<String, Json> =
            serde_json::from_str(r#"{"materials.gold.kd": 1.5}"#).unwrap();
        assert!(served.scene(&bad).unwrap_err().contains("above 1"));
    }
}
