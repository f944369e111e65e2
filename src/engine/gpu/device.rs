//! Adapters and devices, kept apart from the work so that tests pass their own.

use crate::error::{Error, Result};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};

/// Which adapters a run may use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Selection {
    /// A hardware GPU (discrete, integrated or virtual), never a software rasterizer.
    Hardware,
    /// Any adapter, lavapipe included.
    Any,
}

/// What `gyrotol devices` prints of an adapter.
#[derive(Debug, Clone)]
pub struct AdapterSummary {
    pub name: String,
    pub device_type: String,
    pub backend: String,
    pub driver: String,
    pub hardware: bool,
    pub max_storage_binding_mb: f64,
    pub max_workgroup_storage_kb: f64,
}

/// The instance every enumeration goes through. It reads the environment
/// (WGPU_BACKEND and the like) but never writes it: a process that wants Mesa's
/// XDG_RUNTIME_DIR warning quieted sets the variable before its threads start
/// (the CLI does, in `main`).
pub fn instance() -> wgpu::Instance {
    wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env())
}

/// The backend's locks guard values a panic cannot leave half-written (a
/// message, a list of flags, a cache of compiled pipelines), so a poisoned one
/// is used as it is rather than losing what it holds.
pub(crate) fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

fn is_hardware(info: &wgpu::AdapterInfo) -> bool {
    matches!(
        info.device_type,
        wgpu::DeviceType::DiscreteGpu
            | wgpu::DeviceType::IntegratedGpu
            | wgpu::DeviceType::VirtualGpu
    )
}

/// Compute-capable adapters, hardware first.
pub fn adapters() -> Vec<wgpu::Adapter> {
    let mut list: Vec<wgpu::Adapter> =
        pollster::block_on(instance().enumerate_adapters(wgpu::Backends::all()))
            .into_iter()
            .filter(|a| {
                a.get_downlevel_capabilities()
                    .flags
                    .contains(wgpu::DownlevelFlags::COMPUTE_SHADERS)
            })
            .collect();
    list.sort_by_key(|a| {
        let info = a.get_info();
        match info.device_type {
            wgpu::DeviceType::DiscreteGpu => 0,
            wgpu::DeviceType::IntegratedGpu => 1,
            wgpu::DeviceType::VirtualGpu => 2,
            wgpu::DeviceType::Cpu => 3,
            wgpu::DeviceType::Other => 4,
        }
    });
    list
}

pub fn summarize(adapter: &wgpu::Adapter) -> AdapterSummary {
    let info = adapter.get_info();
    let limits = adapter.limits();
    AdapterSummary {
        name: info.name.clone(),
        device_type: format!("{:?}", info.device_type),
        backend: format!("{:?}", info.backend),
        driver: format!("{} {}", info.driver, info.driver_info)
            .trim()
            .to_string(),
        hardware: is_hardware(&info),
        max_storage_binding_mb: limits.max_storage_buffer_binding_size as f64 / (1 << 20) as f64,
        max_workgroup_storage_kb: limits.max_compute_workgroup_storage_size as f64 / 1024.0,
    }
}

/// A device and queue with what the backend needs to know of them; clones share them.
#[derive(Clone)]
pub struct GpuContext {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
    pub limits: wgpu::Limits,
    /// Set by the device-lost callback and the uncaptured-error handler.
    pub failure: Arc<Mutex<Option<String>>>,
}

impl GpuContext {
    /// Open a device on `adapter` with all the limits it offers.
    pub fn open(adapter: &wgpu::Adapter) -> Result<GpuContext> {
        let info = adapter.get_info();
        let limits = adapter.limits();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("gyrotol"),
            required_features: wgpu::Features::empty(),
            required_limits: limits.clone(),
            ..Default::default()
        }))
        .map_err(|e| {
            Error::Gpu(format!(
                "cannot open {} ({:?}): {e}",
                info.name, info.device_type
            ))
        })?;
        let failure = Arc::new(Mutex::new(None));
        let lost = failure.clone();
        device.set_device_lost_callback(move |reason, message| {
            lock(&lost).get_or_insert(format!("device lost ({reason:?}): {message}"));
        });
        let errors = failure.clone();
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            let what = match &e {
                wgpu::Error::OutOfMemory { .. } => "out of GPU memory".to_string(),
                other => other.to_string(),
            };
            lock(&errors).get_or_insert(what);
        }));
        Ok(GpuContext {
            device,
            queue,
            info,
            limits,
            failure,
        })
    }

    /// The first adapter that `selection` admits, opened; None when there is none.
    pub fn acquire(selection: Selection) -> Result<Option<GpuContext>> {
        let list = adapters();
        let chosen = list
            .iter()
            .find(|a| selection == Selection::Any || is_hardware(&a.get_info()));
        chosen.map(GpuContext::open).transpose()
    }

    /// An error recorded by the device since it opened, if any.
    pub fn check(&self) -> Result<()> {
        match lock(&self.failure).clone() {
            Some(message) => Err(Error::Gpu(format!(
                "{} ({:?}): {message}",
                self.info.name, self.info.device_type
            ))),
            None => Ok(()),
        }
    }
}

/// Mesa's Vulkan drivers print "XDG_RUNTIME_DIR is invalid" on every start when
/// the variable is unset (headless machines, CI); a private directory quiets them.
/// Call only while the process has one thread.
pub fn quiet_window_system_probe() {
    if std::env::var_os("XDG_RUNTIME_DIR").is_some() {
        return;
    }
    // One directory per user, reused across runs.
    let uid = std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("Uid:"))
                .and_then(|l| l.split_whitespace().nth(1).map(String::from))
        })
        .unwrap_or_else(|| "user".into());
    let dir = std::env::temp_dir().join(format!("gyrotol-runtime-{uid}"));
    if std::fs::create_dir_all(&dir).is_ok() {
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let _ = std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700));
        }
        std::env::set_var("XDG_RUNTIME_DIR", &dir);
    }
}
