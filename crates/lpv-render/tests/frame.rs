//! Whole frames of the built-in Cornell box: units of the direct pass, the composite against its
//! CPU reference, the timing spans, and sane indirect output.

use glam::Vec3;
use lpv::context::GpuContext;
use lpv::timing::GpuTimer;
use lpv_render::{aces_fitted, luminance, RenderSettings, Renderer};
use lpv_scene::Scene;

fn gpu() -> GpuContext {
    match GpuContext::new_headless(Some(wgpu::Backends::VULKAN), Some(wgpu::Backend::Vulkan)) {
        Ok(ctx) => ctx,
        Err(e) => panic!("GPU tests need a Vulkan adapter: {e}"),
    }
}

fn small() -> RenderSettings {
    RenderSettings { width: 192, height: 108, ..Default::default() }
}

/// `s` without the sweep's temporal jitter: every frame alone, so that two frames of one scene
/// are the same picture and a frame is what the one-frame references compute.
fn one_frame(s: RenderSettings) -> RenderSettings {
    RenderSettings { lpv: lpv::Settings { temporal_window: 0, ..s.lpv }, ..s }
}

#[test]
fn direct_light_has_physical_units() {
    let ctx = gpu();
    let scene = Scene::builtin("cornell").unwrap();
    let mut r = Renderer::new(&ctx, &scene, &small()).unwrap();
    r.render(&ctx, None).unwrap();
    let img = r.read_images(&ctx).unwrap();
    // The brightest direct pixel is the sunlit floor: albedo x E_perp x cos(theta) / pi.
    let (direction, irradiance) = scene.lights[0].as_directional().expect("cornell has a sun");
    let white = scene.materials[0].base_color;
    let want = white * irradiance * direction.dot(Vec3::NEG_Y) / std::f32::consts::PI;
    let brightest = img.direct.iter().copied().max_by(|a, b| luminance(*a).total_cmp(&luminance(*b))).unwrap();
    let got = Vec3::from(brightest);
    assert!((got - want).abs().max_element() < 2e-3 * want.max_element(), "sunlit floor radiance {got}, want {want}");
    assert!(img.direct.iter().all(|p| p.iter().all(|v| v.is_finite() && *v >= 0.0)));
}

/// The sRGB transfer function final.png is written with.
fn srgb(c: f32) -> f32 {
    if c <= 0.0031308 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

#[test]
fn composite_matches_cpu_tone_mapping() {
    let ctx = gpu();
    let scene = Scene::builtin("cornell").unwrap();
    let mut r = Renderer::new(&ctx, &scene, &small()).unwrap();
    let exposure = 25.0;
    r.set_exposure(exposure);
    r.render(&ctx, None).unwrap();
    let img = r.read_images(&ctx).unwrap();
    let mut worst = 0i32;
    let mut saturated = 0;
    for (i, (d, ind)) in img.direct.iter().zip(&img.indirect).enumerate() {
        let hdr = [0, 1, 2].map(|c| (d[c] + ind[c]) * exposure);
        let want = aces_fitted(hdr).map(|v| (srgb(v) * 255.0).round() as i32);
        for (got, want) in img.final_rgba8[4 * i..4 * i + 3].iter().zip(want) {
            worst = worst.max((*got as i32 - want).abs());
        }
        saturated += (want.iter().all(|&v| v == 255)) as usize;
        assert_eq!(img.final_rgba8[4 * i + 3], 255);
    }
    assert!(worst <= 1, "final.png differs from the CPU tone curve by {worst}/255");
    assert!(saturated < img.direct.len() / 4, "{saturated} white pixels: the exposure tests nothing");
}

#[test]
fn every_pass_is_timed() {
    let ctx = gpu();
    let mut r = Renderer::new(&ctx, &Scene::builtin("cornell").unwrap(), &small()).unwrap();
    let mut timer = GpuTimer::new(&ctx.device, &ctx.queue, 16).expect("lavapipe and real GPUs have timestamp queries");
    r.render(&ctx, Some(&mut timer)).unwrap();
    let t = timer.read(&ctx.device).unwrap();
    let labels: Vec<&str> = t.spans.iter().map(|s| s.label).collect();
    let mut want: Vec<&str> = Renderer::PASSES.iter().copied().chain(r.lpv_passes()).collect();
    want.sort();
    let mut got = labels.clone();
    got.sort();
    assert_eq!(got, want);
    assert!(t.spans.iter().all(|s| s.ms.is_finite() && s.ms >= 0.0));
    let sum: f64 = t.spans.iter().map(|s| s.ms).sum();
    assert!(t.frame_ms > 0.0 && t.frame_ms >= 0.5 * sum, "frame {} ms, passes {sum} ms", t.frame_ms);
}

#[test]
fn indirect_is_finite_non_negative_and_present() {
    let ctx = gpu();
    let mut r = Renderer::new(&ctx, &Scene::builtin("cornell").unwrap(), &small()).unwrap();
    r.render(&ctx, None).unwrap();
    let img = r.read_images(&ctx).unwrap();
    assert!(img.indirect.iter().all(|p| p.iter().all(|v| v.is_finite() && *v >= 0.0)));
    let lit = img.indirect.iter().filter(|p| luminance(**p) > 1e-4).count();
    assert!(lit > img.indirect.len() / 50, "only {lit} pixels receive indirect light");
    // The volume: three f32 buffers plus three f16 textures of 32^3 cells, at least.
    let n = 32u64.pow(3);
    assert!(r.lpv_bytes() >= 3 * 48 * n + 3 * 8 * n, "lpv_bytes {}", r.lpv_bytes());
}

#[test]
fn bad_settings_are_errors_not_panics() {
    let ctx = gpu();
    let scene = Scene::builtin("cornell").unwrap();
    for s in [
        RenderSettings { width: 0, ..small() },
        RenderSettings { height: 100_000, ..small() },
        RenderSettings { rsm_size: 100, ..small() },
        RenderSettings { shadow_size: 1, ..small() },
        RenderSettings { lpv: lpv::Settings { grid_resolution: 1, ..Default::default() }, ..small() },
    ] {
        let e = Renderer::new(&ctx, &scene, &s).err().map(|e| e.to_string());
        assert!(e.as_deref().is_some_and(|m| !m.contains('\n')), "{s:?}: {e:?}");
    }
}

#[test]
fn alpha_mask_cuts_holes_in_the_shadow_map() {
    use glam::Vec2;
    use lpv_scene::{Camera, Light, Material, Mesh, MipLevel, Texture};
    // A floor, and above it a quad whose texture is transparent on its left half (alpha 0,
    // cutoff 0.5) and opaque on its right; the sun shines straight down.
    let quad = |name: &str, y: f32, material: usize| {
        let mut m = Mesh::new(name, material);
        for (x, z) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            m.positions.push(Vec3::new(x, y, z));
            m.normals.push(Vec3::Y);
            m.uvs.push(Vec2::new(0.5 * (x + 1.0), 0.5 * (z + 1.0)));
        }
        m.indices = vec![0, 2, 1, 0, 3, 2];
        m
    };
    let texture = Texture {
        name: "half".into(),
        srgb: true,
        mips: vec![MipLevel { width: 2, height: 1, rgba8: vec![255, 255, 255, 0, 255, 255, 255, 255] }],
    };
    let masked = Material {
        base_color_texture: Some(0),
        alpha_cutoff: Some(0.5),
        ..Material::diffuse("masked", Vec3::splat(0.5), true)
    };
    let scene = Scene {
        name: "mask".into(),
        meshes: vec![quad("floor", 0.0, 0), quad("screen", 1.0, 1)],
        materials: vec![Material::diffuse("floor", Vec3::splat(0.8), true), masked],
        cameras: vec![Some(Camera {
            name: "down".into(),
            eye: Vec3::new(0.0, 0.5, 0.0),
            target: Vec3::ZERO,
            up: Vec3::Z,
            yfov: 1.2,
            znear: 0.01,
            zfar: 10.0,
        })],
        lights: vec![Light::Directional { name: "sun".into(), direction: Vec3::NEG_Y, irradiance: Vec3::splat(10.0) }],
        textures: vec![texture],
        probes: vec![],
    };
    scene.validate().unwrap();
    let ctx = gpu();
    let mut r = Renderer::new(&ctx, &scene, &small()).unwrap();
    r.render(&ctx, None).unwrap();
    let img = r.read_images(&ctx).unwrap();
    let lit_value = 0.8 * 10.0 / std::f32::consts::PI;
    let (mut lit, mut dark) = (0, 0);
    for p in &img.direct {
        if (p[1] - lit_value).abs() < 0.01 * lit_value {
            lit += 1;
        } else if p[1] < 0.01 * lit_value {
            dark += 1;
        }
    }
    let n = img.direct.len();
    assert!(lit > n / 3 && dark > n / 3, "of {n} floor pixels {lit} are sunlit through the holes and {dark} shadowed");
}

#[test]
fn two_half_suns_light_like_one() {
    // Light is linear: the sun split into two of half the irradiance (same direction) must give
    // the same direct and indirect light, through two shadow maps, two RSMs and two injections.
    let ctx = gpu();
    let one = Scene::builtin("cornell").unwrap();
    let mut two = one.clone();
    let (d, e) = two.lights[0].as_directional().unwrap();
    two.lights = (0..2)
        .map(|i| lpv_scene::Light::Directional { name: format!("half{i}"), direction: d, irradiance: 0.5 * e })
        .collect();
    let render = |s: &Scene| {
        let mut r = Renderer::new(&ctx, s, &small()).unwrap();
        r.render(&ctx, None).unwrap();
        r.read_images(&ctx).unwrap()
    };
    let (a, b) = (render(&one), render(&two));
    let max_ind = a.indirect.iter().map(|p| luminance(*p)).fold(0.0f32, f32::max);
    assert!(max_ind > 0.0);
    for i in 0..a.direct.len() {
        for c in 0..3 {
            assert!((a.direct[i][c] - b.direct[i][c]).abs() <= 1e-5 + 1e-5 * a.direct[i][c], "direct pixel {i}");
            // The volume's f16 resolve rounds each light's sum the same way up to 1e-3.
            assert!(
                (a.indirect[i][c] - b.indirect[i][c]).abs() <= 2e-3 * max_ind,
                "indirect pixel {i}: {} vs {}",
                a.indirect[i][c],
                b.indirect[i][c]
            );
        }
    }
}

/// A 4 x 4 m floor at y = 0 facing up, texture coordinates over [0, 1]^2, tangents along +x.
fn floor_quad(tangents: bool) -> lpv_scene::Mesh {
    let mut m = lpv_scene::Mesh::new("floor", 0);
    for (x, z) in [(-2.0, -2.0), (2.0, -2.0), (2.0, 2.0), (-2.0, 2.0)] {
        m.positions.push(Vec3::new(x, 0.0, z));
        m.normals.push(Vec3::Y);
        m.uvs.push(glam::Vec2::new(0.25 * (x + 2.0), 0.25 * (z + 2.0)));
        if tangents {
            m.tangents.push(glam::Vec4::new(1.0, 0.0, 0.0, 1.0));
        }
    }
    m.indices = vec![0, 2, 1, 0, 3, 2];
    m
}

/// A scene of that floor seen from 1 m above, lit by `light`.
fn floor_scene(
    floor: lpv_scene::Mesh,
    material: lpv_scene::Material,
    light: lpv_scene::Light,
    textures: Vec<lpv_scene::Texture>,
) -> Scene {
    let down = lpv_scene::Camera {
        name: "down".into(),
        eye: Vec3::new(0.0, 1.0, 0.0),
        target: Vec3::ZERO,
        up: Vec3::Z,
        yfov: 0.5,
        znear: 0.01,
        zfar: 10.0,
    };
    Scene {
        name: "floor".into(),
        meshes: vec![floor],
        materials: vec![material],
        cameras: vec![Some(down)],
        lights: vec![light],
        textures,
        probes: vec![],
    }
}

/// Direct radiance (green) of the centre pixel of a 33 x 33 render.
fn centre_direct(ctx: &GpuContext, s: &Scene) -> f32 {
    let settings = RenderSettings { width: 33, height: 33, ..Default::default() };
    let mut r = Renderer::new(ctx, s, &settings).unwrap();
    r.render(ctx, None).unwrap();
    r.read_images(ctx).unwrap().direct[16 * 33 + 16][1]
}

#[test]
fn point_and_spot_lights_follow_the_inverse_square_law() {
    use lpv_scene::{Light, Material};
    let ctx = gpu();
    let h = 1.5;
    let lit = |light: Light| {
        centre_direct(
            &ctx,
            &floor_scene(floor_quad(false), Material::diffuse("floor", Vec3::splat(0.5), false), light, vec![]),
        )
    };
    let point = lit(Light::Point {
        name: "p".into(),
        position: Vec3::new(0.0, h, 0.0),
        intensity: Vec3::splat(20.0),
        range: f32::INFINITY,
    });
    let want = 0.5 * 20.0 / (h * h) / std::f32::consts::PI;
    assert!((point - want).abs() < 2e-3 * want, "point light: {point} want {want}");
    // A spot aimed straight down lights the centre like the point light; aimed away, not at all.
    let spot = |dir: Vec3| {
        lit(Light::Spot {
            name: "s".into(),
            position: Vec3::new(0.0, h, 0.0),
            direction: dir,
            intensity: Vec3::splat(20.0),
            inner_cone: 0.3,
            outer_cone: 0.5,
            range: f32::INFINITY,
        })
    };
    assert!((spot(Vec3::NEG_Y) - want).abs() < 2e-3 * want);
    assert_eq!(spot(Vec3::X), 0.0);
}

#[test]
fn normal_maps_tilt_the_shading_normal() {
    use lpv_scene::{Light, Material, MipLevel, Texture};
    // A floor lit straight from above, its normal map tilting every normal towards +tangent:
    // tangent-space (0.6, 0, 0.8) encoded in 8 bits, so the cosine is 0.8014 (0.804 / |n|).
    let map = Texture {
        name: "tilt".into(),
        srgb: false,
        mips: vec![MipLevel { width: 1, height: 1, rgba8: vec![204, 128, 230, 255] }],
    };
    let material = Material { normal_texture: Some(0), ..Material::diffuse("floor", Vec3::splat(0.5), false) };
    let sun = Light::Directional { name: "sun".into(), direction: Vec3::NEG_Y, irradiance: Vec3::splat(10.0) };
    let ctx = gpu();
    let lit = |tangents: bool| {
        centre_direct(&ctx, &floor_scene(floor_quad(tangents), material.clone(), sun.clone(), vec![map.clone()]))
    };
    let flat = 0.5 * 10.0 / std::f32::consts::PI;
    let [nx, ny, nz] = [204.0f32, 128.0, 230.0].map(|b| b / 255.0 * 2.0 - 1.0);
    let cos = nz / (nx * nx + ny * ny + nz * nz).sqrt();
    let mapped = lit(true);
    assert!((mapped - flat * cos).abs() < 2e-3 * flat, "normal-mapped floor {mapped}, want {}", flat * cos);
    // Without tangents the map cannot apply: the floor shades with its own normal.
    let unmapped = lit(false);
    assert!((unmapped - flat).abs() < 2e-3 * flat, "floor without tangents {unmapped}, want {flat}");
}

#[test]
fn a_scene_larger_than_the_volume_gets_a_snapped_volume_as_near_the_eye_as_the_scene_allows() {
    let ctx = gpu();
    let scene = Scene::builtin("cornell").unwrap();
    let fitted = Renderer::new(&ctx, &scene, &small()).unwrap().placement();
    assert!((fitted.extent() - 1.1).abs() < 1e-4, "cornell's volume fits its 1.1 m bounds: {fitted:?}");
    let settings = RenderSettings { max_cell_size: 0.01, ..small() };
    let mut r = Renderer::new(&ctx, &scene, &settings).unwrap();
    let p = r.placement();
    let eye = scene.cameras[0].as_ref().unwrap().eye;
    assert_eq!(p.cell_size, 0.01);
    // Centred on the eye, then kept inside the scene's bounds (the camera may stand outside).
    let (lo, hi) = scene.bounds().unwrap();
    let half = 0.5 * p.extent();
    let want = eye.clamp(lo + half, hi - half);
    assert!((p.centre() - want).abs().max_element() <= 0.0051, "volume centre {} far from {want}", p.centre());
    assert!(p.origin.cmpge(lo - 1e-4).all() && p.max().cmple(hi + 1e-4).all(), "volume {p:?} leaves the scene");
    let k = p.origin / 0.01;
    assert!((k - k.round()).abs().max_element() < 1e-2, "origin {} is not on the cell lattice", p.origin);
    r.render(&ctx, None).unwrap();
}

/// Mean |Y(a) - Y(b)| / mean Y of two indirect images.
fn relative_change(a: &[[f32; 3]], b: &[[f32; 3]]) -> f64 {
    let (mut diff, mut sum) = (0.0f64, 0.0f64);
    for (p, q) in a.iter().zip(b) {
        diff += (luminance(*p) - luminance(*q)).abs() as f64;
        sum += 0.5 * (luminance(*p) + luminance(*q)) as f64;
    }
    diff / sum
}

#[test]
fn stabilized_volume_moves_in_whole_cells_without_changing_the_light() {
    // Stabilized, a volume moved by less than a cell stays put, and one moved by a whole cell
    // samples the same RSM texels into the same world cells: the light barely changes.
    // Unstabilized, half a cell resamples everything.
    let ctx = gpu();
    let scene = Scene::builtin("cornell").unwrap();
    let indirect = |stabilize: bool, offset_cells: Vec3| {
        let settings = RenderSettings { stabilize, ..small() };
        let mut r = Renderer::new(&ctx, &scene, &settings).unwrap();
        let fitted = r.placement();
        let cell = fitted.cell_size * 32.0 / 26.0;
        r.set_volume_centre(fitted.centre() + offset_cells * cell, cell).unwrap();
        r.render(&ctx, None).unwrap();
        r.read_images(&ctx).unwrap().indirect
    };
    let base = indirect(true, Vec3::ZERO);
    let sub = indirect(true, Vec3::new(0.3, -0.2, 0.1));
    let whole = indirect(true, Vec3::new(1.0, 0.0, 0.0));
    let (base_u, half_u) = (indirect(false, Vec3::ZERO), indirect(false, Vec3::new(0.5, 0.0, 0.0)));
    let (d_sub, d_whole, d_half) =
        (relative_change(&base, &sub), relative_change(&base, &whole), relative_change(&base_u, &half_u));
    println!("stabilized: sub-cell move {d_sub:.5}, whole-cell move {d_whole:.5}; unstabilized half cell {d_half:.5}");
    // The same snapped volume, rendered by another renderer: the same light up to the order of
    // the injection's float atomics, which differs between runs under load (stop 30's CI saw
    // 2.5e-3 at one pixel of two renders); summed over the image that is far below 1e-4.
    assert!(d_sub < 1e-4, "a sub-cell move of a stabilized volume changed the light by {d_sub}");
    // Measured: whole-cell move 0.0426 against half a cell unstabilized 0.171 (a ratio of 0.249);
    // since the sweep's own light crosses its first face unoccluded only in the bins it faces
    // (issue 23), 0.0383 against 0.136: both changes smaller, the unstabilized one the more (the
    // light depends less on where surfaces lie in their cells), the ratio 0.28; with the lobes
    // and the shares (issue 23), 0.0319 against 0.129, 0.25.
    assert!(d_whole < 0.3 * d_half, "whole-cell move {d_whole} against half a cell unstabilized {d_half}");
    assert!(d_whole < 0.045, "whole-cell move {d_whole}: more than the recorded 0.038 and 0.032");
}

#[test]
fn a_whole_cell_move_of_a_snapped_volume_keeps_the_sweeps_history() {
    // A still scene's history grows into a mean over every jittered frame. A snapped volume's
    // whole-cell move reads the same light from the moved cells and is no change, so the history
    // goes on; the renderer once gave the volume its (unchanged, empty) cached lights again on
    // every such move, which noted a change and put the history back to its window: `lpv
    // stability`'s snapped flicker rose from 0.0057 to 0.026. A new light list is a change.
    let ctx = gpu();
    let scene = Scene::builtin("cornell").unwrap();
    let settings = small();
    assert!(settings.stabilize);
    let window = settings.lpv.temporal_window;
    let mut r = Renderer::new(&ctx, &scene, &settings).unwrap();
    let fitted = r.placement();
    let cell = fitted.cell_size * 32.0 / 26.0;
    let history = |r: &Renderer| r.cascades().levels()[0].history_frames();
    r.set_volume_centre(fitted.centre(), cell).unwrap();
    let still = window + 2;
    for _ in 0..still {
        r.render(&ctx, None).unwrap();
    }
    assert_eq!(history(&r), still, "a still scene's history holds every frame");
    for step in [Vec3::X, Vec3::Y, -Vec3::Z] {
        r.set_volume_centre(r.placement().centre() + step * cell, cell).unwrap();
        let before = history(&r);
        r.render(&ctx, None).unwrap();
        assert_eq!(history(&r), before + 1, "a whole-cell move {step} restarted the history");
    }
    let lamp = lpv::lights::CachedLight {
        position: fitted.centre().to_array(),
        range: cell,
        intensity: [0.1; 3],
        cos_inner: lpv::lights::POINT_CONE,
        direction: [0.0, -1.0, 0.0],
        cos_outer: lpv::lights::POINT_CONE,
    };
    r.set_small_lights(&[lamp]).unwrap();
    r.render(&ctx, None).unwrap();
    assert_eq!(r.small_light_split().0, 1, "the lamp is cached");
    assert_eq!(history(&r), window, "a new cached light follows within the window");
}

#[test]
fn light_maps_are_drawn_again_only_when_their_view_changes() {
    let ctx = gpu();
    let scene = Scene::builtin("cornell").unwrap();
    let mut r = Renderer::new(&ctx, &scene, &one_frame(small())).unwrap();
    let mut timer = GpuTimer::new(&ctx.device, &ctx.queue, 16).expect("lavapipe and real GPUs have timestamp queries");
    let mut frame = |r: &mut Renderer| {
        r.render(&ctx, Some(&mut timer)).unwrap();
        let spans: Vec<&str> = timer.read(&ctx.device).unwrap().spans.iter().map(|s| s.label).collect();
        let renderer_spans: Vec<&str> = spans.into_iter().filter(|l| l.starts_with("render.")).collect();
        assert_eq!(renderer_spans, r.last_frame_passes(), "timed spans and encoded passes differ");
        (r.last_frame_passes().to_vec(), r.read_images(&ctx).unwrap())
    };
    let per_frame = ["render.gbuffer", "render.direct", "render.composite"];
    let same = |a: &lpv_render::FrameImages, b: &lpv_render::FrameImages| {
        a.direct == b.direct && a.indirect == b.indirect && a.final_rgba8 == b.final_rgba8
    };

    let (passes, first) = frame(&mut r);
    assert_eq!(passes, Renderer::PASSES);
    // Same camera and sun: the shadow map and the RSM are kept, and nothing changes.
    let (passes, second) = frame(&mut r);
    assert_eq!(passes, per_frame);
    assert!(same(&first, &second), "a frame that kept its light maps differs from the one that drew them");
    // Another camera sees the same fitted volume: still nothing to redraw.
    let mut camera = scene.default_camera();
    camera.eye += Vec3::new(0.05, 0.02, 0.0);
    r.set_camera(&camera).unwrap();
    assert_eq!(frame(&mut r).0, per_frame);

    // Moving the volume moves the RSM (it covers the volume), not the shadow map.
    let p = r.placement();
    r.set_volume_centre(p.centre() + Vec3::new(p.cell_size, 0.0, 0.0), p.cell_size).unwrap();
    assert_eq!(frame(&mut r).0, [&["render.rsm"][..], &per_frame].concat());
    r.set_camera(&scene.default_camera()).unwrap();
    assert_eq!(frame(&mut r).0, [&["render.rsm"][..], &per_frame].concat());

    // Turning the sun redraws both, and the image is what a fresh renderer of that sun gives.
    let (d, _) = r.suns()[0];
    let turned = (d + Vec3::new(0.05, 0.0, 0.03)).normalize();
    r.set_sun_direction(0, turned).unwrap();
    let (passes, after) = frame(&mut r);
    assert_eq!(passes, Renderer::PASSES);
    assert!(!same(&first, &after), "turning the sun changed nothing");
    let mut fresh = Renderer::new(&ctx, &scene, &one_frame(small())).unwrap();
    fresh.set_sun_direction(0, turned).unwrap();
    fresh.render(&ctx, None).unwrap();
    assert!(same(&fresh.read_images(&ctx).unwrap(), &after), "cached and fresh light maps differ");

    // On request everything is drawn again.
    r.invalidate_light_maps();
    assert_eq!(frame(&mut r).0, Renderer::PASSES);
}

/// A sunlit floor, 24 m wide and 30 m deep, and a wall across it at z = 0, 6 m from the floor's
/// end: a scene larger than the inner of two cascades, seen from a camera that looks along the
/// wall so that the inner cascade's border crosses it. (The wall stands inside the scene: on the
/// scene's bounds it would also lie on the outer cascade's face, where that cascade reads it
/// 15 % brighter than the inner one does, docs/results.md "Cascades".)
fn seam_scene() -> Scene {
    let mut mesh = lpv_scene::Mesh::new("floor_and_wall", 0);
    lpv_scene::push_box(&mut mesh, Vec3::new(-12.0, -0.2, -6.0), Vec3::new(12.0, 0.0, 24.0));
    lpv_scene::push_box(&mut mesh, Vec3::new(-12.0, 0.0, -0.2), Vec3::new(12.0, 8.0, 0.0));
    let e = 50f32.to_radians();
    Scene {
        name: "seam".into(),
        meshes: vec![mesh],
        materials: vec![lpv_scene::Material::diffuse("white", Vec3::splat(0.7), true)],
        cameras: vec![Some(lpv_scene::Camera {
            name: "along_the_wall".into(),
            eye: Vec3::new(0.0, 2.0, 4.5),
            target: Vec3::new(7.0, 2.5, 0.0),
            up: Vec3::Y,
            yfov: 60f32.to_radians(),
            znear: 0.05,
            zfar: 100.0,
        })],
        lights: vec![lpv_scene::Light::Directional {
            name: "sun".into(),
            direction: -Vec3::new(0.3, e.sin(), e.cos()).normalize(),
            irradiance: Vec3::splat(10.0),
        }],
        textures: vec![],
        probes: vec![],
    }
}

/// Across the inner cascade's border on the wall, row by row: the change of the indirect
/// luminance across the blend band (from the last pixel the coarse cascade lights alone to the
/// first the fine one lights alone) is no larger than the luminance's variation within two cells
/// on either side (two fine cells inside, two coarse cells outside; the band is two fine cells
/// wide, so in pixels those are one and two band widths).
#[test]
fn no_seam_where_a_cascade_ends_on_a_lit_wall() {
    let ctx = gpu();
    let scene = seam_scene();
    let settings = RenderSettings {
        width: 320,
        height: 180,
        lpv: lpv::Settings { cascades: 2, ..Default::default() },
        ..Default::default()
    };
    let mut r = Renderer::new(&ctx, &scene, &settings).unwrap();
    let [fine, coarse] = [r.placements()[0], r.placements()[1]];
    assert_eq!(coarse.cell_size, 2.0 * fine.cell_size);
    r.render(&ctx, None).unwrap();
    let light = r.read_images(&ctx).unwrap().indirect;
    r.set_debug_cascades(true);
    r.render(&ctx, None).unwrap();
    let weights = r.read_images(&ctx).unwrap().indirect;
    let (w, h) = (settings.width as usize, settings.height as usize);
    let (mut steps, mut variations, mut rows) = (0.0f64, 0.0f64, 0);
    for y in h / 4..h / 2 {
        let row = |x: usize| y * w + x;
        // The debug image's red channel is the fine cascade's weight; the band is where it is
        // strictly between 0 and 1.
        let w0: Vec<f32> = (0..w).map(|x| weights[row(x)][0]).collect();
        let band: Vec<usize> = (0..w).filter(|&x| w0[x] > 0.0 && w0[x] < 1.0).collect();
        let (Some(&b0), Some(&b1)) = (band.first(), band.last()) else { continue };
        let width = b1 - b0 + 1;
        // The fine side must be on one side: weight 1 just past one end, 0 past the other.
        let (inside, outside): (Vec<usize>, Vec<usize>) = if b0 > 0 && w0[b0 - 1] >= 1.0 {
            ((b0.saturating_sub(width)..b0).collect(), (b1 + 1..(b1 + 1 + 2 * width).min(w)).collect())
        } else if b1 + 1 < w && w0[b1 + 1] >= 1.0 {
            ((b1 + 1..(b1 + 1 + width).min(w)).collect(), (b0.saturating_sub(2 * width)..b0).collect())
        } else {
            continue;
        };
        if inside.len() < width || outside.len() < 2 * width || width < 3 {
            continue;
        }
        let lum = |x: usize| luminance(light[row(x)]) as f64;
        let range = |xs: &[usize]| {
            let v: Vec<f64> = xs.iter().map(|&x| lum(x)).collect();
            v.iter().cloned().fold(f64::MIN, f64::max) - v.iter().cloned().fold(f64::MAX, f64::min)
        };
        let edge_in = if inside[0] < b0 { *inside.last().unwrap() } else { inside[0] };
        let edge_out = if outside[0] < b0 { *outside.last().unwrap() } else { outside[0] };
        steps += (lum(edge_in) - lum(edge_out)).abs();
        variations += range(&inside).max(range(&outside));
        rows += 1;
    }
    assert!(rows >= 20, "the cascade border crosses the wall in only {rows} rows: the test checks too little");
    println!("{rows} rows: mean step {:.5}, mean variation {:.5}", steps / rows as f64, variations / rows as f64);
    assert!(
        steps <= variations,
        "the step across the border ({steps:.4}) exceeds the variation beside it ({variations:.4})"
    );
}

/// A camera 20 m outside a scene larger than the volume (cells capped at 0.5 m where the 30 m
/// scene would need 0.94 m): a volume centred on the eye held no geometry at all. The cascades
/// are kept inside the scene, so the view still gets bounce light with three cascades (the
/// wall's: 1.8e-2); one cascade holds the lit floor alone, whose own light adds nothing to it.
#[test]
fn an_exterior_view_of_a_large_scene_gets_bounce_light() {
    let ctx = gpu();
    let scene = seam_scene();
    let (lo, hi) = scene.bounds().unwrap();
    let camera = lpv_scene::Camera {
        name: "outside".into(),
        eye: Vec3::new(0.0, 4.0, 44.0),
        target: Vec3::new(0.0, 2.0, 0.0),
        ..scene.cameras[0].clone().unwrap()
    };
    assert!(camera.eye.z > hi.z + 16.0, "the camera must stand well outside the scene");
    let mut means = Vec::new();
    for cascades in [1, 3] {
        let settings =
            RenderSettings { max_cell_size: 0.5, lpv: lpv::Settings { cascades, ..Default::default() }, ..small() };
        let mut r = Renderer::new(&ctx, &scene, &settings).unwrap();
        r.set_camera(&camera).unwrap();
        let finest = r.placement();
        assert!(finest.cell_size <= 0.5, "finest cells {} m", finest.cell_size);
        assert!(finest.max().z <= hi.z + 2.0, "the finest cascade follows the eye out of the scene: {finest:?}");
        for p in r.placements() {
            let overlap = p.max().min(hi) - p.origin.max(lo);
            assert!(overlap.min_element() > 0.0, "cascade {p:?} lies outside the scene");
        }
        r.render(&ctx, None).unwrap();
        let img = r.read_images(&ctx).unwrap();
        let mean = img.indirect.iter().map(|c| luminance(*c) as f64).sum::<f64>() / img.indirect.len() as f64;
        println!("{cascades} cascade(s): mean {mean}, finest {:?}", r.placement());
        // One cascade of 16 m kept inside the scene holds the floor from 8 to 24 m in front of
        // the wall, not the wall: the floor's light on itself is all it could show (1.1e-3
        // while the sweep's two-band emission lit a lit floor by its own light, 2.8e-4 since it
        // emits lobes, docs/technique.md 4d; nothing read by axis, where light leaving a surface
        // gives it none, section 5). Three cascades reach the wall.
        means.push(mean);
    }
    // The floor's own light gives it nothing; what one cascade shows is the light of the
    // surfaces on its faces read within EDGE_TOLERANCE_CELLS of them (2.9e-6).
    assert!(means[1] > 1e-2, "three cascades: no bounce light from outside the scene ({})", means[1]);
    assert!(means[0] < 1e-3 * means[1], "one cascade: the floor lights itself ({} against {})", means[0], means[1]);
}

/// A spot light straight down onto a white floor that catches its whole cone: the VPLs its RSM
/// makes (the flux each texel's solid angle sends onto the floor, summed by the downsampling)
/// add up to the flux the light emits inside the cone,
/// `I 2 pi ((1 - cos_inner) + (cos_inner - cos_outer) / 3)` for glTF's falloff.
#[test]
fn a_spot_lights_rsm_carries_the_flux_it_emits_in_its_cone() {
    let ctx = gpu();
    let mut floor = lpv_scene::Mesh::new("floor", 0);
    lpv_scene::push_box(&mut floor, Vec3::new(-20.0, -0.1, -20.0), Vec3::new(20.0, 0.0, 20.0));
    let (inner, outer, intensity) = (0.3f32, 0.6f32, 10.0f32);
    let spot = lpv_scene::Light::Spot {
        name: "spot".into(),
        position: Vec3::new(0.3, 2.0, -0.2),
        direction: Vec3::NEG_Y,
        intensity: Vec3::splat(intensity),
        inner_cone: inner,
        outer_cone: outer,
        range: f32::INFINITY,
    };
    let scene = floor_scene(floor, lpv_scene::Material::diffuse("white", Vec3::ONE, true), spot, vec![]);
    let mut r = Renderer::new(&ctx, &scene, &small()).unwrap();
    r.render(&ctx, None).unwrap();
    let flux = ctx.read_texture_f32(r.cascades().levels()[0].debug_vpls()[2]).unwrap();
    let got: f64 = flux.chunks_exact(4).map(|c| c[1] as f64).sum();
    let (ci, co) = (inner.cos() as f64, outer.cos() as f64);
    let want = intensity as f64 * 2.0 * std::f64::consts::PI * ((1.0 - ci) + (ci - co) / 3.0);
    println!("spot VPLs {got:.4} W, emitted in the cone {want:.4} W");
    assert!((got - want).abs() < 0.01 * want, "the spot's VPLs carry {got} W, it emits {want} W in its cone");
    let img = r.read_images(&ctx).unwrap();
    assert!(img.indirect.iter().all(|p| p.iter().all(|v| v.is_finite() && *v >= 0.0)));
}

/// A point light inside a closed white room: its cube map of six RSMs sees every wall, and the
/// flux injected into the volume (each cell's band-0 integral times its cross-section) is the
/// flux the light emits, `4 pi I`.
#[test]
fn a_point_lights_cube_of_rsms_injects_the_flux_it_emits() {
    let ctx = gpu();
    let mut room = lpv_scene::Mesh::new("room", 0);
    let (h, t) = (1.0f32, 0.1f32);
    for a in 0..3 {
        for side in [-1.0f32, 1.0] {
            let (mut lo, mut hi) = (Vec3::splat(-h - t), Vec3::splat(h + t));
            if side < 0.0 {
                hi[a] = -h;
            } else {
                lo[a] = h;
            }
            lpv_scene::push_box(&mut room, lo, hi);
        }
    }
    let intensity = 2.0f32;
    let light = lpv_scene::Light::Point {
        name: "bulb".into(),
        position: Vec3::new(0.2, 0.1, -0.3),
        intensity: Vec3::splat(intensity),
        range: f32::INFINITY,
    };
    let mut scene = floor_scene(room, lpv_scene::Material::diffuse("white", Vec3::ONE, true), light, vec![]);
    scene.cameras = vec![Some(lpv_scene::Camera {
        name: "inside".into(),
        eye: Vec3::new(0.0, 0.0, 0.8),
        target: Vec3::ZERO,
        up: Vec3::Y,
        yfov: 1.2,
        znear: 0.01,
        zfar: 10.0,
    })];
    // At full resolution, and under a budget that leaves each face 32^2 VPLs (RSMs of 64^2).
    for (budget, side) in [(RenderSettings::default().vpl_budget, 256), (6 * 32 * 32, 64)] {
        let settings = RenderSettings { vpl_budget: budget, ..small() };
        let mut r = Renderer::new(&ctx, &scene, &settings).unwrap();
        assert_eq!(r.rsm_sides(), &[side; 6], "budget {budget}");
        r.render(&ctx, None).unwrap();
        let lpv = &r.cascades().levels()[0];
        let v: Vec<f32> = bytemuck::pod_collect_to_vec(&ctx.read_buffer(lpv.injection_buffer()).unwrap());
        let cells = v.len() / 12;
        let cell = r.placement().cell_size as f64;
        let green: f64 = (0..cells).map(|c| v[(cells + c) * 4] as f64).sum();
        let got = green * lpv::sh::sh_integral(&[1.0, 0.0, 0.0, 0.0]) * cell * cell;
        let want = 4.0 * std::f64::consts::PI * intensity as f64;
        println!("RSMs of {side}^2: injected {got:.4} W, emitted {want:.4} W");
        assert!(
            (got - want).abs() < 0.01 * want,
            "RSMs of {side}^2: the VPLs inject {got} W, the light emits {want} W"
        );
    }
}

#[test]
fn each_lights_rsm_resolution_follows_its_importance_within_the_vpl_budget() {
    use lpv_render::rsm_sides;
    // Shares of the budget, rounded down to powers of two, clamped to 8 ..= 128 VPLs a side.
    assert_eq!(rsm_sides(&[1.0], 131_072, 256, 128), vec![256]);
    assert_eq!(rsm_sides(&[3.0, 1.0], 16_384, 256, 128), vec![128, 128]);
    assert_eq!(rsm_sides(&[15.0, 1.0], 16_384, 256, 128), vec![128, 64]);
    assert_eq!(rsm_sides(&[1.0; 6], 6 * 4096, 256, 128), vec![128; 6]);
    assert_eq!(rsm_sides(&[1.0; 6], 6 * 4095, 256, 128), vec![64; 6]);
    assert_eq!(rsm_sides(&[1e6, 1.0, 0.0], 16_512, 256, 128), vec![256, 16, 16]);
    assert_eq!(rsm_sides(&[1.0, 1.0], 64, 64, 16), vec![32, 32]);
    assert_eq!(rsm_sides(&[1.0, 1.0], 64, 64, 4), vec![64, 64]);
    for seed in 0..50u32 {
        let w: Vec<f32> = (0..1 + seed % 9).map(|i| ((i * 7919 + seed * 104729) % 1000) as f32 + 1.0).collect();
        let budget = 4096 + seed * 3001;
        let sides = rsm_sides(&w, budget, 256, 128);
        let vpls: Vec<u32> = sides.iter().map(|s| (s / 2).pow(2)).collect();
        let total: f32 = w.iter().sum();
        for ((&v, &s), &wi) in vpls.iter().zip(&sides).zip(&w) {
            assert!((s / 2).is_power_of_two() && (8..=128).contains(&(s / 2)));
            let share = budget as f32 * wi / total;
            // Within a factor of four below its share (one power of two a side), never above
            // it unless clamped at the least side.
            assert!(v as f32 <= share || s / 2 == 8, "{v} VPLs for a share of {share}");
            assert!(v as f32 > share / 4.0 || s / 2 == 128, "{v} VPLs for a share of {share}");
        }
        // A brighter light never has a smaller RSM.
        for i in 0..w.len() {
            for j in 0..w.len() {
                if w[i] > w[j] {
                    assert!(sides[i] >= sides[j]);
                }
            }
        }
    }
    // The renderer: a dim point light beside a sun gets the least side.
    let ctx = gpu();
    let mut scene = Scene::builtin("cornell").unwrap();
    scene.lights.push(lpv_scene::Light::Point {
        name: "dim".into(),
        position: Vec3::new(0.3, 0.5, 0.2),
        intensity: Vec3::splat(1e-4),
        range: f32::INFINITY,
    });
    let settings = RenderSettings { vpl_budget: 16_384 + 6 * 64, ..small() };
    let mut r = Renderer::new(&ctx, &scene, &settings).unwrap();
    assert_eq!(r.rsm_sides(), &[256, 16, 16, 16, 16, 16, 16]);
    r.render(&ctx, None).unwrap();
    let img = r.read_images(&ctx).unwrap();
    assert!(img.indirect.iter().any(|p| p[1] > 0.0));
    assert!(RenderSettings { vpl_budget: 10, ..small() }.validate().is_err());
}

/// A spot and a point light above a floor with a small slab between them and the floor's
/// centre: the centre is in shadow, a point beside the shadow is lit exactly as without the slab
/// (the inverse-square value), and without the slab the centre is lit.
#[test]
fn spot_and_point_lights_cast_shadows() {
    use lpv_scene::{Light, Material};
    let ctx = gpu();
    let h = 1.5f32;
    let render = |light: Light, slab: bool| {
        let mut mesh = floor_quad(false);
        if slab {
            lpv_scene::push_box(&mut mesh, Vec3::new(-0.1, 1.0, -0.1), Vec3::new(0.1, 1.02, 0.1));
        }
        let mut scene = floor_scene(mesh, Material::diffuse("floor", Vec3::splat(0.5), true), light, vec![]);
        // Below the slab, looking down at the floor's centre.
        scene.cameras[0] = Some(lpv_scene::Camera {
            name: "low".into(),
            eye: Vec3::new(0.0, 0.6, 0.0),
            target: Vec3::ZERO,
            up: Vec3::Z,
            yfov: 1.6,
            znear: 0.01,
            zfar: 10.0,
        });
        let settings = RenderSettings { width: 65, height: 65, ..Default::default() };
        let mut r = Renderer::new(&ctx, &scene, &settings).unwrap();
        r.render(&ctx, None).unwrap();
        r.read_images(&ctx).unwrap().direct
    };
    let lights = [
        Light::Point {
            name: "p".into(),
            position: Vec3::new(0.0, h, 0.0),
            intensity: Vec3::splat(20.0),
            range: f32::INFINITY,
        },
        Light::Spot {
            name: "s".into(),
            position: Vec3::new(0.0, h, 0.0),
            direction: Vec3::NEG_Y,
            intensity: Vec3::splat(20.0),
            inner_cone: 0.6,
            outer_cone: 0.8,
            range: f32::INFINITY,
        },
    ];
    for light in lights {
        let (shadowed, open) = (render(light.clone(), true), render(light.clone(), false));
        let centre = 32 * 65 + 32;
        let want = 0.5 * 20.0 / (h * h) / std::f32::consts::PI;
        assert!(
            (open[centre][1] - want).abs() < 2e-3 * want,
            "{}: unshadowed centre {} want {want}",
            light.name(),
            open[centre][1]
        );
        assert!(
            shadowed[centre][1] < 0.02 * want,
            "{}: the slab's shadow lets {} through",
            light.name(),
            shadowed[centre][1]
        );
        // 0.53 m from the centre (the shadow's edge is at 0.1 * 1.5 / 0.5 = 0.3 m): as lit as
        // without the slab.
        let side = 32 * 65 + 60;
        assert!(
            (shadowed[side][1] - open[side][1]).abs() < 0.02 * open[side][1] && open[side][1] > 0.0,
            "{}: beside the shadow {} against {} without the slab",
            light.name(),
            shadowed[side][1],
            open[side][1]
        );
    }
}

/// KHR_lights_punctual's range: a point light 1.5 m above the floor with a 2 m range lights the
/// floor's centre `1 - (1.5 / 2)^4` as brightly as without it; with a 1 m range the floor lies
/// beyond it, gets no direct light and injects no bounce light.
#[test]
fn a_lights_range_windows_its_direct_and_bounce_light() {
    use lpv_scene::{Light, Material};
    let ctx = gpu();
    let h = 1.5f32;
    let scene = |range: f32| {
        floor_scene(
            floor_quad(false),
            Material::diffuse("floor", Vec3::splat(0.5), false),
            Light::Point { name: "p".into(), position: Vec3::new(0.0, h, 0.0), intensity: Vec3::splat(20.0), range },
            vec![],
        )
    };
    let free = 0.5 * 20.0 / (h * h) / std::f32::consts::PI;
    let windowed = centre_direct(&ctx, &scene(2.0));
    let want = free * lpv_render::range_window(h, 2.0);
    assert!((want - free * (1.0 - (h / 2.0).powi(4))).abs() < 1e-6);
    assert!((windowed - want).abs() < 2e-3 * want, "range 2 m: {windowed}, want {want}");
    assert_eq!(centre_direct(&ctx, &scene(1.0)), 0.0);
    let mut r = Renderer::new(&ctx, &scene(1.0), &small()).unwrap();
    r.render(&ctx, None).unwrap();
    let v: Vec<f32> =
        bytemuck::pod_collect_to_vec(&ctx.read_buffer(r.cascades().levels()[0].injection_buffer()).unwrap());
    assert!(v.iter().all(|&x| x == 0.0), "a light whose range ends above the floor injected light");
    let mut r = Renderer::new(&ctx, &scene(2.0), &small()).unwrap();
    r.render(&ctx, None).unwrap();
    let v: Vec<f32> =
        bytemuck::pod_collect_to_vec(&ctx.read_buffer(r.cascades().levels()[0].injection_buffer()).unwrap());
    assert!(v.iter().any(|&x| x > 0.0), "within its range the light injects nothing");
}

/// The floor scene under a far dummy light whose range ends before the floor: lit by nothing
/// but the small lights a test adds.
fn dark_floor() -> Scene {
    let dummy = lpv_scene::Light::Point {
        name: "dummy".into(),
        position: Vec3::new(0.0, 1.5, 0.0),
        intensity: Vec3::ONE,
        range: 0.5,
    };
    floor_scene(floor_quad(false), lpv_scene::Material::diffuse("floor", Vec3::splat(0.5), false), dummy, vec![])
}

#[test]
fn small_lights_drawn_deferred_match_the_direct_pass_and_the_closed_form() {
    use lpv_scene::Light;
    let ctx = gpu();
    let settings = RenderSettings { width: 65, height: 65, ..Default::default() };
    let (position, intensity, range) = (Vec3::new(0.0, 0.3, 0.0), Vec3::new(2.0, 1.0, 0.5), 0.9);
    // The same light through the shadowed full path (its range is past the rule's) ...
    let mut scene = dark_floor();
    scene.lights.push(Light::Point { name: "p".into(), position, intensity, range });
    let mut full = Renderer::new(&ctx, &scene, &settings).unwrap();
    full.render(&ctx, None).unwrap();
    let want = full.read_images(&ctx).unwrap().direct;
    // ... and as a small light drawn deferred.
    let mut r = Renderer::new(&ctx, &dark_floor(), &settings).unwrap();
    r.set_small_lights(&[lpv::CachedLight::new(position, intensity, range)]).unwrap();
    r.set_light_cache_cells(0.0).unwrap();
    r.render(&ctx, None).unwrap();
    assert_eq!(r.small_light_split(), (0, 1));
    assert!(r.last_frame_passes().contains(&Renderer::SMALL_LIGHTS_PASS));
    let got = r.read_deferred_lights(&ctx).unwrap();
    let most = want.iter().map(|p| p[0]).fold(0.0f32, f32::max);
    assert!(most > 0.0);
    for (i, (g, w)) in got.iter().zip(&want).enumerate() {
        for c in 0..3 {
            // Half-float output: 1e-3 relative, plus the rim's window rounding.
            assert!((g[c] - w[c]).abs() <= 1e-3 * w[c] + 1e-4 * most, "pixel {i} channel {c}: {} vs {}", g[c], w[c]);
        }
    }
    // The centre pixel sees the floor's origin: albedo / pi I W(d) / d^2 straight below.
    let d = position.y;
    let centre = got[32 * 65 + 32];
    let closed = 0.5 / std::f32::consts::PI * intensity.x * lpv_render::range_window(d, range) / (d * d);
    assert!((centre[0] - closed).abs() < 2e-3 * closed, "centre {} vs {closed}", centre[0]);
    // FrameImages::direct holds them; nothing went into the volume.
    let img = r.read_images(&ctx).unwrap();
    assert!((img.direct[32 * 65 + 32][0] - centre[0]).abs() < 1e-6);
    assert!(img.indirect.iter().all(|p| p.iter().all(|v| *v == 0.0)));
}

/// The spot and point lights past the RSM budget are drawn as deferred lights: 24 bright spots
/// that light nothing (above the floor, pointing up) take the budget; a dim spot and a point
/// light without a range, both over the floor, then light it as they do with shadow maps (the
/// floor is open: nothing shadows it), falloff, window and all. (The spot's axis is not a unit
/// vector: the direct pass once took it as it came.)
#[test]
fn lights_past_the_rsm_budget_are_drawn_deferred_and_light_as_with_shadow_maps() {
    use lpv_scene::Light;
    let ctx = gpu();
    let settings = RenderSettings { width: 65, height: 65, ..Default::default() };
    let spot = Light::Spot {
        name: "dim spot".into(),
        position: Vec3::new(0.1, 0.4, 0.0),
        direction: Vec3::new(0.3, -1.0, 0.1),
        intensity: Vec3::new(2.0, 1.0, 0.5),
        inner_cone: 0.25,
        outer_cone: 0.6,
        // Its window ends on the floor: the rectangle drawn is the box around its cone.
        range: 0.7,
    };
    let point = Light::Point {
        name: "dim point".into(),
        position: Vec3::new(-0.3, 0.5, 0.2),
        intensity: Vec3::new(0.2, 0.4, 0.3),
        range: f32::INFINITY,
    };
    let mut alone = dark_floor();
    alone.lights.extend([spot.clone(), point.clone()]);
    let mut full = Renderer::new(&ctx, &alone, &settings).unwrap();
    assert!(full.warnings().is_empty(), "{:?}", full.warnings());
    full.render(&ctx, None).unwrap();
    let want = full.read_images(&ctx).unwrap().direct;
    let mut crowded = dark_floor();
    for i in 0..Renderer::MAX_PUNCTUAL_RSMS {
        crowded.lights.push(Light::Spot {
            name: format!("decoy {i}"),
            position: Vec3::new(i as f32 * 0.05 - 0.6, 1.5, 0.0),
            direction: Vec3::Y,
            intensity: Vec3::splat(1000.0),
            inner_cone: 0.2,
            outer_cone: 0.5,
            range: f32::INFINITY,
        });
    }
    crowded.lights.extend([spot, point]);
    let mut r = Renderer::new(&ctx, &crowded, &settings).unwrap();
    // The dummy (six views), the spot and the point light (six) are past the budget.
    assert_eq!(r.warnings().len(), 1);
    assert!(r.warnings()[0].starts_with("3 of the scene's 27 spot and point lights are past the budget of 24 RSMs"));
    assert_eq!(r.rsm_sides().len(), Renderer::MAX_PUNCTUAL_RSMS);
    assert_eq!(r.small_lights().iter().filter(|l| l.is_spot()).count(), 1);
    r.render(&ctx, None).unwrap();
    let (cached, deferred) = r.small_light_split();
    assert!(deferred >= 2 && cached + deferred == 3, "split {cached} cached, {deferred} deferred");
    let got = r.read_images(&ctx).unwrap().direct;
    let most = want.iter().map(|p| p[0]).fold(0.0f32, f32::max);
    assert!(most > 0.0);
    // The lights reach most of the floor.
    let lit = want.iter().filter(|p| p[0] > 1e-3 * most).count();
    assert!(lit > 65 * 65 / 2, "{lit} pixels lit");
    for (i, (g, w)) in got.iter().zip(&want).enumerate() {
        for c in 0..3 {
            assert!((g[c] - w[c]).abs() <= 2e-3 * w[c] + 2e-4 * most, "pixel {i} channel {c}: {} vs {}", g[c], w[c]);
        }
    }
}

#[test]
fn small_lights_cached_in_the_volume_match_the_reference_lookup() {
    use glam::DVec3;
    use lpv::reference::{self, lights::PointLight};
    let ctx = gpu();
    let settings = one_frame(RenderSettings { width: 65, height: 65, ..Default::default() });
    let mut r = Renderer::new(&ctx, &dark_floor(), &settings).unwrap();
    let h = {
        r.render(&ctx, None).unwrap();
        r.placement().cell_size
    };
    // The third, a cell below the volume, has no cell to be cached in: it is drawn deferred
    // (and lights nothing the camera sees: the floor faces away from it, three cells up).
    let below = r.placement().origin.y - h;
    let lights = [
        lpv::CachedLight::new(Vec3::new(0.05, 0.1, -0.02), Vec3::new(2.0, 1.0, 0.5), 1.5 * h),
        lpv::CachedLight::new(Vec3::new(-0.2, 0.06, 0.15), Vec3::new(0.3, 1.0, 0.8), 0.7 * h),
        lpv::CachedLight::new(Vec3::new(0.0, below, 0.0), Vec3::new(1.0, 1.0, 1.0), 1.5 * h),
    ];
    r.set_small_lights(&lights).unwrap();
    r.set_light_cache_cells(2.0).unwrap();
    r.render(&ctx, None).unwrap();
    assert_eq!(r.small_light_split(), (2, 1));
    let img = r.read_images(&ctx).unwrap();
    let grid = r.placement();
    assert!(
        !grid.holds(Vec3::from(lights[2].position)) && lights[..2].iter().all(|l| grid.holds(Vec3::from(l.position)))
    );
    let cpu_lights = lights[..2]
        .iter()
        .map(|l| PointLight {
            position: Vec3::from(l.position).as_dvec3(),
            intensity: Vec3::from(l.intensity).as_dvec3(),
            range: l.range as f64,
        })
        .collect::<Vec<_>>();
    let cpu = reference::lights::inject(&cpu_lights, &grid, None);
    // The default lookup reads the irradiance by axis, which the lights add to as well.
    assert_eq!(settings.lpv.lookup_basis, lpv::LookupBasis::Axes);
    let s = &settings.lpv;
    let rule = s.lookup_rule();
    let shift = reference::lights::read_centroid_cells(rule.offset_cells, rule.in_front);
    let axes = reference::lights::inject_axes(&cpu_lights, &grid, None, shift);
    // The centre pixel sees the floor's origin, facing up.
    let (p, n, albedo) = (DVec3::ZERO, DVec3::Y, DVec3::splat(0.5));
    let want = reference::indirect_radiance_by_axis(&cpu, &axes, &grid, p, n, albedo, rule);
    let got = img.indirect[32 * 65 + 32];
    assert!(want.max_element() > 0.0);
    for c in 0..3 {
        // Half-float volume and fixed-point trilinear weights: 1 %.
        assert!((got[c] as f64 - want[c]).abs() < 1e-2 * want.max_element(), "channel {c}: {} vs {}", got[c], want[c]);
    }
    // Direct light holds none of them.
    assert!(img.direct.iter().all(|p| p.iter().all(|v| *v == 0.0)));
}

#[test]
fn ssao_matches_its_cpu_reference_and_never_brightens() {
    let ctx = gpu();
    let scene = Scene::builtin("cornell").unwrap();
    let (w, h) = (96u32, 54u32);
    let plain = RenderSettings { width: w, height: h, ..Default::default() };
    let mut off = Renderer::new(&ctx, &scene, &plain).unwrap();
    off.render(&ctx, None).unwrap();
    let without = off.read_images(&ctx).unwrap().indirect;
    // Three cells of radius: contacts and corners a few pixels wide at this size.
    let settings = RenderSettings { ssao: true, ssao_radius_cells: 3.0, ..plain };
    let mut r = Renderer::new(&ctx, &scene, &settings).unwrap();
    r.render(&ctx, None).unwrap();
    assert!(r.last_frame_passes().contains(&Renderer::SSAO_PASS));
    let ao = r.read_ambient_occlusion(&ctx).unwrap().expect("SSAO is on");
    let (depth, normals) = r.read_depth_and_normals(&ctx).unwrap();
    let params = r.ssao_params();
    let step = 1.0 / params.directions as f64;
    let (mut exact, mut occluded) = (0, 0);
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) as usize;
            let want = lpv_render::ssao::reference(&depth, &normals, w, h, &params, x, y);
            let got = ao[i] as f64;
            assert!((0.0..=1.0).contains(&got), "pixel {x},{y}: factor {got}");
            // A step landing on a texel boundary may fall on the other texel in f32: one or two
            // directions' worth, rarely.
            assert!((got - want).abs() <= 2.0 * step + 1e-6, "pixel {x},{y}: GPU {got} CPU {want}");
            exact += ((got - want).abs() < 1e-6) as usize;
            occluded += (want < 1.0) as usize;
        }
    }
    let n = (w * h) as usize;
    assert!(exact >= n * 98 / 100, "only {exact} of {n} pixels agree exactly");
    assert!(occluded > n / 20, "only {occluded} of {n} pixels are occluded: the test checks little");
    // The indirect image is the volume's times the factor: never brighter than without.
    let with = r.read_images(&ctx).unwrap().indirect;
    for (i, (a, b)) in with.iter().zip(&without).enumerate() {
        for c in 0..3 {
            assert!(a[c] <= b[c] * (1.0 + 1e-6) + 1e-9, "pixel {i} channel {c}: {} brighter than {}", a[c], b[c]);
            assert!((a[c] - b[c] * ao[i]).abs() <= 1e-6 * b[c].max(1e-3), "pixel {i}: not the volume times the factor");
        }
    }
    // The direct light is untouched.
    assert_eq!(r.read_images(&ctx).unwrap().direct, off.read_images(&ctx).unwrap().direct);
}

#[test]
fn ssao_leaves_an_open_floor_unoccluded() {
    let ctx = gpu();
    let settings = RenderSettings { width: 48, height: 48, ssao: true, ..Default::default() };
    let mut r = Renderer::new(&ctx, &dark_floor(), &settings).unwrap();
    r.render(&ctx, None).unwrap();
    let ao = r.read_ambient_occlusion(&ctx).unwrap().unwrap();
    assert!(
        ao.iter().all(|&a| a == 1.0),
        "a flat floor occludes itself: min {}",
        ao.iter().fold(1.0f32, |m, &a| m.min(a))
    );
}

#[test]
fn ssgi_matches_its_cpu_reference_and_adds_to_the_volume() {
    let ctx = gpu();
    // The point light lights every wall: contacts along every edge gather light.
    let scene = Scene::builtin("cornell-point").unwrap();
    let (w, h) = (320u32, 180u32);
    let plain = RenderSettings { width: w, height: h, ..Default::default() };
    let mut off = Renderer::new(&ctx, &scene, &plain).unwrap();
    off.render(&ctx, None).unwrap();
    assert!(off.read_ssgi(&ctx).unwrap().is_none());
    let without = off.read_images(&ctx).unwrap();
    // Three quarters of a cell: k = 1/4, about four pixels at this size.
    let settings = RenderSettings { ssgi: true, ssgi_radius_cells: 0.75, ..plain };
    let mut r = Renderer::new(&ctx, &scene, &settings).unwrap();
    // An exposure that puts the mean pixel at mid grey, so that final.png shows the SSGI.
    let mean = without.direct.iter().zip(&without.indirect).map(|(d, i)| luminance(*d) + luminance(*i)).sum::<f32>()
        / (w * h) as f32;
    let exposure = 0.18 / mean;
    r.set_exposure(exposure);
    r.render(&ctx, None).unwrap();
    assert!(r.last_frame_passes().contains(&Renderer::SSGI_PASS));
    let gi = r.read_ssgi(&ctx).unwrap().expect("SSGI is on");
    let with = r.read_images(&ctx).unwrap();
    let (depth, normals) = r.read_depth_and_normals(&ctx).unwrap();
    let albedo = r.read_albedo(&ctx).unwrap();
    let frame =
        lpv_render::ssgi::SsgiFrame { w, h, depth: &depth, normal: &normals, albedo: &albedo, direct: &with.direct };
    let params = r.ssgi_params();
    let k = 1.0 - 0.75;
    let brightest = with.direct.iter().flatten().fold(0.0f32, |m, &v| m.max(v)) as f64;
    // One direction's worth: what a ray that hits on one side and misses on the other adds.
    let one = k * brightest / params.directions as f64;
    let brightest_indirect = without.indirect.iter().flatten().fold(0.0f32, |m, &v| m.max(v));
    let (mut exact, mut lit, mut volume_error) = (0, 0, 0.0f64);
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) as usize;
            let want = lpv_render::ssgi::reference(&frame, &params, x, y);
            let got = glam::DVec3::from(gi[i].map(|v| v as f64));
            // A step on a texel boundary may land on the other texel in f32: two directions'
            // worth at most, rarely.
            assert!((got - want).abs().max_element() <= 2.0 * one, "pixel {x},{y}: GPU {got} CPU {want}");
            exact += ((got - want).abs().max_element() <= 1e-3 * want.max_element() + 1e-7) as usize;
            lit += (want.max_element() > 0.0) as usize;
            // Never more than the brightest surface times k (albedo <= 1).
            assert!(got.max_element() <= k * brightest * (1.0 + 1e-5), "pixel {x},{y}: {got}");
            // The volume's own light is the same with SSGI on. The two renders' volumes differ
            // by the order of their float atomics, which the sweep's per-cell decisions can carry
            // to a pixel: that error scales with the volume's largest values (as injection's
            // tolerance does in gpu_vs_cpu.rs), not with the pixel's own. CI measured 9.6e-5 at a
            // pixel of 0.0386, 2e-4 of this image's brightest.
            for ((total, g), old) in with.indirect[i].iter().zip(gi[i]).zip(without.indirect[i]) {
                let volume = total - g;
                let d = (volume - old).abs();
                assert!(d <= 1e-3 * brightest_indirect, "pixel {x},{y}: volume {volume}, without SSGI {old}");
                volume_error += d as f64;
            }
        }
    }
    // Order noise is rare and small: summed over the image it is far below a lost or doubled
    // term of the volume.
    let volume_light: f64 = without.indirect.iter().flatten().map(|&v| v as f64).sum();
    assert!(volume_error <= 1e-4 * volume_light, "SSGI changed the volume's light by {volume_error} of {volume_light}");
    // The GPU composite adds it: final.png is the tone curve of direct + volume + SSGI.
    let (mut worst, mut moved) = (0i32, 0usize);
    for (i, ((d, ind), g)) in with.direct.iter().zip(&with.indirect).zip(&gi).enumerate() {
        let tone = |ind: [f32; 3]| {
            aces_fitted([0, 1, 2].map(|c| (d[c] + ind[c]) * exposure)).map(|v| (srgb(v) * 255.0).round() as i32)
        };
        let want = tone(*ind);
        let volume_only = tone([0, 1, 2].map(|c| ind[c] - g[c]));
        for (got, want) in with.final_rgba8[4 * i..4 * i + 3].iter().zip(want) {
            worst = worst.max((*got as i32 - want).abs());
        }
        // Moved by more than the composite check's tolerance of 1/255: a pixel where a composite
        // that left SSGI out would fail that check.
        moved += want.iter().zip(volume_only).any(|(a, b)| (a - b).abs() >= 2) as usize;
    }
    assert!(worst <= 1, "final.png differs from the tone curve of direct + volume + SSGI by {worst}/255");
    assert!(moved > (w * h) as usize / 200, "SSGI moves only {moved} pixels of final.png: the test checks little");
    let n = (w * h) as usize;
    assert!(exact >= n * 98 / 100, "only {exact} of {n} pixels agree");
    assert!(lit > n / 100, "only {lit} of {n} pixels gather any light: the test checks little");
    assert_eq!(with.direct, without.direct);
}

#[test]
fn ssgi_gathers_nothing_on_an_open_floor_and_nothing_at_a_full_cell() {
    let ctx = gpu();
    let settings = RenderSettings { width: 48, height: 48, ssgi: true, ..Default::default() };
    let mut r = Renderer::new(&ctx, &dark_floor(), &settings).unwrap();
    r.render(&ctx, None).unwrap();
    assert!(r.read_ssgi(&ctx).unwrap().unwrap().iter().all(|c| *c == [0.0; 3]), "a flat floor lit itself");
    // R = h: the volume holds everything the screen would add (k = 0).
    let scene = Scene::builtin("cornell").unwrap();
    let full = RenderSettings { width: 96, height: 54, ssgi: true, ssgi_radius_cells: 1.0, ..Default::default() };
    let mut r = Renderer::new(&ctx, &scene, &full).unwrap();
    r.render(&ctx, None).unwrap();
    assert!(r.read_ssgi(&ctx).unwrap().unwrap().iter().all(|c| *c == [0.0; 3]));
    assert!(matches!(
        Renderer::new(&ctx, &scene, &RenderSettings { ssgi_radius_cells: 0.0, ..full.clone() }),
        Err(lpv_render::RenderError::SsgiRadius(_))
    ));
}

/// A volume's three textures read back as the reference's grid.
fn read_sh_grid(ctx: &GpuContext, n: u32, textures: [&wgpu::Texture; 3]) -> lpv::reference::ShGrid {
    let channels = textures.map(|t| ctx.read_texture_f32(t).unwrap());
    let mut g = lpv::reference::ShGrid::zeros(n);
    for (cell, sh) in g.cells.iter_mut().enumerate() {
        for (ch, channel) in channels.iter().enumerate() {
            for k in 0..4 {
                sh[ch][k] = channel[4 * cell + k] as f64;
            }
        }
    }
    g
}

/// Every cascade's volumes read back: its placement, `A_c` and the ring `D_c`.
fn read_volumes(
    ctx: &GpuContext,
    r: &Renderer,
) -> Vec<(lpv::GridPlacement, lpv::reference::ShGrid, Option<lpv::reference::ShGrid>)> {
    let n = r.settings().lpv.grid_resolution;
    r.cascades()
        .levels()
        .iter()
        .zip(r.placements())
        .map(|(l, g)| {
            (*g, read_sh_grid(ctx, n, l.volume_textures()), l.ring_volume_textures().map(|t| read_sh_grid(ctx, n, t)))
        })
        .collect()
}

fn levels_of(
    v: &[(lpv::GridPlacement, lpv::reference::ShGrid, Option<lpv::reference::ShGrid>)],
) -> Vec<lpv::reference::cascade::Level<'_>> {
    v.iter().map(|(grid, all, ring)| lpv::reference::cascade::Level { grid: *grid, all, ring: ring.as_ref() }).collect()
}

fn glossy_matches_its_cpu_reference_with(cascades: u32) {
    use glam::DVec3;
    use lpv_render::glossy;
    let ctx = gpu();
    let mut scene = Scene::builtin("cornell").unwrap();
    // Every roughness from mirror to diffuse, dielectric and metal.
    let count = scene.materials.len();
    assert!(count >= 3, "{count} materials");
    for (i, m) in scene.materials.iter_mut().enumerate() {
        m.roughness = i as f32 / (count - 1) as f32;
        m.metallic = (i % 2) as f32;
    }
    let (w, h) = (96u32, 54u32);
    let mut settings = RenderSettings { width: w, height: h, glossy: true, ..Default::default() };
    settings.lpv.cascades = cascades;
    let mut r = Renderer::new(&ctx, &scene, &settings).unwrap();
    r.render(&ctx, None).unwrap();
    assert!(r.last_frame_passes().contains(&Renderer::GLOSSY_PASS));
    let img = r.read_images(&ctx).unwrap();
    let spec = img.specular.clone().expect("glossy is on");
    let surfaces = r.read_surfaces(&ctx).unwrap();
    let albedo = r.read_albedo(&ctx).unwrap();
    let materials = r.read_roughness_metallic(&ctx).unwrap();
    let volumes = read_volumes(&ctx, &r);
    let levels = levels_of(&volumes);
    let params = r.glossy_params();
    let table = glossy::environment_brdf_table();
    let wants: Vec<DVec3> = surfaces
        .iter()
        .enumerate()
        .map(|(i, s)| match s {
            None => DVec3::ZERO,
            Some((p, nrm)) => glossy::reference(
                &glossy::GlossySurface {
                    position: p.as_dvec3(),
                    normal: nrm.as_dvec3(),
                    albedo: DVec3::from(albedo[i].map(|v| v as f64)),
                    roughness: materials[i][0] as f64,
                    metallic: materials[i][1] as f64,
                },
                &params,
                &levels,
                &table,
            ),
        })
        .collect();
    let brightest = wants.iter().fold(0.0f64, |m, w| m.max(w.max_element()));
    assert!(brightest > 0.0);
    let mut close = 0;
    for (i, (want, got)) in wants.iter().zip(&spec).enumerate() {
        let got = DVec3::from(got.map(|v| v as f64));
        let err = (got - *want).abs().max_element();
        // The sampler's fixed-point trilinear weights (8 bits on some GPUs): a few per cent of
        // the pixel at worst, and 2e-3 of the brightest where the lobe clamps at zero; lavapipe
        // agrees to 3e-5, so nearly every pixel lies within 0.5 % (a 5 % change of band 1's
        // filter moves a tenth of them by 1.2 %).
        assert!(err <= 0.03 * want.max_element() + 2e-3 * brightest, "pixel {i}: GPU {got} CPU {want}");
        close += (err <= 5e-3 * want.max_element() + 1e-5 * brightest) as usize;
    }
    assert!(close >= spec.len() * 98 / 100, "only {close} of {} pixels within 0.5 %", spec.len());
    // Roughness and metalness reach the G-buffer as the materials give them (half floats).
    let seen: Vec<[f32; 2]> = surfaces.iter().zip(&materials).filter(|(s, _)| s.is_some()).map(|(_, m)| *m).collect();
    for m in &seen {
        let known = scene.materials.iter().any(|k| (k.roughness - m[0]).abs() < 1e-3 && k.metallic == m[1]);
        assert!(known, "G-buffer roughness {} metalness {} is no material's", m[0], m[1]);
    }
    assert!(seen.iter().any(|m| m[1] == 1.0) && seen.iter().any(|m| m[1] == 0.0));
    assert!(seen.iter().any(|m| m[0] < 0.5) && seen.iter().any(|m| m[0] > 0.5));
}

#[test]
fn glossy_matches_its_cpu_reference() {
    glossy_matches_its_cpu_reference_with(1);
}

#[test]
fn glossy_matches_its_cpu_reference_across_cascades() {
    glossy_matches_its_cpu_reference_with(2);
}

/// The metallic-roughness texture reaches the G-buffer when glossy is on (green times the
/// roughness factor, blue times the metalness factor); off, the factors alone (the texture is
/// neither uploaded nor sampled).
#[test]
fn metallic_roughness_textures_reach_the_gbuffer_with_glossy_on() {
    use lpv_scene::{Light, Material, MipLevel, Texture};
    let map = Texture {
        name: "mr".into(),
        srgb: false,
        mips: vec![MipLevel { width: 1, height: 1, rgba8: vec![0, 128, 64, 255] }],
    };
    let material = Material {
        roughness: 0.5,
        metallic: 1.0,
        metallic_roughness_texture: Some(0),
        ..Material::diffuse("floor", Vec3::splat(0.5), false)
    };
    let sun = Light::Directional { name: "sun".into(), direction: Vec3::NEG_Y, irradiance: Vec3::splat(10.0) };
    let scene = floor_scene(floor_quad(false), material, sun, vec![map]);
    let ctx = gpu();
    let centre = |glossy: bool| {
        let settings = RenderSettings { width: 33, height: 33, glossy, ..Default::default() };
        let mut r = Renderer::new(&ctx, &scene, &settings).unwrap();
        r.render(&ctx, None).unwrap();
        r.read_roughness_metallic(&ctx).unwrap()[16 * 33 + 16]
    };
    let [r, m] = centre(true);
    assert!((r - 0.5 * 128.0 / 255.0).abs() < 1e-3 && (m - 64.0 / 255.0).abs() < 1e-3, "roughness {r} metalness {m}");
    assert_eq!(centre(false), [0.5, 1.0]);
}

/// The hardware's 2 x 2 comparison tap of a depth map (clamp to edge, LessEqual): the bilinear
/// blend of the four texels' tests.
fn compare_tap(map: &[f32], size: u32, m: glam::Mat4, x: glam::DVec3) -> f64 {
    let c = m.as_dmat4() * x.extend(1.0);
    let s = c.truncate() / c.w;
    let (u, v) = (s.x * 0.5 + 0.5, 0.5 - s.y * 0.5);
    if !(0.0..=1.0).contains(&u) || !(0.0..=1.0).contains(&v) || s.z > 1.0 {
        return 1.0;
    }
    let n = size as f64;
    let (tx, ty) = (u * n - 0.5, v * n - 0.5);
    let (x0, y0) = (tx.floor(), ty.floor());
    let (fx, fy) = (tx - x0, ty - y0);
    let at = |x: f64, y: f64| {
        let (x, y) = (x.clamp(0.0, n - 1.0) as usize, y.clamp(0.0, n - 1.0) as usize);
        (s.z as f32 <= map[y * size as usize + x]) as u32 as f64
    };
    (1.0 - fy) * ((1.0 - fx) * at(x0, y0) + fx * at(x0 + 1.0, y0))
        + fy * ((1.0 - fx) * at(x0, y0 + 1.0) + fx * at(x0 + 1.0, y0 + 1.0))
}

fn fog_matches_its_cpu_reference_with(cascades: u32) {
    use glam::DVec3;
    use lpv_render::fog;
    let ctx = gpu();
    let scene = Scene::builtin("cornell").unwrap();
    let (w, h) = (96u32, 54u32);
    let mut settings = RenderSettings {
        width: w,
        height: h,
        fog_density: 1.5,
        fog_albedo: [0.9, 0.6, 0.3],
        fog_steps: 16,
        ..Default::default()
    };
    settings.lpv.cascades = cascades;
    let mut r = Renderer::new(&ctx, &scene, &settings).unwrap();
    r.render(&ctx, None).unwrap();
    assert!(r.last_frame_passes().contains(&Renderer::FOG_PASS));
    let img = r.read_images(&ctx).unwrap();
    let fogged = img.fog.clone().expect("fog is on");
    let (depth, _) = r.read_depth_and_normals(&ctx).unwrap();
    let maps = r.read_sun_shadow_maps(&ctx).unwrap();
    let volumes = read_volumes(&ctx, &r);
    let levels = levels_of(&volumes);
    let params = r.fog_params();
    let world_from_clip = params.clip_from_world.as_dmat4().inverse();
    let eye = params.eye.as_dvec3();
    let visibility =
        |i: usize, x: DVec3| compare_tap(&maps[i], settings.shadow_size, params.suns[i].shadow_from_world, x);
    let (mut close, mut lit) = (0, 0);
    let mut brightest = 0.0f64;
    let mut results = Vec::new();
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) as usize;
            let d = depth[i] as f64;
            let ndc = glam::DVec4::new(
                (x as f64 + 0.5) / w as f64 * 2.0 - 1.0,
                1.0 - (y as f64 + 0.5) / h as f64 * 2.0,
                if d < 1.0 { d } else { 0.5 },
                1.0,
            );
            let q = world_from_clip * ndc;
            let to = q.truncate() / q.w - eye;
            let ray = fog::FogRay {
                direction: to.normalize(),
                surface: if d < 1.0 { to.length() } else { f64::INFINITY },
                jitter: {
                    let inner = (0.067_110_56f32 * x as f32 + 0.005_837_15f32 * y as f32).fract();
                    (52.982_918f32 * inner).fract() as f64
                },
            };
            let (want, t) = fog::reference(&ray, &params, &levels, visibility);
            brightest = brightest.max(want.max_element());
            results.push((i, want, t));
        }
    }
    for (i, want, t) in results {
        let got = DVec3::new(fogged[i][0] as f64, fogged[i][1] as f64, fogged[i][2] as f64);
        let err = (got - want).abs().max_element();
        assert!((fogged[i][3] as f64 - t).abs() < 1e-4, "pixel {i}: transmittance {} vs {t}", fogged[i][3]);
        // A sample on a shadow edge may fall on the other texel in f32: a segment's worth.
        assert!(err <= 0.1 * want.max_element() + 0.02 * brightest, "pixel {i}: GPU {got} CPU {want}");
        close += (err <= 2e-3 * want.max_element() + 1e-5 * brightest) as usize;
        lit += (want.max_element() > 1e-3 * brightest) as usize;
    }
    let n = fogged.len();
    assert!(close >= n * 98 / 100, "only {close} of {n} pixels within 0.2 %");
    assert!(lit > n / 4, "only {lit} pixels see fog light");
    // The composite sees the surfaces through the fog.
    assert!(img.direct.iter().zip(&fogged).all(|(d, f)| f[3] > 0.0 && f[3] <= 1.0 && d.iter().all(|v| v.is_finite())));
}

#[test]
fn fog_matches_its_cpu_reference() {
    fog_matches_its_cpu_reference_with(1);
}

#[test]
fn fog_matches_its_cpu_reference_across_cascades() {
    fog_matches_its_cpu_reference_with(2);
}

/// Thin fog scatters in proportion to its density, never more than the light that enters it:
/// the suns' (a E / (4 pi) per unit optical depth, all lit) plus the volume's brightest band 0.
#[test]
fn fog_is_linear_in_thin_fog_and_bounded_by_the_light() {
    let ctx = gpu();
    let scene = Scene::builtin("cornell").unwrap();
    let render = |density: f32| {
        let settings = RenderSettings { width: 48, height: 27, fog_density: density, ..Default::default() };
        let mut r = Renderer::new(&ctx, &scene, &settings).unwrap();
        r.render(&ctx, None).unwrap();
        (r.read_fog(&ctx).unwrap().unwrap(), r.fog_params())
    };
    let (thin, _) = render(1e-3);
    let (twice, _) = render(2e-3);
    let sum = |v: &[[f32; 4]]| v.iter().map(|c| c[0] as f64 + c[1] as f64 + c[2] as f64).sum::<f64>();
    let ratio = sum(&twice) / sum(&thin);
    assert!((ratio - 2.0).abs() < 0.01, "twice the density scatters {ratio} times the light");
    let (dense, p) = render(3.0);
    let sun = p.suns[0].irradiance.max_element() as f64;
    for (i, f) in dense.iter().enumerate() {
        let loss = 1.0 - f[3] as f64;
        // The sun's share at most a E (1 - T) / (4 pi); the volume's at most its band 0 over
        // the same optical depth, bounded here by the sun's own irradiance over pi (a room
        // reflects less than it receives).
        let bound = 0.9 * loss * (sun / (4.0 * std::f64::consts::PI) + sun / std::f64::consts::PI);
        assert!(f[..3].iter().all(|&v| v >= 0.0 && (v as f64) <= bound + 1e-6), "pixel {i}: {f:?} above {bound}");
    }
}

/// A probe 0.5 m above a sunlit floor (4 m square, albedo 0.5, 10 W/m^2 from straight above)
/// sees the floor at its radiance 0.5 / pi 10 in every texel that shows it and nothing above;
/// the GPU's SH is the f64 projection of its cube; the volume at its centre is the f64 lookup;
/// its correction on the floor is the f64 application of both; the indirect image is
/// max(0, volume + the correction).
#[test]
fn probes_capture_the_scene_project_and_apply_as_the_cpu_does() {
    use glam::DVec3;
    use lpv_render::probes::{self, LightProbe, FACE_SIZE};
    let ctx = gpu();
    let sun =
        lpv_scene::Light::Directional { name: "sun".into(), direction: Vec3::NEG_Y, irradiance: Vec3::splat(10.0) };
    let scene =
        floor_scene(floor_quad(false), lpv_scene::Material::diffuse("floor", Vec3::splat(0.5), false), sun, vec![]);
    let probe = LightProbe { position: Vec3::new(0.1, 0.5, -0.1), radius: 1.2 };
    let (w, h) = (48u32, 48u32);
    let plain = RenderSettings { width: w, height: h, ..Default::default() };
    let mut off = Renderer::new(&ctx, &scene, &plain).unwrap();
    off.render(&ctx, None).unwrap();
    let volume = off.read_images(&ctx).unwrap().indirect;
    let settings = RenderSettings { probes: vec![probe], ..plain };
    let mut r = Renderer::new(&ctx, &scene, &settings).unwrap();
    r.render(&ctx, None).unwrap();
    assert!(r.last_frame_passes().contains(&Renderer::PROBE_CAPTURE_PASS));
    assert!(r.last_frame_passes().contains(&Renderer::PROBES_PASS));
    let probes::ProbeCapture { sh, atlas, volume: at_probe } = r.read_probe_capture(&ctx).unwrap();
    let n = FACE_SIZE as usize;
    let radiance = 0.5 / std::f32::consts::PI * 10.0;
    let floor_texels = atlas.iter().filter(|c| c[0] > 0.0).count();
    assert!(floor_texels > n * n * 2, "the probe sees the floor in {floor_texels} texels");
    for c in &atlas {
        assert!(c[0] == 0.0 || (c[0] - radiance).abs() < 1e-3 * radiance, "texel radiance {} not {radiance}", c[0]);
    }
    // The CPU's projection of the GPU's cube, each texel's direction through its face's matrix.
    let faces = r.probe_faces()[0].map(|m| m.as_dmat4().inverse());
    let at = |f: usize, x: u32, y: u32| DVec3::from(atlas[y as usize * 6 * n + f * n + x as usize].map(|v| v as f64));
    let dir = |f: usize, x: u32, y: u32| {
        let ndc = glam::DVec4::new(
            (x as f64 + 0.5) / n as f64 * 2.0 - 1.0,
            1.0 - (y as f64 + 0.5) / n as f64 * 2.0,
            0.5,
            1.0,
        );
        let q = faces[f] * ndc;
        (q.truncate() / q.w - probe.position.as_dvec3()).normalize()
    };
    let want = probes::project(at, dir);
    for (k, (g, c)) in sh[0].iter().zip(&want).enumerate() {
        assert!(
            (g.as_dvec3() - *c).abs().max_element() < 1e-4 * want[0].max_element(),
            "coefficient {k}: GPU {g} CPU {c}"
        );
    }
    // Seen from above the floor receives nothing from the probe's view of itself; a surface
    // facing down at the probe receives about pi L from the floor filling most of its view.
    let down = probes::irradiance(&want, DVec3::NEG_Y).x;
    assert!(
        down > 0.8 * std::f64::consts::PI * radiance as f64 && down < 1.02 * std::f64::consts::PI * radiance as f64,
        "{down}"
    );
    // The application, pixel by pixel, and the combination with the volume.
    let applied = r.read_probes(&ctx).unwrap().unwrap();
    let images = r.read_images(&ctx).unwrap();
    let surfaces = r.read_surfaces(&ctx).unwrap();
    let albedo = r.read_albedo(&ctx).unwrap();
    // The volume at the probe as the f64 trilinear lookup of the read-back volume has it.
    let grids = read_volumes(&ctx, &r);
    let want_volume = lpv::reference::sample_trilinear(&grids[0].1, &grids[0].0, probe.position.as_dvec3());
    for c in 0..3 {
        for k in 0..4 {
            let (g, w) = (at_probe[0][c][k] as f64, want_volume[c][k]);
            assert!((g - w).abs() <= 1e-3 * want_volume[c][0].abs() + 1e-7, "volume SH {c} {k}: GPU {g} CPU {w}");
        }
    }
    let gpu_sh = vec![probes::AppliedProbe {
        probe,
        sh: sh[0].map(|v| v.as_dvec3()),
        volume: at_probe[0].map(|c| c.map(|v| v as f64)),
    }];
    let mut inside = 0;
    for (i, s) in surfaces.iter().enumerate() {
        let Some((p, nrm)) = s else { continue };
        let (l, wt) = probes::apply(p.as_dvec3(), nrm.as_dvec3(), DVec3::from(albedo[i].map(|v| v as f64)), &gpu_sh);
        let got = DVec3::new(applied[i][0] as f64, applied[i][1] as f64, applied[i][2] as f64);
        assert!((got - l).abs().max_element() <= 1e-4 * l.abs().max_element() + 1e-7, "pixel {i}: GPU {got} CPU {l}");
        assert!((applied[i][3] as f64 - wt).abs() < 1e-5, "pixel {i}: weight {} vs {wt}", applied[i][3]);
        for c in 0..3 {
            let want = (volume[i][c] + applied[i][c]).max(0.0);
            assert!((images.indirect[i][c] - want).abs() <= 1e-3 * want.max(1e-3), "pixel {i}: not the blend");
        }
        inside += (wt > 0.0) as usize;
    }
    assert!(inside > (w * h / 4) as usize, "only {inside} pixels within the probe's radius");
    // Captured once: the next frame reuses it.
    r.render(&ctx, None).unwrap();
    assert!(!r.last_frame_passes().contains(&Renderer::PROBE_CAPTURE_PASS));
}

#[test]
fn debug_views_match_their_cpu_reference_for_random_suns() {
    use lpv_render::debug_view::{reference, ReferenceSource};
    use lpv_render::{DebugSelection, DebugView};
    use rand::{Rng, SeedableRng};
    let ctx = gpu();
    let mut scene = Scene::builtin("cornell").unwrap();
    let mut rng = rand::rngs::StdRng::seed_from_u64(14);
    // A wide and a tall image: the source's square is centred both ways.
    for (w, h) in [(120u32, 80u32), (64, 96)] {
        // A random sun above the horizon (through the ceiling's opening or onto the roof).
        let (az, el) = (rng.random_range(0.0..std::f32::consts::TAU), rng.random_range(0.8f32..1.4));
        let d = -Vec3::new(el.cos() * az.cos(), el.sin(), el.cos() * az.sin());
        if let lpv_scene::Light::Directional { direction, .. } = &mut scene.lights[0] {
            *direction = d;
        }
        let settings = RenderSettings {
            width: w,
            height: h,
            lpv: lpv::Settings { cascades: 2, ..Default::default() },
            ..Default::default()
        };
        let mut r = Renderer::new(&ctx, &scene, &settings).unwrap();
        let exposure = rng.random_range(5.0f32..40.0);
        r.set_exposure(exposure);
        r.render(&ctx, None).unwrap();
        let n = settings.lpv.grid_resolution;
        for view in DebugView::ALL
            .into_iter()
            .filter(|v| v.name().starts_with("rsm") || matches!(v, DebugView::Volume | DebugView::GeometryVolume))
        {
            // The outer cascade holds the whole box (the finest, around the eye, may hold no
            // sunlit surface).
            let cascade = if view == DebugView::GeometryVolume { 1 } else { rng.random_range(0..2u32) };
            let slice = rng.random_range(n / 4..3 * n / 4);
            r.set_debug_view(&ctx, DebugSelection { view, cascade, sun: 0, slice }).unwrap();
            r.recomposite(&ctx).unwrap();
            let got = r.read_final(&ctx).unwrap();
            let c = cascade as usize;
            let (rsm, volume, geometry);
            let source = match view {
                DebugView::Volume => {
                    let t = r.cascades().levels()[c].volume_textures();
                    volume = t.map(|t| ctx.read_texture_f32(t).unwrap());
                    ReferenceSource::Volume { n, rgb: [&volume[0], &volume[1], &volume[2]] }
                }
                DebugView::GeometryVolume => {
                    geometry = r.read_geometry_volume(&ctx, c).unwrap().expect("occlusion is on by default");
                    let m = n + 1;
                    let sources = (geometry.0.len() as u32 - 4 * m.pow(3)) / (6 * m.pow(3));
                    ReferenceSource::Geometry { m, sources, cells: &geometry.0, unit: geometry.1 }
                }
                _ => {
                    rsm = r.read_rsm(&ctx, c, 0, view == DebugView::RsmNormal).unwrap();
                    ReferenceSource::Rsm { size: rsm.0, color: &rsm.1, depth: &rsm.2 }
                }
            };
            let want = reference(view, &source, slice, exposure as f64, (w, h));
            let mut worst = 0;
            let mut distinct = std::collections::HashSet::new();
            for (i, px) in want.iter().enumerate() {
                for k in 0..4 {
                    worst = worst.max((got[4 * i + k] as i32 - px[k] as i32).abs());
                }
                if *px != [32, 32, 32, 255] && *px != [0, 0, 0, 255] {
                    distinct.insert(*px);
                }
            }
            // Cornell's flat walls give an RSM few values (one per wall's albedo and normal); its
            // depth and the volumes vary smoothly.
            let least = if matches!(view, DebugView::RsmFlux | DebugView::RsmNormal) { 3 } else { 8 };
            assert!(worst <= 1, "{} {w}x{h} cascade {cascade} slice {slice}: off by {worst}/255", view.name());
            assert!(
                distinct.len() >= least,
                "{}: only {} colours, the view shows nothing",
                view.name(),
                distinct.len()
            );
        }
        // The direct and indirect views add up to the image's linear light (the composite's
        // weights); the image itself is back with the final view.
        let img = r.read_images(&ctx).unwrap();
        let tone = |hdr: [f32; 3]| aces_fitted(hdr.map(|v| v * exposure));
        for (view, pick) in [(DebugView::Direct, 0), (DebugView::Indirect, 1), (DebugView::Final, 2)] {
            r.set_debug_view(&ctx, DebugSelection { view, ..Default::default() }).unwrap();
            r.recomposite(&ctx).unwrap();
            let got = r.read_final(&ctx).unwrap();
            let mut worst = 0i32;
            for (i, (d, ind)) in img.direct.iter().zip(&img.indirect).enumerate() {
                let hdr = [0, 1, 2].map(|k| [d[k], ind[k], d[k] + ind[k]][pick]);
                let want = tone(hdr).map(|v| {
                    let e = if v <= 0.0031308 { 12.92 * v } else { 1.055 * v.powf(1.0 / 2.4) - 0.055 };
                    (e * 255.0).round() as i32
                });
                for k in 0..3 {
                    worst = worst.max((got[4 * i + k] as i32 - want[k]).abs());
                }
            }
            assert!(worst <= 1, "{}: off by {worst}/255", view.name());
        }
    }
    // What a frame cannot show is an error, not a panic.
    let mut r = Renderer::new(&ctx, &scene, &small()).unwrap();
    r.render(&ctx, None).unwrap();
    for bad in [
        DebugSelection { view: DebugView::RsmFlux, sun: 3, ..Default::default() },
        DebugSelection { view: DebugView::Volume, cascade: 5, ..Default::default() },
        DebugSelection { view: DebugView::Volume, slice: 32, ..Default::default() },
        DebugSelection { view: DebugView::GeometryVolume, slice: 33, ..Default::default() },
    ] {
        let e = r.set_debug_view(&ctx, bad).unwrap_err().to_string();
        assert!(e.starts_with("debug view"), "{e}");
    }
    let off = RenderSettings { lpv: lpv::Settings { geometry_volume: false, ..Default::default() }, ..small() };
    let mut r = Renderer::new(&ctx, &scene, &off).unwrap();
    r.render(&ctx, None).unwrap();
    let e =
        r.set_debug_view(&ctx, DebugSelection { view: DebugView::GeometryVolume, ..Default::default() }).unwrap_err();
    assert!(e.to_string().contains("occlusion off"), "{e}");
}

#[test]
fn a_suns_irradiance_set_live_scales_its_direct_and_bounce_light() {
    // Light is linear in the sun's irradiance: a renderer whose sun is turned to a third (and
    // tinted) after it was built renders what a scene built with that sun renders.
    let ctx = gpu();
    let scene = Scene::builtin("cornell").unwrap();
    let (d, e) = scene.lights[0].as_directional().unwrap();
    let dimmer = e * Vec3::new(0.3, 0.35, 0.4);
    let mut built = scene.clone();
    built.lights[0] = lpv_scene::Light::Directional { name: "dim".into(), direction: d, irradiance: dimmer };
    // One frame each: with the temporal jitter the second frame would blend in the first's
    // brighter light (the history follows a change over its window).
    let mut live = Renderer::new(&ctx, &scene, &one_frame(small())).unwrap();
    live.render(&ctx, None).unwrap();
    live.set_sun_irradiance(0, dimmer).unwrap();
    live.render(&ctx, None).unwrap();
    let a = live.read_images(&ctx).unwrap();
    let mut r = Renderer::new(&ctx, &built, &one_frame(small())).unwrap();
    r.render(&ctx, None).unwrap();
    let b = r.read_images(&ctx).unwrap();
    let max_ind = b.indirect.iter().map(|p| luminance(*p)).fold(0.0f32, f32::max);
    assert!(max_ind > 0.0);
    for i in 0..a.direct.len() {
        for c in 0..3 {
            assert!((a.direct[i][c] - b.direct[i][c]).abs() <= 1e-5 + 1e-5 * b.direct[i][c], "direct pixel {i}");
            assert!((a.indirect[i][c] - b.indirect[i][c]).abs() <= 2e-3 * max_ind, "indirect pixel {i}");
        }
    }
    for bad in [Vec3::NAN, Vec3::new(-1.0, 1.0, 1.0), Vec3::INFINITY] {
        assert!(live.set_sun_irradiance(0, bad).is_err());
    }
    assert!(live.set_sun_irradiance(1, dimmer).is_err(), "cornell has one sun");
}
