//! The built-in scenes are watertight: from none of their cameras does the G-buffer see past
//! the first surface a ray meets, so neither the background nor the inside of a slab shows
//! through a crack between two surfaces that meet (a T-junction: a vertex of one slab on the
//! edge of another, which the rasteriser does not share; issue 23).
//!
//! The judge is geometric: each pixel's camera ray is cast on the CPU, in f64, against the
//! scene's triangles (culled as the G-buffer culls them). A pixel is a crack when the G-buffer
//! holds the background, a point farther along the ray than the first triangle the CPU ray
//! meets, or at that depth a surface of another orientation (a slab's side face seen through
//! the line where it meets its neighbour), while the CPU rays through a square of
//! `NEIGHBOURHOOD_PX` around the pixel's centre all first meet the first surface's plane, facing
//! its way, nearer than the G-buffer's point: the pixel lies well inside one flat surface, not
//! on a silhouette, a depth edge or a corner, where the rasteriser's snapped vertices may fairly
//! decide the other way.

use glam::{DMat4, DVec3, DVec4, Vec3};
use lpv::context::GpuContext;
use lpv_render::{views, RenderSettings, Renderer};
use lpv_scene::{Camera, Scene};

fn gpu() -> GpuContext {
    match GpuContext::new_headless(Some(wgpu::Backends::VULKAN), Some(wgpu::Backend::Vulkan)) {
        Ok(ctx) => ctx,
        Err(e) => panic!("GPU tests need a Vulkan adapter: {e}"),
    }
}

/// `lpv render`'s usual size for the pictures and the references (tools/reference), and
/// `lpv compare`'s square one: a crack is a dotted line of single pixels where the line runs
/// through pixel centres, so two pixel grids see more of them than one.
const SIZES: [(u32, u32); 2] = [(320, 180), (256, 256)];
/// Half the side of the square (pixels) around a pixel's centre whose rays must all meet a
/// surface for the pixel to count: a hundred times the rasteriser's 1/256-pixel vertex snapping,
/// a tenth of a pixel.
const NEIGHBOURHOOD_PX: f64 = 0.05;
/// How much farther (relative) than the CPU's first hit the G-buffer's point may lie: the f32
/// depth buffer resolves 1e-3 m at 30 m with a 5 cm near plane (3e-5 relative); the thinnest
/// wall, thin-wall's shared one, is 1.3 cm thick seen from 2 m (7e-3).
const DEPTH_TOLERANCE: f64 = 1e-3;
/// Barycentric slack of the CPU ray test: a ray through the edge two triangles share hits both.
const EDGE_SLACK: f64 = 1e-9;

/// A triangle in f64 and whether its back face is drawn.
struct Triangle {
    p: [DVec3; 3],
    double_sided: bool,
}

fn triangles(scene: &Scene) -> Vec<Triangle> {
    let mut out = vec![];
    for m in &scene.meshes {
        let double_sided = scene.materials[m.material].double_sided;
        for t in m.indices.chunks_exact(3) {
            out.push(Triangle { p: [0, 1, 2].map(|k| m.positions[t[k] as usize].as_dvec3()), double_sided });
        }
    }
    out
}

/// Möller–Trumbore: the ray parameter `t > t_min` where `o + t d` meets the triangle, if it
/// meets its drawn side (CCW seen from the front, as the G-buffer's `FrontFace::Ccw`).
fn hit(tri: &Triangle, o: DVec3, d: DVec3, t_min: f64) -> Option<f64> {
    let [a, b, c] = tri.p;
    let (e1, e2) = (b - a, c - a);
    if !tri.double_sided && e1.cross(e2).dot(d) >= 0.0 {
        return None;
    }
    let p = d.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-300 {
        return None;
    }
    let s = o - a;
    let u = s.dot(p) / det;
    let q = s.cross(e1);
    let v = d.dot(q) / det;
    let t = e2.dot(q) / det;
    (u >= -EDGE_SLACK && v >= -EDGE_SLACK && u + v <= 1.0 + EDGE_SLACK && t > t_min).then_some(t)
}

/// The first drawn triangle along the ray between the near and the far plane (`d` reaches the
/// near plane at t = 1): its ray parameter and its unit normal turned towards the eye, as the
/// G-buffer stores it.
fn first_hit(tris: &[Triangle], o: DVec3, d: DVec3, t_far: f64) -> Option<(f64, DVec3)> {
    let (t, tri) = tris
        .iter()
        .filter_map(|tri| hit(tri, o, d, 1.0).map(|t| (t, tri)))
        .filter(|&(t, _)| t <= t_far)
        .min_by(|a, b| a.0.total_cmp(&b.0))?;
    let n = (tri.p[1] - tri.p[0]).cross(tri.p[2] - tri.p[0]).normalize();
    Some((t, if n.dot(d) > 0.0 { -n } else { n }))
}

#[derive(Debug, Default)]
struct Cracks {
    /// Pixels that see the background where a surface closes the view.
    background: usize,
    /// Pixels that see a surface behind the first one (the inside of a slab, a farther wall).
    behind: usize,
    /// Pixels that see another surface at the first one's depth: a slab's side face, edge-on
    /// inside its neighbour, through the line where the two slabs' faces meet.
    side_face: usize,
    /// A few of them: (x, y, the first surface's point and normal, the G-buffer's distance
    /// along the ray beyond it (m, infinite for the background) and normal).
    examples: Vec<(u32, u32, DVec3, DVec3, f64, DVec3)>,
}

impl Cracks {
    fn total(&self) -> usize {
        self.background + self.behind + self.side_face
    }
}

fn cracks(ctx: &GpuContext, renderer: &mut Renderer, scene: &Scene, camera: &Camera, size: (u32, u32)) -> Cracks {
    let (width, height) = size;
    renderer.set_camera(camera).unwrap();
    renderer.render(ctx, None).unwrap();
    let (depth, normals) = renderer.read_depth_and_normals(ctx).unwrap();
    let world_from_clip: DMat4 =
        views::camera_clip_from_world(camera, width as f32 / height as f32).as_dmat4().inverse();
    let unproject = |x: f64, y: f64, z: f64| {
        let ndc = DVec4::new(x / width as f64 * 2.0 - 1.0, 1.0 - y / height as f64 * 2.0, z, 1.0);
        let p = world_from_clip * ndc;
        p.truncate() / p.w
    };
    let eye = camera.eye.as_dvec3();
    // The ray through (x, y): from the eye to the near plane (NDC depth 0).
    let ray = |x: f64, y: f64| unproject(x, y, 0.0) - eye;
    let t_far = (camera.zfar / camera.znear) as f64;
    let tris = triangles(scene);
    let mut found = Cracks::default();
    for (i, (&z, n_gpu)) in depth.iter().zip(&normals).enumerate() {
        let (px, py) = ((i as u32 % width), (i as u32 / width));
        let (x, y) = (px as f64 + 0.5, py as f64 + 0.5);
        let d = ray(x, y);
        let Some((t_cpu, n_cpu)) = first_hit(&tris, eye, d, t_far) else { continue };
        let n_gpu = Vec3::from(*n_gpu).as_dvec3().normalize_or_zero();
        let t_gpu = if z >= 1.0 { f64::INFINITY } else { (unproject(x, y, z as f64) - eye).length() / d.length() };
        let farther = |t: f64| t_gpu > t * (1.0 + DEPTH_TOLERANCE);
        let other_face = !farther(t_cpu) && t_gpu >= t_cpu * (1.0 - DEPTH_TOLERANCE) && n_gpu.dot(n_cpu) < 0.99;
        if !farther(t_cpu) && !other_face {
            continue;
        }
        // Well inside one flat surface: every ray of the neighbourhood first meets the centre's
        // plane, facing the same way, nearer than what the G-buffer holds (or at its depth, for
        // a side face). Not a silhouette, a corner or an edge in front of a parallel surface.
        let r = NEIGHBOURHOOD_PX;
        let centre = eye + d * t_cpu;
        let plane_slack = 1e-5 * (centre - eye).length();
        let inside = [(-r, -r), (r, -r), (r, r), (-r, r)].iter().all(|&(dx, dy)| {
            let d = ray(x + dx, y + dy);
            first_hit(&tris, eye, d, t_far).is_some_and(|(t, n)| {
                n.dot(n_cpu) > 0.999
                    && n_cpu.dot(eye + d * t - centre).abs() < plane_slack
                    && (other_face || farther(t))
            })
        });
        if !inside {
            continue;
        }
        if z >= 1.0 {
            found.background += 1;
        } else if other_face {
            found.side_face += 1;
        } else {
            found.behind += 1;
        }
        if found.examples.len() < 6 {
            found.examples.push((px, py, eye + d * t_cpu, n_cpu, (t_gpu - t_cpu) * d.length(), n_gpu));
        }
    }
    found
}

#[test]
fn no_built_in_camera_sees_through_a_surface() {
    let ctx = gpu();
    let mut failures = vec![];
    for name in lpv_scene::BUILTIN {
        let scene = Scene::builtin(name).unwrap();
        assert!(scene.materials.iter().all(|m| m.alpha_cutoff.is_none()), "{name}: the CPU rays know no alpha masks");
        let cameras: Vec<&Camera> = scene.cameras.iter().flatten().collect();
        assert!(!cameras.is_empty(), "{name} has no camera");
        for (width, height) in SIZES {
            let settings = RenderSettings { width, height, ..Default::default() };
            let mut renderer = Renderer::new(&ctx, &scene, &settings).unwrap();
            for camera in &cameras {
                let c = cracks(&ctx, &mut renderer, &scene, camera, (width, height));
                eprintln!(
                    "{name} / {} at {width}x{height}: {} pixels see the background, {} a surface behind the first, {} a side face",
                    camera.name, c.background, c.behind, c.side_face
                );
                if c.total() > 0 {
                    failures.push(format!(
                        "{name} / {} at {width}x{height}: {} background, {} hidden-surface and {} side-face pixels, e.g. \
                         (x, y, first surface, its normal, G-buffer m beyond it, its normal) {:?}",
                        camera.name, c.background, c.behind, c.side_face, c.examples
                    ));
                }
            }
        }
    }
    assert!(failures.is_empty(), "cracks:\n{}", failures.join("\n"));
}
