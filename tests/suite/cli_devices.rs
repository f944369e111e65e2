//! `gyrotol devices` works with or without a GPU and says which backend is used.

use crate::common;

#[test]
fn devices_lists_adapters_or_says_there_are_none() {
    let o = common::gyrotol(&["devices"]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    assert!(
        o.stdout.contains("adapter") || o.stdout.contains("no GPU adapters found"),
        "{}",
        o.stdout
    );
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
