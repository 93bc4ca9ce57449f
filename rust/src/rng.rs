//! A small, fast, reproducible random-number generator: xoshiro256++ (Blackman & Vigna 2019)
//! seeded by SplitMix64 from (seed, stream), and standard normal variates by the ziggurat method
//! (Marsaglia & Tsang 2000, in Doornik's 2005 ZIGNOR form, 128 layers): one 64-bit draw per
//! variate on the fast path, which is ~99 % of draws. Every Monte Carlo path has its own stream,
//! so results do not depend on the thread count.

use std::sync::OnceLock;

/// Number of ziggurat layers.
const ZIG_LAYERS: usize = 128;
/// Start of the tail, R, for 128 layers (Doornik 2005).
const ZIG_R: f64 = 3.442619855899;
/// Area of each layer, V, for 128 layers (Doornik 2005).
const ZIG_V: f64 = 9.91256303526217e-3;

/// Ziggurat tables: layer edges x[i] (x[0] = V/f(R), x[1] = R, …, x[128] = 0) and the ratios
/// x[i+1]/x[i].
struct Ziggurat {
    x: [f64; ZIG_LAYERS + 1],
    ratio: [f64; ZIG_LAYERS],
}

fn ziggurat() -> &'static Ziggurat {
    static TABLES: OnceLock<Ziggurat> = OnceLock::new();
    TABLES.get_or_init(|| {
        let density = |x: f64| (-0.5 * x * x).exp();
        let mut x = [0.0; ZIG_LAYERS + 1];
        x[0] = ZIG_V / density(ZIG_R);
        x[1] = ZIG_R;
        for i in 2..ZIG_LAYERS {
            x[i] = (-2.0 * (ZIG_V / x[i - 1] + density(x[i - 1])).ln()).sqrt();
        }
        x[ZIG_LAYERS] = 0.0;
        let ratio = std::array::from_fn(|i| x[i + 1] / x[i]);
        Ziggurat { x, ratio }
    })
}

/// xoshiro256++ state.
#[derive(Clone)]
pub struct Xoshiro256pp {
    s: [u64; 4],
    zig: &'static Ziggurat,
}

impl std::fmt::Debug for Xoshiro256pp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Xoshiro256pp").field("s", &self.s).finish()
    }
}

fn splitmix64(x: &mut u64) -> u64 {
    *x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *x;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl Xoshiro256pp {
    /// The generator of stream `stream` (e.g. the path index) for a user seed.
    pub fn seed_from(seed: u64, stream: u64) -> Self {
        let mut a = seed;
        let mut b = stream ^ 0x5851_F42D_4C95_7F2D;
        let mut x = splitmix64(&mut a) ^ splitmix64(&mut b).rotate_left(17);
        let mut s = [0u64; 4];
        for v in &mut s {
            *v = splitmix64(&mut x);
        }
        if s.iter().all(|&v| v == 0) {
            s[0] = 1;
        }
        Xoshiro256pp { s, zig: ziggurat() }
    }

    /// The next 64 random bits.
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.s;
        let result = (s[0].wrapping_add(s[3])).rotate_left(23).wrapping_add(s[0]);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        result
    }

    /// Uniform on [0, 1) with 53 random bits.
    #[inline]
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// A standard normal variate (ziggurat).
    #[inline(always)]
    pub fn normal(&mut self) -> f64 {
        let bits = self.next_u64();
        // 53 high bits: u uniform in (−1, 1); 7 low bits: the layer.
        let u = 2.0 * ((bits >> 11) as f64 + 0.5) * (1.0 / (1u64 << 53) as f64) - 1.0;
        let i = (bits & (ZIG_LAYERS as u64 - 1)) as usize;
        if u.abs() < self.zig.ratio[i] {
            return u * self.zig.x[i];
        }
        self.normal_slow(u, i)
    }

    /// The rare rejection path of the ziggurat (the tail and the wedges), then a fresh draw.
    #[cold]
    #[inline(never)]
    fn normal_slow(&mut self, mut u: f64, mut i: usize) -> f64 {
        let zig = self.zig;
        loop {
            if u.abs() < zig.ratio[i] {
                return u * zig.x[i];
            }
            if i == 0 {
                // The tail beyond R (Marsaglia 1964).
                loop {
                    let x = -(self.uniform_open()).ln() / ZIG_R;
                    let y = -(self.uniform_open()).ln();
                    if 2.0 * y >= x * x {
                        return if u > 0.0 { ZIG_R + x } else { -ZIG_R - x };
                    }
                }
            }
            let x = u * zig.x[i];
            let f0 = (-0.5 * (zig.x[i] * zig.x[i] - x * x)).exp();
            let f1 = (-0.5 * (zig.x[i + 1] * zig.x[i + 1] - x * x)).exp();
            if f1 + self.uniform() * (f0 - f1) < 1.0 {
                return x;
            }
            let bits = self.next_u64();
            u = 2.0 * ((bits >> 11) as f64 + 0.5) * (1.0 / (1u64 << 53) as f64) - 1.0;
            i = (bits & (ZIG_LAYERS as u64 - 1)) as usize;
        }
    }

    /// Uniform on (0, 1).
    #[inline]
    fn uniform_open(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) * (1.0 / (1u64 << 53) as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_moments() {
        let mut r = Xoshiro256pp::seed_from(42, 7);
        let n = 400_000;
        let (mut s1, mut s2, mut s4) = (0.0, 0.0, 0.0);
        for _ in 0..n {
            let z = r.normal();
            s1 += z;
            s2 += z * z;
            s4 += z * z * z * z;
        }
        let nf = n as f64;
        assert!((s1 / nf).abs() < 5.0 / nf.sqrt());
        assert!((s2 / nf - 1.0).abs() < 5.0 * 2f64.sqrt() / nf.sqrt());
        assert!((s4 / nf - 3.0).abs() < 5.0 * 96f64.sqrt() / nf.sqrt());
    }

    #[test]
    fn normal_distribution_function() {
        // Empirical CDF against Φ at several points, including the tail beyond R = 3.44.
        let mut r = Xoshiro256pp::seed_from(3, 1);
        let n = 2_000_000;
        let xs: Vec<f64> = (0..n).map(|_| r.normal()).collect();
        // Φ(x) for x = 0, ±0.5, ±1, ±2, ±3, 3.5, 4 (Abramowitz & Stegun tables).
        let table = [
            (-3.0, 0.0013498980316301),
            (-2.0, 0.0227501319481792),
            (-1.0, 0.1586552539314571),
            (-0.5, 0.3085375387259869),
            (0.0, 0.5),
            (0.5, 0.6914624612740131),
            (1.0, 0.8413447460685429),
            (2.0, 0.9772498680518208),
            (3.0, 0.9986501019683699),
            (3.5, 0.9997673709209645),
            (4.0, 0.9999683287581669),
        ];
        for (x, phi) in table {
            let f = xs.iter().filter(|&&v| v <= x).count() as f64 / n as f64;
            let se = (phi * (1.0 - phi) / n as f64).sqrt();
            assert!((f - phi).abs() < 5.0 * se, "x = {x}: {f} vs {phi}");
        }
    }

    #[test]
    fn streams_differ_and_repeat() {
        let a: Vec<u64> = (0..4)
            .map(|_| Xoshiro256pp::seed_from(1, 0).next_u64())
            .collect();
        assert!(a.windows(2).all(|w| w[0] == w[1]));
        assert_ne!(
            Xoshiro256pp::seed_from(1, 0).next_u64(),
            Xoshiro256pp::seed_from(1, 1).next_u64()
        );
    }
}
