//! The WGSL module parses and validates with naga, every structure shared
//! with Rust has the same size and field offsets on both sides, and every
//! constant the shaders share with Rust comes from Rust and is used by name.

use super::layout::{shared_constants, shared_layouts, WgslValue};
use super::pipelines::{source, DUMP_STAGE, STAGES};

fn module() -> naga::Module {
    let src = source();
    naga::front::wgsl::parse_str(&src)
        .unwrap_or_else(|e| panic!("WGSL does not parse:\n{}", e.emit_to_string(&src)))
}

/// The stage sources as written, without the generated prelude.
fn stage_texts() -> Vec<(&'static str, &'static str)> {
    let mut v = STAGES.to_vec();
    v.push(("dump.wgsl", DUMP_STAGE));
    v
}

/// A stage's text with `//` comments removed, so that a name in a comment
/// does not count as a use.
fn code_of(text: &str) -> String {
    text.lines()
        .map(|l| l.split("//").next().unwrap_or(""))
        .collect::<Vec<_>>()
        .join("\n")
}

fn has_word(text: &str, word: &str) -> bool {
    text.match_indices(word).any(|(i, _)| {
        let ident = |c: char| c.is_ascii_alphanumeric() || c == '_';
        let before = text[..i].chars().next_back().is_none_or(|c| !ident(c));
        let after = text[i + word.len()..]
            .chars()
            .next()
            .is_none_or(|c| !ident(c));
        before && after
    })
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
    let mut entries: Vec<&str> = m.entry_points.iter().map(|e| e.name.as_str()).collect();
    entries.sort_unstable();
    assert_eq!(
        entries,
        [
            "band_worst",
            "dump_coefficients",
            "dump_draws",
            "dump_error",
            "dump_lot",
            "dump_values",
            "evaluate",
            "reduce",
            "sensitivity"
        ]
    );
    for dump in super::pipelines::DUMP_ENTRIES {
        assert!(
            entries.contains(&dump),
            "{dump} is listed but not in dump.wgsl"
        );
    }
    let names: Vec<&str> = STAGES.iter().map(|s| s.0).collect();
    assert_eq!(
        names,
        [
            "layout.wgsl",
            "common.wgsl",
            "math.wgsl",
            "philox.wgsl",
            "noise.wgsl",
            "designs.wgsl",
            "distributions.wgsl",
            "lot.wgsl",
            "coefficients.wgsl",
            "evaluate.wgsl",
            "band_worst.wgsl",
            "sensitivity.wgsl"
        ]
    );
}

/// The module of plans without a lot (lot.wgsl replaced by its stub) parses
/// and validates too.
#[test]
fn the_module_without_a_lot_validates() {
    let src = super::pipelines::source_for(false);
    let m = naga::front::wgsl::parse_str(&src)
        .unwrap_or_else(|e| panic!("WGSL does not parse:\n{}", e.emit_to_string(&src)));
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    )
    .validate(&m)
    .unwrap_or_else(|e| panic!("WGSL does not validate: {e:?}"));
}

#[test]
fn shared_constants_come_from_rust_with_rust_values() {
    let m = module();
    for (name, rust) in shared_constants() {
        let c = m
            .constants
            .iter()
            .map(|(_, c)| c)
            .find(|c| c.name.as_deref() == Some(name))
            .unwrap_or_else(|| panic!("constant {name} is not in the WGSL"));
        let naga::Expression::Literal(literal) = m.global_expressions[c.init] else {
            panic!(
                "{name} is not a literal: {:?}",
                m.global_expressions[c.init]
            );
        };
        let wgsl = match literal {
            naga::Literal::U32(v) => WgslValue::U32(v),
            naga::Literal::I32(v) => WgslValue::I32(v),
            naga::Literal::F32(v) => WgslValue::F32(v),
            other => panic!("{name}: unexpected literal {other:?}"),
        };
        assert_eq!(wgsl, rust, "{name}: WGSL {wgsl:?}, Rust {rust:?}");
    }
}

#[test]
fn every_shared_constant_is_used_and_declared_only_by_rust() {
    let code: Vec<(&str, String)> = stage_texts()
        .into_iter()
        .map(|(n, t)| (n, code_of(t)))
        .collect();
    for (name, _) in shared_constants() {
        assert!(
            code.iter().any(|(_, c)| has_word(c, name)),
            "{name} is generated but no stage uses it"
        );
        for (stage, c) in &code {
            assert!(
                !c.contains(&format!("const {name}:")),
                "{stage} declares {name}; it comes from Rust"
            );
        }
    }
}

#[test]
fn no_switch_on_a_code_uses_a_bare_number() {
    for (stage, text) in stage_texts() {
        for (n, line) in code_of(text).lines().enumerate() {
            let t = line.trim_start();
            if let Some(rest) = t.strip_prefix("case ") {
                assert!(
                    !rest.starts_with(|c: char| c.is_ascii_digit()),
                    "{stage}:{}: `{t}` names no code",
                    n + 1
                );
            }
        }
    }
}
/// A code a `switch` does not know fails (unknown_code, a NaN) instead of
/// falling through to a known code's branch: no `case X, default:`.
#[test]
fn no_switch_treats_an_unknown_code_as_a_known_one() {
    for (stage, text) in stage_texts() {
        for (n, line) in code_of(text).lines().enumerate() {
            let t = line.trim_start();
            assert!(
                !(t.starts_with("case ") && has_word(t, "default")),
                "{stage}:{}: `{t}` gives an unknown code a known code's branch",
                n + 1
            );
        }
    }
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
