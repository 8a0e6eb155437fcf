//! The deferred renderer around `lpv`: sun shadow map, reflective shadow map, G-buffer, the
//! light propagation volume, direct light, composite and tone mapping.
//!
//! One frame, in order: `render.shadow`, `render.rsm`, `render.gbuffer`, `lpv.downsample`,
//! `lpv.inject`, `lpv.propagate`, `lpv.apply`, `render.direct`, `render.composite`. The scene's
//! geometry is static, so a sun's shadow map and RSM are drawn again only when their view
//! changed (the sun turned, or the volume that the RSM covers moved).

mod cascaded;
mod composite;
pub mod debug_view;
mod direct;
pub mod fog;
mod gbuffer;
pub mod glossy;
mod mesh;
pub mod probes;
mod rsm;
mod screen;
mod shadow;
mod small_lights;
pub mod ssao;
pub mod ssgi;
pub mod views;

pub use composite::aces_fitted;
pub use debug_view::{DebugSelection, DebugView};
pub use views::{range_window, spot_falloff};

use glam::{Mat4, Vec3};
use lpv::cascade::PlaceInputs;
use lpv::context::{ContextError, GpuContext};
use lpv::timing::GpuTimer;
use lpv::{
    CachedLight, CascadeBindings, CascadeFrame, Cascades, GBufferInputs, GridPlacement, Lpv, LpvError, RsmFrame,
    RsmInputs,
};
use lpv_scene::{Camera, Light, Scene};

/// Everything the renderer can be asked to do differently.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderSettings {
    /// Output size in pixels. Default 1280 x 720.
    pub width: u32,
    pub height: u32,
    /// The technique's own settings. Default: `lpv::Settings::default()`.
    pub lpv: lpv::Settings,
    /// RSM texels per side. Higher: more surfels per cell before downsampling (less flicker),
    /// more raster work. Default 256, twice the injection resolution.
    pub rsm_size: u32,
    /// Sun shadow-map texels per side. Higher: sharper, less aliased shadows. Default 2048.
    pub shadow_size: u32,
    /// Empty cells between the scene's bounds and the volume's faces on the longest axis.
    /// Default 0: the volume ends at the scene's outer surfaces, so the VPLs of sunlit outer
    /// faces (a roof, the outside of a wall), shifted outwards by half a cell, fall outside and
    /// cannot leak into an enclosed room. Higher: room around open scenes.
    pub grid_margin_cells: f32,
    /// Largest cell (m) of a volume fitted to the whole scene. Where the fitted cells would be
    /// larger, the volume instead follows the camera: a cube of `grid^3` cells of this size
    /// centred on the eye, snapped to whole cells. Default 1 m (Sponza, 30 m across, still fits
    /// at 32^3). Lower: finer light around the camera and none beyond the volume.
    pub max_cell_size: f32,
    /// Stabilization (N.6.1): the RSMs snap to a texel lattice fixed in light space (blocks of
    /// the downsampling factor, the square around the volume's bounding sphere), and a volume
    /// that follows a point moves in whole cells. On (default): the injected light stays put
    /// while the volume moves by less than a cell; off: every sub-cell move resamples it.
    pub stabilize: bool,
    /// With cascades (`lpv.cascades`), each cascade's centre sits this fraction of its half
    /// extent ahead of the eye along the view direction (0 to 0.5, where the finer cascades
    /// still nest), before it is kept inside the scene ([`lpv::cascade::place`]). Default 0:
    /// centred on the eye (measured, docs/results.md "Cascades").
    pub cascade_view_shift: f32,
    /// VPLs per cascade per frame over all lights' RSMs. Each light's RSM side follows its
    /// importance, the flux it sends into the volume ([`rsm_sides`]): a share of the budget in
    /// proportion to it, rounded down to a power of two, from 8^2 VPLs up to the injection
    /// resolution's square. Lower: cheaper injection, fewer VPLs for dim lights. Default 131072,
    /// eight lights at the full 128^2 (a point light's cube of six keeps its resolution).
    pub vpl_budget: u32,
    /// Screen-space ambient occlusion of the indirect light (N.6.5, `render.ssao`): the
    /// cosine-weighted visibility within [`RenderSettings::ssao_radius_cells`] of each pixel,
    /// multiplying the volume's term only. Off by default (measured, docs/results.md "SSAO").
    pub ssao: bool,
    /// The occlusion's radius in cells of the finest cascade: the occluders nearer than the
    /// grid resolves. Default 1.
    pub ssao_radius_cells: f32,
    /// Directions per pixel (1 to 64; each a step of `1 / directions` in the factor). Default 16.
    pub ssao_directions: u32,
    /// Steps along each direction (1 to 16). Default 4.
    pub ssao_steps: u32,
    /// Screen-space one-bounce light (N.6.6, `render.ssgi`): the direct light of the surfaces
    /// within [`RenderSettings::ssgi_radius_cells`] of each pixel, gathered from the screen and
    /// added to the volume's with the weight `k = max(0, 1 - R / h)` of each cascade (cell `h`)
    /// that lights the pixel. Default: see docs/results.md "SSGI".
    pub ssgi: bool,
    /// Its radius R in cells of the finest cascade (0 to 8; from 1 on, the finest cascade adds
    /// none and only coarser ones do). Default 0.5.
    pub ssgi_radius_cells: f32,
    /// Directions per pixel (1 to 64). Default 16.
    pub ssgi_directions: u32,
    /// Steps along each direction (1 to 16). Default 4.
    pub ssgi_steps: u32,
    /// Glossy reflection of the volume's light (N.5.6.2, `render.glossy`): a cone march along
    /// each pixel's reflection, widening with the material's roughness, times the split-sum GGX
    /// specular albedo; added to the image and read by [`Renderer::read_specular`]. Off by
    /// default: the diffuse model does not yet give way to it (docs/technique.md 5d).
    pub glossy: bool,
    /// The march's most length in cells of the finest cascade (0 to 32; 0: one lookup at the
    /// surface). Default 4.
    pub glossy_max_cells: f32,
    /// Homogeneous fog (N.8.1, `render.fog`) filling the outermost cascade's box: its
    /// extinction coefficient sigma_t (1/m; 0: no fog, the default). The suns' light (through
    /// their shadow maps) and the volume's, singly scattered towards the eye, is added along each
    /// view ray, and what lies behind is seen through the fog's transmittance.
    pub fog_density: f32,
    /// The fog's single-scattering albedo sigma_s / sigma_t per channel (0 to 1). Default 0.9.
    pub fog_albedo: [f32; 3],
    /// Segments per view ray (1 to 256). Default 32.
    pub fog_steps: u32,
    /// Deferred irradiance probes (N.6.7, `render.probes`) besides the scene's own
    /// (`Scene::probes`; at most [`probes::MAX_PROBES`] in all):
    /// each captured on the GPU from the scene as rendered (its suns' direct light through the
    /// shadow maps, the first bounce) whenever a sun moves, and applied within its radius in
    /// place of the volume's indirect light. Default none.
    pub probes: Vec<probes::LightProbe>,
}

impl Default for RenderSettings {
    fn default() -> Self {
        Self {
            width: 1280,
            height: 720,
            lpv: lpv::Settings::default(),
            rsm_size: 256,
            shadow_size: 2048,
            grid_margin_cells: 0.0,
            max_cell_size: 1.0,
            stabilize: true,
            cascade_view_shift: 0.0,
            vpl_budget: 131_072,
            ssao: false,
            ssao_radius_cells: 1.0,
            ssao_directions: 16,
            ssao_steps: 4,
            ssgi: false,
            ssgi_radius_cells: 0.5,
            ssgi_directions: 16,
            ssgi_steps: 4,
            glossy: false,
            glossy_max_cells: 4.0,
            fog_density: 0.0,
            fog_albedo: [0.9; 3],
            fog_steps: 32,
            probes: Vec::new(),
        }
    }
}

/// The fewest VPLs per side a light's RSM is given under [`RenderSettings::vpl_budget`] (or the
/// injection resolution, where that is less).
pub const MIN_VPL_SIDE: u32 = 8;

/// Each light's RSM side under a budget of `budget` VPLs, from its `importance` (the flux it
/// sends into the volume, W; any common unit): light `i` gets `budget w_i / sum w` VPLs, the
/// side rounded down to a power of two and clamped to [`MIN_VPL_SIDE`] ..= `injection`, times
/// the downsampling factor `rsm_size / injection`. What rounding leaves is not handed out again,
/// so that lights of equal importance keep equal sides.
pub fn rsm_sides(importance: &[f32], budget: u32, rsm_size: u32, injection: u32) -> Vec<u32> {
    let factor = rsm_size / injection;
    let total: f64 = importance.iter().map(|&w| w.max(0.0) as f64).sum();
    let least = MIN_VPL_SIDE.min(injection);
    importance
        .iter()
        .map(|&w| {
            let share = if total > 0.0 { budget as f64 * w.max(0.0) as f64 / total } else { 0.0 };
            let mut side = injection;
            while side > least && (side as f64).powi(2) > share {
                side /= 2;
            }
            side * factor
        })
        .collect()
}

impl RenderSettings {
    /// Checks every setting against its allowed range without a GPU: what [`Renderer::new`]
    /// does first. Each error names the setting and its range.
    pub fn validate(&self) -> Result<(), RenderError> {
        self.lpv.validate()?;
        self.check_sides(MAX_IMAGE_SIDE)?;
        if !(self.max_cell_size.is_finite() && self.max_cell_size > 0.0) {
            return Err(RenderError::CellSize(self.max_cell_size));
        }
        if !(self.grid_margin_cells.is_finite() && self.grid_margin_cells >= 0.0) {
            return Err(RenderError::Margin(self.grid_margin_cells));
        }
        if !(0.0..=0.5).contains(&self.cascade_view_shift) {
            return Err(RenderError::ViewShift(self.cascade_view_shift));
        }
        if !(64..=(1 << 26)).contains(&self.vpl_budget) {
            return Err(RenderError::VplBudget(self.vpl_budget));
        }
        if !(self.ssao_radius_cells > 0.0 && self.ssao_radius_cells <= 8.0) {
            return Err(RenderError::SsaoRadius(self.ssao_radius_cells));
        }
        if !(1..=64).contains(&self.ssao_directions) || !(1..=16).contains(&self.ssao_steps) {
            return Err(RenderError::SsaoSamples { directions: self.ssao_directions, steps: self.ssao_steps });
        }
        if !(self.ssgi_radius_cells > 0.0 && self.ssgi_radius_cells <= 8.0) {
            return Err(RenderError::SsgiRadius(self.ssgi_radius_cells));
        }
        if !(1..=64).contains(&self.ssgi_directions) || !(1..=16).contains(&self.ssgi_steps) {
            return Err(RenderError::SsgiSamples { directions: self.ssgi_directions, steps: self.ssgi_steps });
        }
        if !(0.0..=32.0).contains(&self.glossy_max_cells) {
            return Err(RenderError::GlossyLength(self.glossy_max_cells));
        }
        if !(0.0..=1000.0).contains(&self.fog_density) {
            return Err(RenderError::FogDensity(self.fog_density));
        }
        if !self.fog_albedo.iter().all(|a| (0.0..=1.0).contains(a)) {
            return Err(RenderError::FogAlbedo(self.fog_albedo));
        }
        if !(1..=256).contains(&self.fog_steps) {
            return Err(RenderError::FogSteps(self.fog_steps));
        }
        if self.probes.len() > probes::MAX_PROBES {
            return Err(RenderError::TooManyProbes { count: self.probes.len(), max: probes::MAX_PROBES });
        }
        if let Some(p) =
            self.probes.iter().find(|p| !(p.position.is_finite() && p.radius > 0.0 && p.radius.is_finite()))
        {
            return Err(RenderError::Probe(*p));
        }
        Ok(())
    }

    /// Checks the image, the light maps and everything the technique allocates against the
    /// adapter's limits, for `suns` directional lights (one RSM each): a refusal is an error
    /// here, before anything is allocated. [`Renderer::new`] runs it with the scene's suns;
    /// run it with 1 to check settings before a scene is loaded.
    pub fn check_limits(&self, device: &wgpu::Device, suns: usize) -> Result<(), RenderError> {
        self.check_sides(device.limits().max_texture_dimension_2d)?;
        Lpv::check_limits(device, &self.lpv, self.rsm_size, self.width, self.height, suns)?;
        Ok(())
    }

    /// The image (1 to `max` per side) and the light maps (16 to `max`).
    fn check_sides(&self, max: u32) -> Result<(), RenderError> {
        let (w, h) = (self.width, self.height);
        if w == 0 || h == 0 || w > max || h > max {
            return Err(RenderError::Size { width: w, height: h, max });
        }
        for (what, size) in [("RSM", self.rsm_size), ("shadow map", self.shadow_size)] {
            if !(16..=max).contains(&size) {
                return Err(RenderError::MapSize { what, size, max });
            }
        }
        Ok(())
    }
}

/// The largest image, RSM or shadow map side that [`RenderSettings::validate`] accepts; the
/// adapter's `max_texture_dimension_2d` may allow less ([`RenderSettings::check_limits`]).
pub const MAX_IMAGE_SIDE: u32 = 16384;

#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error(transparent)]
    Lpv(#[from] LpvError),
    #[error(transparent)]
    Context(#[from] ContextError),
    #[error("image size {width}x{height} is out of range (1 to {max} per side)")]
    Size { width: u32, height: u32, max: u32 },
    #[error("{what} size {size} is out of range (16 to {max})")]
    MapSize { what: &'static str, size: u32, max: u32 },
    #[error("{count} directional lights; at most {max} are supported")]
    TooManySuns { count: usize, max: usize },
    #[error("SSAO radius {0} cells is out of range (more than 0, at most 8)")]
    SsaoRadius(f32),
    #[error("SSAO with {directions} directions of {steps} steps is out of range (1 to 64 directions, 1 to 16 steps)")]
    SsaoSamples { directions: u32, steps: u32 },
    #[error("SSGI radius {0} cells is out of range (more than 0, at most 8)")]
    SsgiRadius(f32),
    #[error("SSGI with {directions} directions of {steps} steps is out of range (1 to 64 directions, 1 to 16 steps)")]
    SsgiSamples { directions: u32, steps: u32 },
    #[error("glossy march length {0} cells is out of range (0 to 32)")]
    GlossyLength(f32),
    #[error("fog density {0} per metre is out of range (0 to 1000)")]
    FogDensity(f32),
    #[error("fog albedo {0:?} is out of range (each channel 0 to 1)")]
    FogAlbedo([f32; 3]),
    #[error("fog steps {0} is out of range (1 to 256)")]
    FogSteps(u32),
    #[error("{count} light probes; at most {max}")]
    TooManyProbes { count: usize, max: usize },
    #[error("light probe at {:?} with radius {} is unusable (a finite position and a positive radius)", .0.position, .0.radius)]
    Probe(probes::LightProbe),
    #[error("VPL budget {0} is out of range (64 to 67108864 VPLs per cascade and frame)")]
    VplBudget(u32),
    #[error("maximum cell size {0} m is out of range (a positive number of metres)")]
    CellSize(f32),
    #[error("grid margin {0} cells is out of range (a finite number, at least 0)")]
    Margin(f32),
    #[error("cascade view shift {0} is out of range (0 to 0.5 of a cascade's half extent)")]
    ViewShift(f32),
    #[error("scene '{0}' has no geometry")]
    EmptyScene(String),
    #[error("volume centre {0} is not finite")]
    VolumeCentre(Vec3),
    #[error("directional light {index} does not exist (the scene has {count})")]
    NoSun { index: usize, count: usize },
    #[error("sun direction {0} is not a finite non-zero vector")]
    SunDirection(Vec3),
    #[error("sun irradiance {0} W/m^2 is out of range (0 to {max} per channel: the RSM holds albedo times irradiance in half floats)", max = MAX_SUN_IRRADIANCE)]
    SunIrradiance(Vec3),
    #[error("debug view '{view}': {reason}")]
    DebugView { view: &'static str, reason: String },
    #[error("camera '{name}' is unusable: {reason}")]
    Camera { name: String, reason: &'static str },
}

/// The largest sun irradiance (W/m^2 per channel) the renderer takes: the RSM stores
/// `albedo E_perp` (albedo at most 1) in half floats, whose largest finite value is 65504; a
/// brighter sun would saturate there and darken the bounce light without a word. The real
/// sun is about 1000 W/m^2.
pub const MAX_SUN_IRRADIANCE: f32 = 65504.0;

fn usable_irradiance(e: Vec3) -> bool {
    e.is_finite() && e.min_element() >= 0.0 && e.max_element() <= MAX_SUN_IRRADIANCE
}

/// The linear outputs of a frame, row-major, rgb.
pub struct FrameImages {
    pub width: u32,
    pub height: u32,
    /// Direct diffuse radiance (W m^-2 sr^-1), the deferred small lights' included.
    pub direct: Vec<[f32; 3]>,
    /// Indirect radiance: exactly what the composite adds to `direct`. The volume's (the small
    /// lights cached in it included), times the SSAO factor where [`RenderSettings::ssao`] is
    /// on, plus the screen-space light where [`RenderSettings::ssgi`] is on.
    pub indirect: Vec<[f32; 3]>,
    /// Glossy reflections of the volume's light (`render.glossy`), which the composite adds,
    /// with [`RenderSettings::glossy`] on.
    pub specular: Option<Vec<[f32; 3]>>,
    /// With fog ([`RenderSettings::fog_density`] above 0): per pixel the in-scattered radiance
    /// (rgb) and the transmittance to the surface (a). The composite shows
    /// `a (direct + indirect + specular) + rgb`; `direct` and `indirect` are the surfaces' own.
    pub fog: Option<Vec<[f32; 4]>>,
    /// Tone-mapped sRGB, 8 bits per channel, alpha 255.
    pub final_rgba8: Vec<u8>,
}

impl FrameImages {
    /// The linear radiance the composite exposes and tone maps (W m^-2 sr^-1):
    /// `direct + indirect + specular`, seen through the fog where there is fog.
    pub fn radiance(&self) -> Vec<[f32; 3]> {
        (0..self.direct.len())
            .map(|i| {
                let s = self.specular.as_ref().map_or([0.0; 3], |s| s[i]);
                let c = [0, 1, 2].map(|k| self.direct[i][k] + self.indirect[i][k] + s[k]);
                match &self.fog {
                    Some(f) => [0, 1, 2].map(|k| c[k] * f[i][3] + f[i][k]),
                    None => c,
                }
            })
            .collect()
    }
}

struct Sun {
    direction: Vec3,
    irradiance: Vec3,
}

/// One perspective RSM of a spot or point light: its bounce light enters the volume (its direct
/// light is `render.direct`'s, shadowed by its own layers). A spot light has one, along its
/// axis; a point light six, a cube map (one per face, 90 degrees, no falloff).
#[derive(Clone, Copy)]
struct PunctualView {
    position: Vec3,
    axis: Vec3,
    intensity: Vec3,
    cos_inner: f32,
    cos_outer: f32,
    fov: f32,
    inv_range: f32,
    /// The flux (W, Rec. 709 luminance) the light sends through this view, its importance
    /// under the VPL budget: a spot's into its cone with glTF's falloff,
    /// `I 2 pi ((1 - cos_i) + (cos_i - cos_o) / 3)`, a point light's `4 pi I / 6` per cube face.
    /// The range window is left out (an upper bound).
    flux: f32,
}

impl PunctualView {
    /// The RSM views of a spot or point light (none for a directional one).
    fn of(light: &Light) -> Vec<Self> {
        match light {
            Light::Directional { .. } => Vec::new(),
            Light::Spot { position, direction, intensity, inner_cone, outer_cone, range, .. } => vec![Self {
                position: *position,
                axis: direction.normalize(),
                intensity: *intensity,
                cos_inner: inner_cone.cos(),
                cos_outer: outer_cone.cos(),
                fov: 2.0 * outer_cone,
                inv_range: 1.0 / range,
                flux: {
                    let (co, ci) = (outer_cone.cos(), inner_cone.cos().max(outer_cone.cos()));
                    luminance(intensity.to_array()) * 2.0 * std::f32::consts::PI * ((1.0 - ci) + (ci - co) / 3.0)
                },
            }],
            // The cube's faces: every direction lies in exactly one face's 90-degree square. The
            // falloff of a cone of half-angle 90 degrees is 1 wherever cos > 0.001 (all of a face).
            Light::Point { position, intensity, range, .. } => {
                [Vec3::X, Vec3::NEG_X, Vec3::Y, Vec3::NEG_Y, Vec3::Z, Vec3::NEG_Z]
                    .map(|axis| Self {
                        position: *position,
                        axis,
                        intensity: *intensity,
                        cos_inner: 0.0,
                        cos_outer: 0.0,
                        fov: std::f32::consts::FRAC_PI_2,
                        inv_range: 1.0 / range,
                        flux: 4.0 * std::f32::consts::PI * luminance(intensity.to_array()) / 6.0,
                    })
                    .to_vec()
            }
        }
    }
}

pub struct Renderer {
    settings: RenderSettings,
    scene: mesh::GpuScene,
    bounds: (Vec3, Vec3),
    suns: Vec<Sun>,
    shadow: shadow::ShadowMaps,
    /// Per cascade, one RSM per sun covering the cascade's volume; each cascade's RSMs inject
    /// into it alone.
    rsms: Vec<Vec<mesh::SurfacePass>>,
    punctual_views: Vec<PunctualView>,
    /// Clip from world of each of `punctual_views`' shadow layers (after the suns' in the array).
    punctual_shadows: Vec<Mat4>,
    /// One RSM per spot light (covering its cone) and six per point light; every cascade
    /// injects from each.
    punctual_rsms: Vec<mesh::SurfacePass>,
    drawn_punctual: Vec<Option<mesh::ViewUniforms>>,
    gbuffer: mesh::SurfacePass,
    lpv: Cascades,
    lpv_bindings: CascadeBindings,
    direct: direct::DirectPass,
    /// Each RSM's side: the suns' (the same in every cascade), then each spot and point
    /// light's view ([`rsm_sides`]).
    rsm_sides: Vec<u32>,
    /// The small point lights ([`Renderer::set_small_lights`]) and the rule's split of them,
    /// made again when the list, the rule or the finest cell size changes.
    small_lights: Vec<CachedLight>,
    /// What [`Renderer::warnings`] gives.
    warnings: Vec<String>,
    /// (finest cell size, rule) of the last split; `None`: split again.
    small_split: Option<SmallSplitKey>,
    light_cache_cells: f32,
    deferred_lights: small_lights::DeferredLights,
    ssao: screen::ScreenPass,
    ssgi: screen::ScreenPass,
    glossy: cascaded::CascadedPass,
    fog: cascaded::CascadedPass,
    probes: probes::ProbePass,
    /// Clip from world of each probe's six faces (fixed: the probes do not move).
    probe_faces: Vec<[Mat4; 6]>,
    /// Capture the probes in the next frame (a sun moved, or none captured yet).
    capture_probes: bool,
    /// Clip from world of each sun's shadow-map layer, as last drawn (for `render.fog`'s CPU
    /// reference).
    sun_shadows: Vec<Mat4>,
    composite: composite::CompositePass,
    /// One per cascade, finest first.
    placements: Vec<GridPlacement>,
    /// Write each pixel's cascade weights in colour instead of the indirect light.
    debug_cascades: bool,
    /// What the image shows ([`Renderer::set_debug_view`]) and the pass that draws the views
    /// of the technique's inputs and volumes.
    debug_selection: DebugSelection,
    debug_view: debug_view::DebugViewPass,
    clip_from_world: Mat4,
    eye: Vec3,
    exposure: f32,
    /// Per sun, the view its shadow-map layer and its RSM were last drawn with; `None` until
    /// drawn (or after a failed frame). A view bitwise equal to the new one skips the pass.
    drawn_shadow: Vec<Option<mesh::ViewUniforms>>,
    /// Per cascade, per sun.
    drawn_rsm: Vec<Vec<Option<mesh::ViewUniforms>>>,
    last_passes: Vec<&'static str>,
}

/// The finest cascade's cell size (m) for these settings in a scene of these bounds, as
/// [`Renderer::set_camera`] places the cascades: the outermost cascade is fitted to the scene
/// where its cells are small enough, and each inner one halves the cell.
fn finest_cell_size(settings: &RenderSettings, bounds: (Vec3, Vec3)) -> f32 {
    outer_cell_size(settings, bounds) / (1u32 << (settings.lpv.cascades - 1)) as f32
}

/// The outermost cascade's cell size (m): the volume fitted to the scene where its cells are
/// small enough; else cells that make the finest cascade's `max_cell_size`.
fn outer_cell_size(settings: &RenderSettings, (lo, hi): (Vec3, Vec3)) -> f32 {
    let fitted = GridPlacement::fit_bounds(lo, hi, settings.lpv.grid_resolution, settings.grid_margin_cells);
    fitted.cell_size.min(settings.max_cell_size * (1u32 << (settings.lpv.cascades - 1)) as f32)
}

/// The spot and point lights that get shadow maps and RSMs, in the scene's order, and those past
/// the budget of `max_views` RSMs (one per spot, six per point light): the lights are taken by
/// their flux (W, Rec. 709 luminance, the range window left out), the largest first, each while
/// its views fit what is left (a point light that does not fit leaves room for a spot after
/// it). Ties keep the scene's order.
fn shadowed_lights<'a>(lights: &[&'a Light], max_views: usize) -> (Vec<&'a Light>, Vec<&'a Light>) {
    let views: Vec<Vec<PunctualView>> = lights.iter().map(|l| PunctualView::of(l)).collect();
    let mut order: Vec<usize> = (0..lights.len()).collect();
    let flux = |i: usize| views[i].iter().map(|v| v.flux).sum::<f32>();
    order.sort_by(|&a, &b| flux(b).total_cmp(&flux(a)));
    let mut keep = vec![false; lights.len()];
    let mut left = max_views;
    for i in order {
        if views[i].len() <= left {
            left -= views[i].len();
            keep[i] = true;
        }
    }
    let (mut shadowed, mut rest) = (Vec::new(), Vec::new());
    for (light, keep) in lights.iter().zip(keep) {
        if keep {
            shadowed.push(*light)
        } else {
            rest.push(*light)
        }
    }
    (shadowed, rest)
}

/// A spot or point light as a small light (no shadow map, no RSM): `None` for a sun.
fn small_light(light: &Light) -> Option<CachedLight> {
    match light {
        Light::Directional { .. } => None,
        Light::Point { position, intensity, range, .. } => Some(CachedLight::new(*position, *intensity, *range)),
        Light::Spot { position, direction, intensity, inner_cone, outer_cone, range, .. } => {
            Some(CachedLight::spot(*position, *direction, *intensity, inner_cone.min(*outer_cone), *outer_cone, *range))
        }
    }
}

/// What `lpv` reads of an RSM pass.
fn rsm_inputs_of(r: &mesh::SurfacePass) -> RsmInputs<'_> {
    RsmInputs { depth: &r.depth.1, normal: &r.normal.1, flux: &r.color.1 }
}

/// Whether a pass drawn with `drawn` must be drawn again to show `view`.
fn redraw(drawn: &Option<mesh::ViewUniforms>, view: &mesh::ViewUniforms) -> bool {
    drawn.as_ref().is_none_or(|d| bytemuck::bytes_of(d) != bytemuck::bytes_of(view))
}

impl Renderer {
    /// Directional lights with a shadow map and an RSM each.
    pub const MAX_SUNS: usize = 8;
    /// RSMs of spot and point lights (one per spot, six per point light). The lights of most
    /// flux get them; the others are drawn as deferred lights ([`Renderer::warnings`] says so).
    pub const MAX_PUNCTUAL_RSMS: usize = 24;

    /// Timing labels of the renderer's own passes. `render.shadow` and `render.rsm` (one span
    /// per sun) are timed only in frames that draw them: see [`Renderer::last_frame_passes`].
    pub const PASSES: [&'static str; 5] =
        ["render.shadow", "render.rsm", "render.gbuffer", "render.direct", "render.composite"];
    /// Timing label of the small lights drawn as deferred lights ([`Renderer::set_small_lights`]),
    /// which runs before `render.composite` in frames with any.
    pub const SMALL_LIGHTS_PASS: &'static str = "render.lights";
    /// Timing label of the ambient occlusion ([`RenderSettings::ssao`]), before the composite.
    pub const SSAO_PASS: &'static str = "render.ssao";
    /// Timing label of the screen-space one-bounce light ([`RenderSettings::ssgi`]), after the
    /// direct light and the deferred small lights, before the composite.
    pub const SSGI_PASS: &'static str = "render.ssgi";
    /// Timing label of the glossy reflections ([`RenderSettings::glossy`]), after the volume.
    pub const GLOSSY_PASS: &'static str = "render.glossy";
    /// Timing label of the fog ([`RenderSettings::fog_density`] above 0), after the volume.
    pub const FOG_PASS: &'static str = "render.fog";
    /// Timing label of the probes' application ([`RenderSettings::probes`]); their capture
    /// (`render.probe_capture`) runs only in the frames after a sun moves.
    pub const PROBES_PASS: &'static str = "render.probes";
    pub const PROBE_CAPTURE_PASS: &'static str = "render.probe_capture";

    pub fn new(ctx: &GpuContext, scene: &Scene, settings: &RenderSettings) -> Result<Self, RenderError> {
        settings.validate()?;
        let device = &ctx.device;
        let (w, h) = (settings.width, settings.height);
        let bounds = scene.bounds().ok_or_else(|| RenderError::EmptyScene(scene.name.clone()))?;
        let suns: Vec<Sun> = scene
            .lights
            .iter()
            .filter_map(Light::as_directional)
            .map(|(d, e)| Sun { direction: d.normalize(), irradiance: e })
            .collect();
        if suns.len() > Self::MAX_SUNS {
            return Err(RenderError::TooManySuns { count: suns.len(), max: Self::MAX_SUNS });
        }
        if let Some(sun) = suns.iter().find(|s| !usable_irradiance(s.irradiance)) {
            return Err(RenderError::SunIrradiance(sun.irradiance));
        }
        // Point lights whose range is small next to the finest cell are small lights (cached in
        // the volume or deferred, unshadowed, no RSM); the other spot and point lights get
        // shadow maps and RSMs, the most important first while the RSM budget lasts
        // ([`shadowed_lights`]); the rest are small lights too.
        let small_cell = finest_cell_size(settings, bounds);
        let rule = settings.lpv.light_cache_cells;
        let is_small = |l: &Light| matches!(l, Light::Point { range, .. } if *range <= rule * small_cell && rule > 0.0);
        let candidates: Vec<&Light> =
            scene.lights.iter().filter(|l| l.as_directional().is_none() && !is_small(l)).collect();
        let (shadowed, unshadowed) = shadowed_lights(&candidates, Self::MAX_PUNCTUAL_RSMS);
        let mut warnings = Vec::new();
        if !unshadowed.is_empty() {
            warnings.push(format!(
                "{} of the scene's {} spot and point lights are past the budget of {} RSMs (one per spot, six per point light): the {} of least flux are lit as deferred lights, without shadows or bounce light",
                unshadowed.len(),
                candidates.len(),
                Self::MAX_PUNCTUAL_RSMS,
                unshadowed.len()
            ));
        }
        let small_lights: Vec<CachedLight> = scene
            .lights
            .iter()
            .filter(|l| is_small(l))
            .chain(unshadowed.iter().copied())
            .filter_map(small_light)
            .collect();
        let punctual_views: Vec<PunctualView> = shadowed.iter().flat_map(|l| PunctualView::of(l)).collect();
        // Each spot and point light's shadow layers follow the suns' in the one array, in the
        // order of `punctual_views`; their views are fixed (the lights do not move).
        let scene_corners = views::corners(bounds.0, bounds.1);
        let punctual_shadows: Vec<views::LightView> = punctual_views
            .iter()
            .map(|v| views::spot_view(v.position, v.axis, v.fov, &scene_corners, settings.shadow_size))
            .collect();
        let mut punctuals = Vec::new();
        let mut layer = suns.len();
        for light in &shadowed {
            let Some(mut p) = direct::GpuPunctual::from_light(light) else { continue };
            let count = PunctualView::of(light).len();
            let texel = punctual_shadows[layer - suns.len()].texel_area.sqrt();
            p.shadow = [layer as f32, count as f32, texel, 0.0];
            layer += count;
            punctuals.push(p);
        }
        settings.check_limits(device, suns.len() + punctual_views.len())?;
        // Each light's RSM side from its importance under the VPL budget: a sun's is its
        // irradiance over the finest cascade's RSM square (the volume's bounding sphere), the
        // same side in every cascade.
        let rsm_area = {
            let h = finest_cell_size(settings, bounds);
            let diameter = 3f32.sqrt() * (settings.lpv.grid_resolution as f32 + 1.0) * h;
            diameter * diameter
        };
        let importance: Vec<f32> = suns
            .iter()
            .map(|s| luminance(s.irradiance.to_array()) * rsm_area)
            .chain(punctual_views.iter().map(|v| v.flux))
            .collect();
        let rsm_sides =
            rsm_sides(&importance, settings.vpl_budget, settings.rsm_size, settings.lpv.injection_resolution);
        let (sun_sides, punctual_sides) = rsm_sides.split_at(suns.len());
        let lpv = Cascades::new(device, &settings.lpv, settings.rsm_size, w, h)?;
        let gpu_scene = mesh::GpuScene::new(device, &ctx.queue, scene, settings.glossy);
        let shadow = shadow::ShadowMaps::new(
            device,
            &gpu_scene,
            settings.shadow_size,
            (suns.len() + punctual_views.len()) as u32,
        );
        let rsms: Vec<Vec<mesh::SurfacePass>> = (0..settings.lpv.cascades)
            .map(|_| sun_sides.iter().map(|&side| rsm::rsm_pass(device, &gpu_scene, side)).collect())
            .collect();
        let punctual_rsms: Vec<mesh::SurfacePass> =
            punctual_sides.iter().map(|&side| rsm::rsm_pass(device, &gpu_scene, side)).collect();
        let gbuffer = gbuffer::gbuffer_pass(device, &gpu_scene, w, h);
        let rsm_inputs: Vec<Vec<RsmInputs>> =
            rsms.iter().map(|level| level.iter().chain(&punctual_rsms).map(rsm_inputs_of).collect()).collect();
        let lpv_bindings = lpv.bind(
            device,
            &rsm_inputs,
            &GBufferInputs { depth: &gbuffer.depth.1, normal: &gbuffer.normal.1, albedo: &gbuffer.color.1 },
        )?;
        let direct = direct::DirectPass::new(
            device,
            w,
            h,
            &direct::DirectInputs {
                depth: &gbuffer.depth.1,
                normal: &gbuffer.normal.1,
                albedo: &gbuffer.color.1,
                shadow_maps: &shadow.array_view,
            },
            suns.len(),
            &punctuals,
            &punctual_shadows.iter().map(|v| v.clip_from_world).collect::<Vec<_>>(),
        );
        let deferred_lights = small_lights::DeferredLights::new(device, w, h);
        let ssao = ssao::pass(device, w, h, &gbuffer.depth.1, &gbuffer.normal.1);
        let ssgi = ssgi::pass(
            device,
            w,
            h,
            &ssgi::SsgiInputs {
                depth: &gbuffer.depth.1,
                normal: &gbuffer.normal.1,
                albedo: &gbuffer.color.1,
                direct: &direct.output_view,
                small_lights: &deferred_lights.output_view,
            },
        );
        // Full size only when on: two RGBA32F images otherwise unused.
        let glossy_size = if settings.glossy { (w, h) } else { (1, 1) };
        let glossy = glossy::pass(
            device,
            &ctx.queue,
            glossy_size,
            [&gbuffer.depth.1, &gbuffer.normal.1, &gbuffer.color.1],
            &lpv.levels()
                .iter()
                .map(|l| cascaded::CascadeVolumes { all: l.volume_textures(), ring: l.ring_volume_textures() })
                .collect::<Vec<_>>(),
        );
        let volumes: Vec<cascaded::CascadeVolumes> = lpv
            .levels()
            .iter()
            .map(|l| cascaded::CascadeVolumes { all: l.volume_textures(), ring: l.ring_volume_textures() })
            .collect();
        let fog = fog::pass(
            device,
            if settings.fog_density > 0.0 { (w, h) } else { (1, 1) },
            &gbuffer.depth.1,
            &shadow.array_view,
            &direct.suns,
            &volumes,
        );
        // The scene's probes, then the settings'.
        let all_probes: Vec<probes::LightProbe> = scene.probes.iter().chain(&settings.probes).copied().collect();
        if all_probes.len() > probes::MAX_PROBES {
            return Err(RenderError::TooManyProbes { count: all_probes.len(), max: probes::MAX_PROBES });
        }
        if let Some(p) = all_probes.iter().find(|p| !(p.position.is_finite() && p.radius > 0.0 && p.radius.is_finite()))
        {
            return Err(RenderError::Probe(*p));
        }
        let probes = probes::ProbePass::new(
            device,
            &gpu_scene,
            &all_probes,
            if all_probes.is_empty() { (1, 1) } else { (w, h) },
            &probes::ProbeInputs {
                depth: &gbuffer.depth.1,
                normal: &gbuffer.normal.1,
                albedo: &gbuffer.color.1,
                shadow_maps: &shadow.array_view,
                suns: &direct.suns,
                volumes: &volumes,
            },
        );
        let probe_faces = all_probes.iter().map(|p| probes::face_views(p.position, &scene_corners)).collect();
        let composite = composite::CompositePass::new(
            device,
            w,
            h,
            &composite::CompositeInputs {
                direct: &direct.output_view,
                indirect: lpv.indirect(),
                small_lights: &deferred_lights.output_view,
                ambient_occlusion: &ssao.output_view,
                ssgi: &ssgi.output_view,
                specular: &glossy.output().create_view(&Default::default()),
                fog: &fog.output().create_view(&Default::default()),
                probes: &probes.output.create_view(&Default::default()),
            },
        );
        ctx.check()?;
        let mut r = Self {
            settings: settings.clone(),
            scene: gpu_scene,
            bounds,
            suns,
            shadow,
            rsms,
            punctual_views,
            punctual_shadows: punctual_shadows.iter().map(|v| v.clip_from_world).collect(),
            punctual_rsms,
            drawn_punctual: Vec::new(),
            gbuffer,
            lpv,
            lpv_bindings,
            direct,
            rsm_sides: rsm_sides.clone(),
            small_lights,
            warnings,
            small_split: None,
            light_cache_cells: rule,
            deferred_lights,
            ssao,
            ssgi,
            glossy,
            fog,
            probes,
            probe_faces,
            capture_probes: true,
            sun_shadows: Vec::new(),
            composite,
            placements: Vec::new(),
            debug_cascades: false,
            debug_selection: DebugSelection::default(),
            debug_view: debug_view::DebugViewPass::new(device),
            clip_from_world: Mat4::IDENTITY,
            eye: Vec3::ZERO,
            exposure: 1.0,
            drawn_shadow: Vec::new(),
            drawn_rsm: Vec::new(),
            last_passes: Vec::new(),
        };
        r.invalidate_light_maps();
        r.set_camera(&scene.default_camera())?;
        Ok(r)
    }

    pub fn settings(&self) -> &RenderSettings {
        &self.settings
    }

    /// Drop the history of the sweep's temporal jitter ([`lpv::Cascades::reset_history`]): the
    /// next frame is taken alone. For a cut, or to measure one setting against another.
    pub fn reset_history(&self) {
        self.lpv.reset_history();
    }

    /// Many small lights (lamps, particles, sparks), replacing the last list: each point light
    /// is cached in the volume (`lpv.lights`, N.5.6.1) while its range is at most
    /// [`Renderer::light_cache_cells`] cells of the finest cascade and the volume (the outermost
    /// cascade's box) holds it, and drawn as a deferred light (`render.lights`) otherwise: a
    /// light outside every volume has no cell to hold its light (the split follows a volume that
    /// moves); spot lights and lights without a range always are deferred. Neither
    /// way casts a shadow or bounces. The list starts with the scene's own point lights that the
    /// rule caches when the renderer is made and its spot and point lights past the RSM budget
    /// ([`Renderer::MAX_PUNCTUAL_RSMS`]); a new list replaces them too.
    pub fn set_small_lights(&mut self, lights: &[CachedLight]) -> Result<(), RenderError> {
        if let Some(index) = lights.iter().position(|l| !l.is_valid()) {
            return Err(RenderError::Lpv(LpvError::CachedLight { index }));
        }
        self.small_lights = lights.to_vec();
        self.small_split = None;
        Ok(())
    }

    /// The side of each light's RSM under [`RenderSettings::vpl_budget`]: the suns' first, then
    /// one per spot light and six per point light with a shadow map.
    pub fn rsm_sides(&self) -> &[u32] {
        &self.rsm_sides
    }

    /// The small lights ([`Renderer::set_small_lights`]).
    pub fn small_lights(&self) -> &[CachedLight] {
        &self.small_lights
    }

    /// What the renderer made of the scene differently from what it asks for, one line each
    /// (spot and point lights past the RSM budget drawn without shadows): for a caller to show.
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// The radius-to-cell rule the small lights are split by (`lpv::Settings::light_cache_cells`
    /// when the renderer was made).
    pub fn light_cache_cells(&self) -> f32 {
        self.light_cache_cells
    }

    /// Change the radius-to-cell rule of the small lights from the next frame on (0 to
    /// `lpv::lights::MAX_RANGE_CELLS`; 0 draws every one as a deferred light). The scene's
    /// spot and point lights that have shadow maps keep them.
    pub fn set_light_cache_cells(&mut self, cells: f32) -> Result<(), RenderError> {
        if !(0.0..=lpv::lights::MAX_RANGE_CELLS).contains(&cells) {
            return Err(RenderError::Lpv(LpvError::LightCacheCells(cells)));
        }
        self.light_cache_cells = cells;
        self.small_split = None;
        Ok(())
    }

    /// How many small lights the last frame cached in the volume and drew as deferred lights.
    pub fn small_light_split(&self) -> (u32, u32) {
        (self.lpv.levels()[0].cached_light_count(), self.deferred_lights.count())
    }

    /// Split the small lights by the rule at the finest cascade's current cell size, and by
    /// the outermost cascade's box: a light outside every volume has no cell to be cached in.
    fn split_small_lights(&mut self, ctx: &GpuContext) -> Result<(), RenderError> {
        let h = self.placements[0].cell_size;
        let outer = *self.placements.last().expect("a renderer has at least one cascade");
        let key =
            SmallSplitKey { cell: h, cells: self.light_cache_cells, outer: (outer.origin.to_array(), outer.cell_size) };
        if self.small_split == Some(key) {
            return Ok(());
        }
        let limit = self.light_cache_cells * h;
        let (cached, deferred): (Vec<CachedLight>, Vec<CachedLight>) = self.small_lights.iter().partition(|l| {
            self.light_cache_cells > 0.0 && l.range <= limit && l.is_cacheable() && outer.holds(Vec3::from(l.position))
        });
        self.lpv.set_cached_lights(&ctx.device, &ctx.queue, &cached)?;
        let g = &self.gbuffer;
        let views = small_lights::GBufferViews { depth: &g.depth.1, normal: &g.normal.1, albedo: &g.color.1 };
        self.deferred_lights.set(&ctx.device, &ctx.queue, &views, &deferred);
        self.small_split = Some(key);
        Ok(())
    }

    /// The finest cascade's placement (the volume's, with one cascade).
    pub fn placement(&self) -> GridPlacement {
        self.placements[0]
    }

    /// The technique's volumes (for their debug images and buffers).
    pub fn cascades(&self) -> &Cascades {
        &self.lpv
    }

    /// Every cascade's placement, finest first.
    pub fn placements(&self) -> &[GridPlacement] {
        &self.placements
    }

    /// On: the next frames' indirect image shows each pixel's cascade weights in the colours of
    /// [`lpv::cascade::DEBUG_PALETTE`] (red the finest) instead of light.
    pub fn set_debug_cascades(&mut self, on: bool) {
        self.debug_cascades = on;
    }

    /// What the image ([`Renderer::final_texture`], [`FrameImages::final_rgba8`]) shows from
    /// the next frame (or [`Renderer::recomposite`]) on: the image, the direct or the indirect
    /// light alone, the cascades in false colour, a sun's RSM, or a slice of the light or the
    /// geometry volume ([`DebugView`]; the linear outputs of [`Renderer::read_images`] stay
    /// the image's). A selection this frame cannot show (no such sun, cascade or slice, the
    /// geometry volume with occlusion off) is an error and leaves the last one in place.
    pub fn set_debug_view(&mut self, ctx: &GpuContext, selection: DebugSelection) -> Result<(), RenderError> {
        let view = selection.view;
        let fail = |reason: String| Err(RenderError::DebugView { view: view.name(), reason });
        let cascades = self.settings.lpv.cascades;
        let n = self.settings.lpv.grid_resolution;
        if view.mode().is_some() && selection.cascade >= cascades {
            return fail(format!("cascade {} does not exist ({cascades} cascades)", selection.cascade));
        }
        let c = selection.cascade as usize;
        let mut uniforms = debug_view::DebugUniforms {
            mode: view.mode().unwrap_or(0),
            source_size: n,
            slice: selection.slice,
            sources: 0,
            exposure: self.exposure,
            unit: 0.0,
            _pad0: 0.0,
            _pad1: 0.0,
        };
        let volume = self.lpv.levels()[c.min(cascades as usize - 1)].outputs().volume;
        let source = match view {
            DebugView::Final | DebugView::Direct | DebugView::Indirect | DebugView::Cascades => None,
            DebugView::RsmFlux | DebugView::RsmNormal | DebugView::RsmDepth => {
                let Some(rsm) = self.rsms[c].get(selection.sun as usize) else {
                    return fail(format!("sun {} does not exist (the scene has {})", selection.sun, self.suns.len()));
                };
                uniforms.source_size = rsm.depth.0.width();
                let color = if view == DebugView::RsmNormal { &rsm.normal.1 } else { &rsm.color.1 };
                Some(debug_view::DebugSource::Rsm { color, depth: &rsm.depth.1 })
            }
            DebugView::Volume => {
                if selection.slice >= n {
                    return fail(format!("slice {} is outside the volume (0 to {})", selection.slice, n - 1));
                }
                Some(debug_view::DebugSource::Volume(volume))
            }
            DebugView::GeometryVolume => {
                let level = &self.lpv_bindings.levels()[c];
                let (Some(buffer), Some(unit)) = (level.geometry_volume(), level.geometry_volume_unit()) else {
                    return fail("the geometry volume is off (occlusion off)".to_string());
                };
                let m = n as u64 + 1;
                if selection.slice as u64 >= m {
                    return fail(format!("slice {} is outside the geometry volume (0 to {n})", selection.slice));
                }
                // [source][cell][6] then the albedo volume's [cell][4] (lpv::LpvBindings).
                let words = buffer.size() / 4;
                uniforms.sources = ((words - 4 * m * m * m) / (6 * m * m * m)) as u32;
                uniforms.source_size = m as u32;
                uniforms.unit = unit as f32;
                Some(debug_view::DebugSource::Geometry(buffer))
            }
        };
        self.debug_view.bind(&ctx.device, &ctx.queue, &self.composite.output, source.map(|s| (s, uniforms)));
        self.debug_cascades = view == DebugView::Cascades;
        self.debug_selection = selection;
        Ok(())
    }

    /// The RSM of sun `sun` in cascade `cascade` as last drawn, for the debug views' CPU
    /// reference: its side, its flux (or with `normal` its world normal) as rgba, its depth.
    pub fn read_rsm(
        &self,
        ctx: &GpuContext,
        cascade: usize,
        sun: usize,
        normal: bool,
    ) -> Result<(u32, Vec<f32>, Vec<f32>), RenderError> {
        let rsm = &self.rsms[cascade][sun];
        let color = ctx.read_texture_f32(if normal { &rsm.normal.0 } else { &rsm.color.0 })?;
        let depth = bytemuck::pod_collect_to_vec(&ctx.read_texture_bytes(&rsm.depth.0)?);
        Ok((rsm.depth.0.width(), color, depth))
    }

    /// Cascade `cascade`'s geometry volume as i32 (see [`lpv::LpvBindings::geometry_volume`])
    /// and its fixed-point unit, when occlusion is on.
    pub fn read_geometry_volume(
        &self,
        ctx: &GpuContext,
        cascade: usize,
    ) -> Result<Option<(Vec<i32>, f64)>, RenderError> {
        let level = &self.lpv_bindings.levels()[cascade];
        match (level.geometry_volume(), level.geometry_volume_unit()) {
            (Some(b), Some(unit)) => Ok(Some((bytemuck::pod_collect_to_vec(&ctx.read_buffer(b)?), unit))),
            _ => Ok(None),
        }
    }

    /// Cascade `cascade`'s irradiance by axis as `lpv.apply` read it in the last frame
    /// ([`lpv::Lpv::axis_irradiance_texture`]: slab `s` of the slots `+x, -x, +y, -y, +z, -z`,
    /// then `z`, `y`, `x`; rgb, W/m^2), `None` where the lookup has no such volume (without the
    /// sweep).
    pub fn read_axis_irradiance(&self, ctx: &GpuContext, cascade: usize) -> Result<Option<Vec<[f32; 3]>>, RenderError> {
        let texture = self.lpv.levels()[cascade].axis_irradiance_texture();
        if texture.size().width <= 1 {
            return Ok(None);
        }
        let v = ctx.read_texture_f32(texture)?;
        Ok(Some(v.chunks_exact(4).map(|c| [c[0], c[1], c[2]]).collect()))
    }

    /// The debug view shown ([`Renderer::set_debug_view`]).
    pub fn debug_view(&self) -> DebugSelection {
        self.debug_selection
    }

    /// The composite's weights of the direct and the indirect light for the debug view.
    fn composite_weights(&self) -> [f32; 2] {
        match self.debug_selection.view {
            DebugView::Direct => [1.0, 0.0],
            DebugView::Indirect => [0.0, 1.0],
            _ => [1.0, 1.0],
        }
    }

    pub fn set_camera(&mut self, camera: &Camera) -> Result<(), RenderError> {
        let bad = |reason| Err(RenderError::Camera { name: camera.name.clone(), reason });
        let forward = camera.target - camera.eye;
        if !(camera.eye.is_finite() && camera.target.is_finite() && camera.up.is_finite()) {
            return bad("a position or direction is not finite");
        }
        if forward.length() < 1e-6 {
            return bad("the eye and the target are the same point");
        }
        if forward.normalize().cross(camera.up.normalize_or_zero()).length() < 1e-4 {
            return bad("the up direction is parallel to the view direction");
        }
        if !(camera.yfov > 1e-3 && camera.yfov < std::f32::consts::PI - 1e-3) {
            return bad("the vertical field of view must lie strictly between 0 and 180 degrees");
        }
        if !(camera.znear > 0.0 && camera.zfar > camera.znear) {
            return bad("the near and far planes must satisfy 0 < near < far");
        }
        self.clip_from_world =
            views::camera_clip_from_world(camera, self.settings.width as f32 / self.settings.height as f32);
        self.eye = camera.eye;
        let (lo, hi) = self.bounds;
        let n = self.settings.lpv.grid_resolution;
        let levels = self.settings.lpv.cascades;
        let outer_cell = outer_cell_size(&self.settings, self.bounds);
        self.placements = lpv::cascade::place(&PlaceInputs {
            eye: camera.eye,
            forward: camera.target - camera.eye,
            scene: (lo, hi),
            resolution: n,
            count: levels,
            outer_cell,
            view_shift: self.settings.cascade_view_shift,
            inner_margin_cells: (lpv::reference::cascade::BORDER_CELLS as f32) + self.settings.lpv.cascade_blend_cells,
            snap: self.settings.stabilize,
        });
        Ok(())
    }

    /// Make the volume (the cascades, the finest of `cell_size`) follow `centre` (m) until the
    /// next [`Renderer::set_camera`], which places it again: snapped to whole cells when
    /// stabilizing, exactly centred otherwise, wherever the scene is.
    pub fn set_volume_centre(&mut self, centre: Vec3, cell_size: f32) -> Result<(), RenderError> {
        if !(cell_size.is_finite() && cell_size > 0.0) {
            return Err(RenderError::CellSize(cell_size));
        }
        if !centre.is_finite() {
            return Err(RenderError::VolumeCentre(centre));
        }
        let levels = self.settings.lpv.cascades;
        let far = Vec3::splat(1e9);
        self.placements = lpv::cascade::place(&PlaceInputs {
            eye: centre,
            forward: Vec3::X,
            scene: (centre - far, centre + far),
            resolution: self.settings.lpv.grid_resolution,
            count: levels,
            outer_cell: cell_size * (1u32 << (levels - 1)) as f32,
            view_shift: 0.0,
            inner_margin_cells: 0.0,
            snap: self.settings.stabilize,
        });
        Ok(())
    }

    /// The scene's directional lights: unit direction of travel and irradiance (W/m^2).
    pub fn suns(&self) -> Vec<(Vec3, Vec3)> {
        self.suns.iter().map(|s| (s.direction, s.irradiance)).collect()
    }

    /// Turn the `index`-th directional light to `direction` (of travel).
    pub fn set_sun_direction(&mut self, index: usize, direction: Vec3) -> Result<(), RenderError> {
        let count = self.suns.len();
        let sun = self.suns.get_mut(index).ok_or(RenderError::NoSun { index, count })?;
        if !(direction.is_finite() && direction.length() > 1e-6) {
            return Err(RenderError::SunDirection(direction));
        }
        sun.direction = direction.normalize();
        self.capture_probes = true;
        Ok(())
    }

    /// Sun `index`'s irradiance on a surface perpendicular to it (W/m^2 per channel) from the
    /// next frame on. Each light's share of the VPL budget ([`rsm_sides`]) stays the one the
    /// renderer was built with.
    pub fn set_sun_irradiance(&mut self, index: usize, irradiance: Vec3) -> Result<(), RenderError> {
        let count = self.suns.len();
        let sun = self.suns.get_mut(index).ok_or(RenderError::NoSun { index, count })?;
        if !usable_irradiance(irradiance) {
            return Err(RenderError::SunIrradiance(irradiance));
        }
        sun.irradiance = irradiance;
        self.capture_probes = true;
        Ok(())
    }

    /// Linear radiance is multiplied by this before tone mapping.
    pub fn set_exposure(&mut self, exposure: f32) {
        self.exposure = exposure;
    }

    /// Bytes of GPU memory of the scene's textures (all mip levels).
    pub fn texture_bytes(&self) -> u64 {
        self.scene.texture_bytes
    }

    /// Bytes of GPU memory held by the technique (the volume and its passes, and the small lights'
    /// deferred pass).
    pub fn lpv_bytes(&self) -> u64 {
        self.lpv.gpu_bytes() + self.lpv_bindings.gpu_bytes() + self.deferred_lights.gpu_bytes()
    }

    /// Timing labels of the technique's passes that these settings run.
    pub fn lpv_passes(&self) -> Vec<&'static str> {
        self.lpv.passes()
    }

    /// The least traffic and arithmetic of the technique's passes per frame (`lpv::cost`).
    pub fn lpv_pass_costs(&self) -> Vec<lpv::cost::PassCost> {
        self.lpv.pass_costs(&self.lpv_bindings)
    }

    /// The renderer's own passes (labels of [`Renderer::PASSES`]) that the last
    /// [`Renderer::render`] encoded, in order, one per sun for `render.shadow` and `render.rsm`;
    /// a shadow map or RSM whose view did not change is not drawn again.
    pub fn last_frame_passes(&self) -> &[&'static str] {
        &self.last_passes
    }

    /// Draw every shadow map and RSM in the next frame even if its view did not change (to time
    /// them, for instance).
    pub fn invalidate_light_maps(&mut self) {
        self.drawn_shadow = vec![None; self.suns.len() + self.punctual_views.len()];
        self.drawn_rsm = vec![vec![None; self.suns.len()]; self.rsms.len()];
        self.drawn_punctual = vec![None; self.punctual_views.len()];
    }

    /// Encode and submit one frame; with `timer`, every pass it encodes is timed.
    pub fn render(&mut self, ctx: &GpuContext, timer: Option<&mut GpuTimer>) -> Result<(), RenderError> {
        let result = self.render_frame(ctx, timer);
        if result.is_err() {
            // What was submitted is unknown: draw the light maps afresh next time.
            self.invalidate_light_maps();
        }
        result
    }

    fn render_frame(&mut self, ctx: &GpuContext, mut timer: Option<&mut GpuTimer>) -> Result<(), RenderError> {
        let (queue, device) = (&ctx.queue, &ctx.device);
        let (lo, hi) = self.bounds;
        let scene_corners = views::corners(lo, hi);
        let snap = self.settings.stabilize.then_some(self.settings.rsm_size / self.settings.lpv.injection_resolution);
        // Per cascade, per sun: the RSM covers the cascade's geometry volume too, whose outer
        // cells reach half a cell beyond the light volume (VPLs out there are dropped by
        // injection).
        let mut rsm_frames: Vec<Vec<RsmFrame>> = Vec::with_capacity(self.placements.len());
        let mut rsm_uniforms: Vec<Vec<Option<mesh::ViewUniforms>>> = Vec::with_capacity(self.placements.len());
        for (c, placement) in self.placements.iter().enumerate() {
            let half = glam::Vec3::splat(0.5 * placement.cell_size);
            let rsm_corners = views::corners(placement.origin - half, placement.max() + half);
            let casters: Vec<Vec3> = scene_corners.iter().chain(&rsm_corners).copied().collect();
            let (mut frames, mut uniforms) = (Vec::new(), Vec::new());
            for (i, sun) in self.suns.iter().enumerate() {
                let side = self.rsm_sides[i];
                let rsm_view = views::fit_light_view_snapped(sun.direction, &rsm_corners, &casters, side, snap);
                let towards = -sun.direction;
                let rsm_u = mesh::ViewUniforms::orthographic(rsm_view.clip_from_world, towards, sun.irradiance);
                if redraw(&self.drawn_rsm[c][i], &rsm_u) {
                    queue.write_buffer(&self.rsms[c][i].view.buffer, 0, bytemuck::bytes_of(&rsm_u));
                    uniforms.push(Some(rsm_u));
                } else {
                    uniforms.push(None);
                }
                frames.push(RsmFrame {
                    world_from_light_clip: rsm_view.clip_from_world.inverse(),
                    flux_scale: rsm_view.texel_area,
                    light: towards.extend(0.0),
                    irradiance: sun.irradiance,
                });
            }
            rsm_frames.push(frames);
            rsm_uniforms.push(uniforms);
        }
        // Each spot's RSM covers its cone up to the farthest corner of the scene, the same for
        // every cascade: drawn again only when the light changes.
        let mut punctual_uniforms = Vec::with_capacity(self.punctual_views.len());
        for (i, spot) in self.punctual_views.iter().enumerate() {
            let side = self.rsm_sides[self.suns.len() + i];
            let view = views::spot_view(spot.position, spot.axis, spot.fov, &scene_corners, side);
            let u = mesh::ViewUniforms::spot(
                view.clip_from_world,
                spot.position,
                spot.axis,
                spot.intensity,
                (spot.cos_inner, spot.cos_outer),
                spot.inv_range,
            );
            if redraw(&self.drawn_punctual[i], &u) {
                queue.write_buffer(&self.punctual_rsms[i].view.buffer, 0, bytemuck::bytes_of(&u));
                punctual_uniforms.push(Some(u));
            } else {
                punctual_uniforms.push(None);
            }
            let frame = RsmFrame {
                world_from_light_clip: view.clip_from_world.inverse(),
                flux_scale: view.texel_area,
                light: spot.position.extend(1.0),
                // No single irradiance: the geometry volume reads no albedo from it.
                irradiance: Vec3::ZERO,
            };
            for frames in &mut rsm_frames {
                frames.push(frame);
            }
        }
        // A spot's or a point's RSM drawn again means its light changed, which the sweep's
        // history does not see by itself (a sun's direction and irradiance it does; a sun's RSM
        // is also drawn again when its window follows the volume, which changes no light).
        if punctual_uniforms.iter().any(Option::is_some) {
            self.lpv.note_change();
        }
        let mut gpu_suns = Vec::with_capacity(self.suns.len());
        let mut shadow_uniforms = Vec::with_capacity(self.suns.len());
        for (i, sun) in self.suns.iter().enumerate() {
            // The whole scene: independent of the camera, so it is drawn again only when the sun
            // turns.
            let shadow_view =
                views::fit_light_view(sun.direction, &scene_corners, &scene_corners, self.settings.shadow_size);
            let shadow_u =
                mesh::ViewUniforms::orthographic(shadow_view.clip_from_world, -sun.direction, sun.irradiance);
            if redraw(&self.drawn_shadow[i], &shadow_u) {
                queue.write_buffer(&self.shadow.views[i].buffer, 0, bytemuck::bytes_of(&shadow_u));
                shadow_uniforms.push(Some(shadow_u));
            } else {
                shadow_uniforms.push(None);
            }
            gpu_suns.push(direct::GpuSun::new(
                shadow_view.clip_from_world,
                sun.direction,
                sun.irradiance,
                shadow_view.texel_size,
                self.settings.shadow_size,
            ));
        }
        for (j, (view, m)) in self.punctual_views.iter().zip(&self.punctual_shadows).enumerate() {
            let layer = self.suns.len() + j;
            let u = mesh::ViewUniforms::perspective(*m, view.position);
            if redraw(&self.drawn_shadow[layer], &u) {
                queue.write_buffer(&self.shadow.views[layer].buffer, 0, bytemuck::bytes_of(&u));
                shadow_uniforms.push(Some(u));
            } else {
                shadow_uniforms.push(None);
            }
        }
        queue.write_buffer(
            &self.gbuffer.view.buffer,
            0,
            bytemuck::bytes_of(&mesh::ViewUniforms::perspective(self.clip_from_world, self.eye)),
        );
        self.split_small_lights(ctx)?;
        self.deferred_lights.prepare(queue, self.clip_from_world);
        let world_from_clip = self.clip_from_world.inverse();
        self.lpv.prepare(
            queue,
            &self.lpv_bindings,
            &CascadeFrame {
                placements: &self.placements,
                rsms: &rsm_frames,
                world_from_clip,
                debug: self.debug_cascades,
            },
        )?;
        self.direct.prepare(queue, world_from_clip, &gpu_suns);
        if self.settings.ssao {
            self.ssao.prepare(queue, bytemuck::bytes_of(&self.ssao_params().uniforms()));
        }
        if self.settings.ssgi {
            self.ssgi.prepare(queue, bytemuck::bytes_of(&self.ssgi_params().uniforms()));
        }
        self.sun_shadows = gpu_suns.iter().map(|s| Mat4::from_cols_array_2d(&s.shadow_from_world)).collect();
        if self.probes.runs() {
            let cascades = (&self.placements[..], self.settings.lpv.cascade_blend_cells);
            self.probes.prepare(queue, &self.probe_faces, self.suns.len() as u32, self.clip_from_world, cascades);
        }
        if self.settings.fog_density > 0.0 {
            let p = self.fog_params();
            self.fog.prepare(queue, |c| bytemuck::bytes_of(&p.uniforms(c)).to_vec());
        }
        if self.settings.glossy {
            let p = self.glossy_params();
            self.glossy.prepare(queue, |c| bytemuck::bytes_of(&p.uniforms(c)).to_vec());
        }
        self.composite.prepare(queue, self.exposure, &self.settings, self.probes.runs(), self.composite_weights());
        self.debug_view.set_exposure(queue, self.exposure);

        if let Some(t) = timer.as_deref_mut() {
            t.begin_frame();
        }
        let mut enc = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("render.frame") });
        let [l_shadow, l_rsm, l_gbuffer, l_direct, l_composite] = Self::PASSES;
        let mut passes = Vec::with_capacity((1 + self.placements.len()) * self.suns.len() + 3);
        for (i, drawn) in shadow_uniforms.iter().enumerate() {
            if drawn.is_some() {
                self.shadow.encode(&mut enc, &self.scene, i, timer.as_deref_mut().and_then(|t| t.render(l_shadow)));
                passes.push(l_shadow);
            }
        }
        for (c, level) in rsm_uniforms.iter().enumerate() {
            for (i, drawn) in level.iter().enumerate() {
                if drawn.is_some() {
                    self.rsms[c][i].encode(&mut enc, &self.scene, timer.as_deref_mut().and_then(|t| t.render(l_rsm)));
                    passes.push(l_rsm);
                }
            }
        }
        for (i, drawn) in punctual_uniforms.iter().enumerate() {
            if drawn.is_some() {
                self.punctual_rsms[i].encode(&mut enc, &self.scene, timer.as_deref_mut().and_then(|t| t.render(l_rsm)));
                passes.push(l_rsm);
            }
        }
        let capture = self.probes.runs() && self.capture_probes;
        if capture {
            // After the shadow maps it reads; its many small passes are timed as one.
            self.probes.encode_capture(&mut enc, &self.scene);
            passes.push(Self::PROBE_CAPTURE_PASS);
        }
        passes.extend([l_gbuffer, l_direct]);
        self.gbuffer.encode(&mut enc, &self.scene, timer.as_deref_mut().and_then(|t| t.render(l_gbuffer)));
        self.lpv.encode(&mut enc, &self.lpv_bindings, timer.as_deref_mut());
        self.direct.encode(&mut enc, timer.as_deref_mut().and_then(|t| t.compute(l_direct)));
        if self.settings.glossy {
            self.glossy.encode(&mut enc, timer.as_deref_mut().and_then(|t| t.compute(Self::GLOSSY_PASS)));
            passes.push(Self::GLOSSY_PASS);
        }
        if self.probes.runs() {
            self.probes.encode_apply(&mut enc, timer.as_deref_mut().and_then(|t| t.compute(Self::PROBES_PASS)));
            passes.push(Self::PROBES_PASS);
        }
        if self.settings.fog_density > 0.0 {
            self.fog.encode(&mut enc, timer.as_deref_mut().and_then(|t| t.compute(Self::FOG_PASS)));
            passes.push(Self::FOG_PASS);
        }
        if self.settings.ssao {
            self.ssao.encode(&mut enc, timer.as_deref_mut().and_then(|t| t.compute(Self::SSAO_PASS)));
            passes.push(Self::SSAO_PASS);
        }
        if self.deferred_lights.runs() {
            let l_lights = Self::SMALL_LIGHTS_PASS;
            self.deferred_lights.encode(&mut enc, timer.as_deref_mut().and_then(|t| t.render(l_lights)));
            passes.push(l_lights);
        }
        if self.settings.ssgi {
            self.ssgi.encode(&mut enc, timer.as_deref_mut().and_then(|t| t.compute(Self::SSGI_PASS)));
            passes.push(Self::SSGI_PASS);
        }
        passes.push(l_composite);
        self.composite.encode(&mut enc, timer.as_deref_mut().and_then(|t| t.compute(l_composite)));
        if self.debug_view.runs() {
            let l = debug_view::DebugViewPass::LABEL;
            self.debug_view.encode(&mut enc, &self.composite.output, timer.as_deref_mut().and_then(|t| t.compute(l)));
            passes.push(l);
        }
        if let Some(t) = timer.as_deref() {
            t.resolve(&mut enc);
        }
        queue.submit([enc.finish()]);
        ctx.take_errors()?;
        for (drawn, new) in self.drawn_shadow.iter_mut().zip(shadow_uniforms) {
            *drawn = new.or(*drawn);
        }
        for (level, new) in self.drawn_rsm.iter_mut().zip(rsm_uniforms) {
            for (drawn, new) in level.iter_mut().zip(new) {
                *drawn = new.or(*drawn);
            }
        }
        for (drawn, new) in self.drawn_punctual.iter_mut().zip(punctual_uniforms) {
            *drawn = new.or(*drawn);
        }
        self.last_passes = passes;
        if capture {
            self.capture_probes = false;
        }
        Ok(())
    }

    /// Tone-map the last frame's direct and indirect light again with the current exposure
    /// (after [`Renderer::set_exposure`]) without rendering a new frame: only the composite
    /// pass runs.
    pub fn recomposite(&mut self, ctx: &GpuContext) -> Result<(), RenderError> {
        self.composite.prepare(&ctx.queue, self.exposure, &self.settings, self.probes.runs(), self.composite_weights());
        self.debug_view.set_exposure(&ctx.queue, self.exposure);
        let mut enc =
            ctx.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("render.recomposite") });
        self.composite.encode(&mut enc, None);
        self.debug_view.encode(&mut enc, &self.composite.output, None);
        ctx.queue.submit([enc.finish()]);
        ctx.take_errors()?;
        Ok(())
    }

    /// Every floating-point image and volume a frame writes, named: the direct light, the
    /// deferred small lights', each cascade's SH volumes (R, G, B, and its ring's) and the
    /// indirect light it writes, and the outputs of the passes that are on (SSAO, SSGI, probes,
    /// glossy, fog). For checks of whole frames, such as `lpv soak`'s count of NaN and
    /// infinities ([`lpv::finite::NonFiniteCounter`]).
    pub fn float_outputs(&self) -> Vec<(String, &wgpu::Texture)> {
        let mut v: Vec<(String, &wgpu::Texture)> =
            vec![("direct".into(), &self.direct.output), ("lights".into(), &self.deferred_lights.output)];
        for (k, level) in self.lpv.levels().iter().enumerate() {
            for (c, t) in ["r", "g", "b"].iter().zip(level.volume_textures()) {
                v.push((format!("cascade {k} volume {c}"), t));
            }
            if let Some(ring) = level.ring_volume_textures() {
                for (c, t) in ["r", "g", "b"].iter().zip(ring) {
                    v.push((format!("cascade {k} ring volume {c}"), t));
                }
            }
            v.push((format!("cascade {k} indirect"), level.indirect_texture()));
        }
        if self.settings.ssao {
            v.push(("ssao".into(), &self.ssao.output));
        }
        if self.settings.ssgi {
            v.push(("ssgi".into(), &self.ssgi.output));
        }
        if self.probes.runs() {
            v.push(("probes".into(), &self.probes.output));
        }
        if self.settings.glossy {
            v.push(("specular".into(), self.glossy.output()));
        }
        if self.settings.fog_density > 0.0 {
            v.push(("fog".into(), self.fog.output()));
        }
        v
    }

    /// Read the last frame's images back (waits for the GPU).
    pub fn read_images(&self, ctx: &GpuContext) -> Result<FrameImages, RenderError> {
        let rgb = |v: Vec<f32>| v.chunks_exact(4).map(|c| [c[0], c[1], c[2]]).collect::<Vec<_>>();
        let mut direct = rgb(ctx.read_texture_f32(&self.direct.output)?);
        if self.deferred_lights.count() > 0 {
            for (d, l) in direct.iter_mut().zip(self.read_deferred_lights(ctx)?) {
                *d = [d[0] + l[0], d[1] + l[1], d[2] + l[2]];
            }
        }
        let mut indirect = rgb(ctx.read_texture_f32(self.lpv.indirect_texture())?);
        if let Some(probes) = self.read_probes(ctx)? {
            for (c, p) in indirect.iter_mut().zip(probes) {
                *c = [0, 1, 2].map(|k| (c[k] + p[k]).max(0.0));
            }
        }
        if let Some(ao) = self.read_ambient_occlusion(ctx)? {
            for (c, a) in indirect.iter_mut().zip(ao) {
                *c = c.map(|v| v * a);
            }
        }
        if let Some(gi) = self.read_ssgi(ctx)? {
            for (c, g) in indirect.iter_mut().zip(gi) {
                *c = [c[0] + g[0], c[1] + g[1], c[2] + g[2]];
            }
        }
        Ok(FrameImages {
            width: self.settings.width,
            height: self.settings.height,
            direct,
            indirect,
            specular: self.read_specular(ctx)?,
            fog: self.read_fog(ctx)?,
            final_rgba8: self.read_final(ctx)?,
        })
    }

    /// The last frame's radiance of the small lights drawn as deferred lights (`render.lights`;
    /// [`FrameImages::direct`] includes it), row-major rgb.
    pub fn read_deferred_lights(&self, ctx: &GpuContext) -> Result<Vec<[f32; 3]>, RenderError> {
        let v = ctx.read_texture_f32(&self.deferred_lights.output)?;
        Ok(v.chunks_exact(4).map(|c| [c[0], c[1], c[2]]).collect())
    }

    /// The surface each pixel of the last frame sees: world position and unit normal, `None`
    /// where it sees the background (waits for the GPU). For tools that place things on what
    /// the camera sees (`lpv bench-lights` puts its lights there).
    pub fn read_surfaces(&self, ctx: &GpuContext) -> Result<Vec<Option<(Vec3, Vec3)>>, RenderError> {
        let (depth, normal) = self.read_depth_and_normals(ctx)?;
        let (w, h) = (self.settings.width, self.settings.height);
        let world_from_clip = self.clip_from_world.inverse();
        Ok(depth
            .iter()
            .zip(normal)
            .enumerate()
            .map(|(i, (&d, n))| {
                if d >= 1.0 {
                    return None;
                }
                let (x, y) = ((i as u32 % w) as f32, (i as u32 / w) as f32);
                let ndc = Vec3::new((x + 0.5) / w as f32 * 2.0 - 1.0, 1.0 - (y + 0.5) / h as f32 * 2.0, d);
                let p = world_from_clip.project_point3(ndc);
                let n = Vec3::from(n).normalize_or_zero();
                (p.is_finite() && n != Vec3::ZERO).then_some((p, n))
            })
            .collect())
    }

    /// The last frame's ambient-occlusion factor per pixel (`render.ssao`, row-major, 0 to 1),
    /// `None` with [`RenderSettings::ssao`] off. [`FrameImages::indirect`] is multiplied by it.
    pub fn read_ambient_occlusion(&self, ctx: &GpuContext) -> Result<Option<Vec<f32>>, RenderError> {
        if !self.settings.ssao {
            return Ok(None);
        }
        Ok(Some(ctx.read_texture_f32(&self.ssao.output)?))
    }

    /// What `render.ssao` is given this frame (for its CPU reference, [`ssao::reference`]).
    pub fn ssao_params(&self) -> ssao::SsaoParams {
        ssao::SsaoParams {
            clip_from_world: self.clip_from_world,
            radius: self.settings.ssao_radius_cells * self.placements[0].cell_size,
            directions: self.settings.ssao_directions,
            steps: self.settings.ssao_steps,
        }
    }

    /// The last frame's screen-space one-bounce light per pixel (`render.ssgi`, row-major rgb,
    /// W m^-2 sr^-1, its weight `k` applied), `None` with [`RenderSettings::ssgi`] off.
    /// [`FrameImages::indirect`] includes it.
    pub fn read_ssgi(&self, ctx: &GpuContext) -> Result<Option<Vec<[f32; 3]>>, RenderError> {
        if !self.settings.ssgi {
            return Ok(None);
        }
        let v = ctx.read_texture_f32(&self.ssgi.output)?;
        Ok(Some(v.chunks_exact(4).map(|c| [c[0], c[1], c[2]]).collect()))
    }

    /// What `render.ssgi` is given this frame (for its CPU reference, [`ssgi::reference`]).
    pub fn ssgi_params(&self) -> ssgi::SsgiParams {
        ssgi::SsgiParams {
            clip_from_world: self.clip_from_world,
            radius: self.settings.ssgi_radius_cells * self.placements[0].cell_size,
            directions: self.settings.ssgi_directions,
            steps: self.settings.ssgi_steps,
            cascades: self.placements.clone(),
            band_cells: self.settings.lpv.cascade_blend_cells,
        }
    }

    /// The last frame's glossy reflections (`render.glossy`, row-major rgb, W m^-2 sr^-1),
    /// `None` with [`RenderSettings::glossy`] off. The composite adds them.
    pub fn read_specular(&self, ctx: &GpuContext) -> Result<Option<Vec<[f32; 3]>>, RenderError> {
        if !self.settings.glossy {
            return Ok(None);
        }
        let v = ctx.read_texture_f32(self.glossy.output())?;
        Ok(Some(v.chunks_exact(4).map(|c| [c[0], c[1], c[2]]).collect()))
    }

    /// The last frame's fog per pixel (`render.fog`, row-major): the in-scattered radiance (rgb,
    /// W m^-2 sr^-1) and the transmittance to the surface (a); `None` without fog.
    pub fn read_fog(&self, ctx: &GpuContext) -> Result<Option<Vec<[f32; 4]>>, RenderError> {
        if self.settings.fog_density <= 0.0 {
            return Ok(None);
        }
        let v = ctx.read_texture_f32(self.fog.output())?;
        Ok(Some(v.chunks_exact(4).map(|c| [c[0], c[1], c[2], c[3]]).collect()))
    }

    /// The last frame's probe correction per pixel (`render.probes`, row-major): what the probes
    /// add to the volume's indirect radiance (rgb, may be negative) and their weight `W` (a),
    /// `None` without probes. [`FrameImages::indirect`] is `max(0, volume + rgb)`.
    pub fn read_probes(&self, ctx: &GpuContext) -> Result<Option<Vec<[f32; 4]>>, RenderError> {
        if !self.probes.runs() {
            return Ok(None);
        }
        let v = ctx.read_texture_f32(&self.probes.output)?;
        Ok(Some(v.chunks_exact(4).map(|c| [c[0], c[1], c[2], c[3]]).collect()))
    }

    /// The probes' last capture ([`probes::ProbeCapture`]), for tests.
    pub fn read_probe_capture(&self, ctx: &GpuContext) -> Result<probes::ProbeCapture, RenderError> {
        let sh: Vec<f32> = bytemuck::pod_collect_to_vec(&ctx.read_buffer(&self.probes.sh)?);
        let sh = sh
            .chunks_exact(36)
            .take(self.probe_faces.len())
            .map(|c| std::array::from_fn(|k| Vec3::new(c[4 * k], c[4 * k + 1], c[4 * k + 2])))
            .collect();
        let atlas = ctx.read_texture_f32(&self.probes.atlas)?;
        let v = ctx.read_texture_f32(self.probes.volume_texture())?;
        let count = self.probe_faces.len();
        let texel = |i: usize, c: usize| -> [f32; 4] { std::array::from_fn(|k| v[4 * (c * count.max(1) + i) + k]) };
        let volume = (0..count).map(|i| [texel(i, 0), texel(i, 1), texel(i, 2)]).collect();
        Ok(probes::ProbeCapture { sh, atlas: atlas.chunks_exact(4).map(|c| [c[0], c[1], c[2]]).collect(), volume })
    }

    /// Clip from world of each probe's six faces.
    pub fn probe_faces(&self) -> &[[Mat4; 6]] {
        &self.probe_faces
    }

    /// What `render.fog` is given this frame (for its CPU reference, [`fog::reference`]).
    pub fn fog_params(&self) -> fog::FogParams {
        fog::FogParams {
            clip_from_world: self.clip_from_world,
            eye: self.eye,
            extinction: self.settings.fog_density,
            albedo: Vec3::from(self.settings.fog_albedo),
            steps: self.settings.fog_steps,
            suns: self
                .suns
                .iter()
                .zip(&self.sun_shadows)
                .map(|(s, m)| fog::FogSun { direction: s.direction, irradiance: s.irradiance, shadow_from_world: *m })
                .collect(),
            cascades: self.placements.clone(),
            band_cells: self.settings.lpv.cascade_blend_cells,
        }
    }

    /// The suns' shadow-map layers as last drawn (depth, row-major, one `shadow_size`^2 layer
    /// per sun), for CPU references.
    pub fn read_sun_shadow_maps(&self, ctx: &GpuContext) -> Result<Vec<Vec<f32>>, RenderError> {
        let all: Vec<f32> = bytemuck::pod_collect_to_vec(&ctx.read_texture_bytes(&self.shadow.array)?);
        let layer = (self.settings.shadow_size * self.settings.shadow_size) as usize;
        Ok(all.chunks_exact(layer).take(self.suns.len()).map(<[f32]>::to_vec).collect())
    }

    /// What `render.glossy` is given this frame (for its CPU reference, [`glossy::reference`]).
    pub fn glossy_params(&self) -> glossy::GlossyParams {
        glossy::GlossyParams {
            clip_from_world: self.clip_from_world,
            eye: self.eye,
            cascades: self.placements.clone(),
            band_cells: self.settings.lpv.cascade_blend_cells,
            lookup_offset_cells: self.settings.lpv.lookup_offset_cells,
            max_cells: self.settings.glossy_max_cells,
        }
    }

    /// The last frame's G-buffer depth (row-major, 1 where nothing was drawn) and world normals.
    pub fn read_depth_and_normals(&self, ctx: &GpuContext) -> Result<(Vec<f32>, Vec<[f32; 3]>), RenderError> {
        let depth: Vec<f32> = bytemuck::pod_collect_to_vec(&ctx.read_texture_bytes(&self.gbuffer.depth.0)?);
        let n = ctx.read_texture_f32(&self.gbuffer.normal.0)?;
        Ok((depth, n.chunks_exact(4).map(|c| [c[0], c[1], c[2]]).collect()))
    }

    /// The last frame's G-buffer roughness and metalness per pixel (row-major), as
    /// `render.glossy` reads them.
    pub fn read_roughness_metallic(&self, ctx: &GpuContext) -> Result<Vec<[f32; 2]>, RenderError> {
        let n = ctx.read_texture_f32(&self.gbuffer.normal.0)?;
        let a = ctx.read_texture_f32(&self.gbuffer.color.0)?;
        Ok(n.chunks_exact(4).zip(a.chunks_exact(4)).map(|(n, a)| [n[3], a[3]]).collect())
    }

    /// The last frame's G-buffer albedo (linear, row-major rgb).
    pub fn read_albedo(&self, ctx: &GpuContext) -> Result<Vec<[f32; 3]>, RenderError> {
        let v = ctx.read_texture_f32(&self.gbuffer.color.0)?;
        Ok(v.chunks_exact(4).map(|c| [c[0], c[1], c[2]]).collect())
    }

    /// The composite's output (`Rgba8Unorm`, sRGB-encoded, the frame's size): for showing the
    /// frame without reading it back (`lpv view`).
    pub fn final_texture(&self) -> &wgpu::Texture {
        &self.composite.output
    }

    /// Read the last composite back alone ([`FrameImages::final_rgba8`]; waits for the GPU):
    /// after [`Renderer::recomposite`], the only image that changed.
    pub fn read_final(&self, ctx: &GpuContext) -> Result<Vec<u8>, RenderError> {
        Ok(ctx.read_texture_bytes(&self.composite.output)?)
    }
}

/// Rec. 709 luminance.
/// What the small lights were last split by ([`Renderer::split_small_lights`]): the finest
/// cell, the cache's rule in cells and the outermost cascade's origin and cell.
#[derive(Clone, Copy, PartialEq)]
struct SmallSplitKey {
    cell: f32,
    cells: f32,
    outer: ([f32; 3], f32),
}

pub fn luminance(c: [f32; 3]) -> f32 {
    0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]
}

/// Exposure that maps the log-average luminance to middle grey (0.18), over the pixels
/// brighter than 1/1000 of the 99th percentile (so that unlit corners do not drive it).
pub fn auto_exposure(images: &FrameImages) -> f32 {
    let hdr: Vec<[f32; 3]> =
        images.direct.iter().zip(&images.indirect).map(|(d, i)| [d[0] + i[0], d[1] + i[1], d[2] + i[2]]).collect();
    auto_exposure_of(&hdr)
}

/// [`auto_exposure`] of one linear image.
pub fn auto_exposure_of(rgb: &[[f32; 3]]) -> f32 {
    let mut lum: Vec<f32> = rgb.iter().map(|c| luminance(*c)).filter(|y| *y > 0.0 && y.is_finite()).collect();
    if lum.is_empty() {
        return 1.0;
    }
    lum.sort_by(|a, b| a.total_cmp(b));
    let floor = 1e-3 * lum[(lum.len() - 1) * 99 / 100];
    let (mut sum, mut n) = (0.0f64, 0usize);
    for &y in lum.iter().filter(|&&y| y > floor) {
        sum += (y as f64).ln();
        n += 1;
    }
    if n == 0 {
        return 1.0;
    }
    (0.18 / (sum / n as f64).exp()) as f32
}

#[cfg(test)]
mod budget_tests {
    use super::*;

    fn spot(name: &str, intensity: f32) -> Light {
        Light::Spot {
            name: name.into(),
            position: Vec3::ZERO,
            direction: Vec3::NEG_Y,
            intensity: Vec3::splat(intensity),
            inner_cone: 0.3,
            outer_cone: 0.6,
            range: f32::INFINITY,
        }
    }

    fn point(name: &str, intensity: f32) -> Light {
        Light::Point { name: name.into(), position: Vec3::ZERO, intensity: Vec3::splat(intensity), range: 5.0 }
    }

    fn names(lights: &[&Light]) -> Vec<String> {
        lights.iter().map(|l| l.name().to_string()).collect()
    }

    /// The lights of most flux take the views, in the scene's order; a point light (six views)
    /// that does not fit leaves them to the spots after it.
    #[test]
    fn the_budget_goes_to_the_lights_of_most_flux() {
        let lights = [spot("a", 1.0), point("p", 2.0), spot("b", 30.0), spot("c", 0.5), point("q", 0.1)];
        let refs: Vec<&Light> = lights.iter().collect();
        // Flux (W): p 4 pi 2 = 25.1; a spot 2 pi ((1 - cos 0.3) + (cos 0.3 - cos 0.6) / 3) = 0.553
        // of its intensity: b 16.6; then q 1.26, a 0.55, c 0.28.
        let (kept, rest) = shadowed_lights(&refs, 8);
        assert_eq!(names(&kept), ["a", "p", "b"]);
        assert_eq!(names(&rest), ["c", "q"]);
        let (kept, rest) = shadowed_lights(&refs, 4);
        assert_eq!(names(&kept), ["a", "b", "c"], "p's six views do not fit: the spots get them");
        assert_eq!(names(&rest), ["p", "q"]);
        let (kept, rest) = shadowed_lights(&refs, 24);
        assert_eq!((kept.len(), rest.len()), (5, 0));
        // Equal flux keeps the scene's order.
        let same = [spot("x", 1.0), spot("y", 1.0), spot("z", 1.0)];
        let (kept, rest) = shadowed_lights(&same.iter().collect::<Vec<_>>(), 2);
        assert_eq!((names(&kept), names(&rest)), (vec!["x".to_string(), "y".into()], vec!["z".to_string()]));
    }

    #[test]
    fn spot_and_point_lights_become_small_lights_with_their_cones() {
        let s = small_light(&spot("s", 3.0)).unwrap();
        assert!(s.is_spot() && s.is_valid() && !s.is_cacheable());
        assert!((s.cos_outer - 0.6f32.cos()).abs() < 1e-6 && (s.cos_inner - 0.3f32.cos()).abs() < 1e-6);
        assert_eq!(s.direction, [0.0, -1.0, 0.0]);
        let p = small_light(&point("p", 3.0)).unwrap();
        assert!(!p.is_spot() && p.is_cacheable());
        assert_eq!(views::spot_falloff(-1.0, p.cos_inner, p.cos_outer), 1.0);
        assert!(small_light(&Light::Directional { name: "sun".into(), direction: Vec3::NEG_Y, irradiance: Vec3::ONE })
            .is_none());
    }
}
