//! How a run is cut to the adapter's limits: frequencies into groups whose
//! histograms fit a storage binding, samples into chunks whose band-worst
//! buffer and per-tile partial sums fit one, tiles into a 2-D dispatch within
//! the workgroups allowed per dimension.

use super::layout::WORKGROUP;
use crate::engine::SPAN;
use crate::error::{Error, Result};
use crate::stats::histogram::BINS;

/// The largest buffer one storage binding can hold.
fn binding_bytes(limits: &wgpu::Limits) -> u64 {
    limits
        .max_storage_buffer_binding_size
        .min(limits.max_buffer_size)
}

/// The most bytes of histograms one frequency group holds (1638 rows of one
/// spec), whatever the binding allows. On lavapipe (Mesa 22.3, 128 MB
/// bindings) the atomic counts of a group's rows past about 95 MB were lost:
/// rows past the 2331st came back empty (BENCHMARKS.md). A smaller group costs
/// one more pass over each tile's coefficients per group, nothing per frequency.
pub const GROUP_HIST_BYTES: u64 = 64 << 20;

/// The cuts of `evaluate`.
#[derive(Debug, Clone, Copy)]
pub struct EvaluationCuts {
    /// Samples per workgroup tile.
    pub per_tile: u64,
    /// Frequencies per group (the last may hold fewer).
    pub group_size: u64,
    /// Samples per chunk, whole tiles.
    pub chunk: u64,
    pub tiles_max: u64,
    pub per_dim: u64,
}

impl EvaluationCuts {
    /// `caps`: (samples per chunk, frequencies per group) at most, below the limits.
    /// Each spec has its own rows (one per frequency of the group and its
    /// band-worst) and its own band-worst value per sample.
    pub fn new(
        limits: &wgpu::Limits,
        adapter: &str,
        (freqs, specs): (u64, u64),
        samples_per_thread: u32,
        caps: (u64, u64),
    ) -> Result<EvaluationCuts> {
        let per_tile = (WORKGROUP * samples_per_thread) as u64;
        let binding = binding_bytes(limits);
        let specs = specs.max(1);
        // Frequencies per group: specs × (group + 1) rows of BINS counts must fit
        // one binding and GROUP_HIST_BYTES.
        let max_rows = binding.min(GROUP_HIST_BYTES) / (BINS as u64 * 4) / specs;
        if max_rows < 2 {
            return Err(Error::Gpu(format!(
                "{adapter}: storage bindings of {binding} bytes cannot hold {} histograms",
                2 * specs
            )));
        }
        let group_size = freqs.min(max_rows - 1).min(caps.1);
        let rows_max = specs * (group_size + 1);
        // Samples per chunk: the band buffer (4 B per spec and sample, and the
        // sample's failure mask) and the partial sums (8 B per tile and row) must
        // fit one binding; tiles fit a 2-D dispatch.
        let per_dim = limits.max_compute_workgroups_per_dimension as u64;
        let mut chunk = caps.0.min(binding / (4 * (specs + 1)));
        chunk = chunk.min(binding / (8 * rows_max) * per_tile);
        chunk = chunk.min(per_dim * per_dim * per_tile);
        chunk = (chunk / per_tile).max(1) * per_tile;
        // Whole blocks of the row sums where it holds one, so that a range cut
        // at multiples of SPAN is chunked at them too (mod.rs: `blocks`).
        if chunk >= SPAN {
            chunk -= chunk % SPAN;
        }
        Ok(EvaluationCuts {
            per_tile,
            group_size,
            chunk,
            tiles_max: chunk / per_tile,
            per_dim,
        })
    }

    /// (first, count) of each frequency group.
    pub fn groups(&self, freqs: u64) -> Vec<(u64, u64)> {
        let mut groups = Vec::new();
        let mut first = 0u64;
        while first < freqs {
            let count = self.group_size.min(freqs - first);
            groups.push((first, count));
            first += count;
        }
        groups
    }
}

/// Tiles of a sensitivity chunk at most: each tile's partial sums, `bytes_per_tile`,
/// must fit one binding, the tiles a 2-D dispatch, and the samples `max_chunk`.
pub fn sensitivity_tiles(
    limits: &wgpu::Limits,
    bytes_per_tile: u64,
    tile: u64,
    max_chunk: u64,
) -> u64 {
    let per_dim = limits.max_compute_workgroups_per_dimension as u64;
    (binding_bytes(limits) / bytes_per_tile)
        .min(per_dim * per_dim)
        .min(max_chunk.div_ceil(tile))
        .max(1)
}

/// A chunk's tiles laid out in a 2-D dispatch, rows of `x` tiles.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TileGrid {
    pub tiles: u64,
    pub x: u64,
    pub y: u64,
}

impl TileGrid {
    pub fn new(samples: u64, per_tile: u64, per_dim: u64) -> TileGrid {
        let tiles = samples.div_ceil(per_tile);
        let x = tiles.min(per_dim);
        TileGrid {
            tiles,
            x,
            y: tiles.div_ceil(x),
        }
    }
}
