//! How numbers read in messages, tables and labels: short, exact where it matters, one way
//! everywhere (the CLI, the UI and error messages share these).

/// Formats a number the short way a person writes it: `100`, `0.5`, `2e-5`.
pub fn fmt_num(v: f64) -> String {
    if v.is_nan() {
        return "NaN".into();
    }
    if v.is_infinite() {
        return if v > 0.0 { "inf".into() } else { "-inf".into() };
    }
    let a = v.abs();
    if a != 0.0 && !(1e-3..1e6).contains(&a) { format!("{v:e}") } else { format!("{v}") }
}

/// Formats a number for display with at most `digits` significant digits (`0.4905` for
/// 0.49050000000000005); the value itself is not changed.
pub fn fmt_short(v: f64, digits: usize) -> String {
    if v == 0.0 {
        // Also -0 (a product with a zero, a reflected rest): shown as what it is, zero.
        return "0".into();
    }
    if !v.is_finite() {
        return fmt_num(v);
    }
    let magnitude = libm::floor(libm::log10(v.abs())) as i32;
    let decimals = (digits as i32 - 1 - magnitude).max(0) as usize;
    if !(-4..6).contains(&magnitude) {
        let text = format!("{v:.*e}", digits.saturating_sub(1));
        // Trim trailing zeros of the mantissa: 2.00000e-5 -> 2e-5.
        return match text.split_once('e') {
            Some((m, e)) if m.contains('.') => {
                format!("{}e{e}", m.trim_end_matches('0').trim_end_matches('.'))
            }
            _ => text,
        };
    }
    let text = format!("{v:.decimals$}");
    if text.contains('.') { text.trim_end_matches('0').trim_end_matches('.').to_string() } else { text }
}

/// A number with `decimals` digits after the point (`-1.250`), or in scientific notation where
/// that would show no digit or too many (`3.125e-6`, `2.500e8`).
pub fn fmt_fixed(v: f64, decimals: usize) -> String {
    // -0 reads 0.000 (adding +0 makes it +0).
    let v = v + 0.0;
    let a = v.abs();
    if v.is_finite() && a != 0.0 && (a < libm::pow(10.0, -(decimals as f64)) || a >= 1e6) {
        format!("{v:.decimals$e}")
    } else {
        format!("{v:.decimals$}")
    }
}

/// A complex number `re ± im i` with `decimals` digits after the point in each part; a real
/// number (no imaginary part, or one below `1e-12` of the magnitude) without it.
pub fn fmt_complex(re: f64, im: f64, decimals: usize) -> String {
    if im.abs() <= 1e-12 * libm::hypot(re, im) {
        fmt_fixed(re, decimals)
    } else {
        let sign = if im < 0.0 { '-' } else { '+' };
        format!("{} {sign} {}i", fmt_fixed(re, decimals), fmt_fixed(im.abs(), decimals))
    }
}

/// A duration the way a person reads it: `0.65 ms`, `12 µs`, `1.5 s`.
pub fn fmt_duration(seconds: f64) -> String {
    let (value, unit) = if seconds >= 1.0 {
        (seconds, "s")
    } else if seconds >= 1e-3 {
        (seconds * 1e3, "ms")
    } else {
        (seconds * 1e6, "µs")
    };
    format!("{} {unit}", fmt_short(value, 3))
}
