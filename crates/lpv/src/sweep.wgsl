// lpv.propagate with the sweep transport: light carried along 6 K^2 direction bins, slice by
// slice along each bin's dominant axis, and accumulated into the SH volume. Prepended: sh.wgsl.
// CPU reference: reference::sweep::sweep (the quantities of each bin are derived there and in
// docs/technique.md, "Sweep transport").
//
// One dispatch per axis a and slice t (3 n in all, the step uniform at a dynamic offset): a
// thread per cell (i, j) of the slice does the plus face's bins at slice t and the minus face's
// at slice n - 1 - t. Every bin's radiance of the previous slice is read back at the bin's
// shift by bilinear interpolation (the ping-pong state, [sign][bin][n^2] rgb), what arrives is
// added to the cell's SH (accum, which starts as the injected volume), and what leaves, the
// arriving radiance times the downstream face's transmittance plus the cell's own emission, is
// written for the next slice.

// Bins per cube-face side; K^2 per face.
override K: u32 = 4u;
// Multiply what leaves a cell by the transmittance of the face it crosses (lpv.geometry_resolve).
override OCCLUSION: bool = false;
// The resolve also writes the luminance volume (what lpv.apply's dampening reads).
override LUMINANCE_VOLUME: bool = false;

// One bin: int_bin Y(w) dw; cells moved along e1, e2 per cell along the axis; 1 / int_bin
// |w.a| dw; the bin's slot in the plus face's transmittance (reference::sweep::transmittance_slot).
struct Bin {
    basis: vec4<f32>,
    shift: vec2<f32>,
    inv_projected: f32,
    slot: u32,
}

// 6 faces of at most 6 x 6 bins (reference::sweep::MAX_BINS_PER_SIDE).
struct SweepParams {
    grid: Grid,
    bins: array<Bin, 216>,
}

struct SweepStep {
    axis: u32,
    t: u32,
    _pad0: u32,
    _pad1: u32,
}

@group(0) @binding(0) var<uniform> params: SweepParams;
@group(0) @binding(1) var<uniform> slice_step: SweepStep;
// [channel][cell] f32 SH: the injected volume, and the sum the sweep adds to.
@group(0) @binding(2) var<storage, read> injected: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> accum: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> previous: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read_write> next: array<vec4<f32>>;
// [face cell][axis][K^2] (reference::sweep::BinTransmittance).
@group(0) @binding(6) var<storage, read> transmittance: array<f32>;
@group(0) @binding(7) var out_r: texture_storage_3d<rgba16float, write>;
@group(0) @binding(8) var out_g: texture_storage_3d<rgba16float, write>;
@group(0) @binding(9) var out_b: texture_storage_3d<rgba16float, write>;
@group(0) @binding(10) var out_l: texture_storage_3d<rgba16float, write>;

fn cell_at(axis: u32, s: u32, i: u32, j: u32) -> vec3<i32> {
    var c = vec3<i32>(0);
    c[axis] = i32(s);
    c[(axis + 1u) % 3u] = i32(i);
    c[(axis + 2u) % 3u] = i32(j);
    return c;
}

// The state of bin b (index within its face and sign) at (x, y) of the previous slice, zero
// outside.
fn state_at(base: u32, x: i32, y: i32) -> vec3<f32> {
    let n = i32(params.grid.resolution);
    if x < 0 || y < 0 || x >= n || y >= n {
        return vec3<f32>(0.0);
    }
    return previous[base + u32(x + n * y)].xyz;
}

@compute @workgroup_size(8, 8, 1)
fn sweep_slice(@builtin(global_invocation_id) id: vec3<u32>) {
    let n = params.grid.resolution;
    if id.x >= n || id.y >= n {
        return;
    }
    let count = params.grid.cell_count;
    let slice = n * n;
    let axis = slice_step.axis;
    let kk = K * K;
    for (var side = 0u; side < 2u; side++) {
        let s = select(n - 1u - slice_step.t, slice_step.t, side == 0u);
        let cell = cell_at(axis, s, id.x, id.y);
        let o = grid_index(params.grid, cell);
        let inj_r = injected[o];
        let inj_g = injected[o + count];
        let inj_b = injected[o + 2u * count];
        // The face light leaves this cell through belongs to the cell on its plus side.
        var owner = cell;
        if side == 0u {
            owner[axis] += 1;
        }
        let slots = (face_index(params.grid, owner) * 3u + axis) * kk;
        var acc_r = vec4<f32>(0.0);
        var acc_g = vec4<f32>(0.0);
        var acc_b = vec4<f32>(0.0);
        for (var b = 0u; b < kk; b++) {
            let bin = params.bins[(axis * 2u + side) * kk + b];
            let base = (side * kk + b) * slice;
            var arriving = vec3<f32>(0.0);
            if slice_step.t > 0u {
                // Bilinear at (i, j) - shift: a constant offset and weights per bin.
                let p = vec2<f32>(id.xy) - bin.shift;
                let p0 = floor(p);
                let f = p - p0;
                let x0 = i32(p0.x);
                let y0 = i32(p0.y);
                arriving = (1.0 - f.y) * ((1.0 - f.x) * state_at(base, x0, y0) + f.x * state_at(base, x0 + 1, y0))
                    + f.y * ((1.0 - f.x) * state_at(base, x0, y0 + 1) + f.x * state_at(base, x0 + 1, y0 + 1));
            }
            acc_r += bin.basis * arriving.r;
            acc_g += bin.basis * arriving.g;
            acc_b += bin.basis * arriving.b;
            var leaving = 1.0;
            if OCCLUSION {
                leaving = transmittance[slots + bin.slot];
            }
            let emitted = vec3<f32>(dot(inj_r, bin.basis), dot(inj_g, bin.basis), dot(inj_b, bin.basis)) * bin.inv_projected;
            next[base + id.x + n * id.y] = vec4<f32>(leaving * arriving + emitted, 0.0);
        }
        accum[o] += acc_r;
        accum[o + count] += acc_g;
        accum[o + 2u * count] += acc_b;
    }
}

// The sum into the filterable textures.
@compute @workgroup_size(8, 4, 2)
fn resolve(@builtin(global_invocation_id) id: vec3<u32>) {
    let n = params.grid.resolution;
    if any(id >= vec3<u32>(n)) {
        return;
    }
    let count = params.grid.cell_count;
    let o = grid_index(params.grid, vec3<i32>(id));
    let r = accum[o];
    let g = accum[o + count];
    let b = accum[o + 2u * count];
    textureStore(out_r, id, r);
    textureStore(out_g, id, g);
    textureStore(out_b, id, b);
    if LUMINANCE_VOLUME {
        textureStore(out_l, id, LUMINANCE.r * r + LUMINANCE.g * g + LUMINANCE.b * b);
    }
}
