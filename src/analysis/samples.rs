//! The first samples of a run, recomputed on the CPU in f64 for `samples.parquet`:
//! each factor's value in its SI unit and the band-worst metric, in batches, so
//! that keeping 10⁷ samples costs one batch of memory, not all of them.

use crate::engine::cpu::CpuBackend;
use crate::engine::plan::Plan;
use crate::engine::TILE;
use crate::error::Result;
use crate::model::factors::Factor;
use crate::stats::accumulator::Accumulators;

/// Samples per batch: one parquet row group (polars' default row group size).
pub const BATCH: u64 = 1024 * TILE / 4;

/// Samples [start, start + len) of a plan.
#[derive(Debug, Clone, PartialEq)]
pub struct SampleBatch {
    pub start: u64,
    /// Each factor the study names, with its value per sample (SI).
    pub values: Vec<(Factor, Vec<f64>)>,
    /// Per spec, the band-worst metric |m| per sample.
    pub band_worst: Vec<Vec<f64>>,
    /// φ̂ per sample, rad, with the axis-corrected reduction.
    pub phi_hat: Option<Vec<f64>>,
    /// In a lot, whether each sample's closed loop is stable (an unstable one
    /// has no band-worst metric and fails every spec).
    pub stable: Option<Vec<bool>>,
    len: usize,
}

impl SampleBatch {
    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

/// The batches of the first `count` samples, computed as they are consumed.
pub fn batches(plan: &Plan, count: u64) -> Result<impl Iterator<Item = Result<SampleBatch>> + '_> {
    let count = count.min(plan.design.samples);
    let block = 16 * TILE;
    let cpu = CpuBackend::new(None, Some(block as usize))?;
    // Only the band-worst values are read here: accumulators without histograms.
    let mut scratch = Accumulators::uncounted(plan.specs.len(), plan.freqs.len());
    let mut start = 0;
    Ok(std::iter::from_fn(move || {
        if start >= count && !(start == 0 && count == 0) {
            return None;
        }
        let len = BATCH.min(count - start);
        let batch = batch(plan, &cpu, &mut scratch, start, len, block);
        start += len.max(1);
        Some(Ok(batch))
    }))
}

fn batch(
    plan: &Plan,
    cpu: &CpuBackend,
    scratch: &mut Accumulators,
    start: u64,
    len: u64,
    block: u64,
) -> SampleBatch {
    let mut band = vec![Vec::with_capacity(len as usize); plan.specs.len()];
    let mut at = start;
    while at < start + len {
        let n = block.min(start + len - at) as usize;
        for (all, part) in band
            .iter_mut()
            .zip(cpu.evaluate_block(plan, at, n, scratch))
        {
            all.extend(part.iter().map(|m2| m2.sqrt()));
        }
        at += n as u64;
    }
    let drawn: Vec<Vec<f64>> = (start..start + len).map(|i| plan.values(i)).collect();
    let values = plan
        .named
        .iter()
        .map(|(factor, dim, constant)| {
            let column = match dim {
                Some(d) => drawn.iter().map(|v| v[*d]).collect(),
                None => vec![*constant; len as usize],
            };
            (*factor, column)
        })
        .collect();
    SampleBatch {
        start,
        values,
        band_worst: band,
        stable: plan.per_sample_gyro.then(|| {
            (start..start + len)
                .map(|i| plan.sample(i).stable)
                .collect()
        }),
        phi_hat: plan.correction.as_ref().map(|_| {
            (start..start + len)
                .map(|i| plan.sample(i).coefficients.phi_hat)
                .collect()
        }),
        len: len as usize,
    }
}
