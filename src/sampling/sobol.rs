//! Sobol' points in Gray-code order with Joe–Kuo direction numbers
//! (new-joe-kuo-6.21201, 64 dimensions), and hash-based Owen scrambling (Burley,
//! "Practical Hash-based Owen Scrambling", JCGT 2020, with Vegdahl's constants).
//! `shaders/designs.wgsl` mirrors `point` and `scramble`.

use std::sync::OnceLock;

/// Dimensions available.
pub const DIMENSIONS: usize = 64;
/// The largest N: 32-bit points.
pub const MAX_SAMPLES: u64 = 1 << 32;

static JOE_KUO: &str = include_str!("sobol_joe_kuo_64.txt");

/// Direction numbers v_j[k], k = 0..32, for the 64 dimensions.
pub fn directions() -> &'static [[u32; 32]] {
    static TABLE: OnceLock<Vec<[u32; 32]>> = OnceLock::new();
    TABLE.get_or_init(|| {
        let mut table = vec![[0u32; 32]; DIMENSIONS];
        for (k, v) in table[0].iter_mut().enumerate() {
            *v = 1 << (31 - k);
        }
        // Rows "d s a m_1 … m_s" for d = 2, 3, …; the file is part of the crate.
        for (row, line) in JOE_KUO.lines().skip(1).enumerate().take(DIMENSIONS - 1) {
            let fields: Vec<u32> = line
                .split_whitespace()
                .filter_map(|f| f.parse().ok())
                .collect();
            let (s, a) = (fields[1] as usize, fields[2]);
            let m = &fields[3..3 + s];
            let v = &mut table[row + 1];
            for (k, (slot, &mk)) in v.iter_mut().zip(m).enumerate().take(32) {
                *slot = mk << (31 - k);
            }
            for k in s..32 {
                let mut x = v[k - s] ^ (v[k - s] >> s);
                for i in 1..s {
                    if (a >> (s - 1 - i)) & 1 == 1 {
                        x ^= v[k - i];
                    }
                }
                v[k] = x;
            }
        }
        table
    })
}

/// Point `index` (Gray-code order) of dimension `dim`, as 32 bits.
pub fn point(index: u32, dim: usize) -> u32 {
    let v = &directions()[dim];
    let mut gray = index ^ (index >> 1);
    let mut x = 0u32;
    // One step per set bit, found by its position: a test of every bit
    // mispredicted about half the time (a tenth of the main study's time).
    while gray != 0 {
        x ^= v[gray.trailing_zeros() as usize];
        gray &= gray - 1;
    }
    x
}

/// A nested uniform (Owen) scramble: each bit flipped by a hash of the bits above it.
pub fn scramble(x: u32, seed: u32) -> u32 {
    let mut v = x.reverse_bits();
    v ^= v.wrapping_mul(0x3d20_adea);
    v = v.wrapping_add(seed);
    v = v.wrapping_mul((seed >> 16) | 1);
    v ^= v.wrapping_mul(0x0552_6c56);
    v ^= v.wrapping_mul(0x53a2_2864);
    v.reverse_bits()
}
