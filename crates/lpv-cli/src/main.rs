//! `lpv`: render a scene with light propagation volumes and measure it.

mod bench;
mod bench_lights;
mod compare;
mod export;
#[cfg(test)]
mod fuzz;
mod output;
mod progress;
mod soak;
mod stability;
mod view;

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};
use lpv::context::GpuContext;
use lpv::timing::{median, FrameTimes, GpuTimer};
use lpv_render::{auto_exposure, RenderSettings, Renderer};
use lpv_scene::Scene;
use std::collections::BTreeMap;
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "lpv",
    version,
    about = "Light Propagation Volumes on wgpu: render, measure, compare",
    arg_required_else_help = true
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene; write final.png, direct.exr, indirect.exr and timings.json.
    Render(RenderArgs),
    /// Tone map a linear EXR (e.g. indirect.exr) to an sRGB PNG with the renderer's curve.
    Tonemap(TonemapArgs),
    /// Write the scene as the renderer sees it (world-space PLY meshes, PNG textures, camera,
    /// lights and materials in scene.json) for tools/reference, the path-traced references.
    Export(ExportArgs),
    /// Compare a render's direct.exr and indirect.exr with reference images: energy ratio,
    /// relative MAE and RMSE over the reference's mask, FLIP of the tone-mapped pictures and of
    /// the indirect light, band-pass error of the indirect light; writes error_*.png and the
    /// band-pass error per pixel, error_bandpass.exr, into OURS_DIR.
    Compare(CompareArgs),
    /// Measure flicker: the view and the sun stay fixed while the volume (and the RSM) follows
    /// a point moving in sub-cell steps, then the sun turns slowly; with snapping on and off.
    Stability(stability::StabilityArgs),
    /// A long run with the sun and the camera moving every frame: each frame's images and
    /// volumes checked on the GPU for NaN and infinities, host and GPU memory sampled over the
    /// run, validation errors counted; fails where any is found or memory grows.
    Soak(soak::SoakArgs),
    /// Time every pass over many frames (median, p10, p90) beside its roofline: the least time
    /// its memory traffic and arithmetic take on this adapter, measured in the same run.
    Bench(bench::BenchArgs),
    /// Many small point lights on what the camera sees, rendered as deferred lights and cached
    /// in the volume in one run: each way's GPU time per frame and the cached light's error
    /// against the deferred (relative MAE of the lights' contribution), per light count.
    BenchLights(bench_lights::BenchLightsArgs),
    /// The renderer in a window: orbit the camera, turn the sun, change settings and see each
    /// pass's GPU time live; `--frames N --screenshot FILE` runs without a user.
    View(view::ViewArgs),
    /// Speed-up per pass between two builds' bench files (tools/bench-compare.sh):
    /// `lpv bench-report OLD.json... -- NEW.json...`.
    #[command(hide = true)]
    BenchReport(bench::BenchReportArgs),
}

#[derive(clap::Args)]
struct CompareArgs {
    /// Folder of an `lpv render` (direct.exr, indirect.exr).
    ours: PathBuf,
    /// Folder of the reference (direct.exr, indirect.exr, optional direct_center.exr and mask.png).
    reference: PathBuf,
    /// One JSON object on stdout instead of a table.
    #[arg(long)]
    json: bool,
    /// Also report the indirect light's error inside a rectangle X0,Y0,X1,Y1 of the image, in
    /// fractions of its width and height from the top left (e.g. 0,0.6,1,1 for the bottom 40 %).
    #[arg(long, value_parser = parse_region)]
    region: Option<compare::Region>,
    /// Also report the indirect light's error on the pixels where FILE (an ssao.png of
    /// `lpv render --ssao on --debug ssao` at the same size) is below --ssao-below: contacts and
    /// corners, the same pixels for any render compared.
    #[arg(long, value_name = "FILE")]
    ssao_mask: Option<PathBuf>,
    /// The factor under which --ssao-mask counts a pixel (0 to 1).
    #[arg(long, default_value_t = 0.75)]
    ssao_below: f32,
    /// A second reference of the same scene (another seed; direct.exr, indirect.exr), scored
    /// against REFERENCE with every measure and printed beside ours: the references' own
    /// noise, the least a renderer can be shown to score.
    #[arg(long, value_name = "REF2")]
    floor: Option<PathBuf>,
}

fn parse_region(s: &str) -> Result<compare::Region, String> {
    let v: Vec<f32> = s
        .split(',')
        .map(|c| c.trim().parse::<f32>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("'{s}' is not X0,Y0,X1,Y1"))?;
    match v[..] {
        [x0, y0, x1, y1]
            if (0.0..=1.0).contains(&x0)
                && (0.0..=1.0).contains(&y0)
                && x0 < x1
                && y0 < y1
                && x1 <= 1.0
                && y1 <= 1.0 =>
        {
            Ok([x0, y0, x1, y1])
        }
        _ => Err(format!("'{s}' is not X0,Y0,X1,Y1 with 0 <= X0 < X1 <= 1 and 0 <= Y0 < Y1 <= 1")),
    }
}

#[derive(clap::Args)]
struct TonemapArgs {
    /// Linear RGB EXR.
    input: PathBuf,
    /// PNG to write.
    output: PathBuf,
    /// Multiplier before the tone curve; default: log-average luminance to 0.18.
    #[arg(long, allow_hyphen_values = true)]
    exposure: Option<f32>,
}

#[derive(clap::Args)]
struct RenderArgs {
    #[command(flatten)]
    view: SceneArgs,
    #[command(flatten)]
    technique: TechniqueArgs,
    #[arg(long, default_value_t = 1280)]
    width: u32,
    #[arg(long, default_value_t = 720)]
    height: u32,
    /// Output folder, created if missing.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Frames to render and time (1 to 10000). Each pass's time is the median over them; with
    /// 2 or more, an untimed first frame sets the exposure and draws the light maps. 1 renders
    /// one picture, whose times include the first frame's one-off work.
    #[arg(long, default_value_t = 16)]
    frames: u32,
    /// Print the scene's cameras (the numbers --camera takes, name, position, direction) and
    /// exit without rendering.
    #[arg(long)]
    list_cameras: bool,
    /// Multiplier of linear radiance before tone mapping; default: log-average luminance to 0.18.
    #[arg(long, allow_hyphen_values = true)]
    exposure: Option<f32>,
    /// Also write a debug image: `cascades` writes cascades.png, each pixel coloured by the
    /// cascades that light it (red the finest, then green, blue, yellow, cyan, magenta; mixed
    /// where two blend), over the image's luminance; `ssao` writes ssao.png, the ambient
    /// occlusion factor in grey (white: unoccluded; needs --ssao on); `ssgi` writes ssgi.exr,
    /// the screen-space light that indirect.exr includes (linear radiance; needs --ssgi on);
    /// `probes` writes probes.exr, what the probes add to the volume's indirect light (linear
    /// radiance, negative where they darken it; needs probes); `rsm-flux`, `rsm-normal`,
    /// `rsm-depth`, `volume` and `geometry` write the viewer's debug views of the first sun's
    /// RSM and of the middle horizontal slice of the light and geometry volumes, of the finest
    /// cascade (docs/technique.md 9), as rsm-flux.png and so on; `gbuffer` writes the last
    /// frame's G-buffer as 32-bit EXRs: position.exr (world position, from depth at each pixel's
    /// centre), normal.exr (world unit normal) and albedo.exr (linear), all three 0 where the
    /// pixel sees the background (a zero normal marks it); `volume-axes` writes the finest
    /// cascade's irradiance by axis as the lookup read it (volume_axes.exr, W/m^2, `n` wide and
    /// `6 n^2` high: the slots `+x, -x, +y, -y, +z, -z` one after another, each `z` by `z`, each
    /// `z` its `n` rows `y` of `n` cells `x`; needs the sweep); both for measuring the volume
    /// outside lpv (tools/cell-floor.py).
    #[arg(long, value_enum)]
    debug: Vec<DebugImage>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum DebugImage {
    Cascades,
    Ssao,
    Ssgi,
    Probes,
    RsmFlux,
    RsmNormal,
    RsmDepth,
    Volume,
    Geometry,
    Gbuffer,
    VolumeAxes,
}

/// How the image and the volume are made: shared by `render` and `stability`.
#[derive(clap::Args)]
pub(crate) struct TechniqueArgs {
    /// Starting point of the technique's settings, which the flags below override: `default`
    /// (the combination that measured best, docs/results.md) or `paper` (the 2009 paper
    /// alone: six directions, no geometry volume, no dampening, half-cell normal shift only).
    #[arg(long, value_enum, default_value_t = PresetArg::Default)]
    preset: PresetArg,
    /// Volume cells per axis.
    #[arg(long, default_value_t = lpv::Settings::default().grid_resolution)]
    grid: u32,
    /// Propagation iterations; light travels one cell per iteration. Default: the grid
    /// resolution, so that light can cross the volume fitted to the scene once (the paper's 8
    /// suits a volume much larger than the details it lights).
    #[arg(long)]
    iterations: Option<u32>,
    /// Propagation scheme: `six` (the 2009 paper's six directions) or `five` (the five faces
    /// of Kaplanyan and Dachsbacher 2010). Default: the preset's.
    #[arg(long, value_enum)]
    propagation: Option<Propagation>,
    /// How light moves through the volume: `propagation` (the papers' iterative propagation,
    /// --iterations steps of --propagation) or `sweep` (carried along 6 k^2 direction bins
    /// through the whole volume, k = --sweep-bins). Default: the preset's.
    #[arg(long, value_enum)]
    transport: Option<TransportArg>,
    /// Bins per cube-face side of --transport sweep (2, 4 or 6). Default: the preset's.
    #[arg(long)]
    sweep_bins: Option<u32>,
    /// The sweep's temporal jitter: the history's time constant in frames while the scene
    /// changes (0 to 256; 0: no jitter, each frame alone with its ray effect). A still scene
    /// averages every frame; `lpv render` renders --frames + 1 of them. Default: the preset's.
    #[arg(long)]
    temporal: Option<u32>,
    /// Cells in front of each surface, along its normal, at which the volume is read (0 to 2).
    /// Default: the preset's.
    #[arg(long, allow_hyphen_values = true)]
    lookup_offset: Option<f32>,
    /// Read only the volume's cells in front of each surface's plane (on) or all eight of the
    /// trilinear lookup (off, the paper's). Default: the preset's.
    #[arg(long, value_enum)]
    lookup_in_front: Option<Toggle>,
    /// With --lookup-in-front on and occlusion: weigh each cell the lookup reads by the surfaces
    /// between the lookup point and the cell (on), as the geometry volume places them within
    /// their cells, or not (off, as before; the paper preset's). Default: the preset's.
    #[arg(long, value_enum)]
    lookup_surfaces: Option<Toggle>,
    /// What the lookup reads a surface's irradiance from: `axes` (the sweep's irradiance on
    /// the six axis normals, exact clamped cosine, never negative) or `sh` (the two SH bands,
    /// the paper's; the only one --transport propagation has). Default: the preset's, `sh`
    /// with --transport propagation.
    #[arg(long, value_enum)]
    lookup_basis: Option<LookupBasisArg>,
    /// Geometry volume (fuzzy occlusion from the RSM and G-buffer surfels): on or off.
    /// Default: the preset's.
    #[arg(long, value_enum)]
    occlusion: Option<Toggle>,
    /// How the geometry volume's surfels block light by direction: `squared-cosine` (exact
    /// for a single plane: light runs along floors and walls unblocked) or `abs-cosine`
    /// (Kaplanyan and Dachsbacher 2010: a surface blocks 3/16 of the light in its own plane).
    /// Default: the preset's.
    #[arg(long, value_enum)]
    occlusion_model: Option<OcclusionModelArg>,
    /// Directional-derivative dampening of the lookup: on or off. Default: the preset's.
    #[arg(long, value_enum)]
    dampening: Option<Toggle>,
    /// Multiple bounces (flux the geometry volume blocks is reflected with the surfaces'
    /// albedo): on or off. Needs --occlusion on. Default: the preset's (off: one bounce).
    #[arg(long, value_enum)]
    multiple_bounces: Option<Toggle>,
    /// Injection shift towards the light, in cells. Default: the preset's.
    #[arg(long, allow_hyphen_values = true)]
    light_shift: Option<f32>,
    /// Largest cell (m) of a volume fitted to the whole scene; larger scenes get a volume of
    /// such cells that follows the camera, snapped to whole cells.
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
    max_cell: f32,
    /// Nested cascades (1 to 8), each with twice the cell size of the one inside it, around the
    /// camera; the outermost is fitted to the scene where its cells would be no larger than
    /// --max-cell times 2^(N-1), and the finest has cells of at most --max-cell.
    /// `lpv bench` takes a list (1,2,4,6) and times each count in one run.
    #[arg(long, value_delimiter = ',', default_value = "1")]
    cascades: Vec<u32>,
    /// Cells inside each inner cascade's border over which the next coarser one takes over.
    #[arg(long, default_value_t = lpv::Settings::default().cascade_blend_cells, allow_hyphen_values = true)]
    cascade_blend: f32,
    /// Each cascade's centre sits this fraction of its half extent ahead of the eye (0 to 0.5).
    #[arg(long, default_value_t = RenderSettings::default().cascade_view_shift, allow_hyphen_values = true)]
    cascade_shift: f32,
    /// The many-light cache's radius-to-cell rule: point lights whose range is at most this many
    /// cells of the finest cascade are cached in the volume, the others lit as deferred lights
    /// (0 to 2; 0 caches none).
    #[arg(long, value_name = "CELLS", default_value_t = lpv::Settings::default().light_cache_cells, allow_hyphen_values = true)]
    light_cache: f32,
    /// VPLs per cascade and frame over all lights' RSMs: each light's RSM side follows the flux
    /// it sends into the volume (docs/technique.md 1b), from 8^2 VPLs up to the injection
    /// resolution's square.
    #[arg(long, value_name = "VPLS", default_value_t = RenderSettings::default().vpl_budget)]
    vpl_budget: u32,
    /// Screen-space ambient occlusion of the indirect light (docs/technique.md 5b): on or off.
    #[arg(long, value_enum, default_value = "off")]
    ssao: Toggle,
    /// Its radius in cells of the finest cascade.
    #[arg(long, value_name = "CELLS", default_value_t = RenderSettings::default().ssao_radius_cells, allow_hyphen_values = true)]
    ssao_radius: f32,
    /// Screen-space one-bounce light added to the volume's (docs/technique.md 5c): on or off.
    #[arg(long, value_enum, default_value = "off")]
    ssgi: Toggle,
    /// Its radius in cells of the finest cascade (the light it adds is weighted by
    /// 1 - radius / cell in each cascade, so none from one cell on in the finest).
    #[arg(long, value_name = "CELLS", default_value_t = RenderSettings::default().ssgi_radius_cells, allow_hyphen_values = true)]
    ssgi_radius: f32,
    /// Glossy reflections of the volume's light from the glTF roughness and metalness
    /// (docs/technique.md 5d): on or off. On, the render also writes specular.exr.
    #[arg(long, value_enum, default_value = "off")]
    glossy: Toggle,
    /// The glossy march's most length, in cells of the finest cascade.
    #[arg(long, value_name = "CELLS", default_value_t = RenderSettings::default().glossy_max_cells, allow_hyphen_values = true)]
    glossy_cells: f32,
    /// Homogeneous fog filling the volume's box (docs/technique.md 8): its extinction
    /// coefficient in 1/m (0: none). On, the render also writes fog.exr (the light it scatters
    /// towards the eye) and fog_transmittance.exr; final.png shows the scene through it.
    #[arg(long, value_name = "PER_METRE", default_value_t = RenderSettings::default().fog_density, allow_hyphen_values = true)]
    fog: f32,
    /// The fog's scattering albedo: one value for grey, or R,G,B (each 0 to 1).
    #[arg(long, value_name = "A[,G,B]", value_delimiter = ',', allow_hyphen_values = true)]
    fog_albedo: Vec<f32>,
    /// Segments per view ray through the fog.
    #[arg(long, value_name = "N", default_value_t = RenderSettings::default().fog_steps)]
    fog_steps: u32,
    /// An irradiance probe at X,Y,Z (m) lighting within R (m) in place of the volume
    /// (docs/technique.md 5e); repeat for more.
    #[arg(long = "probe", value_name = "X,Y,Z,R", allow_hyphen_values = true)]
    probes: Vec<String>,
}

impl TechniqueArgs {
    /// The counts of --cascades: one, except for `lpv bench`.
    pub(crate) fn cascade_counts(&self) -> Result<Vec<u32>> {
        if self.cascades.is_empty() {
            bail!("--cascades needs a count (1 to {})", lpv::MAX_CASCADES);
        }
        for &c in &self.cascades {
            if !(1..=lpv::MAX_CASCADES).contains(&c) {
                bail!("--cascades {c} is out of range (1 to {})", lpv::MAX_CASCADES);
            }
        }
        Ok(self.cascades.clone())
    }

    /// One count of --cascades, for the commands that render one configuration.
    fn one_cascade_count(&self, command: &str) -> Result<()> {
        if self.cascades.len() > 1 {
            bail!("--cascades takes one count for lpv {command} (a list is for lpv bench)");
        }
        Ok(())
    }

    /// The settings, each checked against its range (no GPU needed).
    fn settings(&self, width: u32, height: u32) -> Result<RenderSettings> {
        let base = lpv::Settings::preset(match self.preset {
            PresetArg::Default => lpv::Preset::Default,
            PresetArg::Paper => lpv::Preset::Paper,
        });
        let on = |t: Option<Toggle>, default: bool| t.map_or(default, |t| t == Toggle::On);
        let lpv = lpv::Settings {
            grid_resolution: self.grid,
            iterations: self.iterations.unwrap_or(self.grid),
            propagation: match self.propagation {
                None => base.propagation,
                Some(Propagation::Six) => lpv::PropagationScheme::SixDirection,
                Some(Propagation::Five) => lpv::PropagationScheme::FiveFace,
            },
            geometry_volume: on(self.occlusion, base.geometry_volume),
            occlusion_model: match self.occlusion_model {
                None => base.occlusion_model,
                Some(OcclusionModelArg::SquaredCosine) => lpv::OcclusionModel::SquaredCosine,
                Some(OcclusionModelArg::AbsCosine) => lpv::OcclusionModel::AbsCosine,
            },
            dampening: on(self.dampening, base.dampening),
            transport: match self.transport {
                None => base.transport,
                Some(TransportArg::Propagation) => lpv::Transport::Propagation,
                Some(TransportArg::Sweep) => lpv::Transport::Sweep,
            },
            sweep_bins: self.sweep_bins.unwrap_or(base.sweep_bins),
            temporal_window: self.temporal.unwrap_or(base.temporal_window),
            lookup_offset_cells: self.lookup_offset.unwrap_or(base.lookup_offset_cells),
            lookup_in_front: on(self.lookup_in_front, base.lookup_in_front),
            lookup_surfaces: on(self.lookup_surfaces, base.lookup_surfaces),
            lookup_basis: match self.lookup_basis {
                Some(LookupBasisArg::Sh) => lpv::LookupBasis::Sh,
                Some(LookupBasisArg::Axes) => lpv::LookupBasis::Axes,
                None if self.transport == Some(TransportArg::Propagation) => lpv::LookupBasis::Sh,
                None => base.lookup_basis,
            },
            multiple_bounces: on(self.multiple_bounces, base.multiple_bounces),
            light_shift_cells: self.light_shift.unwrap_or(base.light_shift_cells),
            cascades: self.cascade_counts()?[0],
            cascade_blend_cells: self.cascade_blend,
            light_cache_cells: self.light_cache,
            ..base
        };
        let settings = RenderSettings {
            width,
            height,
            lpv,
            max_cell_size: self.max_cell,
            cascade_view_shift: self.cascade_shift,
            vpl_budget: self.vpl_budget,
            ssao: self.ssao == Toggle::On,
            ssao_radius_cells: self.ssao_radius,
            ssgi: self.ssgi == Toggle::On,
            ssgi_radius_cells: self.ssgi_radius,
            glossy: self.glossy == Toggle::On,
            glossy_max_cells: self.glossy_cells,
            fog_density: self.fog,
            fog_albedo: match self.fog_albedo[..] {
                [] => RenderSettings::default().fog_albedo,
                [a] => [a; 3],
                [r, g, b] => [r, g, b],
                _ => bail!("--fog-albedo takes one value or three (R,G,B), not {}", self.fog_albedo.len()),
            },
            fog_steps: self.fog_steps,
            probes: self
                .probes
                .iter()
                .map(|s| {
                    let v: Vec<f32> =
                        s.split(',').map(|x| x.trim().parse::<f32>()).collect::<Result<_, _>>().map_err(|_| {
                            anyhow::anyhow!(
                                "--probe '{s}' is not X,Y,Z,R (four numbers: position and radius in metres)"
                            )
                        })?;
                    match v[..] {
                        [x, y, z, r] => {
                            Ok(lpv_render::probes::LightProbe { position: glam::Vec3::new(x, y, z), radius: r })
                        }
                        _ => bail!("--probe '{s}' is not X,Y,Z,R (four numbers: position and radius in metres)"),
                    }
                })
                .collect::<Result<_>>()?,
            ..Default::default()
        };
        settings.validate()?;
        Ok(settings)
    }

    /// The camera flags of `view` and [`TechniqueArgs::settings`] checked, then the GPU started
    /// and the settings checked against its limits: all before the scene loads, so that a
    /// refused setting costs no loading time.
    pub(crate) fn settings_and_gpu(
        &self,
        view: &SceneArgs,
        width: u32,
        height: u32,
    ) -> Result<(RenderSettings, GpuContext)> {
        view.check()?;
        let settings = self.settings(width, height)?;
        let stage = progress::Stage::start("starting the GPU");
        let ctx = gpu()?;
        settings.check_limits(&ctx.device, 1)?;
        stage.done();
        Ok((settings, ctx))
    }
}

/// The settings in timings.json and stability reports.
fn settings_json(s: &lpv::Settings) -> serde_json::Value {
    serde_json::json!({
        "grid": s.grid_resolution,
        "iterations": s.iterations,
        "propagation": match s.propagation {
            lpv::PropagationScheme::SixDirection => "six",
            lpv::PropagationScheme::FiveFace => "five",
        },
        "occlusion": s.geometry_volume,
        "occlusion_model": match s.occlusion_model {
            lpv::OcclusionModel::SquaredCosine => "squared-cosine",
            lpv::OcclusionModel::AbsCosine => "abs-cosine",
        },
        "dampening": s.dampening,
        "transport": match s.transport {
            lpv::Transport::Propagation => "propagation",
            lpv::Transport::Sweep => "sweep",
        },
        "sweep_bins": s.sweep_bins,
        "temporal_window": s.temporal_window,
        "lookup_offset_cells": s.lookup_offset_cells,
        "lookup_in_front": s.lookup_in_front,
        "lookup_surfaces": s.lookup_surfaces,
        "lookup_basis": match s.lookup_basis {
            lpv::LookupBasis::Sh => "sh",
            lpv::LookupBasis::Axes => "axes",
        },
        "multiple_bounces": s.multiple_bounces,
        "normal_shift_cells": s.normal_shift_cells,
        "light_shift_cells": s.light_shift_cells,
        "half_precision_propagation": s.half_precision_propagation,
        "propagation_kernel": format!("{:?}", s.propagation_kernel).to_lowercase(),
        "geometry_camera_downsample": s.geometry_camera_downsample,
        "cascades": s.cascades,
        "cascade_blend_cells": s.cascade_blend_cells,
        "light_cache_cells": s.light_cache_cells,
    })
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum PresetArg {
    Default,
    Paper,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum Propagation {
    Six,
    Five,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum TransportArg {
    Propagation,
    Sweep,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum LookupBasisArg {
    Sh,
    Axes,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum OcclusionModelArg {
    SquaredCosine,
    AbsCosine,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum Toggle {
    On,
    Off,
}

/// What is rendered and from where: shared by `render` and `export`.
#[derive(Clone, clap::Args)]
pub(crate) struct SceneArgs {
    /// A built-in scene (cornell, atrium, thin-wall, cornell-spot, cornell-point) or a glTF 2.0
    /// file (.gltf, .glb).
    #[arg(default_value = "cornell")]
    pub(crate) scene: String,
    /// Camera position X,Y,Z (m); with --target, replaces the scene's camera.
    #[arg(long, value_parser = parse_vec3, requires = "target", allow_hyphen_values = true)]
    eye: Option<glam::Vec3>,
    /// Point the camera looks at, X,Y,Z (m).
    #[arg(long, value_parser = parse_vec3, requires = "eye", allow_hyphen_values = true)]
    target: Option<glam::Vec3>,
    /// Replace the scene's directional lights with one white sun: AZIMUTH,ELEVATION[,IRRADIANCE]
    /// in degrees and W/m^2 (default 10). The direction towards the sun is
    /// (cos el cos az, sin el, cos el sin az). A scene without any light gets
    /// 30,60,10.
    #[arg(long, value_parser = parse_sun, allow_hyphen_values = true)]
    sun: Option<Sun>,
    /// The scene's N-th camera (0 is the first).
    #[arg(long, conflicts_with = "eye")]
    camera: Option<usize>,
    /// Vertical field of view of the --eye camera (degrees).
    #[arg(long, default_value_t = 50.0)]
    fov: f32,
}

impl SceneArgs {
    /// Checks the camera flags that need no scene: run before anything loads.
    pub(crate) fn check(&self) -> Result<()> {
        if !(self.fov.is_finite() && self.fov > 0.0 && self.fov < 180.0) {
            bail!("--fov {} is out of range (strictly between 0 and 180 degrees)", self.fov);
        }
        if let (Some(eye), Some(target)) = (self.eye, self.target) {
            if eye == target {
                bail!("--eye and --target are the same point ({eye}); the camera needs a direction");
            }
        }
        Ok(())
    }

    /// The scene with the command line's lights, and the camera to use (`None`: the
    /// scene's first, or one fitted to its bounds).
    fn load(&self) -> Result<(Scene, Option<lpv_scene::Camera>)> {
        let mut scene = load_scene(&self.scene)?;
        if let Some(sun) = self.sun {
            scene.lights.retain(|l| l.as_directional().is_none());
            scene.lights.push(sun.light());
        } else if scene.lights.is_empty() {
            eprintln!("warning: the scene has no light; using the default sun --sun 30,60,10");
            scene.lights.push(Sun::DEFAULT.light());
        }
        let mut camera = None;
        if let Some(n) = self.camera {
            let count = scene.cameras.len();
            camera = Some(match scene.cameras.get(n) {
                Some(Some(cam)) => cam.clone(),
                Some(None) => bail!(
                    "--camera {n}: the scene's camera {n} is orthographic or placed by no node, so it cannot be used (see --list-cameras)"
                ),
                None if count == 0 => bail!("--camera {n}: the scene has no camera (use --eye and --target)"),
                None => bail!("--camera {n} is out of range (0 to {}: the scene has {count} camera(s))", count - 1),
            });
        }
        if let (Some(eye), Some(target)) = (self.eye, self.target) {
            let (near, far) = scene
                .bounds()
                .map(|(lo, hi)| (hi - lo).max_element())
                .map(|e| (0.001 * e, 100.0 * e))
                .unwrap_or((0.01, 1000.0));
            camera = Some(lpv_scene::Camera {
                name: "--eye".into(),
                eye,
                target,
                up: glam::Vec3::Y,
                yfov: self.fov.to_radians(),
                znear: near.min(0.05),
                zfar: far.max(10.0),
            });
        }
        Ok((scene, camera))
    }
}

#[derive(clap::Args)]
struct ExportArgs {
    #[command(flatten)]
    view: SceneArgs,
    /// Folder for scene.json, the meshes (PLY) and textures (PNG), created if missing.
    #[arg(long)]
    out: PathBuf,
}

/// A sun from the command line.
#[derive(Clone, Copy, Debug)]
struct Sun {
    azimuth_deg: f32,
    elevation_deg: f32,
    irradiance: f32,
}

impl Sun {
    const DEFAULT: Sun = Sun { azimuth_deg: 30.0, elevation_deg: 60.0, irradiance: 10.0 };

    fn light(&self) -> lpv_scene::Light {
        let (az, el) = (self.azimuth_deg.to_radians(), self.elevation_deg.to_radians());
        let towards = glam::Vec3::new(el.cos() * az.cos(), el.sin(), el.cos() * az.sin());
        lpv_scene::Light::Directional {
            name: "--sun".into(),
            direction: -towards,
            irradiance: glam::Vec3::splat(self.irradiance),
        }
    }
}

fn parse_sun(s: &str) -> Result<Sun, String> {
    let v: Vec<f32> = s
        .split(',')
        .map(|c| c.trim().parse::<f32>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("'{s}' is not AZIMUTH,ELEVATION[,IRRADIANCE]"))?;
    let sun = match v[..] {
        [a, e] => Sun { azimuth_deg: a, elevation_deg: e, irradiance: Sun::DEFAULT.irradiance },
        [a, e, i] => Sun { azimuth_deg: a, elevation_deg: e, irradiance: i },
        _ => return Err(format!("'{s}' is not AZIMUTH,ELEVATION[,IRRADIANCE]")),
    };
    if !(sun.azimuth_deg.is_finite()
        && (-90.0..=90.0).contains(&sun.elevation_deg)
        && (0.0..=lpv_render::MAX_SUN_IRRADIANCE).contains(&sun.irradiance))
    {
        return Err(format!(
            "'{s}': elevation must lie in -90..90 degrees and the irradiance from 0 to {} W/m^2",
            lpv_render::MAX_SUN_IRRADIANCE
        ));
    }
    Ok(sun)
}

fn parse_vec3(s: &str) -> Result<glam::Vec3, String> {
    let v: Vec<f32> = s
        .split(',')
        .map(|c| c.trim().parse::<f32>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("'{s}' is not X,Y,Z"))?;
    match v[..] {
        [x, y, z] if v.iter().all(|c| c.is_finite()) => Ok(glam::Vec3::new(x, y, z)),
        _ => Err(format!("'{s}' is not three finite numbers X,Y,Z")),
    }
}

fn main() {
    // The Vulkan loader's Wayland probe prints "XDG_RUNTIME_DIR is invalid" on headless machines;
    // any existing folder silences it, and nothing here uses it otherwise. Set before any thread.
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        std::env::set_var("XDG_RUNTIME_DIR", std::env::temp_dir());
    }
    // A panic is a bug; still, the user gets one line, not a backtrace.
    std::panic::set_hook(Box::new(|info| {
        let msg = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_default();
        let at = info.location().map(|l| format!(" at {}:{}", l.file(), l.line())).unwrap_or_default();
        eprintln!("error: internal error (a bug in lpv{at}): {}", msg.replace('\n', " "));
    }));
    // Help, version and parse errors: clap's whole message (usage, possible values, "did you
    // mean" hints) and its exit code (0 for help and version, 2 for an error). `lpv` alone
    // prints the usage with the list of commands.
    let cli = Cli::try_parse().unwrap_or_else(|e| e.exit());
    let result = match cli.command {
        Command::Render(args) => render(&args),
        Command::Tonemap(args) => output::tonemap(&args.input, &args.output, args.exposure),
        Command::Export(args) => args
            .view
            .check()
            .and_then(|_| args.view.load())
            .and_then(|(scene, camera)| export::write(&scene, camera.as_ref(), &args.out)),
        Command::Compare(args) => {
            if !(0.0..=1.0).contains(&args.ssao_below) {
                Err(anyhow::anyhow!("--ssao-below {} is out of range (0 to 1)", args.ssao_below))
            } else {
                let occluded =
                    args.ssao_mask.as_deref().map(|png| compare::OcclusionMask { png, below: args.ssao_below });
                let options =
                    compare::Options { json: args.json, region: args.region, occluded, floor: args.floor.as_deref() };
                compare::run(&args.ours, &args.reference, options)
            }
        }
        Command::Stability(args) => stability::run(&args),
        Command::Soak(args) => soak::run(&args),
        Command::Bench(args) => bench::run(&args),
        Command::BenchLights(args) => bench_lights::run(&args),
        Command::View(args) => view::run(args),
        Command::BenchReport(args) => bench::report(&args),
    };
    if let Err(e) = result {
        eprintln!("error: {}", one_line(&e));
        std::process::exit(1);
    }
}

/// The error and its causes on one line, leaving out causes that an outer message already
/// quotes (many libraries repeat their source in their own message).
fn one_line(e: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in e.chain() {
        let msg = cause.to_string().replace('\n', " ");
        if !line.contains(&msg) {
            if !line.is_empty() {
                line.push_str(": ");
            }
            line.push_str(&msg);
        }
    }
    line
}

/// A built-in scene by name, or a glTF file (.gltf, .glb) by path; prints what it skipped.
fn load_scene(name: &str) -> Result<Scene> {
    if lpv_scene::BUILTIN.contains(&name) {
        return Ok(Scene::builtin(name)?);
    }
    let path = std::path::Path::new(name);
    let is_gltf = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("gltf") || e.eq_ignore_ascii_case("glb"));
    if !is_gltf && !path.exists() {
        return Ok(Scene::builtin(name)?);
    }
    let start = std::time::Instant::now();
    // A bar on stderr while textures decode; indicatif draws nothing when stderr is no terminal.
    let bar = indicatif::ProgressBar::new(0);
    bar.set_style(
        indicatif::ProgressStyle::with_template("loading textures {bar:30} {pos}/{len}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let progress = |done: usize, total: usize| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    };
    let loaded = Scene::load_gltf_with_progress(path, &progress);
    bar.finish_and_clear();
    let (scene, warnings) = loaded?;
    for w in warnings {
        eprintln!("warning: {}: {w}", path.display());
    }
    progress::note(&format!(
        "loaded {} ({} triangles, {} materials) in {:.2} s",
        path.display(),
        scene.triangle_count(),
        scene.materials.len(),
        start.elapsed().as_secs_f64()
    ));
    Ok(scene)
}

/// The GPU: any primary backend (WGPU_BACKEND overrides), but never GL, whose 3D storage
/// textures only write slice 0.
pub fn gpu() -> Result<GpuContext> {
    let ctx = GpuContext::new_headless(None, None)?;
    if ctx.info.backend == wgpu::Backend::Gl {
        bail!(
            "adapter '{}' is OpenGL, which this renderer cannot use (3D storage textures); use Vulkan, Metal or DX12",
            ctx.info.name
        );
    }
    Ok(ctx)
}

/// `lpv render --list-cameras`: one line per camera number.
fn list_cameras(scene: &Scene) {
    if scene.cameras.is_empty() {
        println!("{} has no camera; the render uses one fitted to its bounds (or --eye and --target)", scene.name);
    }
    for (i, cam) in scene.cameras.iter().enumerate() {
        match cam {
            Some(c) => {
                let d = (c.target - c.eye).normalize_or_zero();
                println!(
                    "{i}: {} at ({:.3}, {:.3}, {:.3}) looking along ({:.3}, {:.3}, {:.3}), vertical field of view {:.1} degrees",
                    c.name,
                    c.eye.x,
                    c.eye.y,
                    c.eye.z,
                    d.x,
                    d.y,
                    d.z,
                    c.yfov.to_degrees()
                );
            }
            None => println!("{i}: not usable (orthographic, or placed by no node of the scene)"),
        }
    }
}

/// `lpv render`'s own flags checked (the technique's and the camera's are checked with the
/// settings): nothing here needs the scene or the GPU.
fn check_render_args(args: &RenderArgs) -> Result<()> {
    if !(1..=10_000).contains(&args.frames) {
        bail!("--frames {} is out of range (1 to 10000)", args.frames);
    }
    if let Some(e) = args.exposure {
        if !(e.is_finite() && e > 0.0) {
            bail!("--exposure {e} is out of range (a positive number)");
        }
    }
    args.technique.one_cascade_count("render")?;
    if args.debug.contains(&DebugImage::Ssao) && args.technique.ssao != Toggle::On {
        bail!("--debug ssao needs --ssao on");
    }
    if args.debug.contains(&DebugImage::Ssgi) && args.technique.ssgi != Toggle::On {
        bail!("--debug ssgi needs --ssgi on");
    }
    Ok(())
}

fn render(args: &RenderArgs) -> Result<()> {
    if args.list_cameras {
        let (scene, _) = args.view.load()?;
        list_cameras(&scene);
        return Ok(());
    }
    check_render_args(args)?;
    output::check_writable(&args.out)?;
    let (settings, ctx) = args.technique.settings_and_gpu(&args.view, args.width, args.height)?;
    if args.debug.contains(&DebugImage::VolumeAxes) && settings.lpv.transport != lpv::Transport::Sweep {
        bail!("--debug volume-axes needs the irradiance by axis, which only the sweep makes (--transport sweep)");
    }
    let (scene, camera) = args.view.load()?;
    let stage = progress::Stage::start("building the renderer (pipelines, scene upload)");
    let mut renderer = Renderer::new(&ctx, &scene, &settings)?;
    for w in renderer.warnings() {
        eprintln!("warning: {w}");
    }
    if let Some(cam) = &camera {
        renderer.set_camera(cam)?;
    }
    let mut timer = GpuTimer::new(&ctx.device, &ctx.queue, bench::MAX_SPANS);
    if timer.is_none() {
        eprintln!("warning: adapter '{}' has no timestamp queries; timings.json holds no pass times", ctx.info.name);
    }
    stage.done();

    let mut samples: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    // A pass that runs once per light (shadow, rsm, downsample, inject) counts its sum.
    let mut add = |times: FrameTimes| {
        let mut frame: BTreeMap<String, f64> = BTreeMap::new();
        for s in times.spans {
            *frame.entry(pass_key(s.label)).or_default() += s.ms;
        }
        for (k, ms) in frame {
            samples.entry(k).or_default().push(ms);
        }
        samples.entry("frame".into()).or_default().push(times.frame_ms);
    };
    let bar = progress::bar(args.frames as u64, "frames");
    bar.set_message("rendering");
    // The first frame sets the exposure. With --frames 1 it is the picture: timed, then
    // tone-mapped again at its own exposure; otherwise an untimed warm-up.
    let one = args.frames == 1;
    renderer.render(&ctx, if one { timer.as_mut() } else { None })?;
    let mut first = None;
    let exposure = match args.exposure {
        Some(e) => e,
        None => auto_exposure(first.insert(renderer.read_images(&ctx)?)),
    };
    renderer.set_exposure(exposure);
    if one {
        renderer.recomposite(&ctx)?;
        bar.inc(1);
    } else {
        first = None;
        // The timer reads finished frames back while the GPU runs the next ones: no wait per
        // frame.
        for _ in 0..args.frames {
            renderer.render(&ctx, timer.as_mut())?;
            if let Some(t) = timer.as_mut() {
                t.poll().context("reading GPU timestamps")?.into_iter().for_each(&mut add);
            }
            bar.inc(1);
        }
    }
    if let Some(t) = timer.as_mut() {
        t.finish().context("reading GPU timestamps")?.into_iter().for_each(&mut add);
    }
    bar.finish_and_clear();
    let stage = progress::Stage::start("reading the images back and writing them");
    // One frame: its direct and indirect light are read already; only the composite changed.
    let images = match first {
        Some(mut images) => {
            images.final_rgba8 = renderer.read_final(&ctx)?;
            images
        }
        None => renderer.read_images(&ctx)?,
    };
    let mut extras = Vec::new();
    if args.debug.contains(&DebugImage::Cascades) {
        renderer.set_debug_cascades(true);
        renderer.render(&ctx, None)?;
        let weights = renderer.read_images(&ctx)?.indirect;
        renderer.set_debug_cascades(false);
        extras.push(("cascades.png", output::Extra::Png(cascade_image(&weights, &images.final_rgba8))));
    }
    for (image, view, name) in [
        (DebugImage::RsmFlux, lpv_render::DebugView::RsmFlux, "rsm-flux.png"),
        (DebugImage::RsmNormal, lpv_render::DebugView::RsmNormal, "rsm-normal.png"),
        (DebugImage::RsmDepth, lpv_render::DebugView::RsmDepth, "rsm-depth.png"),
        (DebugImage::Volume, lpv_render::DebugView::Volume, "volume.png"),
        (DebugImage::Geometry, lpv_render::DebugView::GeometryVolume, "geometry.png"),
    ] {
        if args.debug.contains(&image) {
            let slice = settings.lpv.grid_resolution / 2;
            renderer.set_debug_view(&ctx, lpv_render::DebugSelection { view, slice, ..Default::default() })?;
            renderer.recomposite(&ctx)?;
            extras.push((name, output::Extra::Png(renderer.read_final(&ctx)?)));
            renderer.set_debug_view(&ctx, Default::default())?;
        }
    }
    if args.debug.contains(&DebugImage::Ssao) {
        let ao =
            renderer.read_ambient_occlusion(&ctx)?.ok_or_else(|| anyhow::anyhow!("--debug ssao needs --ssao on"))?;
        // The factor itself, 0 to 255 (data, not radiance: no tone curve).
        let grey = |a: f32| (a.clamp(0.0, 1.0) * 255.0).round() as u8;
        extras.push((
            "ssao.png",
            output::Extra::Png(ao.iter().flat_map(|&a| [grey(a), grey(a), grey(a), 255]).collect()),
        ));
    }
    if args.debug.contains(&DebugImage::Ssgi) {
        let gi = renderer.read_ssgi(&ctx)?.ok_or_else(|| anyhow::anyhow!("--debug ssgi needs --ssgi on"))?;
        extras.push(("ssgi.exr", output::Extra::Exr(gi)));
    }
    if args.debug.contains(&DebugImage::Probes) {
        let p = renderer
            .read_probes(&ctx)?
            .ok_or_else(|| anyhow::anyhow!("--debug probes needs probes (--probe, or lpv_probe nodes in the scene)"))?;
        extras.push(("probes.exr", output::Extra::Exr(p.iter().map(|c| [c[0], c[1], c[2]]).collect())));
    }
    if args.debug.contains(&DebugImage::Gbuffer) {
        let surfaces = renderer.read_surfaces(&ctx)?;
        let albedo = renderer.read_albedo(&ctx)?;
        let (mut position, mut normal) = (Vec::with_capacity(surfaces.len()), Vec::with_capacity(surfaces.len()));
        let mut colour = Vec::with_capacity(surfaces.len());
        for (s, a) in surfaces.iter().zip(albedo) {
            let (p, n, a) = s.map_or(([0.0; 3], [0.0; 3], [0.0; 3]), |(p, n)| (p.to_array(), n.to_array(), a));
            position.push(p);
            normal.push(n);
            colour.push(a);
        }
        extras.push(("position.exr", output::Extra::Exr(position)));
        extras.push(("normal.exr", output::Extra::Exr(normal)));
        extras.push(("albedo.exr", output::Extra::Exr(colour)));
    }
    if args.debug.contains(&DebugImage::VolumeAxes) {
        let axes = renderer
            .read_axis_irradiance(&ctx, 0)?
            .ok_or_else(|| anyhow::anyhow!("--debug volume-axes: this volume has no irradiance by axis"))?;
        let n = settings.lpv.grid_resolution;
        extras.push(("volume_axes.exr", output::Extra::ExrOfSize(n, 6 * n * n, axes)));
    }
    let passes: BTreeMap<String, f64> = samples.into_iter().map(|(k, mut v)| (k, median(&mut v))).collect();
    let timing = if args.frames == 1 {
        "one frame, the first: its times include one-off work (light maps drawn, shaders compiled on first use)"
            .to_string()
    } else {
        format!("median of {} frames after an untimed first frame", args.frames)
    };
    let timings = serde_json::json!({
        "device": ctx.info.name,
        "backend": ctx.backend_name(),
        "width": settings.width,
        "height": settings.height,
        "frames": args.frames,
        "timing": timing,
        "grid": settings.lpv.grid_resolution,
        "iterations": settings.lpv.iterations,
        "settings": settings_json(&settings.lpv),
        "exposure": exposure,
        "passes": passes,
        "volume": {
            "origin": renderer.placement().origin.to_array(),
            "cell_size": renderer.placement().cell_size,
            "resolution": renderer.placement().resolution,
        },
        "cascades": renderer.placements().iter().map(|p| serde_json::json!({
            "origin": p.origin.to_array(),
            "cell_size": p.cell_size,
            "resolution": p.resolution,
        })).collect::<Vec<_>>(),
        "indirect_mean_luminance": images.indirect.iter().map(|c| lpv_render::luminance(*c) as f64).sum::<f64>()
            / images.indirect.len().max(1) as f64,
        "specular_mean_luminance": images.specular.as_ref().map(|s| {
            s.iter().map(|c| lpv_render::luminance(*c) as f64).sum::<f64>() / s.len().max(1) as f64
        }),
        "lpv_bytes": renderer.lpv_bytes(),
        "texture_bytes": renderer.texture_bytes(),
    });
    output::write_all(&args.out, &images, &timings, &extras)?;
    stage.done();
    let frame = passes
        .get("frame")
        .map(|f| match args.frames {
            1 => format!(", frame {f:.2} ms (one frame, the first, on {})", ctx.info.name),
            n => format!(", frame {f:.2} ms (median of {n} on {})", ctx.info.name),
        })
        .unwrap_or_default();
    let mut extra: String = extras.iter().map(|(n, _)| format!(", {n}")).collect();
    if images.specular.is_some() {
        extra.push_str(", specular.exr");
    }
    if images.fog.is_some() {
        extra.push_str(", fog.exr, fog_transmittance.exr");
    }
    println!("wrote {}/final.png, direct.exr, indirect.exr, timings.json{extra}{frame}", args.out.display());
    Ok(())
}

/// The debug cascades' weights (linear, in the palette's colours) over the final image's
/// luminance, as RGBA8.
fn cascade_image(weights: &[[f32; 3]], final_rgba8: &[u8]) -> Vec<u8> {
    weights
        .iter()
        .zip(final_rgba8.chunks_exact(4))
        .flat_map(|(w, px)| {
            let y = (0.2126 * px[0] as f32 + 0.7152 * px[1] as f32 + 0.0722 * px[2] as f32) / 255.0;
            let shade = 0.35 + 0.65 * y;
            let c = |v: f32| (v.clamp(0.0, 1.0) * shade * 255.0).round() as u8;
            [c(w[0]), c(w[1]), c(w[2]), 255]
        })
        .collect()
}

/// `lpv.propagate` -> `propagate`, `render.gbuffer` -> `gbuffer`.
fn pass_key(label: &str) -> String {
    label.rsplit('.').next().unwrap_or(label).to_string()
}
