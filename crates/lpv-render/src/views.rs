//! View and projection matrices: the camera, and orthographic light views fitted to boxes.

use glam::{Mat4, Vec3};
use lpv_scene::Camera;

/// Clip from world for a perspective camera (wgpu depth 0..1).
pub fn camera_clip_from_world(c: &Camera, aspect: f32) -> Mat4 {
    let proj = if c.zfar.is_finite() {
        Mat4::perspective_rh(c.yfov, aspect, c.znear, c.zfar)
    } else {
        Mat4::perspective_infinite_rh(c.yfov, aspect, c.znear)
    };
    proj * Mat4::look_at_rh(c.eye, c.target, c.up)
}

/// An orthographic view along a light's direction.
#[derive(Clone, Copy, Debug)]
pub struct LightView {
    pub clip_from_world: Mat4,
    /// Area of one texel perpendicular to the light (m^2).
    pub texel_area: f32,
    /// The longer edge of one texel (m).
    pub texel_size: f32,
}

/// The eight corners of a box.
pub fn corners(min: Vec3, max: Vec3) -> [Vec3; 8] {
    std::array::from_fn(|i| {
        Vec3::new(
            if i & 1 == 0 { min.x } else { max.x },
            if i & 2 == 0 { min.y } else { max.y },
            if i & 4 == 0 { min.z } else { max.z },
        )
    })
}

/// An orthographic view looking along `direction` whose rectangle covers `cover` and whose depth
/// range covers both `cover` and `casters` (everything that may shadow what it covers), with
/// `resolution^2` texels.
pub fn fit_light_view(direction: Vec3, cover: &[Vec3], casters: &[Vec3], resolution: u32) -> LightView {
    fit_light_view_snapped(direction, cover, casters, resolution, None)
}

/// The light view's up vector for a light travelling along unit `d`: `+z` turned by the
/// shortest rotation from straight down (`-y`) to `d`. It turns continuously with `d`
/// everywhere but at `d = +y` (light travelling straight up, from a sun below the ground), so
/// the snapped texel lattice of [`fit_light_view_snapped`] turns smoothly as a sun passes
/// through the zenith, where a switch between two fixed up vectors would turn it by 90 degrees
/// at once.
pub fn light_up(d: Vec3) -> Vec3 {
    // Rodrigues' rotation of v = +z about k = a x d by the angle between a = -y and d:
    // v cos + k x v + k (k . v) / (1 + cos), cos = a . d; exact at d = a (no threshold).
    let a = Vec3::NEG_Y;
    let (k, cos) = (a.cross(d), a.dot(d));
    if cos <= -1.0 + 1e-6 {
        return Vec3::Z; // d = +y: any perpendicular will do
    }
    (Vec3::Z * cos + k.cross(Vec3::Z) + k * (k.z / (1.0 + cos))).normalize()
}

/// [`fit_light_view`], stabilized when `snap_block` is given (N.6.1): the rectangle is the
/// square around the bounding sphere of `cover`, so its texel size does not change as the light
/// turns, and its corner sits on a lattice of `snap_block` texels fixed in light space, so that
/// moving `cover` moves the texels by whole blocks and every texel (and every block that
/// downsampling merges) samples the same surface points as before. One block of texels is
/// spent on the slack the snapping needs.
pub fn fit_light_view_snapped(
    direction: Vec3,
    cover: &[Vec3],
    casters: &[Vec3],
    resolution: u32,
    snap_block: Option<u32>,
) -> LightView {
    let d = direction.normalize();
    let view = Mat4::look_to_rh(Vec3::ZERO, d, light_up(d));
    let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
    for p in cover {
        let v = view.transform_point3(*p);
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if let Some(block) = snap_block {
        let block = block.clamp(1, resolution / 2) as f32;
        let centre = cover.iter().copied().sum::<Vec3>() / cover.len().max(1) as f32;
        let radius = cover.iter().map(|p| p.distance(centre)).fold(0.0f32, f32::max).max(1e-6);
        let texel = 2.0 * radius / (resolution as f32 - block);
        let c = view.transform_point3(centre);
        let step = block * texel;
        let corner = ((c.truncate() - glam::Vec2::splat(radius)) / step).floor() * step;
        lo.x = corner.x;
        lo.y = corner.y;
        hi.x = corner.x + resolution as f32 * texel;
        hi.y = corner.y + resolution as f32 * texel;
    }
    let (mut zlo, mut zhi) = (lo.z, hi.z);
    for p in casters {
        let z = view.transform_point3(*p).z;
        zlo = zlo.min(z);
        zhi = zhi.max(z);
    }
    // View space looks down -z: near = -zhi, far = -zlo; a small margin keeps surfaces on the
    // box faces inside the depth range.
    let margin = 1e-3 * (zhi - zlo).max(1e-3);
    let proj = Mat4::orthographic_rh(lo.x, hi.x, lo.y, hi.y, -zhi - margin, -zlo + margin);
    let (w, h) = ((hi.x - lo.x) / resolution as f32, (hi.y - lo.y) / resolution as f32);
    LightView { clip_from_world: proj * view, texel_area: w * h, texel_size: w.max(h) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn light_view_covers_its_points() {
        let cover = corners(Vec3::new(-1.0, 0.0, -1.0), Vec3::new(1.0, 2.0, 1.0));
        let casters = corners(Vec3::splat(-3.0), Vec3::splat(3.0));
        let v = fit_light_view(Vec3::new(-0.5, -0.8, 0.1), &cover, &casters, 256);
        for p in cover.iter().chain(&casters) {
            let c = v.clip_from_world.project_point3(*p);
            assert!(c.z >= 0.0 && c.z <= 1.0, "{p} depth {}", c.z);
        }
        for p in &cover {
            let c = v.clip_from_world.project_point3(*p);
            assert!(c.x.abs() <= 1.0 + 1e-5 && c.y.abs() <= 1.0 + 1e-5, "{p} -> {c}");
        }
        // Texel area is the covered rectangle over the texel count.
        assert!(v.texel_area > 0.0 && v.texel_size * v.texel_size >= v.texel_area);
    }

    #[test]
    fn snapped_view_moves_in_whole_blocks_and_keeps_its_texel_size() {
        let cover = |o: Vec3| corners(o, o + Vec3::splat(2.0));
        let d = Vec3::new(-0.4, -0.8, 0.3);
        let a = fit_light_view_snapped(d, &cover(Vec3::ZERO), &[], 256, Some(2));
        let b = fit_light_view_snapped(d, &cover(Vec3::new(0.013, -0.02, 0.031)), &[], 256, Some(2));
        assert!((a.texel_area - b.texel_area).abs() < 1e-9, "texel size changed with translation");
        // A world point's texel coordinate is the same in both up to whole blocks.
        let p = Vec3::new(0.7, 0.4, 1.1);
        let texel = |v: &LightView| (v.clip_from_world.project_point3(p).truncate() * 0.5 + 0.5) * 256.0;
        let shift = texel(&a) - texel(&b);
        assert!(((shift / 2.0) - (shift / 2.0).round()).abs().max_element() < 1e-2, "shift {shift} texels");
        for q in cover(Vec3::new(0.013, -0.02, 0.031)) {
            let c = b.clip_from_world.project_point3(q);
            assert!(c.x.abs() <= 1.0 && c.y.abs() <= 1.0, "{q} outside the snapped view: {c}");
        }
        // Turning the light keeps the texel size.
        let turned = fit_light_view_snapped(Vec3::new(-0.3, -0.8, 0.45), &cover(Vec3::ZERO), &[], 256, Some(2));
        assert!((turned.texel_area - a.texel_area).abs() < 1e-9);
    }

    #[test]
    fn snapped_lattice_turns_smoothly_through_the_zenith() {
        // The sun passes overhead (12 degrees either side) in steps of 0.02 degrees; a point 1 m off the covered box's
        // centre must move by at most a couple of snapping blocks per step in the RSM, never
        // jump as the light's basis turns (a 90-degree turn moves it by ~100 texels here).
        let cover = corners(Vec3::splat(-1.0), Vec3::splat(1.0));
        let p = Vec3::new(0.6, 0.3, -0.7);
        let texel = |d: Vec3| {
            let v = fit_light_view_snapped(d, &cover, &[], 256, Some(2));
            (v.clip_from_world.project_point3(p).truncate() * 0.5 + 0.5) * 256.0
        };
        for axis in [Vec3::X, Vec3::Z, Vec3::new(1.0, 0.0, 1.0).normalize()] {
            let mut prev = None;
            for i in -600..=600 {
                let a = (i as f32 * 0.02).to_radians();
                let d = (-Vec3::Y * a.cos() + axis * a.sin()).normalize();
                let t = texel(d);
                assert!(
                    light_up(d).dot(d).abs() < 1e-5 && (light_up(d).length() - 1.0).abs() < 1e-5,
                    "{d} {}",
                    light_up(d)
                );
                if let Some(q) = prev {
                    let moved: glam::Vec2 = t - q;
                    assert!(
                        moved.abs().max_element() <= 4.5,
                        "sun at {:.2} deg towards {axis}: jumped {moved} texels",
                        i as f32 * 0.02
                    );
                }
                prev = Some(t);
            }
        }
    }

    #[test]
    fn straight_down_light_has_a_valid_basis() {
        let v = fit_light_view(Vec3::NEG_Y, &corners(Vec3::ZERO, Vec3::ONE), &[], 64);
        assert!(v.clip_from_world.is_finite());
        assert!((v.texel_area - 1.0 / 4096.0).abs() < 1e-6, "{}", v.texel_area);
    }
}

/// The widest field of view of a spot light's RSM: a spot whose outer cone is wider than half of
/// it injects nothing from its rim (its direct light is unaffected).
pub const MAX_SPOT_FOV: f32 = 160.0 * std::f32::consts::PI / 180.0;

/// A spot light's perspective view for its RSM (or one face of a point light's cube): from
/// `position` along the unit `axis`, a square field of view of `fov` (twice a spot's outer cone
/// angle, at most [`MAX_SPOT_FOV`]), depth from 1/1000 of the farthest of `cover` to just
/// beyond it. `texel_area` is the solid angle (sr) of a texel on the
/// axis, `(2 tan(fov / 2) / resolution)^2`; off the axis by `alpha` it is that times
/// `cos^3 alpha`.
pub fn spot_view(position: Vec3, axis: Vec3, fov: f32, cover: &[Vec3], resolution: u32) -> LightView {
    let fov = fov.clamp(1e-3, MAX_SPOT_FOV);
    let far = cover.iter().map(|c| (*c - position).length()).fold(1e-3f32, f32::max) * 1.01;
    let near = (far * 1e-3).max(1e-4);
    let up = light_up(axis);
    let clip_from_world = Mat4::perspective_rh(fov, 1.0, near, far) * Mat4::look_to_rh(position, axis, up);
    let texel = 2.0 * (0.5 * fov).tan() / resolution as f32;
    LightView { clip_from_world, texel_area: texel * texel, texel_size: texel * far }
}

/// KHR_lights_punctual's recommended window of a light's `range` at `distance`:
/// `clamp(1 - (d / range)^4, 0, 1)`, 1 for an infinite range (the shaders compute the same).
pub fn range_window(distance: f32, range: f32) -> f32 {
    (1.0 - (distance / range).powi(4)).clamp(0.0, 1.0)
}

/// KHR_lights_punctual's spot falloff at the cosine `cd` off the axis, between the cosines of the
/// inner and outer cone angles: `t^2`, `t` the linear ramp from the outer cone (0) to the inner
/// one (1), its width at least 0.001 as the specification writes it. The shaders (`direct.wgsl`,
/// `rsm.wgsl`) compute the same.
pub fn spot_falloff(cd: f32, cos_inner: f32, cos_outer: f32) -> f32 {
    let t = ((cd - cos_outer) / (cos_inner - cos_outer).max(0.001)).clamp(0.0, 1.0);
    t * t
}

#[cfg(test)]
mod spot_tests {
    use super::*;

    /// The specification's own formulation (lightAngleScale and lightAngleOffset, then the
    /// square of the saturated sum) against ours.
    #[test]
    fn spot_falloff_is_the_specification_formula() {
        for (inner, outer) in [(0.2f32, 0.6f32), (0.0, 0.785), (0.5, 0.5), (0.3, 1.5)] {
            let (ci, co) = (inner.cos(), outer.cos());
            let scale = 1.0 / (ci - co).max(0.001);
            let offset = -co * scale;
            for i in 0..=200 {
                let angle = i as f32 / 200.0 * 1.6;
                let cd = angle.cos();
                let want = (cd * scale + offset).clamp(0.0, 1.0).powi(2);
                let got = spot_falloff(cd, ci, co);
                assert!((got - want).abs() < 1e-5, "inner {inner} outer {outer} at {angle}: {got} vs {want}");
            }
        }
    }

    /// A texel's solid angle is `texel_area cos^3 alpha`: summed over the whole map it is the
    /// solid angle of the map's square pyramid, `4 asin(sin^2(fov / 2))`.
    #[test]
    fn spot_texels_tile_the_view_pyramid() {
        let n = 256;
        let view = spot_view(Vec3::ZERO, Vec3::NEG_Y, 1.2, &[Vec3::new(0.0, -5.0, 0.0)], n);
        let t = (0.6f64).tan();
        let mut sum = 0.0f64;
        for y in 0..n {
            for x in 0..n {
                let u = ((x as f64 + 0.5) / n as f64 * 2.0 - 1.0) * t;
                let v = ((y as f64 + 0.5) / n as f64 * 2.0 - 1.0) * t;
                let cos = 1.0 / (1.0 + u * u + v * v).sqrt();
                sum += view.texel_area as f64 * cos.powi(3);
            }
        }
        let want = 4.0 * ((0.6f64).sin().powi(2)).asin();
        assert!((sum - want).abs() < 1e-4 * want, "{sum} vs {want}");
    }
}
