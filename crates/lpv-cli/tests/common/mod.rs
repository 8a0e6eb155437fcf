//! Helpers the CLI's test files share.

use std::path::Path;

/// A linear RGB EXR as (width, height, pixels), or a panic naming the file.
pub fn read_exr(path: &Path) -> (usize, usize, Vec<[f32; 3]>) {
    let img = exr::prelude::read_first_rgba_layer_from_file(
        path,
        |res, _| (res.width(), vec![[0.0f32; 3]; res.width() * res.height()]),
        |(w, px), pos, (r, g, b, _a): (f32, f32, f32, f32)| px[pos.y() * *w + pos.x()] = [r, g, b],
    )
    .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    let size = img.layer_data.size;
    (size.width(), size.height(), img.layer_data.channel_data.pixels.1)
}
