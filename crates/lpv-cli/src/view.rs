//! `lpv view`: the renderer in a window (winit, egui): orbit or fly the camera, turn the sun,
//! change the technique's settings, look at its debug views and each pass's GPU time, live.
//! `--frames N --screenshot FILE` runs N frames without a user (with scripted `--orbit`,
//! `--hold` and `--set`), writes the window's content as a PNG and exits: the tests run it
//! under Xvfb.

use crate::{bench, SceneArgs, TechniqueArgs};
use anyhow::{bail, Context, Result};
use glam::Vec3;
use lpv::context::GpuContext;
use lpv::timing::GpuTimer;
use lpv_render::{DebugSelection, DebugView, RenderSettings, Renderer};
use lpv_scene::{Camera, Scene};
use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;
use winit::application::ApplicationHandler;
use winit::dpi::PhysicalSize;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::{KeyCode, PhysicalKey};
use winit::window::{Window, WindowId};

#[derive(clap::Args)]
pub struct ViewArgs {
    #[command(flatten)]
    view: SceneArgs,
    #[command(flatten)]
    technique: TechniqueArgs,
    /// Window size in pixels (the side panel takes 260 of the width).
    #[arg(long, default_value_t = 960)]
    width: u32,
    #[arg(long, default_value_t = 540)]
    height: u32,
    /// Folder for the screenshots of the F12 key (NAME.png, the window; NAME.exr, the image's
    /// linear radiance), created if missing.
    #[arg(long, default_value = ".")]
    out: PathBuf,
    /// Scripted: render this many frames, then exit (with --screenshot, after writing it).
    #[arg(long)]
    frames: Option<u32>,
    /// Scripted: the window's content after the last frame, as a PNG (needs --frames).
    #[arg(long, requires = "frames")]
    screenshot: Option<PathBuf>,
    /// Scripted: orbit the camera this many degrees about its target per frame.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    orbit: f32,
    /// Scripted: hold these fly keys down in every frame (each of w, a, s, d, q, e; one frame
    /// counts as 1/30 s).
    #[arg(long, default_value = "")]
    hold: String,
    /// Scripted: change a setting before the first frame, KEY=VALUE: occlusion, dampening,
    /// lookup-in-front, lookup-surfaces, lookup-axes, ssao, ssgi, glossy, fly (on or off); exposure, fog, sun-scale, normal-shift, light-shift
    /// (numbers); grid, iterations, cascades, cascade, slice, sun-index (whole numbers); sun
    /// (AZIMUTH,ELEVATION in degrees); view (final, direct, indirect, cascades, rsm-flux,
    /// rsm-normal, rsm-depth, volume, geometry).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
}

/// Width of the settings panel (logical pixels).
const PANEL: f32 = 260.0;
/// Frames of pass times the graph shows.
const HISTORY: usize = 240;
/// A scripted frame's length for the fly keys (s).
const SCRIPTED_FRAME_S: f32 = 1.0 / 30.0;

/// What the panel edits; a change of `settings` rebuilds the renderer.
#[derive(Clone)]
struct Live {
    settings: RenderSettings,
    exposure: f32,
    /// Degrees.
    sun_azimuth: f32,
    sun_elevation: f32,
    /// The first sun's irradiance as a multiple of the scene's.
    sun_scale: f32,
    camera: Camera,
    debug: DebugSelection,
    /// Fly (drag turns the view about the eye) or orbit (about the target) camera.
    fly: bool,
}

impl Live {
    fn sun_direction(&self) -> Vec3 {
        let (az, el) = (self.sun_azimuth.to_radians(), self.sun_elevation.to_radians());
        -Vec3::new(el.cos() * az.cos(), el.sin(), el.cos() * az.sin())
    }

    /// One `KEY=VALUE`; a value the renderer would refuse with the other settings (cascades
    /// on a grid too coarse for them, say) is refused here and changes nothing.
    fn apply(&mut self, kv: &str) -> Result<()> {
        let before = self.settings.clone();
        self.apply_one(kv)?;
        if let Err(e) = self.settings.validate() {
            self.settings = before;
            bail!("--set {kv}: {e}");
        }
        Ok(())
    }

    fn apply_one(&mut self, kv: &str) -> Result<()> {
        let (k, v) = kv.split_once('=').with_context(|| format!("--set '{kv}' is not KEY=VALUE"))?;
        let on = || match v {
            "on" => Ok(true),
            "off" => Ok(false),
            _ => bail!("--set {k}={v}: the value is on or off"),
        };
        let number = |lo: f32, hi: f32| {
            v.parse()
                .ok()
                .filter(|x: &f32| x.is_finite() && (lo..=hi).contains(x))
                .with_context(|| format!("--set {k}={v}: a number from {lo} to {hi}"))
        };
        let whole = |lo: u32, hi: u32| {
            v.parse()
                .ok()
                .filter(|x: &u32| (lo..=hi).contains(x))
                .with_context(|| format!("--set {k}={v}: a whole number from {lo} to {hi}"))
        };
        let s = &mut self.settings;
        match k {
            "occlusion" => s.lpv.geometry_volume = on()?,
            "dampening" => s.lpv.dampening = on()?,
            "lookup-in-front" => s.lpv.lookup_in_front = on()?,
            "lookup-surfaces" => s.lpv.lookup_surfaces = on()?,
            "lookup-axes" => {
                let axes = on()?;
                if axes && s.lpv.transport != lpv::Transport::Sweep {
                    bail!("--set lookup-axes=on: the irradiance by axis needs the sweep transport");
                }
                s.lpv.lookup_basis = if axes { lpv::LookupBasis::Axes } else { lpv::LookupBasis::Sh };
            }
            "ssao" => s.ssao = on()?,
            "ssgi" => s.ssgi = on()?,
            "glossy" => s.glossy = on()?,
            "fly" => self.fly = on()?,
            "exposure" => self.exposure = number(1e-6, 1e6)?,
            "fog" => s.fog_density = number(0.0, 1000.0)?,
            "sun-scale" => self.sun_scale = number(0.0, 1e4)?,
            "normal-shift" => s.lpv.normal_shift_cells = number(0.0, 2.0)?,
            "light-shift" => s.lpv.light_shift_cells = number(0.0, 2.0)?,
            "grid" => s.lpv.grid_resolution = whole(2, 256)?,
            "iterations" => s.lpv.iterations = whole(0, 256)?,
            "cascades" => s.lpv.cascades = whole(1, 8)?,
            "cascade" => self.debug.cascade = whole(0, 7)?,
            "slice" => self.debug.slice = whole(0, 256)?,
            "sun-index" => self.debug.sun = whole(0, Renderer::MAX_SUNS as u32 - 1)?,
            "view" => {
                self.debug.view = DebugView::from_name(v).with_context(|| {
                    let names: Vec<_> = DebugView::ALL.iter().map(|v| v.name()).collect();
                    format!("--set view={v}: one of {}", names.join(", "))
                })?
            }
            "sun" => {
                let p: Vec<f32> = v.split(',').filter_map(|x| x.trim().parse().ok()).collect();
                let [az, el] = p[..] else { bail!("--set sun={v}: AZIMUTH,ELEVATION in degrees") };
                if !(az.is_finite() && (-90.0..=90.0).contains(&el)) {
                    bail!("--set sun={v}: the azimuth a finite number, the elevation from -90 to 90 degrees");
                }
                (self.sun_azimuth, self.sun_elevation) = (az, el);
            }
            _ => bail!(
                "--set {k}: unknown key (occlusion, dampening, lookup-in-front, lookup-surfaces, lookup-axes, ssao, ssgi, glossy, fly, exposure, fog, sun-scale, \
                 normal-shift, light-shift, grid, iterations, cascades, cascade, slice, sun-index, view, sun)"
            ),
        }
        Ok(())
    }
}

/// The sun's direction (unit, travelling) as azimuth and elevation of the way towards it.
fn azimuth_elevation(d: Vec3) -> (f32, f32) {
    let to = -d;
    (to.z.atan2(to.x).to_degrees(), to.y.clamp(-1.0, 1.0).asin().to_degrees())
}

/// The camera turned `deg` degrees about the vertical through its target.
fn orbit(c: &Camera, deg: f32) -> Camera {
    let r = glam::Quat::from_rotation_y(deg.to_radians());
    Camera { eye: c.target + r * (c.eye - c.target), ..c.clone() }
}

/// The camera tilted `deg` degrees up or down about its target (kept off the poles).
fn tilt(c: &Camera, deg: f32) -> Camera {
    let v = c.eye - c.target;
    let axis = v.cross(Vec3::Y).normalize_or_zero();
    if axis == Vec3::ZERO {
        return c.clone();
    }
    let turned = glam::Quat::from_axis_angle(axis, deg.to_radians()) * v;
    if turned.normalize().y.abs() > 0.98 {
        return c.clone();
    }
    Camera { eye: c.target + turned, ..c.clone() }
}

/// The camera's view turned about its eye: `yaw` degrees about the vertical (positive to the
/// left), `pitch` degrees up (kept off the poles); the target stays as far away.
fn look(c: &Camera, yaw: f32, pitch: f32) -> Camera {
    let v = c.target - c.eye;
    let yawed = glam::Quat::from_rotation_y(yaw.to_radians()) * v;
    let axis = yawed.cross(Vec3::Y).normalize_or_zero();
    let pitched =
        if axis == Vec3::ZERO { yawed } else { glam::Quat::from_axis_angle(axis, pitch.to_radians()) * yawed };
    let v = if pitched.normalize().y.abs() > 0.98 { yawed } else { pitched };
    Camera { target: c.eye + v, ..c.clone() }
}

/// The camera moved (eye and target together) `forward` metres along its view, `right` to its
/// right and `up` along the vertical.
fn fly(c: &Camera, forward: f32, right: f32, up: f32) -> Camera {
    let f = (c.target - c.eye).normalize_or_zero();
    let r = f.cross(Vec3::Y).normalize_or_zero();
    let step = f * forward + r * right + Vec3::Y * up;
    Camera { eye: c.eye + step, target: c.target + step, ..c.clone() }
}

/// The camera moved `fraction` of its distance towards its target (negative: away), kept at
/// least a thousandth of the scene's size from it.
fn dolly(c: &Camera, fraction: f32, scene_size: f32) -> Camera {
    let v = c.eye - c.target;
    let d = (v.length() * (1.0 - fraction)).max(1e-3 * scene_size);
    Camera { eye: c.target + v.normalize_or_zero() * d, ..c.clone() }
}

/// The fly keys held: (forward, right, up) in -1..=1 each.
fn fly_axes(held: &BTreeSet<char>) -> (f32, f32, f32) {
    let axis = |plus: char, minus: char| held.contains(&plus) as i32 as f32 - held.contains(&minus) as i32 as f32;
    (axis('w', 's'), axis('d', 'a'), axis('e', 'q'))
}

fn key_char(code: KeyCode) -> Option<char> {
    Some(match code {
        KeyCode::KeyW => 'w',
        KeyCode::KeyA => 'a',
        KeyCode::KeyS => 's',
        KeyCode::KeyD => 'd',
        KeyCode::KeyQ => 'q',
        KeyCode::KeyE => 'e',
        _ => return None,
    })
}

struct Gfx {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    egui_ctx: egui::Context,
    egui_state: egui_winit::State,
    egui_renderer: egui_wgpu::Renderer,
    /// The renderer's image as an egui texture, and the size it was made for.
    image: Option<(egui::TextureId, u32, u32)>,
}

/// One frame's GPU time per pass label (ms) and the whole frame's.
struct FrameTimes {
    passes: BTreeMap<String, f64>,
    frame_ms: f64,
}

struct App {
    args: ViewArgs,
    ctx: GpuContext,
    scene: Scene,
    /// What the window's title and messages call the scene.
    scene_name: String,
    /// The scene's first sun's irradiance, which `Live::sun_scale` multiplies.
    sun_irradiance: Option<Vec3>,
    scene_size: f32,
    live: Live,
    renderer: Option<Renderer>,
    /// The settings the renderer was built with.
    built: Option<RenderSettings>,
    timer: Option<GpuTimer>,
    history: VecDeque<FrameTimes>,
    gfx: Option<Gfx>,
    frame: u32,
    last_frame: Option<Instant>,
    drag: Option<MouseButton>,
    cursor: (f64, f64),
    /// The fly keys held down (besides `--hold`'s).
    held: BTreeSet<char>,
    fast: bool,
    /// The last message for the user (an error the viewer survived, a screenshot written).
    status: Option<String>,
    /// F12 was pressed: write a screenshot after the next frame.
    screenshot_requested: bool,
    screenshots: u32,
    error: Option<anyhow::Error>,
}

/// The scene's first sun's irradiance and its bounding box's diagonal (m).
fn scene_facts(scene: &Scene) -> (Option<Vec3>, f32) {
    let sun = scene.lights.iter().find_map(lpv_scene::Light::as_directional).map(|(_, e)| e);
    let size = scene.bounds().map_or(1.0, |(lo, hi)| (hi - lo).length().max(1e-3));
    (sun, size)
}

pub fn run(args: ViewArgs) -> Result<()> {
    if !(64..=8192).contains(&args.width) || !(64..=8192).contains(&args.height) {
        bail!("--width {} --height {} is out of range (64 to 8192 each)", args.width, args.height);
    }
    if args.frames == Some(0) {
        bail!("--frames 0: at least one frame");
    }
    if let Some(c) = args.hold.chars().find(|c| !"wasdqe".contains(*c)) {
        bail!("--hold {}: '{c}' is not a fly key (w, a, s, d, q, e)", args.hold);
    }
    let (settings, ctx) = args.technique.settings_and_gpu(&args.view, args.width, args.height)?;
    let (scene, camera) = args.view.load()?;
    let camera = camera.unwrap_or_else(|| scene.default_camera());
    let sun = scene.lights.iter().find_map(lpv_scene::Light::as_directional).map(|(d, _)| d).unwrap_or(Vec3::NEG_Y);
    let (sun_azimuth, sun_elevation) = azimuth_elevation(sun.normalize());
    let mut live = Live {
        settings,
        exposure: 0.0,
        sun_azimuth,
        sun_elevation,
        sun_scale: 1.0,
        camera,
        debug: DebugSelection::default(),
        fly: false,
    };
    for kv in &args.set {
        live.apply(kv)?;
    }
    let event_loop = EventLoop::new().context("cannot open a window (no display? run under Xvfb)")?;
    event_loop.set_control_flow(ControlFlow::Poll);
    let timer = GpuTimer::new(&ctx.device, &ctx.queue, bench::MAX_SPANS);
    let (sun_irradiance, scene_size) = scene_facts(&scene);
    let mut app = App {
        scene_name: args.view.scene.clone(),
        held: BTreeSet::new(),
        args,
        ctx,
        scene,
        sun_irradiance,
        scene_size,
        live,
        renderer: None,
        built: None,
        timer,
        history: VecDeque::new(),
        gfx: None,
        frame: 0,
        last_frame: None,
        drag: None,
        cursor: (0.0, 0.0),
        fast: false,
        status: None,
        screenshot_requested: false,
        screenshots: 0,
        error: None,
    };
    event_loop.run_app(&mut app).context("the window's event loop failed")?;
    if app.args.frames.is_some() && app.error.is_none() {
        let mut ms: Vec<f64> = app.history.iter().map(|t| t.frame_ms).collect();
        ms.sort_by(f64::total_cmp);
        if let (Some(p50), Some(p95)) =
            (ms.get(ms.len() / 2), ms.get((ms.len() * 95 / 100).min(ms.len().saturating_sub(1))))
        {
            println!("GPU frame p50 {p50:.1} ms, p95 {p95:.1} ms over the last {} frames", ms.len());
        }
    }
    match app.error.take() {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

impl App {
    fn init(&mut self, event_loop: &ActiveEventLoop) -> Result<Gfx> {
        let attrs = Window::default_attributes()
            .with_title(format!("lpv view {}", self.scene_name))
            .with_inner_size(PhysicalSize::new(self.args.width, self.args.height));
        let window = Arc::new(event_loop.create_window(attrs).context("cannot create the window")?);
        let surface = self.ctx.instance.create_surface(window.clone()).context("cannot create the window's surface")?;
        if !self.ctx.adapter.is_surface_supported(&surface) {
            bail!("adapter '{}' cannot present to this window", self.ctx.info.name);
        }
        let caps = surface.get_capabilities(&self.ctx.adapter);
        let size = window.inner_size();
        let mut config = surface
            .get_default_config(&self.ctx.adapter, size.width.max(1), size.height.max(1))
            .context("the window's surface has no usable configuration")?;
        // egui draws in gamma space: a non-sRGB target (the renderer's image is sRGB-encoded).
        if let Some(f) = caps.formats.iter().find(|f| !f.is_srgb()) {
            config.format = *f;
        }
        if !caps.usages.contains(wgpu::TextureUsages::COPY_SRC) && self.args.screenshot.is_some() {
            bail!("the window's surface cannot be read back for --screenshot on '{}'", self.ctx.info.name);
        }
        if caps.usages.contains(wgpu::TextureUsages::COPY_SRC) {
            config.usage |= wgpu::TextureUsages::COPY_SRC;
        }
        config.present_mode = wgpu::PresentMode::AutoVsync;
        surface.configure(&self.ctx.device, &config);
        let egui_ctx = egui::Context::default();
        let egui_state = egui_winit::State::new(
            egui_ctx.clone(),
            egui::ViewportId::ROOT,
            &window,
            Some(window.scale_factor() as f32),
            window.theme(),
            Some(self.ctx.device.limits().max_texture_dimension_2d as usize),
        );
        let egui_renderer = egui_wgpu::Renderer::new(
            &self.ctx.device,
            config.format,
            egui_wgpu::RendererOptions {
                msaa_samples: 1,
                depth_stencil_format: None,
                dithering: true,
                predictable_texture_filtering: false,
            },
        );
        Ok(Gfx { window, surface, config, egui_ctx, egui_state, egui_renderer, image: None })
    }

    /// A scene dropped on the window: loaded with the command line's --sun, its default camera,
    /// the live settings. A scene that does not load or render leaves the old one in place.
    fn open(&mut self, path: &Path) {
        let args = SceneArgs {
            scene: path.to_string_lossy().into_owned(),
            eye: None,
            target: None,
            camera: None,
            ..self.args.view.clone()
        };
        let loaded = args.load().and_then(|(scene, camera)| {
            let camera = camera.unwrap_or_else(|| scene.default_camera());
            let settings = self.built.clone().unwrap_or_else(|| self.live.settings.clone());
            let mut r = Renderer::new(&self.ctx, &scene, &settings)?;
            r.set_camera(&camera)?;
            Ok((scene, camera, r))
        });
        match loaded {
            Ok((scene, camera, r)) => {
                (self.sun_irradiance, self.scene_size) = scene_facts(&scene);
                self.scene = scene;
                self.scene_name = path.display().to_string();
                self.live.camera = camera;
                self.live.sun_scale = 1.0;
                self.live.exposure = 0.0;
                self.live.debug = DebugSelection::default();
                if let Some((d, _)) = self.scene.lights.iter().find_map(lpv_scene::Light::as_directional) {
                    (self.live.sun_azimuth, self.live.sun_elevation) = azimuth_elevation(d.normalize());
                }
                self.built = Some(r.settings().clone());
                self.status = Some(match r.warnings() {
                    [] => format!("opened {}", path.display()),
                    w => format!("opened {}: {}", path.display(), w.join("; ")),
                });
                self.renderer = Some(r);
                if let Some(g) = &self.gfx {
                    g.window.set_title(&format!("lpv view {}", self.scene_name));
                }
            }
            Err(e) => self.status = Some(format!("cannot open {}: {e:#}", path.display())),
        }
    }

    /// The renderer for the image area of `w` x `h` pixels and the live settings: built again
    /// when either changed. Settings the renderer refuses (a grid the adapter cannot hold, say)
    /// are reported and undone, while a renderer for the old ones exists.
    fn ensure_renderer(&mut self, w: u32, h: u32) -> Result<()> {
        let wanted = RenderSettings { width: w, height: h, ..self.live.settings.clone() };
        if self.built.as_ref() == Some(&wanted) {
            return Ok(());
        }
        let made = wanted
            .check_limits(&self.ctx.device, 1)
            .map_err(anyhow::Error::from)
            .and_then(|()| Ok(Renderer::new(&self.ctx, &self.scene, &wanted)?));
        match made {
            Ok(mut r) => {
                r.set_camera(&self.live.camera)?;
                self.renderer = Some(r);
                self.built = Some(wanted);
            }
            Err(e) => match &self.built {
                Some(old) => {
                    self.status = Some(format!("{e:#}; kept the last settings"));
                    self.live.settings = RenderSettings {
                        width: self.live.settings.width,
                        height: self.live.settings.height,
                        ..old.clone()
                    };
                    if (old.width, old.height) != (w, h) {
                        // Only the size changed (and failed): nothing to fall back to.
                        return Err(e);
                    }
                }
                None => return Err(e),
            },
        }
        Ok(())
    }

    fn frame(&mut self, event_loop: &ActiveEventLoop) -> Result<()> {
        let Some(g) = self.gfx.as_ref() else { return Ok(()) };
        let size = g.window.inner_size();
        if size.width == 0 || size.height == 0 {
            return Ok(()); // minimised
        }
        let scale = g.window.scale_factor() as f32;
        let panel_px = (PANEL * scale) as u32;
        let (iw, ih) = (size.width.saturating_sub(panel_px).max(16), size.height.max(16));
        let scripted = self.args.frames.is_some();
        let now = Instant::now();
        let dt =
            if scripted { SCRIPTED_FRAME_S } else { self.last_frame.map_or(0.0, |t| (now - t).as_secs_f32().min(0.1)) };
        self.last_frame = Some(now);
        if scripted && self.args.orbit != 0.0 && self.frame > 0 {
            self.live.camera = orbit(&self.live.camera, self.args.orbit);
        }
        // The fly keys: a quarter of the scene's diagonal per second (four times with shift).
        let held: BTreeSet<char> = self.held.iter().copied().chain(self.args.hold.chars()).collect();
        let (f, r, u) = fly_axes(&held);
        if (f, r, u) != (0.0, 0.0, 0.0) {
            let speed = 0.25 * self.scene_size * if self.fast { 4.0 } else { 1.0 };
            self.live.camera = fly(&self.live.camera, f * speed * dt, r * speed * dt, u * speed * dt);
        }
        let sun = self.live.sun_direction();
        let camera = self.live.camera.clone();
        self.ensure_renderer(iw, ih)?;
        let r = self.renderer.as_mut().expect("built");
        r.set_camera(&camera)?;
        if !r.suns().is_empty() {
            if (r.suns()[0].0 - sun).length() > 1e-6 {
                r.set_sun_direction(0, sun)?;
            }
            if let Some(e) = self.sun_irradiance {
                // Held at the renderer's largest irradiance, which a large scale would pass.
                let want = (e * self.live.sun_scale).min(Vec3::splat(lpv_render::MAX_SUN_IRRADIANCE));
                if r.suns()[0].1 != want {
                    r.set_sun_irradiance(0, want)?;
                }
            }
        }
        if r.debug_view() != self.live.debug {
            if let Err(e) = r.set_debug_view(&self.ctx, self.live.debug) {
                self.status = Some(e.to_string());
                self.live.debug = r.debug_view();
            }
        }
        r.render(&self.ctx, self.timer.as_mut())?;
        // Exposure 0: not set yet (no --set exposure): the first frame's log-average.
        if self.live.exposure <= 0.0 {
            self.live.exposure = lpv_render::auto_exposure(&r.read_images(&self.ctx)?);
        }
        r.set_exposure(self.live.exposure);
        r.recomposite(&self.ctx)?;
        if let Some(t) = self.timer.as_mut() {
            for times in t.poll().context("reading GPU timestamps")? {
                let mut passes: BTreeMap<String, f64> = BTreeMap::new();
                for s in times.spans {
                    *passes.entry(s.label.to_string()).or_default() += s.ms;
                }
                self.history.push_back(FrameTimes { passes, frame_ms: times.frame_ms });
                if self.history.len() > HISTORY {
                    self.history.pop_front();
                }
            }
        }
        self.draw(event_loop, (iw, ih))
    }

    /// The UI and the renderer's image into the window; the screenshot after the last
    /// scripted frame or after F12.
    fn draw(&mut self, event_loop: &ActiveEventLoop, (iw, ih): (u32, u32)) -> Result<()> {
        let device = &self.ctx.device;
        let queue = &self.ctx.queue;
        let renderer = self.renderer.as_ref().expect("rendered");
        let g = self.gfx.as_mut().expect("initialised");
        // The image as an egui texture, registered again when its size changed.
        let view = renderer.final_texture().create_view(&Default::default());
        let id = match g.image {
            Some((id, w, h)) if (w, h) == (iw, ih) => {
                g.egui_renderer.update_egui_texture_from_wgpu_texture(device, &view, wgpu::FilterMode::Nearest, id);
                id
            }
            _ => {
                if let Some((old, _, _)) = g.image.take() {
                    g.egui_renderer.free_texture(&old);
                }
                let id = g.egui_renderer.register_native_texture(device, &view, wgpu::FilterMode::Nearest);
                g.image = Some((id, iw, ih));
                id
            }
        };
        let raw = g.egui_state.take_egui_input(&g.window);
        let panel = PanelFacts {
            adapter: &self.ctx.info.name,
            scene: &self.scene_name,
            suns: renderer.suns().len(),
            lights: &self.scene.lights,
            history: &self.history,
            status: self.status.as_deref(),
            sun_irradiance: self.sun_irradiance,
            history_frames: renderer.cascades().levels()[0].history_frames(),
        };
        let live = &mut self.live;
        let out = g.egui_ctx.run_ui(raw, |ui| {
            egui::Panel::left("settings").exact_size(PANEL).show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| settings_panel(ui, live, &panel));
            });
            egui::CentralPanel::default().frame(egui::Frame::NONE).show(ui, |ui| {
                let size = ui.available_size();
                ui.add(egui::Image::new((id, size)));
            });
        });
        g.egui_state.handle_platform_output(&g.window, out.platform_output);
        let prims = g.egui_ctx.tessellate(out.shapes, out.pixels_per_point);
        let mut textures = out.textures_delta;
        for (id, deltas) in &textures.set {
            for d in deltas {
                g.egui_renderer.update_texture(device, queue, *id, d);
            }
        }
        let freed = std::mem::take(&mut textures.free);
        // Applied: epaint checks in debug builds that no delta is dropped unhandled.
        textures.clear();
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [g.config.width, g.config.height],
            pixels_per_point: out.pixels_per_point,
        };
        let frame = match g.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(t) | wgpu::CurrentSurfaceTexture::Suboptimal(t) => t,
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                // Surface loss: configure again and draw the next frame.
                g.surface.configure(device, &g.config);
                return Ok(());
            }
            _ => return Ok(()),
        };
        let target = frame.texture.create_view(&Default::default());
        let mut enc = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("view.ui") });
        let extra = g.egui_renderer.update_buffers(device, queue, &mut enc, &prims, &screen);
        {
            let mut pass = enc
                .begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("view.ui"),
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view: &target,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                            store: wgpu::StoreOp::Store,
                        },
                    })],
                    depth_stencil_attachment: None,
                    timestamp_writes: None,
                    occlusion_query_set: None,
                    multiview_mask: None,
                })
                .forget_lifetime();
            g.egui_renderer.render(&mut pass, &prims, &screen);
        }
        let last = self.args.frames.is_some_and(|n| self.frame + 1 >= n);
        let readable = g.config.usage.contains(wgpu::TextureUsages::COPY_SRC);
        let shot_path = match (&self.args.screenshot, last) {
            (Some(path), true) => Some((path.clone(), false)),
            _ if self.screenshot_requested => {
                self.screenshot_requested = false;
                self.screenshots += 1;
                if readable {
                    Some((self.args.out.join(format!("lpv-view-{:03}.png", self.screenshots)), true))
                } else {
                    self.status = Some("this window's surface cannot be read back: no screenshot".into());
                    None
                }
            }
            _ => None,
        };
        let shot = shot_path.map(|(path, exr)| (path, exr, screenshot_buffer(device, &mut enc, &frame.texture)));
        queue.submit(extra.into_iter().chain(std::iter::once(enc.finish())));
        g.window.pre_present_notify();
        queue.present(frame);
        for id in &freed {
            g.egui_renderer.free_texture(id);
        }
        if let Some((path, exr, (buf, w, h, bpr))) = shot {
            let bgra = matches!(g.config.format, wgpu::TextureFormat::Bgra8Unorm | wgpu::TextureFormat::Bgra8UnormSrgb);
            let rgba = read_rgba(device, &buf, (w, h, bpr), bgra)?;
            let written = (|| -> Result<String> {
                if exr {
                    std::fs::create_dir_all(&self.args.out)
                        .with_context(|| format!("cannot create '{}'", self.args.out.display()))?;
                    let images = renderer.read_images(&self.ctx)?;
                    let exr_path = path.with_extension("exr");
                    crate::output::write_exr(&exr_path, images.width, images.height, &images.radiance())?;
                    crate::output::write_png(&path, &rgba, w, h)?;
                    Ok(format!("wrote {} and {}", path.display(), exr_path.display()))
                } else {
                    crate::output::write_png(&path, &rgba, w, h)?;
                    Ok(format!(
                        "wrote {} ({w}x{h}) after {} frames on {}",
                        path.display(),
                        self.frame + 1,
                        self.ctx.info.name
                    ))
                }
            })();
            match written {
                Ok(msg) if exr => self.status = Some(msg),
                Ok(msg) => println!("{msg}"),
                // A scripted screenshot that fails fails the run; F12's is reported.
                Err(e) if !exr => return Err(e),
                Err(e) => self.status = Some(format!("{e:#}")),
            }
        }
        if last {
            event_loop.exit();
        }
        Ok(())
    }
}

/// What the settings panel shows besides the live settings.
struct PanelFacts<'a> {
    adapter: &'a str,
    scene: &'a str,
    suns: usize,
    lights: &'a [lpv_scene::Light],
    history: &'a VecDeque<FrameTimes>,
    status: Option<&'a str>,
    sun_irradiance: Option<Vec3>,
    /// Frames the finest volume's light averages (`lpv::Lpv::history_frames`).
    history_frames: u32,
}

/// A colour per pass label, fixed by its name (the graph's lines and the bars agree).
fn pass_colour(label: &str) -> egui::Color32 {
    let h = label.bytes().fold(2166136261u32, |h, b| (h ^ b as u32).wrapping_mul(16777619));
    let hue = (h % 360) as f32 / 360.0;
    egui::ecolor::Hsva::new(hue, 0.6, 0.9, 1.0).into()
}

fn settings_panel(ui: &mut egui::Ui, live: &mut Live, facts: &PanelFacts) {
    ui.heading("lpv view");
    ui.label(format!("{} on {}", facts.scene, facts.adapter));
    if let Some(s) = facts.status {
        ui.colored_label(egui::Color32::from_rgb(240, 200, 90), s);
    }
    ui.separator();
    ui.horizontal(|ui| {
        ui.radio_value(&mut live.fly, false, "orbit");
        ui.radio_value(&mut live.fly, true, "fly");
    });
    ui.add(egui::Slider::new(&mut live.sun_azimuth, -180.0..=180.0).text("sun azimuth"));
    ui.add(egui::Slider::new(&mut live.sun_elevation, -10.0..=90.0).text("sun elevation"));
    if let Some(e) = facts.sun_irradiance {
        let w = e.max_element() * live.sun_scale;
        ui.add(egui::Slider::new(&mut live.sun_scale, 0.0..=10.0).text(format!("sun x: {w:.1} W/m2")));
    }
    ui.add(egui::Slider::new(&mut live.exposure, 1e-3..=1e3).logarithmic(true).text("exposure"));
    ui.separator();
    let s = &mut live.settings;
    ui.add(egui::Slider::new(&mut s.lpv.grid_resolution, 8..=64).text("grid"));
    ui.add(egui::Slider::new(&mut s.lpv.iterations, 0..=64).text("iterations"));
    ui.add(egui::Slider::new(&mut s.lpv.cascades, 1..=4).text("cascades"));
    ui.add(egui::Slider::new(&mut s.lpv.normal_shift_cells, 0.0..=1.0).text("normal shift (cells)"));
    ui.add(egui::Slider::new(&mut s.lpv.light_shift_cells, 0.0..=1.0).text("light shift (cells)"));
    ui.checkbox(&mut s.lpv.geometry_volume, "occlusion (geometry volume)");
    ui.checkbox(&mut s.lpv.dampening, "dampening");
    ui.checkbox(&mut s.lpv.lookup_in_front, "lookup in front of the surface");
    ui.checkbox(&mut s.lpv.lookup_surfaces, "lookup sees the surfaces in the cells");
    if s.lpv.transport == lpv::Transport::Sweep {
        let mut axes = s.lpv.lookup_basis == lpv::LookupBasis::Axes;
        if ui.checkbox(&mut axes, "irradiance by axis (else SH)").changed() {
            s.lpv.lookup_basis = if axes { lpv::LookupBasis::Axes } else { lpv::LookupBasis::Sh };
        }
    }
    ui.checkbox(&mut s.ssao, "SSAO");
    ui.checkbox(&mut s.ssgi, "SSGI");
    ui.checkbox(&mut s.glossy, "glossy reflections");
    ui.add(egui::Slider::new(&mut s.fog_density, 0.0..=2.0).text("fog (1/m)"));
    ui.separator();
    let d = &mut live.debug;
    egui::ComboBox::from_label("view").selected_text(d.view.name()).show_ui(ui, |ui| {
        for v in DebugView::ALL {
            ui.selectable_value(&mut d.view, v, v.name());
        }
    });
    let cascades = live.settings.lpv.cascades;
    let n = live.settings.lpv.grid_resolution;
    if d.view.name().starts_with("rsm") || matches!(d.view, DebugView::Volume | DebugView::GeometryVolume) {
        ui.add(egui::Slider::new(&mut d.cascade, 0..=cascades.saturating_sub(1)).text("cascade"));
    }
    if d.view.name().starts_with("rsm") && facts.suns > 1 {
        ui.add(egui::Slider::new(&mut d.sun, 0..=facts.suns as u32 - 1).text("sun"));
    }
    match d.view {
        DebugView::Volume => {
            ui.add(egui::Slider::new(&mut d.slice, 0..=n - 1).text("slice (y)"));
        }
        DebugView::GeometryVolume => {
            ui.add(egui::Slider::new(&mut d.slice, 0..=n).text("slice (y)"));
        }
        _ => {}
    }
    ui.separator();
    // How settled the bounce light is: the sweep's jittered frames it averages, which restart at
    // the window whenever the light changes (docs/technique.md 4e).
    ui.label(match facts.history_frames {
        0 => "bounce light: each frame alone (no temporal jitter)".to_string(),
        1 => "bounce light: this frame alone (history reset)".to_string(),
        k => format!("bounce light: mean of {k} jittered frames"),
    });
    gpu_times(ui, facts.history);
    ui.separator();
    ui.collapsing(format!("lights ({})", facts.lights.len()), |ui| {
        for l in facts.lights {
            ui.label(match l {
                lpv_scene::Light::Directional { name, irradiance, .. } => {
                    format!("sun '{name}' {:.2} W/m2", irradiance.max_element())
                }
                lpv_scene::Light::Spot { name, intensity, .. } => {
                    format!("spot '{name}' {:.2} W/sr", intensity.max_element())
                }
                lpv_scene::Light::Point { name, intensity, .. } => {
                    format!("point '{name}' {:.2} W/sr", intensity.max_element())
                }
            });
        }
    });
    ui.label("orbit: drag (left turns, right tilts), wheel zooms; fly: drag looks; WASD QE move (shift: faster); F12: screenshot; drop a glTF to open it");
}

/// The frame's p50 and p95, each pass's last time as a bar, and a graph of each pass's time
/// over the last frames.
fn gpu_times(ui: &mut egui::Ui, history: &VecDeque<FrameTimes>) {
    let mut sorted: Vec<f64> = history.iter().map(|t| t.frame_ms).collect();
    sorted.sort_by(f64::total_cmp);
    let pct = |p: f64| sorted.get(((sorted.len() as f64 - 1.0) * p).round() as usize).copied();
    ui.label(match (pct(0.5), pct(0.95)) {
        (Some(a), Some(b)) => format!("GPU frame p50 {a:.1} ms, p95 {b:.1} ms"),
        _ => "GPU frame: no timestamps yet".to_string(),
    });
    let Some(last) = history.back() else { return };
    let most = last.passes.values().copied().fold(1e-9, f64::max);
    for (label, ms) in &last.passes {
        ui.horizontal(|ui| {
            let (rect, _) = ui.allocate_exact_size(egui::vec2(60.0, 10.0), egui::Sense::hover());
            let w = rect.width() * (*ms / most) as f32;
            let bar = egui::Rect::from_min_size(rect.min, egui::vec2(w, rect.height()));
            ui.painter().rect_filled(bar, 0.0, pass_colour(label));
            ui.label(format!("{label} {ms:.2} ms"));
        });
    }
    // The graph: each pass's time per frame, the oldest frame on the left, 0 at the bottom.
    let (rect, _) = ui.allocate_exact_size(egui::vec2(ui.available_width(), 80.0), egui::Sense::hover());
    let painter = ui.painter_at(rect);
    painter.rect_filled(rect, 0.0, egui::Color32::from_gray(20));
    let top = history.iter().flat_map(|t| t.passes.values().copied()).fold(1e-9, f64::max);
    let labels: BTreeSet<&String> = history.iter().flat_map(|t| t.passes.keys()).collect();
    for label in labels {
        let points: Vec<egui::Pos2> = history
            .iter()
            .enumerate()
            .map(|(i, t)| {
                let ms = t.passes.get(label).copied().unwrap_or(0.0);
                let x = rect.left() + rect.width() * i as f32 / (HISTORY - 1) as f32;
                egui::pos2(x, rect.bottom() - rect.height() * (ms / top) as f32)
            })
            .collect();
        painter.add(egui::Shape::line(points, egui::Stroke::new(1.0, pass_colour(label))));
    }
    painter.text(
        rect.left_top() + egui::vec2(2.0, 1.0),
        egui::Align2::LEFT_TOP,
        format!("{top:.1} ms"),
        egui::FontId::monospace(9.0),
        egui::Color32::GRAY,
    );
}

/// A copy of `texture` into a buffer: (buffer, width, height, padded bytes per row).
fn screenshot_buffer(
    device: &wgpu::Device,
    enc: &mut wgpu::CommandEncoder,
    texture: &wgpu::Texture,
) -> (wgpu::Buffer, u32, u32, u32) {
    let (w, h) = (texture.width(), texture.height());
    let bpr = (w * 4).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    let buf = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("view.screenshot"),
        size: (bpr * h) as u64,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    enc.copy_texture_to_buffer(
        texture.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer: &buf,
            layout: wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(bpr), rows_per_image: Some(h) },
        },
        wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 },
    );
    (buf, w, h, bpr)
}

fn read_rgba(device: &wgpu::Device, buf: &wgpu::Buffer, (w, h, bpr): (u32, u32, u32), bgra: bool) -> Result<Vec<u8>> {
    let slice = buf.slice(..);
    let (tx, rx) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    device.poll(wgpu::PollType::wait_indefinitely()).context("waiting for the screenshot")?;
    rx.recv().context("the screenshot's readback was dropped")?.context("reading the screenshot back")?;
    let data = slice.get_mapped_range().context("reading the screenshot back")?;
    let mut out = Vec::with_capacity((w * h * 4) as usize);
    for row in 0..h as usize {
        for px in data[row * bpr as usize..][..(w * 4) as usize].chunks_exact(4) {
            out.extend_from_slice(&if bgra { [px[2], px[1], px[0], 255] } else { [px[0], px[1], px[2], 255] });
        }
    }
    drop(data);
    buf.unmap();
    Ok(out)
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.gfx.is_none() {
            match self.init(event_loop) {
                Ok(g) => {
                    g.window.request_redraw();
                    self.gfx = Some(g);
                }
                Err(e) => {
                    self.error = Some(e);
                    event_loop.exit();
                }
            }
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        let (mut consumed, mut typing) = (false, false);
        if let Some(g) = self.gfx.as_mut() {
            let r = g.egui_state.on_window_event(&g.window, &event);
            consumed = r.consumed;
            typing = g.egui_ctx.egui_wants_keyboard_input();
            if r.repaint {
                g.window.request_redraw();
            }
        }
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(size) => {
                if let Some(g) = self.gfx.as_mut() {
                    if size.width > 0 && size.height > 0 {
                        g.config.width = size.width;
                        g.config.height = size.height;
                        g.surface.configure(&self.ctx.device, &g.config);
                    }
                }
            }
            WindowEvent::DroppedFile(path) => self.open(&path),
            WindowEvent::ModifiersChanged(m) => self.fast = m.state().shift_key(),
            WindowEvent::KeyboardInput { event, .. } if !typing => {
                let PhysicalKey::Code(code) = event.physical_key else { return };
                let down = event.state == ElementState::Pressed;
                if let Some(c) = key_char(code) {
                    if down {
                        self.held.insert(c);
                    } else {
                        self.held.remove(&c);
                    }
                } else if code == KeyCode::F12 && down && !event.repeat {
                    self.screenshot_requested = true;
                }
            }
            // Losing the focus loses the key releases: stop flying.
            WindowEvent::Focused(false) => self.held.clear(),
            WindowEvent::MouseWheel { delta, .. } if !consumed => {
                let lines = match delta {
                    MouseScrollDelta::LineDelta(_, y) => y,
                    MouseScrollDelta::PixelDelta(p) => p.y as f32 / 40.0,
                };
                if self.live.fly {
                    self.live.camera = fly(&self.live.camera, 0.05 * lines * self.scene_size, 0.0, 0.0);
                } else {
                    self.live.camera = dolly(&self.live.camera, 0.1 * lines.clamp(-5.0, 5.0), self.scene_size);
                }
            }
            WindowEvent::CursorMoved { position, .. } => {
                let (dx, dy) = ((position.x - self.cursor.0) as f32, (position.y - self.cursor.1) as f32);
                self.cursor = (position.x, position.y);
                match (self.drag, self.live.fly) {
                    (Some(_), true) => self.live.camera = look(&self.live.camera, -0.2 * dx, -0.2 * dy),
                    (Some(MouseButton::Left), false) => self.live.camera = orbit(&self.live.camera, -0.3 * dx),
                    (Some(_), false) => self.live.camera = tilt(&self.live.camera, -0.3 * dy),
                    (None, _) => {}
                }
            }
            WindowEvent::MouseInput { state, button, .. } if !consumed || state == ElementState::Released => {
                self.drag = match (state, button) {
                    (ElementState::Pressed, MouseButton::Left | MouseButton::Right) => Some(button),
                    _ => None,
                };
            }
            WindowEvent::RedrawRequested => {
                if let Err(e) = self.frame(event_loop) {
                    self.error = Some(e);
                    event_loop.exit();
                    return;
                }
                self.frame += 1;
                if let Some(g) = self.gfx.as_ref() {
                    g.window.request_redraw();
                }
            }
            _ => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn live(az: f32, el: f32) -> Live {
        Live {
            settings: RenderSettings::default(),
            exposure: 1.0,
            sun_azimuth: az,
            sun_elevation: el,
            sun_scale: 1.0,
            camera: Scene::builtin("cornell").unwrap().default_camera(),
            debug: DebugSelection::default(),
            fly: false,
        }
    }

    #[test]
    fn the_sun_sliders_round_trip_and_orbits_keep_the_distance() {
        for (az, el) in [(30.0f32, 60.0f32), (-120.0, 15.0), (170.0, 80.0)] {
            let (a, e) = azimuth_elevation(live(az, el).sun_direction());
            assert!((a - az).abs() < 1e-3 && (e - el).abs() < 1e-3, "{az},{el} -> {a},{e}");
        }
        let c = Scene::builtin("cornell").unwrap().default_camera();
        let d = (c.eye - c.target).length();
        for step in [orbit(&c, 37.0), tilt(&c, 10.0), orbit(&tilt(&c, -5.0), -90.0)] {
            assert!(((step.eye - step.target).length() - d).abs() < 1e-4 * d);
            assert_eq!(step.target, c.target);
        }
    }

    #[test]
    fn flying_moves_eye_and_target_together_and_looking_keeps_the_eye() {
        let c = Scene::builtin("cornell").unwrap().default_camera();
        let f = (c.target - c.eye).normalize();
        let moved = fly(&c, 0.5, 0.0, 0.0);
        assert!((moved.eye - (c.eye + 0.5 * f)).length() < 1e-5);
        assert!(((moved.target - moved.eye) - (c.target - c.eye)).length() < 1e-5, "the view turned");
        // Right is perpendicular to the view and horizontal; up is the vertical.
        let right = fly(&c, 0.0, 1.0, 0.0).eye - c.eye;
        assert!(right.dot(f).abs() < 1e-5 && right.y.abs() < 1e-5 && (right.length() - 1.0).abs() < 1e-5);
        assert!((fly(&c, 0.0, 0.0, 2.0).eye - c.eye - 2.0 * Vec3::Y).length() < 1e-5);
        // Looking: the eye stays, the target turns at the same distance; 360 degrees of yaw
        // come back; pitch stops short of the poles.
        let d = (c.target - c.eye).length();
        for (yaw, pitch) in [(30.0, 0.0), (0.0, 20.0), (-75.0, -30.0), (0.0, 89.0)] {
            let l = look(&c, yaw, pitch);
            assert_eq!(l.eye, c.eye);
            assert!(((l.target - l.eye).length() - d).abs() < 1e-4 * d);
            assert!((l.target - l.eye).normalize().y.abs() <= 0.98 + 1e-6);
        }
        assert!((look(&c, 360.0, 0.0).target - c.target).length() < 1e-4 * d);
        let up = look(&c, 0.0, 20.0);
        assert!((up.target - up.eye).normalize().y > f.y, "pitch up looks up");
        // Dollying keeps the target and never reaches it.
        let z = dolly(&c, 0.5, 1.0);
        assert!(((z.eye - z.target).length() - 0.5 * d).abs() < 1e-4 && z.target == c.target);
        assert!((dolly(&c, 5.0, 1.0).eye - c.target).length() >= 1e-3 - 1e-7);
        // Keys: opposite keys cancel.
        let held: BTreeSet<char> = "wadq".chars().collect();
        assert_eq!(fly_axes(&held), (1.0, 0.0, -1.0));
    }

    /// Fuzzing of `--set` (issue 15): random keys and values from the edges of each type;
    /// whatever is accepted leaves settings the renderer accepts, a finite sun and a positive
    /// exposure, and whatever is refused is refused in one line.
    #[test]
    fn fuzz_scripted_settings() {
        use rand::{Rng, SeedableRng};
        const KEYS: &[&str] = &[
            "occlusion",
            "dampening",
            "lookup-in-front",
            "lookup-surfaces",
            "lookup-axes",
            "ssao",
            "ssgi",
            "glossy",
            "fly",
            "exposure",
            "fog",
            "sun-scale",
            "normal-shift",
            "light-shift",
            "grid",
            "iterations",
            "cascades",
            "cascade",
            "slice",
            "sun-index",
            "view",
            "sun",
            "",
            "=",
            "grid ",
            "Grid",
        ];
        const VALUES: &[&str] = &[
            "on",
            "off",
            "0",
            "1",
            "-1",
            "2",
            "256",
            "257",
            "1e6",
            "1e7",
            "1e-7",
            "nan",
            "inf",
            "-inf",
            "",
            "4294967296",
            "0,0",
            "nan,0",
            "0,nan",
            "0,91",
            "inf,0",
            "1,2,3",
            "volume",
            "rsm-flux",
            "x",
            "=",
            "💡",
        ];
        let (budget, seed) = crate::fuzz::budget();
        let start = std::time::Instant::now();
        // Seeds that found a bug, first: 1605913 set cascades=2 on a grid too coarse for two
        // cascades, which the renderer then refused.
        let regressions = [1605913u64];
        let mut n = 0u64;
        while start.elapsed() < budget / 4 || n < 500 {
            let case = regressions.get(n as usize).copied().unwrap_or(seed.wrapping_add(n));
            let mut rng = rand::rngs::StdRng::seed_from_u64(case);
            let mut l = live(30.0, 60.0);
            for _ in 0..rng.random_range(1..6) {
                let k = KEYS[rng.random_range(0..KEYS.len())];
                let v = match rng.random_range(0..3) {
                    0 => format!("{}", f32::from_bits(rng.random::<u32>())),
                    1 => rng.random_range(-10i64..1000).to_string(),
                    _ => VALUES[rng.random_range(0..VALUES.len())].to_string(),
                };
                let kv = if rng.random_bool(0.95) { format!("{k}={v}") } else { v };
                match l.apply(&kv) {
                    Ok(()) => {
                        assert!(l.settings.validate().is_ok(), "seed {case}: {kv} accepted, refused by validate");
                        assert!(l.sun_direction().is_finite() && l.exposure > 0.0, "seed {case}: {kv}");
                        assert!(l.sun_scale.is_finite() && l.sun_scale >= 0.0, "seed {case}: {kv}");
                    }
                    Err(e) => {
                        let e = e.to_string();
                        assert!(e.starts_with("--set") && !e.contains('\n'), "seed {case}: {kv}: {e}");
                    }
                }
            }
            n += 1;
        }
        eprintln!("fuzz_scripted_settings: {n} cases in {:.1} s", start.elapsed().as_secs_f64());
    }

    #[test]
    fn scripted_settings_are_checked() {
        let mut l = live(0.0, 45.0);
        for kv in
            ["view=volume", "slice=7", "cascade=1", "grid=16", "iterations=4", "fly=on", "sun-scale=2.5", "fog=0.1"]
        {
            l.apply(kv).unwrap();
        }
        assert_eq!(l.debug, DebugSelection { view: DebugView::Volume, cascade: 1, sun: 0, slice: 7 });
        assert_eq!((l.settings.lpv.grid_resolution, l.settings.lpv.iterations), (16, 4));
        assert!(l.fly && l.sun_scale == 2.5 && l.settings.fog_density == 0.1);
        for bad in [
            "view=nonsense",
            "grid=0",
            "grid=1000",
            "iterations=-1",
            "exposure=nan",
            "sun=1",
            "sun=nan,30",
            "sun=0,95",
            "sun-scale=-1",
            "x",
        ] {
            let e = l.apply(bad).unwrap_err().to_string();
            assert!(e.starts_with("--set"), "{bad}: {e}");
        }
    }
}
