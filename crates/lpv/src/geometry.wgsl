// lpv.geometry_inject: the surfels of a depth buffer (an RSM or the camera's G-buffer) into the
// geometry volume; lpv.geometry_resolve: the transmittance of every face between two cells.
// Prepended: sh.wgsl. CPU reference: reference::geometry (surfel_from_texel, inject_geometry,
// face_transmittance).
//
// The geometry volume has (n + 1)^3 cells centred on the light volume's cell corners; per
// source (each RSM, then the G-buffer) and cell, 6 i32: the blocking in SH bands 0 and 2, A |n.w|
// or, with SQUARED_COSINE, A (n.w)^2 (reference::geometry::OcclusionModel).
// After the sources, in the same buffer, one albedo volume for all of them: per cell
// (sum albedo A, sum A). Fixed point, in units of 2^-k of a cell's cross-section (k from the
// largest source's surfel count so that no sum can overflow: reference::geometry::
// fixed_point_unit, docs/technique.md), so one atomicAdd per coefficient and the same sums
// in any order: the volume is the same bits every run.
// After the albedo volume, per source and light-volume cell (n^3, x fastest), 6 i32: the surfaces
// in the cell, W_a = sum w n_a^2 for the axes a = x, y, z, then M_a = sum w n_a^2 f_a (f_a the
// surfel's position within its cell along a); the resolve writes per cell and axis the plane at
// M_a / W_a and its coverage min(W_a, 1) of the source with the largest W_a
// (reference::geometry::cell_surface_sums, resolve_cell_surfaces).

const SQRT_3: f32 = 1.7320508075688772;

// The occlusion model (Settings::occlusion_model): the cells sum A |n.w| and a face blocks Q(w)
// (false, the default: Kaplanyan and Dachsbacher 2010), or they sum A (n.w)^2 and a face
// blocks sqrt(A_sum Q(w)) (true).
override SQUARED_COSINE: bool = false;
// The sweep transport's bins per face (k^2; 0 without the sweep): the resolve also writes each
// face's transmittance in the directions of its axis's plus-face bins (reference::sweep::
// bin_transmittance), [face cell][axis][BINS] unorm16, two per u32 (BINS is even).
override BINS: u32 = 0u;
// Whether the inject sums and the resolve writes the surfaces in the cells (Settings::
// lookup_surfaces with the lookup in front: nothing else reads them; their buffer stays zero).
override SURFACES: bool = false;

// The projected area in direction w (basis: its bands 0 and 2) of a sum c of surfel blockings.
fn projected_area(c: Sh6, basis: Sh6) -> f32 {
    let q = sh6_dot(c, basis);
    if SQUARED_COSINE {
        return sqrt(max(c.a.x / SQUARED_COSINE_C0 * q, 0.0));
    }
    return q;
}

struct GeometryInjectParams {
    grid: Grid,
    // Clip space of the depth buffer (wgpu convention, depth 0..1) to world.
    world_from_clip: mat4x4<f32>,
    // First geometry cell of this source: source index * (n + 1)^3.
    source_offset: u32,
    // 0: no albedo; 1: albedo = texel * albedo_scale; 2: the same where the texel is not black
    // (an RSM's flux, which is zero where the light does not reach and says nothing there).
    albedo_mode: u32,
    // First i32 of the albedo volume: source count * (n + 1)^3 * 6.
    albedo_offset: u32,
    // Texels per surfel along each axis (1: every texel; the camera's G-buffer: coarser).
    downsample: u32,
    albedo_scale: vec4<f32>,
    // Fixed-point units per cell cross-section, 2^k.
    units_per_cell_area: f32,
    // First i32 of this source's surface sums: albedo_offset + 4 (n + 1)^3 + source index * 6 n^3.
    surfaces_offset: u32,
    _pad2: u32,
    _pad3: u32,
}

struct GeometryResolveParams {
    grid: Grid,
    source_count: u32,
    albedo_offset: u32,
    // Cell cross-sections per fixed-point unit, 2^-k.
    cell_areas_per_unit: f32,
    // First i32 of the first source's surface sums (6 n^3 per source).
    surfaces_offset: u32,
}

// Read only for the value that alone steers a branch (albedo_mode); every other value from
// `inject_params`, the same buffer bound as a uniform buffer (lpv::util::uniform).
@group(0) @binding(0) var<storage, read> inject_steer: GeometryInjectParams;
@group(0) @binding(14) var<uniform> inject_params: GeometryInjectParams;
@group(0) @binding(1) var depth: texture_depth_2d;
@group(0) @binding(2) var normal: texture_2d<f32>;
@group(0) @binding(3) var<storage, read_write> geometry: array<atomic<i32>>;
@group(0) @binding(7) var albedo_texels: texture_2d<f32>;

// Read only for the value that alone steers branches and loops (source_count); every other
// value from `resolve_params`, the same buffer as a uniform buffer (lpv::util::uniform).
@group(0) @binding(4) var<storage, read> resolve_steer: GeometryResolveParams;
@group(0) @binding(15) var<uniform> resolve_params: GeometryResolveParams;
@group(0) @binding(5) var<storage, read> blocking: array<i32>;
// [cell][axis][5]: transmittance of the face on the cell's minus side along axis.
@group(0) @binding(6) var<storage, read_write> transmittance: array<f32>;
// [cell][axis]: albedo (rgb) of the surfaces on the face on the cell's minus side along axis.
@group(0) @binding(10) var<storage, read_write> face_albedo: array<vec4<f32>>;
// The plus-face bins four at a time, [axis][group of 4 bins][7] (36 bins, 9 groups per axis:
// reference::sweep::MAX_BINS_PER_SIDE^2): the six band 0 and 2 basis functions (sh6_basis) of
// the four bins' directions w, one vec4 each, then their 1 / (4 |w.a|); computed on the CPU.
// A uniform buffer: lavapipe loads it once for all lanes (a storage load costs one per lane);
// its values steer no branch, which lavapipe would otherwise compile into a variant of the
// shader at every dispatch (lpv::util::params).
@group(0) @binding(11) var<uniform> bin_bases: array<vec4<f32>, 189>;
@group(0) @binding(12) var<storage, read_write> bin_transmittance: array<u32>;
// [light cell][axis]: pack2x16unorm(plane's position within the cell, coverage); what lpv.apply
// reads with Settings::lookup_surfaces.
@group(0) @binding(13) var<storage, read_write> surfaces: array<u32>;

// Rounded to the nearest unit; the conversion saturates, though the range leaves room for the
// largest sum a cell can collect (docs/technique.md).
fn add_fixed(i: u32, v: f32) {
    let q = i32(round(v * inject_params.units_per_cell_area));
    if q != 0 {
        atomicAdd(&geometry[i], q);
    }
}

fn unproject(ndc: vec3<f32>) -> vec3<f32> {
    return world_from_ndc(inject_params.world_from_clip, ndc);
}

fn geometry_index(k: vec3<u32>, res: u32) -> u32 {
    return k.x + res * (k.y + res * k.z);
}

// Surfels per thread along each axis: neighbouring surfels mostly fall into the same geometry
// cell, so a thread sums its block's surfels per cell in f32 and adds each run with one set of
// atomics (far fewer contended atomics, and one rounding per run).
const BLOCK: u32 = 4u;

// One surfel: its geometry cell (x < 0: none), blocking (Sh6 times w = area / h^2, at most
// SATURATING_WEIGHT) and albedo sums (albedo w, w; zero where unknown); its light-volume cell
// (x < 0: outside the light volume) and surface sums (w n_a^2, w n_a^2 f_a).
struct SurfelSums {
    cell: vec3<i32>,
    b: Sh6,
    albedo: vec4<f32>,
    light_cell: vec3<i32>,
    w: vec3<f32>,
    m: vec3<f32>,
}

fn no_surfel() -> SurfelSums {
    return SurfelSums(vec3<i32>(-1), Sh6(vec4<f32>(0.0), vec4<f32>(0.0)), vec4<f32>(0.0), vec3<i32>(-1), vec3<f32>(0.0), vec3<f32>(0.0));
}

// reference::geometry::SATURATING_WEIGHT: from this weight on one cell makes every face around
// it opaque (64/3 = 4 / (3/16), the least blocking of |n.w| per unit weight).
const SATURATING_WEIGHT: f32 = 21.333333333333332;

// Surfel `block` of the depth buffer read `downsample` texels at a time: the texel at the block's
// centre (rounded down and right) with the block's footprint (reference::geometry::
// surfel_block, surfel_from_block).
fn surfel_sums(block: vec2<u32>, size: vec2<u32>) -> SurfelSums {
    let none = no_surfel();
    let f = inject_params.downsample;
    let extent = min(vec2<u32>(f), size - block * f);
    let xy = block * f + extent / 2u;
    let d = textureLoad(depth, xy, 0);
    let raw_n = textureLoad(normal, xy, 0).xyz;
    if !(d < 1.0) || dot(raw_n, raw_n) == 0.0 {
        return none;
    }
    let n = normalize(raw_n);
    let g = inject_params.grid;
    let step = 2.0 * vec2<f32>(extent) / vec2<f32>(size);
    let ndc = texel_ndc(xy, size, d);
    // The point, its neighbours one block away in x and y at the same depth, and the view ray
    // (clip depth 0 to 0.5): one matrix product, the others by adding its columns.
    let m = inject_params.world_from_clip;
    let h = m * vec4<f32>(ndc, 1.0);
    let p = h.xyz / h.w;
    let hx = h + step.x * m[0];
    let hy = h + step.y * m[1];
    let near = h - d * m[2];
    let mid = near + 0.5 * m[2];
    let px = hx.xyz / hx.w;
    let py = hy.xyz / hy.w;
    let ray = normalize(mid.xyz / mid.w - near.xyz / near.w);
    // The block's footprint on the surface, capped at one texel by one cell diagonal per texel.
    let cross_section = abs(dot(cross(px - p, py - p), ray));
    let cap = sqrt(cross_section * f32(extent.x * extent.y)) * SQRT_3 * g.cell_size;
    let cosine = abs(dot(n, ray));
    let area = select(cap, cross_section / cosine, cosine * cap > cross_section);

    let k = vec3<i32>(floor((p - g.origin) / g.cell_size + 0.5));
    let res = i32(g.resolution + 1u);
    if any(k < vec3<i32>(0)) || any(k >= vec3<i32>(res)) {
        return none;
    }
    let weight = min(area / (g.cell_size * g.cell_size), SATURATING_WEIGHT);
    var b = sh6_project_abs_cosine(n);
    if SQUARED_COSINE {
        b = sh6_project_squared_cosine(n);
    }
    var albedo = vec4<f32>(0.0);
    let mode = inject_steer.albedo_mode;
    if mode != 0u {
        let texel = textureLoad(albedo_texels, xy, 0).rgb;
        if mode == 1u || max(texel.x, max(texel.y, texel.z)) > 0.0 {
            // An albedo is at most 1, which bounds the sums like the blocking's (sqrt(pi) >= 1).
            let rho = clamp(texel * inject_params.albedo_scale.rgb, vec3<f32>(0.0), vec3<f32>(1.0));
            albedo = vec4<f32>(rho * weight, weight);
        }
    }
    // The light-volume cell and the surface sums (reference::geometry::cell_surface_sums).
    let gl = (p - g.origin) / g.cell_size;
    let lc = floor(gl);
    var light_cell = vec3<i32>(lc);
    if any(lc < vec3<f32>(0.0)) || any(lc >= vec3<f32>(f32(g.resolution))) {
        light_cell = vec3<i32>(-1);
    }
    let wn = weight * n * n;
    return SurfelSums(k, Sh6(b.a * weight, b.b * weight), albedo, light_cell, wn, wn * (gl - lc));
}

fn flush(s: SurfelSums) {
    if s.cell.x < 0 {
        return;
    }
    let res = inject_params.grid.resolution + 1u;
    let cell = geometry_index(vec3<u32>(s.cell), res);
    let base = (inject_params.source_offset + cell) * 6u;
    add_fixed(base, s.b.a.x);
    add_fixed(base + 1u, s.b.a.y);
    add_fixed(base + 2u, s.b.a.z);
    add_fixed(base + 3u, s.b.a.w);
    add_fixed(base + 4u, s.b.b.x);
    add_fixed(base + 5u, s.b.b.y);
    let o = inject_params.albedo_offset + cell * 4u;
    add_fixed(o, s.albedo.x);
    add_fixed(o + 1u, s.albedo.y);
    add_fixed(o + 2u, s.albedo.z);
    add_fixed(o + 3u, s.albedo.w);
    if SURFACES && s.light_cell.x >= 0 {
        let n = inject_params.grid.resolution;
        let l = inject_params.surfaces_offset + geometry_index(vec3<u32>(s.light_cell), n) * 6u;
        add_fixed(l, s.w.x);
        add_fixed(l + 1u, s.w.y);
        add_fixed(l + 2u, s.w.z);
        add_fixed(l + 3u, s.m.x);
        add_fixed(l + 4u, s.m.y);
        add_fixed(l + 5u, s.m.z);
    }
}

@compute @workgroup_size(8, 8, 1)
fn inject(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(depth);
    let f = inject_params.downsample;
    let surfels = (size + vec2<u32>(f - 1u)) / f;
    let origin = id.xy * BLOCK;
    if any(origin >= surfels) {
        return;
    }
    var run = no_surfel();
    for (var dy = 0u; dy < BLOCK; dy++) {
        for (var dx = 0u; dx < BLOCK; dx++) {
            let b = origin + vec2<u32>(dx, dy);
            if any(b >= surfels) {
                continue;
            }
            let s = surfel_sums(b, size);
            if s.cell.x < 0 {
                continue;
            }
            if all(s.cell == run.cell) && (!SURFACES || all(s.light_cell == run.light_cell)) {
                run.b.a += s.b.a;
                run.b.b += s.b.b;
                run.albedo += s.albedo;
                run.w += s.w;
                run.m += s.m;
            } else {
                flush(run);
                run = s;
            }
        }
    }
    flush(run);
}

fn unit(axis: u32) -> vec3<f32> {
    return vec3<f32>(vec3<u32>(axis % 3u) == vec3<u32>(0u, 1u, 2u));
}

fn fixed_sh6(o: u32) -> Sh6 {
    let u = resolve_params.cell_areas_per_unit;
    let a = vec4<f32>(vec4<i32>(blocking[o], blocking[o + 1u], blocking[o + 2u], blocking[o + 3u])) * u;
    return Sh6(a, vec4<f32>(f32(blocking[o + 4u]) * u, f32(blocking[o + 5u]) * u, 0.0, 0.0));
}

fn sh6_dot(c: Sh6, w: Sh6) -> f32 {
    return dot(c.a, w.a) + dot(c.b.xy, w.b.xy);
}

// The blocking of the four geometry cells around a face (their SH6 summed), of one source.
fn corner_sum(source_offset: u32, corners: vec4<u32>) -> Sh6 {
    let c0 = fixed_sh6((source_offset + corners.x) * 6u);
    let c1 = fixed_sh6((source_offset + corners.y) * 6u);
    let c2 = fixed_sh6((source_offset + corners.z) * 6u);
    let c3 = fixed_sh6((source_offset + corners.w) * 6u);
    return Sh6(c0.a + c1.a + c2.a + c3.a, c0.b + c1.b + c2.b + c3.b);
}

fn albedo_at(cell: u32) -> vec4<f32> {
    let o = resolve_params.albedo_offset + cell * 4u;
    let v = vec4<i32>(blocking[o], blocking[o + 1u], blocking[o + 2u], blocking[o + 3u]);
    return vec4<f32>(v) * resolve_params.cell_areas_per_unit;
}

// The four geometry cells around the face on the minus side of cell id along axis.
fn face_corners(id: vec3<u32>, axis: u32) -> vec4<u32> {
    let res = resolve_params.grid.resolution + 1u;
    let u1 = vec3<u32>(unit(axis + 1u));
    let u2 = vec3<u32>(unit(axis + 2u));
    return vec4<u32>(
        geometry_index(id, res),
        geometry_index(id + u1, res),
        geometry_index(id + u2, res),
        geometry_index(id + u1 + u2, res),
    );
}

// Which of cell id's three minus faces (0 to n per axis) are faces of the volume: a cell at n
// along an axis holds only the face normal to it, the volume's plus boundary.
fn held_faces(id: vec3<u32>) -> vec3<bool> {
    let inside = id < vec3<u32>(resolve_params.grid.resolution);
    return vec3<bool>(inside.y && inside.z, inside.z && inside.x, inside.x && inside.y);
}

// The share of a sum c's blocking that the faces normal to `axis` take
// (reference::geometry::axis_share): sum A n_a^2 over the largest of the three axes'.
fn axis_share(c: Sh6, axis: u32) -> f32 {
    let q = vec3<f32>(sh6_dot(c, sh6_basis(vec3<f32>(1.0, 0.0, 0.0))), sh6_dot(c, sh6_basis(vec3<f32>(0.0, 1.0, 0.0))),
        sh6_dot(c, sh6_basis(vec3<f32>(0.0, 0.0, 1.0))));
    var f = max(8.0 * q - vec3<f32>(q.x + q.y + q.z), vec3<f32>(0.0));
    if SQUARED_COSINE {
        f = max(q, vec3<f32>(0.0));
    }
    let top = max(f.x, max(f.y, f.z));
    if top > 0.0 {
        return clamp(f[axis] / top, 0.0, 1.0);
    }
    return 1.0;
}

// projected_area for four bins at once: `g` indexes the first of their seven vec4.
fn projected_area4(c: Sh6, g: u32) -> vec4<f32> {
    let q = c.a.x * bin_bases[g] + c.a.y * bin_bases[g + 1u] + c.a.z * bin_bases[g + 2u] + c.a.w * bin_bases[g + 3u]
        + c.b.x * bin_bases[g + 4u] + c.b.y * bin_bases[g + 5u];
    if SQUARED_COSINE {
        return sqrt(max(c.a.x / SQUARED_COSINE_C0 * q, vec4<f32>(0.0)));
    }
    return q;
}

// The sweep bins' transmittance of the face on the minus side of cell id along axis: per bin
// direction w the largest blocking of any source, Q(w) / (4 |w.a|), as the five directions of
// resolve_face.
fn resolve_bins(id: vec3<u32>, axis: u32) {
    let corners = face_corners(id, axis);
    let res = resolve_params.grid.resolution + 1u;
    let per_source = res * res * res;
    // The first two sources (one RSM and the G-buffer: the common case) are summed once, any
    // further ones again per group of bins (so that no private array of maxima is needed).
    let c0 = corner_sum(0u, corners);
    var c1 = c0;
    if resolve_steer.source_count > 1u {
        c1 = corner_sum(per_source, corners);
    }
    let out = (face_index(resolve_params.grid, vec3<i32>(id)) * 3u + axis) * BINS / 2u;
    // Most faces have no surfel in their four cells (band 0 of a sum is sqrt(pi) times its
    // area, never negative): fully transmissive in every direction, no evaluation (measured:
    // the dispatch 1.22x faster on cornell_sun, lavapipe).
    var occupied = c0.a.x > 0.0 || c1.a.x > 0.0;
    for (var s = 2u; s < resolve_steer.source_count; s++) {
        occupied = occupied || corner_sum(s * per_source, corners).a.x > 0.0;
    }
    if !occupied {
        for (var b = 0u; b < BINS / 2u; b++) {
            bin_transmittance[out + b] = pack2x16unorm(vec2<f32>(1.0));
        }
        return;
    }
    let share0 = axis_share(c0, axis);
    let share1 = axis_share(c1, axis);
    // Four bins at a time (BINS is 4, 16 or 36); a group's last vec4 is their face scales.
    for (var b = 0u; b < BINS; b += 4u) {
        let g = (axis * 9u + b / 4u) * 7u;
        var blocked = max(share0 * projected_area4(c0, g), share1 * projected_area4(c1, g));
        for (var s = 2u; s < resolve_steer.source_count; s++) {
            let c = corner_sum(s * per_source, corners);
            blocked = max(blocked, axis_share(c, axis) * projected_area4(c, g));
        }
        let t = vec4<f32>(1.0) - clamp(bin_bases[g + 6u] * blocked, vec4<f32>(0.0), vec4<f32>(1.0));
        bin_transmittance[out + b / 2u] = pack2x16unorm(t.xy);
        bin_transmittance[out + b / 2u + 1u] = pack2x16unorm(t.zw);
    }
}

// The face on the minus side of the cell along `axis` (called with constant axes): its
// transmittance for the five directions of reference::geometry::blocking_directions, the
// largest blocking of any source (they see the same surfaces), and its albedo.
fn resolve_face(id: vec3<u32>, axis: u32) {
    let g = resolve_params.grid;
    let res = g.resolution + 1u;
    let per_source = res * res * res;
    let a = unit(axis);
    let e1 = unit(axis + 1u);
    let e2 = unit(axis + 2u);
    let corners = face_corners(id, axis);
    // Per direction w its basis and 1 / (4 w.a): the mean of the four corners over the face's
    // projected area.
    let w1 = normalize(a + 0.5 * e1);
    let w2 = normalize(a - 0.5 * e1);
    let w3 = normalize(a + 0.5 * e2);
    let w4 = normalize(a - 0.5 * e2);
    let basis0 = sh6_basis(a);
    let basis1 = sh6_basis(w1);
    let basis2 = sh6_basis(w2);
    let basis3 = sh6_basis(w3);
    let basis4 = sh6_basis(w4);
    let scale = vec4<f32>(0.25 / dot(w1, a), 0.25 / dot(w2, a), 0.25 / dot(w3, a), 0.25 / dot(w4, a));
    var straight = 0.0;
    var slanted = vec4<f32>(0.0);
    for (var s = 0u; s < resolve_steer.source_count; s++) {
        let c = corner_sum(s * per_source, corners);
        let share = axis_share(c, axis);
        straight = max(straight, 0.25 * share * projected_area(c, basis0));
        let b = vec4<f32>(projected_area(c, basis1), projected_area(c, basis2), projected_area(c, basis3), projected_area(c, basis4));
        slanted = max(slanted, share * b * scale);
    }
    let out = face_index(g, vec3<i32>(id)) * 15u + axis * 5u;
    transmittance[out] = 1.0 - clamp(straight, 0.0, 1.0);
    let t = vec4<f32>(1.0) - clamp(slanted, vec4<f32>(0.0), vec4<f32>(1.0));
    transmittance[out + 1u] = t.x;
    transmittance[out + 2u] = t.y;
    transmittance[out + 3u] = t.z;
    transmittance[out + 4u] = t.w;
    let sum = albedo_at(corners.x) + albedo_at(corners.y) + albedo_at(corners.z) + albedo_at(corners.w);
    var rgb = vec3<f32>(0.0);
    if sum.w > 0.0 {
        rgb = sum.rgb / sum.w;
    }
    face_albedo[face_index(g, vec3<i32>(id)) * 3u + axis] = vec4<f32>(rgb, 0.0);
}

// The surfaces of light cell id (reference::geometry::resolve_cell_surfaces): per axis the
// source with the largest W_a, its plane M_a / W_a and coverage min(W_a, 1).
fn resolve_surfaces(id: vec3<u32>) {
    let n = resolve_params.grid.resolution;
    let cell = geometry_index(id, n);
    let u = resolve_params.cell_areas_per_unit;
    var best = vec3<f32>(0.0);
    var plane = vec3<f32>(0.0);
    for (var s = 0u; s < resolve_steer.source_count; s++) {
        let o = resolve_params.surfaces_offset + (s * n * n * n + cell) * 6u;
        let w = vec3<f32>(vec3<i32>(blocking[o], blocking[o + 1u], blocking[o + 2u])) * u;
        let m = vec3<f32>(vec3<i32>(blocking[o + 3u], blocking[o + 4u], blocking[o + 5u])) * u;
        let better = w > best;
        plane = select(plane, clamp(m / max(w, vec3<f32>(1e-30)), vec3<f32>(0.0), vec3<f32>(1.0)), better);
        best = select(best, w, better);
    }
    for (var axis = 0u; axis < 3u; axis++) {
        surfaces[cell * 3u + axis] = pack2x16unorm(vec2<f32>(plane[axis], min(best[axis], 1.0)));
    }
}

@compute @workgroup_size(4, 4, 4)
fn resolve(@builtin(global_invocation_id) id: vec3<u32>) {
    // Cells 0 to n: a cell at n along an axis holds only the face normal to it, the volume's
    // plus boundary, whose four corners lie in the geometry volume's (n + 1)^3 cells.
    if any(id > vec3<u32>(resolve_params.grid.resolution)) {
        return;
    }
    let holds = held_faces(id);
    if SURFACES && all(id < vec3<u32>(resolve_params.grid.resolution)) {
        resolve_surfaces(id);
    }
    for (var axis = 0u; axis < 3u; axis++) {
        if holds[axis] {
            resolve_face(id, axis);
        } else {
            // Not a face of the volume: fully transmissive, no albedo (as the CPU reference).
            let out = face_index(resolve_params.grid, vec3<i32>(id)) * 15u + axis * 5u;
            for (var k = 0u; k < 5u; k++) {
                transmittance[out + k] = 1.0;
            }
            face_albedo[face_index(resolve_params.grid, vec3<i32>(id)) * 3u + axis] = vec4<f32>(0.0);
        }
    }
}

// lpv.geometry_resolve, second dispatch with the sweep transport: the bins' transmittance of
// every face (reference::sweep::bin_transmittance), fully transmissive where a cell holds no
// face of the volume. Its own entry point, so that the propagation transport's resolve is the
// same shader as before.
@compute @workgroup_size(4, 4, 4)
fn resolve_sweep_bins(@builtin(global_invocation_id) id: vec3<u32>) {
    if any(id > vec3<u32>(resolve_params.grid.resolution)) {
        return;
    }
    let holds = held_faces(id);
    for (var axis = 0u; axis < 3u; axis++) {
        if holds[axis] {
            resolve_bins(id, axis);
        } else {
            let out = (face_index(resolve_params.grid, vec3<i32>(id)) * 3u + axis) * BINS / 2u;
            for (var b = 0u; b < BINS / 2u; b++) {
                bin_transmittance[out + b] = pack2x16unorm(vec2<f32>(1.0));
            }
        }
    }
}
