//! Seeded noise, the same numbers natively and in wasm: SplitMix64 for the bits, Box–Muller
//! (with `libm` and the core's own `sin`/`cos`) for normal numbers.

use super::trig;

/// SplitMix64 (Steele, Lea, Flood 2014): a 64-bit state, one addition and a mixing function
/// per number; good enough for noise, and exactly reproducible from its seed.
#[derive(Clone, Debug, PartialEq)]
pub struct Rng {
    state: u64,
    /// The second value of the last Box–Muller pair.
    spare: Option<f64>,
}

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self { state: seed, spare: None }
    }

    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in `(0, 1]`: 53 random bits, never 0 (the logarithm below needs that).
    fn uniform_open(&mut self) -> f64 {
        ((self.next_u64() >> 11) + 1) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// A standard normal number (Box–Muller, both values of each pair used).
    pub fn gaussian(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        let r = libm::sqrt(-2.0 * libm::log(self.uniform_open()));
        let angle = std::f64::consts::TAU * (self.uniform_open() - 0.5);
        let (s, c) = trig::sincos(angle);
        self.spare = Some(r * s);
        r * c
    }
}

/// The `k`-th standard normal number of the stream `seed`, without the numbers before it: a
/// value of a piecewise-constant noise signal is a pure function of its time.
pub fn gaussian_at(seed: u64, k: u64) -> f64 {
    // One SplitMix64 step from a state that mixes the seed and the index, then a fresh pair.
    let mut rng = Rng::new(seed ^ k.wrapping_mul(0xd1b5_4a32_d192_ed03));
    rng.next_u64();
    rng.gaussian()
}
