//! `lpv.lights`, the cached small point lights (N.5.6.1), against the f64 reference
//! (`lpv::reference::lights`) on random lights, in one volume and in cascades.
//!
//! Tolerance: the sum is f32 atomics (1e-5 of the largest coefficient, as injection), and a
//! sample of the rule lying within f32 rounding of a cell face may fall in the neighbouring cell
//! on the GPU: three samples' worth (`SH_C1` times the light's sample weight) per coefficient.

mod common;

use common::{depth_texture, float_texture, gpu};
use glam::{DVec3, Mat4, Vec3};
use lpv::context::GpuContext;
use lpv::reference::lights::{self as reference, PointLight};
use lpv::reference::ShGrid;
use lpv::{CachedLight, CascadeFrame, Cascades, FrameParams, GBufferInputs, GridPlacement, Lpv, Preset, Settings};
use rand::{Rng, SeedableRng};

type Rand = rand::rngs::StdRng;

struct Dummy {
    depth: wgpu::Texture,
    color: wgpu::Texture,
}

impl Dummy {
    fn new(ctx: &GpuContext) -> Self {
        Self {
            depth: depth_texture(ctx, 4, 4, &[1.0; 16]),
            color: float_texture(ctx, "test.zero", 4, 4, wgpu::TextureFormat::Rgba32Float, &[0.0; 64]),
        }
    }
}

fn settings(n: u32, cascades: u32) -> Settings {
    Settings {
        grid_resolution: n,
        iterations: 0,
        injection_resolution: 4,
        dampening: true,
        cascades,
        cascade_blend_cells: 0.5,
        ..Settings::preset(Preset::Paper)
    }
}

/// `count` lights anywhere in `around` and up to a cell beyond it (so that footprints are
/// clipped by the volume's faces), ranges from a tenth of a cell to the largest allowed.
fn random_lights(rng: &mut Rand, around: &GridPlacement, cell: f32, count: usize) -> Vec<PointLight> {
    let (lo, hi) = (around.origin - Vec3::splat(cell), around.max() + Vec3::splat(cell));
    (0..count)
        .map(|_| PointLight {
            position: DVec3::new(
                rng.random_range(lo.x..hi.x) as f64,
                rng.random_range(lo.y..hi.y) as f64,
                rng.random_range(lo.z..hi.z) as f64,
            ),
            intensity: DVec3::new(rng.random_range(0.0..2.0), rng.random_range(0.0..2.0), rng.random_range(0.0..2.0)),
            range: (cell * rng.random_range(0.1..lpv::lights::MAX_RANGE_CELLS)) as f64,
        })
        .map(|l| {
            // The GPU's f32 light, read back as f64, is what the reference injects.
            let g = gpu_light(&l);
            PointLight {
                position: Vec3::from(g.position).as_dvec3(),
                intensity: Vec3::from(g.intensity).as_dvec3(),
                range: g.range as f64,
            }
        })
        .collect()
}

fn gpu_light(l: &PointLight) -> CachedLight {
    CachedLight::new(l.position.as_vec3(), l.intensity.as_vec3(), l.range as f32)
}

fn f32s(bytes: &[u8]) -> Vec<f32> {
    bytemuck::pod_collect_to_vec(bytes)
}

/// `got` (`[channel][cell][4]`) against `want`, within `abs` per coefficient.
fn compare(got: &[f32], want: &ShGrid, abs: f64, what: &str) {
    let cells = want.cells.len();
    assert_eq!(got.len(), 12 * cells);
    let max = want.cells.iter().flat_map(|c| c.iter().flatten()).fold(0.0f64, |a, v| a.max(v.abs()));
    assert!(max > 0.0, "{what}: the reference is all zero, the test checks nothing");
    for (cell, sh) in want.cells.iter().enumerate() {
        for ch in 0..3 {
            for k in 0..4 {
                let (g, w) = (got[(ch * cells + cell) * 4 + k] as f64, sh[ch][k]);
                assert!(
                    (g - w).abs() <= abs + 1e-5 * max,
                    "{what}: cell {cell} channel {ch} coefficient {k}: GPU {g} CPU {w} (largest {max})"
                );
            }
        }
    }
}

/// Three samples' worth of the brightest light's band 1 (see the module's comment).
fn sample_tolerance(lights: &[PointLight], cell: f32) -> f64 {
    let most = lights.iter().map(|l| reference::sample_weight(l, cell as f64).max_element()).fold(0.0, f64::max);
    3.0 * lpv::sh::SH_C1 * most
}

/// The R, G, B textures as `[channel][cell][4]`.
fn read_textures(ctx: &GpuContext, textures: [&wgpu::Texture; 3]) -> Vec<f32> {
    textures.iter().flat_map(|t| ctx.read_texture_f32(t).unwrap()).collect()
}

/// With the sweep, the lights add to its irradiance by axis too (`reference::inject_axes`),
/// and its texture is resolved again after them (no history here: the lights' own resolve
/// writes the SH textures, the sweep's the axes').
#[test]
fn cached_lights_match_cpu_by_axis() {
    let ctx = gpu();
    let mut rng = Rand::seed_from_u64(32);
    let n = 8;
    let grid = GridPlacement { origin: Vec3::new(-1.0, 0.5, -0.25), cell_size: 0.25, resolution: n };
    // The lookup reads 0.7 of a cell in front of a surface, the cells in front of it only: the
    // slots are stored its centroid, 0.745 of a cell, along their normals
    // (reference::lights::rule_axes_shape), into footprints of their own.
    let s = Settings {
        transport: lpv::Transport::Sweep,
        sweep_bins: 2,
        temporal_window: 0,
        lookup_offset_cells: 0.7,
        lookup_in_front: true,
        ..settings(n, 1)
    };
    let mut lpv = Lpv::new(&ctx.device, &s, 4, 4, 4).unwrap();
    let dummy = Dummy::new(&ctx);
    let (dv, cv) = (dummy.depth.create_view(&Default::default()), dummy.color.create_view(&Default::default()));
    let bindings = lpv.bind(&ctx.device, &[], &GBufferInputs { depth: &dv, normal: &cv, albedo: &cv }).unwrap();
    let lights = random_lights(&mut rng, &grid, grid.cell_size, 60);
    let list: Vec<CachedLight> = lights.iter().map(gpu_light).collect();
    lpv.set_cached_lights(&ctx.device, &ctx.queue, &list).unwrap();
    lpv.prepare(&ctx.queue, &bindings, &FrameParams { placement: grid, rsms: &[], world_from_clip: Mat4::IDENTITY })
        .unwrap();
    // Nothing injected: the sweep carries nothing, the sum is the lights'.
    ctx.queue.write_buffer(lpv.injection_buffer(), 0, &vec![0u8; lpv.injection_buffer().size() as usize]);
    let mut enc = ctx.device.create_command_encoder(&Default::default());
    lpv.encode_propagation(&mut enc, None);
    ctx.queue.submit([enc.finish()]);
    ctx.check().expect("no validation errors");
    let sum = f32s(&ctx.read_buffer(lpv.accumulation_buffer()).unwrap());
    let cells = (n as usize).pow(3);
    let tol = sample_tolerance(&lights, grid.cell_size);
    compare(&sum[..12 * cells], &reference::inject(&lights, &grid, None), tol, "SH with the sweep");
    let shift = reference::read_centroid_cells(0.7, true);
    assert!((shift - 0.745).abs() < 1e-12);
    let want = reference::inject_axes(&lights, &grid, None, shift);
    let max = want.cells.iter().flat_map(|c| c.iter().flatten()).fold(0.0f64, |a, v| a.max(v.abs()));
    assert!(max > 0.0, "the lights added nothing by axis: the test checks nothing");
    // A sample's share of a slot is at most its whole weight, as band 1's is SH_C1 of it.
    let tol_axes = tol / lpv::sh::SH_C1;
    let texture = ctx.read_texture_f32(lpv.axis_irradiance_texture()).unwrap();
    for (what, got, abs) in [("sum", &sum[12 * cells..], tol_axes), ("texture", &texture[..], tol_axes + 1e-3 * max)] {
        assert_eq!(got.len(), 24 * cells, "{what}");
        for (cell, slots) in want.cells.iter().enumerate() {
            for (slot, w) in slots.iter().enumerate() {
                for ch in 0..3 {
                    let g = got[(slot * cells + cell) * 4 + ch] as f64;
                    assert!(
                        (g - w[ch]).abs() <= abs + 1e-5 * max,
                        "by axis, {what}: cell {cell} slot {slot} channel {ch}: GPU {g} CPU {} (largest {max})",
                        w[ch]
                    );
                }
            }
        }
    }
}

#[test]
fn cached_lights_match_cpu() {
    let ctx = gpu();
    let mut rng = Rand::seed_from_u64(31);
    let grid = GridPlacement { origin: Vec3::new(-1.0, 0.5, -0.25), cell_size: 0.25, resolution: 8 };
    let mut lpv = Lpv::new(&ctx.device, &settings(8, 1), 4, 4, 4).unwrap();
    let dummy = Dummy::new(&ctx);
    let (dv, cv) = (dummy.depth.create_view(&Default::default()), dummy.color.create_view(&Default::default()));
    let bindings = lpv.bind(&ctx.device, &[], &GBufferInputs { depth: &dv, normal: &cv, albedo: &cv }).unwrap();
    assert!(!lpv.passes().contains(&Lpv::LIGHTS_PASS), "no lights, no pass");
    for (round, count) in [(0, 40), (1, 300), (2, 7)] {
        let lights = random_lights(&mut rng, &grid, grid.cell_size, count);
        let list: Vec<CachedLight> = lights.iter().map(gpu_light).collect();
        lpv.set_cached_lights(&ctx.device, &ctx.queue, &list).unwrap();
        assert_eq!(lpv.cached_light_count(), count as u32);
        assert!(lpv.passes().contains(&Lpv::LIGHTS_PASS));
        lpv.prepare(
            &ctx.queue,
            &bindings,
            &FrameParams { placement: grid, rsms: &[], world_from_clip: Mat4::IDENTITY },
        )
        .unwrap();
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        lpv.encode_propagation(&mut enc, None);
        ctx.queue.submit([enc.finish()]);
        ctx.check().expect("no validation errors");
        let want = reference::inject(&lights, &grid, None);
        let tol = sample_tolerance(&lights, grid.cell_size);
        let what = format!("round {round}, {count} lights");
        compare(&f32s(&ctx.read_buffer(lpv.accumulation_buffer()).unwrap()), &want, tol, &what);
        // The resolve: half precision of the sum.
        let max = want.cells.iter().flat_map(|c| c.iter().flatten()).fold(0.0f64, |a, v| a.max(v.abs()));
        compare(&read_textures(&ctx, lpv.volume_textures()), &want, tol + 1e-3 * max, &format!("{what}, resolved"));
    }
    lpv.set_cached_lights(&ctx.device, &ctx.queue, &[]).unwrap();
    assert_eq!(lpv.cached_light_count(), 0);
    assert!(!lpv.passes().contains(&Lpv::LIGHTS_PASS));
}

#[test]
fn each_cascade_holds_the_lights_its_box_holds_and_its_ring_those_outside_the_finer_one() {
    let ctx = gpu();
    let mut rng = Rand::seed_from_u64(5);
    let n = 8;
    let fine = GridPlacement { origin: Vec3::ZERO, cell_size: 0.25, resolution: n };
    let coarse = GridPlacement { origin: Vec3::splat(-1.0), cell_size: 0.5, resolution: n };
    let mut cascades = Cascades::new(&ctx.device, &settings(n, 2), 4, 4, 4).unwrap();
    let dummy = Dummy::new(&ctx);
    let (dv, cv) = (dummy.depth.create_view(&Default::default()), dummy.color.create_view(&Default::default()));
    let bindings =
        cascades.bind(&ctx.device, &[vec![], vec![]], &GBufferInputs { depth: &dv, normal: &cv, albedo: &cv }).unwrap();
    // Ranges bounded by the finest cascade's cells, positions anywhere in the coarse one.
    let lights = random_lights(&mut rng, &coarse, fine.cell_size, 120);
    let inside = lights.iter().filter(|l| lpv::reference::cascade::holds(&fine, l.position)).count();
    assert!(inside > 5 && inside < 115, "{inside} of 120 lights in the finer box: both kinds are tested");
    let list: Vec<CachedLight> = lights.iter().map(gpu_light).collect();
    cascades.set_cached_lights(&ctx.device, &ctx.queue, &list).unwrap();
    cascades
        .prepare(
            &ctx.queue,
            &bindings,
            &CascadeFrame {
                placements: &[fine, coarse],
                rsms: &[vec![], vec![]],
                world_from_clip: Mat4::IDENTITY,
                debug: false,
            },
        )
        .unwrap();
    let mut enc = ctx.device.create_command_encoder(&Default::default());
    for lpv in cascades.levels() {
        lpv.encode_propagation(&mut enc, None);
    }
    ctx.queue.submit([enc.finish()]);
    ctx.check().expect("no validation errors");
    let tol = sample_tolerance(&lights, fine.cell_size);
    let [l0, l1] = [&cascades.levels()[0], &cascades.levels()[1]];
    let want0 = reference::inject(&lights, &fine, None);
    compare(&f32s(&ctx.read_buffer(l0.accumulation_buffer()).unwrap()), &want0, tol, "finest cascade");
    let want1 = reference::inject(&lights, &coarse, None);
    compare(&f32s(&ctx.read_buffer(l1.accumulation_buffer()).unwrap()), &want1, tol, "coarse cascade");
    let ring = reference::inject(&lights, &coarse, Some(&fine));
    let max = ring.cells.iter().flat_map(|c| c.iter().flatten()).fold(0.0f64, |a, v| a.max(v.abs()));
    let got = read_textures(&ctx, l1.ring_volume_textures().unwrap());
    compare(&got, &ring, tol + 1e-3 * max, "coarse cascade's ring (resolved)");
}

#[test]
fn unusable_lights_and_ranges_past_the_footprint_are_errors() {
    let ctx = gpu();
    let grid = GridPlacement { origin: Vec3::ZERO, cell_size: 0.25, resolution: 8 };
    let mut lpv = Lpv::new(&ctx.device, &settings(8, 1), 4, 4, 4).unwrap();
    let good = CachedLight::new(Vec3::splat(1.0), Vec3::ONE, 0.3);
    for (bad, what) in [
        (CachedLight { range: 0.0, ..good }, "zero range"),
        (CachedLight { range: f32::INFINITY, ..good }, "infinite range"),
        (CachedLight { intensity: [1.0, -1.0, 0.0], ..good }, "negative intensity"),
        (CachedLight { position: [f32::NAN, 0.0, 0.0], ..good }, "NaN position"),
        (CachedLight::spot(Vec3::ONE, Vec3::NEG_Y, Vec3::ONE, 0.2, 0.5, 0.3), "a spot light"),
        (CachedLight { cos_outer: 0.5, cos_inner: 0.9, direction: [0.0, 2.0, 0.0], ..good }, "a spot's axis not unit"),
        (
            CachedLight {
                cos_outer: 0.9,
                cos_inner: 0.5,
                ..CachedLight::spot(Vec3::ONE, Vec3::Y, Vec3::ONE, 0.2, 0.5, 0.3)
            },
            "cones crossed",
        ),
        (CachedLight { cos_inner: 0.3, ..good }, "a point light with one cone"),
    ] {
        let e = lpv.set_cached_lights(&ctx.device, &ctx.queue, &[good, bad]).unwrap_err();
        assert!(matches!(e, lpv::LpvError::CachedLight { index: 1 }), "{what}: {e}");
    }
    let dummy = Dummy::new(&ctx);
    let (dv, cv) = (dummy.depth.create_view(&Default::default()), dummy.color.create_view(&Default::default()));
    let bindings = lpv.bind(&ctx.device, &[], &GBufferInputs { depth: &dv, normal: &cv, albedo: &cv }).unwrap();
    let frame = FrameParams { placement: grid, rsms: &[], world_from_clip: Mat4::IDENTITY };
    lpv.set_cached_lights(&ctx.device, &ctx.queue, &[CachedLight { range: 0.5, ..good }]).unwrap();
    lpv.prepare(&ctx.queue, &bindings, &frame).expect("two cells of range fit");
    lpv.set_cached_lights(&ctx.device, &ctx.queue, &[good, CachedLight { range: 0.51, ..good }]).unwrap();
    let e = lpv.prepare(&ctx.queue, &bindings, &frame).unwrap_err();
    assert!(e.to_string().contains("deferred light"), "{e}");
}
