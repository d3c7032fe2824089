use super::*;

fn close(a: DVec3, b: DVec3) -> bool {
    (a - b).abs().max_element() < 1e-12
}

#[test]
fn distance_attenuation_is_clamped_at_one() {
    // Default coefficients (0, 0, 1): 1/d^2, clamped below d = 1.
    assert_eq!(distance_attenuation(0.0, 0.0, 1.0, 2.0), 0.25);
    assert_eq!(distance_attenuation(0.0, 0.0, 1.0, 0.5), 1.0);
    // 1 / (0.25 + 0.5 * 2 + 0.125 * 4) = 1 / 1.75
    assert!((distance_attenuation(0.25, 0.5, 0.125, 2.0) - 1.0 / 1.75).abs() < 1e-15);
    // A zero denominator means no attenuation rather than infinity.
    assert_eq!(distance_attenuation(0.0, 0.0, 0.0, 3.0), 1.0);
}

#[test]
fn blinn_phong_terms_by_hand() {
    let m = Shading {
        kd: DVec3::new(0.5, 0.25, 1.0),
        ks: DVec3::splat(0.8),
        shininess: 2.0,
        ..Default::default()
    };
    let n = DVec3::Z;
    // Light at 60 degrees from the normal in the x-z plane, viewer along the normal.
    let l = DVec3::new(3f64.sqrt() / 2.0, 0.0, 0.5);
    let v = DVec3::Z;
    let (ndl, h, ndh, diffuse, specular) = shade_light(&m, n, l, v);
    assert!((ndl - 0.5).abs() < 1e-15);
    // H = normalize(L + V) bisects: 30 degrees from N, so N.H = cos 30.
    assert!((ndh - 3f64.sqrt() / 2.0).abs() < 1e-15);
    assert!(close(h, DVec3::new(0.5, 0.0, 3f64.sqrt() / 2.0)));
    assert!(close(diffuse, m.kd * 0.5));
    // ks (N.H)^2 = 0.8 * 0.75
    assert!(close(specular, DVec3::splat(0.6)));
}

/// kd = ks = 1, shininess 1: the shading terms are the dot products themselves.
fn white_phong() -> Shading {
    Shading {
        kd: DVec3::ONE,
        ks: DVec3::ONE,
        shininess: 1.0,
        ..Default::default()
    }
}

#[test]
fn light_behind_the_surface_contributes_nothing() {
    let m = white_phong();
    // N.L < 0 but N.H > 0 (viewer along N, light slightly below the horizon).
    let l = DVec3::new(1.0, 0.0, -0.1).normalize();
    let (ndl, _, ndh, d, s) = shade_light(&m, DVec3::Z, l, DVec3::Z);
    assert!(ndl < 0.0 && ndh > 0.0);
    assert_eq!(d, DVec3::ZERO);
    assert_eq!(s, DVec3::ZERO);
}

#[test]
fn light_in_the_tangent_plane_contributes_nothing() {
    // N.L = 0 exactly (light along the surface) while N.H = cos 45 > 0 (viewer along N): the
    // light is not in front of the surface, so neither diffuse nor specular light is added.
    let m = white_phong();
    let (ndl, _, ndh, d, s) = shade_light(&m, DVec3::Z, DVec3::X, DVec3::Z);
    assert_eq!(ndl, 0.0);
    assert!((ndh - 0.5f64.sqrt()).abs() < 1e-15);
    assert_eq!(d, DVec3::ZERO);
    assert_eq!(s, DVec3::ZERO);
}

#[test]
fn specular_power_of_zero_is_one() {
    // Shininess 0 (the default material) makes the specular term ks everywhere N.L > 0.
    assert_eq!(spec_pow(0.3, 0.0), 1.0);
    assert_eq!(spec_pow(0.5, 3.0), 0.125);
    assert!((spec_pow(0.5, 0.5) - 0.5f64.sqrt()).abs() < 1e-15);
}

#[test]
fn reflection_mirrors_about_the_normal() {
    let d = DVec3::new(1.0, -1.0, 0.0).normalize();
    assert!(close(
        reflect(d, DVec3::Y),
        DVec3::new(1.0, 1.0, 0.0).normalize()
    ));
}

#[test]
fn refraction_obeys_snell_and_detects_tir() {
    // 45 degrees into glass (1 -> 1.5): sin t = sin 45 / 1.5.
    let d = DVec3::new(1.0, -1.0, 0.0).normalize();
    let (cos_i, sin2_t, t) = refract(d, DVec3::Y, 1.0 / 1.5);
    let t = t.unwrap();
    assert!((cos_i - 0.5f64.sqrt()).abs() < 1e-15);
    let sin_t = (0.5f64.sqrt()) / 1.5;
    assert!((sin2_t - sin_t * sin_t).abs() < 1e-15);
    assert!((t.x - sin_t).abs() < 1e-15, "{t}");
    assert!((t.length() - 1.0).abs() < 1e-15);
    // T stays in the plane of incidence.
    assert_eq!(t.z, 0.0);
    // From glass to air beyond the critical angle (41.8 degrees): TIR.
    let (_, sin2_t, t) = refract(d, DVec3::Y, 1.5);
    assert!(sin2_t > 1.0);
    assert!(t.is_none());
    // Normal incidence passes straight through.
    let (_, _, t) = refract(DVec3::NEG_Y, DVec3::Y, 1.0 / 1.5);
    assert!(close(t.unwrap(), DVec3::NEG_Y));
}

#[test]
fn critical_angle_boundary() {
    // sin(theta_c) = 1 / 1.5. A hair inside transmits, a hair beyond is TIR.
    let theta_c = (1.0f64 / 1.5).asin();
    for (delta, tir) in [(-1e-9, false), (1e-9, true)] {
        let th = theta_c + delta;
        let d = DVec3::new(th.sin(), -th.cos(), 0.0);
        let (_, _, t) = refract(d, DVec3::Y, 1.5);
        assert_eq!(t.is_none(), tir, "delta {delta}");
    }
}

#[test]
fn grazing_ray_between_equal_indices_is_not_tir() {
    // eta = 1, cos_i = 0: sin^2 t = 1 exactly, the boundary itself. Snell with equal indices
    // gives theta_t = theta_i = 90 degrees: the ray goes on unbent, it is not reflected (TIR
    // is sin^2 t > 1 only).
    let (cos_i, sin2_t, t) = refract(DVec3::X, DVec3::Y, 1.0);
    assert_eq!(cos_i, 0.0);
    assert_eq!(sin2_t, 1.0);
    assert_eq!(t, Some(DVec3::X));
}

#[test]
fn schlick_at_normal_incidence_is_r0() {
    // ((n1 - n2) / (n1 + n2))^2 = (0.5 / 2.5)^2 = 0.04, from either side.
    assert!((schlick(1.0, 1.0, 1.5) - 0.04).abs() < 1e-15);
    assert!((schlick(1.0, 1.5, 1.0) - 0.04).abs() < 1e-15);
    // Grazing incidence from air reflects everything; beyond the critical angle from glass too.
    assert!((schlick(0.0, 1.0, 1.5) - 1.0).abs() < 1e-15);
    assert_eq!(schlick(0.1, 1.5, 1.0), 1.0);
}

#[test]
fn exact_fresnel_by_hand() {
    // Normal incidence: Rs = Rp = 0.04.
    let (rs, rp) = fresnel_rs_rp(1.0, 1.0, 1.5);
    assert!((rs - 0.04).abs() < 1e-15 && (rp - 0.04).abs() < 1e-15);
    // Brewster's angle tan(theta_B) = n_t / n_i: p-polarised light is not reflected at all.
    for (n_i, n_t) in [(1.0f64, 1.5f64), (1.5, 1.0), (1.0, 2.4)] {
        let theta_b = (n_t / n_i).atan();
        let (rs, rp) = fresnel_rs_rp(theta_b.cos(), n_i, n_t);
        assert!(rp < 1e-30, "Rp = {rp} at Brewster for {n_i} -> {n_t}");
        // Rs there is sin^2(theta_i - theta_t) / sin^2(theta_i + theta_t), theta_t = 90 - theta_i.
        let theta_t = std::f64::consts::FRAC_PI_2 - theta_b;
        let expect = ((theta_b - theta_t).sin() / (theta_b + theta_t).sin()).powi(2);
        assert!((rs - expect).abs() < 1e-12, "{rs} vs {expect}");
    }
    // Total internal reflection: everything reflects; the critical angle is the boundary.
    let theta_c = (1.0f64 / 1.5).asin();
    assert_eq!(fresnel_dielectric((theta_c + 1e-9).cos(), 1.5, 1.0), 1.0);
    assert!(fresnel_dielectric((theta_c - 1e-6).cos(), 1.5, 1.0) < 1.0);
    // Off contributes nothing; the enum dispatches to the functions.
    assert_eq!(Fresnel::Off.reflectance(0.3, 1.0, 1.5), 0.0);
    assert_eq!(
        Fresnel::Exact.reflectance(0.3, 1.0, 1.5),
        fresnel_dielectric(0.3, 1.0, 1.5)
    );
    assert_eq!(
        Fresnel::Schlick.reflectance(0.3, 1.0, 1.5),
        schlick(0.3, 1.0, 1.5)
    );
}

#[test]
fn schlick_tracks_the_exact_curve() {
    // Schlick's approximation stays within 0.036 of the exact reflectance from air into glass
    // (the largest gap, 0.0357, is near cos = 0.05).
    for k in 0..=1000 {
        let c = k as f64 / 1000.0;
        assert!(
            (schlick(c, 1.0, 1.5) - fresnel_dielectric(c, 1.0, 1.5)).abs() < 0.036,
            "cos {c}"
        );
    }
}

#[test]
fn beer_law_is_exponential_in_distance() {
    // kt = exp(-sigma): after distance d, exp(-sigma d).
    let sigma = DVec3::new(0.1, 1.0, 3.0);
    let kt = DVec3::new((-sigma.x).exp(), (-sigma.y).exp(), (-sigma.z).exp());
    for d in [0.0, 0.5, 1.0, 2.5, 10.0] {
        let a = beer_attenuation(kt, d);
        for c in 0..3 {
            assert!(
                (a[c] - (-sigma[c] * d).exp()).abs() < 1e-14,
                "d {d} channel {c}"
            );
        }
    }
    // One unit transmits exactly kt; clear stays clear; opaque is dark after any distance and
    // zero distance absorbs nothing (no 0 * inf).
    assert!(close(
        beer_attenuation(DVec3::new(0.5, 0.8, 1.0), 1.0),
        DVec3::new(0.5, 0.8, 1.0)
    ));
    assert_eq!(beer_attenuation(DVec3::ONE, 1e9), DVec3::ONE);
    assert_eq!(beer_attenuation(DVec3::ZERO, 1e-9), DVec3::ZERO);
    assert_eq!(beer_attenuation(DVec3::ZERO, 0.0), DVec3::ONE);
}

#[test]
fn defaults_are_the_course() {
    let o = TraceOptions::default();
    assert_eq!(o.fresnel, Fresnel::Off);
    assert!(!o.beer);
    assert_eq!(o.threshold, 0.0);
    assert_eq!(o.epsilon, EpsilonPolicy::Course);
}
