//! Local illumination of hair (paper section 4): Kajiya and Kay's model from
//! the hair tangent, and the paper's addition, shading with the volumetric
//! normal `N = grad S` (paper eq. 2) as a surface would, which approximates
//! the light scattered by neighbouring hairs.
//!
//! With `T` the unit hair tangent, `L` the unit direction toward the light and
//! `E` the unit *viewing ray* (from the eye toward the shaded point, the usual
//! sign convention of Kajiya and Kay), the Kajiya-Kay terms are
//!
//! ```text
//! diffuse  = Kd sin(T, L)
//! specular = Ks max(0, cos(T, L) cos(T, E) + sin(T, L) sin(T, E))^p
//! cos(T, X) = T.X,  sin(T, X) = sqrt(max(0, 1 - (T.X)^2))
//! ```
//!
//! (the specular base is the cosine of the angle between the eye and the cone
//! of mirror directions around the hair). The volumetric-normal model shades
//! the hair as a surface with the level-set normal `N`, Phong-like:
//!
//! ```text
//! diffuse  = Kd max(0, N.L)
//! specular = Ks max(0, R.V)^p,  R = 2 (N.L) N - L,  V = -E
//! ```
//!
//! and [`ShadingModel::Blend`] mixes the two linearly. The sines are clamped
//! square roots, so tangents parallel to the light or eye give 0, never NaN.

use hair_core::Vec3;

/// Which local illumination model lights the hair.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ShadingModel {
    /// Kajiya-Kay from the tangent alone.
    KajiyaKay,
    /// Phong-like about the per-vertex volumetric normal (falls back to
    /// Kajiya-Kay where no normals are supplied).
    Volumetric,
    /// `(1 - b) * KajiyaKay + b * Volumetric`, `b` in `[0, 1]`.
    Blend(f32),
}

impl ShadingModel {
    /// Weight of the volumetric model in `[0, 1]`.
    pub fn volumetric_weight(&self) -> f32 {
        match *self {
            ShadingModel::KajiyaKay => 0.0,
            ShadingModel::Volumetric => 1.0,
            ShadingModel::Blend(b) => {
                if b.is_nan() {
                    0.0
                } else {
                    b.clamp(0.0, 1.0)
                }
            }
        }
    }
}

/// Optical and reflectance parameters of the hair.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HairMaterial {
    /// Diffuse albedo (linear RGB).
    pub color: Vec3,
    /// Specular colour (linear RGB).
    pub specular_color: Vec3,
    /// Diffuse coefficient `Kd`.
    pub kd: f32,
    /// Specular coefficient `Ks`.
    pub ks: f32,
    /// Specular exponent `p`.
    pub shininess: f32,
    /// Ambient term, a fraction of the albedo added unshadowed.
    pub ambient: f32,
    /// Opacity of one strand where it covers a whole pixel, in `(0, 1]`.
    pub opacity: f32,
}

impl Default for HairMaterial {
    fn default() -> Self {
        Self {
            color: Vec3::new(0.42, 0.22, 0.10),
            specular_color: Vec3::new(1.0, 0.92, 0.85),
            kd: 0.8,
            ks: 0.35,
            shininess: 40.0,
            ambient: 0.12,
            opacity: 0.6,
        }
    }
}

/// The diffuse and specular factors of one light at one point (before the
/// light colour, albedo and shadowing).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ShadingTerms {
    /// Diffuse factor (includes `Kd`).
    pub diffuse: f32,
    /// Specular factor (includes `Ks`).
    pub specular: f32,
}

#[inline]
fn sin_from_cos(c: f32) -> f32 {
    (1.0 - c * c).max(0.0).sqrt()
}

/// Kajiya-Kay terms for unit tangent `t`, unit light direction `l` (toward the
/// light) and unit viewing ray `e` (eye toward the point).
#[inline]
pub fn kajiya_kay(t: Vec3, l: Vec3, e: Vec3, kd: f32, ks: f32, shininess: f32) -> ShadingTerms {
    let cos_tl = t.dot(&l).clamp(-1.0, 1.0);
    let cos_te = t.dot(&e).clamp(-1.0, 1.0);
    let sin_tl = sin_from_cos(cos_tl);
    let sin_te = sin_from_cos(cos_te);
    let base = (cos_tl * cos_te + sin_tl * sin_te).max(0.0);
    ShadingTerms {
        diffuse: kd * sin_tl,
        specular: ks * base.powf(shininess),
    }
}

/// Phong-like terms about the unit volumetric normal `n` (paper eq. 2),
/// with `l` toward the light and `e` the viewing ray.
#[inline]
pub fn volumetric_phong(n: Vec3, l: Vec3, e: Vec3, kd: f32, ks: f32, shininess: f32) -> ShadingTerms {
    let n_dot_l = n.dot(&l);
    if n_dot_l <= 0.0 {
        return ShadingTerms::default();
    }
    let r = n * (2.0 * n_dot_l) - l;
    let r_dot_v = (-r.dot(&e)).max(0.0);
    ShadingTerms {
        diffuse: kd * n_dot_l,
        specular: ks * r_dot_v.powf(shininess),
    }
}

/// The reflected radiance of one light at a hair point, in linear RGB:
/// `transmittance * light * (diffuse * albedo + specular * specular_color)`,
/// the terms mixed by `model`. `normal` is the volumetric normal, if any.
#[allow(
    clippy::too_many_arguments,
    reason = "called per shaded sample: plain scalars and vectors, no struct built per call"
)]
#[inline]
pub fn shade_hair(
    model: ShadingModel,
    material: &HairMaterial,
    tangent: Vec3,
    normal: Option<Vec3>,
    to_light: Vec3,
    view_ray: Vec3,
    light_color: Vec3,
    transmittance: f32,
) -> Vec3 {
    let m = material;
    let b = if normal.is_some() {
        model.volumetric_weight()
    } else {
        0.0
    };
    let mut terms = ShadingTerms::default();
    if b < 1.0 {
        let k = kajiya_kay(tangent, to_light, view_ray, m.kd, m.ks, m.shininess);
        terms.diffuse += (1.0 - b) * k.diffuse;
        terms.specular += (1.0 - b) * k.specular;
    }
    if let (true, Some(n)) = (b > 0.0, normal) {
        let v = volumetric_phong(n, to_light, view_ray, m.kd, m.ks, m.shininess);
        terms.diffuse += b * v.diffuse;
        terms.specular += b * v.specular;
    }
    let reflect = m.color * terms.diffuse + m.specular_color * terms.specular;
    reflect.component_mul(&light_color) * transmittance
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit(x: f32, y: f32, z: f32) -> Vec3 {
        Vec3::new(x, y, z).normalize()
    }

    #[test]
    fn kajiya_kay_hand_computed_case() {
        // T along x; L at 60 degrees from T; E at 30 degrees from T (ray pointing away from the eye).
        let t = Vec3::x();
        let l = unit(0.5, 3f32.sqrt() / 2.0, 0.0);
        let e = unit(3f32.sqrt() / 2.0, -0.5, 0.0);
        let k = kajiya_kay(t, l, e, 0.7, 0.5, 8.0);
        // sin(60) = 0.866.., base = cos60 cos30 + sin60 sin30 = 0.4330 + 0.4330 = 0.8660
        assert!((k.diffuse - 0.7 * 0.866_025_4).abs() < 1e-6);
        assert!((k.specular - 0.5 * 0.866_025_4f32.powi(8)).abs() < 1e-6);
    }

    #[test]
    fn kajiya_kay_specular_peaks_on_the_mirror_cone() {
        // A light at angle a to T reflects into the cone at angle pi - a; a viewing ray there
        // makes the base exactly 1.
        let t = Vec3::x();
        let a = 0.7f32;
        let l = Vec3::new(a.cos(), a.sin(), 0.0);
        let v_to_eye = Vec3::new(-a.cos(), 0.0, a.sin()); // on the cone, around the hair
        let k = kajiya_kay(t, l, -v_to_eye, 1.0, 1.0, 50.0);
        assert!((k.specular - 1.0).abs() < 1e-4, "{}", k.specular);
    }

    #[test]
    fn phong_hand_computed_case() {
        let n = Vec3::y();
        let l = unit(1.0, 1.0, 0.0);
        // mirror direction of l is (-1, 1, 0)/sqrt2; put the eye 30 degrees off it in the xy plane
        let ang = std::f32::consts::FRAC_PI_4 * 3.0 - 30f32.to_radians();
        let to_eye = Vec3::new(ang.cos(), ang.sin(), 0.0);
        let p = volumetric_phong(n, l, -to_eye, 0.6, 0.4, 10.0);
        assert!((p.diffuse - 0.6 * std::f32::consts::FRAC_1_SQRT_2).abs() < 1e-6);
        assert!((p.specular - 0.4 * (30f32.to_radians().cos()).powi(10)).abs() < 1e-5);
        // Light behind the surface: nothing.
        let back = volumetric_phong(n, -l, -to_eye, 0.6, 0.4, 10.0);
        assert_eq!(back, ShadingTerms::default());
    }

    #[test]
    fn tangent_parallel_to_light_or_eye_gives_no_nan() {
        let t = unit(0.3, -0.2, 0.9);
        for (l, e) in [
            (t, t),
            (t, -t),
            (-t, t),
            (t, unit(1.0, 0.0, 0.0)),
            (unit(0.0, 1.0, 0.0), -t),
        ] {
            // Nudge by an ulp-sized error as real normalised vectors have.
            let l = l * (1.0 + 1e-7);
            let k = kajiya_kay(t, l, e, 1.0, 1.0, 40.0);
            assert!(k.diffuse.is_finite() && k.specular.is_finite(), "{k:?}");
            let c = shade_hair(
                ShadingModel::Blend(0.5),
                &HairMaterial::default(),
                t,
                Some(t),
                l,
                e,
                Vec3::repeat(1.0),
                1.0,
            );
            assert!(c.iter().all(|v| v.is_finite()));
        }
        let k = kajiya_kay(t, t, t, 1.0, 1.0, 40.0);
        assert!(k.diffuse.abs() < 1e-3);
    }

    #[test]
    fn blend_is_linear_between_the_models() {
        let m = HairMaterial::default();
        let (t, n, l, e) = (
            unit(1.0, 0.2, 0.0),
            unit(0.0, 1.0, 0.3),
            unit(0.2, 1.0, 0.5),
            unit(0.0, -0.3, -1.0),
        );
        let kk = shade_hair(
            ShadingModel::KajiyaKay,
            &m,
            t,
            Some(n),
            l,
            e,
            Vec3::repeat(1.0),
            1.0,
        );
        let vol = shade_hair(
            ShadingModel::Volumetric,
            &m,
            t,
            Some(n),
            l,
            e,
            Vec3::repeat(1.0),
            1.0,
        );
        let half = shade_hair(
            ShadingModel::Blend(0.25),
            &m,
            t,
            Some(n),
            l,
            e,
            Vec3::repeat(1.0),
            1.0,
        );
        assert!((half - (kk * 0.75 + vol * 0.25)).norm() < 1e-6);
        assert!((kk - vol).norm() > 1e-3, "the models must differ for this case");
        // No normal: volumetric falls back to Kajiya-Kay.
        let fallback = shade_hair(
            ShadingModel::Volumetric,
            &m,
            t,
            None,
            l,
            e,
            Vec3::repeat(1.0),
            1.0,
        );
        assert_eq!(fallback, kk);
    }
}
