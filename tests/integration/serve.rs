//! `illume serve`: the real binary on a free port, every endpoint and every
//! refusal over HTTP, the saved scene rendering bit for bit as the server's
//! image, a clean stop, the limits (waiting requests, slow and half-closed
//! clients, the connection cap), and the page in headless Chromium
//! (tests/browser).

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{Shutdown, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// A running `illume serve`, stopped when dropped.
struct Server {
    child: Child,
    url: String,
    stderr: PathBuf,
}

impl Server {
    fn start(scene: Option<&Path>, extra: &[&str]) -> Server {
        Server::start_with_limits(scene, extra, "")
    }

    /// A server with `ILLUME_SERVE_LIMITS` set to `limits` (short timeouts).
    fn start_with_limits(scene: Option<&Path>, extra: &[&str], limits: &str) -> Server {
        // One log per server: tests run in parallel.
        static SERVERS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let n = SERVERS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let dir = temp_dir("serve-log");
        let stderr = dir.join(format!("stderr-{}-{n}.txt", std::process::id()));
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_illume"));
        cmd.arg("serve");
        if let Some(s) = scene {
            cmd.arg(s);
        }
        cmd.args(["--port", "0"]).args(extra);
        if limits.is_empty() {
            cmd.env_remove("ILLUME_SERVE_LIMITS");
        } else {
            cmd.env("ILLUME_SERVE_LIMITS", limits);
        }
        let mut child = cmd
            .stdout(Stdio::piped())
            .stderr(std::fs::File::create(&stderr).unwrap())
            .spawn()
            .expect("illume serve starts");
        let mut line = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut line)
            .unwrap();
        let url = line
            .split_whitespace()
            .find(|w| w.starts_with("http://"))
            .unwrap_or_else(|| {
                panic!(
                    "no URL printed: {line:?}; stderr: {}",
                    std::fs::read_to_string(&stderr).unwrap_or_default()
                )
            })
            .to_string();
        Server { child, url, stderr }
    }

    fn at(&self, path: &str) -> String {
        format!("{}{}", self.url, path.trim_start_matches('/'))
    }

    /// `host:port`, for raw connections.
    fn addr(&self) -> String {
        self.url
            .trim_start_matches("http://")
            .trim_end_matches('/')
            .to_string()
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("illume-test-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn agent() -> ureq::Agent {
    ureq::Agent::config_builder()
        .http_status_as_error(false)
        .timeout_global(Some(Duration::from_secs(120)))
        .build()
        .into()
}

struct Reply {
    status: u16,
    kind: String,
    headers: Vec<(String, String)>,
    body: Vec<u8>,
}

impl Reply {
    fn text(&self) -> String {
        String::from_utf8_lossy(&self.body).into_owned()
    }
    fn json(&self) -> serde_json::Value {
        serde_json::from_slice(&self.body)
            .unwrap_or_else(|e| panic!("not JSON ({e}): {}", self.text()))
    }
    fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| v.as_str())
    }
}

fn reply(r: Result<ureq::http::Response<ureq::Body>, ureq::Error>) -> Reply {
    let mut r = r.expect("the server answers");
    let headers = r
        .headers()
        .iter()
        .map(|(k, v)| (k.as_str().to_string(), v.to_str().unwrap_or("").to_string()))
        .collect();
    Reply {
        status: r.status().as_u16(),
        kind: r
            .headers()
            .get("content-type")
            .and_then(|v| v.to_str().ok())
            .unwrap_or("")
            .to_string(),
        headers,
        body: r
            .body_mut()
            .with_config()
            .limit(64 << 20)
            .read_to_vec()
            .unwrap(),
    }
}

fn get(s: &Server, path: &str) -> Reply {
    reply(agent().get(&s.at(path)).call())
}

fn post(s: &Server, path: &str, body: &str) -> Reply {
    reply(
        agent()
            .post(&s.at(path))
            .header("content-type", "application/json")
            .send(body),
    )
}

/// The width and height in a PNG's header.
fn png_size(bytes: &[u8]) -> (u32, u32) {
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "a PNG");
    let be = |i: usize| u32::from_be_bytes(bytes[i..i + 4].try_into().unwrap());
    (be(16), be(20))
}

#[test]
fn serve_answers_every_endpoint() {
    let s = Server::start(None, &[]);
    let page = get(&s, "/");
    assert_eq!(page.status, 200);
    assert!(page.kind.starts_with("text/html"));
    assert!(
        page.text()
            .contains(r#"<script type="module" src="/app.js">"#)
    );
    assert!(!page.text().contains("http"), "no link leaves the server");
    let js = get(&s, "/app.js");
    assert_eq!(js.status, 200);
    assert!(js.kind.starts_with("text/javascript"));
    assert!(get(&s, "/style.css").kind.starts_with("text/css"));

    let info = get(&s, "/api/scene").json();
    assert_eq!(
        (info["width"].as_u64(), info["height"].as_u64()),
        (Some(960), Some(540))
    );
    let ids: Vec<&str> = info["controls"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["id"].as_str().unwrap())
        .collect();
    for id in [
        "materials.gold.ka",
        "materials.gold.kd",
        "materials.gold.ks",
        "materials.gold.shininess",
        "materials.gold.color",
        "materials.gold.mirror",
        "lights.0.position",
        "lights.0.intensity",
        "lights.0.attenuation",
        "lights.0.attenuation.c2",
        "ambient.intensity",
        "depth_cue.front",
        "depth_cue.back",
        "depth_cue.front_scale",
        "depth_cue.back_scale",
        "depth_cue.curve",
        "depth_cue.steepness",
        "render.shading",
        "render.backend",
        "render.specular",
        "image.samples",
        "render.terms.ambient",
        "render.terms.depth_cue",
    ] {
        assert!(ids.contains(&id), "no control {id}");
    }
    assert!(
        info["images"]
            .as_array()
            .unwrap()
            .iter()
            .any(|i| i == "diffuse")
    );
    // The sliders of keys the loader bounds by 1 end at 1 (k_d is 0.8 in the
    // file, s_f 1.0: room above them would offer values the loader refuses).
    for c in info["controls"].as_array().unwrap() {
        let id = c["id"].as_str().unwrap();
        let bounded = id.starts_with("materials.")
            && ["ka", "kd", "ks", "mirror"].iter().any(|k| id.ends_with(k))
            || id.ends_with("_scale");
        if bounded {
            assert_eq!(c["max"].as_f64(), Some(1.0), "{c}");
        }
    }

    let full = post(&s, "/api/render", r#"{"client": "t", "generation": 1}"#);
    assert_eq!(full.status, 200, "{}", full.text());
    assert_eq!(full.kind, "image/png");
    assert_eq!(png_size(&full.body), (960, 540));
    assert_eq!(full.header("x-image-size"), Some("960x540"));

    let t = Instant::now();
    let preview = post(
        &s,
        "/api/render",
        r#"{"client": "t", "generation": 2, "preview": true}"#,
    );
    let round_trip = t.elapsed();
    let (pw, ph) = png_size(&preview.body);
    assert!(
        pw < 960 && ph < 540 && pw > 100,
        "a reduced preview, {pw} × {ph}"
    );
    eprintln!(
        "preview {pw} × {ph}: render {} ms, round trip {:.1} ms",
        preview.header("x-render-ms").unwrap_or("?"),
        round_trip.as_secs_f64() * 1000.0
    );

    let edited = post(
        &s,
        "/api/render",
        r#"{"client": "t", "generation": 3, "values": {"lights.0.position": [2.0, 6.0, 5.0]}}"#,
    );
    assert_eq!(edited.status, 200);
    assert_ne!(edited.body, full.body, "a moved light changes the image");

    let diffuse = post(
        &s,
        "/api/render",
        r#"{"client": "t", "generation": 4, "image": "diffuse"}"#,
    );
    assert_eq!(diffuse.status, 200);
    assert_eq!(png_size(&diffuse.body), (960, 540));
    assert_ne!(diffuse.body, full.body);

    let e = post(&s, "/api/explain", r#"{"x": 250, "y": 300}"#);
    assert_eq!(e.status, 200, "{}", e.text());
    let e = e.json();
    assert_eq!(e["explanation"]["pixel"], serde_json::json!([250, 300]));
    assert!(
        e["explanation"]["samples"][0]["hit"].is_object(),
        "the red sphere"
    );
    assert!(e["text"].as_str().unwrap().contains("N·L"));

    for kind in ["attenuation", "depth-cue"] {
        let p = post(&s, &format!("/api/plot/{kind}"), "{}");
        assert_eq!(p.status, 200, "{kind}");
        assert_eq!(p.kind, "image/svg+xml");
        assert!(p.text().contains("<svg"));
    }
    let toml = post(
        &s,
        "/api/scene.toml",
        r#"{"values": {"materials.gold.ks": 0.25}}"#,
    );
    assert_eq!(toml.status, 200);
    assert!(
        toml.header("content-disposition")
            .unwrap()
            .contains("attachment")
    );
    assert!(toml.text().contains("ks = 0.25"), "{}", toml.text());
}

#[test]
fn serve_refuses_malformed_requests_and_paths() {
    let s = Server::start(None, &[]);
    let refusals: &[(&str, &str, &str, u16, &str)] = &[
        ("POST", "/api/render", "{not json", 400, "malformed"),
        (
            "POST",
            "/api/render",
            r#"{"path": "/etc/passwd"}"#,
            400,
            "unknown field",
        ),
        (
            "POST",
            "/api/render",
            r#"{"values": {"objects.0.mesh": "/etc/passwd"}}"#,
            400,
            "no control",
        ),
        (
            "POST",
            "/api/render",
            r#"{"values": {"image.samples": 17}}"#,
            400,
            "whole number",
        ),
        (
            "POST",
            "/api/render",
            r#"{"values": {"materials.gold.ka": 1.5}}"#,
            400,
            "above 1",
        ),
        (
            "POST",
            "/api/render",
            r#"{"values": {"depth_cue.front": 50.0}}"#,
            400,
            "front",
        ),
        (
            "POST",
            "/api/render",
            r#"{"values": {"render.backend": "gpu"}}"#,
            400,
            "one of",
        ),
        (
            "POST",
            "/api/render",
            r#"{"image": "../x"}"#,
            400,
            "not an image",
        ),
        (
            "POST",
            "/api/render",
            r#"{"client": "../../a b"}"#,
            400,
            "client",
        ),
        (
            "POST",
            "/api/explain",
            r#"{"x": 5000, "y": 1}"#,
            400,
            "outside",
        ),
        (
            "POST",
            "/api/explain",
            r#"{"x": -1, "y": 1}"#,
            400,
            "malformed",
        ),
        (
            "POST",
            "/api/plot/..%2F..%2Fetc%2Fpasswd",
            "{}",
            404,
            "no plot",
        ),
        (
            "POST",
            "/api/scene.toml",
            r#"{"values": {"lights.0.position": [1, "a", 2]}}"#,
            400,
            "three",
        ),
        ("GET", "/api/render", "", 405, ""),
        ("GET", "/../Cargo.toml", "", 404, ""),
        ("GET", "/%2e%2e/%2e%2e/etc/passwd", "", 404, ""),
        ("GET", "/web/app.js", "", 404, ""),
        ("GET", "/scenes/default.toml", "", 404, ""),
    ];
    for &(method, path, body, status, says) in refusals {
        let r = if method == "GET" {
            get(&s, path)
        } else {
            post(&s, path, body)
        };
        assert_eq!(r.status, status, "{method} {path} {body}: {}", r.text());
        assert!(
            r.text().contains(says),
            "{method} {path} {body}: {}",
            r.text()
        );
        assert!(!r.text().contains("root:"), "no file content leaks");
    }
    // The body limit.
    let big = format!(
        r#"{{"values": {{}}, "client": "{}"}}"#,
        "a".repeat(300 * 1024)
    );
    let r = post(&s, "/api/render", &big);
    assert_eq!(r.status, 413, "{}", r.text());
    // Still serving after every refusal.
    assert_eq!(post(&s, "/api/plot/attenuation", "{}").status, 200);
}

#[test]
fn serve_drops_superseded_renders() {
    let s = Server::start(None, &[]);
    let newer = post(
        &s,
        "/api/render",
        r#"{"client": "c", "generation": 5, "preview": true}"#,
    );
    assert_eq!(newer.status, 200);
    let older = post(
        &s,
        "/api/render",
        r#"{"client": "c", "generation": 4, "preview": true}"#,
    );
    assert_eq!(older.status, 204, "an older generation is not rendered");
    assert_eq!(older.header("x-stale"), Some("1"));
    // Many at once from one client: the newest is rendered, none fail.
    let url = s.at("/api/render");
    let handles: Vec<_> = (10..20)
        .map(|g| {
            let url = url.clone();
            std::thread::spawn(move || {
                let body = format!(r#"{{"client": "c", "generation": {g}}}"#);
                let r = reply(
                    agent()
                        .post(&url)
                        .header("content-type", "application/json")
                        .send(&body),
                );
                (g, r.status)
            })
        })
        .collect();
    let results: Vec<(u64, u16)> = handles.into_iter().map(|h| h.join().unwrap()).collect();
    assert!(
        results.iter().all(|(_, s)| *s == 200 || *s == 204),
        "{results:?}"
    );
    let rendered = results.iter().filter(|(_, s)| *s == 200).count();
    assert!(
        rendered < 10,
        "superseded requests were dropped: {results:?}"
    );
    assert!(
        results.iter().any(|&(g, s)| g == 19 && s == 200),
        "the newest is rendered: {results:?}"
    );
}

#[test]
fn saved_scene_renders_exactly_the_served_image() {
    let dir = temp_dir("serve-save");
    std::fs::create_dir_all(dir.join("models")).unwrap();
    std::fs::copy(
        super::repo().join("assets/teapot.obj"),
        dir.join("models/teapot.obj"),
    )
    .unwrap();
    let scene = dir.join("scene.toml");
    std::fs::write(
        &scene,
        r#"
[image]
width = 200
height = 150
samples = 4

[camera]
eye = [0.0, 1.5, 5.0]
target = [0.0, 0.5, 0.0]

[ambient]
intensity = [0.2, 0.2, 0.25]

[[lights]]
position = [-3.0, 4.0, 3.0]
intensity = [1.0, 0.9, 0.8]
attenuation = "inverse"

[[lights]]
kind = "directional"
direction = [1.0, -1.0, -0.5]
intensity = 0.3

[materials.glaze]
color = [0.3, 0.6, 0.9]
ka = [0.3, 0.3, 0.4]
ks = 0.5
shininess = 50.0

[[objects]]
mesh = "models/teapot.obj"
material = "glaze"
transform = { scale = 0.5, rotate_y = 20.0 }

[[objects]]
sphere = { center = [1.5, 0.5, 0.5], radius = 0.5 }
"#,
    )
    .unwrap();
    let s = Server::start(Some(&scene), &[]);
    let values = r#"{
        "materials.glaze.ka": [0.1, 0.35, 0.2], "materials.glaze.shininess": 12.5,
        "materials.glaze.color": [0.9, 0.2, 0.1], "lights.0.position": [1.25, 3.5, 2.0],
        "lights.0.attenuation": "safe", "lights.0.attenuation.c2": 0.125,
        "depth_cue.enabled": true, "depth_cue.front": 3.0, "depth_cue.back": 9.0,
        "depth_cue.curve": "sigmoid", "depth_cue.steepness": 6.5,
        "render.shading": "gouraud", "render.specular": "blinn", "image.samples": 2,
        "render.terms.ambient": false
    }"#;
    let image = post(
        &s,
        "/api/render",
        &format!(r#"{{"client": "s", "generation": 1, "values": {values}}}"#),
    );
    assert_eq!(image.status, 200, "{}", image.text());
    let toml = post(&s, "/api/scene.toml", &format!(r#"{{"values": {values}}}"#));
    assert_eq!(toml.status, 200, "{}", toml.text());
    let text = toml.text();
    assert!(
        text.contains("models/teapot.obj"),
        "the mesh keeps its path: {text}"
    );
    let saved = dir.join("edited.toml");
    std::fs::write(&saved, &text).unwrap();
    let out = dir.join("edited.png");
    let status = Command::new(env!("CARGO_BIN_EXE_illume"))
        .args(["render", "-q"])
        .arg(&saved)
        .arg("-o")
        .arg(&out)
        .status()
        .unwrap();
    assert!(status.success());
    let rendered = std::fs::read(&out).unwrap();
    assert_eq!(png_size(&rendered), (200, 150));
    assert!(
        rendered == image.body,
        "illume render of the saved scene is bit-identical to the served image"
    );
    // And it differs from the unedited scene.
    let plain = post(&s, "/api/render", r#"{"client": "s", "generation": 2}"#);
    assert_ne!(plain.body, image.body);

    // The embedded default scene, saved into a scenes/ folder beside assets/.
    let d = Server::start(None, &[]);
    let values = r#"{"materials.gold.ks": 0.3, "lights.1.position": [5.0, 2.0, 3.0],
        "depth_cue.curve": "smoothstep", "render.specular": "blinn", "image.samples": 1}"#;
    let image = post(
        &d,
        "/api/render",
        &format!(r#"{{"client": "d", "generation": 1, "values": {values}}}"#),
    );
    let toml = post(&d, "/api/scene.toml", &format!(r#"{{"values": {values}}}"#));
    std::fs::create_dir_all(dir.join("scenes")).unwrap();
    std::fs::create_dir_all(dir.join("assets")).unwrap();
    std::fs::copy(
        super::repo().join("assets/teapot.obj"),
        dir.join("assets/teapot.obj"),
    )
    .unwrap();
    let saved = dir.join("scenes/default-edited.toml");
    std::fs::write(&saved, toml.text()).unwrap();
    let out = dir.join("default-edited.png");
    let status = Command::new(env!("CARGO_BIN_EXE_illume"))
        .args(["render", "-q"])
        .arg(&saved)
        .arg("-o")
        .arg(&out)
        .status()
        .unwrap();
    assert!(status.success());
    assert!(
        std::fs::read(&out).unwrap() == image.body,
        "the saved default scene renders bit for bit as served"
    );
}

#[test]
fn serve_stops_cleanly_and_warns_off_loopback() {
    let mut s = Server::start(None, &["--host", "0.0.0.0"]);
    let warning = std::fs::read_to_string(&s.stderr).unwrap();
    assert!(warning.contains("warning"), "{warning}");
    assert!(s.url.starts_with("http://0.0.0.0:"));
    let pid = s.child.id().to_string();
    assert!(
        Command::new("kill")
            .args(["-TERM", &pid])
            .status()
            .unwrap()
            .success()
    );
    let t = Instant::now();
    let code = loop {
        if let Some(status) = s.child.try_wait().unwrap() {
            break status.code();
        }
        assert!(t.elapsed() < Duration::from_secs(10), "stopped within 10 s");
        std::thread::sleep(Duration::from_millis(50));
    };
    assert_eq!(code, Some(143), "SIGTERM exits 143");

    let mut plain = Server::start(None, &[]);
    assert!(
        plain.url.starts_with("http://127.0.0.1:"),
        "loopback by default"
    );
    assert!(std::fs::read_to_string(&plain.stderr).unwrap().is_empty());
    // Ctrl-C, with a keep-alive connection open: a clean stop all the same.
    let keep = agent();
    assert_eq!(reply(keep.get(plain.at("/api/scene")).call()).status, 200);
    let pid = plain.child.id().to_string();
    assert!(
        Command::new("kill")
            .args(["-INT", &pid])
            .status()
            .unwrap()
            .success()
    );
    let t = Instant::now();
    let code = loop {
        if let Some(status) = plain.child.try_wait().unwrap() {
            break status.code();
        }
        assert!(t.elapsed() < Duration::from_secs(10), "stopped within 10 s");
        std::thread::sleep(Duration::from_millis(50));
    };
    assert_eq!(code, Some(130), "Ctrl-C exits 130");

    let missing = Command::new(env!("CARGO_BIN_EXE_illume"))
        .args(["serve", "no/such/scene.toml", "--port", "0"])
        .output()
        .unwrap();
    assert_eq!(missing.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&missing.stderr).contains("no/such/scene.toml"));
}

/// Requests as a script sends them from the README (no `client`, no
/// `generation`), many at once: each is answered (200, 204 superseded, or 429
/// with Retry-After) within a bound of a few renders, never queued behind
/// all the others; then requests of many clients at once: at most
/// [max_waiting] wait, the rest get 429 at once.
#[test]
fn serve_bounds_requests_without_lane_fields() {
    let s = Server::start(None, &[]);
    let one = post(&s, "/api/render", r#"{"preview": true}"#);
    assert_eq!(one.status, 200, "{}", one.text());
    let render_ms: f64 = one.header("x-render-ms").unwrap().parse().unwrap();
    // One rendering and 8 waiting at most: no answer takes longer than that
    // many renders (and the time to start 16 clients on a busy machine).
    let bound = Duration::from_secs_f64(render_ms / 1000.0 * 12.0 + 3.0);
    let url = s.at("/api/render");
    let send = |url: &str, body: &str| {
        let t = Instant::now();
        let r = reply(
            agent()
                .post(url)
                .header("content-type", "application/json")
                .send(body),
        );
        (r, t.elapsed())
    };
    let threads: Vec<_> = (0..16u64)
        .map(|t| {
            let url = url.clone();
            std::thread::spawn(move || {
                let mut seed = t * 7919 + 1;
                (0..5)
                    .map(|_| {
                        seed = seed
                            .wrapping_mul(6364136223846793005)
                            .wrapping_add(1442695040888963407);
                        let ks = (seed >> 33) as f64 / (1u64 << 31) as f64;
                        let light = (seed >> 20 & 0xff) as f64 / 32.0 - 4.0;
                        let body = format!(
                            r#"{{"preview": true, "values": {{"materials.gold.ks": {ks:.4}, "lights.0.position": [{light}, 4.0, 3.0]}}}}"#
                        );
                        send(&url, &body)
                    })
                    .collect::<Vec<_>>()
            })
        })
        .collect();
    // Meanwhile the server answers what does not render at once.
    std::thread::sleep(Duration::from_millis(50));
    let t = Instant::now();
    assert_eq!(get(&s, "/api/scene").status, 200);
    let info_time = t.elapsed();
    let results: Vec<(Reply, Duration)> = threads
        .into_iter()
        .flat_map(|h| h.join().unwrap())
        .collect();
    let count = |status: u16| results.iter().filter(|(r, _)| r.status == status).count();
    let slowest = results.iter().map(|(_, d)| *d).max().unwrap();
    eprintln!(
        "80 requests without lane fields: {} rendered, {} superseded, {} refused; slowest {:.2} s (bound {:.2} s; one preview {render_ms} ms); /api/scene meanwhile {:.0} ms",
        count(200),
        count(204),
        count(429),
        slowest.as_secs_f64(),
        bound.as_secs_f64(),
        info_time.as_secs_f64() * 1000.0
    );
    assert_eq!(
        count(200) + count(204) + count(429),
        80,
        "only 200, 204, 429"
    );
    assert!(
        count(200) >= 1 && count(204) >= 1,
        "some rendered, some superseded"
    );
    assert!(slowest < bound, "{slowest:?} ≥ {bound:?}: a request queued");
    assert!(
        info_time < Duration::from_secs(2),
        "responsive: {info_time:?}"
    );
    for (r, _) in &results {
        match r.status {
            200 => assert_eq!(r.kind, "image/png"),
            204 => assert_eq!(r.header("x-stale"), Some("1")),
            _ => {}
        }
    }

    // Sixteen clients at once: 1 renders, 8 wait, the rest are refused.
    let barrier = std::sync::Arc::new(std::sync::Barrier::new(16));
    let threads: Vec<_> = (0..16)
        .map(|t| {
            let (url, barrier) = (url.clone(), barrier.clone());
            std::thread::spawn(move || {
                let body =
                    format!(r#"{{"client": "script{t}", "generation": 1, "preview": true}}"#);
                barrier.wait();
                send(&url, &body)
            })
        })
        .collect();
    let results: Vec<(Reply, Duration)> = threads.into_iter().map(|h| h.join().unwrap()).collect();
    let count = |status: u16| results.iter().filter(|(r, _)| r.status == status).count();
    eprintln!(
        "16 clients at once: {} rendered, {} refused",
        count(200),
        count(429)
    );
    assert_eq!(count(200) + count(429), 16, "only 200 and 429");
    assert!(
        count(200) >= 1 && count(429) >= 1,
        "some rendered, some refused"
    );
    for (r, d) in &results {
        assert!(*d < bound, "{d:?}");
        if r.status == 429 {
            assert_eq!(r.header("retry-after"), Some("1"));
            assert!(
                r.json()["error"].as_str().unwrap().contains("busy"),
                "{}",
                r.text()
            );
        }
    }
    // And it serves on.
    let after = post(
        &s,
        "/api/render",
        r#"{"client": "after", "generation": 1, "preview": true}"#,
    );
    assert_eq!(after.status, 200);
}

/// One HTTP/1.1 response read off a raw connection: its head and body (by
/// Content-Length); `None` if the connection closed or nothing came in time.
fn raw_response(c: &mut TcpStream) -> Option<(String, Vec<u8>)> {
    let mut data = Vec::new();
    let mut buf = [0u8; 4096];
    let end = loop {
        if let Some(i) = data.windows(4).position(|w| w == b"\r\n\r\n") {
            break i + 4;
        }
        match c.read(&mut buf) {
            Ok(0) | Err(_) => return None,
            Ok(n) => data.extend_from_slice(&buf[..n]),
        }
    };
    let head = String::from_utf8_lossy(&data[..end]).into_owned();
    let length: usize = head
        .lines()
        .find_map(|l| {
            let (k, v) = l.split_once(':')?;
            k.eq_ignore_ascii_case("content-length")
                .then(|| v.trim().parse().ok())?
        })
        .unwrap_or(0);
    while data.len() < end + length {
        match c.read(&mut buf) {
            Ok(0) | Err(_) => return None,
            Ok(n) => data.extend_from_slice(&buf[..n]),
        }
    }
    Some((head, data[end..end + length].to_vec()))
}

fn would_block(e: &std::io::Error) -> bool {
    matches!(
        e.kind(),
        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
    )
}

/// A client that sends its headers a byte at a time, or fewer body bytes
/// than its Content-Length, is dropped after the timeout (here 1 s); one
/// that half-closes after a full request (`nc -N`) gets its answer.
#[test]
fn serve_drops_slow_clients_and_answers_half_closed_ones() {
    let s = Server::start_with_limits(None, &[], "header_ms=1000,body_ms=1000");
    let timeout = Duration::from_secs(1);
    let slack = Duration::from_secs(2);

    // Slow loris: a header byte every 0.4 s, for at most 8 s.
    let mut c = TcpStream::connect(s.addr()).unwrap();
    c.set_read_timeout(Some(Duration::from_millis(400)))
        .unwrap();
    c.write_all(b"POST /api/render HTTP/1.1\r\nHost: x\r\nX-Slow: ")
        .unwrap();
    let t = Instant::now();
    let mut answer = Vec::new();
    let dropped = loop {
        if t.elapsed() > Duration::from_secs(8) {
            break None;
        }
        if c.write_all(b"x").is_err() {
            break Some(t.elapsed());
        }
        let mut buf = [0u8; 1024];
        match c.read(&mut buf) {
            Ok(0) => break Some(t.elapsed()),
            Ok(n) => answer.extend_from_slice(&buf[..n]),
            Err(e) if would_block(&e) => {}
            Err(_) => break Some(t.elapsed()),
        }
    };
    let dropped = dropped.expect("the slow client is dropped");
    eprintln!(
        "slow headers dropped after {:.2} s: {:?}",
        dropped.as_secs_f64(),
        String::from_utf8_lossy(&answer).lines().next()
    );
    assert!(dropped < timeout + slack, "{dropped:?}");
    if !answer.is_empty() {
        assert!(
            answer.starts_with(b"HTTP/1.1 408"),
            "{}",
            String::from_utf8_lossy(&answer)
        );
    }

    // A Content-Length larger than the body: 408 and closed.
    let mut c = TcpStream::connect(s.addr()).unwrap();
    c.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    c.write_all(b"POST /api/render HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Length: 100\r\n\r\n{\"values\": ")
        .unwrap();
    let t = Instant::now();
    let mut answer = Vec::new();
    let closed = c.read_to_end(&mut answer);
    let took = t.elapsed();
    let text = String::from_utf8_lossy(&answer);
    eprintln!(
        "short body answered after {:.2} s: {:?}",
        took.as_secs_f64(),
        text.lines().next()
    );
    assert!(
        closed.is_ok(),
        "the server closed the connection: {closed:?}"
    );
    assert!(took < timeout + slack, "{took:?}");
    assert!(text.starts_with("HTTP/1.1 408"), "{text}");
    assert!(text.contains("did not arrive within 1.0 s"), "{text}");

    // Half-closed after the request: the answer still comes.
    for (request, status, kind) in [
        (
            format!(
                "POST /api/render HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n{}",
                r#"{"preview": true}"#.len(),
                r#"{"preview": true}"#
            ),
            "HTTP/1.1 200",
            "image/png",
        ),
        (
            "GET /api/scene HTTP/1.1\r\nHost: x\r\n\r\n".to_string(),
            "HTTP/1.1 200",
            "application/json",
        ),
    ] {
        let mut c = TcpStream::connect(s.addr()).unwrap();
        c.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
        c.write_all(request.as_bytes()).unwrap();
        c.shutdown(Shutdown::Write).unwrap();
        let mut answer = Vec::new();
        c.read_to_end(&mut answer).expect("answered, then closed");
        let text = String::from_utf8_lossy(&answer);
        assert!(text.starts_with(status), "{request}: {text}");
        assert!(
            text.to_ascii_lowercase()
                .contains(&format!("content-type: {kind}")),
            "{text}"
        );
    }
    // The others were not disturbed.
    assert_eq!(get(&s, "/api/scene").status, 200);
}

/// With a cap of 2 connections, a third waits until one of them closes;
/// the two open ones are served meanwhile.
#[test]
fn serve_caps_open_connections() {
    let s = Server::start_with_limits(None, &[], "connections=2,header_ms=10000");
    let request = |close: bool| {
        format!(
            "GET /api/scene HTTP/1.1\r\nHost: x\r\n{}\r\n",
            if close { "Connection: close\r\n" } else { "" }
        )
    };
    let mut a = TcpStream::connect(s.addr()).unwrap();
    let mut b = TcpStream::connect(s.addr()).unwrap();
    for c in [&mut a, &mut b] {
        c.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    }
    // Both accepted, and so served at once.
    a.write_all(request(false).as_bytes()).unwrap();
    let (head, _) = raw_response(&mut a).expect("the first connection is served");
    assert!(head.starts_with("HTTP/1.1 200"), "{head}");

    let mut third = TcpStream::connect(s.addr()).unwrap();
    third.write_all(request(true).as_bytes()).unwrap();
    third
        .set_read_timeout(Some(Duration::from_millis(800)))
        .unwrap();
    let mut buf = [0u8; 64];
    match third.read(&mut buf) {
        Err(e) if would_block(&e) => {}
        other => panic!("the third connection was served beside two open ones: {other:?}"),
    }
    // The open ones are not disturbed: each is served, keep-alive.
    a.write_all(request(false).as_bytes()).unwrap();
    let (head, body) = raw_response(&mut a).expect("still served");
    assert!(
        head.starts_with("HTTP/1.1 200") && body.starts_with(b"{"),
        "{head}"
    );
    b.write_all(request(true).as_bytes()).unwrap();
    let (head, _) = raw_response(&mut b).expect("the second connection is served");
    assert!(head.starts_with("HTTP/1.1 200"), "{head}");
    // b closed: the third is accepted and answered.
    let t = Instant::now();
    third
        .set_read_timeout(Some(Duration::from_secs(10)))
        .unwrap();
    let (head, _) = raw_response(&mut third).expect("the third is served once b closes");
    assert!(head.starts_with("HTTP/1.1 200"), "{head}");
    eprintln!(
        "the third connection was answered {:.0} ms after the second closed",
        t.elapsed().as_secs_f64() * 1000.0
    );
    assert!(t.elapsed() < Duration::from_secs(3));
    drop(a);
}

/// The page in Debian's Chromium (tests/browser/e2e.mjs): skipped, saying
/// so, only when chromium, node or playwright-core is missing (`.ci/run`
/// installs them).
/// A scene naming the corpus's Cornell-box OBJ, whose MTL the loader repairs.
fn warned_scene(name: &str) -> PathBuf {
    let dir = temp_dir(&format!("serve-warned-{name}"));
    let mesh = super::repo().join("tests/assets/wild/obj/cornell-light.obj");
    let scene = dir.join("warned.toml");
    std::fs::write(
        &scene,
        format!(
            "[image]\nwidth = 64\nheight = 48\n[camera]\neye = [0.0, 3.0, 4.0]\ntarget = [0.0, 0.5, 0.0]\n[[lights]]\nposition = [0.0, 4.0, 2.0]\nintensity = [1.0, 1.0, 1.0]\n[depth_cue]\nfront = 2.0\nback = 20.0\n[[objects]]\nmesh = {:?}\n",
            mesh.display().to_string()
        ),
    )
    .unwrap();
    scene
}

#[test]
fn serve_shows_the_warnings_of_the_scenes_files() {
    let scene = warned_scene("api");
    let s = Server::start(Some(&scene), &[]);
    let info = get(&s, "/api/scene").json();
    let warnings = info["warnings"].as_array().unwrap();
    assert_eq!(warnings.len(), 1, "{info}");
    assert_eq!(warnings[0]["level"], "warning");
    assert_eq!(warnings[0]["kind"], "mtl-value-out-of-range");
    assert_eq!(warnings[0]["line"], 7);
    let text = warnings[0]["text"].as_str().unwrap();
    assert!(text.contains("cornell-light.mtl:7: Ka 20 20 20"), "{text}");
    let log = std::fs::read_to_string(&s.stderr).unwrap();
    assert!(
        log.contains("warning: ") && log.contains("cornell-light.mtl:7:"),
        "{log}"
    );
    // The default scene has none.
    let plain = Server::start(None, &[]);
    assert_eq!(
        get(&plain, "/api/scene").json()["warnings"],
        serde_json::json!([])
    );
    // --strict refuses to serve it.
    let out = Command::new(env!("CARGO_BIN_EXE_illume"))
        .args(["--strict", "serve"])
        .arg(&scene)
        .args(["--port", "0"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("cornell-light.mtl:7:") && stderr.contains("--strict"),
        "{stderr}"
    );
}

#[test]
fn serve_page_works_in_chromium() {
    let browser_dir = super::repo().join("tests/browser");
    let chromium = std::env::var("CHROMIUM").unwrap_or_else(|_| "/usr/bin/chromium".into());
    let node = Command::new("node")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    let playwright = browser_dir.join("node_modules/playwright-core").is_dir();
    if !Path::new(&chromium).exists() || !node || !playwright {
        super::skip(
            "the browser test of illume serve",
            &format!(
                "it needs chromium ({chromium}: {}), node ({node}) and playwright-core in tests/browser ({playwright}); .ci/run installs them",
                Path::new(&chromium).exists()
            ),
        );
        return;
    }
    let s = Server::start(None, &[]);
    let warned = Server::start(Some(&warned_scene("browser")), &[]);
    let mut cmd = Command::new("node");
    cmd.arg(browser_dir.join("e2e.mjs")).arg(&s.url);
    cmd.env("WARNED_URL", &warned.url);
    if let Ok(dir) = std::env::var("ILLUME_SCREENSHOTS") {
        cmd.arg(dir);
    }
    let out = cmd.output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    eprintln!("{stdout}{stderr}");
    assert!(
        out.status.success(),
        "the browser test failed:\n{stdout}{stderr}"
    );
}
