//! `sin` and `cos` of our own, written so that the same code runs on one value (the scalar
//! path) and on lanes of values (the batched path, [`super::batch`]) and gives the same bits in
//! both, natively and in wasm.
//!
//! The kernels are fdlibm's (the polynomials `libm` uses: Sun Microsystems, 1993, freely
//! redistributable), the argument reduction its Cody–Waite "medium" case. Unlike `libm`, every
//! argument takes the same path, with no branch: all three rounds of the reduction are
//! computed and the one fdlibm would stop at is chosen by a select, as is the quadrant, so a
//! vectorizing compiler can run lanes side by side. Only `|x| >= 2^20 pi/2` (far beyond any
//! angle these models reach) goes to `libm`'s Payne–Hanek reduction. Plain `+ - *` throughout:
//! Rust never contracts them into fused multiply-adds, on any target.
//!
//! Accuracy: within 1 ulp of `libm` (`tests/trig.rs` checks a dense grid and the edges).

/// Beyond this magnitude the reduction is not exact and `libm` takes over: `2^20 pi/2`.
pub const MEDIUM_LIMIT: f64 = 1_647_099.331_771_839_4;

// fdlibm's constants, by their bits.
const TOINT: f64 = 1.5 / f64::EPSILON;
const INV_PIO2: f64 = f64::from_bits(0x3fe4_5f30_6dc9_c883);
const PIO2_1: f64 = f64::from_bits(0x3ff9_21fb_5440_0000);
const PIO2_1T: f64 = f64::from_bits(0x3dd0_b461_1a62_6331);
const PIO2_2: f64 = f64::from_bits(0x3dd0_b461_1a60_0000);
const PIO2_2T: f64 = f64::from_bits(0x3ba3_198a_2e03_7073);
const PIO2_3: f64 = f64::from_bits(0x3ba3_198a_2e00_0000);
const PIO2_3T: f64 = f64::from_bits(0x397b_839a_2520_49c1);

const S1: f64 = f64::from_bits(0xbfc5_5555_5555_5549);
const S2: f64 = f64::from_bits(0x3f81_1111_1110_f8a6);
const S3: f64 = f64::from_bits(0xbf2a_01a0_19c1_61d5);
const S4: f64 = f64::from_bits(0x3ec7_1de3_57b1_fe7d);
const S5: f64 = f64::from_bits(0xbe5a_e5e6_8a2b_9ceb);
const S6: f64 = f64::from_bits(0x3de5_d93a_5acf_d57c);

const C1: f64 = f64::from_bits(0x3fa5_5555_5555_554c);
const C2: f64 = f64::from_bits(0xbf56_c16c_16c1_5177);
const C3: f64 = f64::from_bits(0x3efa_01a0_19cb_1590);
const C4: f64 = f64::from_bits(0xbe92_7e4f_809c_52ad);
const C5: f64 = f64::from_bits(0x3e21_ee9e_bdb4_b1c4);
const C6: f64 = f64::from_bits(0xbda8_fae9_be88_38d4);

/// Whether fdlibm's `sin`/`cos` take `x` as it is, without a reduction: `|x| <= pi/4` (the test
/// on the high word).
#[inline(always)]
pub fn is_small(x: f64) -> bool {
    (x.to_bits() >> 32) & 0x7fff_ffff <= 0x3fe9_21fb
}

/// `(sin x, cos x)` for `|x| < MEDIUM_LIMIT` (and NaN, infinities: NaN), without a branch.
/// Outside that range the result is inaccurate: use [`sincos`].
#[inline(always)]
pub fn sincos_medium(x: f64) -> (f64, f64) {
    let small = is_small(x);
    let (y0, y1, quadrant) = if small { (x, 0.0, 0) } else { reduce(x) };
    let (s, c) = kernels::<false>(x, y0, y1, small);
    // Quadrant 0: (s, c); 1: (c, -s); 2: (-s, -c); 3: (-c, s).
    let swap = quadrant & 1 == 1;
    let (s, c) = if swap { (c, s) } else { (s, c) };
    let s = if quadrant & 2 == 2 { -s } else { s };
    let c = if quadrant == 1 || quadrant == 2 { -c } else { c };
    (s, c)
}

/// [`sincos_medium`] where [`is_small`] holds: the same operations with the reduction left out
/// (so the same bits), a shorter chain for the scalar path and for lanes that are all small.
#[inline(always)]
pub fn sincos_small(x: f64) -> (f64, f64) {
    kernels::<true>(x, x, 0.0, true)
}

/// `x = n pi/2 + (y0 + y1)` with `|y0 + y1| <= pi/4`, and `n mod 4`.
#[inline(always)]
fn reduce(x: f64) -> (f64, f64, u64) {
    // `n` from the rounding of `x 2/pi`, whose last bits (`TOINT` puts the units in the lowest
    // bit of the mantissa) give `n mod 4`.
    let shifted = x * INV_PIO2 + TOINT;
    let n = shifted - TOINT;
    let quadrant = shifted.to_bits() & 3;
    // pi/2 in three 33-bit pieces, each with a tail: each product with `n` (at most 20 bits)
    // is exact. fdlibm takes the second and third rounds only where the first cancelled most
    // of `x` (its exponent fell by more than 16, then 49); here all three are computed and the
    // same choice made by selects.
    let r1 = x - n * PIO2_1;
    let w1 = n * PIO2_1T;
    let y0_1 = r1 - w1;
    let p2 = n * PIO2_2;
    let r2 = r1 - p2;
    let w2 = n * PIO2_2T - ((r1 - r2) - p2);
    let y0_2 = r2 - w2;
    let p3 = n * PIO2_3;
    let r3 = r2 - p3;
    let w3 = n * PIO2_3T - ((r2 - r3) - p3);
    let y0_3 = r3 - w3;
    let ex = exponent(x);
    let second = ex - exponent(y0_1) > 16;
    let third = ex - exponent(y0_2) > 49;
    let (r, w, y0) = match (second, third) {
        (false, _) => (r1, w1, y0_1),
        (true, false) => (r2, w2, y0_2),
        (true, true) => (r3, w3, y0_3),
    };
    (y0, (r - y0) - w, quadrant)
}

#[inline(always)]
fn exponent(v: f64) -> i64 {
    ((v.to_bits() >> 52) & 0x7ff) as i64
}

/// fdlibm's `__kernel_sin(y0, y1, iy)` (`iy = 0` where nothing was reduced: `small`) and
/// `__kernel_cos(y0, y1)`, with `sin x = x` below `2^-26`. `UNREDUCED`: every value is `x`
/// itself (`y1 = 0`), so the cosine's tail `y0 y1` is left out: `z rc - y0 0` is `z rc`, bit
/// for bit, since `z rc` is never `-0` (`z >= 0`, and `rc`'s leading term is positive).
#[inline(always)]
fn kernels<const UNREDUCED: bool>(x: f64, y0: f64, y1: f64, small: bool) -> (f64, f64) {
    let z = y0 * y0;
    let w = z * z;
    let r = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6);
    let v = z * y0;
    let sin_y = if small { y0 + v * (S1 + z * r) } else { y0 - ((z * (0.5 * y1 - v * r) - y1) - v * S1) };
    // Below 2^-26, sin x is x (its sign kept, -0 included).
    let sin_y = if (x.to_bits() >> 32) & 0x7fff_ffff < 0x3e50_0000 { x } else { sin_y };
    let rc = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
    let hz = 0.5 * z;
    let one_minus = 1.0 - hz;
    let tail = if UNREDUCED { z * rc } else { z * rc - y0 * y1 };
    let cos_y = one_minus + (((1.0 - one_minus) - hz) + tail);
    (sin_y, cos_y)
}

/// The largest turn [`rotate`] takes [rad]: `2^-6`. Where its short series are exact to far
/// below an ulp (the first terms left out are below `2^-72` and `2^-63`, a thousandth of an ulp
/// of the results near one).
pub const ROTATE_MAX: f64 = 0.015_625;

// sin d = d + d^3 (R1 + d^2 (R2 + d^2 R3)) and cos d = 1 + d^2 (Q1 + d^2 (Q2 + d^2 Q3)): the
// Taylor series, exact to `|d|^9 / 9!` and `d^8 / 8!` (below 2^-72 and 2^-63 at `ROTATE_MAX`).
const R1: f64 = -1.0 / 6.0;
const R2: f64 = 1.0 / 120.0;
const R3: f64 = -1.0 / 5040.0;
const Q1: f64 = -0.5;
const Q2: f64 = 1.0 / 24.0;
const Q3: f64 = -1.0 / 720.0;

/// `(sin(a + d), cos(a + d))` from `(sin a, cos a)` and a small turn `d` (`|d| <= ROTATE_MAX`):
/// the angle-sum formulas with short series for `sin d` and `cos d`, 21 operations against a
/// whole `sin`/`cos`'s 38. Within a few ulp of `sincos(a + d)` (it turns by `d` itself, where
/// `sincos` takes the rounded sum `a + d`).
#[inline(always)]
pub fn rotate(sin_a: f64, cos_a: f64, d: f64) -> (f64, f64) {
    let d2 = d * d;
    let sin_d = d + d * (d2 * (R1 + d2 * (R2 + d2 * R3)));
    let cos_d = 1.0 + d2 * (Q1 + d2 * (Q2 + d2 * Q3));
    (sin_a * cos_d + cos_a * sin_d, cos_a * cos_d - sin_a * sin_d)
}

/// `(sin, cos)` of an RK4 stage's angle `a + d` from the step's `(sin a, cos a)`: turned by
/// `d` where it is small enough ([`ROTATE_MAX`]; NaN is not), else [`sincos`] of the stage's
/// angle `angle` (the rounded `a + d`). What the scalar step and the lanes both take.
#[inline(always)]
pub fn stage_sincos(sin_a: f64, cos_a: f64, d: f64, angle: f64) -> (f64, f64) {
    if d.abs() <= ROTATE_MAX { rotate(sin_a, cos_a, d) } else { sincos(angle) }
}

/// [`sincos`] on lanes: the same bits in each, with the branch-free kernels where every lane
/// allows them.
#[inline(always)]
pub fn sincos_lanes<const L: usize>(x: &[f64; L]) -> ([f64; L], [f64; L]) {
    let (mut s, mut c) = ([0.0; L], [0.0; L]);
    let mut small = true;
    for &v in x {
        small &= is_small(v);
    }
    if small {
        for l in 0..L {
            (s[l], c[l]) = sincos_small(x[l]);
        }
        return (s, c);
    }
    // A small angle is neither far nor NaN: only look where one is not small.
    let mut far = false;
    for &v in x {
        far |= v.abs() >= MEDIUM_LIMIT || v.is_nan();
    }
    for l in 0..L {
        (s[l], c[l]) = if far { sincos(x[l]) } else { sincos_medium(x[l]) };
    }
    (s, c)
}

/// [`stage_sincos`] on lanes (`d`: the turns, `angle`: the stages' angles).
#[inline(always)]
pub fn stage_sincos_lanes<const L: usize>(
    sin_a: &[f64; L],
    cos_a: &[f64; L],
    d: &[f64; L],
    angle: &[f64; L],
) -> ([f64; L], [f64; L]) {
    let (mut s, mut c) = ([0.0; L], [0.0; L]);
    let mut near = true;
    for &v in d {
        near &= v.abs() <= ROTATE_MAX;
    }
    for l in 0..L {
        (s[l], c[l]) = rotate(sin_a[l], cos_a[l], d[l]);
    }
    if !near {
        // Some lane turns too far (a fast fall, a large step): those take the whole `sincos`.
        let (sw, cw) = sincos_lanes(angle);
        for l in 0..L {
            let turn = d[l].abs() <= ROTATE_MAX;
            s[l] = if turn { s[l] } else { sw[l] };
            c[l] = if turn { c[l] } else { cw[l] };
        }
    }
    (s, c)
}

/// `(sin x, cos x)`.
///
/// Out of line, as `libm`'s is: inlined into the robot's equations, the same instructions cost
/// the RK4 step 116 ns instead of 68 (the division there then waits on the whole kernel).
#[inline(never)]
pub fn sincos(x: f64) -> (f64, f64) {
    if is_small(x) { sincos_small(x) } else { reduced(x) }
}

#[inline(never)]
fn reduced(x: f64) -> (f64, f64) {
    if x.abs() < MEDIUM_LIMIT || x.is_nan() { sincos_medium(x) } else { large(x) }
}

#[cold]
#[inline(never)]
fn large(x: f64) -> (f64, f64) {
    libm::sincos(x)
}

/// `sin x`.
#[inline]
pub fn sin(x: f64) -> f64 {
    sincos(x).0
}

/// `cos x`.
#[inline]
pub fn cos(x: f64) -> f64 {
    sincos(x).1
}

/// `1 / (2 pi)`, rounded.
const INV_TAU: f64 = 1.0 / core::f64::consts::TAU;

/// The nearest whole number to `x` (ties to even), for `|x| < 2^51`: adding and taking off
/// `1.5 * 2^52` leaves no fraction bits (the reduction's own trick). Plain adds, with no call to
/// a rounding function (x86-64's baseline has no rounding instruction) and the same bits on one
/// value and on lanes, natively and in wasm.
#[inline(always)]
fn nearest_whole(x: f64) -> f64 {
    (x + TOINT) - TOINT
}

/// An angle's difference `e` [rad] taken the short way round: `e - 2 pi k` with `k` the
/// nearest whole number of turns (ties to even), so within `[-pi, pi]` up to rounding, for
/// `|e| < 2^53` (far beyond any state's range). Exact where `|e| < pi` (then `k = 0`: the same
/// bits, but `-0.0` becomes `+0.0`).
#[inline(always)]
pub fn wrap_angle(e: f64) -> f64 {
    e - nearest_whole(e * INV_TAU) * core::f64::consts::TAU
}

/// `v` [rad] moved by whole turns to within `pi` of `reference` (unchanged, bit for bit, where
/// it is already): where on a circle's copy an angle is read, as a filter comparing it with its
/// estimate needs it.
#[inline]
pub fn turned_near(v: f64, reference: f64) -> f64 {
    let turns = nearest_whole((reference - v) * INV_TAU);
    if turns != 0.0 { v + turns * core::f64::consts::TAU } else { v }
}
