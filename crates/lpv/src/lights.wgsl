// lpv.lights: small point lights cached in the volume (N.5.6.1), added to the propagated sum.
// Each light adds, to every cell it reaches, the mean over the cell of its radiance's SH vector,
// I W(r) / r^2 Y(w) (W the range window, w the direction of travel), integrated about the light
// with a fixed rule: 2 P rays (a spherical Fibonacci set of P = 16, 32, 64 or 128 directions,
// the fewest with P >= 32 (R / h)^2, and their antipodes) of 8 distances stratified by W. CPU reference and derivation: reference::lights. Prepended: sh.wgsl and
// atomic_f32.wgsl.
//
// One workgroup per light (the lights are instanced: one dispatch for all). Its 64 threads march
// the rays in turn, counting the samples per cell of the light's footprint (at most 6^3 cells, the
// corner of floor(2 R / h) + 2 a side that its ball touches: a range
// of at most two cells) in workgroup memory, fixed point; then each footprint cell's share is
// scaled by the light's colour and added to the sum with compare-exchange loops on f32 bits.
// `resolve` writes the sum into the volume textures again.

struct LightsParams {
    grid: Grid,
    // A ring volume's hole (reference::cascade): lights whose position it holds are skipped.
    hole: Grid,
    has_hole: u32,
    count: u32,
    // Workgroups along x of the dispatch; the rest go along y.
    columns: u32,
    // Cells along its normal m that slot m's share of a sample is stored from the sample: how
    // far in front of a surface of normal m lpv.apply's read weights lie on average
    // (reference::lights::read_centroid_cells, rule_axes_shape).
    axes_shift: f32,
    // Distances of the 8 shells as fractions of the range.
    shells: array<vec4<f32>, 2>,
    // The direction sets of 16, 32, 64 and 128 directions one after another, whose antipodes
    // are the other rays (w unused).
    directions: array<vec4<f32>, 240>,
}

// lpv::CachedLight; the cache holds point lights only (the cone is not read).
struct CachedLight {
    position: vec3<f32>,
    range: f32,
    intensity: vec3<f32>,
    cos_inner: f32,
    direction: vec3<f32>,
    cos_outer: f32,
}

@group(0) @binding(0) var<storage, read> params: LightsParams;
@group(0) @binding(1) var<storage, read> lights: array<CachedLight>;
// The propagated sum, [channel][cell][4] f32 (the transports' accum), as bits.
@group(0) @binding(2) var<storage, read_write> volume: array<atomic<u32>>;
@group(0) @binding(3) var out_r: texture_storage_3d<rgba16float, write>;
@group(0) @binding(4) var out_g: texture_storage_3d<rgba16float, write>;
@group(0) @binding(5) var out_b: texture_storage_3d<rgba16float, write>;
@group(0) @binding(6) var out_l: texture_storage_3d<rgba16float, write>;

override LUMINANCE_VOLUME: bool = false;

const SIDE: u32 = 6u;
const THREADS: u32 = 64u;
const SHELLS: u32 = 8u;
// Fixed point of the per-cell sums of Y(w) / samples: |sum| <= SH_C1 < 0.5, far from 2^31.
const UNIT: f32 = 268435456.0;
const WINDOW_MEAN: f32 = 0.8;

var<workgroup> shape: array<atomic<i32>, 864>;
// The irradiance-by-axis shape (reference::lights::rule_axes_shape): per footprint cell the six
// slots +x, -x, +y, -y, +z, -z of sum max(0, -w.m) / samples, fixed point (at most 1 a slot).
// Slot m's footprint is the light's ball moved by axes_shift cells along m: a cube of the same
// side with its own lowest cell (axes_base).
var<workgroup> axes_shape: array<atomic<i32>, 1296>;

// The transports' sum: the SH volume's three channels, then the irradiance by axis (sweep.wgsl,
// CUBE_SLOTS slabs of rgb(a) f32 per cell).
override AXES: bool = false;

fn in_footprint(c: vec3<i32>, side: u32) -> bool {
    return all(c >= vec3<i32>(0)) && all(c < vec3<i32>(i32(side)));
}

fn footprint_index(c: vec3<i32>, side: u32) -> u32 {
    return u32(c.x) + side * (u32(c.y) + side * u32(c.z));
}

// `count` of the light's `samples` samples, of direction w, in cell `c` of a footprint of
// `side`^3 cells.
fn add_run(c: vec3<i32>, count: u32, w: vec3<f32>, side: u32, samples: f32) {
    if count == 0u || !in_footprint(c, side) {
        return;
    }
    let i = footprint_index(c, side) * 4u;
    let q = round(sh_basis(w) * (f32(count) * UNIT / samples));
    atomicAdd(&shape[i], i32(q.x));
    atomicAdd(&shape[i + 1u], i32(q.y));
    atomicAdd(&shape[i + 2u], i32(q.z));
    atomicAdd(&shape[i + 3u], i32(q.w));
}

// `count` samples' share `share` (|w_i|) of slot `slot`, in cell `c` of that slot's footprint.
fn add_axes_run(slot: u32, c: vec3<i32>, count: u32, share: f32, side: u32, samples: f32) {
    if count == 0u || !in_footprint(c, side) {
        return;
    }
    atomicAdd(&axes_shape[footprint_index(c, side) * 6u + slot], i32(round(share * (f32(count) * UNIT / samples))));
}

// The normal of slot `slot` (+x, -x, +y, -y, +z, -z).
fn slot_normal(slot: u32) -> vec3<f32> {
    var m = vec3<f32>(0.0);
    m[slot / 2u] = select(1.0, -1.0, (slot & 1u) == 1u);
    return m;
}

// The lowest cell of slot `slot`'s footprint.
fn axes_base(light: CachedLight, slot: u32) -> vec3<i32> {
    let g = params.grid;
    return grid_cell_of(g, light.position + params.axes_shift * g.cell_size * slot_normal(slot) - vec3<f32>(light.range));
}

@compute @workgroup_size(64, 1, 1)
fn inject_lights(@builtin(workgroup_id) wg: vec3<u32>, @builtin(local_invocation_index) t: u32) {
    let index = wg.x + wg.y * params.columns;
    if index >= params.count {
        return;
    }
    let light = lights[index];
    let g = params.grid;
    let base = grid_cell_of(g, light.position - vec3<f32>(light.range));
    // The cells the light's ball touches per axis, floor(2 R / h) + 2 (its samples lie within
    // 0.97 R of it): the footprint's used corner, zeroed and read alone.
    let side = min(u32(floor(2.0 * light.range / g.cell_size)) + 2u, SIDE);
    let used = side * side * side;
    for (var i = t; i < used * 4u; i += THREADS) {
        atomicStore(&shape[i], 0);
    }
    if AXES {
        for (var i = t; i < used * 6u; i += THREADS) {
            atomicStore(&axes_shape[i], 0);
        }
    }
    workgroupBarrier();
    // The direction set: P >= 32 (R / h)^2 (reference::lights::direction_pairs_for).
    let need = 32.0 * (light.range / g.cell_size) * (light.range / g.cell_size);
    var pairs = 128u;
    var first = 112u;
    if need <= 16.0 {
        pairs = 16u;
        first = 0u;
    } else if need <= 32.0 {
        pairs = 32u;
        first = 16u;
    } else if need <= 64.0 {
        pairs = 64u;
        first = 48u;
    }
    let samples = f32(SHELLS * 2u * pairs);
    for (var ray = t; ray < 2u * pairs; ray += THREADS) {
        let pair = params.directions[first + ray % pairs].xyz;
        let w = select(pair, -pair, ray >= pairs);
        var run = vec3<i32>(-1);
        var count = 0u;
        // The three slots light along w reaches (normal -sign(w_i) e_i), each its own run of
        // cells along the ray in its own footprint.
        let slots = vec3<u32>(0u, 2u, 4u) + vec3<u32>(w > vec3<f32>(0.0));
        var axes_runs = array<vec3<i32>, 3>(vec3<i32>(-1), vec3<i32>(-1), vec3<i32>(-1));
        var axes_counts = vec3<u32>(0u);
        var bases = array<vec3<i32>, 3>(vec3<i32>(0), vec3<i32>(0), vec3<i32>(0));
        if AXES {
            for (var i = 0u; i < 3u; i++) {
                bases[i] = axes_base(light, slots[i]);
            }
        }
        for (var s = 0u; s < SHELLS; s++) {
            let x = light.position + w * (light.range * params.shells[s / 4u][s % 4u]);
            let c = grid_cell_of(g, x) - base;
            if any(c != run) {
                add_run(run, count, w, side, samples);
                run = c;
                count = 0u;
            }
            count += 1u;
            if AXES {
                for (var i = 0u; i < 3u; i++) {
                    let a = grid_cell_of(g, x + params.axes_shift * g.cell_size * slot_normal(slots[i])) - bases[i];
                    if any(a != axes_runs[i]) {
                        add_axes_run(slots[i], axes_runs[i], axes_counts[i], abs(w[i]), side, samples);
                        axes_runs[i] = a;
                        axes_counts[i] = 0u;
                    }
                    axes_counts[i] += 1u;
                }
            }
        }
        add_run(run, count, w, side, samples);
        if AXES {
            for (var i = 0u; i < 3u; i++) {
                add_axes_run(slots[i], axes_runs[i], axes_counts[i], abs(w[i]), side, samples);
            }
        }
    }
    workgroupBarrier();
    if params.has_hole != 0u && grid_contains(params.hole, grid_cell_of(params.hole, light.position)) {
        return;
    }
    let h = g.cell_size;
    let scale = light.intensity * (4.0 * PI * WINDOW_MEAN * light.range / (h * h * h * UNIT));
    for (var i = t; i < used; i += THREADS) {
        let q = vec4<f32>(
            f32(atomicLoad(&shape[4u * i])),
            f32(atomicLoad(&shape[4u * i + 1u])),
            f32(atomicLoad(&shape[4u * i + 2u])),
            f32(atomicLoad(&shape[4u * i + 3u])),
        );
        let cell = base + footprint_cell(i, side);
        if !grid_contains(g, cell) {
            continue;
        }
        if all(q == vec4<f32>(0.0)) {
            continue;
        }
        let o = grid_index(g, cell) * 4u;
        for (var ch = 0u; ch < 3u; ch++) {
            let v = q * scale[ch];
            let oc = o + ch * g.cell_count * 4u;
            atomic_add_f32(oc, v.x);
            atomic_add_f32(oc + 1u, v.y);
            atomic_add_f32(oc + 2u, v.z);
            atomic_add_f32(oc + 3u, v.w);
        }
    }
    if AXES {
        for (var j = t; j < used * 6u; j += THREADS) {
            let m = f32(atomicLoad(&axes_shape[j]));
            if m == 0.0 {
                continue;
            }
            let slot = j % 6u;
            let cell = axes_base(light, slot) + footprint_cell(j / 6u, side);
            if !grid_contains(g, cell) {
                continue;
            }
            let at = (3u * g.cell_count + grid_index(g, cell) + slot * g.cell_count) * 4u;
            atomic_add_f32(at, m * scale.x);
            atomic_add_f32(at + 1u, m * scale.y);
            atomic_add_f32(at + 2u, m * scale.z);
        }
    }
}

// Cell `i` of a footprint of `side`^3 cells, from its lowest.
fn footprint_cell(i: u32, side: u32) -> vec3<i32> {
    return vec3<i32>(vec3<u32>(i % side, (i / side) % side, i / (side * side)));
}

fn load_sh(i: u32) -> vec4<f32> {
    return bitcast<vec4<f32>>(vec4<u32>(
        atomicLoad(&volume[i]),
        atomicLoad(&volume[i + 1u]),
        atomicLoad(&volume[i + 2u]),
        atomicLoad(&volume[i + 3u]),
    ));
}

// The sum, lights included, into the filterable textures (as the transports' last step does).
@compute @workgroup_size(8, 4, 2)
fn resolve(@builtin(global_invocation_id) id: vec3<u32>) {
    let g = params.grid;
    if any(id >= vec3<u32>(g.resolution)) {
        return;
    }
    let o = grid_index(g, vec3<i32>(id)) * 4u;
    let r = load_sh(o);
    let gr = load_sh(o + 4u * g.cell_count);
    let b = load_sh(o + 8u * g.cell_count);
    textureStore(out_r, id, r);
    textureStore(out_g, id, gr);
    textureStore(out_b, id, b);
    if LUMINANCE_VOLUME {
        textureStore(out_l, id, LUMINANCE.r * r + LUMINANCE.g * gr + LUMINANCE.b * b);
    }
}
