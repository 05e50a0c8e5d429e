//! The page's controls, generated from the scene file's own TOML, and the way
//! back: a set of control values applied to that TOML, which is then the
//! scene file `illume serve` saves and the scene it renders.
//!
//! Every control names one key of `docs/scene-format.md` (or, for a light's
//! attenuation and the depth cue's presence, a small group of keys). The
//! client sends `{ id: value }` for any of them; unknown ids, wrong types and
//! non-finite numbers are refused here, ranges by the scene file's own checks
//! when the edited text is parsed. Objects (and so mesh paths) and the
//! camera are never edited: a request cannot name a file.
//!
//! A slider never offers a value the loader refuses: where the scene file
//! bounds a key ([`io::MAX_COEFFICIENT`], [`scene::MAX_SAMPLES`],
//! [`scene::MAX_DEPTH`]), the slider ends at that bound (`Top::Limit`);
//! elsewhere its end is only a convenience, moved up to make room for a
//! larger value in the file (`Top::Soft`).

use illume::{io, scene};
use serde::Serialize;
use serde_json::{Value as Json, json};
use std::collections::BTreeMap;
use toml::{Table, Value as Toml};

/// The largest samples-per-pixel count the server renders.
pub const MAX_SERVE_SAMPLES: u32 = 16;
/// The deepest mirror recursion the page offers.
pub const MAX_SERVE_DEPTH: u32 = 16;
const _: () =
    assert!(MAX_SERVE_SAMPLES <= scene::MAX_SAMPLES && MAX_SERVE_DEPTH <= scene::MAX_DEPTH);

/// The coefficients' bound, as a slider's end.
const COEFFICIENT: Top = Top::Limit(io::MAX_COEFFICIENT as f64);

/// A slider's upper end.
#[derive(Clone, Copy, Debug)]
enum Top {
    /// The scene file's bound: the slider ends there.
    Limit(f64),
    /// An end for convenience (the file allows more): raised to make room
    /// above a larger value.
    Soft(f64),
}

impl Top {
    /// The slider's end for a control whose value (or largest component) is `value`.
    fn end(self, value: f64) -> f64 {
        match self {
            Top::Limit(max) => max,
            Top::Soft(max) => room(max, value),
        }
    }
}

/// What kind of input a control is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Kind {
    /// A slider over `[min, max]` in `step`s (a float key).
    Number,
    /// A slider of whole numbers (an integer key).
    Integer,
    /// A checkbox.
    Bool,
    /// One of `options`.
    Choice,
    /// An RGB colour in [0, 1], a colour picker.
    Color,
    /// Three sliders (a position, a direction, or an RGB value beyond 1).
    Vec3,
}

/// One segment of a key path in the TOML document.
#[derive(Clone, Debug, PartialEq)]
enum Seg {
    Key(String),
    Index(usize),
}

/// Where a control's value goes.
#[derive(Clone, Debug, PartialEq)]
enum Target {
    /// One key.
    Key(Vec<Seg>),
    /// `lights[i].attenuation`'s form: a name, or `{ c1, c2, c3 }` for "safe".
    AttenuationForm(usize),
    /// One constant of `lights[i].attenuation`, written when the form is "safe".
    AttenuationCoef(usize, &'static str),
    /// Whether the `[depth_cue]` table is written at all.
    DepthCueOn,
    /// `depth_cue.steepness`, written only with the sigmoid curve.
    Steepness,
}

/// A control of the page, as sent to it.
#[derive(Clone, Debug, Serialize)]
pub struct Control {
    /// Unique, stable: the dotted key path (`materials.gold.ka`).
    pub id: String,
    /// The folder it sits in (`Light 0`, `Material gold`).
    pub group: String,
    /// The label, with the lecture's symbol (`k_a`).
    pub label: String,
    /// The input.
    pub kind: Kind,
    /// The value the scene file gives (or its default).
    pub value: Json,
    /// Slider range.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min: Option<f64>,
    /// Slider range.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max: Option<f64>,
    /// Slider step.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub step: Option<f64>,
    /// The choices of a `Choice`.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub options: Vec<String>,
    /// A plot that depends on it: `attenuation` or `depth-cue`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub plot: Option<&'static str>,
    #[serde(skip)]
    target: Target,
}

/// The controls of a scene and the TOML they edit.
#[derive(Clone, Debug)]
pub struct Controls {
    base: Table,
    /// In page order.
    pub list: Vec<Control>,
}

fn get<'a>(t: &'a Table, path: &[&str]) -> Option<&'a Toml> {
    let (last, rest) = path.split_last()?;
    let mut table = t;
    for k in rest {
        table = table.get(*k)?.as_table()?;
    }
    table.get(*last)
}

fn num(v: Option<&Toml>) -> Option<f64> {
    match v? {
        Toml::Float(f) => Some(*f),
        Toml::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

fn triple(v: Option<&Toml>) -> Option<[f64; 3]> {
    let a = v?.as_array()?;
    if a.len() != 3 {
        return None;
    }
    let mut out = [0.0; 3];
    for (o, x) in out.iter_mut().zip(a) {
        *o = num(Some(x))?;
    }
    Some(out)
}

/// A slider's upper end: `max`, or room above a larger value.
fn room(max: f64, value: f64) -> f64 {
    if value.abs() * 1.5 > max {
        (value.abs() * 2.0).ceil()
    } else {
        max
    }
}

struct Builder {
    list: Vec<Control>,
    group: String,
}

impl Builder {
    fn push(
        &mut self,
        id: String,
        label: &str,
        kind: Kind,
        value: Json,
        target: Target,
    ) -> &mut Control {
        self.list.push(Control {
            id,
            group: self.group.clone(),
            label: label.to_string(),
            kind,
            value,
            min: None,
            max: None,
            step: None,
            options: Vec::new(),
            plot: None,
            target,
        });
        self.list.last_mut().expect("just pushed")
    }

    fn number(
        &mut self,
        path: &[Seg],
        label: &str,
        value: f64,
        min: f64,
        max: Top,
        step: f64,
    ) -> &mut Control {
        let c = self.push(
            id(path),
            label,
            Kind::Number,
            json!(value),
            Target::Key(path.to_vec()),
        );
        c.min = Some(min);
        c.max = Some(max.end(value));
        c.step = Some(step);
        c
    }

    fn integer(&mut self, path: &[Seg], label: &str, value: i64, min: i64, max: i64) {
        let c = self.push(
            id(path),
            label,
            Kind::Integer,
            json!(value),
            Target::Key(path.to_vec()),
        );
        c.min = Some(min as f64);
        c.max = Some(max as f64);
        c.step = Some(1.0);
    }

    fn boolean(&mut self, path: &[Seg], label: &str, value: bool) {
        self.push(
            id(path),
            label,
            Kind::Bool,
            json!(value),
            Target::Key(path.to_vec()),
        );
    }

    fn choice(&mut self, path: &[Seg], label: &str, value: &str, options: &[&str]) -> &mut Control {
        let c = self.push(
            id(path),
            label,
            Kind::Choice,
            json!(value),
            Target::Key(path.to_vec()),
        );
        c.options = options.iter().map(|s| s.to_string()).collect();
        c
    }

    fn color(&mut self, path: &[Seg], label: &str, value: [f64; 3]) -> &mut Control {
        self.push(
            id(path),
            label,
            Kind::Color,
            json!(value),
            Target::Key(path.to_vec()),
        )
    }

    fn vec3(
        &mut self,
        path: &[Seg],
        label: &str,
        value: [f64; 3],
        min: f64,
        max: Top,
        step: f64,
    ) -> &mut Control {
        let big = value.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let c = self.push(
            id(path),
            label,
            Kind::Vec3,
            json!(value),
            Target::Key(path.to_vec()),
        );
        c.min = Some(if min < 0.0 { -room(-min, big) } else { min });
        c.max = Some(max.end(big));
        c.step = Some(step);
        c
    }

    /// A "scalar or RGB" key: a slider when the file gives a scalar (or
    /// nothing), three when it gives a triple.
    fn coef(
        &mut self,
        v: Option<&Toml>,
        path: &[Seg],
        label: &str,
        default: f64,
        max: Top,
    ) -> &mut Control {
        match triple(v) {
            Some(rgb) => self.vec3(path, label, rgb, 0.0, max, 0.01),
            None => self.number(path, label, num(v).unwrap_or(default), 0.0, max, 0.01),
        }
    }
}

fn id(path: &[Seg]) -> String {
    path.iter()
        .map(|s| match s {
            Seg::Key(k) => k.clone(),
            Seg::Index(i) => i.to_string(),
        })
        .collect::<Vec<_>>()
        .join(".")
}

fn k(s: &str) -> Seg {
    Seg::Key(s.to_string())
}

fn str_or<'a>(v: Option<&'a Toml>, default: &'a str) -> &'a str {
    v.and_then(Toml::as_str).unwrap_or(default)
}

/// The names of a setting's values, as scene files spell them.
fn names<T: illume::Choice>() -> Vec<&'static str> {
    T::ALL.iter().map(|c| c.name()).collect()
}

/// The render and image settings: backend, shading, specular formula, samples, culling, shadows, mirror depth, background.
fn render_controls(b: &mut Builder, t: &Table) {
    let render = |key: &str| get(t, &["render", key]);
    b.choice(
        &[k("render"), k("backend")],
        "backend",
        str_or(render("backend"), "raster"),
        &names::<illume::scene::Backend>(),
    );
    b.choice(
        &[k("render"), k("shading")],
        "shading method",
        str_or(render("shading"), "phong"),
        &names::<illume::scene::Shading>(),
    );
    b.choice(
        &[k("render"), k("specular")],
        "specular formula",
        str_or(render("specular"), "phong"),
        &names::<illume::scene::SpecularModel>(),
    );
    let samples = num(get(t, &["image", "samples"])).unwrap_or(1.0) as i64;
    b.integer(
        &[k("image"), k("samples")],
        "samples per pixel",
        samples.clamp(1, MAX_SERVE_SAMPLES as i64),
        1,
        MAX_SERVE_SAMPLES as i64,
    );
    let flag = |key: &str, default: bool| render(key).and_then(Toml::as_bool).unwrap_or(default);
    b.boolean(
        &[k("render"), k("cull_backfaces")],
        "cull back faces",
        flag("cull_backfaces", true),
    );
    b.boolean(
        &[k("render"), k("shadows")],
        "shadows (trace)",
        flag("shadows", false),
    );
    let depth = num(render("max_depth")).unwrap_or(4.0) as i64;
    b.integer(
        &[k("render"), k("max_depth")],
        "mirror depth (trace)",
        depth.clamp(0, MAX_SERVE_DEPTH as i64),
        0,
        MAX_SERVE_DEPTH as i64,
    );
    let bg = triple(get(t, &["image", "background"])).unwrap_or([0.0; 3]);
    b.color(&[k("image"), k("background")], "background", bg);
}

/// A switch for each term of the model.
fn terms_controls(b: &mut Builder, t: &Table) {
    b.group = "Terms".into();
    for (key, label) in [
        ("ambient", "ambient I_a·k_a"),
        ("diffuse", "diffuse k_d·(N·L)"),
        ("specular", "specular k_s·(R·V)^n"),
        ("attenuation", "attenuation f_att(d)"),
        ("depth_cue", "depth cue s_o"),
        ("mirror", "mirror k_r (trace)"),
        ("emission", "emission k_e"),
    ] {
        let on = get(t, &["render", "terms", key])
            .and_then(Toml::as_bool)
            .unwrap_or(true);
        b.boolean(&[k("render"), k("terms"), k(key)], label, on);
    }
}

/// The ambient intensity I_a (not for a fitted ambient field).
fn ambient_controls(b: &mut Builder, t: &Table) {
    b.group = "Ambient".into();
    if get(t, &["ambient", "field"]).is_none() {
        b.coef(
            get(t, &["ambient", "intensity"]),
            &[k("ambient"), k("intensity")],
            "I_a",
            0.2,
            Top::Soft(1.0),
        );
    }
}

/// Depth cueing: on or off, z_f, z_b, s_f, s_b, I_dc, the curve and its steepness.
fn depth_cue_controls(b: &mut Builder, t: &Table) {
    b.group = "Depth cue".into();
    let cue = get(t, &["depth_cue"]).and_then(Toml::as_table);
    let far = num(get(t, &["camera", "far"])).unwrap_or(100.0);
    let cue_num = |key: &str, default: f64| cue.and_then(|c| num(c.get(key))).unwrap_or(default);
    b.push(
        "depth_cue.enabled".into(),
        "depth cueing",
        Kind::Bool,
        json!(cue.is_some()),
        Target::DepthCueOn,
    )
    .plot = Some("depth-cue");
    let front = cue_num("front", far * 0.1);
    let back = cue_num("back", far * 0.5);
    for (key, label, value, max, step) in [
        ("front", "z_f (front)", front, Top::Soft(far), 0.1),
        ("back", "z_b (back)", back, Top::Soft(far), 0.1),
        (
            "front_scale",
            "s_f",
            cue_num("front_scale", 1.0),
            COEFFICIENT,
            0.01,
        ),
        (
            "back_scale",
            "s_b",
            cue_num("back_scale", 0.0),
            COEFFICIENT,
            0.01,
        ),
    ] {
        b.number(&[k("depth_cue"), k(key)], label, value, 0.0, max, step)
            .plot = Some("depth-cue");
    }
    let dc_color = cue.and_then(|c| triple(c.get("color"))).unwrap_or([0.0; 3]);
    b.color(&[k("depth_cue"), k("color")], "I_dc (colour)", dc_color);
    let curve = cue.map_or("linear", |c| str_or(c.get("curve"), "linear"));
    b.choice(
        &[k("depth_cue"), k("curve")],
        "curve",
        curve,
        &["linear", "sigmoid", "smoothstep"],
    )
    .plot = Some("depth-cue");
    let steep = cue_num("steepness", illume::scene::DEFAULT_SIGMOID_STEEPNESS as f64);
    let c = b.push(
        "depth_cue.steepness".into(),
        "steepness k (sigmoid)",
        Kind::Number,
        json!(steep),
        Target::Steepness,
    );
    c.min = Some(0.5);
    c.max = Some(Top::Soft(40.0).end(steep));
    c.step = Some(0.5);
    c.plot = Some("depth-cue");
}

/// Each light's position or direction, I_p and attenuation.
fn lights_controls(b: &mut Builder, t: &Table) {
    let lights = get(t, &["lights"])
        .and_then(Toml::as_array)
        .cloned()
        .unwrap_or_default();
    for (i, light) in lights.iter().enumerate() {
        let Some(l) = light.as_table() else { continue };
        b.group = format!("Light {i}");
        let base = [k("lights"), Seg::Index(i)];
        let path = |key: &str| [base[0].clone(), base[1].clone(), k(key)];
        let directional = str_or(l.get("kind"), "point") == "directional";
        if directional {
            let d = triple(l.get("direction")).unwrap_or([0.0, -1.0, 0.0]);
            b.vec3(
                &path("direction"),
                "direction",
                d,
                -1.0,
                Top::Soft(1.0),
                0.01,
            );
        } else {
            let p = triple(l.get("position")).unwrap_or([0.0; 3]);
            b.vec3(
                &path("position"),
                "position",
                p,
                -10.0,
                Top::Soft(10.0),
                0.05,
            );
        }
        b.coef(
            l.get("intensity"),
            &path("intensity"),
            "I_p",
            1.0,
            Top::Soft(2.0),
        );
        if directional {
            continue;
        }
        let att = l.get("attenuation");
        let (form, coefs) = match att {
            Some(Toml::String(s)) => (s.as_str(), Table::new()),
            Some(Toml::Table(c)) => ("safe", c.clone()),
            _ => ("none", Table::new()),
        };
        let c = b.push(
            id(&path("attenuation")),
            "f_att(d)",
            Kind::Choice,
            json!(form),
            Target::AttenuationForm(i),
        );
        c.options = ["none", "inverse", "inverse-square", "safe"]
            .map(String::from)
            .to_vec();
        c.plot = Some("attenuation");
        for (name, default, max, step) in [
            ("c1", 1.0, 4.0, 0.01),
            ("c2", 0.0, 1.0, 0.001),
            ("c3", 0.0, 1.0, 0.001),
        ] {
            let value = num(coefs.get(name)).unwrap_or(default);
            let c = b.push(
                format!("lights.{i}.attenuation.{name}"),
                name,
                Kind::Number,
                json!(value),
                Target::AttenuationCoef(i, name),
            );
            c.min = Some(0.0);
            c.max = Some(Top::Soft(max).end(value));
            c.step = Some(step);
            c.plot = Some("attenuation");
        }
    }
}

/// Each material's colour and coefficients.
fn materials_controls(b: &mut Builder, t: &Table) {
    let materials = get(t, &["materials"])
        .and_then(Toml::as_table)
        .cloned()
        .unwrap_or_default();
    for (name, m) in &materials {
        let Some(m) = m.as_table() else { continue };
        b.group = format!("Material {name}");
        let path = |key: &str| [k("materials"), k(name), k(key)];
        b.color(
            &path("color"),
            "colour O_d",
            triple(m.get("color")).unwrap_or([1.0; 3]),
        );
        b.coef(m.get("ka"), &path("ka"), "k_a", 0.2, COEFFICIENT);
        b.coef(m.get("kd"), &path("kd"), "k_d", 0.8, COEFFICIENT);
        b.coef(m.get("ks"), &path("ks"), "k_s", 0.0, COEFFICIENT);
        let sc = triple(m.get("specular_color")).unwrap_or([1.0; 3]);
        b.color(&path("specular_color"), "specular colour", sc);
        b.number(
            &path("shininess"),
            "n (shininess)",
            num(m.get("shininess")).unwrap_or(32.0),
            0.0,
            Top::Soft(200.0),
            1.0,
        );
        b.coef(
            m.get("mirror"),
            &path("mirror"),
            "k_r (mirror, trace)",
            0.0,
            COEFFICIENT,
        );
    }
}

impl Controls {
    /// The controls of a scene file's TOML (already known to parse as a scene),
    /// group by group.
    pub fn from_toml(base: Table) -> Controls {
        let mut b = Builder {
            list: Vec::new(),
            group: "Render".into(),
        };
        for group in [
            render_controls,
            terms_controls,
            ambient_controls,
            depth_cue_controls,
            lights_controls,
            materials_controls,
        ] {
            group(&mut b, &base);
        }
        Controls { base, list: b.list }
    }

    /// The scene file's TOML with `values` (`{ id: value }`, any subset of
    /// the controls) applied.
    pub fn apply(&self, values: &serde_json::Map<String, Json>) -> Result<Table, String> {
        let mut resolved: BTreeMap<&str, Json> = self
            .list
            .iter()
            .map(|c| (c.id.as_str(), c.value.clone()))
            .collect();
        for (key, value) in values {
            let control = self
                .list
                .iter()
                .find(|c| &c.id == key)
                .ok_or_else(|| format!("there is no control '{key}' in this scene"))?;
            check(control, value)?;
            resolved.insert(control.id.as_str(), value.clone());
        }
        let mut doc = self.base.clone();
        let cue_on = resolved
            .get("depth_cue.enabled")
            .and_then(Json::as_bool)
            .unwrap_or(false);
        let curve = resolved
            .get("depth_cue.curve")
            .and_then(Json::as_str)
            .unwrap_or("linear")
            .to_string();
        for c in &self.list {
            let v = &resolved[c.id.as_str()];
            match &c.target {
                Target::Key(path) => {
                    if matches!(path.first(), Some(Seg::Key(s)) if s == "depth_cue") && !cue_on {
                        continue;
                    }
                    set(&mut doc, path, to_toml(c.kind, v));
                }
                Target::AttenuationForm(i) => {
                    let form = v.as_str().unwrap_or("none");
                    let value = if form == "safe" {
                        let coef = |n: &str| {
                            resolved[format!("lights.{i}.attenuation.{n}").as_str()]
                                .as_f64()
                                .unwrap_or(0.0)
                        };
                        Toml::Table(Table::from_iter(
                            ["c1", "c2", "c3"].map(|n| (n.to_string(), Toml::Float(coef(n)))),
                        ))
                    } else {
                        Toml::String(form.to_string())
                    };
                    set(
                        &mut doc,
                        &[k("lights"), Seg::Index(*i), k("attenuation")],
                        value,
                    );
                }
                Target::AttenuationCoef(..) => {}
                Target::DepthCueOn => {
                    if !cue_on {
                        doc.remove("depth_cue");
                    }
                }
                Target::Steepness => {
                    if cue_on {
                        let path = [k("depth_cue"), k("steepness")];
                        if curve == "sigmoid" {
                            set(&mut doc, &path, to_toml(c.kind, v));
                        } else if let Some(Toml::Table(t)) = doc.get_mut("depth_cue") {
                            t.remove("steepness");
                        }
                    }
                }
            }
        }
        Ok(doc)
    }
}

/// A scene file's TOML as text laid out as `docs/scene-format.md` writes it:
/// the tables in the reference's order, `[[lights]]` and `[[objects]]`
/// blocks, `[materials.NAME]` sections, and small tables (`attenuation`,
/// `sphere`, `transform`, `terms`) inline.
pub fn scene_text(doc: &Table) -> String {
    const ORDER: [&str; 8] = [
        "image",
        "camera",
        "render",
        "ambient",
        "depth_cue",
        "lights",
        "materials",
        "objects",
    ];
    let mut keys: Vec<&String> = doc.keys().collect();
    keys.sort_by_key(|k| ORDER.iter().position(|o| o == k).unwrap_or(ORDER.len()));
    let mut out = String::new();
    let lines = |out: &mut String, t: &Table| {
        for (k, v) in t {
            out.push_str(&format!("{} = {v}\n", key(k)));
        }
    };
    // Top-level values first: they cannot follow a table header.
    for k in &keys {
        let v = &doc[k.as_str()];
        if !matches!(v, Toml::Table(_)) && !is_table_array(v) {
            out.push_str(&format!("{} = {v}\n", key(k)));
        }
    }
    for k in keys {
        match &doc[k.as_str()] {
            Toml::Table(t) if k == "materials" && t.values().all(|v| v.is_table()) => {
                for (name, m) in t {
                    out.push_str(&format!("\n[{}.{}]\n", key(k), key(name)));
                    lines(&mut out, m.as_table().expect("a table"));
                }
            }
            Toml::Table(t) => {
                out.push_str(&format!("\n[{}]\n", key(k)));
                lines(&mut out, t);
            }
            v if is_table_array(v) => {
                for item in v.as_array().expect("an array") {
                    out.push_str(&format!("\n[[{}]]\n", key(k)));
                    lines(&mut out, item.as_table().expect("a table"));
                }
            }
            _ => {}
        }
    }
    out
}

fn is_table_array(v: &Toml) -> bool {
    v.as_array()
        .is_some_and(|a| !a.is_empty() && a.iter().all(Toml::is_table))
}

/// A key, bare where TOML allows it, quoted otherwise.
fn key(k: &str) -> String {
    if !k.is_empty()
        && k.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    {
        k.to_string()
    } else {
        Toml::String(k.to_string()).to_string()
    }
}

/// Refuses a value of the wrong type for its control.
fn check(c: &Control, v: &Json) -> Result<(), String> {
    let finite = |x: &Json| x.as_f64().is_some_and(f64::is_finite);
    let ok = match c.kind {
        Kind::Number => finite(v),
        Kind::Integer => v.as_i64().is_some_and(|i| {
            i >= c.min.unwrap_or(0.0) as i64 && i <= c.max.unwrap_or(i64::MAX as f64) as i64
        }),
        Kind::Bool => v.is_boolean(),
        Kind::Choice => v.as_str().is_some_and(|s| c.options.iter().any(|o| o == s)),
        Kind::Color | Kind::Vec3 => v
            .as_array()
            .is_some_and(|a| a.len() == 3 && a.iter().all(finite)),
    };
    if ok {
        return Ok(());
    }
    let want = match c.kind {
        Kind::Number => "a finite number".to_string(),
        Kind::Integer => format!(
            "a whole number from {} to {}",
            c.min.unwrap_or(0.0),
            c.max.unwrap_or(0.0)
        ),
        Kind::Bool => "true or false".into(),
        Kind::Choice => format!("one of {}", c.options.join(", ")),
        Kind::Color | Kind::Vec3 => "an array of three finite numbers".into(),
    };
    Err(format!("'{}' must be {want}, not {v}", c.id))
}

fn to_toml(kind: Kind, v: &Json) -> Toml {
    match kind {
        Kind::Integer => Toml::Integer(v.as_i64().unwrap_or(0)),
        Kind::Bool => Toml::Boolean(v.as_bool().unwrap_or(false)),
        Kind::Choice => Toml::String(v.as_str().unwrap_or("").to_string()),
        Kind::Number => Toml::Float(v.as_f64().unwrap_or(0.0)),
        Kind::Color | Kind::Vec3 => Toml::Array(
            v.as_array()
                .map(|a| {
                    a.iter()
                        .map(|x| Toml::Float(x.as_f64().unwrap_or(0.0)))
                        .collect()
                })
                .unwrap_or_default(),
        ),
    }
}

/// Sets the key at `path`, creating tables on the way.
fn set(doc: &mut Table, path: &[Seg], value: Toml) {
    let Some((last, rest)) = path.split_last() else {
        return;
    };
    let mut cur: &mut Toml = match rest.first() {
        None => {
            if let Seg::Key(key) = last {
                doc.insert(key.clone(), value);
            }
            return;
        }
        Some(Seg::Key(first)) => doc
            .entry(first.clone())
            .or_insert_with(|| Toml::Table(Table::new())),
        Some(Seg::Index(_)) => return,
    };
    for seg in &rest[1..] {
        cur = match (seg, cur) {
            (Seg::Key(key), Toml::Table(t)) => t
                .entry(key.clone())
                .or_insert_with(|| Toml::Table(Table::new())),
            (Seg::Index(i), Toml::Array(a)) if *i < a.len() => &mut a[*i],
            _ => return,
        };
    }
    match (last, cur) {
        (Seg::Key(key), Toml::Table(t)) => {
            t.insert(key.clone(), value);
        }
        (Seg::Index(i), Toml::Array(a)) if *i < a.len() => a[*i] = value,
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn controls() -> Controls {
        Controls::from_toml(illume::io::DEFAULT_SCENE.parse().unwrap())
    }

    #[test]
    fn controls_cover_the_default_scene() {
        let c = controls();
        let ids: Vec<&str> = c.list.iter().map(|c| c.id.as_str()).collect();
        for id in [
            "render.backend",
            "image.samples",
            "render.terms.specular",
            "ambient.intensity",
            "depth_cue.front",
            "depth_cue.curve",
            "lights.0.position",
            "lights.0.attenuation",
            "lights.1.attenuation.c3",
            "materials.gold.ka",
            "materials.gold.shininess",
            "materials.gold.color",
        ] {
            assert!(ids.contains(&id), "{id} missing from {ids:?}");
        }
        let unique: std::collections::BTreeSet<_> = ids.iter().collect();
        assert_eq!(unique.len(), ids.len(), "ids are unique");
    }

    #[test]
    fn untouched_controls_keep_the_scene() {
        let c = controls();
        let doc = c.apply(&Default::default()).unwrap();
        let text = toml::to_string(&doc).unwrap();
        let a = illume::io::parse_scene(&text, "a".as_ref(), None).unwrap();
        let b = illume::io::parse_scene(illume::io::DEFAULT_SCENE, "b".as_ref(), None).unwrap();
        assert_eq!(a.materials, b.materials);
        assert_eq!(a.lights, b.lights);
        assert_eq!(a.depth_cue, b.depth_cue);
        assert_eq!(a.render, b.render);
        assert_eq!(a.image, b.image);
    }

    #[test]
    fn values_reach_their_keys() {
        let c = controls();
        let values: serde_json::Map<String, Json> = serde_json::from_str(
            r#"{"materials.gold.ka": 0.1, "lights.0.attenuation": "inverse",
                "lights.1.attenuation.c2": 0.5, "depth_cue.curve": "sigmoid",
                "depth_cue.steepness": 4.0, "render.terms.diffuse": false,
                "image.samples": 2}"#,
        )
        .unwrap();
        let doc = c.apply(&values).unwrap();
        let s =
            illume::io::parse_scene(&toml::to_string(&doc).unwrap(), "a".as_ref(), None).unwrap();
        let gold = s.materials.iter().find(|m| m.name == "gold").unwrap();
        assert!((gold.ka.x - 0.1 * 0.95).abs() < 1e-6);
        assert_eq!(
            match &s.lights[0] {
                illume::scene::Light::Point { attenuation, .. } => *attenuation,
                _ => unreachable!(),
            },
            illume::scene::Attenuation::Inverse
        );
        match &s.lights[1] {
            illume::scene::Light::Point { attenuation, .. } => assert_eq!(
                *attenuation,
                illume::scene::Attenuation::Safe {
                    c1: 1.0,
                    c2: 0.5,
                    c3: 0.002
                }
            ),
            _ => unreachable!(),
        }
        assert_eq!(
            s.depth_cue.unwrap().curve,
            illume::scene::DepthCueCurve::Sigmoid { steepness: 4.0 }
        );
        assert!(!s.render.terms.diffuse);
        assert_eq!(s.image.samples, 2);
        let off: serde_json::Map<String, Json> =
            serde_json::from_str(r#"{"depth_cue.enabled": false}"#).unwrap();
        assert!(!c.apply(&off).unwrap().contains_key("depth_cue"));
    }

    #[test]
    fn scene_text_reads_back_as_the_same_document() {
        let c = controls();
        let doc = c.apply(&Default::default()).unwrap();
        let text = scene_text(&doc);
        assert!(text.contains("[[lights]]") && text.contains("[materials.gold]"));
        assert!(
            text.contains("attenuation = { c1 = 1.0, c2 = 0.02, c3 = 0.002 }"),
            "{text}"
        );
        let back: Table = text.parse().unwrap();
        assert_eq!(back, doc);
        let mut odd = Table::new();
        odd.insert(
            "materials".into(),
            Toml::Table(Table::from_iter([(
                "two words".to_string(),
                Toml::Table(Table::from_iter([("ka".to_string(), Toml::Float(0.5))])),
            )])),
        );
        assert_eq!(scene_text(&odd).parse::<Table>().unwrap(), odd);
    }

    /// Every slider's two ends, each written into the scene alone (with
    /// what makes its key count: the depth cue on, the sigmoid curve, the
    /// "safe" attenuation form), load. Where the loader relates two keys
    /// rather than bounding one (front < back), the partner is moved aside.
    #[test]
    fn every_slider_end_loads() {
        let rich = r#"
[image]
width = 64
height = 48
[ambient]
intensity = [0.2, 0.2, 0.3]
[depth_cue]
front = 2.0
back = 8.0
front_scale = 0.9
[[lights]]
position = [1.0, 2.0, 3.0]
intensity = [1.5, 1.0, 1.0]
attenuation = { c1 = 1.0, c2 = 0.1, c3 = 0.01 }
[[lights]]
kind = "directional"
direction = [0.0, -1.0, 0.0]
intensity = 0.5
[materials.a]
ka = [0.3, 0.3, 0.4]
kd = 0.8
ks = [0.5, 0.5, 0.5]
mirror = 0.9
shininess = 300.0
[[objects]]
sphere = { center = [0.0, 0.0, 0.0], radius = 1.0 }
material = "a"
"#;
        let mut checked = 0;
        for text in [illume::io::DEFAULT_SCENE, rich] {
            let c = Controls::from_toml(text.parse().unwrap());
            let find = |id: &str| c.list.iter().find(|c| c.id == id);
            for control in &c.list {
                let (Some(min), Some(max)) = (control.min, control.max) else {
                    continue;
                };
                for end in [min, max] {
                    let value = match control.kind {
                        Kind::Integer => json!(end as i64),
                        Kind::Vec3 => json!([end, end, end]),
                        _ => json!(end),
                    };
                    let mut values = serde_json::Map::new();
                    values.insert(control.id.clone(), value);
                    values.insert("depth_cue.enabled".into(), json!(true));
                    if control.id == "depth_cue.steepness" {
                        values.insert("depth_cue.curve".into(), json!("sigmoid"));
                    }
                    if let Some((form, _)) = control.id.rsplit_once('.')
                        && form.ends_with(".attenuation")
                    {
                        values.insert(form.into(), json!("safe"));
                    }
                    let partner = |id: &str| find(id).and_then(|p| p.value.as_f64()).unwrap();
                    if control.id == "depth_cue.front" {
                        values.insert(
                            "depth_cue.back".into(),
                            json!(partner("depth_cue.back").max(end + 1.0)),
                        );
                    }
                    if control.id == "depth_cue.back" {
                        values.insert(
                            "depth_cue.front".into(),
                            json!(partner("depth_cue.front").min(end - 1.0)),
                        );
                    }
                    let doc = c.apply(&values).unwrap();
                    let edited = scene_text(&doc);
                    if let Err(e) = illume::io::parse_scene(&edited, "edited".as_ref(), None) {
                        panic!("{} = {end} (the slider's end) is refused: {e}", control.id);
                    }
                    checked += 1;
                }
            }
            // The bounded ones end at the bound, whatever the file's value.
            for id in [
                "materials.a.kd",
                "materials.gold.kd",
                "depth_cue.front_scale",
                "materials.a.mirror",
            ] {
                if let Some(control) = find(id) {
                    assert_eq!(control.max, Some(1.0), "{id}");
                }
            }
            if let Some(ka) = find("materials.a.ka") {
                assert_eq!((ka.kind, ka.max), (Kind::Vec3, Some(1.0)));
            }
        }
        assert!(checked > 60, "{checked} ends checked");
    }

    #[test]
    fn bad_values_are_refused() {
        let c = controls();
        for (body, says) in [
            (r#"{"nope": 1}"#, "no control"),
            (r#"{"image.samples": 17}"#, "whole number"),
            (r#"{"render.backend": "gpu"}"#, "one of"),
            (r#"{"materials.gold.color": [1, 2]}"#, "three"),
            (r#"{"render.terms.diffuse": 1}"#, "true or false"),
            (r#"{"materials.gold.ka": "x"}"#, "finite"),
        ] {
            let values: serde_json::Map<String, Json> = serde_json::from_str(body).unwrap();
            let e = c.apply(&values).unwrap_err();
            assert!(e.contains(says), "{body}: {e}");
        }
    }
}
