//! The files of a run are bit-identical for any thread count (through the CLI).
//! The backend-generic determinism tests are in tests/backends/determinism.rs.

use crate::common::*;

#[test]
fn files_are_identical_for_one_and_seven_threads() {
    let dir = scratch("threads-files");
    let mut outputs = Vec::new();
    for threads in ["1", "7"] {
        let out = dir.join(threads);
        let o = gyrotol(&[
            "run",
            "studies/mg4_bench.toml",
            "--samples",
            "20000",
            "--threads",
            threads,
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(o.code, 0, "{}", o.stderr);
        outputs.push(out);
    }
    for file in ["frequency_stats.parquet", "samples.parquet"] {
        let a = std::fs::read(outputs[0].join(file)).unwrap();
        let b = std::fs::read(outputs[1].join(file)).unwrap();
        assert!(a == b, "{file} differs between 1 and 7 threads");
    }
    let json = |p: &std::path::Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(p.join("summary.json")).unwrap()).unwrap()
    };
    let (a, b) = (json(&outputs[0]), json(&outputs[1]));
    assert_eq!(a["band_worst"], b["band_worst"]);
    assert_eq!(a["samples"], b["samples"]);
}
