//! The built-in demonstrations of SPEC §7, rendered to a folder with their
//! plots and an `index.html` that explains each.
//!
//! The gallery is data: [`DEMONSTRATIONS`] lists the titles, captions, scene
//! files and plots; the scene files are ordinary files in `scenes/gallery/`
//! (one per image, so `illume render scenes/gallery/X.toml` gives the same
//! image), embedded here with the meshes they use so that the gallery renders
//! from any folder. [`write_gallery`] writes them, with the meshes, under
//! `DIR/scenes/` (ready to copy and edit), renders every one in parallel,
//! draws the plots with [`illume::plot`] and writes the page. Depends on `io`,
//! `plot` and [`illume::render`].

mod html;

use illume::NoProgress;
use illume::film::Film;
use illume::io::{self, FileError, ImageFormat};
use illume::plot::{self, AttenuationCurve, PlotError};
use illume::scene::Scene;
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One demonstration: a heading, an explanation, images and plots.
#[derive(Clone, Copy, Debug)]
pub struct Demonstration {
    /// A short identifier (HTML anchor).
    pub id: &'static str,
    /// The heading.
    pub title: &'static str,
    /// What the demonstration shows and the values that stay fixed.
    pub text: &'static str,
    /// The images, in order.
    pub images: &'static [Image],
    /// The plots under the images.
    pub plots: &'static [PlotSpec],
    /// Row and column labels for an image that is a grid (the ambient grid).
    pub grid: Option<GridLabels>,
}

/// One rendered image.
#[derive(Clone, Copy, Debug)]
pub struct Image {
    /// The scene file's name in `scenes/gallery/`.
    pub scene: &'static str,
    /// What varies in this image, with its value.
    pub caption: &'static str,
}

/// A plot of a demonstration.
#[derive(Clone, Copy, Debug)]
pub enum PlotSpec {
    /// f_att(d) of the first point light of each scene, one curve each.
    Attenuation {
        /// The output's name, without extension.
        name: &'static str,
        /// Scene files whose lights are compared.
        scenes: &'static [&'static str],
    },
    /// s_o(z) of a scene's depth cue, against linear and sigmoid.
    DepthCue {
        /// The output's name, without extension.
        name: &'static str,
        /// The scene file.
        scene: &'static str,
    },
    /// One channel along one row of several scenes' images; the row is
    /// marked on those images.
    Scanline {
        /// The output's name, without extension.
        name: &'static str,
        /// The scene files, one curve each, labelled by their image captions.
        scenes: &'static [&'static str],
        /// The row, 0 at the top.
        row: u32,
        /// 0 = R, 1 = G, 2 = B.
        channel: usize,
    },
}

/// Labels beside and under a grid image.
#[derive(Clone, Copy, Debug)]
pub struct GridLabels {
    /// What the columns vary.
    pub column_title: &'static str,
    /// Left to right.
    pub columns: &'static [&'static str],
    /// What the rows vary.
    pub row_title: &'static str,
    /// Top to bottom.
    pub rows: &'static [&'static str],
}

/// The scene files of the gallery, embedded: `(name in scenes/gallery/, text)`.
pub const SCENE_FILES: &[(&str, &str)] = &[
    (
        "ambient_grid.toml",
        include_str!("../../../scenes/gallery/ambient_grid.toml"),
    ),
    (
        "diffuse_00.toml",
        include_str!("../../../scenes/gallery/diffuse_00.toml"),
    ),
    (
        "diffuse_30.toml",
        include_str!("../../../scenes/gallery/diffuse_30.toml"),
    ),
    (
        "diffuse_60.toml",
        include_str!("../../../scenes/gallery/diffuse_60.toml"),
    ),
    (
        "diffuse_80.toml",
        include_str!("../../../scenes/gallery/diffuse_80.toml"),
    ),
    (
        "attenuation_none.toml",
        include_str!("../../../scenes/gallery/attenuation_none.toml"),
    ),
    (
        "attenuation_inverse.toml",
        include_str!("../../../scenes/gallery/attenuation_inverse.toml"),
    ),
    (
        "attenuation_inverse_square.toml",
        include_str!("../../../scenes/gallery/attenuation_inverse_square.toml"),
    ),
    (
        "attenuation_safe.toml",
        include_str!("../../../scenes/gallery/attenuation_safe.toml"),
    ),
    (
        "depth_cue_linear.toml",
        include_str!("../../../scenes/gallery/depth_cue_linear.toml"),
    ),
    (
        "depth_cue_sigmoid.toml",
        include_str!("../../../scenes/gallery/depth_cue_sigmoid.toml"),
    ),
    (
        "specular_shininess.toml",
        include_str!("../../../scenes/gallery/specular_shininess.toml"),
    ),
    (
        "specular_materials.toml",
        include_str!("../../../scenes/gallery/specular_materials.toml"),
    ),
    (
        "specular_phong.toml",
        include_str!("../../../scenes/gallery/specular_phong.toml"),
    ),
    (
        "specular_blinn.toml",
        include_str!("../../../scenes/gallery/specular_blinn.toml"),
    ),
    (
        "mirror.toml",
        include_str!("../../../scenes/gallery/mirror.toml"),
    ),
    (
        "shading_flat.toml",
        include_str!("../../../scenes/gallery/shading_flat.toml"),
    ),
    (
        "shading_gouraud.toml",
        include_str!("../../../scenes/gallery/shading_gouraud.toml"),
    ),
    (
        "shading_phong.toml",
        include_str!("../../../scenes/gallery/shading_phong.toml"),
    ),
    (
        "bunny.toml",
        include_str!("../../../scenes/gallery/bunny.toml"),
    ),
];

/// The meshes the gallery's scenes name, embedded: `(path under scenes/, bytes)`.
pub const MESH_FILES: &[(&str, &[u8])] = &[
    (
        "models/coarse_sphere.obj",
        include_bytes!("../../../scenes/models/coarse_sphere.obj"),
    ),
    (
        "models/bunny/bun_zipper_res2.ply",
        include_bytes!("../../../scenes/models/bunny/bun_zipper_res2.ply"),
    ),
    (
        "models/gltf-lights-spot/LightsSpot.gltf",
        include_bytes!("../../../scenes/models/gltf-lights-spot/LightsSpot.gltf"),
    ),
    (
        "models/gltf-lights-spot/LightsSpot.bin",
        include_bytes!("../../../scenes/models/gltf-lights-spot/LightsSpot.bin"),
    ),
    (
        "models/PROVENANCE.md",
        include_bytes!("../../../scenes/models/PROVENANCE.md"),
    ),
];

/// Model files the gallery renders on their own, as `illume render MODEL`
/// does (framed by the automatic camera, lit by their own lights):
/// `(image name, path under scenes/)`.
pub const MODEL_SCENES: &[(&str, &str)] = &[(
    "gltf_lights_spot",
    "models/gltf-lights-spot/LightsSpot.gltf",
)];

/// The demonstrations: the eight of SPEC §7, in its order, then a glTF file under its own lights.
pub const DEMONSTRATIONS: &[Demonstration] = &[
    Demonstration {
        id: "ambient",
        title: "1. Ambient light: the ambient grid",
        text: "After the well-known MATLAB demo: 25 red shiny spheres (colour (0.9, 0.1, 0.1), \
               k_d = 0.4, k_s = 0.5, n = 30) under one directional light from the top left \
               (I_p = 1). The material's ambient coefficient k_a rises from left to right (one \
               material per column); the ambient light I_a rises from bottom to top, through the \
               linear ambient field I_a(x, y, z) = 0.1 + 0.1·y, since a constant I_a would be \
               the same for every sphere. The camera is orthographic and the light directional, \
               so the diffuse and specular light at every sphere's centre is the same, and the \
               centres differ by the ambient term k_a·I_a alone: red at the centre = \
               0.9·k_a·I_a + 0.21, from 0.22 (bottom left) to 0.94 (top right).",
        images: &[Image {
            scene: "ambient_grid.toml",
            caption: "k_a = 0.1, 0.3, 0.5, 0.7, 0.9 by column; I_a = 0.1 + 0.1·y, 0.1 to 0.9 by row.",
        }],
        plots: &[],
        grid: Some(GridLabels {
            column_title: "material k_a →",
            columns: &["0.1", "0.3", "0.5", "0.7", "0.9"],
            row_title: "I_a at the row's centre ↑",
            rows: &["0.9", "0.7", "0.5", "0.3", "0.1"],
        }),
    },
    Demonstration {
        id: "diffuse",
        title: "2. Diffuse reflection: Lambert's cosine law",
        text: "A matte white sphere (k_d = 0.8, k_s = 0) before a matte white wall (k_d = 0.8), \
               lit by one directional light (I_p = 1) coming from the right at an angle θ to the \
               wall's normal, which points at the camera. There is no ambient light, so what \
               the light does not reach is black, and the wall shows k_d·I_p·cos θ alone. All \
               lights light everything, so each angle is its own image.",
        images: &[
            Image {
                scene: "diffuse_00.toml",
                caption: "θ = 0°: N·L = 1.000 on the wall; I = 0.8·1·1.000 = 0.800 (8-bit 204).",
            },
            Image {
                scene: "diffuse_30.toml",
                caption: "θ = 30°: N·L = 0.866; I = 0.693 (177).",
            },
            Image {
                scene: "diffuse_60.toml",
                caption: "θ = 60°: N·L = 0.500; I = 0.400 (102).",
            },
            Image {
                scene: "diffuse_80.toml",
                caption: "θ = 80°: N·L = 0.174; I = 0.139 (35). At θ ≥ 90° nothing is lit.",
            },
        ],
        plots: &[],
        grid: None,
    },
    Demonstration {
        id: "attenuation",
        title: "3. Distance attenuation",
        text: "Five chalk spheres 1.2 apart on a floor, lit by one point light (I_p = 1) at \
               (−0.9, 1.4, 0.9) near the first; ambient I_a = 0.05. The four scenes differ only \
               in f_att(d). With none, the far spheres are as bright as the near one; 1/d² is \
               the physical law for a point source, but with so small a scene it leaves all but \
               the first sphere nearly black and grows without bound as d → 0 (illume clamps d \
               at 10⁻³, right-hand plot); 1/d falls more gently; the safe form \
               min(1/(c1 + c2·d + c3·d²), 1) falls gently and never exceeds 1.",
        images: &[
            Image {
                scene: "attenuation_none.toml",
                caption: "none: f_att = 1.",
            },
            Image {
                scene: "attenuation_inverse.toml",
                caption: "1/d.",
            },
            Image {
                scene: "attenuation_inverse_square.toml",
                caption: "1/d².",
            },
            Image {
                scene: "attenuation_safe.toml",
                caption: "safe form, c1 = 1, c2 = 0.2, c3 = 0.05.",
            },
        ],
        plots: &[PlotSpec::Attenuation {
            name: "attenuation",
            scenes: &[
                "attenuation_none.toml",
                "attenuation_inverse.toml",
                "attenuation_inverse_square.toml",
                "attenuation_safe.toml",
            ],
        }],
        grid: None,
    },
    Demonstration {
        id: "depth-cue",
        title: "4. Depth cueing",
        text: "Eight red spheres, each 4 units farther from the eye than the one on its left \
               (depths 6, 10, …, 34 along the view axis), seen by an orthographic camera so that \
               all have the same size. Depth cueing blends each into I_dc = (0.7, 0.75, 0.85), \
               the background's colour, by I' = s_o·I + (1 − s_o)·I_dc, with z_f = 8, z_b = 32, \
               s_f = 1, s_b = 0: the first sphere keeps its colour, the last is all fog. The \
               linear curve fades evenly; the sigmoid (k = 10) keeps the near spheres clear, \
               fades the middle ones quickly and tapers into the fog.",
        images: &[
            Image {
                scene: "depth_cue_linear.toml",
                caption: "linear: s_o = s_b + (z_b − z_o)(s_f − s_b)/(z_b − z_f).",
            },
            Image {
                scene: "depth_cue_sigmoid.toml",
                caption: "sigmoid, steepness k = 10: the logistic curve normalised to the ends.",
            },
        ],
        plots: &[PlotSpec::DepthCue {
            name: "depth-cue",
            scene: "depth_cue_sigmoid.toml",
        }],
        grid: None,
    },
    Demonstration {
        id: "specular",
        title: "5. Specular reflection",
        text: "The highlight k_s·max(R·V, 0)^n (Phong). In the first two images one directional \
               light comes from the upper left, ambient 0.2: the shininess n sets the size of the \
               highlight, and the colour of k_s tells plastics (a white highlight) from metals (a \
               highlight in the metal's colour, little diffuse light). The last two compare \
               Phong's R·V with Blinn–Phong's N·H at the same n = 40, on a glossy floor lit by a \
               point light behind the spheres: Blinn–Phong's highlight is broader on the spheres \
               (n_Blinn ≈ 4·n_Phong would match their sizes) and stretches into a streak on the \
               floor seen at a grazing angle, as on a wet road, where Phong's stays round.",
        images: &[
            Image {
                scene: "specular_shininess.toml",
                caption: "Shininess n = 5, 20, 80, 320 (left to right), blue plastic, k_s = 0.7.",
            },
            Image {
                scene: "specular_materials.toml",
                caption: "Apple (k_s = 0.35 white, n = 12), shiny plastic (0.8 white, n = 120), gold \
                          (0.9 × (1, 0.78, 0.34), n = 60), silver (0.9 × (0.95, 0.95, 0.97), n = 80).",
            },
            Image {
                scene: "specular_phong.toml",
                caption: "Phong, max(R·V, 0)^40: a round highlight on the floor.",
            },
            Image {
                scene: "specular_blinn.toml",
                caption: "Blinn–Phong, max(N·H, 0)^40, the same scene: a long streak on the floor, \
                          broader highlights on the spheres.",
            },
        ],
        plots: &[],
        grid: None,
    },
    Demonstration {
        id: "mirror",
        title: "6. Mirror reflection (ray tracer)",
        text: "In the middle a perfect mirror (k_r = 1, no light of its own), beside it a half \
               mirror on red plastic (k_r = 0.5), and at the sides green and yellow shiny \
               plastic (k_s = 0.6, n = 40, k_r = 0), before a matte wall, with shadow rays. A \
               highlight is the reflection of the point light alone; a mirror reflects the whole \
               scene, traced recursively up to max_depth = 4 bounces.",
        images: &[Image {
            scene: "mirror.toml",
            caption: "k_r = 0 (green), 1 (mirror), 0.5 (red), 0 (yellow); backend = \"trace\".",
        }],
        plots: &[],
        grid: None,
    },
    Demonstration {
        id: "shading",
        title: "7. Shading methods on a coarse mesh",
        text: "The same 12 × 6 UV sphere (72 polygons) under one point light, orange plastic \
               (k_s = 0.7, n = 60). Flat shading evaluates the model once per polygon; Gouraud \
               at the vertices, interpolating the intensities, so a highlight that falls inside \
               a polygon is missed and the kinks of the interpolation show as Mach bands; Phong \
               interpolates the normal and evaluates the model at every pixel, so the highlight \
               appears, round, even on this mesh. The plot follows the green channel along the \
               marked row, through the Phong highlight.",
        images: &[
            Image {
                scene: "shading_flat.toml",
                caption: "flat: one intensity per polygon.",
            },
            Image {
                scene: "shading_gouraud.toml",
                caption: "Gouraud: vertex intensities, interpolated.",
            },
            Image {
                scene: "shading_phong.toml",
                caption: "Phong: normals interpolated, lit per pixel.",
            },
        ],
        plots: &[PlotSpec::Scanline {
            name: "shading-scanline",
            scenes: &[
                "shading_flat.toml",
                "shading_gouraud.toml",
                "shading_phong.toml",
            ],
            row: 107,
            channel: 1,
        }],
        grid: None,
    },
    Demonstration {
        id: "bunny",
        title: "8. A scanned model: the Stanford bunny",
        text: "The Stanford bunny (16,301 triangles, Stanford's res2 decimation of the 1994 range \
               scan; normals computed by illume) under two coloured point lights: a warm key \
               light (1, 0.55, 0.2) from the front left and a cool rim light (0.2, 0.45, 1) \
               from behind on the right, which edges the ears and the back, \
               both with the safe attenuation min(1/(1 + 0.05·d + 0.01·d²), 1). Model: Stanford \
               University Computer Graphics Laboratory, The Stanford 3D Scanning Repository.",
        images: &[Image {
            scene: "bunny.toml",
            caption: "clay (k_d = 0.85, k_s = 0.25, n = 30), Phong shading, 4 samples per pixel.",
        }],
        plots: &[],
        grid: None,
    },
    Demonstration {
        id: "gltf",
        title: "9. A glTF file under its own lights",
        text: "A glTF 2.0 file rendered on its own, as `illume render LightsSpot.gltf` does: \
               framed by the automatic camera and lit by the file's own KHR_lights_punctual \
               lights. A grey plane (base colour 0.8, metallic 0: k_d = 0.8) under three spot \
               lights 5 units above it, pointing down, each of colour × intensity = 0.8 × 450 \
               in its own channel, with glTF's cone f_spot = clamp((cos α − cos θ_outer) / \
               (cos θ_inner − cos θ_outer), 0, 1)², θ_inner = 18°, θ_outer = 30°, and glTF's \
               inverse-square attenuation (the blue light's range = 40 windows it smoothly to 0 \
               at 40 units). Under each light's axis I = 0.8 · 360 / 5² ≈ 11.5 in its channel, \
               clipped to 1, so each disc is flat out to where f_spot falls below 1/11.5, just \
               inside the outer cone (radius 5·tan 30° ≈ 2.9); where the discs overlap their \
               channels add: yellow, cyan, magenta and white. Elsewhere the plane shows the \
               default ambient light alone. Model: © 2022 Andreas Atteneder, \
               CC BY 4.0.",
        images: &[Image {
            scene: "gltf_lights_spot",
            caption: "LightsSpot.gltf: three spot lights (red, green, blue) on a plane, 4 samples per pixel.",
        }],
        plots: &[],
        grid: None,
    },
];

/// Why the gallery could not be written.
#[derive(Debug, thiserror::Error)]
pub enum GalleryError {
    /// A file or folder could not be written.
    #[error("cannot write '{}': {source}", path.display())]
    Write {
        /// The path.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// An embedded scene does not load (a bug in the gallery).
    #[error(transparent)]
    Scene(#[from] FileError),
    /// A plot could not be made.
    #[error(transparent)]
    Plot(#[from] PlotError),
}

/// What [`write_gallery`] wrote.
#[derive(Clone, Debug, Default)]
pub struct GalleryReport {
    /// The page.
    pub index: PathBuf,
    /// Rendered images.
    pub images: usize,
    /// Plots.
    pub plots: usize,
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), GalleryError> {
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent).map_err(|source| GalleryError::Write {
            path: parent.to_path_buf(),
            source,
        })?;
    }
    std::fs::write(path, bytes).map_err(|source| GalleryError::Write {
        path: path.to_path_buf(),
        source,
    })
}

/// The file name of a scene's image: `ambient_grid.toml` → `ambient_grid.png`.
pub fn image_name(scene: &str) -> String {
    format!("{}.png", scene.trim_end_matches(".toml"))
}

/// Renders every demonstration into `dir`: `images/*.png`, `plots/*.svg`,
/// the scene files and meshes under `scenes/`, and `index.html`.
pub fn write_gallery(dir: &Path) -> Result<GalleryReport, GalleryError> {
    for (name, text) in SCENE_FILES {
        write(&dir.join("scenes/gallery").join(name), text.as_bytes())?;
    }
    for (name, bytes) in MESH_FILES {
        write(&dir.join("scenes").join(name), bytes)?;
    }

    // Load, then render every scene in parallel (each render is parallel too).
    let scene_dir = dir.join("scenes/gallery");
    let mut scenes: Vec<(&str, Scene)> = SCENE_FILES
        .par_iter()
        .map(|(name, _)| Ok((*name, io::load_scene(&scene_dir.join(name))?)))
        .collect::<Result<_, FileError>>()?;
    for (name, model) in MODEL_SCENES {
        let overrides = illume::scene::Overrides {
            width: Some(560),
            height: Some(420),
            samples: Some(4),
            ..Default::default()
        };
        let path = dir.join("scenes").join(model);
        let scene = io::load_mesh_scene(&path, illume::scene::Turntable::STILL, &overrides)?;
        scenes.push((name, scene));
    }
    let films: BTreeMap<&str, Film> = scenes
        .par_iter()
        .map(|(name, scene)| (*name, illume::render(scene, &NoProgress).film))
        .collect();
    let scenes: BTreeMap<&str, Scene> = scenes.into_iter().collect();

    let images = dir.join("images");
    std::fs::create_dir_all(&images).map_err(|source| GalleryError::Write {
        path: images.clone(),
        source,
    })?;
    films.par_iter().try_for_each(|(name, film)| {
        let path = images.join(image_name(name));
        io::write_image(film, &path, ImageFormat::Png, scenes[name].image.encoding)
            .map_err(|source| GalleryError::Write { path, source })
    })?;

    let mut plots = 0;
    for demo in DEMONSTRATIONS {
        for spec in demo.plots {
            let (name, chart) = make_plot(demo, spec, &scenes, &films)?;
            write(
                &dir.join("plots").join(format!("{name}.svg")),
                chart.to_svg().as_bytes(),
            )?;
            plots += 1;
        }
    }

    let index = dir.join("index.html");
    let page = html::page(DEMONSTRATIONS, &films);
    write(&index, page.as_bytes())?;
    Ok(GalleryReport {
        index,
        images: films.len(),
        plots,
    })
}

fn caption_of(demo: &Demonstration, scene: &str) -> String {
    demo.images
        .iter()
        .find(|i| i.scene == scene)
        .map_or(scene.to_string(), |i| {
            i.caption.trim_end_matches('.').to_string()
        })
}

fn make_plot(
    demo: &Demonstration,
    spec: &PlotSpec,
    scenes: &BTreeMap<&str, Scene>,
    films: &BTreeMap<&str, Film>,
) -> Result<(&'static str, plot::Chart), PlotError> {
    Ok(match *spec {
        PlotSpec::Attenuation { name, scenes: list } => {
            let curves: Vec<AttenuationCurve> = list
                .iter()
                .filter_map(|s| {
                    scenes[s].lights.iter().find_map(|l| {
                        let attenuation = l.attenuation()?;
                        Some(AttenuationCurve {
                            label: plot::attenuation_formula(attenuation),
                            attenuation,
                        })
                    })
                })
                .collect();
            let range = list
                .first()
                .and_then(|s| plot::light_distance_range(&scenes[s]));
            (
                name,
                plot::attenuation_chart(
                    "Distance attenuation f_att(d) of the four scenes",
                    &curves,
                    range,
                ),
            )
        }
        PlotSpec::DepthCue { name, scene } => (
            name,
            plot::depth_cue_chart(&scenes[scene], &format!("scenes/gallery/{scene}"))?,
        ),
        PlotSpec::Scanline {
            name,
            scenes: list,
            row,
            channel,
        } => {
            let labelled: Vec<(String, &Film)> = list
                .iter()
                .map(|s| (caption_of(demo, s), &films[s]))
                .collect();
            (
                name,
                plot::scanline_comparison_chart(
                    "One scanline through the highlight: flat, Gouraud, Phong",
                    &labelled,
                    row,
                    channel,
                )?,
            )
        }
    })
}
