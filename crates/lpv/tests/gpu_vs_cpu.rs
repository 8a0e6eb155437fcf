//! Every GPU pass against the f64 CPU reference (`lpv::reference`) on random inputs.
//!
//! Tolerances, by storage format:
//! - VPL images (`Rgba32Float`): positions 1e-5 m (f32 depth reconstruction through a 4x4
//!   matrix), normals 1e-5, flux 1e-5 relative.
//! - Injection and accumulation buffers (f32, atomics): 1e-5 of the largest coefficient, the
//!   rounding of a few dozen f32 additions in arbitrary order.
//! - Resolved volume (`Rgba16Float`): 1e-3 relative (11-bit mantissa, 4.9e-4 rounding) plus
//!   1e-5 of the largest coefficient.
//! - Application (`Rgba32Float` output from an `Rgba16Float` volume): compared with the CPU
//!   lookup of the volume as read back, so that only the math and the filtering differ;
//!   hardware trilinear weights are fixed-point (Vulkan guarantees 4 fractional bits), so the
//!   tolerance is 1/16 of the spread of the eight corner values plus 1e-4 relative.

mod common;

use common::{depth_texture, float_texture, gpu};
use glam::{DMat4, DVec3, DVec4, IVec3, Mat4, Vec3};
use lpv::context::GpuContext;
use lpv::reference::{self, ShGrid, Vpl};
use lpv::{FrameParams, GBufferInputs, GridPlacement, Lpv, Preset, RsmFrame, RsmInputs, Settings};
use rand::{Rng, SeedableRng};
use wgpu::TextureFormat;

type Rand = rand::rngs::StdRng;

fn placement() -> GridPlacement {
    GridPlacement { origin: Vec3::splat(-1.0), cell_size: 0.25, resolution: 8 }
}

fn f32s(bytes: &[u8]) -> Vec<f32> {
    bytemuck::pod_collect_to_vec(bytes)
}

/// Placeholder G-buffer for tests that stop before application.
struct Dummy {
    depth: wgpu::Texture,
    color: wgpu::Texture,
}

impl Dummy {
    fn new(ctx: &GpuContext) -> Self {
        Self {
            depth: depth_texture(ctx, 4, 4, &[1.0; 16]),
            color: float_texture(ctx, "test.zero", 4, 4, TextureFormat::Rgba32Float, &[0.0; 64]),
        }
    }
}

fn random_unit(rng: &mut Rand) -> DVec3 {
    loop {
        let v = DVec3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
        let l = v.length();
        if l > 0.1 && l <= 1.0 {
            return v / l;
        }
    }
}

fn near_cell_face(grid: &GridPlacement, p: DVec3) -> bool {
    let g = grid.grid_from_world(p);
    (g - g.round()).abs().min_element() < 2e-3
}

fn downsample_and_inject(rsm: u32, injection: u32, seed: u64, lights: usize) {
    downsample_and_inject_in(rsm, injection, seed, lights, 1);
}

/// [`downsample_and_inject`] in a volume made for RSMs `larger` times the size (and as many
/// times the injection resolution), with an empty RSM of that largest size bound first: an RSM
/// downsampled by its own, smaller chain beside the full-size one.
fn downsample_and_inject_in(rsm: u32, injection: u32, seed: u64, lights: usize, larger: u32) {
    let ctx = gpu();
    let mut rng = Rand::seed_from_u64(seed);
    let grid = placement();
    let light_dir = DVec3::new(-0.3, -1.0, 0.2).normalize();
    let view = DMat4::look_to_rh(-light_dir * 2.5, light_dir, DVec3::Z);
    let proj = DMat4::orthographic_rh(-1.2, 1.2, -1.2, 1.2, 0.1, 5.0);
    let world_from_light_clip = (proj * view).inverse().as_mat4();
    let m64 = world_from_light_clip.as_dmat4();
    let texel = 2.4 / rsm as f64;
    let flux_scale = (texel * texel) as f32;
    // Both shifts, towards a directional light (w = 0).
    let light = (-light_dir).extend(0.0);
    let shift = reference::InjectionShift { normal_cells: 0.5, light_cells: 0.3, light };

    let count = (rsm * rsm) as usize;
    let (mut depth, mut normal, mut flux) = (vec![1.0f32; count], vec![0.0f32; 4 * count], vec![0.0f32; 4 * count]);
    let mut surfels = vec![Vpl::NONE; count];
    for y in 0..rsm {
        for x in 0..rsm {
            let i = (y * rsm + x) as usize;
            if rng.random_bool(0.2) {
                continue; // nothing drawn
            }
            let d: f32 = rng.random_range(0.2..0.8);
            let mut n = random_unit(&mut rng);
            if n.dot(-light_dir) < 0.0 {
                n = -n;
            }
            let n32 = n.as_vec3();
            let density = Vec3::new(rng.random_range(0.0..2.0), rng.random_range(0.0..2.0), rng.random_range(0.0..2.0));
            let ndc = DVec4::new(
                (x as f64 + 0.5) / rsm as f64 * 2.0 - 1.0,
                1.0 - (y as f64 + 0.5) / rsm as f64 * 2.0,
                d as f64,
                1.0,
            );
            let w = m64 * ndc;
            let n64 = n32.as_dvec3().normalize();
            let v = reference::vpl_from_surfel(
                w.truncate() / w.w,
                n64,
                density.as_dvec3() * flux_scale as f64,
                &grid,
                &shift,
            );
            if near_cell_face(&grid, v.position) {
                continue; // f32 and f64 could disagree about the cell
            }
            depth[i] = d;
            normal[4 * i..4 * i + 3].copy_from_slice(&n32.to_array());
            flux[4 * i..4 * i + 3].copy_from_slice(&density.to_array());
            surfels[i] = v;
        }
    }
    // Near-ties for the brightest texel of a block could go either way in f32.
    if rsm != injection {
        for by in 0..rsm / 2 {
            for bx in 0..rsm / 2 {
                let idx = [(0, 0), (1, 0), (0, 1), (1, 1)].map(|(dx, dy)| ((2 * by + dy) * rsm + 2 * bx + dx) as usize);
                for a in 0..4 {
                    for b in a + 1..4 {
                        let (la, lb) = (
                            surfels[idx[a]].flux.dot(reference::LUMINANCE),
                            surfels[idx[b]].flux.dot(reference::LUMINANCE),
                        );
                        if la > 0.0 && lb > 0.0 && (la - lb).abs() < 1e-4 * la.max(lb) {
                            surfels[idx[b]] = Vpl::NONE;
                            flux[4 * idx[b]..4 * idx[b] + 3].fill(0.0);
                        }
                    }
                }
            }
        }
    }

    // Without downsampling the GPU still drops VPLs outside the volume, as a 1x1 merge does.
    let mut levels = if rsm == injection {
        vec![surfels.iter().map(|v| reference::merge_vpls(&[*v], &grid)).collect()]
    } else {
        vec![surfels.clone()]
    };
    let mut size = rsm;
    while size > injection {
        levels.push(reference::downsample(levels.last().unwrap(), size, size, &grid));
        size /= 2;
    }
    let want_vpls = levels.last().unwrap();
    let mut want_grid = reference::inject(want_vpls, &grid);
    for cell in &mut want_grid.cells {
        for ch in cell.iter_mut() {
            for c in ch.iter_mut() {
                *c *= lights as f64;
            }
        }
    }

    let depth_tex = depth_texture(&ctx, rsm, rsm, &depth);
    let normal_tex = float_texture(&ctx, "test.rsm.normal", rsm, rsm, TextureFormat::Rgba32Float, &normal);
    let flux_tex = float_texture(&ctx, "test.rsm.flux", rsm, rsm, TextureFormat::Rgba32Float, &flux);
    let settings = Settings {
        grid_resolution: 8,
        iterations: 0,
        injection_resolution: injection,
        normal_shift_cells: shift.normal_cells as f32,
        light_shift_cells: shift.light_cells as f32,
        ..Settings::preset(Preset::Paper)
    };
    let settings = Settings { injection_resolution: injection * larger, ..settings };
    let lpv = Lpv::new(&ctx.device, &settings, rsm * larger, 4, 4).expect("valid settings");
    let big = rsm * larger;
    let empty_depth = depth_texture(&ctx, big, big, &vec![1.0; (big * big) as usize]);
    let zero = vec![0.0f32; 4 * (big * big) as usize];
    let empty_color = float_texture(&ctx, "test.rsm.empty", big, big, TextureFormat::Rgba32Float, &zero);
    let empty = [empty_depth.create_view(&Default::default()), empty_color.create_view(&Default::default())];
    let dummy = Dummy::new(&ctx);
    let (dv, cv) = (dummy.depth.create_view(&Default::default()), dummy.color.create_view(&Default::default()));
    let views = [&depth_tex, &normal_tex, &flux_tex].map(|t| t.create_view(&Default::default()));
    // The same RSM bound `lights` times stands for that many lights: their VPLs must add up.
    let mut rsm_inputs: Vec<RsmInputs> =
        (0..lights).map(|_| RsmInputs { depth: &views[0], normal: &views[1], flux: &views[2] }).collect();
    if larger > 1 {
        rsm_inputs.insert(0, RsmInputs { depth: &empty[0], normal: &empty[1], flux: &empty[1] });
    }
    let bindings = lpv.bind(&ctx.device, &rsm_inputs, &GBufferInputs { depth: &dv, normal: &cv, albedo: &cv }).unwrap();
    let frames =
        vec![
            RsmFrame { world_from_light_clip, flux_scale, light: light.as_vec4(), irradiance: glam::Vec3::ONE };
            rsm_inputs.len()
        ];
    lpv.prepare(
        &ctx.queue,
        &bindings,
        &FrameParams { placement: grid, rsms: &frames, world_from_clip: Mat4::IDENTITY },
    )
    .expect("valid frame");
    let mut enc = ctx.device.create_command_encoder(&Default::default());
    lpv.encode_injection(&mut enc, &bindings, None);
    ctx.queue.submit([enc.finish()]);
    ctx.check().expect("no validation errors");

    let got = f32s(&ctx.read_buffer(lpv.injection_buffer()).unwrap());
    compare_grid(&got, &want_grid, 1e-5, "injection");
    if larger > 1 {
        // The VPL images read back are the full-size chain's.
        return;
    }
    let [tp, tn, tf] = lpv.debug_vpls();
    let (gp, gn, gf) =
        (ctx.read_texture_f32(tp).unwrap(), ctx.read_texture_f32(tn).unwrap(), ctx.read_texture_f32(tf).unwrap());
    let mut live = 0;
    for (i, v) in want_vpls.iter().enumerate() {
        let at = |t: &[f32]| DVec3::new(t[4 * i] as f64, t[4 * i + 1] as f64, t[4 * i + 2] as f64);
        let (p, n, f) = (at(&gp), at(&gn), at(&gf));
        let ftol = 1e-5 * v.flux.max_element().max(1e-6);
        assert!((f - v.flux).abs().max_element() <= ftol, "VPL {i} flux: GPU {f} CPU {}", v.flux);
        if v.flux.max_element() > 0.0 {
            live += 1;
            assert!((p - v.position).abs().max_element() < 1e-5, "VPL {i} position: GPU {p} CPU {}", v.position);
            assert!((n - v.normal).abs().max_element() < 1e-5, "VPL {i} normal: GPU {n} CPU {}", v.normal);
        }
    }
    assert!(
        live > want_vpls.len() / 4,
        "only {live} of {} VPLs carry flux: the test exercises too little",
        want_vpls.len()
    );
}

#[test]
fn smaller_rsms_downsample_by_their_own_chain_beside_full_size_ones() {
    // A 32^2 RSM downsampled to 16^2 VPLs, and another to 8^2, in a volume made for 64^2 RSMs
    // (32^2 VPLs) with an empty 64^2 one bound first.
    downsample_and_inject_in(32, 16, 7, 1, 2);
    downsample_and_inject_in(16, 8, 8, 2, 4);
}

#[test]
fn rsms_of_sides_the_volume_cannot_downsample_are_errors() {
    let ctx = gpu();
    let settings = Settings { grid_resolution: 8, injection_resolution: 16, ..Settings::preset(Preset::Paper) };
    let lpv = Lpv::new(&ctx.device, &settings, 32, 4, 4).unwrap();
    let dummy = Dummy::new(&ctx);
    let (dv, cv) = (dummy.depth.create_view(&Default::default()), dummy.color.create_view(&Default::default()));
    for side in [64u32, 24, 1] {
        let d = depth_texture(&ctx, side, side, &vec![1.0; (side * side) as usize]);
        let c = float_texture(
            &ctx,
            "test.c",
            side,
            side,
            TextureFormat::Rgba32Float,
            &vec![0.0; 4 * (side * side) as usize],
        );
        let (d, c) = (d.create_view(&Default::default()), c.create_view(&Default::default()));
        let r = RsmInputs { depth: &d, normal: &c, flux: &c };
        let e = lpv.bind(&ctx.device, &[r], &GBufferInputs { depth: &dv, normal: &cv, albedo: &cv }).err();
        assert!(matches!(e, Some(lpv::LpvError::RsmSide { .. })), "side {side}: {e:?}");
    }
}

/// `got` is `[channel][cell][4]` f32; tolerance `rel` of the largest coefficient.
/// unorm16 values, two per u32 (the lower half first, as `pack2x16unorm`), as f64.
fn unorm16s(bytes: &[u8]) -> Vec<f64> {
    bytemuck::pod_collect_to_vec::<u8, u16>(bytes).into_iter().map(|v| v as f64 / 65535.0).collect()
}

fn compare_grid(got: &[f32], want: &ShGrid, rel: f64, what: &str) {
    let cells = want.cells.len();
    // A transport's sum: the SH, then the sweep's irradiance by axis (compare_axes).
    assert!(got.len() == 12 * cells || got.len() == 36 * cells, "{what}: {} floats for {cells} cells", got.len());
    let max = want.cells.iter().flat_map(|c| c.iter().flatten()).fold(0.0f64, |a, v| a.max(v.abs()));
    assert!(max > 0.0, "{what}: the reference is all zero, the test checks nothing");
    for (cell, sh) in want.cells.iter().enumerate() {
        for ch in 0..3 {
            for k in 0..4 {
                let g = got[(ch * cells + cell) * 4 + k] as f64;
                let w = sh[ch][k];
                assert!(
                    (g - w).abs() <= rel * max,
                    "{what}: cell {cell} channel {ch} coefficient {k}: GPU {g} CPU {w} (largest {max})"
                );
            }
        }
    }
}

fn read_volume(ctx: &GpuContext, lpv: &Lpv) -> ShGrid {
    read_channels(ctx, lpv.settings().grid_resolution, lpv.volume_textures())
}

/// The irradiance by axis after the SH in a sweep's sum (`[slot][cell]` rgb(a) f32), or in its
/// texture's six slabs, against `want`, within `rel` of its largest value.
fn compare_axes(got: &[f32], want: &reference::AxisGrid, rel: f64, what: &str) {
    let cells = want.cells.len();
    assert_eq!(got.len(), 24 * cells, "{what}");
    let max = want.cells.iter().flat_map(|c| c.iter().flatten()).fold(0.0f64, |a, v| a.max(v.abs()));
    assert!(max > 0.0, "{what}: the reference is all zero, the test checks nothing");
    for (cell, slots) in want.cells.iter().enumerate() {
        for (s, slot) in slots.iter().enumerate() {
            for ch in 0..3 {
                let g = got[(s * cells + cell) * 4 + ch] as f64;
                assert!(
                    (g - slot[ch]).abs() <= rel * max,
                    "{what}: cell {cell} slot {s} channel {ch}: GPU {g} CPU {} (largest {max})",
                    slot[ch]
                );
            }
        }
    }
}

/// The sum's irradiance by axis (after the SH's `12 n^3` floats).
fn axes_part(sum: &[f32], n: u32) -> &[f32] {
    &sum[12 * (n as usize).pow(3)..]
}

/// The irradiance-by-axis texture as read back (`Lpv::axis_irradiance_texture`).
fn read_axes(ctx: &GpuContext, lpv: &Lpv) -> reference::AxisGrid {
    let n = lpv.settings().grid_resolution;
    let texels = ctx.read_texture_f32(lpv.axis_irradiance_texture()).unwrap();
    let cells = (n as usize).pow(3);
    assert_eq!(texels.len(), 24 * cells);
    let mut g = reference::AxisGrid::zeros(n);
    for (cell, slots) in g.cells.iter_mut().enumerate() {
        for (s, slot) in slots.iter_mut().enumerate() {
            for ch in 0..3 {
                slot[ch] = texels[(s * cells + cell) * 4 + ch] as f64;
            }
        }
    }
    g
}

#[test]
fn downsample_one_level_and_inject_match_cpu() {
    downsample_and_inject(32, 16, 1, 1);
}

#[test]
fn two_lights_add_their_vpls_into_one_volume() {
    downsample_and_inject(32, 16, 4, 2);
}

#[test]
fn downsample_two_levels_and_inject_match_cpu() {
    downsample_and_inject(64, 16, 2, 1);
}

#[test]
fn inject_without_downsampling_matches_cpu() {
    downsample_and_inject(16, 16, 3, 1);
}

/// A smooth random field (linear in the cell position) with 10 % noise: the kind of volume
/// propagation makes, and one where trilinear filtering errors stay small.
fn random_volume(rng: &mut Rand, n: u32) -> ShGrid {
    let mut g = ShGrid::zeros(n);
    let grads: Vec<[f64; 4]> = (0..12).map(|_| [(); 4].map(|_| rng.random_range(-0.5..0.5))).collect();
    for z in 0..n {
        for y in 0..n {
            for x in 0..n {
                let c = IVec3::new(x as i32, y as i32, z as i32);
                let t = c.as_dvec3() / n as f64;
                let i = placement_n(n).cell_index(c);
                for ch in 0..3 {
                    for k in 0..4 {
                        let gr = grads[ch * 4 + k];
                        let base = if k == 0 { 1.5 } else { 0.0 };
                        g.cells[i][ch][k] =
                            base + gr[0] + gr[1] * t.x + gr[2] * t.y + gr[3] * t.z + rng.random_range(-0.1..0.1);
                    }
                }
            }
        }
    }
    g
}

fn placement_n(n: u32) -> GridPlacement {
    GridPlacement { resolution: n, ..placement() }
}

/// The surfaces buffer `lpv.geometry_resolve` wrote, unpacked (unorm16 pairs).
fn read_surfaces(ctx: &GpuContext, lpv: &Lpv, resolution: u32) -> reference::geometry::CellSurfaces {
    let words: Vec<u32> = bytemuck::pod_collect_to_vec(&ctx.read_buffer(lpv.surfaces_buffer()).unwrap());
    read_surfaces_from(&words, resolution)
}

/// The surfaces buffer's words unpacked: per cell and axis `pack2x16unorm(plane, coverage)`.
fn read_surfaces_from(words: &[u32], resolution: u32) -> reference::geometry::CellSurfaces {
    let mut out = reference::geometry::CellSurfaces::empty(resolution);
    for (c, cell) in out.cells.iter_mut().enumerate() {
        for (axis, slot) in cell.iter_mut().enumerate() {
            let w = words[c * 3 + axis];
            *slot = [(w & 0xffff) as f64 / 65535.0, (w >> 16) as f64 / 65535.0];
        }
    }
    out
}

fn upload_grid(ctx: &GpuContext, lpv: &Lpv, g: &ShGrid) {
    upload_grid_to(ctx, lpv.injection_buffer(), g);
}

/// Relative tolerance (of the largest coefficient) of a propagated sum: f32 to 1e-5; with
/// half-precision steps every step's result is rounded to 11 significant bits (relative error
/// at most 2^-11) and a step's error reaches the sum through every later step, so the sum of
/// `iterations` steps is within `iterations * 2^-11` of the largest coefficient.
fn propagation_tolerance(iterations: u32, half: bool) -> f64 {
    if half {
        iterations as f64 * (-11f64).exp2()
    } else {
        1e-5
    }
}

/// Propagates `input` on the GPU in a volume placed at `grid` (through `transmittance` when
/// given) and returns the volume.
#[allow(clippy::too_many_arguments)]
fn propagate_on_gpu(
    ctx: &GpuContext,
    grid: GridPlacement,
    input: &ShGrid,
    iterations: u32,
    propagation: lpv::PropagationScheme,
    occlusion: Option<reference::geometry::Occlusion>,
    half: bool,
    kernel: lpv::PropagationKernel,
) -> Lpv {
    let n = input.resolution;
    let settings = Settings {
        grid_resolution: n,
        iterations,
        injection_resolution: 4,
        propagation,
        geometry_volume: occlusion.is_some(),
        multiple_bounces: occlusion.is_some_and(|o| o.albedo.is_some()),
        half_precision_propagation: half,
        propagation_kernel: kernel,
        ..Settings::preset(Preset::Paper)
    };
    let lpv = Lpv::new(&ctx.device, &settings, 4, 4, 4).expect("valid settings");
    let dummy = Dummy::new(ctx);
    let (dv, cv) = (dummy.depth.create_view(&Default::default()), dummy.color.create_view(&Default::default()));
    let bindings = lpv.bind(&ctx.device, &[], &GBufferInputs { depth: &dv, normal: &cv, albedo: &cv }).unwrap();
    lpv.prepare(&ctx.queue, &bindings, &FrameParams { placement: grid, rsms: &[], world_from_clip: Mat4::IDENTITY })
        .unwrap();
    upload_grid(ctx, &lpv, input);
    if let Some(o) = occlusion {
        let flat: Vec<f32> = o.transmittance.cells.iter().flat_map(|c| c.iter().flatten().map(|&v| v as f32)).collect();
        ctx.queue.write_buffer(lpv.transmittance_buffer(), 0, bytemuck::cast_slice(&flat));
        if let Some(a) = o.albedo {
            let flat: Vec<f32> =
                a.cells.iter().flat_map(|c| c.iter().flat_map(|v| [v.x as f32, v.y as f32, v.z as f32, 0.0])).collect();
            ctx.queue.write_buffer(lpv.face_albedo_buffer(), 0, bytemuck::cast_slice(&flat));
        }
    }
    let mut enc = ctx.device.create_command_encoder(&Default::default());
    lpv.encode_propagation(&mut enc, None);
    ctx.queue.submit([enc.finish()]);
    ctx.check().expect("no validation errors");
    lpv
}

#[test]
fn propagation_matches_cpu() {
    propagation_matches_cpu_with(lpv::PropagationScheme::SixDirection, 7);
}

#[test]
fn five_face_propagation_matches_cpu() {
    propagation_matches_cpu_with(lpv::PropagationScheme::FiveFace, 8);
}

/// Both kernels, f32 and half-precision steps.
const KERNELS: [(lpv::PropagationKernel, bool); 4] = [
    (lpv::PropagationKernel::Gather, false),
    (lpv::PropagationKernel::Gather, true),
    (lpv::PropagationKernel::Tiled, false),
    (lpv::PropagationKernel::Tiled, true),
];

fn propagation_matches_cpu_with(propagation: lpv::PropagationScheme, seed: u64) {
    for (kernel, half) in KERNELS {
        propagation_matches_cpu_at(propagation, seed, half, kernel);
    }
}

fn propagation_matches_cpu_at(
    propagation: lpv::PropagationScheme,
    seed: u64,
    half: bool,
    kernel: lpv::PropagationKernel,
) {
    let ctx = gpu();
    let mut rng = Rand::seed_from_u64(seed);
    let n = 8;
    // Not a multiple of the workgroup tile (8 x 4 x 2): partial workgroups at the borders.
    let n = if kernel == lpv::PropagationKernel::Tiled { 9 } else { n };
    let input = random_volume(&mut rng, n);
    // Odd, so that both ping-pong directions run and the last writes the second buffer.
    let iterations = 5;
    let want = reference::propagate_with(&input, iterations, propagation);
    let lpv = propagate_on_gpu(&ctx, placement_n(n), &input, iterations, propagation, None, half, kernel);

    let tol = propagation_tolerance(iterations, half);
    let what = format!("accumulation, {kernel:?}, half precision {half}");
    compare_grid(&f32s(&ctx.read_buffer(lpv.accumulation_buffer()).unwrap()), &want, tol, &what);
    let vol = read_volume(&ctx, &lpv);
    let max = want.cells.iter().flat_map(|c| c.iter().flatten()).fold(0.0f64, |a, v| a.max(v.abs()));
    for (cell, (g, w)) in vol.cells.iter().zip(&want.cells).enumerate() {
        for ch in 0..3 {
            for k in 0..4 {
                let (g, w) = (g[ch][k], w[ch][k]);
                assert!(
                    (g - w).abs() <= 1e-3 * w.abs() + tol * max,
                    "resolved volume cell {cell} ch {ch} k {k}: GPU {g} CPU {w}"
                );
            }
        }
    }
}

/// The volume stores each cell's intensity over its cross-section (its radiance), which does not
/// scale with the cell size: a floor lit with 10 W/m^2 (albedo 0.5) gives the same texels with
/// 1 cm cells as with 10 m cells, all inside half precision's normal range (6.1e-5 to 65504).
/// Intensity itself scales with h^2: 1e-4 of these values at 1 cm, 100 times them at 10 m.
#[test]
fn resolved_volume_is_the_same_at_1_cm_and_10_m_cells() {
    let ctx = gpu();
    let n = 16;
    let volumes: Vec<ShGrid> = [0.01f32, 10.0]
        .iter()
        .map(|&h| {
            let grid = GridPlacement { origin: Vec3::splat(-0.5 * n as f32 * h), cell_size: h, resolution: n };
            // One VPL per cell of the second layer: the flux of a floor patch of one cell's area.
            let vpls: Vec<Vpl> = (0..n * n)
                .map(|i| Vpl {
                    position: grid.cell_centre(IVec3::new((i % n) as i32, 1, (i / n) as i32)),
                    normal: DVec3::Y,
                    flux: DVec3::splat(0.5 * 10.0 * (h as f64).powi(2)),
                })
                .collect();
            let injected = reference::inject(&vpls, &grid);
            let six = lpv::PropagationScheme::SixDirection;
            let lpv = propagate_on_gpu(&ctx, grid, &injected, 16, six, None, true, lpv::PropagationKernel::Auto);
            read_volume(&ctx, &lpv)
        })
        .collect();
    let max = volumes[0].cells.iter().flat_map(|c| c.iter().flatten()).fold(0.0f64, |a, v| a.max(v.abs()));
    assert!(max > 1.0 && max < 65504.0, "largest coefficient {max}");
    let (mut small, mut normal) = (0, 0);
    for (a, b) in volumes[0].cells.iter().zip(&volumes[1].cells) {
        for (va, vb) in a.iter().flatten().zip(b.iter().flatten()) {
            assert!((va - vb).abs() <= 1e-3 * va.abs() + 1e-6 * max, "1 cm: {va}, 10 m: {vb}");
            if va.abs() > 1e-4 * max {
                normal += 1;
                assert!(va.abs() >= 6.1e-5, "{va} is below half precision's normal range");
            } else if *va != 0.0 {
                small += 1;
            }
        }
    }
    assert!(normal > 4 * small, "{normal} coefficients in range, {small} below 1e-4 of the largest");
}

#[test]
fn application_matches_cpu() {
    application_matches_cpu_with(false, 11, 0.0, false, false, false);
    application_matches_cpu_with(false, 13, 0.5, false, false, false);
}

/// The dampening's factor is a ratio of three lookups, each off by up to the hardware's
/// trilinear weight rounding; where it is below one the tolerance adds 5 % of the radiance.
#[test]
fn damped_application_matches_cpu() {
    application_matches_cpu_with(true, 12, 0.5, false, false, false);
}

/// The lookup over the cells in front of each surface's plane (`Settings::lookup_in_front`),
/// with and without the dampening, against `reference::sample_in_front`.
#[test]
fn in_front_application_matches_cpu() {
    application_matches_cpu_with(false, 14, 0.5, true, false, false);
    application_matches_cpu_with(true, 15, 0.5, true, false, false);
}

/// Whether a lookup at `q` for the surface at `p` with normal `n` has a cell centre within
/// 1e-4 cells of the surface's plane, where f32 and f64 may disagree on which side it lies.
fn near_tie(grid: &GridPlacement, q: DVec3, p: DVec3, n: DVec3) -> bool {
    let i0 =
        (grid.grid_from_world(q).clamp(DVec3::ZERO, DVec3::splat(grid.resolution as f64)) - DVec3::splat(0.5)).floor();
    let gp = grid.grid_from_world(p);
    let top = DVec3::splat(grid.resolution as f64 - 1.0);
    (0..8).any(|c| {
        let o = DVec3::new((c & 1) as f64, ((c >> 1) & 1) as f64, ((c >> 2) & 1) as f64);
        // The cell read, after the clamp to the edge.
        ((i0 + o).clamp(DVec3::ZERO, top) + DVec3::splat(0.5) - gp).dot(n).abs() < 1e-4
    })
}

/// The lookup of the sweep's irradiance by axis (`LookupBasis::Axes`), plain and over the
/// cells in front, with the dampening too, against `reference::indirect_radiance_by_axis`.
#[test]
fn axis_application_matches_cpu() {
    application_matches_cpu_with(false, 16, 0.5, true, true, false);
    application_matches_cpu_with(false, 17, 0.0, false, true, false);
    application_matches_cpu_with(true, 18, 0.5, true, true, false);
}

/// `axes`: the volume is swept (two bins a face side, no jitter) and read by axis.
/// The lookup in front with the cells weighed by the surfaces between the lookup point and them
/// (`Settings::lookup_surfaces`): random planes and coverages uploaded to the surfaces buffer, SH
/// and by axis, against `reference::indirect_radiance_seen` and `_by_axis_seen`.
#[test]
fn application_through_the_cells_surfaces_matches_cpu() {
    application_matches_cpu_with(false, 19, 0.5, true, false, true);
    application_matches_cpu_with(false, 20, 0.5, true, true, true);
}

/// Whether a read at `q` has a surface test within 1e-4 cells of flipping (an end of a tap's
/// segment near a plane, or the crossing near its cell's bounds), where f32 and f64 may disagree.
fn surfaces_near_tie(s: &reference::geometry::CellSurfaces, grid: &GridPlacement, q: DVec3) -> bool {
    let n = grid.resolution as i32;
    let g = grid.grid_from_world(q).clamp(DVec3::ZERO, DVec3::splat(n as f64));
    let i0 = (g - DVec3::splat(0.5)).floor();
    let top = IVec3::splat(n - 1);
    let home = IVec3::new(g.x.floor() as i32, g.y.floor() as i32, g.z.floor() as i32).clamp(IVec3::ZERO, top);
    (0..8).any(|corner| {
        let o = IVec3::new(corner & 1, (corner >> 1) & 1, (corner >> 2) & 1);
        let c = (IVec3::new(i0.x as i32, i0.y as i32, i0.z as i32) + o).clamp(IVec3::ZERO, top);
        let to = c.as_dvec3() + DVec3::splat(0.5);
        (0..8).any(|pick| {
            let k = IVec3::new(
                if pick & 1 == 0 { home.x } else { c.x },
                if pick & 2 == 0 { home.y } else { c.y },
                if pick & 4 == 0 { home.z } else { c.z },
            );
            let lo = k.as_dvec3();
            s.at(k).iter().enumerate().any(|(axis, &[offset, coverage])| {
                if coverage <= 0.0 {
                    return false;
                }
                let x = lo[axis] + offset;
                let (a, b) = (g[axis] - x, to[axis] - x);
                if a.abs() < 1e-4 || b.abs() < 1e-4 {
                    return true;
                }
                if a * b > 0.0 {
                    return false;
                }
                let hit = g + (to - g) * ((x - g[axis]) / (to[axis] - g[axis]));
                (0..3)
                    .filter(|&b| b != axis)
                    .any(|b| (hit[b] - lo[b]).abs() < 1e-4 || (hit[b] - lo[b] - 1.0).abs() < 1e-4)
            })
        })
    })
}

/// `surfaces`: with the geometry volume and `Settings::lookup_surfaces`, random surfaces in the
/// cells uploaded (the geometry passes are not run: their own test is
/// `geometry_volume_and_transmittance_match_cpu`).
fn application_matches_cpu_with(
    dampening: bool,
    seed: u64,
    lookup_offset: f32,
    in_front: bool,
    axes: bool,
    surfaces: bool,
) {
    let ctx = gpu();
    let mut rng = Rand::seed_from_u64(seed);
    let n = 8;
    let grid = placement_n(n);
    let (w, h) = (48u32, 32u32);
    let eye = DVec3::new(0.4, 0.6, 4.0);
    let view = DMat4::look_at_rh(eye, DVec3::ZERO, DVec3::Y);
    let proj = DMat4::perspective_rh(30f64.to_radians(), w as f64 / h as f64, 0.5, 20.0);
    let clip_from_world = (proj * view).as_mat4();
    let world_from_clip = clip_from_world.inverse();
    let inv64 = world_from_clip.as_dmat4();

    let count = (w * h) as usize;
    let (mut depth, mut normal, mut albedo) = (vec![1.0f32; count], vec![0.0f32; 4 * count], vec![0.0f32; 4 * count]);
    let inner = (DVec3::splat(-0.95), DVec3::splat(0.95));
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) as usize;
            let ndc = |z: f64| {
                DVec4::new((x as f64 + 0.5) / w as f64 * 2.0 - 1.0, 1.0 - (y as f64 + 0.5) / h as f64 * 2.0, z, 1.0)
            };
            let far = inv64 * ndc(1.0);
            let dir = (far.truncate() / far.w - eye).normalize();
            // Slab test against the inner box.
            let t0 = (inner.0 - eye) / dir;
            let t1 = (inner.1 - eye) / dir;
            let (tmin, tmax) = (t0.min(t1).max_element(), t0.max(t1).min_element());
            if tmin >= tmax || rng.random_bool(0.1) {
                continue; // sky
            }
            let p = eye + dir * rng.random_range(tmin..tmax);
            let c = clip_from_world.as_dmat4() * p.extend(1.0);
            depth[i] = (c.z / c.w) as f32;
            // With the lookup in front, half the surfaces axis-aligned: where one whole layer of
            // cells is behind them, the GPU reads one sample at the other layer.
            let nrm = if in_front && rng.random_bool(0.5) {
                let a = DVec3::AXES[rng.random_range(0..3)];
                if rng.random_bool(0.5) {
                    a
                } else {
                    -a
                }
            } else {
                random_unit(&mut rng)
            };
            normal[4 * i..4 * i + 3].copy_from_slice(&nrm.as_vec3().to_array());
            albedo[4 * i..4 * i + 3].copy_from_slice(&[
                rng.random_range(0.0..1.0),
                rng.random_range(0.0..1.0),
                rng.random_range(0.0..1.0),
            ]);
        }
    }
    let depth_tex = depth_texture(&ctx, w, h, &depth);
    let normal_tex = float_texture(&ctx, "test.gbuffer.normal", w, h, TextureFormat::Rgba32Float, &normal);
    let albedo_tex = float_texture(&ctx, "test.gbuffer.albedo", w, h, TextureFormat::Rgba32Float, &albedo);

    let settings = Settings {
        grid_resolution: n,
        iterations: 0,
        injection_resolution: 4,
        dampening,
        lookup_offset_cells: lookup_offset,
        lookup_in_front: in_front,
        geometry_volume: surfaces,
        lookup_surfaces: surfaces,
        ..Settings::preset(Preset::Paper)
    };
    let settings = if axes {
        Settings {
            transport: lpv::Transport::Sweep,
            sweep_bins: 2,
            temporal_window: 0,
            lookup_basis: lpv::LookupBasis::Axes,
            ..settings
        }
    } else {
        settings
    };
    let lpv = Lpv::new(&ctx.device, &settings, 4, w, h).expect("valid settings");
    let gviews = [&depth_tex, &normal_tex, &albedo_tex].map(|t| t.create_view(&Default::default()));
    let bindings = lpv
        .bind(&ctx.device, &[], &GBufferInputs { depth: &gviews[0], normal: &gviews[1], albedo: &gviews[2] })
        .unwrap();
    lpv.prepare(&ctx.queue, &bindings, &FrameParams { placement: grid, rsms: &[], world_from_clip }).unwrap();
    upload_grid(&ctx, &lpv, &random_volume(&mut rng, n));
    // Random planes in half of the cells' axes, a fifth of them opaque.
    let cells = surfaces.then(|| {
        let words: Vec<u32> = (0..n.pow(3) * 3)
            .map(|_| {
                if !rng.random_bool(0.5) {
                    return 0;
                }
                let coverage = if rng.random_bool(0.2) { 65535 } else { rng.random_range(1..65535u32) };
                rng.random_range(0..65536u32) | coverage << 16
            })
            .collect();
        ctx.queue.write_buffer(lpv.surfaces_buffer(), 0, bytemuck::cast_slice(&words));
        read_surfaces_from(&words, n)
    });
    let mut enc = ctx.device.create_command_encoder(&Default::default());
    lpv.encode_propagation(&mut enc, None);
    lpv.encode_apply(&mut enc, &bindings, None);
    ctx.queue.submit([enc.finish()]);
    ctx.check().expect("no validation errors");

    let vol = read_volume(&ctx, &lpv);
    let by_axis = axes.then(|| read_axes(&ctx, &lpv));
    let got = ctx.read_texture_f32(lpv.indirect_texture()).unwrap();
    let (mut lit, mut damped, mut ties, mut hidden) = (0, 0, 0, 0);
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) as usize;
            let g = DVec3::new(got[4 * i] as f64, got[4 * i + 1] as f64, got[4 * i + 2] as f64);
            if depth[i] >= 1.0 {
                assert_eq!(g, DVec3::ZERO, "sky pixel ({x}, {y}) got {g}");
                continue;
            }
            let ndc = DVec4::new(
                (x as f64 + 0.5) / w as f64 * 2.0 - 1.0,
                1.0 - (y as f64 + 0.5) / h as f64 * 2.0,
                depth[i] as f64,
                1.0,
            );
            let wp = inv64 * ndc;
            let nrm = DVec3::new(normal[4 * i] as f64, normal[4 * i + 1] as f64, normal[4 * i + 2] as f64).normalize();
            let surface = wp.truncate() / wp.w;
            let p = reference::lookup_point(surface, nrm, grid.cell_size as f64, lookup_offset as f64);
            let alb = DVec3::new(albedo[4 * i] as f64, albedo[4 * i + 1] as f64, albedo[4 * i + 2] as f64);
            if in_front && near_tie(&grid, p, surface, nrm) {
                ties += 1;
                continue;
            }
            if cells.as_ref().is_some_and(|c| surfaces_near_tie(c, &grid, p)) {
                ties += 1;
                continue;
            }
            let rule = settings.lookup_rule();
            // The reference's lookup, through `surfaces` or not.
            let cpu = |surfaces: Option<&reference::geometry::CellSurfaces>| match &by_axis {
                None => reference::indirect_radiance_seen(&vol, &grid, surface, nrm, alb, rule, surfaces),
                Some(a) => reference::indirect_radiance_by_axis_seen(&vol, a, &grid, surface, nrm, alb, rule, surfaces),
            };
            let want = cpu(cells.as_ref());
            let spread = match &by_axis {
                None => corner_spread(&vol, &grid, p, nrm, alb),
                Some(a) => axes_corner_spread(a, &grid, p, nrm, alb),
            };
            if cells.is_some() {
                hidden += ((cpu(None) - want).abs().max_element() > 1e-3 * want.abs().max_element()) as usize;
            }
            let factor = if dampening { reference::dampening_factor(&vol, &grid, p, nrm) } else { 1.0 };
            let mut tol = spread / 16.0 + want.abs() * 1e-4 + DVec3::splat(1e-6);
            if factor < 1.0 {
                damped += 1;
                tol += 0.05 * want.abs() / factor.max(1e-3);
            }
            assert!((g - want).abs().cmple(tol).all(), "pixel ({x}, {y}) at {p}: GPU {g} CPU {want} tolerance {tol}");
            if want.max_element() > 0.0 {
                lit += 1;
            }
        }
    }
    assert!(lit > count / 4, "only {lit} lit pixels: the test checks too little");
    assert!(ties < 4 + 4 * surfaces as usize, "{ties} pixels within 1e-4 cells of a tie");
    if surfaces {
        assert!(hidden > lit / 4, "only {hidden} of {lit} pixels read through a surface: the test checks too little");
    }
    if dampening {
        assert!(damped > lit / 10, "only {damped} of {lit} pixels damped: the test checks too little");
    }
}

#[test]
fn settings_out_of_range_are_errors() {
    let ctx = gpu();
    let bad = [
        Settings { grid_resolution: 0, ..Default::default() },
        Settings { grid_resolution: 100000, ..Default::default() },
        Settings { iterations: 1 << 20, ..Default::default() },
        Settings { injection_resolution: 0, ..Default::default() },
        Settings { injection_resolution: 96, ..Default::default() },
        Settings { normal_shift_cells: f32::NAN, ..Default::default() },
        Settings { light_shift_cells: f32::INFINITY, ..Default::default() },
        Settings { sweep_bins: 3, ..Default::default() },
        Settings { sweep_bins: 8, ..Default::default() },
        Settings { lookup_offset_cells: -0.5, ..Default::default() },
        Settings { lookup_offset_cells: f32::NAN, ..Default::default() },
        Settings { multiple_bounces: true, ..Default::default() },
    ];
    for s in bad {
        assert!(Lpv::new(&ctx.device, &s, 256, 64, 64).is_err(), "{s:?} was accepted");
    }
    assert!(Lpv::new(&ctx.device, &Settings::default(), 256, 0, 64).is_err());
    ctx.check().expect("rejected settings create no GPU objects");
}

/// Random surfels in two depth buffers (an orthographic RSM and a perspective G-buffer), each
/// with `(depth, normal)` per texel, read `downsample` texels at a time (the surfel of a block is
/// its centre texel's); blocks whose surfel lies within 1e-3 cells of a geometry or light cell
/// boundary are left empty (f32 and f64 could disagree about the cell).
struct SurfelImage {
    size: (u32, u32),
    world_from_clip: Mat4,
    depth: Vec<f32>,
    normal: Vec<f32>,
    /// The G-buffer's albedo, or an RSM's flux: albedo times `irradiance`, black where unlit.
    albedo: Vec<f32>,
    surfels: Vec<reference::geometry::Surfel>,
}

/// `irradiance`: `Some` for an RSM (a fifth of its texels unlit), `None` for a G-buffer.
fn surfel_image(
    rng: &mut Rand,
    grid: &GridPlacement,
    size: (u32, u32),
    downsample: u32,
    clip_from_world: DMat4,
    irradiance: Option<DVec3>,
) -> SurfelImage {
    let world_from_clip = clip_from_world.inverse().as_mat4();
    let m64 = world_from_clip.as_dmat4();
    let count = (size.0 * size.1) as usize;
    let (mut depth, mut normal, mut surfels) = (vec![1.0f32; count], vec![0.0f32; 4 * count], Vec::new());
    let mut albedo = vec![0.0f32; 4 * count];
    let mut known_albedo = vec![None; count];
    let (lo, hi) = (grid.origin.as_dvec3() - 0.3, grid.max().as_dvec3() + 0.3);
    // Every texel drawn (the ones off a block's centre must be ignored), then one surfel per block.
    for y in 0..size.1 {
        for x in 0..size.0 {
            let i = (y * size.0 + x) as usize;
            let ndc = |z: f64| {
                DVec4::new(
                    (x as f64 + 0.5) / size.0 as f64 * 2.0 - 1.0,
                    1.0 - (y as f64 + 0.5) / size.1 as f64 * 2.0,
                    z,
                    1.0,
                )
            };
            let (a, b) = (m64 * ndc(0.0), m64 * ndc(0.999));
            let (a, b) = (a.truncate() / a.w, b.truncate() / b.w);
            // A random point on the pixel's ray inside the geometry volume (slab test).
            let dir = b - a;
            let (t0, t1) = ((lo - a) / dir, (hi - a) / dir);
            let (tmin, tmax) = (t0.min(t1).max_element().max(0.0), t0.max(t1).min_element().min(1.0));
            if tmin >= tmax || rng.random_bool(0.15) {
                continue;
            }
            let p = a + dir * rng.random_range(tmin..tmax);
            let c = clip_from_world * p.extend(1.0);
            let n = random_unit(rng).as_vec3();
            let rho = Vec3::new(rng.random_range(0.0..1.0), rng.random_range(0.0..1.0), rng.random_range(0.0..1.0));
            let (texel, known) = match irradiance {
                None => (rho, Some(rho.as_dvec3())),
                Some(_) if rng.random_bool(0.2) => (Vec3::ZERO, None),
                Some(e) => {
                    let t = rho * e.as_vec3();
                    (t, Some(t.as_dvec3() / e))
                }
            };
            depth[i] = (c.z / c.w) as f32;
            normal[4 * i..4 * i + 3].copy_from_slice(&n.to_array());
            albedo[4 * i..4 * i + 3].copy_from_slice(&texel.to_array());
            known_albedo[i] = known;
        }
    }
    let blocks = reference::geometry::surfel_grid(size, downsample);
    for by in 0..blocks.1 {
        for bx in 0..blocks.0 {
            let (xy, extent) = reference::geometry::surfel_block((bx, by), size, downsample);
            let i = (xy.1 * size.0 + xy.0) as usize;
            let n = DVec3::new(normal[4 * i] as f64, normal[4 * i + 1] as f64, normal[4 * i + 2] as f64);
            let d = depth[i] as f64;
            let cell = grid.cell_size as f64;
            let Some(s) = reference::geometry::surfel_from_block(&m64, xy, extent, size, d, n, known_albedo[i], cell)
            else {
                continue;
            };
            // Near a geometry cell's boundary, or a light cell's (the surface sums').
            let g = grid.grid_from_world(s.position) + DVec3::splat(0.5);
            let l = g - DVec3::splat(0.5);
            if (g - g.round()).abs().min_element() < 1e-3 || (l - l.round()).abs().min_element() < 1e-3 {
                depth[i] = 1.0;
                continue;
            }
            surfels.push(s);
        }
    }
    SurfelImage { size, world_from_clip, depth, normal, albedo, surfels }
}

/// A random RSM (one surfel per texel) and camera G-buffer (`downsample` texels per surfel
/// along each axis), bound to an `Lpv` with the geometry volume on.
struct GeometryScene {
    ctx: GpuContext,
    lpv: Lpv,
    bindings: lpv::LpvBindings,
    grid: GridPlacement,
    /// The RSM's surfels, then the camera's.
    surfels: [Vec<reference::geometry::Surfel>; 2],
    /// The RSM's texels, then the camera's.
    texels: [u64; 2],
    _textures: Vec<wgpu::Texture>,
}

/// `sweep_bins`: with the sweep transport (and so without multiple bounces, which alone fill the
/// albedo volume), its bins' transmittance is resolved too.
fn geometry_scene(
    seed: u64,
    camera: (u32, u32),
    downsample: u32,
    model: lpv::OcclusionModel,
    sweep_bins: Option<u32>,
) -> GeometryScene {
    let ctx = gpu();
    let mut rng = Rand::seed_from_u64(seed);
    let grid = placement();
    let light_dir = DVec3::new(-0.3, -1.0, 0.2).normalize();
    let rsm_clip = DMat4::orthographic_rh(-1.5, 1.5, -1.5, 1.5, 0.1, 6.0)
        * DMat4::look_to_rh(-light_dir * 3.0, light_dir, DVec3::Z);
    let eye = DVec3::new(0.4, 0.6, 3.0);
    let (w, h) = camera;
    let cam_clip = DMat4::perspective_rh(50f64.to_radians(), w as f64 / h as f64, 0.3, 20.0)
        * DMat4::look_at_rh(eye, DVec3::ZERO, DVec3::Y);
    let irradiance = DVec3::new(2.0, 4.0, 5.0);
    let rsm = surfel_image(&mut rng, &grid, (32, 32), 1, rsm_clip, Some(irradiance));
    let cam = surfel_image(&mut rng, &grid, (w, h), downsample, cam_clip, None);

    let settings = Settings {
        grid_resolution: grid.resolution,
        iterations: 0,
        injection_resolution: 16,
        geometry_volume: true,
        // The surfaces in the cells are summed for the lookup through them only.
        lookup_in_front: true,
        lookup_surfaces: true,
        // The albedo volume is filled for multiple bounces only.
        multiple_bounces: sweep_bins.is_none(),
        transport: if sweep_bins.is_some() { lpv::Transport::Sweep } else { lpv::Transport::Propagation },
        sweep_bins: sweep_bins.unwrap_or(2),
        geometry_camera_downsample: downsample,
        occlusion_model: model,
        ..Settings::preset(Preset::Paper)
    };
    let lpv = Lpv::new(&ctx.device, &settings, 32, w, h).expect("valid settings");
    let tex = |img: &SurfelImage| {
        let (w, h) = img.size;
        [
            depth_texture(&ctx, w, h, &img.depth),
            float_texture(&ctx, "test.normal", w, h, TextureFormat::Rgba32Float, &img.normal),
            float_texture(&ctx, "test.albedo", w, h, TextureFormat::Rgba32Float, &img.albedo),
        ]
    };
    let textures: Vec<wgpu::Texture> = tex(&rsm).into_iter().chain(tex(&cam)).collect();
    let v: Vec<wgpu::TextureView> = textures.iter().map(|t| t.create_view(&Default::default())).collect();
    let bindings = lpv
        .bind(
            &ctx.device,
            &[RsmInputs { depth: &v[0], normal: &v[1], flux: &v[2] }],
            &GBufferInputs { depth: &v[3], normal: &v[4], albedo: &v[5] },
        )
        .unwrap();
    let frames = [RsmFrame {
        world_from_light_clip: rsm.world_from_clip,
        flux_scale: 1.0,
        light: glam::Vec4::Y,
        irradiance: irradiance.as_vec3(),
    }];
    lpv.prepare(
        &ctx.queue,
        &bindings,
        &FrameParams { placement: grid, rsms: &frames, world_from_clip: cam.world_from_clip },
    )
    .unwrap();
    let texels = [32 * 32, w as u64 * h as u64];
    GeometryScene { ctx, lpv, bindings, grid, surfels: [rsm.surfels, cam.surfels], texels, _textures: textures }
}

impl GeometryScene {
    /// `lpv.geometry_inject` and `lpv.geometry_resolve`, then the geometry volume's raw i32s.
    fn run(&self) -> Vec<i32> {
        let mut enc = self.ctx.device.create_command_encoder(&Default::default());
        self.lpv.encode_geometry(&mut enc, &self.bindings, None);
        self.ctx.queue.submit([enc.finish()]);
        self.ctx.check().expect("no validation errors");
        let volume = self.bindings.geometry_volume().expect("geometry volume on");
        bytemuck::pod_collect_to_vec(&self.ctx.read_buffer(volume).unwrap())
    }
}

/// The fixed-point volume against the exact f64 sums. Tolerance: the quantisation, half a unit
/// per atomic add (one per run of a thread's surfels in one cell, so at most one per surfel),
/// plus the f32 arithmetic of each surfel's area and SH projection as before fixed point,
/// 1e-4 relative and 1e-5 of the largest coefficient.
fn geometry_volume_matches_cpu_with(seed: u64, camera: (u32, u32), downsample: u32, model: lpv::OcclusionModel) {
    let scene = geometry_scene(seed, camera, downsample, model, None);
    let (ctx, grid) = (&scene.ctx, scene.grid);
    let want = reference::geometry::inject_geometry(&scene.surfels, &grid, model);
    let got = scene.run();
    let unit = scene.bindings.geometry_volume_unit().expect("geometry volume on");
    assert_eq!(unit, reference::geometry::fixed_point_unit(&scene.texels));
    let cells = (grid.resolution as usize + 1).pow(3);
    // Surfels per source and cell: the most atomic adds, each rounded by at most half a unit.
    let mut adds = vec![vec![0u32; cells]; 2];
    for (s, surfels) in scene.surfels.iter().enumerate() {
        for surfel in surfels {
            let k = reference::geometry::geometry_cell_of(&grid, surfel.position);
            if let Some(i) = want.index(k) {
                adds[s][i] += 1;
            }
        }
    }
    // The two sources' blocking, then the albedo volume, (sum albedo A, sum A) per cell, then
    // the two sources' surface sums per light cell.
    let light_cells = (grid.resolution as usize).pow(3);
    assert_eq!(got.len(), 2 * cells * 6 + cells * 4 + 2 * light_cells * 6);
    let max_a = want.albedo.iter().flatten().fold(0.0f64, |a, v| a.max(v.abs()));
    for (c, w) in want.albedo.iter().enumerate() {
        let quantisation = 0.5 * (adds[0][c] + adds[1][c]) as f64 * unit;
        for k in 0..4 {
            let g = got[2 * cells * 6 + c * 4 + k] as f64 * unit;
            assert!(
                (g - w[k]).abs() <= 1e-4 * w[k].abs() + 1e-5 * max_a + quantisation,
                "albedo cell {c} {k}: GPU {g} CPU {} ({} adds of unit {unit})",
                w[k],
                adds[0][c] + adds[1][c]
            );
        }
    }
    let max = want.sources.iter().flatten().flatten().fold(0.0f64, |a, v| a.max(v.abs()));
    let occupied = want.sources.iter().flatten().filter(|c| c[0] > 0.0).count();
    assert!(occupied > cells / 4, "only {occupied} of {} geometry cells hold surfels", 2 * cells);
    let mut read = want.clone();
    for (s, src) in want.sources.iter().enumerate() {
        for (c, sh) in src.iter().enumerate() {
            let quantisation = 0.5 * adds[s][c] as f64 * unit;
            for k in 0..6 {
                let g = got[(s * cells + c) * 6 + k] as f64 * unit;
                read.sources[s][c][k] = g;
                assert!(
                    (g - sh[k]).abs() <= 1e-4 * sh[k].abs() + 1e-5 * max + quantisation,
                    "geometry source {s} cell {c} coefficient {k}: GPU {g} CPU {} ({} adds of unit {unit})",
                    sh[k],
                    adds[s][c]
                );
            }
        }
    }
    for (c, a) in read.albedo.iter_mut().enumerate() {
        for (k, v) in a.iter_mut().enumerate() {
            *v = got[2 * cells * 6 + c * 4 + k] as f64 * unit;
        }
    }

    // The surface sums, per source, light cell and axis (W_a, M_a), and their resolve from the
    // sums as read back.
    let want_s = reference::geometry::cell_surface_sums(&scene.surfels, &grid);
    let mut light_adds = vec![vec![0u32; light_cells]; 2];
    for (s, surfels) in scene.surfels.iter().enumerate() {
        for surfel in surfels {
            let c = grid.grid_from_world(surfel.position).floor();
            if c.min_element() >= 0.0 && c.max_element() < grid.resolution as f64 {
                let n = grid.resolution as usize;
                light_adds[s][c.x as usize + n * (c.y as usize + n * c.z as usize)] += 1;
            }
        }
    }
    let base = 2 * cells * 6 + cells * 4;
    let max_s = want_s.iter().flatten().flatten().flatten().fold(0.0f64, |a, v| a.max(v.abs()));
    let mut read_s = want_s.clone();
    let mut faced = 0;
    for (s, src) in want_s.iter().enumerate() {
        for (c, axes) in src.iter().enumerate() {
            let quantisation = 0.5 * light_adds[s][c] as f64 * unit;
            for (axis, wm) in axes.iter().enumerate() {
                for (k, want) in wm.iter().enumerate() {
                    let g = got[base + (s * light_cells + c) * 6 + 3 * k + axis] as f64 * unit;
                    read_s[s][c][axis][k] = g;
                    assert!(
                        (g - want).abs() <= 1e-4 * want.abs() + 1e-5 * max_s + quantisation,
                        "surface sums source {s} cell {c} axis {axis} {}: GPU {g} CPU {want}",
                        ["W", "M"][k]
                    );
                }
                faced += (wm[0] > 0.0) as usize;
            }
        }
    }
    assert!(faced > light_cells, "only {faced} cell axes with a surface: the test checks too little");
    let want_planes = reference::geometry::resolve_cell_surfaces(&read_s, grid.resolution);
    let got_planes = read_surfaces(ctx, &scene.lpv, grid.resolution);
    for (c, (g, w)) in got_planes.cells.iter().zip(&want_planes.cells).enumerate() {
        for axis in 0..3 {
            // unorm16: half a step, 7.6e-6, and the f32 ratio.
            for k in 0..2 {
                assert!(
                    (g[axis][k] - w[axis][k]).abs() < 2e-5,
                    "surfaces cell {c} axis {axis} {}: GPU {} CPU {}",
                    ["plane", "coverage"][k],
                    g[axis][k],
                    w[axis][k]
                );
            }
        }
    }

    // The resolve, from the volume as read back, so that only its own math differs (the
    // conversion of each i32 to f32 rounds by 2^-24 relative).
    let want_t = reference::geometry::face_transmittance(&read, grid.resolution);
    let got_t = f32s(&ctx.read_buffer(scene.lpv.transmittance_buffer()).unwrap());
    let mut partial = 0;
    for (c, faces) in want_t.cells.iter().enumerate() {
        for axis in 0..3 {
            for k in 0..5 {
                let (g, w) = (got_t[c * 15 + axis * 5 + k] as f64, faces[axis][k]);
                assert!((g - w).abs() < 1e-5, "transmittance cell {c} axis {axis} direction {k}: GPU {g} CPU {w}");
                partial += (w > 0.0 && w < 1.0) as usize;
            }
        }
    }
    assert!(partial > want_t.cells.len(), "only {partial} partly blocked faces: the test checks too little");

    // Face albedo: area-weighted means, from the volume as read back.
    let want_a = reference::geometry::face_albedo(&read, grid.resolution);
    let got_a = f32s(&ctx.read_buffer(scene.lpv.face_albedo_buffer()).unwrap());
    let mut known = 0;
    for (c, faces) in want_a.cells.iter().enumerate() {
        for (axis, w) in faces.iter().enumerate() {
            let o = (c * 3 + axis) * 4;
            let g = DVec3::new(got_a[o] as f64, got_a[o + 1] as f64, got_a[o + 2] as f64);
            assert!((g - *w).abs().max_element() < 1e-5, "face albedo cell {c} axis {axis}: GPU {g} CPU {w}");
            known += (w.max_element() > 0.0) as usize;
        }
    }
    assert!(known > want_a.cells.len(), "only {known} faces with an albedo: the test checks too little");
}

#[test]
fn geometry_volume_and_transmittance_match_cpu() {
    geometry_volume_matches_cpu_with(21, (40, 32), 1, lpv::OcclusionModel::AbsCosine);
    geometry_volume_matches_cpu_with(25, (40, 32), 1, lpv::OcclusionModel::SquaredCosine);
}

/// Blocks of 2 x 2 and 3 x 3 camera texels, cut short at the right and bottom edges of the
/// buffer (121 x 93: 1 texel; 122 x 94: 2 and 1), each the centre texel (rounded down and right
/// for even extents) with the block's footprint.
#[test]
fn downsampled_camera_geometry_matches_cpu() {
    geometry_volume_matches_cpu_with(22, (121, 93), 2, lpv::OcclusionModel::SquaredCosine);
    geometry_volume_matches_cpu_with(24, (122, 94), 3, lpv::OcclusionModel::AbsCosine);
}

#[test]
fn geometry_volume_is_the_same_bits_every_run() {
    let scene = geometry_scene(23, (128, 96), 1, lpv::OcclusionModel::SquaredCosine, None);
    let first = scene.run();
    assert!(first.iter().filter(|&&v| v != 0).count() > first.len() / 8, "the volume is nearly empty");
    for run in 1..4 {
        let again = scene.run();
        let differ = first.iter().zip(&again).filter(|(a, b)| a != b).count();
        assert_eq!(differ, 0, "run {run}: {differ} of {} i32 differ from the first run", first.len());
    }
}

#[test]
fn occluded_propagation_matches_cpu() {
    occluded_propagation_matches_cpu_with(false);
}

#[test]
fn propagation_with_multiple_bounces_matches_cpu() {
    occluded_propagation_matches_cpu_with(true);
}

fn occluded_propagation_matches_cpu_with(bounces: bool) {
    let cases = [(lpv::PropagationScheme::SixDirection, 31), (lpv::PropagationScheme::FiveFace, 32)];
    for ((scheme, seed), (kernel, half)) in cases.into_iter().flat_map(|c| KERNELS.map(|k| (c, k))) {
        let ctx = gpu();
        let mut rng = Rand::seed_from_u64(seed);
        let n = 8;
        let input = random_volume(&mut rng, n);
        let t = reference::geometry::FaceTransmittance {
            resolution: n,
            // (n + 1)^3: the last layer along each axis holds the volume's plus boundary faces.
            cells: (0..(n + 1).pow(3)).map(|_| [[(); 5]; 3].map(|f| f.map(|_| rng.random_range(0.0..1.0)))).collect(),
        };
        let albedo = reference::geometry::FaceAlbedo {
            resolution: n,
            cells: (0..(n + 1).pow(3))
                .map(|_| {
                    [(); 3].map(|_| {
                        DVec3::new(rng.random_range(0.0..1.0), rng.random_range(0.0..1.0), rng.random_range(0.0..1.0))
                    })
                })
                .collect(),
        };
        let occlusion =
            reference::geometry::Occlusion { transmittance: &t, albedo: if bounces { Some(&albedo) } else { None } };
        let iterations = 5;
        let want = reference::geometry::propagate_occluded(&input, iterations, scheme, Some(occlusion));
        let lpv = propagate_on_gpu(&ctx, placement_n(n), &input, iterations, scheme, Some(occlusion), half, kernel);
        let label = format!("{scheme:?} occluded accumulation, bounces {bounces}, {kernel:?}, half {half}");
        let tol = propagation_tolerance(iterations, half);
        compare_grid(&f32s(&ctx.read_buffer(lpv.accumulation_buffer()).unwrap()), &want, tol, &label);
        // The transmittance (and the albedo) matters: without it the result differs.
        let open = if bounces {
            let one = reference::geometry::Occlusion { albedo: None, ..occlusion };
            reference::geometry::propagate_occluded(&input, iterations, scheme, Some(one))
        } else {
            reference::propagate_with(&input, iterations, scheme)
        };
        let diff = open.cells.iter().zip(&want.cells).map(|(a, b)| (a[0][0] - b[0][0]).abs()).fold(0.0, f64::max);
        assert!(diff > 0.1, "{scheme:?}: occlusion changed nothing ({diff})");
    }
}

/// The sweep bins' transmittance that `lpv.geometry_resolve` writes, against
/// `reference::sweep::bin_transmittance` of the geometry volume as read back.
#[test]
fn sweep_bin_transmittance_matches_cpu() {
    for (model, k) in [(lpv::OcclusionModel::AbsCosine, 6), (lpv::OcclusionModel::SquaredCosine, 2)] {
        let scene = geometry_scene(41, (64, 48), 1, model, Some(k));
        let got = scene.run();
        let unit = scene.bindings.geometry_volume_unit().expect("geometry volume on");
        let n = scene.grid.resolution;
        let cells = (n as usize + 1).pow(3);
        let mut read = reference::geometry::inject_geometry(&scene.surfels, &scene.grid, model);
        for (s, src) in read.sources.iter_mut().enumerate() {
            for (c, sh) in src.iter_mut().enumerate() {
                for (j, v) in sh.iter_mut().enumerate() {
                    *v = got[(s * cells + c) * 6 + j] as f64 * unit;
                }
            }
        }
        let want = reference::sweep::bin_transmittance(&read, n, k);
        let got_t = unorm16s(&scene.ctx.read_buffer(scene.lpv.bin_transmittance_buffer()).unwrap());
        assert_eq!(got_t.len(), want.values.len());
        let mut partial = 0;
        // unorm16: half a step of rounding, plus the f32 arithmetic.
        for (i, (&g, &w)) in got_t.iter().zip(&want.values).enumerate() {
            assert!((g - w).abs() < 0.5 / 65535.0 + 1e-5, "{model:?} k {k}: bin transmittance {i}: GPU {g} CPU {w}");
            partial += (w > 0.0 && w < 1.0) as usize;
        }
        assert!(partial > cells, "{model:?}: only {partial} partly blocked bin faces: the test checks too little");
    }
}

/// The sweep on the GPU against `reference::sweep::sweep`, on random volumes (an odd size too,
/// where both faces of an axis meet in the middle slice) with and without random bin
/// transmittance. Tolerance: f32 sums of a few hundred terms, 1e-5 of the largest coefficient.
#[test]
fn sweep_matches_cpu() {
    for (n, k, occluded, seed) in [(8, 6, false, 51), (7, 2, true, 52), (6, 4, true, 53)] {
        let ctx = gpu();
        let mut rng = Rand::seed_from_u64(seed);
        let input = random_volume(&mut rng, n);
        let t = reference::sweep::BinTransmittance {
            resolution: n,
            k,
            // On the unorm16 grid the GPU stores them in.
            values: (0..(n as usize + 1).pow(3) * 3 * (k * k) as usize)
                .map(|_| (rng.random_range(0.0..1.0f64) * 65535.0).round() / 65535.0)
                .collect(),
        };
        let faces = reference::geometry::FaceTransmittance {
            resolution: n,
            cells: (0..(n + 1).pow(3)).map(|_| [[(); 5]; 3].map(|f| f.map(|_| rng.random_range(0.0..1.0)))).collect(),
        };
        let occlusion = reference::sweep::SweepOcclusion { bins: &t, faces: &faces };
        let want = reference::sweep::sweep(&input, k, occluded.then_some(occlusion));
        let settings = Settings {
            grid_resolution: n,
            injection_resolution: 4,
            geometry_volume: occluded,
            transport: lpv::Transport::Sweep,
            sweep_bins: k,
            dampening: true,
            ..Settings::preset(Preset::Paper)
        };
        let lpv = Lpv::new(&ctx.device, &settings, 4, 4, 4).expect("valid settings");
        let dummy = Dummy::new(&ctx);
        let (dv, cv) = (dummy.depth.create_view(&Default::default()), dummy.color.create_view(&Default::default()));
        let bindings = lpv.bind(&ctx.device, &[], &GBufferInputs { depth: &dv, normal: &cv, albedo: &cv }).unwrap();
        let frame = FrameParams { placement: placement_n(n), rsms: &[], world_from_clip: Mat4::IDENTITY };
        lpv.prepare(&ctx.queue, &bindings, &frame).unwrap();
        upload_grid(&ctx, &lpv, &input);
        if occluded {
            let packed: Vec<u16> = t.values.iter().map(|&v| (v * 65535.0).round() as u16).collect();
            ctx.queue.write_buffer(lpv.bin_transmittance_buffer(), 0, bytemuck::cast_slice(&packed));
            let flat: Vec<f32> = faces.cells.iter().flat_map(|c| c.iter().flatten().map(|&v| v as f32)).collect();
            ctx.queue.write_buffer(lpv.transmittance_buffer(), 0, bytemuck::cast_slice(&flat));
        }
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        lpv.encode_propagation(&mut enc, None);
        ctx.queue.submit([enc.finish()]);
        ctx.check().expect("no validation errors");
        let label = format!("sweep n {n} k {k} occluded {occluded}");
        let sum = f32s(&ctx.read_buffer(lpv.accumulation_buffer()).unwrap());
        compare_grid(&sum, &want, 1e-5, &label);
        // The irradiance by axis beside it, in the sum and in its texture (half precision).
        let axes = reference::sweep::sweep_axes(&input, k, occluded.then_some(occlusion));
        compare_axes(axes_part(&sum, n), &axes, 1e-5, &format!("{label}, by axis"));
        let texture = read_axes(&ctx, &lpv);
        let flat: Vec<f32> = (0..6)
            .flat_map(|s| texture.cells.iter().flat_map(move |c| [c[s][0] as f32, c[s][1] as f32, c[s][2] as f32, 0.0]))
            .collect();
        compare_axes(&flat, &axes, 2e-3, &format!("{label}, by axis, texture"));
        // The resolved textures hold the same sum, in half precision.
        let textures = read_volume(&ctx, &lpv);
        let flat: Vec<f32> =
            (0..3).flat_map(|ch| textures.cells.iter().flat_map(move |c| c[ch].map(|v| v as f32))).collect();
        compare_grid(&flat, &want, 2e-3, &format!("{label}, textures"));
        // The sweep moved light: the sum is not the injected volume.
        let moved = want.cells.iter().zip(&input.cells).map(|(a, b)| (a[0][0] - b[0][0]).abs()).fold(0.0, f64::max);
        assert!(moved > 0.1, "{label}: the sweep added nothing ({moved})");
        if occluded {
            let open = reference::sweep::sweep(&input, k, None);
            let diff = open.cells.iter().zip(&want.cells).map(|(a, b)| (a[0][0] - b[0][0]).abs()).fold(0.0, f64::max);
            assert!(diff > 0.1, "{label}: the transmittance changed nothing ({diff})");
            // The sideways faces matter too: with them all open the result differs.
            let open_faces = reference::geometry::FaceTransmittance {
                resolution: n,
                cells: vec![[[1.0; 5]; 3]; (n as usize + 1).pow(3)],
            };
            let along = reference::sweep::SweepOcclusion { bins: &t, faces: &open_faces };
            let only_along = reference::sweep::sweep(&input, k, Some(along));
            let diff =
                only_along.cells.iter().zip(&want.cells).map(|(a, b)| (a[0][0] - b[0][0]).abs()).fold(0.0, f64::max);
            assert!(diff > 0.01, "{label}: the sideways faces changed nothing ({diff})");
        }
    }
}

/// The sweep's temporal jitter on the GPU against the CPU, over four frames of one random
/// volume: each frame's bins (`reference::sweep::jittered_bins`) and dither, and the blend of
/// the resolve (`reference::sweep::temporal_blend`) with its weights from the history (a still
/// frame, then a whole-cell move and a half-cell move of the placement, which are changes) and
/// its reads of the previous volume where the cells moved. Also: the accumulation buffer holds
/// each frame's own sum, and the frames differ (the jitter moves the light).
#[test]
fn sweep_with_temporal_jitter_matches_cpu() {
    let (n, k, window) = (6, 4, 4);
    let ctx = gpu();
    let mut rng = Rand::seed_from_u64(61);
    let input = random_volume(&mut rng, n);
    let settings = Settings {
        grid_resolution: n,
        injection_resolution: 4,
        transport: lpv::Transport::Sweep,
        sweep_bins: k,
        temporal_window: window,
        dampening: true,
        ..Settings::preset(Preset::Paper)
    };
    let lpv = Lpv::new(&ctx.device, &settings, 4, 4, 4).expect("valid settings");
    let dummy = Dummy::new(&ctx);
    let (dv, cv) = (dummy.depth.create_view(&Default::default()), dummy.color.create_view(&Default::default()));
    let bindings = lpv.bind(&ctx.device, &[], &GBufferInputs { depth: &dv, normal: &cv, albedo: &cv }).unwrap();
    let base = placement_n(n);
    let h = base.cell_size;
    // (origin offset in cells, the blend's weight the history gives that frame).
    let frames = [
        (glam::Vec3::ZERO, 1.0),
        (glam::Vec3::ZERO, 0.5),
        (glam::Vec3::X, 1.0 / 3.0),
        (glam::Vec3::new(1.0, 0.5, 0.0), 0.25),
    ];
    let mut blended: Option<ShGrid> = None;
    let mut blended_axes: Option<reference::AxisGrid> = None;
    let mut last_offset = glam::Vec3::ZERO;
    let mut sums: Vec<ShGrid> = Vec::new();
    for (f, &(offset, alpha)) in frames.iter().enumerate() {
        let placement = GridPlacement { origin: base.origin + offset * h, ..base };
        let frame = FrameParams { placement, rsms: &[], world_from_clip: Mat4::IDENTITY };
        lpv.prepare(&ctx.queue, &bindings, &frame).unwrap();
        upload_grid(&ctx, &lpv, &input);
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        lpv.encode_propagation(&mut enc, None);
        ctx.queue.submit([enc.finish()]);
        ctx.check().expect("no validation errors");
        let bins = reference::sweep::jittered_bins(k, f as u32);
        let current =
            reference::sweep::sweep_along(&input, &bins, Some(reference::sweep::dither_phase(f as u32)), None);
        let label = format!("temporal sweep frame {f}");
        let sum = f32s(&ctx.read_buffer(lpv.accumulation_buffer()).unwrap());
        compare_grid(&sum, &current, 1e-5, &label);
        let current_axes =
            reference::sweep::sweep_axes_along(&input, &bins, Some(reference::sweep::dither_phase(f as u32)), None);
        compare_axes(axes_part(&sum, n), &current_axes, 1e-5, &format!("{label}, by axis"));
        let move_cells = (offset - last_offset).as_dvec3();
        last_offset = offset;
        let want = match &blended {
            None => current.clone(),
            Some(prev) => reference::sweep::temporal_blend(prev, &current, move_cells, alpha),
        };
        let textures = read_volume(&ctx, &lpv);
        let flat: Vec<f32> =
            (0..3).flat_map(|ch| textures.cells.iter().flat_map(move |c| c[ch].map(|v| v as f32))).collect();
        compare_grid(&flat, &want, 2e-3, &format!("{label}, blended textures"));
        let want_axes = match &blended_axes {
            None => current_axes.clone(),
            Some(prev) => reference::sweep::temporal_blend_axes(prev, &current_axes, move_cells, alpha),
        };
        let texture = read_axes(&ctx, &lpv);
        let flat: Vec<f32> = (0..6)
            .flat_map(|s| texture.cells.iter().flat_map(move |c| [c[s][0] as f32, c[s][1] as f32, c[s][2] as f32, 0.0]))
            .collect();
        compare_axes(&flat, &want_axes, 2e-3, &format!("{label}, blended by axis"));
        sums.push(current);
        blended = Some(want);
        blended_axes = Some(want_axes);
    }
    let diff = sums[0].cells.iter().zip(&sums[1].cells).map(|(a, b)| (a[0][0] - b[0][0]).abs()).fold(0.0, f64::max);
    assert!(diff > 0.01, "two frames of the jitter carried the light alike ({diff})");
}

/// `[channel][cell][4]` f32 of `g` into `buffer` (an injection buffer's layout).
fn upload_grid_to(ctx: &GpuContext, buffer: &wgpu::Buffer, g: &ShGrid) {
    let cells = g.cells.len();
    let mut data = vec![0.0f32; 12 * cells];
    for (cell, sh) in g.cells.iter().enumerate() {
        for ch in 0..3 {
            for k in 0..4 {
                data[(ch * cells + cell) * 4 + k] = sh[ch][k] as f32;
            }
        }
    }
    ctx.queue.write_buffer(buffer, 0, bytemuck::cast_slice(&data));
}

fn read_channels(ctx: &GpuContext, n: u32, textures: [&wgpu::Texture; 3]) -> ShGrid {
    let channels = textures.map(|t| ctx.read_texture_f32(t).unwrap());
    let mut g = ShGrid::zeros(n);
    for (cell, sh) in g.cells.iter_mut().enumerate() {
        for ch in 0..3 {
            for k in 0..4 {
                sh[ch][k] = channels[ch][4 * cell + k] as f64;
            }
        }
    }
    g
}

/// The spread of the unclamped radiance over the eight cells a trilinear lookup at `p` blends:
/// what the hardware's fixed-point trilinear weights can move the result by (times 1/16).
fn corner_spread(vol: &ShGrid, grid: &GridPlacement, p: DVec3, nrm: DVec3, alb: DVec3) -> DVec3 {
    spread_over_corners(grid, p, |c| {
        let sh = vol.get(c).unwrap();
        let e = DVec3::new(
            lpv::sh::sh_irradiance(&sh[0], -nrm),
            lpv::sh::sh_irradiance(&sh[1], -nrm),
            lpv::sh::sh_irradiance(&sh[2], -nrm),
        );
        alb * e / std::f64::consts::PI
    })
}

/// [`corner_spread`] of the irradiance by axis.
fn axes_corner_spread(axes: &reference::AxisGrid, grid: &GridPlacement, p: DVec3, nrm: DVec3, alb: DVec3) -> DVec3 {
    spread_over_corners(grid, p, |c| alb * reference::axis_irradiance(axes.get(c).unwrap(), nrm) / std::f64::consts::PI)
}

/// The largest minus the smallest of `radiance` over the eight cells a trilinear lookup at `p`
/// blends (clamped into the volume).
fn spread_over_corners(grid: &GridPlacement, p: DVec3, radiance: impl Fn(IVec3) -> DVec3) -> DVec3 {
    let n = grid.resolution as i32;
    let t = grid.grid_from_world(p) - DVec3::splat(0.5);
    let base = IVec3::new(t.x.floor() as i32, t.y.floor() as i32, t.z.floor() as i32);
    let (mut lo, mut hi) = (DVec3::splat(f64::MAX), DVec3::splat(f64::MIN));
    for corner in 0..8 {
        let c = (base + IVec3::new(corner & 1, (corner >> 1) & 1, (corner >> 2) & 1))
            .clamp(IVec3::ZERO, IVec3::splat(n - 1));
        let r = radiance(c);
        lo = lo.min(r);
        hi = hi.max(r);
    }
    hi - lo
}

/// Three nested cascades with random volumes (every cascade's and the coarser ones' rings),
/// applied finest first: the coarsest output against `reference::cascade::cascaded_radiance`,
/// on pixels spread over every cascade's region and the blend bands between them.
#[test]
fn cascaded_application_matches_cpu() {
    use lpv::cascade::{place, PlaceInputs};
    use lpv::reference::cascade as rc;
    let ctx = gpu();
    let mut rng = Rand::seed_from_u64(21);
    let (n, count, offset, band) = (8u32, 3u32, 0.5f32, 2.0f32);
    let grids = place(&PlaceInputs {
        eye: Vec3::new(0.1, 0.2, 0.15),
        forward: Vec3::new(0.3, -0.2, -1.0),
        scene: (Vec3::splat(-50.0), Vec3::splat(50.0)),
        resolution: n,
        count,
        outer_cell: 0.5,
        view_shift: 0.25,
        inner_margin_cells: 3.0,
        snap: true,
    });
    let (w, h) = (64u32, 48u32);
    let eye = DVec3::new(0.4, 0.6, 6.0);
    let view = DMat4::look_at_rh(eye, grids[0].centre().as_dvec3(), DVec3::Y);
    let proj = DMat4::perspective_rh(40f64.to_radians(), w as f64 / h as f64, 0.5, 20.0);
    let clip_from_world = (proj * view).as_mat4();
    let world_from_clip = clip_from_world.inverse();
    let inv64 = world_from_clip.as_dmat4();
    let pixels = (w * h) as usize;
    let (mut depth, mut normal, mut albedo) =
        (vec![1.0f32; pixels], vec![0.0f32; 4 * pixels], vec![0.0f32; 4 * pixels]);
    let ndc = |x: u32, y: u32, z: f64| {
        DVec4::new((x as f64 + 0.5) / w as f64 * 2.0 - 1.0, 1.0 - (y as f64 + 0.5) / h as f64 * 2.0, z, 1.0)
    };
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) as usize;
            let far = inv64 * ndc(x, y, 1.0);
            let dir = (far.truncate() / far.w - eye).normalize();
            // A point inside a random cascade's box, so that every region and band is hit.
            let g = grids[rng.random_range(0..count as usize)];
            let (lo, hi) = (g.origin.as_dvec3() + 0.01, g.max().as_dvec3() - 0.01);
            let (t0, t1) = ((lo - eye) / dir, (hi - eye) / dir);
            let (tmin, tmax) = (t0.min(t1).max_element(), t0.max(t1).min_element());
            if tmin >= tmax || rng.random_bool(0.05) {
                continue;
            }
            let p = eye + dir * rng.random_range(tmin..tmax);
            let c = clip_from_world.as_dmat4() * p.extend(1.0);
            depth[i] = (c.z / c.w) as f32;
            normal[4 * i..4 * i + 3].copy_from_slice(&random_unit(&mut rng).as_vec3().to_array());
            albedo[4 * i..4 * i + 3].copy_from_slice(&[0.2, 0.5, 0.9].map(|a: f32| a * rng.random_range(0.5..1.0)));
        }
    }
    let depth_tex = depth_texture(&ctx, w, h, &depth);
    let normal_tex = float_texture(&ctx, "test.gbuffer.normal", w, h, TextureFormat::Rgba32Float, &normal);
    let albedo_tex = float_texture(&ctx, "test.gbuffer.albedo", w, h, TextureFormat::Rgba32Float, &albedo);
    let settings = Settings {
        grid_resolution: n,
        iterations: 0,
        injection_resolution: 4,
        lookup_offset_cells: offset,
        lookup_in_front: true,
        cascades: count,
        cascade_blend_cells: band,
        ..Settings::preset(Preset::Paper)
    };
    let cascades = lpv::Cascades::new(&ctx.device, &settings, 4, w, h).expect("valid settings");
    let gviews = [&depth_tex, &normal_tex, &albedo_tex].map(|t| t.create_view(&Default::default()));
    let no_rsms: Vec<Vec<RsmInputs>> = vec![Vec::new(); count as usize];
    let bindings = cascades
        .bind(&ctx.device, &no_rsms, &GBufferInputs { depth: &gviews[0], normal: &gviews[1], albedo: &gviews[2] })
        .unwrap();
    let no_frames = vec![Vec::new(); count as usize];
    let frame = lpv::CascadeFrame { placements: &grids, rsms: &no_frames, world_from_clip, debug: false };
    cascades.prepare(&ctx.queue, &bindings, &frame).unwrap();
    for lpv in cascades.levels() {
        upload_grid_to(&ctx, lpv.injection_buffer(), &random_volume(&mut rng, n));
        if let Some(ring) = lpv.ring_injection_buffer() {
            upload_grid_to(&ctx, ring, &random_volume(&mut rng, n));
        }
    }
    assert!(cascades.levels()[0].ring_injection_buffer().is_none(), "the finest cascade has no ring");
    let mut enc = ctx.device.create_command_encoder(&Default::default());
    for (lpv, b) in cascades.levels().iter().zip(bindings.levels()) {
        lpv.encode_propagation(&mut enc, None);
        lpv.encode_apply(&mut enc, b, None);
    }
    ctx.queue.submit([enc.finish()]);
    ctx.check().expect("no validation errors");

    let alls: Vec<ShGrid> = cascades.levels().iter().map(|l| read_volume(&ctx, l)).collect();
    let rings: Vec<Option<ShGrid>> =
        cascades.levels().iter().map(|l| l.ring_volume_textures().map(|t| read_channels(&ctx, n, t))).collect();
    let levels: Vec<rc::Level> =
        (0..count as usize).map(|c| rc::Level { grid: grids[c], all: &alls[c], ring: rings[c].as_ref() }).collect();
    let got = ctx.read_texture_f32(cascades.indirect_texture()).unwrap();
    let (mut checked, mut blended, mut ringed) = (0, 0, 0);
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) as usize;
            let g = DVec3::new(got[4 * i] as f64, got[4 * i + 1] as f64, got[4 * i + 2] as f64);
            if depth[i] >= 1.0 {
                assert_eq!(g, DVec3::ZERO, "sky pixel ({x}, {y}) got {g}");
                continue;
            }
            let wp = inv64 * ndc(x, y, depth[i] as f64);
            let surface = wp.truncate() / wp.w;
            let nrm = DVec3::new(normal[4 * i] as f64, normal[4 * i + 1] as f64, normal[4 * i + 2] as f64).normalize();
            let alb = DVec3::new(albedo[4 * i] as f64, albedo[4 * i + 1] as f64, albedo[4 * i + 2] as f64);
            let rule = settings.lookup_rule();
            if (0..count as usize).any(|c| {
                near_tie(
                    &grids[c],
                    reference::lookup_point(surface, nrm, grids[c].cell_size as f64, offset as f64),
                    surface,
                    nrm,
                )
            }) {
                continue;
            }
            let want = rc::cascaded_radiance(&levels, surface, nrm, alb, rule, band as f64);
            let weights = rc::weights(surface, &grids, band as f64);
            let mut tol = want.abs() * 1e-4 + DVec3::splat(1e-6);
            for (c, level) in levels.iter().enumerate() {
                let p = reference::lookup_point(surface, nrm, grids[c].cell_size as f64, offset as f64);
                let r = rc::ring_weight(surface, &grids, c, band as f64);
                let term = |v: &ShGrid| reference::indirect_radiance_with(v, &grids[c], surface, nrm, alb, rule).abs();
                tol += weights[c] * (corner_spread(level.all, &grids[c], p, nrm, alb) / 16.0 + 1e-4 * term(level.all));
                if let Some(ring) = level.ring {
                    tol += r * (corner_spread(ring, &grids[c], p, nrm, alb) / 16.0 + 1e-4 * term(ring));
                    if r > 0.0 && r < 1.0 {
                        ringed += 1;
                    }
                }
            }
            if weights.iter().filter(|&&w| w > 0.0 && w < 1.0).count() >= 2 {
                blended += 1;
            }
            assert!(
                (g - want).abs().cmple(tol).all(),
                "pixel ({x}, {y}) at {surface}: GPU {g} CPU {want} tolerance {tol}"
            );
            checked += 1;
        }
    }
    assert!(checked > pixels / 4, "only {checked} pixels checked");
    assert!(blended > 50 && ringed > 50, "only {blended} blended and {ringed} ring-weighted pixels: too few");
}

/// Two cascades fed the same RSM: each cascade's volume holds every VPL inside it (as one volume
/// would), the coarse one's ring exactly those outside the fine one; VPLs all inside the finest
/// cascade inject the same total flux into every cascade and nothing into the ring.
#[test]
fn cascade_injection_matches_cpu_and_conserves_flux() {
    let fine = GridPlacement { origin: Vec3::splat(-0.5), cell_size: 0.125, resolution: 8 };
    let coarse = placement();
    // Anywhere in the coarse cascade, then only inside the fine one.
    inject_cascades(31, [fine, coarse], |_| true);
    let (inner, vpls) = inject_cascades(32, [fine, coarse], |p| {
        let g = fine.grid_from_world(p);
        g.min_element() > 0.05 && g.max_element() < 7.95
    });
    let flux = |g: &ShGrid, grid: &GridPlacement| -> DVec3 {
        // A VPL adds its flux times a fixed band-0 coefficient over h^2 to its cell: the sum of
        // Y0,0 times h^2 is the total flux times that constant, in every cascade alike.
        let h2 = (grid.cell_size as f64).powi(2);
        g.cells.iter().fold(DVec3::ZERO, |a, c| a + DVec3::new(c[0][0], c[1][0], c[2][0]) * h2)
    };
    let one = reference::inject(&vpls, &fine);
    let want = flux(&one, &fine);
    assert!(want.min_element() > 0.0, "no flux injected: the test checks nothing");
    for (c, grid) in [fine, coarse].iter().enumerate() {
        let got = flux(&inner[c].0, grid);
        assert!(
            (got - want).abs().max_element() <= 1e-5 * want.max_element(),
            "cascade {c}: flux {got} against one volume's {want}"
        );
    }
    let ring = inner[1].1.as_ref().expect("the coarse cascade has a ring");
    assert!(
        ring.cells.iter().all(|c| c.iter().flatten().all(|&v| v == 0.0)),
        "VPLs of the finest cascade reached the ring"
    );
}

/// Injects a random RSM's surfels (those at which `keep` holds; no shifts, so that a VPL's
/// position is its surfel's in every cascade) into two cascades, compares each cascade's
/// injection and the coarse one's ring with the CPU, and returns them (as read back) with the
/// VPLs.
fn inject_cascades(
    seed: u64,
    grids: [GridPlacement; 2],
    keep: impl Fn(DVec3) -> bool,
) -> (Vec<(ShGrid, Option<ShGrid>)>, Vec<Vpl>) {
    let ctx = gpu();
    let mut rng = Rand::seed_from_u64(seed);
    let rsm = 32u32;
    let light_dir = DVec3::new(-0.3, -1.0, 0.2).normalize();
    let view = DMat4::look_to_rh(-light_dir * 2.5, light_dir, DVec3::Z);
    let proj = DMat4::orthographic_rh(-1.2, 1.2, -1.2, 1.2, 0.1, 5.0);
    let world_from_light_clip = (proj * view).inverse().as_mat4();
    let m64 = world_from_light_clip.as_dmat4();
    let flux_scale = (2.4 / rsm as f64).powi(2) as f32;
    let count = (rsm * rsm) as usize;
    let (mut depth, mut normal, mut flux) = (vec![1.0f32; count], vec![0.0f32; 4 * count], vec![0.0f32; 4 * count]);
    let mut vpls = Vec::new();
    for y in 0..rsm {
        for x in 0..rsm {
            let i = (y * rsm + x) as usize;
            let d: f32 = rng.random_range(0.3..0.7);
            let ndc = DVec4::new(
                (x as f64 + 0.5) / rsm as f64 * 2.0 - 1.0,
                1.0 - (y as f64 + 0.5) / rsm as f64 * 2.0,
                d as f64,
                1.0,
            );
            let w = m64 * ndc;
            let p = w.truncate() / w.w;
            if !keep(p) || grids.iter().any(|g| near_cell_face(g, p)) {
                continue;
            }
            let mut n = random_unit(&mut rng);
            if n.dot(-light_dir) < 0.0 {
                n = -n;
            }
            let n32 = n.as_vec3();
            let density = Vec3::new(rng.random_range(0.1..2.0), rng.random_range(0.1..2.0), rng.random_range(0.1..2.0));
            depth[i] = d;
            normal[4 * i..4 * i + 3].copy_from_slice(&n32.to_array());
            flux[4 * i..4 * i + 3].copy_from_slice(&density.to_array());
            vpls.push(Vpl {
                position: p,
                normal: n32.as_dvec3().normalize(),
                flux: density.as_dvec3() * flux_scale as f64,
            });
        }
    }
    assert!(vpls.len() > 50, "only {} VPLs: the test checks too little", vpls.len());
    let depth_tex = depth_texture(&ctx, rsm, rsm, &depth);
    let normal_tex = float_texture(&ctx, "test.rsm.normal", rsm, rsm, TextureFormat::Rgba32Float, &normal);
    let flux_tex = float_texture(&ctx, "test.rsm.flux", rsm, rsm, TextureFormat::Rgba32Float, &flux);
    let settings = Settings {
        grid_resolution: 8,
        iterations: 0,
        injection_resolution: rsm,
        normal_shift_cells: 0.0,
        light_shift_cells: 0.0,
        cascades: 2,
        ..Settings::preset(Preset::Paper)
    };
    let cascades = lpv::Cascades::new(&ctx.device, &settings, rsm, 4, 4).expect("valid settings");
    let dummy = Dummy::new(&ctx);
    let (dv, cv) = (dummy.depth.create_view(&Default::default()), dummy.color.create_view(&Default::default()));
    let views = [&depth_tex, &normal_tex, &flux_tex].map(|t| t.create_view(&Default::default()));
    let inputs = vec![vec![RsmInputs { depth: &views[0], normal: &views[1], flux: &views[2] }]; 2];
    let bindings =
        cascades.bind(&ctx.device, &inputs, &GBufferInputs { depth: &dv, normal: &cv, albedo: &cv }).unwrap();
    let frame = RsmFrame {
        world_from_light_clip,
        flux_scale,
        light: (-light_dir).extend(0.0).as_vec4(),
        irradiance: Vec3::ONE,
    };
    let frames = vec![vec![frame]; 2];
    cascades
        .prepare(
            &ctx.queue,
            &bindings,
            &lpv::CascadeFrame { placements: &grids, rsms: &frames, world_from_clip: Mat4::IDENTITY, debug: false },
        )
        .unwrap();
    let mut enc = ctx.device.create_command_encoder(&Default::default());
    for (lpv, b) in cascades.levels().iter().zip(bindings.levels()) {
        lpv.encode_injection(&mut enc, b, None);
    }
    ctx.queue.submit([enc.finish()]);
    ctx.check().expect("no validation errors");
    let to_grid = |buffer: &wgpu::Buffer| {
        let v = f32s(&ctx.read_buffer(buffer).unwrap());
        let mut g = ShGrid::zeros(8);
        let cells = g.cells.len();
        for (cell, sh) in g.cells.iter_mut().enumerate() {
            for ch in 0..3 {
                for k in 0..4 {
                    sh[ch][k] = v[(ch * cells + cell) * 4 + k] as f64;
                }
            }
        }
        (g, v)
    };
    let mut out = Vec::new();
    for (c, lpv) in cascades.levels().iter().enumerate() {
        let (main, raw) = to_grid(lpv.injection_buffer());
        compare_grid(&raw, &reference::inject(&vpls, &grids[c]), 1e-5, &format!("cascade {c} injection"));
        let ring = lpv.ring_injection_buffer().map(|b| {
            let (ring, raw) = to_grid(b);
            let want = reference::cascade::inject_ring(&vpls, &grids[c], &grids[c - 1]);
            if want.cells.iter().any(|c| c.iter().flatten().any(|&v| v != 0.0)) {
                compare_grid(&raw, &want, 1e-5, &format!("cascade {c} ring"));
            }
            ring
        });
        out.push((main, ring));
    }
    (out, vpls)
}
