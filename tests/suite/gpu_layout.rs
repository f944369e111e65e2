//! The WGSL module parses and validates with naga, and every structure shared
//! with Rust has the same size and field offsets on both sides.

use gyrotol::engine::gpu::layout::shared_layouts;
use gyrotol::engine::gpu::pipelines::{source, STAGES};

fn module() -> naga::Module {
    let src = source();
    naga::front::wgsl::parse_str(&src)
        .unwrap_or_else(|e| panic!("WGSL does not parse:\n{}", e.emit_to_string(&src)))
}

#[test]
fn the_shaders_parse_and_validate() {
    let m = module();
    let mut validator = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    );
    validator
        .validate(&m)
        .unwrap_or_else(|e| panic!("WGSL does not validate: {e:?}"));
    let entries: Vec<&str> = m.entry_points.iter().map(|e| e.name.as_str()).collect();
    for name in ["evaluate", "band_worst", "reduce", "sensitivity"]
        .into_iter()
        .chain(gyrotol::engine::gpu::pipelines::DUMP_ENTRIES)
    {
        assert!(
            entries.contains(&name),
            "entry point {name} missing: {entries:?}"
        );
    }
    assert!(STAGES.len() >= 6);
}

#[test]
fn shared_structs_match_rust() {
    let m = module();
    let mut layouter = naga::proc::Layouter::default();
    layouter.update(m.to_ctx()).unwrap();
    for rust in shared_layouts() {
        let (handle, ty) = m
            .types
            .iter()
            .find(|(_, t)| t.name.as_deref() == Some(rust.name))
            .unwrap_or_else(|| panic!("struct {} is not in the WGSL", rust.name));
        let naga::TypeInner::Struct { members, span } = &ty.inner else {
            panic!("{} is not a struct in WGSL", rust.name);
        };
        assert_eq!(
            *span as usize, rust.size,
            "size of {}: WGSL {span}, Rust {}",
            rust.name, rust.size
        );
        assert_eq!(
            layouter[handle].size as usize, rust.size,
            "layouter size of {}",
            rust.name
        );
        let names: Vec<&str> = members
            .iter()
            .map(|m| m.name.as_deref().unwrap_or(""))
            .collect();
        let rust_names: Vec<&str> = rust.fields.iter().map(|f| f.0).collect();
        assert_eq!(names, rust_names, "fields of {}", rust.name);
        for (member, (field, offset)) in members.iter().zip(&rust.fields) {
            assert_eq!(
                member.offset as usize, *offset,
                "{}.{field}: WGSL offset {}, Rust {offset}",
                rust.name, member.offset
            );
        }
    }
}
