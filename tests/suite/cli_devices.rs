//! `gyrotol devices` lists what `gyrotol::engine::gpu::device` enumerates, in
//! order, and says which backend `auto` and `gpu` use; with no Vulkan driver it
//! says the CPU backend runs.

use crate::common;
use gyrotol::engine::gpu::device;

const HEADER: [&str; 7] = [
    "adapter",
    "type",
    "api",
    "driver",
    "storage binding",
    "workgroup memory",
    "used by --backend",
];

/// A table line's cells: the columns are padded apart by at least two spaces.
fn cells(line: &str) -> Vec<String> {
    line.trim()
        .split("  ")
        .map(str::trim)
        .filter(|c| !c.is_empty())
        .map(String::from)
        .collect()
}

#[test]
fn devices_lists_the_adapters_the_engine_enumerates() {
    let expected: Vec<device::AdapterSummary> =
        device::adapters().iter().map(device::summarize).collect();
    let o = common::gyrotol(&["devices"]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let lines: Vec<&str> = o.stdout.lines().collect();
    if expected.is_empty() {
        assert!(
            lines[0].starts_with("no GPU adapters found") && o.stdout.contains("CPU backend"),
            "{}",
            o.stdout
        );
        return;
    }
    assert_eq!(cells(lines[0]), HEADER, "{}", o.stdout);
    assert!(
        lines[1].chars().all(|c| c == '-' || c == ' '),
        "{}",
        lines[1]
    );
    let rows: Vec<Vec<String>> = lines[2..2 + expected.len()]
        .iter()
        .map(|l| cells(l))
        .collect();
    for (row, s) in rows.iter().zip(&expected) {
        assert_eq!(row.len(), HEADER.len(), "{row:?}");
        assert_eq!(row[0], s.name);
        assert_eq!(row[1], s.device_type);
        assert_eq!(row[2], s.backend);
        assert_eq!(row[3], s.driver);
        let used_by = if s.hardware { "gpu, auto" } else { "gpu only" };
        assert_eq!(row[6], used_by, "{}", s.name);
    }
    let rest = lines[2 + expected.len()..].join("\n");
    let no_hardware = "no hardware GPU: --backend auto uses the CPU backend; \
                       --backend gpu uses the adapter above.";
    if expected.iter().any(|s| s.hardware) {
        assert!(!rest.contains("no hardware GPU"), "{}", o.stdout);
    } else {
        assert_eq!(rest.trim(), no_hardware, "{}", o.stdout);
    }
}

#[test]
fn devices_on_a_machine_without_vulkan_drivers() {
    // No Vulkan driver manifest: what a machine without a GPU or lavapipe sees.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_gyrotol"))
        .arg("devices")
        .env("VK_ICD_FILENAMES", "/nonexistent/icd.json")
        .env("VK_DRIVER_FILES", "/nonexistent/icd.json")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success());
    assert!(
        stdout.contains("no GPU adapters found") && stdout.contains("CPU backend"),
        "{stdout}"
    );
}

#[test]
fn asking_for_the_gpu_without_one_names_the_cli_choices() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_gyrotol"))
        .args(["bench", "--backend", "gpu", "--repeat", "1"])
        .env("VK_ICD_FILENAMES", "/nonexistent/icd.json")
        .env("VK_DRIVER_FILES", "/nonexistent/icd.json")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("no GPU adapter found") && stderr.contains("use --backend cpu or auto"),
        "{stderr}"
    );
}

/// A run says which backend it used and why, on the console and in
/// `summary.json` (`adapter.choice`): `auto` names the hardware GPU it took,
/// or why it fell back to the CPU.
#[test]
fn a_run_says_which_backend_it_chose_and_why() {
    let dir = common::scratch("backend-choice");
    let study = common::study_file(
        &dir,
        "s.toml",
        "[study]\nname = \"choice\"\nkind = \"monte_carlo\"\nsamples = 4096\nseed = 1\n\
         [grid]\nstart = \"1 Hz\"\nstop = \"100 Hz\"\npoints = 10\n\
         [defects]\nphi = { tol = \"10 arcmin\", dist = \"normal\" }\n",
    );
    let hardware = device::adapters().iter().any(|a| {
        !matches!(
            a.get_info().device_type,
            wgpu::DeviceType::Cpu | wgpu::DeviceType::Other
        )
    });
    for (flag, expect) in [("auto", "auto: "), ("cpu", "--backend cpu")] {
        let out = dir.join(flag);
        let o = common::gyrotol(&[
            "run",
            &study,
            "--backend",
            flag,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(o.code, 0, "{}", o.stderr);
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                .unwrap();
        let choice = summary["adapter"]["choice"]
            .as_str()
            .unwrap_or_default()
            .to_string();
        assert!(choice.starts_with(expect), "{flag}: {choice}");
        assert!(
            o.stdout.contains(&format!("backend: {choice}")),
            "{}",
            o.stdout
        );
        if flag == "auto" {
            let kind = summary["backend"].as_str().unwrap();
            assert_eq!(kind == "gpu", hardware, "{choice}");
            assert!(
                choice.contains(if hardware {
                    "hardware GPU ("
                } else {
                    "no hardware GPU"
                }) || choice.contains("no GPU adapter"),
                "{choice}"
            );
        }
    }
}
