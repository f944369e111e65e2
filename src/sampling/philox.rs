//! Philox4x32-10 (Salmon et al., "Parallel random numbers: as easy as 1, 2, 3",
//! SC 2011), the counter-based generator of Random123. A block is a pure function
//! of (counter, key), so any sample can be drawn alone and chunking, threads or
//! GPU workgroups never change a sample. `shaders/philox.wgsl` mirrors `block`.

use rand::{RngCore, SeedableRng};

const M0: u32 = 0xD251_1F53;
const M1: u32 = 0xCD9E_8D57;
const W0: u32 = 0x9E37_79B9;
const W1: u32 = 0xBB67_AE85;

#[inline(always)]
fn mulhilo(a: u32, b: u32) -> (u32, u32) {
    let p = a as u64 * b as u64;
    ((p >> 32) as u32, p as u32)
}

/// Ten rounds of Philox4x32 on one 128-bit counter under a 64-bit key.
#[inline]
pub fn block(counter: [u32; 4], key: [u32; 2]) -> [u32; 4] {
    let mut c = counter;
    let mut k = key;
    for round in 0..10 {
        if round > 0 {
            k[0] = k[0].wrapping_add(W0);
            k[1] = k[1].wrapping_add(W1);
        }
        let (hi0, lo0) = mulhilo(M0, c[0]);
        let (hi1, lo1) = mulhilo(M1, c[2]);
        c = [hi1 ^ c[1] ^ k[0], lo1, hi0 ^ c[3] ^ k[1], lo0];
    }
    c
}

/// The study seed as a Philox key.
pub fn key(seed: u64) -> [u32; 2] {
    [seed as u32, (seed >> 32) as u32]
}

/// Streams of the counter's last word, one per use, so that uses never overlap.
pub mod stream {
    /// Uniforms of the design (MC draws, LHS jitter).
    pub const DESIGN: u32 = 0;
    /// Per-dimension keys: LHS permutations, Sobol scrambles.
    pub const DIMENSION_KEYS: u32 = 1;
    /// Bootstrap resampling of the sensitivity batches.
    pub const BOOTSTRAP: u32 = 2;
    /// Measurement noise at a grid frequency (counter word 2: its index).
    pub const NOISE: u32 = 3;
    /// Measurement noise at a calibration frequency (word 2: its index).
    pub const CALIBRATION_NOISE: u32 = 4;
}

/// The 32-bit draw of design dimension `dim` for sample `index`: counter
/// (index as u64, dim / 4, stream), word dim % 4.
#[inline]
pub fn draw(key: [u32; 2], index: u64, dim: u32, stream: u32) -> u32 {
    block([index as u32, (index >> 32) as u32, dim / 4, stream], key)[(dim % 4) as usize]
}

/// Philox4x32-10 as a rand generator: counter mode from a starting counter.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Philox4x32 {
    key: [u32; 2],
    counter: [u32; 4],
    buffer: [u32; 4],
    used: usize,
}

impl Philox4x32 {
    pub fn new(key: [u32; 2], counter: [u32; 4]) -> Self {
        Philox4x32 {
            key,
            counter,
            buffer: [0; 4],
            used: 4,
        }
    }

    fn refill(&mut self) {
        self.buffer = block(self.counter, self.key);
        self.used = 0;
        // 128-bit increment of the counter.
        for word in self.counter.iter_mut() {
            *word = word.wrapping_add(1);
            if *word != 0 {
                break;
            }
        }
    }
}

impl RngCore for Philox4x32 {
    fn next_u32(&mut self) -> u32 {
        if self.used == 4 {
            self.refill();
        }
        let x = self.buffer[self.used];
        self.used += 1;
        x
    }

    fn next_u64(&mut self) -> u64 {
        let lo = self.next_u32() as u64;
        let hi = self.next_u32() as u64;
        lo | (hi << 32)
    }

    fn fill_bytes(&mut self, dest: &mut [u8]) {
        for chunk in dest.chunks_mut(4) {
            let bytes = self.next_u32().to_le_bytes();
            chunk.copy_from_slice(&bytes[..chunk.len()]);
        }
    }
}

impl SeedableRng for Philox4x32 {
    /// The 64-bit key, little-endian; the counter starts at zero.
    type Seed = [u8; 8];

    fn from_seed(seed: [u8; 8]) -> Self {
        Philox4x32::new(key(u64::from_le_bytes(seed)), [0; 4])
    }

    fn seed_from_u64(state: u64) -> Self {
        Philox4x32::new(key(state), [0; 4])
    }
}
