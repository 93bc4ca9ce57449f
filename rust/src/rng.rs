//! A small, fast, reproducible random-number generator: xoshiro256++ (Blackman & Vigna 2019)
//! seeded by SplitMix64 from (seed, stream), and standard normal variates by the ziggurat method
//! (Marsaglia & Tsang 2000, in Doornik's 2005 ZIGNOR form, 256 layers): one 64-bit draw per
//! variate on the fast path, which is 98.5 % of draws. Every Monte Carlo path has its own stream,
//! so results do not depend on the thread count.

use std::sync::OnceLock;

/// Number of ziggurat layers.
const ZIG_LAYERS: usize = 256;
/// Start of the tail, R, for 256 layers (Marsaglia & Tsang 2000).
const ZIG_R: f64 = 3.654_152_885_361_009;
/// Area of each layer, V, for 256 layers (Marsaglia & Tsang 2000).
const ZIG_V: f64 = 4.92867323399e-3;

/// Ziggurat tables: layer edges x[i] (x[0] = V/f(R), x[1] = R, …, x[256] = 0), the ratios
/// x[i+1]/x[i] and the density f(x[i]) = exp(−x[i]²/2).
struct Ziggurat {
    x: [f64; ZIG_LAYERS + 1],
    ratio: [f64; ZIG_LAYERS],
    density: [f64; ZIG_LAYERS + 1],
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
        let density = x.map(density);
        Ziggurat { x, ratio, density }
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
            // The wedge of layer i: a height uniform between f(x[i+1]) and f(x[i]) under f(x).
            let x = u * zig.x[i];
            let (f_inner, f_outer) = (zig.density[i + 1], zig.density[i]);
            if f_inner + self.uniform() * (f_outer - f_inner) < (-0.5 * x * x).exp() {
                return x;
            }
            (u, i) = candidate(self.next_u64());
        }
    }

    /// Uniform on (0, 1).
    #[inline]
    fn uniform_open(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) * (1.0 / (1u64 << 53) as f64)
    }
}

/// What [`LaneRngs::fill_normal_rows`] keeps of each row for the rare slow path: the random
/// bits (its candidates are recomputed from them) and the mask of the lanes that take it.
#[derive(Debug, Clone)]
pub struct NormalScratch<const N: usize> {
    bits: Vec<[u64; N]>,
    slow: Vec<u64>,
}

impl<const N: usize> NormalScratch<N> {
    /// Scratch for up to `rows` rows.
    pub fn new(rows: usize) -> Self {
        const { assert!(N <= 64, "the slow-path mask holds at most 64 lanes") };
        NormalScratch {
            bits: vec![[0; N]; rows],
            slow: vec![0; rows],
        }
    }
}

/// N independent xoshiro256++ streams in structure-of-arrays form, so that one draw in every
/// lane is a handful of vector instructions. Lane l produces exactly the numbers of the scalar
/// [`Xoshiro256pp`] it was built from (tested): the ziggurat's fast path runs for all lanes at
/// once, and a lane that needs the slow path (~1 % of draws) takes it on its own stream.
#[derive(Clone)]
pub struct LaneRngs<const N: usize> {
    s: [[u64; N]; 4],
    zig: &'static Ziggurat,
}

impl<const N: usize> std::fmt::Debug for LaneRngs<N> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LaneRngs").field("s", &self.s).finish()
    }
}

impl<const N: usize> LaneRngs<N> {
    /// The lanes' streams, lane l continuing `streams[l]`.
    pub fn from_streams(streams: [Xoshiro256pp; N]) -> Self {
        LaneRngs {
            s: std::array::from_fn(|k| std::array::from_fn(|l| streams[l].s[k])),
            zig: ziggurat(),
        }
    }

    /// Lane `l` as a scalar generator (its state is moved back by [`LaneRngs::set_lane`]).
    fn lane(&self, l: usize) -> Xoshiro256pp {
        Xoshiro256pp {
            s: std::array::from_fn(|k| self.s[k][l]),
            zig: self.zig,
        }
    }

    fn set_lane(&mut self, l: usize, rng: &Xoshiro256pp) {
        for k in 0..4 {
            self.s[k][l] = rng.s[k];
        }
    }

    /// The next 64-bit output of every lane.
    #[inline(always)]
    pub fn next_u64(&mut self) -> [u64; N] {
        let mut s = self.s;
        let out = xoshiro_step(&mut s);
        self.s = s;
        out
    }

    /// K standard normal variates in every lane, `out[r][l]` (the ziggurat of
    /// [`Xoshiro256pp::normal`], in blocks): each lane first draws K 64-bit numbers, one per
    /// variate, and runs the fast test on all of them at once (no branches, vectorised); each
    /// variate that fails it (1.5 %) then continues on its lane's stream, in the order r = 0..K.
    /// Every variate uses its own bits, so they are independent N(0, 1); a lane's values depend
    /// only on its own stream.
    #[inline(always)]
    pub fn fill_normal<const K: usize>(&mut self, out: &mut [[f64; N]; K]) {
        let mut scratch = NormalScratch::new(K);
        self.fill_normal_rows(out, &mut scratch);
    }

    /// [`LaneRngs::fill_normal`] for any number of rows, with the caller's scratch (sized for
    /// at least `out.len()` rows; nothing is allocated or cleared per call).
    #[inline(always)]
    pub fn fill_normal_rows(&mut self, out: &mut [[f64; N]], scratch: &mut NormalScratch<N>) {
        let zig = self.zig;
        let rows = out.len();
        let (kept, slow) = (&mut scratch.bits[..rows], &mut scratch.slow[..rows]);
        let mut any_slow = 0;
        // The streams' state in locals over the rows (in registers), stored before the slow
        // path continues them.
        let mut state = self.s;
        for r in 0..rows {
            let bits = xoshiro_step(&mut state);
            kept[r] = bits;
            let mut mask = 0u64;
            for l in 0..N {
                let (ur, i) = candidate(bits[l]);
                out[r][l] = ur * zig.x[i];
                mask |= u64::from(ur.abs() >= zig.ratio[i]) << l;
            }
            slow[r] = mask;
            any_slow |= mask;
        }
        self.s = state;
        if any_slow != 0 {
            // The failed candidates, in the order r = 0..rows, l = 0..N.
            for r in 0..rows {
                let mut mask = slow[r];
                while mask != 0 {
                    let l = mask.trailing_zeros() as usize;
                    mask &= mask - 1;
                    let (ur, i) = candidate(kept[r][l]);
                    let mut rng = self.lane(l);
                    out[r][l] = rng.normal_slow(ur, i);
                    self.set_lane(l, &rng);
                }
            }
        }
    }
}

/// One xoshiro256++ step of every lane (`s` = the state words, lane by lane): each operation
/// on whole arrays of lanes, so that it is one vector instruction (or a few) per operation.
#[inline(always)]
fn xoshiro_step<const N: usize>(s: &mut [[u64; N]; 4]) -> [u64; N] {
    let [s0, s1, s2, s3] = *s;
    let out: [u64; N] = std::array::from_fn(|l| {
        (s0[l].wrapping_add(s3[l]))
            .rotate_left(23)
            .wrapping_add(s0[l])
    });
    let t: [u64; N] = std::array::from_fn(|l| s1[l] << 17);
    let s2: [u64; N] = std::array::from_fn(|l| s2[l] ^ s0[l]);
    let s3: [u64; N] = std::array::from_fn(|l| s3[l] ^ s1[l]);
    let s1: [u64; N] = std::array::from_fn(|l| s1[l] ^ s2[l]);
    let s0: [u64; N] = std::array::from_fn(|l| s0[l] ^ s3[l]);
    let s2: [u64; N] = std::array::from_fn(|l| s2[l] ^ t[l]);
    let s3: [u64; N] = std::array::from_fn(|l| s3[l].rotate_left(45));
    *s = [s0, s1, s2, s3];
    out
}

/// x < 2⁵³ as f64, exactly, in two halves: (2⁸⁴ + 2³²x_hi − (2⁸⁴ + 2⁵²)) + (2⁵² + x_lo), both
/// sums exact, so the value is that of `x as f64` (tested). Vector instructions on every
/// instruction set (AVX2 has no 64-bit integer conversion, which would run lane by lane).
#[inline(always)]
fn exact_f64(x: u64) -> f64 {
    let high = f64::from_bits(0x4530_0000_0000_0000 | (x >> 32));
    let low = f64::from_bits(0x4330_0000_0000_0000 | (x & 0xFFFF_FFFF));
    (high - f64::from_bits(0x4530_0000_0010_0000)) + low
}

/// The ziggurat's candidate from 64 random bits: u uniform in (−1, 1) from the top 53 bits and
/// the layer from the low 8.
#[inline(always)]
fn candidate(bits: u64) -> (f64, usize) {
    let u = 2.0 * (exact_f64(bits >> 11) + 0.5) * (1.0 / (1u64 << 53) as f64) - 1.0;
    (u, (bits & (ZIG_LAYERS as u64 - 1)) as usize)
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

    /// The block semantics of [`LaneRngs::fill_normal`] for one lane, written with the scalar
    /// generator.
    fn block_of_normals<const K: usize>(rng: &mut Xoshiro256pp) -> [f64; K] {
        let candidates: [(f64, usize); K] = std::array::from_fn(|_| candidate(rng.next_u64()));
        candidates.map(|(u, i)| {
            if u.abs() < rng.zig.ratio[i] {
                u * rng.zig.x[i]
            } else {
                rng.normal_slow(u, i)
            }
        })
    }

    #[test]
    fn lanes_reproduce_the_scalar_streams() {
        // 8 lanes × 6 × 40 000 normals (≈ 29 000 slow-path draws), lane by lane, bit by bit.
        let mut scalar: Vec<Xoshiro256pp> = (0..8).map(|l| Xoshiro256pp::seed_from(9, l)).collect();
        let mut lanes = LaneRngs::<8>::from_streams(std::array::from_fn(|l| scalar[l].clone()));
        let mut block = [[0.0; 8]; 6];
        for k in 0..40_000 {
            lanes.fill_normal(&mut block);
            for (l, rng) in scalar.iter_mut().enumerate() {
                let expected = block_of_normals::<6>(rng);
                for r in 0..6 {
                    assert_eq!(block[r][l].to_bits(), expected[r].to_bits(), "{k} {r} {l}");
                }
            }
        }
        let raw = lanes.next_u64();
        for l in 0..8 {
            assert_eq!(raw[l], scalar[l].next_u64());
        }
    }

    #[test]
    fn block_normals_are_standard_normal_and_independent() {
        // Moments, the tail beyond R = 3.65 and the lag-one correlation within and across lanes.
        let mut lanes = LaneRngs::<8>::from_streams(std::array::from_fn(|l| {
            Xoshiro256pp::seed_from(5, l as u64)
        }));
        let mut block = [[0.0; 8]; 6];
        let mut values = Vec::new();
        for _ in 0..25_000 {
            lanes.fill_normal(&mut block);
            values.extend(block.iter().flatten());
        }
        let n = values.len() as f64;
        let mean = values.iter().sum::<f64>() / n;
        let var = values.iter().map(|v| v * v).sum::<f64>() / n;
        let kurt = values.iter().map(|v| v.powi(4)).sum::<f64>() / n;
        let tail = values.iter().filter(|v| v.abs() > 3.7).count() as f64 / n;
        let lag = values.windows(2).map(|w| w[0] * w[1]).sum::<f64>() / n;
        let se = 1.0 / n.sqrt();
        assert!(mean.abs() < 5.0 * se);
        assert!((var - 1.0).abs() < 5.0 * 2f64.sqrt() * se);
        assert!((kurt - 3.0).abs() < 5.0 * 96f64.sqrt() * se);
        // P(|Z| > 3.7) = 2.1563e-4.
        let p = 2.1563e-4;
        assert!((tail - p).abs() < 5.0 * (p / n).sqrt());
        assert!(lag.abs() < 5.0 * se);
    }

    #[test]
    fn the_two_half_conversion_is_exact() {
        // x < 2⁵³: the ends, every power of two and its neighbours, and random values.
        let mut r = Xoshiro256pp::seed_from(11, 0);
        let mut xs: Vec<u64> = vec![
            0,
            1,
            2,
            (1 << 32) - 1,
            1 << 32,
            (1 << 32) + 1,
            (1 << 53) - 1,
        ];
        xs.extend((0..53).flat_map(|k| [(1u64 << k) - 1, 1 << k, (1 << k) + 1]));
        xs.extend((0..100_000).map(|_| r.next_u64() >> 11));
        for x in xs.into_iter().filter(|&x| x < 1 << 53) {
            assert_eq!(exact_f64(x).to_bits(), (x as f64).to_bits(), "{x}");
            assert_eq!(exact_f64(x), (x as i64) as f64, "{x}");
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
