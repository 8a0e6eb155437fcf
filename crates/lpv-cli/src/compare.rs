//! `lpv compare`: a render's direct and indirect light against reference images.
//!
//! Over the reference's mask (`mask.png`, 255 where every sample hit geometry; all pixels when
//! there is none): energy ratio `sum(ours) / sum(ref)` (luminance and per channel), relative
//! mean absolute error `mean |Y_o - Y_r| / mean Y_r` and relative RMSE
//! `sqrt(mean (Y_o - Y_r)^2) / sqrt(mean Y_r^2)`, Y the Rec. 709 luminance. The indirect light
//! is also scored apart on the pixels the reference lights directly and on the others.
//!
//! Measures of what a person sees ([`Perceptual`], defined in `docs/technique.md`, "Measuring
//! the picture"): FLIP of the tone-mapped pictures, FLIP of the indirect light scaled to the
//! reference's mean, and the band-pass error of the indirect light. With a second reference
//! of the same scene (`--floor`), every measure is also taken of it against the first: the
//! references' own noise, the least a renderer can be shown to score.

use crate::output::{display_rgb8, read_exr};
use anyhow::{bail, Context, Result};
use lpv_render::luminance;
use serde::Serialize;
use std::path::Path;

#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Energy {
    pub luminance: f64,
    pub r: f64,
    pub g: f64,
    pub b: f64,
}

#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Metrics {
    /// The reference file compared against.
    pub reference: String,
    pub pixels: usize,
    pub energy: Energy,
    pub rel_mae: f64,
    pub rel_rmse: f64,
    /// Pixels of ours that are NaN or infinite (counted as errors, left out of the sums).
    pub non_finite: usize,
}

/// Metrics of `ours` against `reference` over the pixels where `mask` is true.
pub fn metrics_of(ours: &[[f32; 3]], reference: &[[f32; 3]], mask: &[bool], name: &str) -> Metrics {
    let (mut so, mut sr) = ([0.0f64; 3], [0.0f64; 3]);
    let (mut yo_sum, mut yr_sum, mut abs, mut sq, mut yr_sq) = (0.0f64, 0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let (mut n, mut non_finite) = (0usize, 0usize);
    for ((o, r), &m) in ours.iter().zip(reference).zip(mask) {
        if !m {
            continue;
        }
        if !o.iter().all(|v| v.is_finite()) {
            non_finite += 1;
            continue;
        }
        n += 1;
        for c in 0..3 {
            so[c] += o[c] as f64;
            sr[c] += r[c] as f64;
        }
        let (yo, yr) = (luminance(*o) as f64, luminance(*r) as f64);
        yo_sum += yo;
        yr_sum += yr;
        abs += (yo - yr).abs();
        sq += (yo - yr).powi(2);
        yr_sq += yr * yr;
    }
    let ratio = |a: f64, b: f64| if b > 0.0 { a / b } else { f64::NAN };
    Metrics {
        reference: name.to_string(),
        pixels: n,
        energy: Energy {
            luminance: ratio(yo_sum, yr_sum),
            r: ratio(so[0], sr[0]),
            g: ratio(so[1], sr[1]),
            b: ratio(so[2], sr[2]),
        },
        rel_mae: ratio(abs, yr_sum),
        rel_rmse: ratio(sq.sqrt(), yr_sq.sqrt()),
        non_finite,
    }
}

/// Offset added to the luminance before its logarithm in [`log_average`], so that black pixels
/// do not send the mean to minus infinity. It matters: 7 % of cornell_sun's masked pixels are
/// black (surfaces that see no sunlit one get no one-bounce light), and the exposure moves from
/// 63 to 43 between 1e-6 and 1e-4; 1e-5 reproduces the scene's stated noise floor (picture FLIP
/// 0.039). See `docs/technique.md`, "Measuring the picture".
pub const LOG_AVERAGE_DELTA: f64 = 1e-5;

/// The luminance the exposure maps the reference's log-average to.
pub const MIDDLE_GREY: f64 = 0.18;

/// Sigmas of the band-pass's fine and coarse Gaussians, in pixels of a 256-pixel-wide image
/// (scaled with the width): what lies between pixel noise (below 1 px) and the smooth trend
/// (above 8 px).
pub const BANDPASS_SIGMAS_AT_256: [f64; 2] = [1.0, 8.0];

/// The band-pass's Gaussians are cut at this many sigmas (the weight there is exp(-8) = 3.4e-4
/// of the centre's).
pub const GAUSSIAN_RADIUS_SIGMAS: f64 = 4.0;

/// Measures of what a person sees, of ours against the reference, over the reference's mask.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Perceptual {
    /// Mean of FLIP's per-pixel error over the mask between the tone-mapped pictures (direct +
    /// indirect), both at `picture_exposure`. 0 is identical; FLIP's range is 0 to 1.
    pub picture_flip: f64,
    /// The same between the tone-mapped indirect light alone, ours times `indirect_scale`,
    /// both at `indirect_exposure`: the indirect light's structure apart from its level.
    pub indirect_flip_scaled: f64,
    /// Mean over the mask of |band-pass(ours) - band-pass(ref)| of the indirect luminance over
    /// the mean of the reference's: blotches, streaks and dots between pixel noise and the
    /// smooth trend, which the relative MAE averages out.
    pub indirect_bandpass: f64,
    /// The exposure that maps the reference picture's log-average luminance over the mask to
    /// [`MIDDLE_GREY`].
    pub picture_exposure: f64,
    /// The same of the reference's indirect light.
    pub indirect_exposure: f64,
    /// mean(Y_ref) / mean(Y_ours) of the indirect light over the mask (1 where ours is black).
    pub indirect_scale: f64,
}

/// One side's light: direct and indirect, linear RGB, row-major, `width` x `height`.
pub struct Light<'a> {
    pub direct: &'a [[f32; 3]],
    pub indirect: &'a [[f32; 3]],
}

/// `exp(mean over the mask of ln(LOG_AVERAGE_DELTA + Y))`.
pub fn log_average(img: &[[f32; 3]], mask: &[bool]) -> f64 {
    let (mut sum, mut n) = (0.0f64, 0usize);
    for (p, _) in img.iter().zip(mask).filter(|(_, &m)| m) {
        let y = luminance(*p) as f64;
        if y.is_finite() {
            sum += (LOG_AVERAGE_DELTA + y.max(0.0)).ln();
            n += 1;
        }
    }
    if n == 0 {
        return 1.0;
    }
    (sum / n as f64).exp()
}

/// The exposure that maps `img`'s [`log_average`] over the mask to [`MIDDLE_GREY`].
pub fn exposure_for(img: &[[f32; 3]], mask: &[bool]) -> f64 {
    MIDDLE_GREY / log_average(img, mask)
}

/// Mean of FLIP's error map over the mask between `ours` and `reference`, each tone-mapped
/// with [`display_rgb8`] at `exposure`, at FLIP's default pixels per degree.
pub fn flip_over_mask(
    ours: &[[f32; 3]],
    reference: &[[f32; 3]],
    mask: &[bool],
    width: u32,
    height: u32,
    exposure: f64,
) -> f64 {
    let display = |img: &[[f32; 3]]| {
        let bytes: Vec<u8> = img.iter().flat_map(|p| display_rgb8(*p, exposure as f32)).collect();
        nv_flip::FlipImageRgb8::with_data(width, height, &bytes)
    };
    let error = nv_flip::flip(display(reference), display(ours), nv_flip::DEFAULT_PIXELS_PER_DEGREE).to_vec();
    mean_over(&error.iter().map(|&e| e as f64).collect::<Vec<_>>(), mask)
}

fn mean_over(values: &[f64], mask: &[bool]) -> f64 {
    let (mut sum, mut n) = (0.0f64, 0usize);
    for (v, _) in values.iter().zip(mask).filter(|(_, &m)| m) {
        sum += v;
        n += 1;
    }
    if n > 0 {
        sum / n as f64
    } else {
        f64::NAN
    }
}

/// Normalised Gaussian weights for offsets `-r..=r`, `r = ceil(GAUSSIAN_RADIUS_SIGMAS sigma)`.
fn gaussian_weights(sigma: f64) -> Vec<f64> {
    let r = (GAUSSIAN_RADIUS_SIGMAS * sigma).ceil() as i64;
    let w: Vec<f64> = (-r..=r).map(|k| (-(k * k) as f64 / (2.0 * sigma * sigma)).exp()).collect();
    let total: f64 = w.iter().sum();
    w.iter().map(|v| v / total).collect()
}

/// Separable convolution of a `width` x `height` image with `weights` (centred), zero outside.
fn convolve_separable(img: &[f64], width: usize, height: usize, weights: &[f64]) -> Vec<f64> {
    let r = (weights.len() / 2) as i64;
    let mut rows = vec![0.0f64; img.len()];
    for y in 0..height {
        for x in 0..width {
            let mut acc = 0.0;
            for (k, w) in weights.iter().enumerate() {
                let xs = x as i64 + k as i64 - r;
                if (0..width as i64).contains(&xs) {
                    acc += w * img[y * width + xs as usize];
                }
            }
            rows[y * width + x] = acc;
        }
    }
    let mut out = vec![0.0f64; img.len()];
    for y in 0..height {
        for x in 0..width {
            let mut acc = 0.0;
            for (k, w) in weights.iter().enumerate() {
                let ys = y as i64 + k as i64 - r;
                if (0..height as i64).contains(&ys) {
                    acc += w * rows[ys as usize * width + x];
                }
            }
            out[y * width + x] = acc;
        }
    }
    out
}

/// Gaussian blur of `values` over the mask alone (normalised convolution:
/// `blur(values * mask) / blur(mask)`), so pixels outside the mask neither darken nor feed the
/// blur near its edge. 0 where no masked pixel is within reach.
pub fn masked_blur(values: &[f64], mask: &[bool], width: usize, height: usize, sigma: f64) -> Vec<f64> {
    let weights = gaussian_weights(sigma);
    let masked: Vec<f64> = values.iter().zip(mask).map(|(v, &m)| if m { *v } else { 0.0 }).collect();
    let coverage: Vec<f64> = mask.iter().map(|&m| m as u8 as f64).collect();
    let num = convolve_separable(&masked, width, height, &weights);
    let den = convolve_separable(&coverage, width, height, &weights);
    num.iter().zip(&den).map(|(n, d)| if *d > 1e-12 { n / d } else { 0.0 }).collect()
}

/// Difference of the masked fine and coarse blurs ([`BANDPASS_SIGMAS_AT_256`] scaled to the
/// width) of the luminance of `img`.
pub fn bandpass(img: &[[f32; 3]], mask: &[bool], width: usize, height: usize) -> Vec<f64> {
    let y: Vec<f64> = img.iter().map(|p| finite_or_zero(luminance(*p)) as f64).collect();
    let scale = width as f64 / 256.0;
    let fine = masked_blur(&y, mask, width, height, BANDPASS_SIGMAS_AT_256[0] * scale);
    let coarse = masked_blur(&y, mask, width, height, BANDPASS_SIGMAS_AT_256[1] * scale);
    fine.iter().zip(&coarse).map(|(f, c)| f - c).collect()
}

/// Per pixel, |[`bandpass`]`(ours) - bandpass(reference)`| over the mean of the reference's
/// luminance over the mask; 0 outside the mask. Its mean over the mask is the band-pass error
/// ([`Perceptual::indirect_bandpass`]); `lpv compare` writes it as `error_bandpass.exr`, where
/// the error lies.
pub fn bandpass_error_map(
    ours: &[[f32; 3]],
    reference: &[[f32; 3]],
    mask: &[bool],
    width: usize,
    height: usize,
) -> Vec<f64> {
    let (bo, br) = (bandpass(ours, mask, width, height), bandpass(reference, mask, width, height));
    let yr: Vec<f64> = reference.iter().map(|p| luminance(*p) as f64).collect();
    let mean = mean_over(&yr, mask);
    bo.iter().zip(&br).zip(mask).map(|((o, r), &m)| if m { (o - r).abs() / mean } else { 0.0 }).collect()
}

fn finite_or_zero(v: f32) -> f32 {
    if v.is_finite() {
        v
    } else {
        0.0
    }
}

fn mean_luminance(img: &[[f32; 3]], mask: &[bool]) -> f64 {
    mean_over(&img.iter().map(|p| luminance(*p) as f64).collect::<Vec<_>>(), mask)
}

/// The measures of what a person sees, of `ours` against `reference` (both `width` x
/// `height`), over `mask`, and the band-pass error per pixel ([`bandpass_error_map`]).
/// Non-finite pixels of ours count as black.
pub fn perceptual_of(
    ours: &Light,
    reference: &Light,
    mask: &[bool],
    width: u32,
    height: u32,
) -> (Perceptual, Vec<f64>) {
    let clean = |img: &[[f32; 3]]| -> Vec<[f32; 3]> { img.iter().map(|p| p.map(finite_or_zero)).collect() };
    let sum = |a: &[[f32; 3]], b: &[[f32; 3]]| -> Vec<[f32; 3]> {
        a.iter().zip(b).map(|(a, b)| [a[0] + b[0], a[1] + b[1], a[2] + b[2]]).collect()
    };
    let (od, oi) = (clean(ours.direct), clean(ours.indirect));
    let ours_picture = sum(&od, &oi);
    let ref_picture = sum(reference.direct, reference.indirect);
    let picture_exposure = exposure_for(&ref_picture, mask);
    let picture_flip = flip_over_mask(&ours_picture, &ref_picture, mask, width, height, picture_exposure);

    let ours_mean = mean_luminance(&oi, mask);
    let indirect_scale = if ours_mean > 0.0 { mean_luminance(reference.indirect, mask) / ours_mean } else { 1.0 };
    let scaled: Vec<[f32; 3]> = oi.iter().map(|p| p.map(|v| (v as f64 * indirect_scale) as f32)).collect();
    let indirect_exposure = exposure_for(reference.indirect, mask);
    let indirect_flip_scaled = flip_over_mask(&scaled, reference.indirect, mask, width, height, indirect_exposure);
    let bandpass_map = bandpass_error_map(&oi, reference.indirect, mask, width as usize, height as usize);
    let perceptual = Perceptual {
        picture_flip,
        indirect_flip_scaled,
        indirect_bandpass: mean_over(&bandpass_map, mask),
        picture_exposure,
        indirect_exposure,
        indirect_scale,
    };
    (perceptual, bandpass_map)
}

/// Mean luminance of each of `bands` equal vertical strips of a `width`-wide image, left to
/// right, over all their pixels: how far across the picture the light reaches.
pub fn column_means(img: &[[f32; 3]], width: usize, bands: usize) -> Vec<f64> {
    let (mut sum, mut count) = (vec![0.0f64; bands], vec![0usize; bands]);
    for (i, p) in img.iter().enumerate() {
        let b = (i % width) * bands / width;
        sum[b] += luminance(*p) as f64;
        count[b] += 1;
    }
    sum.iter().zip(&count).map(|(s, &n)| if n > 0 { s / n as f64 } else { 0.0 }).collect()
}

/// Strips of [`column_means`] in the report.
pub const COLUMN_BANDS: usize = 5;

/// Blue (ours too dark) - white - red (too bright), by the luminance error relative to the
/// reference's mean over the mask: full colour at +-100 %; black outside the mask.
pub fn error_image(ours: &[[f32; 3]], reference: &[[f32; 3]], mask: &[bool]) -> Vec<u8> {
    let (mut sum, mut n) = (0.0f64, 0usize);
    for (r, &m) in reference.iter().zip(mask) {
        if m {
            sum += luminance(*r) as f64;
            n += 1;
        }
    }
    let mean = if n > 0 && sum > 0.0 { sum / n as f64 } else { 1.0 };
    ours.iter()
        .zip(reference)
        .zip(mask)
        .flat_map(|((o, r), &m)| {
            if !m {
                return [0, 0, 0, 255];
            }
            let e = (luminance(*o) as f64 - luminance(*r) as f64) / mean;
            if !e.is_finite() {
                return [255, 0, 255, 255];
            }
            let t = e.clamp(-1.0, 1.0);
            let fade = |t: f64| (255.0 * (1.0 - t.abs())).round() as u8;
            if t >= 0.0 {
                [255, fade(t), fade(t), 255]
            } else {
                [fade(t), fade(t), 255, 255]
            }
        })
        .collect()
}

fn load_mask(ref_dir: &Path, width: u32, height: u32) -> Result<Vec<bool>> {
    let path = ref_dir.join("mask.png");
    if !path.exists() {
        return Ok(vec![true; (width * height) as usize]);
    }
    let img = image::open(&path).with_context(|| format!("cannot read {}", path.display()))?.to_luma8();
    if img.dimensions() != (width, height) {
        bail!("{} is {}x{}, the images are {width}x{height}", path.display(), img.width(), img.height());
    }
    Ok(img.pixels().map(|p| p.0[0] > 127).collect())
}

/// A rectangle of the image in fractions of its width and height: `x0, y0, x1, y1` (y down).
pub type Region = [f32; 4];

/// Whether pixel `(x, y)` of a `w` x `h` image lies in `r`.
pub fn in_region(r: &Region, x: usize, y: usize, w: usize, h: usize) -> bool {
    let (u, v) = ((x as f32 + 0.5) / w as f32, (y as f32 + 0.5) / h as f32);
    u >= r[0] && u < r[2] && v >= r[1] && v < r[3]
}

/// Pixels where an `lpv render --ssao on --debug ssao` factor image is below `below`.
pub struct OcclusionMask<'a> {
    pub png: &'a Path,
    pub below: f32,
}

/// What `lpv compare` asks besides the two folders.
pub struct Options<'a> {
    pub json: bool,
    pub region: Option<Region>,
    pub occluded: Option<OcclusionMask<'a>>,
    /// A second reference of the same scene (another seed), scored against the reference with
    /// every measure: the noise floor.
    pub floor: Option<&'a Path>,
}

/// Every measure of one folder against the reference.
pub struct Scores {
    /// Per image and pixel subset, in the printed order.
    pub results: Vec<(&'static str, Metrics)>,
    /// [`column_means`] of the indirect light, ours and the reference's.
    pub columns: (Vec<f64>, Vec<f64>),
    pub perceptual: Perceptual,
    /// False-colour error images (file name, [`error_image`] pixels) and their size.
    pub errors: Vec<(String, Vec<u8>)>,
    /// [`bandpass_error_map`], grey.
    pub bandpass_map: Vec<[f32; 3]>,
    pub width: u32,
    pub height: u32,
}

/// Reads `name` from `ours_dir` and `ref_name` from `ref_dir` and checks that they are the
/// same size.
fn read_pair(ours_dir: &Path, name: &str, ref_dir: &Path, ref_name: &str) -> Result<(Image, Image)> {
    let (ours_path, ref_path) = (ours_dir.join(name), ref_dir.join(ref_name));
    let ours = read_exr(&ours_path)?;
    let reference = read_exr(&ref_path)?;
    if (ours.0, ours.1) != (reference.0, reference.1) {
        bail!(
            "{} is {}x{} but {} is {}x{}: render at the reference's size",
            ours_path.display(),
            ours.0,
            ours.1,
            ref_path.display(),
            reference.0,
            reference.1
        );
    }
    Ok((ours, reference))
}

type Image = (u32, u32, Vec<[f32; 3]>);

/// Scores the render (or second reference) in `ours_dir` against `ref_dir`.
pub fn score(
    ours_dir: &Path,
    ref_dir: &Path,
    region: Option<Region>,
    occluded: Option<&OcclusionMask>,
) -> Result<Scores> {
    let ((w, h, ours_direct), (_, _, ref_direct)) = read_pair(ours_dir, "direct.exr", ref_dir, "direct.exr")?;
    let ((iw, ih, ours_indirect), (_, _, ref_indirect)) = read_pair(ours_dir, "indirect.exr", ref_dir, "indirect.exr")?;
    if (iw, ih) != (w, h) {
        bail!("{} is {iw}x{ih} but its direct.exr is {w}x{h}", ours_dir.join("indirect.exr").display());
    }
    let m = load_mask(ref_dir, w, h)?;
    let mut results = vec![("direct", metrics_of(&ours_direct, &ref_direct, &m, "direct.exr"))];
    let center_path = ref_dir.join("direct_center.exr");
    if center_path.exists() {
        let (_, (_, _, center)) = read_pair(ours_dir, "direct.exr", ref_dir, "direct_center.exr")?;
        results.push(("direct_center", metrics_of(&ours_direct, &center, &m, "direct_center.exr")));
    }
    let name = "indirect.exr";
    results.push(("indirect", metrics_of(&ours_indirect, &ref_indirect, &m, name)));
    // Split by the reference's direct light: where self-illumination and reach show.
    let lit: Vec<bool> = ref_direct.iter().zip(&m).map(|(d, &m)| m && luminance(*d) > 0.0).collect();
    let unlit: Vec<bool> = ref_direct.iter().zip(&m).map(|(d, &m)| m && luminance(*d) <= 0.0).collect();
    results.push(("indirect_on_lit", metrics_of(&ours_indirect, &ref_indirect, &lit, name)));
    results.push(("indirect_on_unlit", metrics_of(&ours_indirect, &ref_indirect, &unlit, name)));
    let (wu, hu) = (w as usize, h as usize);
    if let Some(r) = region {
        let inside: Vec<bool> =
            m.iter().enumerate().map(|(i, &m)| m && in_region(&r, i % wu, i / wu, wu, hu)).collect();
        results.push(("indirect_in_region", metrics_of(&ours_indirect, &ref_indirect, &inside, name)));
    }
    if let Some(o) = occluded {
        let img = image::open(o.png).with_context(|| format!("cannot read {}", o.png.display()))?.to_luma8();
        if (img.width(), img.height()) != (w, h) {
            bail!("{} is {}x{}, the reference {w}x{h}", o.png.display(), img.width(), img.height());
        }
        let inside: Vec<bool> =
            m.iter().zip(img.pixels()).map(|(&m, p)| m && (p.0[0] as f32) < o.below * 255.0).collect();
        results.push(("indirect_occluded", metrics_of(&ours_indirect, &ref_indirect, &inside, name)));
    }
    let (perceptual, bandpass_map) = perceptual_of(
        &Light { direct: &ours_direct, indirect: &ours_indirect },
        &Light { direct: &ref_direct, indirect: &ref_indirect },
        &m,
        w,
        h,
    );
    Ok(Scores {
        results,
        columns: (column_means(&ours_indirect, wu, COLUMN_BANDS), column_means(&ref_indirect, wu, COLUMN_BANDS)),
        perceptual,
        errors: vec![
            ("error_direct.png".into(), error_image(&ours_direct, &ref_direct, &m)),
            ("error_indirect.png".into(), error_image(&ours_indirect, &ref_indirect, &m)),
        ],
        bandpass_map: bandpass_map.iter().map(|&e| [e as f32; 3]).collect(),
        width: w,
        height: h,
    })
}

fn to_json(s: &Scores) -> Result<serde_json::Map<String, serde_json::Value>> {
    let mut obj = serde_json::Map::new();
    for (key, m) in &s.results {
        obj.insert(key.to_string(), serde_json::to_value(m)?);
    }
    obj.insert("indirect_columns".into(), serde_json::json!({ "ours": s.columns.0, "reference": s.columns.1 }));
    obj.insert("perceptual".into(), serde_json::to_value(&s.perceptual)?);
    Ok(obj)
}

/// Runs the comparison (and the floor's, with `--floor`); prints text or JSON; writes
/// `error_direct.png`, `error_indirect.png` and `error_bandpass.exr` ([`bandpass_error_map`])
/// into `ours_dir`.
pub fn run(ours_dir: &Path, ref_dir: &Path, options: Options) -> Result<()> {
    let ours = score(ours_dir, ref_dir, options.region, options.occluded.as_ref())?;
    let floor = match options.floor {
        Some(dir) => Some(
            score(dir, ref_dir, options.region, options.occluded.as_ref())
                .with_context(|| format!("--floor {}", dir.display()))?,
        ),
        None => None,
    };
    for (name, px) in &ours.errors {
        crate::output::write_png(&ours_dir.join(name), px, ours.width, ours.height)?;
    }
    crate::output::write_exr_in_place(
        &ours_dir.join("error_bandpass.exr"),
        ours.width,
        ours.height,
        &ours.bandpass_map,
    )?;
    if options.json {
        let mut obj = to_json(&ours)?;
        if let (Some(f), Some(dir)) = (&floor, options.floor) {
            let mut fo = to_json(f)?;
            fo.insert("folder".into(), dir.display().to_string().into());
            obj.insert("floor".into(), fo.into());
        }
        println!("{}", serde_json::Value::Object(obj));
        return Ok(());
    }
    println!(
        "{:<18} {:>8} {:>8} {:>8} {:>8} {:>9} {:>9}  reference",
        "", "energy", "R", "G", "B", "rel MAE", "rel RMSE"
    );
    let row = |label: &str, m: &Metrics| {
        println!(
            "{label:<18} {:>8.4} {:>8.4} {:>8.4} {:>8.4} {:>8.1}% {:>8.1}%  {}{}",
            m.energy.luminance,
            m.energy.r,
            m.energy.g,
            m.energy.b,
            100.0 * m.rel_mae,
            100.0 * m.rel_rmse,
            m.reference,
            if m.non_finite > 0 { format!(" ({} non-finite pixels)", m.non_finite) } else { String::new() }
        );
    };
    for (i, (key, m)) in ours.results.iter().enumerate() {
        row(key, m);
        if let Some(f) = &floor {
            if let Some((_, fm)) = f.results.get(i) {
                row("  floor", fm);
            }
        }
    }
    let (o, r) = &ours.columns;
    let bands = |v: &[f64]| v.iter().map(|x| format!("{x:>9.5}")).collect::<Vec<_>>().join(" ");
    println!("indirect luminance per fifth of the width, left to right (all pixels):");
    println!("  ours      {}", bands(o));
    println!("  reference {}", bands(r));
    let (p, fp) = (&ours.perceptual, floor.as_ref().map(|f| &f.perceptual));
    let with_floor = |v: f64, f: Option<f64>| match f {
        Some(f) => format!("{v:.3} (floor {f:.3})"),
        None => format!("{v:.3}"),
    };
    println!("picture FLIP {}", with_floor(p.picture_flip, fp.map(|f| f.picture_flip)));
    println!(
        "indirect FLIP, scaled to the reference's mean (x{:.3}) {}",
        p.indirect_scale,
        with_floor(p.indirect_flip_scaled, fp.map(|f| f.indirect_flip_scaled))
    );
    println!("indirect band-pass error {}", with_floor(p.indirect_bandpass, fp.map(|f| f.indirect_bandpass)));
    println!(
        "{} pixels in the mask; error images: {}",
        ours.results.first().map(|(_, m)| m.pixels).unwrap_or(0),
        ours_dir.join("error_*.png").display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identical_images_score_perfectly() {
        let img = vec![[0.5, 0.25, 0.1], [1.0, 2.0, 3.0], [0.0, 0.0, 0.0]];
        let m = metrics_of(&img, &img, &[true; 3], "r");
        assert_eq!((m.energy.luminance, m.energy.r, m.rel_mae, m.rel_rmse), (1.0, 1.0, 0.0, 0.0));
    }

    #[test]
    fn metrics_match_hand_computed_values() {
        // Grey pixels, so luminance = value. ours = (2, 1), ref = (1, 1): energy 1.5,
        // MAE = 0.5 / 1, RMSE = sqrt(0.5) / 1; the masked-out pixel and the NaN do not count.
        let g = |v: f32| [v, v, v];
        let ours = [g(2.0), g(1.0), g(100.0), [f32::NAN; 3]];
        let reference = [g(1.0), g(1.0), g(1.0), g(1.0)];
        let m = metrics_of(&ours, &reference, &[true, true, false, true], "r");
        assert!((m.energy.luminance - 1.5).abs() < 1e-6 && (m.energy.g - 1.5).abs() < 1e-6);
        assert!((m.rel_mae - 0.5).abs() < 1e-6, "{m:?}");
        assert!((m.rel_rmse - 0.5f64.sqrt()).abs() < 1e-6, "{m:?}");
        assert_eq!((m.pixels, m.non_finite), (2, 1));
    }

    #[test]
    fn column_means_split_the_width_evenly() {
        // 10 x 2 image whose value is its column index: fifths average columns (0, 1), (2, 3), ...
        let img: Vec<[f32; 3]> = (0..20).map(|i| [(i % 10) as f32; 3]).collect();
        let m = column_means(&img, 10, 5);
        for (b, v) in m.iter().enumerate() {
            assert!((v - (2 * b) as f64 - 0.5).abs() < 1e-5, "band {b}: {v}");
        }
    }

    #[test]
    fn error_image_is_red_where_too_bright_and_blue_where_too_dark() {
        let g = |v: f32| [v, v, v];
        let px = error_image(&[g(2.0), g(0.0), g(1.0)], &[g(1.0), g(1.0), g(1.0)], &[true, true, false]);
        assert_eq!(&px[0..4], &[255, 0, 0, 255]);
        assert_eq!(&px[4..8], &[0, 0, 255, 255]);
        assert_eq!(&px[8..12], &[0, 0, 0, 255]);
    }

    /// A smooth `w` x `h` image: a warm gradient brightest at the top left.
    /// The band-pass error: the mean over the mask of [`bandpass_error_map`] (as
    /// [`perceptual_of`] takes it).
    fn bandpass_error(ours: &[[f32; 3]], reference: &[[f32; 3]], mask: &[bool], width: usize, height: usize) -> f64 {
        mean_over(&bandpass_error_map(ours, reference, mask, width, height), mask)
    }

    fn smooth(w: usize, h: usize, level: f32) -> Vec<[f32; 3]> {
        (0..w * h)
            .map(|i| {
                let (x, y) = ((i % w) as f32 / w as f32, (i / w) as f32 / h as f32);
                let v = level * (1.5 - 0.6 * x - 0.4 * y);
                [v, 0.8 * v, 0.6 * v]
            })
            .collect()
    }

    /// Direct light on the left half only, as a sunlit patch beside shadow.
    fn half_lit(w: usize, h: usize) -> Vec<[f32; 3]> {
        (0..w * h).map(|i| if i % w < w / 2 { [2.0, 1.9, 1.8] } else { [0.0; 3] }).collect()
    }

    #[test]
    fn identical_images_score_zero_on_every_perceptual_measure() {
        let (w, h) = (96, 64);
        let (direct, indirect) = (half_lit(w, h), smooth(w, h, 0.1));
        let mask: Vec<bool> = (0..w * h).map(|i| i % 7 != 0).collect();
        let light = Light { direct: &direct, indirect: &indirect };
        let (p, _) = perceptual_of(&light, &light, &mask, w as u32, h as u32);
        assert_eq!((p.picture_flip, p.indirect_flip_scaled, p.indirect_bandpass), (0.0, 0.0, 0.0), "{p:?}");
        assert!((p.indirect_scale - 1.0).abs() < 1e-12, "{p:?}");
    }

    #[test]
    fn gaussian_weights_are_normalised_symmetric_and_cut_at_four_sigma() {
        for sigma in [0.5, 1.0, 8.0] {
            let w = gaussian_weights(sigma);
            let r = (GAUSSIAN_RADIUS_SIGMAS * sigma).ceil() as usize;
            assert_eq!(w.len(), 2 * r + 1, "sigma {sigma}");
            assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12, "sigma {sigma}: sum {}", w.iter().sum::<f64>());
            assert!(w.iter().zip(w.iter().rev()).all(|(a, b)| a == b), "sigma {sigma}: not symmetric");
        }
    }

    #[test]
    fn masked_blur_keeps_a_constant_under_any_mask_and_ignores_what_lies_outside() {
        let (w, h) = (40, 30);
        let mask: Vec<bool> = (0..w * h).map(|i| (i % w) < 25 && (i * 7919) % 5 != 0).collect();
        // 3 inside the mask, 1000 outside: the outside must not leak in.
        let values: Vec<f64> = mask.iter().map(|&m| if m { 3.0 } else { 1000.0 }).collect();
        for sigma in [1.0, 8.0] {
            let b = masked_blur(&values, &mask, w, h, sigma);
            for (i, v) in b.iter().enumerate().filter(|(i, _)| mask[*i]) {
                assert!((v - 3.0).abs() < 1e-9, "sigma {sigma}, pixel {i}: {v}");
            }
        }
    }

    #[test]
    fn log_average_of_a_uniform_image_is_its_luminance_plus_delta() {
        let img = vec![[0.5f32; 3]; 16];
        let mut mask = vec![true; 16];
        mask[3] = false;
        let la = log_average(&img, &mask);
        assert!((la - (0.5 + LOG_AVERAGE_DELTA)).abs() < 1e-6, "{la}");
        assert!((exposure_for(&img, &mask) - MIDDLE_GREY / la).abs() < 1e-12);
    }

    #[test]
    fn zero_mean_blotches_keep_the_energy_but_raise_the_bandpass_error() {
        let (w, h) = (256, 256);
        let reference = smooth(w, h, 0.1);
        let mask = vec![true; w * h];
        // 8-pixel blocks of +-a with as many of each: the mean is unchanged, the picture is not.
        let a = 0.02f32;
        let ours: Vec<[f32; 3]> = reference
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let s = if ((i % w) / 8 + (i / w) / 8) % 2 == 0 { a } else { -a };
                p.map(|v| v + s)
            })
            .collect();
        let m = metrics_of(&ours, &reference, &mask, "r");
        assert!((m.energy.luminance - 1.0).abs() < 1e-4, "energy {}", m.energy.luminance);
        let blotchy = bandpass_error(&ours, &reference, &mask, w, h);
        let level =
            bandpass_error(&reference.iter().map(|p| p.map(|v| v * 1.02)).collect::<Vec<_>>(), &reference, &mask, w, h);
        // The blocks are 20 % of the mean (0.1 x ~1 x 0.8 luminance weight): about half of that
        // survives the band.
        assert!(blotchy > 0.05, "band-pass error of the blotches {blotchy}");
        assert!(level < 0.2 * blotchy, "a 2 % level change {level} against blotches {blotchy}");
    }

    #[test]
    fn the_bandpass_map_is_zero_outside_the_mask_and_averages_to_the_bandpass_error() {
        let (w, h) = (64, 48);
        let reference = smooth(w, h, 0.1);
        let ours: Vec<[f32; 3]> = reference
            .iter()
            .enumerate()
            .map(|(i, p)| p.map(|v| v + if (i % w) / 4 % 2 == 0 { 0.01 } else { 0.0 }))
            .collect();
        let mask: Vec<bool> = (0..w * h).map(|i| i % w < 50).collect();
        let map = bandpass_error_map(&ours, &reference, &mask, w, h);
        assert!(map.iter().zip(&mask).all(|(&e, &m)| m || e == 0.0), "non-zero outside the mask");
        let mean = map.iter().sum::<f64>() / mask.iter().filter(|&&m| m).count() as f64;
        // What `lpv compare` reports and writes.
        let dark = vec![[0.0f32; 3]; w * h];
        let (p, written) = perceptual_of(
            &Light { direct: &dark, indirect: &ours },
            &Light { direct: &dark, indirect: &reference },
            &mask,
            w as u32,
            h as u32,
        );
        assert_eq!(written, map);
        let figure = p.indirect_bandpass;
        assert!(figure > 0.01 && (mean - figure).abs() <= 1e-12 * figure, "map mean {mean}, figure {figure}");
    }

    #[test]
    fn a_constant_scale_of_the_indirect_leaves_the_scaled_flip_near_zero_and_raises_the_picture_flip() {
        let (w, h) = (128, 128);
        let (direct, indirect) = (half_lit(w, h), smooth(w, h, 0.3));
        let doubled: Vec<[f32; 3]> = indirect.iter().map(|p| p.map(|v| 2.0 * v)).collect();
        let mask = vec![true; w * h];
        let (p, _) = perceptual_of(
            &Light { direct: &direct, indirect: &doubled },
            &Light { direct: &direct, indirect: &indirect },
            &mask,
            w as u32,
            h as u32,
        );
        assert!((p.indirect_scale - 0.5).abs() < 1e-6, "{p:?}");
        assert!(p.indirect_flip_scaled < 1e-3, "{p:?}");
        assert!(p.picture_flip > 0.05, "{p:?}");
    }

    fn shared_scene() -> std::path::PathBuf {
        let p = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/scenes/cornell_sun");
        assert!(p.is_dir(), "{} is missing: this test needs shared/ beside the repository", p.display());
        p
    }

    /// The figures shared/scenes/cornell_sun/README.md states between its two references:
    /// picture FLIP 0.039, band-pass error 0.012, indirect rel MAE 4.3 %.
    #[test]
    fn the_two_references_reproduce_the_stated_noise_floor() {
        let scene = shared_scene();
        let s = score(&scene.join("reference_seed1"), &scene.join("reference"), None, None).unwrap();
        let p = &s.perceptual;
        let indirect = &s.results.iter().find(|(k, _)| *k == "indirect").unwrap().1;
        assert!((p.picture_flip - 0.039).abs() < 0.003, "picture FLIP {p:?}");
        assert!((p.indirect_bandpass - 0.012).abs() < 0.003, "band-pass {p:?}");
        assert!((indirect.rel_mae - 0.043).abs() < 0.003, "rel MAE {}", indirect.rel_mae);
        // The references differ only by noise: the level apart, their indirect light looks alike.
        assert!(p.indirect_flip_scaled < p.picture_flip * 2.0 && (p.indirect_scale - 1.0).abs() < 0.01, "{p:?}");
    }

    #[test]
    fn bad_input_is_an_error_not_a_panic() {
        let dir = std::env::temp_dir().join(format!("lpv-compare-bad-{}", std::process::id()));
        let (ours, reference) = (dir.join("ours"), dir.join("ref"));
        std::fs::create_dir_all(&ours).unwrap();
        std::fs::create_dir_all(&reference).unwrap();
        let img = |w: usize, h: usize| vec![[0.25f32; 3]; w * h];
        for f in ["direct.exr", "indirect.exr"] {
            crate::output::write_exr(&reference.join(f), 8, 8, &img(8, 8)).unwrap();
        }
        let missing = score(&ours, &reference, None, None).err().map(|e| format!("{e:#}"));
        assert!(missing.as_deref().is_some_and(|e| e.contains("direct.exr")), "{missing:?}");
        for f in ["direct.exr", "indirect.exr"] {
            crate::output::write_exr(&ours.join(f), 8, 6, &img(8, 6)).unwrap();
        }
        let mismatch = score(&ours, &reference, None, None).err().map(|e| format!("{e:#}"));
        assert!(mismatch.as_deref().is_some_and(|e| e.contains("8x6 but")), "{mismatch:?}");
        for f in ["direct.exr", "indirect.exr"] {
            crate::output::write_exr(&ours.join(f), 8, 8, &img(8, 8)).unwrap();
        }
        let ok = score(&ours, &reference, None, None);
        let _ = std::fs::remove_dir_all(&dir);
        assert_eq!(ok.unwrap().perceptual.picture_flip, 0.0);
    }
}
