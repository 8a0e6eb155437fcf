//! Two-band real spherical harmonics: the CPU (f64) reference of the functions in `sh.wgsl`.
//!
//! Coefficient order is `[Y0,0, Y1,-1, Y1,0, Y1,1]`, the orthonormal real basis
//! `Y0,0 = 1 / (2 sqrt(pi))`, `(Y1,-1, Y1,0, Y1,1) = sqrt(3 / (4 pi)) (y, z, x)`, without the
//! Condon-Shortley sign (the sign is a convention; dropping it keeps the band-1 terms a plain
//! scaled direction). The same order is used for every SH vector on the GPU (`vec4<f32>` with
//! `.x = Y0,0`, `.yzw = band 1`).
//!
//! What a coefficient vector means in `lpv`: the radiant intensity `I(w)` (W/sr) that a grid cell
//! emits in the direction of travel `w`. See `docs/technique.md`.

use glam::DVec3;

/// `Y0,0 = 1 / (2 sqrt(pi))`.
pub const SH_C0: f64 = 0.282_094_791_773_878_14;
/// Band-1 normalisation `sqrt(3 / (4 pi))`.
pub const SH_C1: f64 = 0.488_602_511_902_919_9;
/// Band 0 of the clamped cosine lobe `max(0, n.w)` projected onto the basis: `pi * Y0,0 = sqrt(pi) / 2`.
pub const LOBE_C0: f64 = 0.886_226_925_452_758;
/// Band 1 of the clamped cosine lobe: `(2 pi / 3) * sqrt(3 / (4 pi)) = sqrt(pi / 3)`, times `n`.
pub const LOBE_C1: f64 = 1.023_326_707_946_488_5;

/// A two-band SH vector, `[Y0,0, Y1,-1, Y1,0, Y1,1]`.
pub type Sh4 = [f64; 4];

/// The basis functions evaluated in unit direction `w`.
pub fn sh_basis(w: DVec3) -> Sh4 {
    [SH_C0, SH_C1 * w.y, SH_C1 * w.z, SH_C1 * w.x]
}

/// The function an SH vector represents, evaluated in direction `w`.
pub fn sh_eval(sh: &Sh4, w: DVec3) -> f64 {
    sh_dot(sh, &sh_basis(w))
}

pub fn sh_dot(a: &Sh4, b: &Sh4) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]
}

pub fn sh_add_scaled(acc: &mut Sh4, v: &Sh4, s: f64) {
    for i in 0..4 {
        acc[i] += v[i] * s;
    }
}

/// Projection of the clamped cosine lobe `max(0, n.w)` for unit `n`. For a non-unit `n` this is
/// the projection of a blend of lobes whose mean axis is `n` (the projection is linear).
pub fn sh_project_cosine_lobe(n: DVec3) -> Sh4 {
    [LOBE_C0, LOBE_C1 * n.y, LOBE_C1 * n.z, LOBE_C1 * n.x]
}

/// The integral of the SH function over the whole sphere: `4 pi Y0,0 c0 = 2 sqrt(pi) c0`.
/// For an intensity vector this is the flux it emits (W).
pub fn sh_integral(sh: &Sh4) -> f64 {
    2.0 * std::f64::consts::PI.sqrt() * sh[0]
}

/// `E(m) = int L(w) max(0, w.m) dw` for the radiance function `L` given by `sh`: the convolution
/// with the clamped cosine, which in two bands is the dot product with the projected lobe.
/// Irradiance on a surface with normal `n` from light travelling in direction `w` is
/// `sh_irradiance(sh, -n)`.
pub fn sh_irradiance(sh: &Sh4, m: DVec3) -> f64 {
    sh_dot(sh, &sh_project_cosine_lobe(m))
}

/// Band-2 normalisation of `Y2,-2 = c xy`, `Y2,-1 = c yz`, `Y2,1 = c xz`: `sqrt(15 / pi) / 2`.
pub const SH_C2: f64 = 1.092_548_430_592_079_2;
/// `Y2,0 = c (3 z^2 - 1)`: `sqrt(5 / pi) / 4`.
pub const SH_C2_0: f64 = 0.315_391_565_252_520_05;
/// `Y2,2 = c (x^2 - y^2)`: `sqrt(15 / pi) / 4`.
pub const SH_C2_2: f64 = 0.546_274_215_296_039_6;

/// A blocking function in bands 0 and 2, `[Y0,0, Y2,-2, Y2,-1, Y2,0, Y2,1, Y2,2]`: what the
/// geometry volume stores. Band 1 is absent because a blocker is two-sided: its blocking
/// `|n.w|` is even in `w`, so every odd band vanishes.
pub type Sh6 = [f64; 6];

/// Bands 0 and 2 of the real SH basis in unit direction `w`.
pub fn sh6_basis(w: DVec3) -> Sh6 {
    [
        SH_C0,
        SH_C2 * w.x * w.y,
        SH_C2 * w.y * w.z,
        SH_C2_0 * (3.0 * w.z * w.z - 1.0),
        SH_C2 * w.x * w.z,
        SH_C2_2 * (w.x * w.x - w.y * w.y),
    ]
}

pub fn sh6_eval(sh: &Sh6, w: DVec3) -> f64 {
    let b = sh6_basis(w);
    (0..6).map(|i| sh[i] * b[i]).sum()
}

/// Projection of `|n.w|` for unit `n` onto bands 0 and 2. A zonal function `sum_l a_l P_l(n.w)`
/// has coefficients `a_l 4 pi / (2l + 1) Y_lm(n)`; for `|t|`, `a_0 = 1/2` and `a_2 = 5/8`, so the
/// coefficients are `2 pi Y0,0 = sqrt(pi)` and `(pi / 2) Y2,m(n)`. The projection evaluates to
/// `1/2 + (5/8) P2(n.w)`: 9/8 along the normal, 3/16 (never negative) in the surface's plane.
pub fn sh6_project_abs_cosine(n: DVec3) -> Sh6 {
    let y = sh6_basis(n);
    let half_pi = 0.5 * std::f64::consts::PI;
    [std::f64::consts::PI.sqrt(), half_pi * y[1], half_pi * y[2], half_pi * y[3], half_pi * y[4], half_pi * y[5]]
}

/// Projection of `(n.w)^2` for unit `n` onto bands 0 and 2, which hold it exactly:
/// `t^2 = 1/3 + (2/3) P2(t)`, so (as for `|n.w|`) the coefficients are
/// `(1/3) 4 pi Y0,0 = (2/3) sqrt(pi)` and `(2/3) (4 pi / 5) Y2,m(n) = (8 pi / 15) Y2,m(n)`.
pub fn sh6_project_squared_cosine(n: DVec3) -> Sh6 {
    let y = sh6_basis(n);
    let c2 = 8.0 * std::f64::consts::PI / 15.0;
    [SQUARED_COSINE_C0, c2 * y[1], c2 * y[2], c2 * y[3], c2 * y[4], c2 * y[5]]
}

/// Band 0 of [`sh6_project_squared_cosine`] for any `n`, `(2/3) sqrt(pi)`: a sum of such
/// projections weighted by areas holds the total area as its first coefficient over this.
pub const SQUARED_COSINE_C0: f64 = 1.181_635_900_603_677_2;

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// The six coefficients `closed` against a QMC projection of `f` onto bands 0 and 2.
    fn assert_projection_matches_qmc(closed: &Sh6, f: impl Fn(DVec3) -> f64) {
        let count = 1 << 16;
        let mut qmc = [0.0; 6];
        for w in sphere_qmc(count) {
            let b = sh6_basis(w);
            for i in 0..6 {
                qmc[i] += b[i] * f(w) * 4.0 * PI / count as f64;
            }
        }
        for i in 0..6 {
            assert!((qmc[i] - closed[i]).abs() < 2e-3, "coefficient {i}: QMC {} closed {}", qmc[i], closed[i]);
        }
    }

    #[test]
    fn squared_cosine_projection_is_exact() {
        assert!((SQUARED_COSINE_C0 - 2.0 / 3.0 * PI.sqrt()).abs() < 1e-15);
        for n in [DVec3::Z, DVec3::new(1.0, 2.0, -3.0).normalize(), DVec3::new(-0.3, -0.9, 0.2).normalize()] {
            let closed = sh6_project_squared_cosine(n);
            assert_projection_matches_qmc(&closed, |w| n.dot(w).powi(2));
            // Bands 0 and 2 hold (n.w)^2 whole: exact everywhere, zero in the plane.
            for w in sphere_qmc(256) {
                let got = sh6_eval(&closed, w);
                assert!((got - n.dot(w).powi(2)).abs() < 1e-12, "({n}.{w})^2 = {got}");
            }
        }
    }

    /// Uniform sphere directions from a 2D Sobol' sequence (Owen-scrambled).
    fn sphere_qmc(n: u32) -> impl Iterator<Item = DVec3> {
        (0..n).map(|i| {
            let u = sobol_burley::sample(i, 0, 7) as f64;
            let v = sobol_burley::sample(i, 1, 7) as f64;
            let z = 1.0 - 2.0 * u;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let phi = 2.0 * PI * v;
            DVec3::new(r * phi.cos(), r * phi.sin(), z)
        })
    }

    fn qmc_project(f: impl Fn(DVec3) -> f64, n: u32) -> Sh4 {
        let mut acc = [0.0; 4];
        for w in sphere_qmc(n) {
            sh_add_scaled(&mut acc, &sh_basis(w), f(w));
        }
        acc.map(|c| c * 4.0 * PI / n as f64)
    }

    #[test]
    fn constants_match_closed_forms() {
        assert!((SH_C0 - 0.5 / PI.sqrt()).abs() < 1e-15);
        assert!((SH_C1 - (3.0 / (4.0 * PI)).sqrt()).abs() < 1e-15);
        assert!((LOBE_C0 - PI.sqrt() / 2.0).abs() < 1e-15);
        assert!((LOBE_C1 - (PI / 3.0).sqrt()).abs() < 1e-15);
    }

    #[test]
    fn basis_is_orthonormal_under_qmc() {
        let n = 1 << 16;
        for i in 0..4 {
            let m = qmc_project(|w| sh_basis(w)[i], n);
            for (j, &v) in m.iter().enumerate() {
                let want = if i == j { 1.0 } else { 0.0 };
                assert!((v - want).abs() < 2e-3, "<Y{i},Y{j}> = {v}, want {want}");
            }
        }
    }

    #[test]
    fn cosine_lobe_projection_matches_qmc() {
        for n in [DVec3::Z, DVec3::new(1.0, 2.0, -3.0).normalize(), DVec3::new(-0.3, -0.9, 0.2).normalize()] {
            let qmc = qmc_project(|w| n.dot(w).max(0.0), 1 << 16);
            let closed = sh_project_cosine_lobe(n);
            for i in 0..4 {
                assert!(
                    (qmc[i] - closed[i]).abs() < 2e-3,
                    "n={n} coefficient {i}: QMC {} closed {}",
                    qmc[i],
                    closed[i]
                );
            }
        }
    }

    #[test]
    fn lobe_flux_is_one() {
        // int max(0, n.w) dw = pi: a lobe scaled by Phi/pi carries flux Phi.
        let lobe = sh_project_cosine_lobe(DVec3::new(0.2, -0.5, 0.7).normalize());
        assert!((sh_integral(&lobe) - PI).abs() < 1e-12);
    }

    #[test]
    fn irradiance_matches_qmc_for_constant_and_linear_radiance() {
        // For a radiance field inside two bands the two-band convolution is exact.
        let sh = [0.8, 0.1, -0.3, 0.25];
        for m in [DVec3::X, DVec3::new(0.3, 0.4, -0.8).normalize()] {
            let mut e = 0.0;
            let n = 1 << 16;
            for w in sphere_qmc(n) {
                e += sh_eval(&sh, w) * w.dot(m).max(0.0);
            }
            e *= 4.0 * PI / n as f64;
            let closed = sh_irradiance(&sh, m);
            assert!((e - closed).abs() < 2e-3 * closed.abs().max(1.0), "m={m}: QMC {e} closed {closed}");
        }
    }

    #[test]
    fn band_two_basis_is_orthonormal_under_qmc() {
        let n = 1 << 16;
        for i in 0..6 {
            for j in 0..6 {
                let mut acc = 0.0;
                for w in sphere_qmc(n) {
                    acc += sh6_basis(w)[i] * sh6_basis(w)[j];
                }
                let v = acc * 4.0 * PI / n as f64;
                let want = if i == j { 1.0 } else { 0.0 };
                assert!((v - want).abs() < 3e-3, "<B{i},B{j}> = {v}, want {want}");
            }
        }
        assert!((SH_C2 - 0.5 * (15.0 / PI).sqrt()).abs() < 1e-15);
        assert!((SH_C2_0 - 0.25 * (5.0 / PI).sqrt()).abs() < 1e-15);
        assert!((SH_C2_2 - 0.25 * (15.0 / PI).sqrt()).abs() < 1e-15);
    }

    #[test]
    fn abs_cosine_projection_matches_qmc_and_closed_form() {
        for n in [DVec3::Y, DVec3::new(1.0, 2.0, -3.0).normalize(), DVec3::new(-0.3, -0.9, 0.2).normalize()] {
            let closed = sh6_project_abs_cosine(n);
            assert_projection_matches_qmc(&closed, |w| n.dot(w).abs());
            let count = 1 << 16;
            for w in sphere_qmc(256) {
                let t = n.dot(w);
                let want = 0.5 + 0.625 * 0.5 * (3.0 * t * t - 1.0);
                let got = sh6_eval(&closed, w);
                assert!((got - want).abs() < 1e-12, "B({w}) = {got}, want {want}");
                assert!(got >= 3.0 / 16.0 - 1e-12, "blocking must stay non-negative: {got}");
            }
            // Cauchy: a two-sided flat blocker's mean projected area over all directions is half its area.
            let mean: f64 = sphere_qmc(count).map(|w| sh6_eval(&closed, w)).sum::<f64>() / count as f64;
            assert!((mean - 0.5).abs() < 1e-3, "mean blocking {mean}");
        }
    }

    #[test]
    fn uniform_radiance_gives_pi_times_radiance() {
        // L = 1 everywhere: c0 = 1 / Y0,0, E = pi.
        let sh = [1.0 / SH_C0, 0.0, 0.0, 0.0];
        assert!((sh_irradiance(&sh, DVec3::Y) - PI).abs() < 1e-12);
    }
}
