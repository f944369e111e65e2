//! Latin hypercube without tables: dimension j puts sample i in stratum π_j(i) of
//! [0, N), π_j a seeded bijection computed per index (Kensler's hash-based
//! permutation, "Correlated Multi-Jittered Sampling", 2013, with cycle-walking).
//! `shaders/designs.wgsl` mirrors `permute`.

/// The largest N the permutation (32-bit) covers.
pub const MAX_SAMPLES: u64 = 1 << 31;

/// π(i) for a bijection of [0, n) chosen by `key`; needs 1 ≤ n ≤ 2³¹ and i < n.
pub fn permute(index: u32, n: u32, key: u32) -> u32 {
    let mut w = n.wrapping_sub(1);
    w |= w >> 1;
    w |= w >> 2;
    w |= w >> 4;
    w |= w >> 8;
    w |= w >> 16;
    let p = key;
    let mut i = index;
    // Each step is a bijection of the low bits under the mask w; walk until in range.
    loop {
        i ^= p;
        i = i.wrapping_mul(0xe170_893d);
        i ^= p >> 16;
        i ^= (i & w) >> 4;
        i ^= p >> 8;
        i = i.wrapping_mul(0x0929_eb3f);
        i ^= p >> 23;
        i ^= (i & w) >> 1;
        i = i.wrapping_mul(1 | p >> 27);
        i = i.wrapping_mul(0x6935_fa69);
        i ^= (i & w) >> 11;
        i = i.wrapping_mul(0x74dc_b303);
        i ^= (i & w) >> 2;
        i = i.wrapping_mul(0x9e50_1cc3);
        i ^= (i & w) >> 2;
        i = i.wrapping_mul(0xc860_a3df);
        i &= w;
        i ^= i >> 5;
        if i < n {
            break;
        }
    }
    ((i as u64 + p as u64) % n as u64) as u32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn is_a_bijection_for_awkward_sizes() {
        for n in [1u32, 2, 3, 7, 100, 1000, 1025, 4096] {
            let mut seen = vec![false; n as usize];
            for i in 0..n {
                let j = permute(i, n, 0xdead_beef) as usize;
                assert!(!seen[j], "n = {n}: {j} twice");
                seen[j] = true;
            }
        }
    }
}
