//! Deterministic randomness for simulation: a seeded PRNG, Gaussian noise and the simulated
//! laser tracker. Our own small generator, so that a seed gives the same poses and noise on
//! every platform and every release.

use nalgebra::Vector3;

/// xoshiro256** seeded through SplitMix64: fast, small state, good statistics.
#[derive(Clone, Debug)]
pub struct Rng {
    s: [u64; 4],
    /// A spare Gaussian from the last Box–Muller pair.
    spare: Option<f64>,
}

impl Rng {
    /// A generator from a 64-bit seed.
    pub fn new(seed: u64) -> Rng {
        let mut z = seed;
        let mut next = || {
            z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut x = z;
            x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            x ^ (x >> 31)
        };
        Rng {
            s: [next(), next(), next(), next()],
            spare: None,
        }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.s;
        let result = s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        result
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    /// Uniform integer in [0, n); 0 when n is 0.
    pub fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            return 0;
        }
        (self.uniform() * n as f64) as usize % n
    }

    /// Standard normal, by Box–Muller.
    pub fn gaussian(&mut self) -> f64 {
        if let Some(g) = self.spare.take() {
            return g;
        }
        let u1 = 1.0 - self.uniform(); // (0, 1]
        let u2 = self.uniform();
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (2.0 * std::f64::consts::PI * u2).sin_cos();
        self.spare = Some(r * s);
        r * c
    }
}

/// A simulated laser tracker: the true point plus independent Gaussian noise per axis.
#[derive(Clone, Debug)]
pub struct Tracker {
    /// Standard deviation of the noise on each axis, mm.
    pub sigma_mm: f64,
    /// The noise source.
    pub rng: Rng,
}

impl Tracker {
    /// A tracker with noise `sigma_mm` (mm, per axis) and a seed.
    pub fn new(sigma_mm: f64, seed: u64) -> Tracker {
        Tracker {
            sigma_mm,
            rng: Rng::new(seed),
        }
    }

    /// What the tracker reads for a true point (mm).
    pub fn measure(&mut self, truth_mm: &Vector3<f64>) -> Vector3<f64> {
        if self.sigma_mm == 0.0 {
            return *truth_mm;
        }
        let n = Vector3::new(
            self.rng.gaussian(),
            self.rng.gaussian(),
            self.rng.gaussian(),
        );
        truth_mm + n * self.sigma_mm
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_same_seed_gives_the_same_stream() {
        let mut a = Rng::new(7);
        let mut b = Rng::new(7);
        let mut c = Rng::new(8);
        let xa: Vec<u64> = (0..5).map(|_| a.next_u64()).collect();
        let xb: Vec<u64> = (0..5).map(|_| b.next_u64()).collect();
        let xc: Vec<u64> = (0..5).map(|_| c.next_u64()).collect();
        assert_eq!(xa, xb);
        assert_ne!(xa, xc);
    }

    #[test]
    fn gaussian_has_unit_variance_and_zero_mean() {
        let mut r = Rng::new(1);
        let n = 20000;
        let xs: Vec<f64> = (0..n).map(|_| r.gaussian()).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(mean.abs() < 0.03, "mean {mean}");
        assert!((var - 1.0).abs() < 0.05, "var {var}");
    }

    #[test]
    fn uniform_stays_in_range() {
        let mut r = Rng::new(3);
        for _ in 0..1000 {
            let u = r.range(-2.0, 5.0);
            assert!((-2.0..5.0).contains(&u));
            assert!(r.below(7) < 7);
        }
    }
}
