//! The backend-generic suites (issue 9, item 3; cubecl's `testgen_*!` habit):
//! one test body, generic over `&dyn Backend`, instantiated once per backend by
//! `backend_tests!`, with each tolerance stated per backend (`Target::pick`).
//!
//! Names: `cpu::MODULE::TEST` and `gpu::MODULE::TEST` for the instantiated
//! bodies, `MODULE::TEST` for the few that need no backend. So
//! `cargo test --release --test backends cpu::` runs only the CPU instances,
//! `... gpu::` only the GPU ones (stage dumps and cross-backend parity included).
//!
//! The GPU adapter is acquired once per process (a OnceLock) and shared by every
//! GPU test. Without one the GPU tests are listed as *ignored* in the runner's
//! count, not passed; with GYROTOL_REQUIRE_GPU=1 (CI) they run and fail instead.
//! libtest cannot skip at run time, hence `harness = false` and libtest-mimic.

#![allow(dead_code)]

#[path = "../suite/common.rs"]
mod common;
mod correlation;

mod allocation;
mod browser;
mod cluster;
mod determinism;
mod gpu_parity;
mod lot;
mod noise;
mod reduction;
mod selftest;
mod sensitivity;
mod shards;
mod simd;
mod stages;
mod statistics;

use gyrotol::engine::cpu::CpuBackend;
use gyrotol::engine::gpu::device::{GpuContext, Selection};
use gyrotol::engine::gpu::GpuBackend;
use gyrotol::engine::Backend;
use libtest_mimic::{Arguments, Failed, Trial};
use std::sync::OnceLock;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// f64, the reference.
    Cpu,
    /// f32 WGSL through wgpu (lavapipe in CI).
    Gpu,
}

/// The backend a test body runs on.
pub struct Target {
    pub kind: Kind,
    pub backend: &'static dyn Backend,
}

impl Target {
    /// The tolerance for this backend: `cpu` for the f64 reference, `gpu` for f32.
    pub fn pick<T>(&self, cpu: T, gpu: T) -> T {
        match self.kind {
            Kind::Cpu => cpu,
            Kind::Gpu => gpu,
        }
    }

    /// The shared GPU backend (panics on the CPU target: for GPU-only bodies).
    pub fn gpu(&self) -> &'static GpuBackend {
        assert_eq!(
            self.kind,
            Kind::Gpu,
            "a GPU-only test body on {:?}",
            self.kind
        );
        match gpu() {
            Ok(g) => g,
            Err(why) => panic!("no GPU: {why}"),
        }
    }
}

/// A registered test body: which backends it runs on.
pub enum Body {
    /// On every backend.
    Each(fn(&Target)),
    /// On the CPU only; the registering module says why the GPU has no analogue.
    CpuOnly(fn(&Target)),
    /// On the GPU only: stage dumps and GPU-against-CPU parity.
    GpuOnly(fn(&Target)),
    /// Needs no backend.
    Plain(fn()),
}

pub struct Case {
    pub module: &'static str,
    pub name: &'static str,
    pub body: Body,
}

/// Register a module's tests: `backend_tests! { each: [a, b], cpu_only: [c], gpu_only: [d], plain: [e] }`
/// defines `pub fn cases()` listing them, under the module's own name.
#[macro_export]
macro_rules! backend_tests {
    ($($group:ident: [$($test:ident),* $(,)?]),* $(,)?) => {
        pub fn cases() -> Vec<$crate::Case> {
            let module = module_path!().rsplit("::").next().unwrap();
            vec![$($($crate::Case {
                module,
                name: stringify!($test),
                body: $crate::backend_tests!(@body $group $test),
            },)*)*]
        }
    };
    (@body each $t:ident) => { $crate::Body::Each($t) };
    (@body cpu_only $t:ident) => { $crate::Body::CpuOnly($t) };
    (@body gpu_only $t:ident) => { $crate::Body::GpuOnly($t) };
    (@body plain $t:ident) => { $crate::Body::Plain($t) };
}

fn require_gpu() -> bool {
    std::env::var("GYROTOL_REQUIRE_GPU").is_ok_and(|v| v == "1")
}

/// The one GPU backend of this process, or why there is none.
pub fn gpu() -> Result<&'static GpuBackend, &'static str> {
    static GPU: OnceLock<Result<GpuBackend, String>> = OnceLock::new();
    GPU.get_or_init(|| match GpuContext::acquire(Selection::Any) {
        Ok(Some(ctx)) => Ok(GpuBackend::new(ctx)),
        Ok(None) => Err("wgpu finds no adapter".to_string()),
        Err(e) => Err(e.to_string()),
    })
    .as_ref()
    .map_err(|e| e.as_str())
}

fn cpu() -> &'static CpuBackend {
    static CPU: OnceLock<CpuBackend> = OnceLock::new();
    CPU.get_or_init(|| CpuBackend::new(None, None).expect("the CPU backend starts"))
}

fn run_on(kind: Kind, body: fn(&Target)) -> Result<(), Failed> {
    let backend: &'static dyn Backend = match kind {
        Kind::Cpu => cpu(),
        Kind::Gpu => match gpu() {
            Ok(g) => g,
            Err(why) => {
                return Err(format!(
                    "no GPU: {why}{} (install Debian's mesa-vulkan-drivers for lavapipe)",
                    if require_gpu() {
                        ", and GYROTOL_REQUIRE_GPU=1"
                    } else {
                        ""
                    }
                )
                .into())
            }
        },
    };
    // One GPU test at a time: the shared device's error scopes (pushed while
    // pipelines compile) must pop in order, and lavapipe has the cores to itself.
    static GPU_TURN: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _turn = (kind == Kind::Gpu).then(|| GPU_TURN.lock().unwrap_or_else(|e| e.into_inner()));
    body(&Target { kind, backend });
    Ok(())
}

fn trials() -> Vec<Trial> {
    let cases = [
        statistics::cases(),
        determinism::cases(),
        sensitivity::cases(),
        allocation::cases(),
        stages::cases(),
        gpu_parity::cases(),
        reduction::cases(),
        lot::cases(),
        shards::cases(),
        selftest::cases(),
        correlation::cases(),
        noise::cases(),
    ]
    .into_iter()
    .flatten();
    // Without an adapter a GPU test is ignored, unless GYROTOL_REQUIRE_GPU=1 says to fail.
    let gpu_ignored = gpu().is_err() && !require_gpu();
    if let Err(why) = gpu() {
        eprintln!(
            "no GPU ({why}): the gpu:: tests are {}",
            if gpu_ignored {
                "ignored (set GYROTOL_REQUIRE_GPU=1 to fail instead)"
            } else {
                "run and fail, since GYROTOL_REQUIRE_GPU=1"
            }
        );
    }
    let mut out = Vec::new();
    for c in cases {
        let name = |kind: &str| format!("{kind}::{}::{}", c.module, c.name);
        let on = |kind: Kind, body: fn(&Target)| {
            let label = match kind {
                Kind::Cpu => "cpu",
                Kind::Gpu => "gpu",
            };
            Trial::test(name(label), move || run_on(kind, body))
                .with_ignored_flag(kind == Kind::Gpu && gpu_ignored)
        };
        match c.body {
            Body::Each(f) => {
                out.push(on(Kind::Cpu, f));
                out.push(on(Kind::Gpu, f));
            }
            Body::CpuOnly(f) => out.push(on(Kind::Cpu, f)),
            Body::GpuOnly(f) => out.push(on(Kind::Gpu, f)),
            Body::Plain(f) => out.push(Trial::test(
                format!("{}::{}", c.module, c.name),
                move || {
                    f();
                    Ok(())
                },
            )),
        }
    }
    // A SIMD path the host lacks is ignored, not passed.
    use gyrotol::engine::cpu::SimdLevel;
    for level in [SimdLevel::Avx2, SimdLevel::Avx512] {
        out.push(
            Trial::test(
                format!("simd::{}_gives_the_portable_bits", level.name()),
                move || {
                    simd::gives_the_portable_bits(level);
                    Ok(())
                },
            )
            .with_ignored_flag(!level.supported()),
        );
    }
    out.push(Trial::test(
        "simd::a_simd_width_the_host_lacks_is_refused",
        || {
            simd::a_simd_width_the_host_lacks_is_refused();
            Ok(())
        },
    ));
    // The Slurm test: ignored without a cluster, unless GYROTOL_REQUIRE_SLURM=1.
    let slurm_ignored = !cluster::available() && !cluster::require();
    if slurm_ignored {
        eprintln!("no Slurm cluster: cluster:: tests are ignored (set GYROTOL_REQUIRE_SLURM=1 to fail instead)");
    }
    out.push(
        Trial::test(
            "cluster::slurm_array_and_merge_match_an_unsharded_run",
            || {
                cluster::slurm_array_and_merge_match_an_unsharded_run();
                Ok(())
            },
        )
        .with_ignored_flag(slurm_ignored),
    );
    // The browser test: ignored without Chromium, unless GYROTOL_REQUIRE_BROWSER=1.
    let browser_ignored = browser::chromium().is_none() && !browser::require();
    if browser_ignored {
        eprintln!("no Chromium: browser:: tests are ignored (set GYROTOL_REQUIRE_BROWSER=1 to fail instead)");
    }
    out.push(
        Trial::test(
            "browser::reports_render_with_verdict_tables_and_figures",
            || {
                browser::reports_render_with_verdict_tables_and_figures();
                Ok(())
            },
        )
        .with_ignored_flag(browser_ignored),
    );
    out
}

fn main() {
    let args = Arguments::from_args();
    libtest_mimic::run(&args, trials()).exit();
}
