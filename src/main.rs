//! The `illume` command line: the only place that knows every module.

use anyhow::{Context, Result, bail};
use clap::{Args, Parser, Subcommand};
use illume::film::Progress;
use illume::io::{self, ImageFormat};
use illume::scene::{Backend, Encoding, Overrides, Scene, Shading, SpecularModel, TermOverrides};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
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
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene file (or the embedded default scene) to a PNG or PFM image.
    Render(RenderArgs),
    /// Plot f_att(d), the depth cue s_o(z), or one scanline's intensity, as SVG or PNG.
    Plot(PlotArgs),
    /// Render the eight built-in demonstrations, their plots and an index.html.
    Gallery(GalleryArgs),
}

#[derive(Args)]
struct RenderArgs {
    /// The scene file (TOML). Without it, the embedded default scene is rendered.
    scene: Option<PathBuf>,

    /// The output image: .png (8-bit) or .pfm (linear floats, unclamped).
    #[arg(short, long, default_value = "illume.png")]
    output: PathBuf,

    /// Visible-surface backend.
    #[arg(long, value_enum)]
    backend: Option<Backend>,

    /// Shading method: once per polygon, per vertex, or per pixel.
    #[arg(long, value_enum)]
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
    #[arg(long, value_enum)]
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

    /// Print the time of each stage, triangle and pixel counts, and peak memory.
    #[arg(long)]
    stats: bool,

    /// Render this many times and report the median render time (benchmarking).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=1000))]
    repeat: u32,

    /// No progress bar.
    #[arg(short, long)]
    quiet: bool,
}

fn main() {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(args) => render(args),
        Command::Plot(args) => plot(args),
        Command::Gallery(args) => gallery(args),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

impl RenderArgs {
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
        }
    }
}

fn render(args: RenderArgs) -> Result<()> {
    let format = ImageFormat::from_path(&args.output).with_context(|| {
        format!(
            "cannot tell the image format of '{}'\n  fix: name the output .png (8-bit) or .pfm (HDR floats)",
            args.output.display()
        )
    })?;
    if let Some(dir) = args
        .output
        .parent()
        .filter(|d| !d.as_os_str().is_empty() && !d.is_dir())
    {
        {
            bail!(
                "the output folder '{}' does not exist\n  fix: create it, or write the image elsewhere with -o",
                dir.display()
            );
        }
    }

    let t_load = Instant::now();
    let mut scene = match &args.scene {
        Some(path) => io::load_scene(path)?,
        None => io::parse_scene(
            io::DEFAULT_SCENE,
            Path::new("<embedded default scene>"),
            None,
        )?,
    };
    args.overrides().apply(&mut scene);
    let load = t_load.elapsed();

    let pixels = scene.image.width as u64 * scene.image.height as u64;
    let work = pixels * scene.image.samples as u64 + scene.triangle_count() as u64 * 2;
    let show_bar = !args.quiet && std::io::stderr().is_terminal() && work > 3_000_000;
    let bar = Bar::new(show_bar);

    let mut times = Vec::with_capacity(args.repeat as usize);
    let mut output = None;
    for _ in 0..args.repeat {
        let t = Instant::now();
        output = Some(illume::render(&scene, &bar));
        times.push(t.elapsed());
    }
    bar.finish();
    let output = output.expect("at least one render");
    times.sort();
    let render_time = times[times.len() / 2];

    let t_write = Instant::now();
    io::write_image(&output.film, &args.output, format, scene.image.encoding)
        .with_context(|| format!("cannot write '{}'", args.output.display()))?;
    let write = t_write.elapsed();

    if args.stats {
        print_stats(&scene, &output, load, render_time, &times, write);
    }
    Ok(())
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1000.0
}

fn print_stats(
    scene: &Scene,
    out: &illume::RenderOutput,
    load: Duration,
    render: Duration,
    all: &[Duration],
    write: Duration,
) {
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
    match scene.render.backend {
        Backend::Raster => {
            let s = &out.raster.setup;
            let r = &out.raster;
            outln!(
                out_text,
                "  render    {:10.1} ms  (raster), of which",
                ms(render)
            );
            outln!(
                out_text,
                "            {:10.1} ms  vertex stage: tessellation, transform, vertex lighting",
                r.vertex_seconds * 1e3
            );
            outln!(
                out_text,
                "            {:10.1} ms  set-up: clip, cull, bin",
                r.setup_seconds * 1e3
            );
            outln!(
                out_text,
                "            {:10.1} ms  tiles: scan conversion, shading",
                r.tile_seconds * 1e3
            );
            outln!(
                out_text,
                "  triangles {:10}     submitted ({} mesh, {} tessellated spheres/planes)",
                s.submitted,
                s.submitted - out.raster.tessellated,
                out.raster.tessellated
            );
            outln!(
                out_text,
                "            {:10}     outside the view volume",
                s.outside
            );
            outln!(
                out_text,
                "            {:10}     back faces culled",
                s.culled
            );
            outln!(out_text, "            {:10}     clipped", s.clipped);
            outln!(
                out_text,
                "            {:10}     covering no sample",
                s.empty
            );
            outln!(out_text, "            {:10}     rasterized", s.binned);
        }
        Backend::Trace => {
            let t = &out.trace;
            outln!(
                out_text,
                "  build     {:10.1} ms  (BVH over {} triangles, {} nodes)",
                t.build_seconds * 1000.0,
                t.triangles,
                t.nodes
            );
            outln!(
                out_text,
                "  render    {:10.1} ms  (trace, build included)",
                ms(render)
            );
            outln!(out_text, "  rays      {:10}     primary", t.primary_rays);
            outln!(out_text, "            {:10}     shadow", t.shadow_rays);
            outln!(out_text, "            {:10}     mirror", t.mirror_rays);
            let secs = render.as_secs_f64() - t.build_seconds;
            if secs > 0.0 {
                outln!(
                    out_text,
                    "            {:10.2}     Mrays/s (all rays, after the build)",
                    (t.primary_rays + t.shadow_rays + t.mirror_rays) as f64 / secs / 1e6
                );
            }
        }
    }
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
        "  pixels    {:10}     ({} × {}, {} samples each)",
        img.width as u64 * img.height as u64,
        img.width,
        img.height,
        img.samples
    );
    outln!(out_text, "  threads   {:10}", rayon::current_num_threads());
    if let Some(kb) = peak_memory_kb() {
        outln!(out_text, "  peak mem  {:10.1} MiB", kb as f64 / 1024.0);
    }
    use std::io::Write as _;
    let _ = std::io::stdout().write_all(out_text.as_bytes());
}

/// Peak resident set size from /proc (Linux); `None` elsewhere.
fn peak_memory_kb() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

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
    #[arg(long, value_enum)]
    shading: Option<Shading>,
}

/// `illume plot`: bad input (a scene, a row, an output name) exits 2.
fn plot(args: PlotArgs) -> Result<()> {
    use illume::plot;
    let bad_input = |message: String| -> ! {
        eprintln!("error: {message}");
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
            Err(e) => bad_input(e.to_string()),
        },
        None => (
            io::parse_scene(
                io::DEFAULT_SCENE,
                Path::new("<embedded default scene>"),
                None,
            )?,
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
            let film = illume::render(&scene, &illume::film::NoProgress).film;
            plot::scanline_chart(&film, row, &name)?
        }
    };
    let svg = chart.to_svg();
    let bytes = if png {
        let image = plot::svg_to_png(&svg)?;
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
    let report = illume::gallery::write_gallery(&args.dir)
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
