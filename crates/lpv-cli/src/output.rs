//! Writing a render's files: all or nothing. Each file is written beside its final name and
//! renamed into place only when every file was written, so a failure leaves no half-written
//! output and no mix of old and new files from one run.

use anyhow::{Context, Result};
use lpv_render::FrameImages;
use std::path::{Path, PathBuf};

/// Checks, before any work, that `dir` can be written: where it exists, by making and removing
/// a file in it; where it does not, the same in its nearest existing parent folder (where
/// [`write_all`] will create it). Leaves nothing behind.
pub fn check_writable(dir: &Path) -> Result<()> {
    let cannot = || format!("cannot create output folder '{}'", dir.display());
    let mut at = dir.to_path_buf();
    if at.as_os_str().is_empty() {
        at = PathBuf::from(".");
    }
    loop {
        match std::fs::metadata(&at) {
            Ok(m) if m.is_dir() => break,
            Ok(_) => anyhow::bail!("{}: '{}' is a file", cannot(), at.display()),
            Err(_) => match at.parent() {
                Some(p) if !p.as_os_str().is_empty() => at = p.to_path_buf(),
                _ => {
                    at = PathBuf::from(".");
                    break;
                }
            },
        }
    }
    let probe = at.join(format!(".lpv-write-check-{}", std::process::id()));
    std::fs::write(&probe, b"").with_context(|| format!("{}: '{}' is not writable", cannot(), at.display()))?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// A further image, written with the rest: of the frame's size unless it says its own.
pub enum Extra {
    /// RGBA8, written as PNG.
    Png(Vec<u8>),
    /// Linear RGB, written as EXR.
    Exr(Vec<[f32; 3]>),
    /// Linear RGB of its own width and height (a volume's cells laid out as an image).
    ExrOfSize(u32, u32, Vec<[f32; 3]>),
}

/// `extras`: more images (name, pixels), written with the rest.
pub fn write_all(
    dir: &Path,
    images: &FrameImages,
    timings: &serde_json::Value,
    extras: &[(&str, Extra)],
) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create output folder '{}'", dir.display()))?;
    let mut names = vec!["final.png", "direct.exr", "indirect.exr", "timings.json"];
    names.extend(extras.iter().map(|(n, _)| *n));
    if images.specular.is_some() {
        names.push("specular.exr");
    }
    if images.fog.is_some() {
        names.extend(["fog.exr", "fog_transmittance.exr"]);
    }
    let tmp: Vec<PathBuf> = names.iter().map(|n| dir.join(format!(".{n}.partial"))).collect();
    let result = (|| -> Result<()> {
        let (w, h) = (images.width, images.height);
        image::save_buffer_with_format(
            &tmp[0],
            &images.final_rgba8,
            w,
            h,
            image::ExtendedColorType::Rgba8,
            image::ImageFormat::Png,
        )
        .with_context(|| format!("cannot write {}", tmp[0].display()))?;
        write_exr(&tmp[1], w, h, &images.direct)?;
        write_exr(&tmp[2], w, h, &images.indirect)?;
        std::fs::write(&tmp[3], serde_json::to_string_pretty(timings)? + "\n")
            .with_context(|| format!("cannot write {}", tmp[3].display()))?;
        for ((_, extra), t) in extras.iter().zip(&tmp[4..]) {
            match extra {
                Extra::Png(rgba) => image::save_buffer_with_format(
                    t,
                    rgba,
                    w,
                    h,
                    image::ExtendedColorType::Rgba8,
                    image::ImageFormat::Png,
                )
                .with_context(|| format!("cannot write {}", t.display()))?,
                Extra::Exr(rgb) => write_exr(t, w, h, rgb)?,
                Extra::ExrOfSize(width, height, rgb) => write_exr(t, *width, *height, rgb)?,
            }
        }
        let mut next = 4 + extras.len();
        if let Some(specular) = &images.specular {
            write_exr(&tmp[next], w, h, specular)?;
            next += 1;
        }
        if let Some(fog) = &images.fog {
            let inscattered: Vec<[f32; 3]> = fog.iter().map(|f| [f[0], f[1], f[2]]).collect();
            let transmittance: Vec<[f32; 3]> = fog.iter().map(|f| [f[3]; 3]).collect();
            write_exr(&tmp[next], w, h, &inscattered)?;
            write_exr(&tmp[next + 1], w, h, &transmittance)?;
        }
        for (t, n) in tmp.iter().zip(names) {
            std::fs::rename(t, dir.join(n)).with_context(|| format!("cannot move {} into place", t.display()))?;
        }
        Ok(())
    })();
    if result.is_err() {
        for t in &tmp {
            let _ = std::fs::remove_file(t);
        }
    }
    result
}

/// Writes `path` through `write` to a file beside it, then renames that into place, so that
/// `path` is never half-written.
fn write_in_place(path: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.partial"));
    write(&tmp)?;
    std::fs::rename(&tmp, path).with_context(|| format!("cannot write {}", path.display()))
}

/// RGBA8 as a PNG, written beside its name and renamed into place (never half-written).
pub fn write_png(path: &Path, rgba: &[u8], width: u32, height: u32) -> Result<()> {
    write_in_place(path, |tmp| {
        image::save_buffer_with_format(
            tmp,
            rgba,
            width,
            height,
            image::ExtendedColorType::Rgba8,
            image::ImageFormat::Png,
        )
        .with_context(|| format!("cannot write {}", path.display()))
    })
}

/// Linear RGB, 32-bit float channels.
pub fn write_exr(path: &Path, width: u32, height: u32, rgb: &[[f32; 3]]) -> Result<()> {
    let w = width as usize;
    exr::prelude::write_rgb_file(path, w, height as usize, |x, y| {
        let p = rgb[y * w + x];
        (p[0], p[1], p[2])
    })
    .with_context(|| format!("cannot write {}", path.display()))
}

/// [`write_exr`] beside its name, renamed into place (never half-written).
pub fn write_exr_in_place(path: &Path, width: u32, height: u32, rgb: &[[f32; 3]]) -> Result<()> {
    write_in_place(path, |tmp| write_exr(tmp, width, height, rgb))
}

/// Reads a linear RGB EXR.
pub fn read_exr(path: &Path) -> Result<(u32, u32, Vec<[f32; 3]>)> {
    let img = exr::prelude::read_first_rgba_layer_from_file(
        path,
        |res, _| (res.width(), vec![[0.0f32; 3]; res.width() * res.height()]),
        |(w, px), pos, (r, g, b, _a): (f32, f32, f32, f32)| px[pos.y() * *w + pos.x()] = [r, g, b],
    )
    .with_context(|| format!("cannot read '{}' as an RGB EXR", path.display()))?;
    let size = img.layer_data.size;
    Ok((size.width() as u32, size.height() as u32, img.layer_data.channel_data.pixels.1))
}

/// The sRGB transfer function (IEC 61966-2-1), as `srgb_encode` in the renderer's `tonemap.wgsl`.
pub fn srgb_encode(c: f32) -> f32 {
    if c <= 0.0031308 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

/// One linear pixel as the composite shows it: times `exposure`, ACES fit, sRGB, rounded to
/// 8 bits (as the composite's store to an 8-bit unorm texture rounds). Non-finite values give 0.
pub fn display_rgb8(linear: [f32; 3], exposure: f32) -> [u8; 3] {
    lpv_render::aces_fitted(linear.map(|v| v * exposure))
        .map(|v| (srgb_encode(v) * 255.0).round().clamp(0.0, 255.0) as u8)
}

/// `lpv tonemap`: the composite's curve (ACES fit, sRGB) on the CPU.
pub fn tonemap(input: &Path, output: &Path, exposure: Option<f32>) -> Result<()> {
    let (w, h, rgb) = read_exr(input)?;
    let exposure = match exposure {
        Some(e) if e.is_finite() && e > 0.0 => e,
        Some(e) => anyhow::bail!("--exposure {e} must be a positive number"),
        None => lpv_render::auto_exposure_of(&rgb),
    };
    let bytes: Vec<u8> = rgb
        .iter()
        .flat_map(|p| {
            let [r, g, b] = display_rgb8(*p, exposure);
            [r, g, b, 255]
        })
        .collect();
    write_png(output, &bytes, w, h)?;
    println!("wrote {} (exposure {exposure})", output.display());
    Ok(())
}
