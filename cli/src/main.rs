//! The `illume` command line: the only place that knows every module. The
//! renderer is the `illume` library (core/); the front ends' own parts live
//! here: batch manifests, the gallery, the web server and PNG plots.

mod batch;
mod exhausted;
mod gallery;
mod plot_png;
mod serve;

use anyhow::{Context, Result};
use clap::{Args, Parser, Subcommand};
use illume::film::Encoding;
use illume::io::{self, ImageFormat};
use illume::memory;
use illume::scene::{Aov, Backend, Overrides, Scene, Shading, SpecularModel, TermOverrides};
use illume::{Choice, Progress};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// illume renders scenes with the classic illumination model: ambient,
/// diffuse and specular light from point and directional sources, with
/// distance attenuation and depth cueing, by z-buffer rasterization or ray
/// tracing.
#[derive(Parser)]
#[command(name = "illume", version, about, long_about = None)]
#[command(
    after_help = "Start with `illume render` (the embedded default scene, written to illume.png),\n\
then `illume render scenes/spheres.toml -o spheres.png`. Scene keys: docs/scene-format.md."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,

    /// Print errors as JSON, one object a line on stderr: file, line, column,
    /// key, message, fix, kind (docs/exit-codes.md); warnings too, with
    /// `"level": "warning"`.
    #[arg(long, global = true)]
    json_errors: bool,

    /// Refuse a mesh, material or texture file that illume would repair with
    /// a warning (exit 2, the warning's file and line), for validating assets.
    #[arg(long, global = true)]
    strict: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene file (or the embedded default scene) to a PNG, PFM or OpenEXR image.
    Render(RenderArgs),
    /// Explain one pixel: what each sample hit and every term of the model there.
    Explain(ExplainArgs),
    /// Render every job of a JSON-lines manifest, or one shard of it (docs/batch.md).
    Batch(BatchArgs),
    /// Plot f_att(d), the depth cue s_o(z), or one scanline's intensity, as SVG or PNG.
    Plot(PlotArgs),
    /// Render the eight built-in demonstrations, their plots and an index.html.
    Gallery(GalleryArgs),
    /// Fit an ambient field to measured samples and print it as a scene's `[ambient]` table.
    FitAmbient(FitAmbientArgs),
    /// A local web page: change the scene with sliders, explain a pixel, save the scene.
    Serve(ServeArgs),
}

#[derive(Args)]
struct ServeArgs {
    /// The scene file (TOML). Without it, the embedded default scene.
    scene: Option<PathBuf>,

    /// The port to listen on (0: any free port; the URL printed says which).
    #[arg(long, default_value_t = 8000)]
    port: u16,

    /// The address to listen on. Anything but a loopback address lets other
    /// machines see the page (a warning is printed).
    #[arg(long, default_value = "127.0.0.1")]
    host: std::net::IpAddr,
}

#[derive(Args)]
struct FitAmbientArgs {
    /// The samples: CSV with the header x,y,z,r,g,b, one measurement a line.
    samples: PathBuf,

    /// The polynomial: linear (4 coefficients a channel) or quadratic (10).
    #[arg(long, value_parser = choice::<illume::illumination::FitKind>())]
    fit: illume::illumination::FitKind,
}

#[derive(Args)]
struct BatchArgs {
    /// The manifest: one JSON object a line, `{"scene": "a.toml", ...overrides}`
    /// or `{"mesh": "m.obj", "views": 8}`; paths relative to the manifest.
    manifest: PathBuf,

    /// The folder for default outputs (`<k>.png`, `<k>-<view>.png`) and
    /// report.jsonl [default: the manifest's folder].
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,

    /// Render only shard I of N: the jobs k with k mod N = I
    /// [default: from SLURM_ARRAY_TASK_ID, or JOB_COMPLETION_INDEX with --shards].
    #[arg(long, value_name = "I/N")]
    shard: Option<String>,

    /// The number of shards, with the index from JOB_COMPLETION_INDEX (Kubernetes).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    shards: Option<u32>,

    /// Render jobs whose outputs exist too.
    #[arg(long)]
    force: bool,

    /// Let a job's `output` be an absolute path or climb out of the output
    /// folder with `..` (refused by default: a manifest from someone else
    /// must not overwrite your files).
    #[arg(long)]
    allow_outside_out: bool,

    /// No progress bar and no summary.
    #[arg(short, long)]
    quiet: bool,
}

#[derive(Args)]
struct RenderArgs {
    /// The scene file (TOML). Without it, the embedded default scene is rendered.
    /// A mesh file (.obj, .ply) renders on its own: automatic camera, default lights.
    scene: Option<PathBuf>,

    /// The output image: .png (8-bit), .pfm or .exr (linear floats, unclamped);
    /// `-` writes it to standard output (PNG unless --format says otherwise).
    #[arg(short, long, default_value = "illume.png")]
    output: PathBuf,

    /// The output's format, whatever its name says (needed for `-o -` to write PFM or EXR).
    #[arg(long, value_parser = choice::<ImageFormat>())]
    format: Option<ImageFormat>,

    #[command(flatten)]
    settings: SettingArgs,

    /// Term images to write beside the output, comma-separated: ambient,
    /// diffuse, specular, mirror, emission, normal, depth, depth-cue, albedo,
    /// object-id (or `all`); `out.png` gets `out.ambient.png`, …
    #[arg(long, value_delimiter = ',', value_parser = parse_aov)]
    aov: Vec<AovChoice>,

    /// Print the time of each stage, triangle and pixel counts, and peak memory.
    #[arg(long)]
    stats: bool,

    /// Render this many times and report the median render (its time and, with --stats, its
    /// stage times) for benchmarking.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=1000))]
    repeat: u32,

    /// No progress bar.
    #[arg(short, long)]
    quiet: bool,

    /// Refuse a render whose estimated memory exceeds SIZE (e.g. 512M, 2G;
    /// K, M, G, T are powers of 1024) [default: the machine's available memory].
    #[arg(long, value_name = "SIZE", value_parser = parse_size)]
    max_memory: Option<u64>,
}

/// A size in bytes: a number with an optional K, M, G or T (powers of 1024,
/// an optional `B` or `iB` after it).
/// A clap parser for one of the core's [`Choice`]s: its names, with their help.
fn choice<T: Choice>() -> impl clap::builder::TypedValueParser<Value = T> {
    use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser as _};
    PossibleValuesParser::new(
        T::ALL
            .iter()
            .map(|c| PossibleValue::new(c.name()).help(c.help())),
    )
    .map(|name| T::from_name(&name).expect("clap passes only the possible values"))
}

fn parse_size(s: &str) -> Result<u64, String> {
    let t = s.trim();
    let t = t
        .strip_suffix("iB")
        .or_else(|| t.strip_suffix('B'))
        .unwrap_or(t);
    let (number, unit) = match t.char_indices().last() {
        Some((i, c)) if c.is_ascii_alphabetic() => (&t[..i], c.to_ascii_uppercase()),
        _ => (t, ' '),
    };
    let scale: u64 = match unit {
        ' ' => 1,
        'K' => 1 << 10,
        'M' => 1 << 20,
        'G' => 1 << 30,
        'T' => 1 << 40,
        _ => return Err(format!("'{s}' is not a size; write e.g. 512M or 2G")),
    };
    match number.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok((v * scale as f64) as u64),
        _ => Err(format!("'{s}' is not a size; write e.g. 512M or 2G")),
    }
}

#[derive(Args)]
struct ExplainArgs {
    /// The scene file (TOML). Without it, the embedded default scene.
    scene: Option<PathBuf>,

    /// The pixel to explain, `X,Y` from the top-left corner (0,0).
    #[arg(long, value_parser = parse_pixel)]
    pixel: (u32, u32),

    /// Print one JSON object (SPEC §4) instead of text.
    #[arg(long)]
    json: bool,

    #[command(flatten)]
    settings: SettingArgs,
}

/// One `--aov` item: a term image, or all of them.
#[derive(Clone, Copy)]
enum AovChoice {
    One(Aov),
    All,
}

fn parse_aov(s: &str) -> Result<AovChoice, String> {
    if s == "all" {
        return Ok(AovChoice::All);
    }
    Aov::ALL
        .iter()
        .find(|a| a.name() == s)
        .map(|&a| AovChoice::One(a))
        .ok_or_else(|| {
            let names: Vec<&str> = Aov::ALL.iter().map(|a| a.name()).collect();
            format!("'{s}' is not a term image; use {} or all", names.join(", "))
        })
}

fn parse_pixel(s: &str) -> Result<(u32, u32), String> {
    let (x, y) = s
        .split_once(',')
        .ok_or_else(|| format!("'{s}' is not X,Y (e.g. --pixel 320,240)"))?;
    let n = |v: &str| {
        v.trim()
            .parse::<u32>()
            .map_err(|_| format!("'{v}' is not a pixel coordinate (a whole number ≥ 0)"))
    };
    Ok((n(x)?, n(y)?))
}

/// The scene settings a command line may change (both `render` and `explain`).
#[derive(Args)]
struct SettingArgs {
    /// Visible-surface backend.
    #[arg(long, value_parser = choice::<Backend>())]
    backend: Option<Backend>,

    /// Shading method: once per polygon, per vertex, or per pixel.
    #[arg(long, value_parser = choice::<Shading>())]
    shading: Option<Shading>,

    /// Samples per pixel (antialiasing).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=256))]
    samples: Option<u32>,

    /// Image width in pixels.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=16384))]
    width: Option<u32>,

    /// Image height in pixels.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=16384))]
    height: Option<u32>,

    /// Cull back faces (the default).
    #[arg(long, overrides_with = "no_cull")]
    cull: bool,
    /// Draw back faces too (lit from their own side).
    #[arg(long)]
    no_cull: bool,

    /// Specular formula: Phong (R·V) or Blinn–Phong (N·H).
    #[arg(long, value_parser = choice::<SpecularModel>())]
    specular: Option<SpecularModel>,

    /// Cast shadow rays (ray tracer).
    #[arg(long, overrides_with = "no_shadows")]
    shadows: bool,
    /// No shadows (the classic model; the default).
    #[arg(long)]
    no_shadows: bool,

    /// Mirror recursion depth (ray tracer).
    #[arg(long, value_parser = clap::value_parser!(u32).range(0..=64))]
    max_depth: Option<u32>,

    /// Switch off the ambient term.
    #[arg(long)]
    no_ambient: bool,
    /// Switch off the diffuse term.
    #[arg(long)]
    no_diffuse: bool,
    /// Switch off the specular term.
    #[arg(long)]
    no_specular: bool,
    /// Switch off distance attenuation (f_att = 1).
    #[arg(long)]
    no_attenuation: bool,
    /// Switch off depth cueing.
    #[arg(long)]
    no_depth_cue: bool,
    /// Switch off mirror reflection (ray tracer).
    #[arg(long)]
    no_mirror: bool,
    /// Switch off emission (k_e).
    #[arg(long)]
    no_emission: bool,

    /// Encode the PNG with the sRGB curve instead of the direct mapping (0.5 → 128).
    #[arg(long)]
    srgb: bool,
}

fn main() {
    return_freed_memory();
    handle_signals();
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            // Help and --version go to stdout with exit 0; usage errors exit 2.
            if e.use_stderr() && std::env::args_os().any(|a| a == "--json-errors") {
                JSON_ERRORS.store(true, Ordering::Relaxed);
                let text = e.to_string();
                let text = text.trim().trim_start_matches("error: ");
                let (message, fix) = text.split_once("\n").unwrap_or((text, ""));
                report(&bad_input(message.trim(), fix.trim()));
                std::process::exit(2);
            }
            e.exit();
        }
    };
    JSON_ERRORS.store(cli.json_errors, Ordering::Relaxed);
    STRICT.store(cli.strict, Ordering::Relaxed);
    let result = match cli.command {
        Command::Render(args) => render(args),
        Command::Explain(args) => explain(args),
        Command::Batch(args) => std::process::exit(batch(args)),
        Command::Plot(args) => plot(args),
        Command::Gallery(args) => gallery(args),
        Command::FitAmbient(args) => fit_ambient(&args),
        Command::Serve(args) => serve(args),
    };
    if let Err(e) = result {
        report(&e);
        std::process::exit(exit_code(&e));
    }
}

/// Whether errors are printed as JSON (`--json-errors`).
static JSON_ERRORS: AtomicBool = AtomicBool::new(false);
/// Whether warnings are errors (`--strict`).
static STRICT: AtomicBool = AtomicBool::new(false);

/// Prints a warning of an input file on stderr (`-q` does not hide it): as
/// `warning: FILE:LINE: …`, or with `--json-errors` as one JSON object.
fn say_warning(w: &io::Warning) -> String {
    if JSON_ERRORS.load(Ordering::Relaxed) {
        w.to_json().to_string()
    } else {
        format!("warning: {w}")
    }
}

/// The scene's warnings: printed, or under `--strict` the first one as the
/// error (exit 2).
fn report_warnings(scene: &Scene) -> Result<()> {
    if STRICT.load(Ordering::Relaxed)
        && let Some(first) = scene.warnings.first()
    {
        return Err(io::FileError::from(first).into());
    }
    for w in &scene.warnings {
        eprintln!("{}", say_warning(w));
    }
    Ok(())
}

/// An error of the command line itself, or of an output, with its fix. Input
/// files report a [`io::FileError`] instead.
#[derive(Debug)]
struct CliError {
    /// Bad input (exit 2), or a failure (exit 1).
    bad_input: bool,
    /// The file concerned, if any (an output).
    file: Option<PathBuf>,
    message: String,
    fix: String,
}

impl std::fmt::Display for CliError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.message)?;
        if !self.fix.is_empty() {
            write!(f, "\n  fix: {}", self.fix)?;
        }
        Ok(())
    }
}

impl std::error::Error for CliError {}

/// A bad command line (exit 2).
fn bad_input(message: impl Into<String>, fix: impl Into<String>) -> anyhow::Error {
    anyhow::Error::new(CliError {
        bad_input: true,
        file: None,
        message: message.into(),
        fix: fix.into(),
    })
}

/// The exit code of SPEC §4 for an error: 2 for bad input (the command line,
/// or any input file: every [`io::FileError`]), 1 for any other failure.
fn exit_code(e: &anyhow::Error) -> i32 {
    let bad = e.chain().any(|c| {
        c.downcast_ref::<io::FileError>()
            .is_some_and(|f| f.kind != io::ErrorKind::Memory)
            || c.downcast_ref::<CliError>().is_some_and(|c| c.bad_input)
    });
    if bad { 2 } else { 1 }
}

/// Prints an error on stderr: as text (`error: …` and a `fix:` line), or
/// with `--json-errors` as one JSON object on one line.
fn report(e: &anyhow::Error) {
    if !JSON_ERRORS.load(Ordering::Relaxed) {
        eprintln!("error: {e:#}");
        return;
    }
    let object = if let Some(f) = e.chain().find_map(|c| c.downcast_ref::<io::FileError>()) {
        serde_json::json!({
            "file": f.path.display().to_string(),
            "line": f.line,
            "column": null,
            "key": null,
            "message": f.message,
            "fix": (!f.fix.is_empty()).then_some(&f.fix),
            "kind": f.kind.name(),
        })
    } else {
        let text = format!("{e:#}");
        let (message, fix) = match text.split_once("\n  fix: ") {
            Some((m, f)) => (m.to_string(), Some(f.to_string())),
            None => (text.clone(), None),
        };
        let cli = e.chain().find_map(|c| c.downcast_ref::<CliError>());
        serde_json::json!({
            "file": cli.and_then(|c| c.file.as_ref()).map(|p| p.display().to_string()),
            "line": null,
            "column": null,
            "key": null,
            "message": message,
            "fix": fix,
            "kind": if exit_code(e) == 2 { "usage" } else { "failure" },
        })
    };
    eprintln!("{object}");
}

/// SIGINT and SIGTERM: remove every partial output file, then exit with
/// 128 + the signal's number (130, 143), from a thread of its own.
/// Buffers over 1 MiB get mappings of their own, so what loading frees (the
/// parsed pieces of a large mesh file, the builder's arrays) goes back to the
/// system instead of staying in glibc's arenas while the frame renders: the
/// 10M-triangle torus peaks at 566 MiB instead of 626 (bench/RESULTS.md).
fn return_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only changes a threshold of the allocator; it is called
    // before any other thread exists.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 1 << 20);
    }
}

/// For a process that renders more than one frame (`--repeat`): buffers up
/// to 256 MiB come from the allocator's heap and what a frame frees stays
/// there for the next, instead of being unmapped and faulted in again (the
/// kernel zeroing every page): on the dragon at 1920×1080 the page faults
/// were a fifth of a repeated frame's time. Called after the scene is
/// loaded, so that the load still gives back what it frees.
fn keep_frame_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only changes thresholds of the allocator, which it
    // reads under its own locks.
    unsafe {
        // (A glibc that refuses a threshold above 32 MiB, as older ones do,
        // gets that.)
        if libc::mallopt(libc::M_MMAP_THRESHOLD, 256 << 20) == 0 {
            libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
        }
        libc::mallopt(libc::M_TRIM_THRESHOLD, 1 << 30);
    }
}

fn handle_signals() {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM]) else {
        return;
    };
    std::thread::spawn(move || {
        if let Some(signal) = signals.forever().next() {
            let _no_more_renames = io::remove_partial_files();
            std::process::exit(128 + signal);
        }
    });
}

impl SettingArgs {
    /// The scene settings this command line changes.
    fn overrides(&self) -> Overrides {
        let flag = |on: bool, off: bool| match (on, off) {
            (true, _) => Some(true),
            (_, true) => Some(false),
            _ => None,
        };
        let off = |no: bool| no.then_some(false);
        Overrides {
            width: self.width,
            height: self.height,
            samples: self.samples,
            encoding: self.srgb.then_some(Encoding::Srgb),
            backend: self.backend,
            shading: self.shading,
            specular: self.specular,
            cull_backfaces: flag(self.cull, self.no_cull),
            shadows: flag(self.shadows, self.no_shadows),
            max_depth: self.max_depth,
            terms: TermOverrides {
                ambient: off(self.no_ambient),
                diffuse: off(self.no_diffuse),
                specular: off(self.no_specular),
                attenuation: off(self.no_attenuation),
                depth_cue: off(self.no_depth_cue),
                mirror: off(self.no_mirror),
                emission: off(self.no_emission),
            },
            aovs: None,
        }
    }
}

fn render(args: RenderArgs) -> Result<()> {
    memory::set_limit(args.max_memory);
    let to_stdout = args.output == Path::new("-");
    if !to_stdout && args.output.is_dir() {
        return Err(output_error(io::OutputError {
            path: args.output.clone(),
            source: std::io::Error::from(std::io::ErrorKind::IsADirectory),
        }));
    }
    let format = match (args.format, to_stdout) {
        (Some(f), _) => f,
        (None, true) => ImageFormat::Png,
        (None, false) => ImageFormat::from_path(&args.output).ok_or_else(|| {
            bad_input(
                format!(
                    "cannot tell the image format of '{}'",
                    args.output.display()
                ),
                "name the output .png (8-bit), or .pfm or .exr (HDR floats), or give --format",
            )
        })?,
    };
    if to_stdout && std::io::stdout().is_terminal() {
        return Err(bad_input(
            "-o - writes the image to standard output, which is a terminal",
            "redirect it to a file or a pipe: illume render -o - > out.png",
        ));
    }
    // The output is created (as its temporary file) before anything is
    // loaded or rendered, so that a bad output path fails at once.
    let main_output = match to_stdout {
        true => None,
        false => Some(io::Outputs::create(&args.output, format).map_err(output_error)?),
    };

    let t_load = Instant::now();
    let mut scene = load(args.scene.as_deref(), &args.settings)?;
    // --aov adds term images as a manifest's "aovs" does.
    let aovs = args.aov.iter().flat_map(|choice| match choice {
        AovChoice::One(a) => std::slice::from_ref(a),
        AovChoice::All => &Aov::ALL[..],
    });
    Overrides {
        aovs: Some(aovs.copied().collect()),
        ..Overrides::default()
    }
    .apply(&mut scene);
    let load = t_load.elapsed();
    if !scene.render.aovs.is_empty() && to_stdout {
        return Err(bad_input(
            "term images (--aov) cannot go to standard output",
            "write to a file with -o out.png (the term images go beside it)",
        ));
    }
    let outputs = match main_output {
        Some(o) => Some(o.with_terms(&scene.render.aovs).map_err(output_error)?),
        None => None,
    };

    let estimate = memory::Estimate::of(&scene, Some(format));
    estimate.check(args.max_memory).map_err(|e| {
        anyhow::Error::new(CliError {
            bad_input: false,
            file: None,
            message: e.message,
            fix: if args.max_memory.is_some() {
                "render fewer pixels (--width, --height), fewer term images or a smaller mesh, \
                 or raise --max-memory if the estimate is too careful"
            } else {
                "render fewer pixels (--width, --height), fewer term images or a smaller mesh, \
                 or give the process more memory (ulimit -v, the job's memory request); \
                 --max-memory SIZE replaces the check's limit"
            }
            .to_string(),
        })
    })?;

    let pixels = scene.image.width as u64 * scene.image.height as u64;
    let work = pixels * scene.image.samples as u64 + scene.triangle_count() as u64 * 2;
    let show_bar = !args.quiet && std::io::stderr().is_terminal() && work > 3_000_000;
    let bar = Bar::new(show_bar);

    // Each render's time and counters: the statistics shown are the median
    // render's (its stage times with it), the image the last one's.
    if args.repeat > 1 {
        keep_frame_memory();
    }
    let mut runs = Vec::with_capacity(args.repeat as usize);
    let mut output = None;
    for _ in 0..args.repeat {
        // The last frame's film goes before the next is made (peak memory).
        drop(output.take());
        let t = Instant::now();
        let out = illume::render(&scene, &bar);
        runs.push((t.elapsed(), out.stats));
        output = Some(out);
    }
    bar.finish();
    let mut output = output.expect("at least one render");
    runs.sort_by_key(|r| r.0);
    let (render_time, median_stats) = runs[runs.len() / 2];
    output.stats = median_stats;
    let times: Vec<_> = runs.iter().map(|r| r.0).collect();

    let t_write = Instant::now();
    let aov_count = outputs.as_ref().map_or(0, io::Outputs::beside);
    match outputs {
        Some(outputs) => outputs.write(&output, &scene).map_err(output_error)?,
        None => {
            let mut stdout = std::io::stdout().lock();
            io::encode_image(&output.film, format, scene.image.encoding, &mut stdout)
                .and_then(|()| std::io::Write::flush(&mut stdout))
                .context("cannot write the image to standard output")?;
        }
    }
    let write = t_write.elapsed();
    if !args.quiet && !to_stdout {
        // What was written, for a user who did not name the file (-q hides it).
        let beside = match aov_count {
            0 => String::new(),
            1 => ", and 1 term image beside it".to_string(),
            n => format!(", and {n} term images beside it"),
        };
        eprintln!(
            "wrote {} ({} × {}, {:.2} s){beside}",
            io::printable(&args.output.display().to_string()),
            scene.image.width,
            scene.image.height,
            (t_load.elapsed()).as_secs_f64()
        );
    }

    if args.stats {
        let text = stats_text(
            &scene,
            &output,
            &estimate,
            [load, render_time, write],
            &times,
        );
        // With the image on standard output (`-o -`), the statistics go to stderr.
        use std::io::Write as _;
        let _ = if to_stdout {
            std::io::stderr().write_all(text.as_bytes())
        } else {
            std::io::stdout().write_all(text.as_bytes())
        };
    }
    Ok(())
}

/// An output that cannot be written, as the command line reports it (exit 1).
fn output_error(e: io::OutputError) -> anyhow::Error {
    anyhow::Error::new(CliError {
        bad_input: false,
        file: Some(e.path.clone()),
        message: e.message(),
        fix: e.fix(),
    })
}

/// The scene file (or the embedded default, or TOML on standard input for
/// `-`) with the command line's settings applied; its warnings said (or,
/// with --strict, refused) and what its backend cannot do warned about.
fn load(path: Option<&Path>, settings: &SettingArgs) -> Result<Scene> {
    let stdin = Path::new("-");
    let mut input = std::io::stdin().lock();
    let source = match path {
        None => io::Source::Default,
        Some(p) if p == stdin => io::Source::Reader {
            reader: &mut input,
            name: Path::new("<stdin>"),
        },
        Some(p) => io::Source::File(p),
    };
    let scene = io::load(source, &settings.overrides())?;
    report_warnings(&scene)?;
    for said in scene.unhonoured() {
        eprintln!("warning: {said}");
    }
    Ok(scene)
}

fn explain(args: ExplainArgs) -> Result<()> {
    let scene = load(args.scene.as_deref(), &args.settings)?;
    let (x, y) = args.pixel;
    let explanation = illume::explain(&scene, x, y).map_err(|e| {
        let fix = match e {
            illume::ExplainError::Outside { .. } => {
                "pick a pixel inside the image, or change --width/--height"
            }
            illume::ExplainError::Scene(_) => "fix the scene (a loaded scene is always valid)",
        };
        bad_input(e.to_string(), fix)
    })?;
    let text = if args.json {
        let mut t = serde_json::to_string_pretty(&explanation.to_json(&scene))?;
        t.push('\n');
        t
    } else {
        explanation.to_text(&scene)
    };
    use std::io::Write as _;
    let _ = std::io::stdout().write_all(text.as_bytes());
    Ok(())
}

/// `illume serve`: prints the URL, serves until Ctrl-C (exit 130) or SIGTERM
/// (exit 143); a scene that does not load exits 2.
fn serve(args: ServeArgs) -> Result<()> {
    use crate::serve::{Options, ServeError, Stop};
    if !args.host.is_loopback() {
        eprintln!(
            "warning: listening on {}, so other machines can reach this page and make the server render\n  fix: leave out --host to serve on 127.0.0.1 only",
            args.host
        );
    }
    let options = Options {
        scene: args.scene,
        addr: std::net::SocketAddr::new(args.host, args.port),
        strict: STRICT.load(Ordering::Relaxed),
        limits: crate::serve::Limits::from_env().map_err(anyhow::Error::msg)?,
    };
    let stop = crate::serve::run(&options, |addr, warnings| {
        use std::io::Write as _;
        for w in warnings {
            eprintln!("{}", say_warning(w));
        }
        let host = match addr.ip() {
            std::net::IpAddr::V6(ip) => format!("[{ip}]"),
            ip => ip.to_string(),
        };
        println!(
            "illume serve: http://{host}:{}/  (Ctrl-C stops it)",
            addr.port()
        );
        let _ = std::io::stdout().flush();
    });
    match stop {
        Ok(Stop::Interrupt) => std::process::exit(130),
        Ok(Stop::Terminate) => std::process::exit(143),
        Err(e @ (ServeError::Scene(_) | ServeError::Unsupported(_))) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
        Err(e) => anyhow::bail!(
            "cannot serve on {}:{}: {e}\n  fix: pick another port with --port N (0: any free port)",
            options.addr.ip(),
            options.addr.port()
        ),
    }
}

/// `illume fit-ambient`: prints the fitted field as TOML to paste into a
/// scene. A bad samples file exits with code 2.
fn fit_ambient(args: &FitAmbientArgs) -> Result<()> {
    let fit = io::fit_ambient_file(&args.samples, args.fit)?;
    let channels: Vec<Vec<f32>> = match &fit.field {
        illume::scene::AmbientField::Linear(c) => c.iter().map(|c| c.to_vec()).collect(),
        illume::scene::AmbientField::Quadratic(c) => c.iter().map(|c| c.to_vec()).collect(),
    };
    let list = |c: &[f32]| {
        let items: Vec<String> = c.iter().map(|&v| toml_f32(v)).collect();
        format!("[{}]", items.join(", "))
    };
    let r = &fit.residual;
    let text = format!(
        "[ambient]\nfield = {{ r = {}, g = {}, b = {} }}\n\
         # residual: RMS r {:.5}, g {:.5}, b {:.5}; max |error| r {:.5}, g {:.5}, b {:.5}; {} samples, {} fit\n",
        list(&channels[0]),
        list(&channels[1]),
        list(&channels[2]),
        r.rms.x,
        r.rms.y,
        r.rms.z,
        r.max_abs.x,
        r.max_abs.y,
        r.max_abs.z,
        r.samples,
        args.fit,
    );
    use std::io::Write as _;
    std::io::stdout()
        .write_all(text.as_bytes())
        .context("cannot write to standard output")
}

/// `v` as a TOML float that reads back as exactly `v`.
///
/// Rust's `{}` prints the shortest decimal that parses back to the same f32,
/// but TOML is read as f64 and then rounded to f32, which in rare cases near a
/// tie could land on the neighbour; then the f64 form, exact, is used. A
/// decimal point is added so that TOML reads a float, not an integer.
fn toml_f32(v: f32) -> String {
    let short = format!("{v}");
    let text = if short.parse::<f64>().map(|d| d as f32) == Ok(v) {
        short
    } else {
        format!("{}", v as f64)
    };
    if text.contains(['.', 'e', 'E']) {
        text
    } else {
        format!("{text}.0")
    }
}

/// `illume batch`: the exit code is 0 if every job succeeded or was skipped,
/// 1 if any failed (or the output folder cannot be written), 2 if the
/// manifest or the shard is malformed.
fn batch(args: BatchArgs) -> i32 {
    use crate::batch::{self, BatchError, JobStatus, Manifest, RunOptions, Shard};
    let manifest = match Manifest::load(&args.manifest) {
        Ok(m) => m,
        Err(e) => {
            report(&bad_input(e.to_string(), ""));
            return 2;
        }
    };
    let shard = match Shard::select(args.shard.as_deref(), args.shards, |v| {
        std::env::var(v).ok()
    }) {
        Ok((shard, _)) => shard,
        Err(e) => {
            report(&bad_input(e.to_string(), ""));
            return 2;
        }
    };
    let options = RunOptions {
        out_dir: args.out.unwrap_or_else(|| manifest.dir.clone()),
        shard,
        force: args.force,
        strict: STRICT.load(Ordering::Relaxed),
        allow_outside_out: args.allow_outside_out,
    };
    let total = batch::shard_jobs(&manifest, shard).len() as u64;
    let bar = (!args.quiet && std::io::stderr().is_terminal()).then(|| {
        let bar = indicatif::ProgressBar::new(total);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{spinner} jobs [{bar:40}] {pos}/{len} {rate} (eta {eta})",
            )
            .expect("valid template")
            .with_key(
                "rate",
                |state: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
                    let _ = write!(w, "{:.1} jobs/s", state.per_sec());
                },
            )
            .progress_chars("=> "),
        );
        bar
    });
    let say = |text: String| match &bar {
        Some(b) => b.suspend(|| eprintln!("{text}")),
        None => eprintln!("{text}"),
    };
    let on_job = |job: &batch::Job, report: &batch::JobReport| {
        for w in &report.warnings {
            say(say_warning(w));
        }
        if let (JobStatus::Failed, Some(error)) = (report.status, &report.error) {
            say(format!(
                "error: {}:{}: job {} failed: {error}",
                manifest.path.display(),
                job.line,
                job.index
            ));
        }
        if let Some(b) = &bar {
            b.inc(1);
        }
    };
    let result = batch::run(&manifest, &options, &on_job);
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    match result {
        Ok(s) => {
            if !args.quiet {
                eprintln!(
                    "shard {shard}: {} jobs, {} rendered, {} skipped, {} failed; {} mesh files parsed (report: {})",
                    s.jobs,
                    s.ok,
                    s.skipped,
                    s.failed,
                    s.mesh_loads,
                    options.out_dir.join(batch::REPORT_FILE).display()
                );
                if s.partials_removed > 0 {
                    eprintln!(
                        "removed {} temporary files that killed runs left beside the outputs",
                        s.partials_removed
                    );
                }
            }
            i32::from(s.failed > 0)
        }
        Err(e @ (BatchError::Manifest(_) | BatchError::Setting(_))) => {
            report(&bad_input(e.to_string(), ""));
            2
        }
        Err(e) => {
            report(&anyhow::anyhow!(e.to_string()));
            1
        }
    }
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1000.0
}

fn stats_text(
    scene: &Scene,
    out: &illume::RenderOutput,
    estimate: &memory::Estimate,
    [load, render, write]: [Duration; 3],
    all: &[Duration],
) -> String {
    let mut out_text = String::new();
    // Written in one piece at the end, ignoring a closed pipe (`illume … --stats | head`).
    macro_rules! outln {
        ($buf:expr, $($arg:tt)*) => {{
            use std::fmt::Write as _;
            let _ = writeln!($buf, $($arg)*);
        }};
    }
    let img = &scene.image;
    outln!(out_text, "illume statistics");
    outln!(
        out_text,
        "  load      {:10.1} ms  (scene and meshes)",
        ms(load)
    );
    let backend = scene.render.backend.name();
    outln!(out_text, "  render    {:10.1} ms  ({backend})", ms(render));
    out_text.push_str(&out.stats.to_string());
    if all.len() > 1 {
        outln!(
            out_text,
            "  renders   {:10}     min {:.1} ms, median {:.1} ms, max {:.1} ms",
            all.len(),
            ms(all[0]),
            ms(render),
            ms(*all.last().unwrap())
        );
    }
    outln!(out_text, "  write     {:10.1} ms", ms(write));
    outln!(
        out_text,
        "  pixels    {:10}     ({} × {}, {} sample{} each)",
        img.width as u64 * img.height as u64,
        img.width,
        img.height,
        img.samples,
        if img.samples == 1 { "" } else { "s" }
    );
    outln!(out_text, "  threads   {:10}", rayon::current_num_threads());
    let simd = if illume::simd::avx2() {
        "AVX2 (and AVX, SSE)"
    } else if illume::simd::sse() {
        "SSE"
    } else if illume::simd::simd_allowed() {
        "none on this CPU: scalar paths"
    } else {
        "scalar paths (ILLUME_SIMD=scalar)"
    };
    outln!(out_text, "  simd      {simd}");
    let load_peak = memory::load_peak();
    outln!(
        out_text,
        "  estimate  {:10.1} MiB  (the larger of load {:.1} MiB and render {:.1} MiB: {estimate})",
        load_peak.max(estimate.total()) as f64 / MIB,
        load_peak as f64 / MIB,
        estimate.total() as f64 / MIB,
    );
    if let Some(bytes) = memory::peak() {
        outln!(out_text, "  peak mem  {:10.1} MiB", bytes as f64 / MIB);
    }
    out_text
}

const MIB: f64 = (1 << 20) as f64;

/// An indicatif progress bar, or nothing.
struct Bar(Option<indicatif::ProgressBar>);

impl Bar {
    fn new(show: bool) -> Self {
        Bar(show.then(|| {
            let bar = indicatif::ProgressBar::new(0);
            bar.set_style(
                indicatif::ProgressStyle::with_template(
                    "{spinner} rendering [{bar:40}] {percent:>3}% {elapsed_precise} (eta {eta})",
                )
                .expect("valid template")
                .progress_chars("=> "),
            );
            bar
        }))
    }

    fn finish(&self) {
        if let Some(b) = &self.0 {
            b.finish_and_clear();
        }
    }
}

impl Progress for Bar {
    fn start(&self, total: u64) {
        if let Some(b) = &self.0 {
            b.set_length(total);
            b.set_position(0);
        }
    }

    fn advance(&self, done: u64) {
        if let Some(b) = &self.0 {
            b.inc(done);
        }
    }
}

/// What `illume plot` draws.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum PlotKind {
    /// f_att(d) of every point light, and the guard near d = 0.
    Attenuation,
    /// s_o(z) of the depth cue, beside the linear and sigmoid curves.
    DepthCue,
    /// The linear, unclamped R, G, B along one row of the rendered image.
    Scanline,
}

#[derive(Args)]
struct PlotArgs {
    /// What to plot.
    #[arg(value_enum)]
    kind: PlotKind,

    /// The scene file (TOML). Without it, the embedded default scene.
    scene: Option<PathBuf>,

    /// The output: .svg, or .png (the same chart rasterized).
    #[arg(short, long)]
    output: PathBuf,

    /// The image row for `scanline`, 0 at the top.
    #[arg(long, required_if_eq("kind", "scanline"))]
    row: Option<u32>,

    /// Shading method for `scanline` (overrides the scene's).
    #[arg(long, value_parser = choice::<Shading>())]
    shading: Option<Shading>,
}

/// `illume plot`: bad input (a scene, a row, an output name) exits 2.
fn plot(args: PlotArgs) -> Result<()> {
    use illume::plot;
    let bad_input = |message: String| -> ! {
        let (message, fix) = message.split_once("\n  fix: ").unwrap_or((&message, ""));
        report(&bad_input(message, fix));
        std::process::exit(2);
    };
    let ext = args
        .output
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let png = match ext.as_deref() {
        Some("svg") => false,
        Some("png") => true,
        _ => bad_input(format!(
            "cannot tell the plot format of '{}'\n  fix: name the output .svg or .png",
            args.output.display()
        )),
    };
    let (mut scene, name) = match &args.scene {
        Some(path) => match io::load_scene(path) {
            Ok(scene) => (scene, path.display().to_string()),
            Err(e) => return Err(e.into()),
        },
        None => (
            io::default_scene()?,
            "the embedded default scene".to_string(),
        ),
    };
    let chart = match args.kind {
        PlotKind::Attenuation => plot::scene_attenuation_chart(&scene, &name),
        PlotKind::DepthCue => plot::depth_cue_chart(&scene, &name)
            .unwrap_or_else(|e| bad_input(format!("{e}\n  fix: add a [depth_cue] table"))),
        PlotKind::Scanline => {
            let row = args.row.expect("clap requires --row for scanline");
            if row >= scene.image.height {
                bad_input(format!(
                    "--row {row} is outside the image, whose rows are 0 to {}\n  fix: give a row below the image height",
                    scene.image.height - 1
                ));
            }
            Overrides {
                shading: args.shading,
                ..Overrides::default()
            }
            .apply(&mut scene);
            let film = illume::render(&scene, &illume::NoProgress).film;
            plot::scanline_chart(&film, row, &name)?
        }
    };
    let svg = chart.to_svg();
    let bytes = if png {
        let image = plot_png::svg_to_png(&svg)?;
        if !image.has_text {
            eprintln!(
                "warning: no system font was found, so the PNG has no text\n  fix: install a font (apt-get install fonts-dejavu-core) or write .svg"
            );
        }
        image.bytes
    } else {
        svg.into_bytes()
    };
    std::fs::write(&args.output, bytes)
        .with_context(|| format!("cannot write '{}'", args.output.display()))?;
    Ok(())
}

#[derive(Args)]
struct GalleryArgs {
    /// The folder to write (created if missing).
    #[arg(default_value = "gallery")]
    dir: PathBuf,
}

/// `illume gallery`: the demonstrations of SPEC §7.
fn gallery(args: GalleryArgs) -> Result<()> {
    let t = Instant::now();
    let report = crate::gallery::write_gallery(&args.dir)
        .with_context(|| format!("cannot write the gallery to '{}'", args.dir.display()))?;
    println!(
        "wrote {} ({} images, {} plots) in {:.1} s",
        report.index.display(),
        report.images,
        report.plots,
        t.elapsed().as_secs_f64()
    );
    Ok(())
}
