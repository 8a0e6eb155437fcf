// lpv.propagate with the sweep transport: light carried along 6 K^2 direction bins, slice by
// slice along each bin's dominant axis, and accumulated into the SH volume. Prepended: sh.wgsl.
// CPU reference: reference::sweep::sweep (the quantities of each bin are derived there and in
// docs/technique.md, "Sweep transport").
//
// One dispatch per axis a and slice t (3 n in all, the step uniform at a dynamic offset): a
// thread per cell (i, j) of the slice does the plus face's bins at slice t and the minus face's
// at slice n - 1 - t. Every bin's radiance of the previous slice is read back at the bin's
// shift by bilinear interpolation (the ping-pong state, [sign][bin][(n + 2)^2] rgb), what
// arrives is added to the cell's SH (accum, whose first write is the injected volume plus it),
// and what leaves, the arriving radiance times the downstream face's transmittance plus the
// cell's own emission, is written for the next slice.

// Bins per cube-face side; K^2 per face.
override K: u32 = 4u;
// Multiply what leaves a cell by the transmittance of the face it crosses (lpv.geometry_resolve).
override OCCLUSION: bool = false;
// The resolve also writes the luminance volume (what lpv.apply's dampening reads).
override LUMINANCE_VOLUME: bool = false;
// The resolve blends the sum with the history of earlier frames (Settings::temporal_window),
// and the carry is dithered (`dither`).
override TEMPORAL: bool = false;

// One bin: int_bin Y(w) dw; cells moved along e1, e2 per cell along the axis; 1 / int_bin
// |w.a| dw; the bin's slot in the plus face's transmittance (reference::sweep::transmittance_slot).
struct Bin {
    basis: vec4<f32>,
    shift: vec2<f32>,
    inv_projected: f32,
    slot: u32,
}

// Where a bin's square lies (sweep.rs BinShape): the unit direction of its centre and the sine
// of the largest angle from it to a corner; u0, u1, v0, v1 on its cube face.
struct BinShape {
    cone: vec4<f32>,
    square: vec4<f32>,
}

struct SweepParams {
    grid: Grid,
    // x: this frame's phase of the dither (reference::sweep::dither), added to the slice step
    // and the bin's index.
    phase: vec4<u32>,
    bins: array<Bin, 216>,
    shapes: array<BinShape, 216>,
}

// The resolve's blend (reference::sweep::temporal_blend): the previous volume is read at each
// cell plus `offset` (cells), and `alpha` of the difference to this frame's sum is added; 1:
// this frame alone.
struct Temporal {
    offset: vec3<f32>,
    alpha: f32,
}

struct SweepStep {
    axis: u32,
    t: u32,
    _pad0: u32,
    _pad1: u32,
}

// The flux a cell of injected SH radiance l (one channel; |l1| = band1) emits into a bin of
// basis `basis` (reference::sweep::emitted_into): alpha of a clamped cosine lobe about l1's
// direction and 1 - alpha of a constant, with l's bands 0 and 1.
fn emitted_into(l: vec4<f32>, band1: f32, basis: vec4<f32>) -> f32 {
    if l.x <= 0.0 || band1 == 0.0 {
        return dot(l, basis);
    }
    let alpha = min(band1 / (1.1547005383792515 * l.x), 1.0);
    let along = dot(l.yzw, basis.yzw) / (SH_C1 * band1);
    return (1.0 - alpha) * l.x * basis.x + alpha * 4.0 * SH_C0 * l.x * max(along, 0.0);
}

@group(0) @binding(0) var<storage, read> params: SweepParams;
// The same buffer as a uniform buffer, read only for its bin table (`bins`, `shapes`) at indices
// that depend on the slice's axis: lavapipe loads a uniform value once for all lanes where a
// storage load costs a load per lane (reading the table from storage cost 115 to 150 of
// lpv.propagate's 660 ms there, docs/results.md). Nothing at a constant offset of it steers a branch, which lavapipe
// would otherwise compile into a variant of the shader at every dispatch (lpv::util::params).
@group(0) @binding(16) var<uniform> table: SweepParams;
@group(0) @binding(1) var<storage, read> slice_step: SweepStep;
// [channel][cell] f32 SH: the injected volume, and the sum the sweep adds to.
@group(0) @binding(2) var<storage, read> injected: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> accum: array<vec4<f32>>;
// The ping-pong state, three f32 per bin and cell (rgb; a load of a vec4 costs a fourth scalar
// on a SIMD-on-CPU driver such as lavapipe, where three of the carry's four bilinear reads took
// 250 of lpv.propagate's 850 ms, docs/results.md).
@group(0) @binding(4) var<storage, read> previous: array<f32>;
@group(0) @binding(5) var<storage, read_write> next: array<f32>;
// [face cell][axis][K^2] (reference::sweep::BinTransmittance), unorm16, two per u32.
@group(0) @binding(6) var<storage, read> transmittance: array<u32>;
// [face cell][axis][5], lpv.geometry_resolve's face transmittance: slot 0, straight through,
// for the faces a slanted beam crosses sideways.
@group(0) @binding(11) var<storage, read> faces: array<f32>;
@group(0) @binding(7) var out_r: texture_storage_3d<rgba16float, write>;
@group(0) @binding(8) var out_g: texture_storage_3d<rgba16float, write>;
@group(0) @binding(9) var out_b: texture_storage_3d<rgba16float, write>;
@group(0) @binding(10) var out_l: texture_storage_3d<rgba16float, write>;
// The resolve's own: the blend, the history it reads and the one it writes ([channel][cell]
// f32 SH, as accum).
@group(0) @binding(12) var<storage, read> temporal: Temporal;
@group(0) @binding(13) var<storage, read> history_in: array<vec4<f32>>;
@group(0) @binding(14) var<storage, read_write> history_out: array<vec4<f32>>;
// The resolve_cube's: the irradiance by axis (CUBE_SLOTS slabs of n cells along z, rgb).
@group(0) @binding(15) var out_cube: texture_storage_3d<rgba16float, write>;

// The irradiance by axis (the ambient cube; reference::sweep::AxisIrradiance) follows the three
// SH channels in accum and the history: [slot][cell] rgb(a) f32, slots +x, -x, +y, -y, +z, -z,
// the irradiance on a surface of that normal, from the bins' radiance with the exact clamped
// cosine (each bin lies on one side of every axis plane: k is even).
const CUBE_SLOTS: u32 = 6u;

// The cell at slice s along axis and (i, j) along e1, e2 (-1 to n: the border too).
fn cell_at_signed(axis: u32, s: u32, ij: vec2<i32>) -> vec3<i32> {
    var c = vec3<i32>(0);
    c[axis] = i32(s);
    c[(axis + 1u) % 3u] = ij.x;
    c[(axis + 2u) % 3u] = ij.y;
    return c;
}

// The straight-through transmittance of the face on the minus side of cell c along axis; open
// outside the volume (c past 0 to n on an axis), where no geometry is.
fn straight(c: vec3<i32>, axis: u32) -> f32 {
    if any(c < vec3<i32>(0)) || any(c > vec3<i32>(i32(params.grid.resolution))) {
        return 1.0;
    }
    return faces[face_index(params.grid, c) * 15u + axis * 5u];
}

// The straight-through transmittance of the faces along `axis` between the cells two and one
// before c, one before and c, c and one after, one after and two after.
fn crossed_faces(c: vec3<i32>, axis: u32) -> vec4<f32> {
    let e = unit_i(axis);
    return vec4<f32>(straight(c - e, axis), straight(c, axis), straight(c + e, axis), straight(c + 2 * e, axis));
}

// What crossing from the column `dx` cells away (-2 to 2) to the cell's own lets through.
fn column_transmittance(f: vec4<f32>, dx: i32) -> f32 {
    var t = 1.0;
    if dx <= -1 {
        t *= f.y;
    }
    if dx <= -2 {
        t *= f.x;
    }
    if dx >= 1 {
        t *= f.z;
    }
    if dx >= 2 {
        t *= f.w;
    }
    return t;
}

// The carry's dither at step phase `q` (reference::sweep::dither): offsets of -3/8, 3/8, -1/8,
// 1/8 cells across e1 and -1/8, 1/8, 3/8, -3/8 across e2, in turn from slice to slice, so that
// the bilinear weights' fractions take four evenly spaced values whatever the bin's shift.
fn dither(q: u32) -> vec2<f32> {
    let ph = q & 3u;
    let u = select(-1.0, 1.0, (ph & 1u) == 1u) * select(3.0, 1.0, ph >= 2u);
    let v = select(-1.0, 1.0, ph == 1u || ph == 2u) * select(1.0, 3.0, ph >= 2u);
    return vec2<f32>(u, v) * 0.125;
}

fn unit_i(axis: u32) -> vec3<i32> {
    return vec3<i32>(vec3<u32>(axis) == vec3<u32>(0u, 1u, 2u));
}

// The state of bin b (index within its face and sign) at (x, y) of the previous slice, over
// the slice and a border of one cell (-1 to n), zero beyond.
fn state_at(base: u32, x: i32, y: i32) -> vec3<f32> {
    let n = i32(params.grid.resolution);
    if x < -1 || y < -1 || x > n || y > n {
        return vec3<f32>(0.0);
    }
    let i = 3u * (base + u32((x + 1) + (n + 2) * (y + 1)));
    return vec3<f32>(previous[i], previous[i + 1u], previous[i + 2u]);
}

// reference::sweep::square_share: the area of {(s, t) in [0, 1]^2 : a + b s + c t > 0}.
fn square_share(a0: f32, b0: f32, c0: f32) -> f32 {
    let a = a0 + min(b0, 0.0) + min(c0, 0.0);
    let b = max(abs(b0), abs(c0));
    let c = min(abs(b0), abs(c0));
    if a >= 0.0 && a + b + c > 0.0 {
        return 1.0;
    }
    if a + b + c <= 0.0 {
        return 0.0;
    }
    if c <= 1e-3 * b {
        let m = a + 0.5 * c;
        return (max(m + b, 0.0) - max(m, 0.0)) / b;
    }
    let r = max(vec4<f32>(a + b + c, a + b, a + c, a), vec4<f32>(0.0));
    let q = 0.5 * r * r;
    return clamp((q.x - q.y - q.z + q.w) / (b * c), 0.0, 1.0);
}

// reference::sweep::unoccluded_share: the part of bin i's square, by area on its cube face,
// where n . w > 0 (world xyz; u = n / |n|). The bin's cone settles most bins at once.
fn unoccluded_share(i: u32, axis: u32, s: f32, n: vec3<f32>, u: vec3<f32>) -> f32 {
    if all(n == vec3<f32>(0.0)) {
        return 0.5;
    }
    let cone = table.shapes[i].cone;
    let along = dot(u, cone.xyz);
    if along >= cone.w {
        return 1.0;
    }
    if along <= -cone.w {
        return 0.0;
    }
    let sq = table.shapes[i].square;
    let g = vec3<f32>(n[axis] * s, n[(axis + 1u) % 3u], n[(axis + 2u) % 3u]);
    return square_share(g.x + g.y * sq.x + g.z * sq.z, g.y * (sq.y - sq.x), g.z * (sq.w - sq.z));
}

@compute @workgroup_size(64, 1, 1)
fn sweep_slice(@builtin(global_invocation_id) gid: vec3<u32>) {
    let n = params.grid.resolution;
    // The slice and its border of one cell, one thread per cell in rows of n + 2 (a flat
    // dispatch: square workgroups over n + 2 cells would leave a third of their threads idle):
    // the dither moves light out across the volume's sides and back
    // (reference::sweep::sweep_along); the border receives nothing.
    if gid.x >= (n + 2u) * (n + 2u) {
        return;
    }
    let id = vec2<u32>(gid.x % (n + 2u), gid.x / (n + 2u));
    let ij = vec2<i32>(id.xy) - vec2<i32>(1);
    let inside = all(ij >= vec2<i32>(0)) && all(ij < vec2<i32>(i32(n)));
    let count = params.grid.cell_count;
    let slice = (n + 2u) * (n + 2u);
    let axis = slice_step.axis;
    let kk = K * K;
    for (var side = 0u; side < 2u; side++) {
        let s = select(n - 1u - slice_step.t, slice_step.t, side == 0u);
        let cell = cell_at_signed(axis, s, ij);
        let o = grid_index(params.grid, clamp(cell, vec3<i32>(0), vec3<i32>(i32(n) - 1)));
        var inj_r = vec4<f32>(0.0);
        var inj_g = vec4<f32>(0.0);
        var inj_b = vec4<f32>(0.0);
        if inside {
            inj_r = injected[o];
            inj_g = injected[o + count];
            inj_b = injected[o + 2u * count];
        }
        let band1 = vec3<f32>(length(inj_r.yzw), length(inj_g.yzw), length(inj_b.yzw));
        // The way the cell's injected light faces (world xyz): its band-1 parts summed over the
        // channels (reference::sweep::own_light_unoccluded_share).
        let band1_sum = (inj_r + inj_g + inj_b).yzw;
        let facing = vec3<f32>(band1_sum.z, band1_sum.x, band1_sum.y);
        let facing_unit = facing / max(length(facing), 1e-30);
        // The face light leaves this cell through belongs to the cell on its plus side.
        var owner = cell;
        if side == 0u {
            owner[axis] += 1;
        }
        let slots = (face_index(params.grid, owner) * 3u + axis) * kk;
        // The faces between the columns (rows) two cells on either side along e1 (e2) and this
        // cell's: what the bilinear read takes from another column or row crossed them.
        var faces1 = vec4<f32>(1.0);
        var faces2 = vec4<f32>(1.0);
        if OCCLUSION {
            faces1 = crossed_faces(cell, (axis + 1u) % 3u);
            faces2 = crossed_faces(cell, (axis + 2u) % 3u);
        }
        var acc_r = vec4<f32>(0.0);
        var acc_g = vec4<f32>(0.0);
        var acc_b = vec4<f32>(0.0);
        // The irradiance by axis this face's bins give: along the sweep's axis, where all of
        // them travel one way, one slot (the normal facing them); along e1 and e2 the slots
        // of both signs (p: the normal +e, m: -e).
        let e1 = (axis + 1u) % 3u;
        let e2 = (axis + 2u) % 3u;
        var e_a = vec3<f32>(0.0);
        var e_1p = vec3<f32>(0.0);
        var e_1m = vec3<f32>(0.0);
        var e_2p = vec3<f32>(0.0);
        var e_2m = vec3<f32>(0.0);
        for (var b = 0u; b < kk; b++) {
            let bin = table.bins[(axis * 2u + side) * kk + b];
            let base = (side * kk + b) * slice;
            var arriving = vec3<f32>(0.0);
            if slice_step.t > 0u {
                // Bilinear at (i, j) - shift - dither: a constant offset and weights per bin.
                var p = vec2<f32>(ij) - bin.shift;
                if TEMPORAL {
                    p -= dither(slice_step.t + params.phase.x + b);
                }
                let p0 = floor(p);
                let f = p - p0;
                let x0 = i32(p0.x);
                let y0 = i32(p0.y);
                let dx = x0 - ij.x;
                let dy = y0 - ij.y;
                let tx = vec2<f32>(column_transmittance(faces1, dx), column_transmittance(faces1, dx + 1));
                let ty = vec2<f32>(column_transmittance(faces2, dy), column_transmittance(faces2, dy + 1));
                arriving = (1.0 - f.y) * ty.x * ((1.0 - f.x) * tx.x * state_at(base, x0, y0) + f.x * tx.y * state_at(base, x0 + 1, y0))
                    + f.y * ty.y * ((1.0 - f.x) * tx.x * state_at(base, x0, y0 + 1) + f.x * tx.y * state_at(base, x0 + 1, y0 + 1));
            }
            acc_r += bin.basis * arriving.r;
            acc_g += bin.basis * arriving.g;
            acc_b += bin.basis * arriving.b;
            var leaving = 1.0;
            if OCCLUSION && inside {
                let i = slots + bin.slot;
                leaving = unpack2x16unorm(transmittance[i / 2u])[i % 2u];
            }
            let emitted = vec3<f32>(emitted_into(inj_r, band1.x, bin.basis), emitted_into(inj_g, band1.y, bin.basis),
                emitted_into(inj_b, band1.z, bin.basis)) * bin.inv_projected;
            // The cell's own light crosses its first face unoccluded in the part of the bin its
            // injected light faces (its surfaces lie behind it); the rest crosses it like what
            // arrived (reference::sweep::own_light_unoccluded_share).
            let share = unoccluded_share((axis * 2u + side) * kk + b, axis, 1.0 - 2.0 * f32(side), facing, facing_unit);
            let nv = leaving * arriving + (share + (1.0 - share) * leaving) * emitted;
            let ni = 3u * (base + gid.x);
            next[ni] = nv.x;
            next[ni + 1u] = nv.y;
            next[ni + 2u] = nv.z;
            // What reaches a surface in this cell from this bin: what arrived, and the cell's own
            // light in the bin (its flux over the bin's solid angle, its mean radiance: `emitted`
            // times projected / solid angle, the solid angle basis.x / SH_C0), times
            // int_bin max(0, -w.m) dw for each axis normal m (reference::sweep::axis_weights).
            let l = arriving + emitted * (SH_C0 / (bin.basis.x * bin.inv_projected));
            // int_bin w dw in world xyz (the band-1 basis is SH_C1 (y, z, x) of it).
            let iw = vec3<f32>(bin.basis.w, bin.basis.y, bin.basis.z) / SH_C1;
            e_a += l * abs(iw[axis]);
            e_1p += l * max(-iw[e1], 0.0);
            e_1m += l * max(iw[e1], 0.0);
            e_2p += l * max(-iw[e2], 0.0);
            e_2m += l * max(iw[e2], 0.0);
        }
        if !inside {
            continue;
        }
        // The sum starts as the injected volume: the first visit of a cell (along x, by the
        // side whose slice reaches it first; in the middle slice of an odd n the plus side,
        // which runs first) writes injected + what arrived, every later visit adds.
        let later = n - 1u - slice_step.t;
        let first = axis == 0u && (slice_step.t < later || (slice_step.t == later && side == 0u));
        // Slot 2 i is the normal +e_i, 2 i + 1 the normal -e_i; the plus face's light travels
        // along +a and reaches the normal -a, the minus face's the normal +a.
        let c0 = o + 3u * count;
        let slot_a = c0 + (2u * axis + select(0u, 1u, side == 0u)) * count;
        let slot_1 = c0 + 2u * e1 * count;
        let slot_2 = c0 + 2u * e2 * count;
        if first {
            accum[o] = inj_r + acc_r;
            accum[o + count] = inj_g + acc_g;
            accum[o + 2u * count] = inj_b + acc_b;
            // The first visit is along x: its other x slot starts at zero too.
            accum[c0 + (2u * axis + select(1u, 0u, side == 0u)) * count] = vec4<f32>(0.0);
            accum[slot_a] = vec4<f32>(e_a, 0.0);
            accum[slot_1] = vec4<f32>(e_1p, 0.0);
            accum[slot_1 + count] = vec4<f32>(e_1m, 0.0);
            accum[slot_2] = vec4<f32>(e_2p, 0.0);
            accum[slot_2 + count] = vec4<f32>(e_2m, 0.0);
        } else {
            accum[o] += acc_r;
            accum[o + count] += acc_g;
            accum[o + 2u * count] += acc_b;
            accum[slot_a] += vec4<f32>(e_a, 0.0);
            accum[slot_1] += vec4<f32>(e_1p, 0.0);
            accum[slot_1 + count] += vec4<f32>(e_1m, 0.0);
            accum[slot_2] += vec4<f32>(e_2p, 0.0);
            accum[slot_2 + count] += vec4<f32>(e_2m, 0.0);
        }
    }
}

// `current` (this frame's sum of cell id in the slab starting at `slab` of accum's layout)
// blended with the history
// (reference::sweep::temporal_blend): the previous volume read trilinearly at id plus
// `temporal.offset` cells, and `temporal.alpha` of the difference to `current` added; a read
// that needs a cell outside the previous volume (with a non-zero weight) leaves `current` alone.
fn blended_with_history(id: vec3<u32>, slab: u32, current: vec4<f32>) -> vec4<f32> {
    let n = params.grid.resolution;
    let p = vec3<f32>(id) + temporal.offset;
    let p0 = floor(p);
    let f = p - p0;
    var h = vec4<f32>(0.0);
    for (var corner = 0u; corner < 8u; corner++) {
        let d = vec3<u32>(corner & 1u, (corner >> 1u) & 1u, corner >> 2u);
        let wv = select(1.0 - f, f, d == vec3<u32>(1u));
        let w = wv.x * wv.y * wv.z;
        if w == 0.0 {
            continue;
        }
        let c = vec3<i32>(p0) + vec3<i32>(d);
        if any(c < vec3<i32>(0)) || any(c >= vec3<i32>(i32(n))) {
            return current;
        }
        h += w * history_in[slab + grid_index(params.grid, c)];
    }
    return h + temporal.alpha * (current - h);
}

// The sum, blended with the history when TEMPORAL, into the filterable textures.
@compute @workgroup_size(8, 4, 2)
fn resolve(@builtin(global_invocation_id) id: vec3<u32>) {
    let n = params.grid.resolution;
    if any(id >= vec3<u32>(n)) {
        return;
    }
    let count = params.grid.cell_count;
    let o = grid_index(params.grid, vec3<i32>(id));
    var r = accum[o];
    var g = accum[o + count];
    var b = accum[o + 2u * count];
    if TEMPORAL {
        if temporal.alpha < 1.0 {
            r = blended_with_history(id, 0u, r);
            g = blended_with_history(id, count, g);
            b = blended_with_history(id, 2u * count, b);
        }
        history_out[o] = r;
        history_out[o + count] = g;
        history_out[o + 2u * count] = b;
    }
    textureStore(out_r, id, r);
    textureStore(out_g, id, g);
    textureStore(out_b, id, b);
    if LUMINANCE_VOLUME {
        textureStore(out_l, id, LUMINANCE.r * r + LUMINANCE.g * g + LUMINANCE.b * b);
    }
}

// The irradiance by axis, blended with its history like the SH in `resolve`, into the slabs of
// out_cube (slot s at z + s n).
@compute @workgroup_size(8, 4, 2)
fn resolve_cube(@builtin(global_invocation_id) id: vec3<u32>) {
    let n = params.grid.resolution;
    if any(id >= vec3<u32>(n)) {
        return;
    }
    let count = params.grid.cell_count;
    let o = grid_index(params.grid, vec3<i32>(id));
    for (var slot = 0u; slot < CUBE_SLOTS; slot++) {
        let at = (3u + slot) * count;
        var e = accum[at + o];
        if TEMPORAL {
            if temporal.alpha < 1.0 {
                e = blended_with_history(id, at, e);
            }
            history_out[at + o] = e;
        }
        textureStore(out_cube, id + vec3<u32>(0u, 0u, slot * n), e);
    }
}
