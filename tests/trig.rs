//! The core's own `sin` and `cos` against `libm`: within 1 ulp over a dense grid and at the
//! edges (multiples of pi/2, large arguments, subnormals, signed zeros, NaN, infinities).

use lagrange_lab::dynamics::trig::{
    MEDIUM_LIMIT, ROTATE_MAX, cos, rotate, sin, sincos, sincos_medium, stage_sincos, stage_sincos_lanes,
    turned_near, wrap_angle,
};
use std::f64::consts::{PI, TAU};

/// Distance in units in the last place between two finite doubles of the same sign (or both
/// zero); NaN only equals NaN.
fn ulps(a: f64, b: f64) -> u64 {
    if a.is_nan() || b.is_nan() {
        return if a.is_nan() && b.is_nan() { 0 } else { u64::MAX };
    }
    // Map the doubles onto a monotonic integer line (negative values below zero).
    let key = |v: f64| {
        let bits = v.to_bits() as i64;
        if bits < 0 { i64::MIN - bits } else { bits }
    };
    key(a).abs_diff(key(b))
}

fn check(x: f64, worst: &mut (u64, f64)) {
    let (s, c) = sincos(x);
    let ds = ulps(s, libm::sin(x));
    let dc = ulps(c, libm::cos(x));
    assert!(
        ds <= 1 && dc <= 1,
        "x = {x:e}: sin {s:e} vs {:e} ({ds} ulp), cos {c:e} vs {:e} ({dc} ulp)",
        libm::sin(x),
        libm::cos(x)
    );
    assert_eq!(s.to_bits(), sin(x).to_bits());
    assert_eq!(c.to_bits(), cos(x).to_bits());
    if ds.max(dc) > worst.0 {
        *worst = (ds.max(dc), x);
    }
}

#[test]
fn within_one_ulp_on_a_dense_grid() {
    let mut worst = (0, 0.0);
    // Two million points over [-8 pi, 8 pi], plus a sparser sweep out to 1e5.
    let n = 2_000_000;
    for k in 0..=n {
        let x = -8.0 * std::f64::consts::PI + 16.0 * std::f64::consts::PI * k as f64 / n as f64;
        check(x, &mut worst);
    }
    for k in 0..=200_000 {
        check(-1e5 + 1e-0 * k as f64 + 0.123_456_789, &mut worst);
    }
    // Pseudo-random arguments over many magnitudes (a fixed LCG, so the test is repeatable).
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    for _ in 0..500_000 {
        state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        let mantissa = (state >> 11) as f64 / (1u64 << 53) as f64;
        let exponent = ((state >> 3) % 60) as i32 - 40;
        let sign = if state & 1 == 0 { 1.0 } else { -1.0 };
        check(sign * mantissa * 2f64.powi(exponent), &mut worst);
    }
    eprintln!("largest difference from libm: {} ulp at x = {:e}", worst.0, worst.1);
}

#[test]
fn edges() {
    let mut worst = (0, 0.0);
    let pio2 = std::f64::consts::FRAC_PI_2;
    for k in -2000..=2000 {
        // Multiples of pi/2 and their neighbours, where the reduction cancels most.
        let x = k as f64 * pio2;
        for d in -4..=4_i64 {
            let near = f64::from_bits((x.to_bits() as i64 + d) as u64);
            check(near, &mut worst);
        }
    }
    for x in [
        0.0,
        -0.0,
        f64::MIN_POSITIVE,
        -f64::MIN_POSITIVE,
        5e-324,
        -5e-324,
        1e-310,
        1e-20,
        std::f64::consts::PI,
        -std::f64::consts::PI,
        MEDIUM_LIMIT,
        -MEDIUM_LIMIT,
        f64::from_bits(MEDIUM_LIMIT.to_bits() - 1),
        1e7,
        1e22,
        1e300,
        f64::MAX,
        -f64::MAX,
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ] {
        check(x, &mut worst);
    }
    // Signed zeros and tiny values come back exactly.
    assert_eq!(sin(-0.0).to_bits(), (-0.0f64).to_bits());
    assert_eq!(sin(0.0).to_bits(), 0.0f64.to_bits());
    assert_eq!(sin(5e-324), 5e-324);
    assert_eq!(cos(-0.0), 1.0);
    assert!(sin(f64::INFINITY).is_nan() && cos(f64::NEG_INFINITY).is_nan() && sin(f64::NAN).is_nan());
}

#[test]
fn the_branch_free_kernel_is_the_function_below_the_limit() {
    // The batched path calls `sincos_medium` on every lane: below the limit it must be `sincos`.
    for k in 0..100_000 {
        let x = -MEDIUM_LIMIT + 2.0 * MEDIUM_LIMIT * k as f64 / 100_000.0;
        let (a, b) = (sincos(x), sincos_medium(x));
        assert_eq!((a.0.to_bits(), a.1.to_bits()), (b.0.to_bits(), b.1.to_bits()), "x = {x}");
    }
}

#[test]
fn the_short_kernel_is_the_function_within_pi_over_4() {
    use lagrange_lab::dynamics::trig::{is_small, sincos_small};
    for k in 0..=200_000 {
        let x = -0.8 + 1.6 * k as f64 / 200_000.0;
        if is_small(x) {
            let (a, b) = (sincos_small(x), sincos_medium(x));
            assert_eq!((a.0.to_bits(), a.1.to_bits()), (b.0.to_bits(), b.1.to_bits()), "x = {x}");
        }
    }
    // Its edges: zeros of both signs, subnormals, every power of two down to the least
    // subnormal (where `x^2` underflows), either side of 2^-26 (below it `sin x` is `x`) and of
    // the pi/4 bound.
    let pio4_edge = f64::from_bits(0x3fe9_21fb_ffff_ffff);
    let mut edges = vec![0.0, -0.0, 5e-324, -5e-324, f64::MIN_POSITIVE, pio4_edge, -pio4_edge];
    for e in -1074..0 {
        // 2^e by its bits (normal, then subnormal).
        let p = f64::from_bits(if e >= -1022 { ((e + 1023) as u64) << 52 } else { 1 << (e + 1074) });
        edges.extend([p, -p, p * 1.5, -p * 1.5, f64::from_bits(p.to_bits() - 1)]);
    }
    let tiny = f64::from_bits(0x3e50_0000_0000_0000);
    edges.extend([f64::from_bits(tiny.to_bits() - 1), tiny, f64::from_bits(tiny.to_bits() + 1)]);
    for x in edges {
        assert!(is_small(x), "x = {x:e}");
        let (a, b) = (sincos_small(x), sincos_medium(x));
        assert_eq!((a.0.to_bits(), a.1.to_bits()), (b.0.to_bits(), b.1.to_bits()), "x = {x:e}");
    }
    assert!(!is_small(f64::from_bits(0x3fe9_21fc_0000_0000)) && !is_small(f64::NAN));
}

/// `rotate(sin a, cos a, d)` against `libm`'s `sin(a + d)` and `cos(a + d)`, where `a + d` is
/// exact (both on a grid of 2^-20): within the rounding of the angle-sum formula's few
/// operations (each at most half an ulp of what it sums, so a few ulps of `|sin a| + |cos a d|`)
/// plus `libm`'s own ulp.
#[test]
fn a_turn_is_the_sine_and_cosine_of_the_sum() {
    let eps = f64::EPSILON;
    let mut worst = 0.0f64;
    for i in -3200..=3200 {
        let a = i as f64 * 2f64.powi(-10);
        let (sa, ca) = (libm::sin(a), libm::cos(a));
        for j in (-16384..=16384).step_by(97) {
            let d = j as f64 * 2f64.powi(-20);
            assert!(d.abs() <= ROTATE_MAX);
            let (s, c) = rotate(sa, ca, d);
            let (rs, rc) = (libm::sin(a + d), libm::cos(a + d));
            let bound_s = 5.0 * eps * (sa.abs() + (ca * d).abs()) + 2.0 * eps * rs.abs();
            let bound_c = 5.0 * eps * (ca.abs() + (sa * d).abs()) + 2.0 * eps * rc.abs();
            assert!((s - rs).abs() <= bound_s, "a = {a}, d = {d}: sin {s:e} vs {rs:e}");
            assert!((c - rc).abs() <= bound_c, "a = {a}, d = {d}: cos {c:e} vs {rc:e}");
            worst = worst.max((s - rs).abs() / bound_s).max((c - rc).abs() / bound_c);
        }
    }
    // The bound is not loose by orders of magnitude: the worst case uses a good part of it.
    assert!(worst > 0.05, "worst {worst}");
}

/// A stage turns the step's `sin`/`cos` up to `ROTATE_MAX`, and beyond it (or for NaN) takes
/// the whole `sincos` of its own angle; the lanes choose lane by lane, with the same bits.
#[test]
fn a_stage_turns_near_and_takes_the_whole_function_far() {
    let a: f64 = 0.7;
    let (sa, ca) = sincos(a);
    let turns = [0.0, -0.0, 1e-3, -ROTATE_MAX, ROTATE_MAX, 0.015_625_000_000_001, -0.02, 0.5, f64::NAN, 3.0];
    let mut d = [0.0; 10];
    let mut angle = [0.0; 10];
    let (mut sin_a, mut cos_a) = ([0.0; 10], [0.0; 10]);
    for (l, &t) in turns.iter().enumerate() {
        d[l] = t;
        angle[l] = a + t;
        sin_a[l] = sa;
        cos_a[l] = ca;
        let (s, c) = stage_sincos(sa, ca, t, a + t);
        let expected = if t.abs() <= ROTATE_MAX { rotate(sa, ca, t) } else { sincos(a + t) };
        assert_eq!((s.to_bits(), c.to_bits()), (expected.0.to_bits(), expected.1.to_bits()), "turn {t}");
    }
    let (s, c) = stage_sincos_lanes(&sin_a, &cos_a, &d, &angle);
    for l in 0..turns.len() {
        let (es, ec) = stage_sincos(sa, ca, d[l], angle[l]);
        assert_eq!((s[l].to_bits(), c[l].to_bits()), (es.to_bits(), ec.to_bits()), "lane {l}");
    }
    // All near: the lanes turn, lane by lane as the scalar function does.
    let near = [1e-4; 10];
    let (s, c) = stage_sincos_lanes(&sin_a, &cos_a, &near, &angle);
    for l in 0..10 {
        let (es, ec) = stage_sincos(sa, ca, near[l], angle[l]);
        assert_eq!((s[l].to_bits(), c[l].to_bits()), (es.to_bits(), ec.to_bits()));
    }
}

#[test]
fn a_wrapped_angle_is_the_short_way_round_a_whole_number_of_turns_away() {
    for i in -200_000i32..=200_000 {
        let e = f64::from(i) * 1.37e-4 * f64::from(i.abs().max(1)).sqrt();
        let w = wrap_angle(e);
        // Within [-pi, pi], up to the rounding of the turns taken off.
        let slack = 4.0 * f64::EPSILON * e.abs().max(1.0);
        assert!(w.abs() <= PI + slack, "wrap({e}) = {w}");
        // A whole number of turns away: the same sine and cosine (libm's, independent).
        let turns = (e - w) / TAU;
        assert!((turns - turns.round()).abs() <= 1e-9 * turns.abs().max(1.0), "wrap({e}) = {w}");
        assert!((libm::sin(w) - libm::sin(e)).abs() <= slack * 8.0, "sin wrap({e})");
        assert!((libm::cos(w) - libm::cos(e)).abs() <= slack * 8.0, "cos wrap({e})");
        // Within half a turn it is the angle itself, bit for bit.
        if e.abs() < 0.999 * PI && e != 0.0 {
            assert_eq!(w.to_bits(), e.to_bits());
        }
    }
    assert_eq!(wrap_angle(0.0).to_bits(), 0.0f64.to_bits());
    assert!(wrap_angle(f64::NAN).is_nan());
    // The copy nearest a reference: unchanged where it is one, else whole turns away.
    assert_eq!(turned_near(3.0, 2.0).to_bits(), 3.0f64.to_bits());
    assert!((turned_near(-3.0, PI) - (TAU - 3.0)).abs() < 1e-15);
    assert!((turned_near(0.1, 5.0 * TAU) - (0.1 + 5.0 * TAU)).abs() < 1e-13);
}
