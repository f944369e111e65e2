//! The dotted key a byte offset of a study falls in (`grid.points`,
//! `defects.phi.tol`, `sweep[1].values[0]`), so that errors the deserializer
//! reports with a span but no key can name the key.

use toml::de::{DeTable, DeValue};
use toml::Spanned;

/// A key of the document and the text of its value.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Located {
    pub key: String,
    /// The value as written, when it is a scalar or a short inline table or array.
    pub value: Option<String>,
}

/// The values longer than this are not quoted in messages.
const MAX_VALUE_CHARS: usize = 60;

/// The innermost key whose key or value text holds the start of `span` in `text`.
pub fn key_at(text: &str, span: std::ops::Range<usize>) -> Option<Located> {
    let at = span.start;
    // The recovering parser still gives the tree when the text has an error
    // (a duplicate key): the error's own span then points at the key text.
    let (root, _) = DeTable::parse_recoverable(text);
    let mut best: Option<(usize, Located)> = None;
    walk(text, root.get_ref(), "", at, &mut best);
    if let Some((_, found)) = best {
        return Some(found);
    }
    duplicate_key(text, root.get_ref(), span)
}

fn offer(best: &mut Option<(usize, Located)>, width: usize, found: Located) {
    if best.as_ref().is_none_or(|(w, _)| width <= *w) {
        *best = Some((width, found));
    }
}

fn walk(
    text: &str,
    table: &DeTable<'_>,
    path: &str,
    at: usize,
    best: &mut Option<(usize, Located)>,
) {
    for (key, value) in table {
        let path = join(path, key.get_ref());
        let k = key.span();
        if k.contains(&at) || (k.is_empty() && k.start == at) {
            offer(
                best,
                k.len(),
                Located {
                    key: path.clone(),
                    value: None,
                },
            );
        }
        visit(text, value, &path, at, best);
    }
}

fn visit(
    text: &str,
    value: &Spanned<DeValue<'_>>,
    path: &str,
    at: usize,
    best: &mut Option<(usize, Located)>,
) {
    let span = value.span();
    if span.contains(&at) {
        offer(
            best,
            span.len(),
            Located {
                key: path.to_string(),
                value: match value.get_ref() {
                    // A `[header]` table's span is its header, not a value.
                    DeValue::Table(_) if text[span.start..].starts_with('[') => None,
                    _ => quote(text, span),
                },
            },
        );
    }
    match value.get_ref() {
        DeValue::Table(t) => walk(text, t, path, at, best),
        DeValue::Array(items) => {
            for (i, item) in items.iter().enumerate() {
                visit(text, item, &format!("{path}[{i}]"), at, best);
            }
        }
        _ => {}
    }
}

/// The written value, if short.
fn quote(text: &str, span: std::ops::Range<usize>) -> Option<String> {
    let written = text.get(span)?.trim();
    (!written.is_empty() && written.chars().count() <= MAX_VALUE_CHARS).then(|| written.to_string())
}

/// A repeated key is not in the tree: its path is the table whose header
/// precedes it, then the key text the span covers.
fn duplicate_key(text: &str, root: &DeTable<'_>, span: std::ops::Range<usize>) -> Option<Located> {
    let at = span.start;
    let line_start = text[..at.min(text.len())].rfind('\n').map_or(0, |i| i + 1);
    let line = text[line_start..].lines().next().unwrap_or("").trim();
    if line.starts_with('[') {
        // A repeated `[table]` header names itself.
        let key = line.trim_start_matches('[').split(']').next()?.trim();
        return Some(Located {
            key: key.to_string(),
            value: None,
        });
    }
    let key = text.get(span)?.trim().trim_matches(['"', '\'']);
    if key.is_empty() {
        return None;
    }
    let mut table = String::new();
    let mut latest = 0;
    headers(text, root, "", line_start, &mut latest, &mut table);
    Some(Located {
        key: join(&table, key),
        value: None,
    })
}

/// The path of the last `[header]` table that starts before `before` (an inline
/// table `phi = { … }` is a value, not a header the next lines belong to).
fn headers(
    text: &str,
    table: &DeTable<'_>,
    path: &str,
    before: usize,
    latest: &mut usize,
    out: &mut String,
) {
    let header = |start: usize| text.get(start..).is_some_and(|t| t.starts_with('['));
    for (key, value) in table {
        let path = join(path, key.get_ref());
        let start = value.span().start;
        match value.get_ref() {
            DeValue::Table(t) => {
                if start < before && start >= *latest && value.span() != key.span() && header(start)
                {
                    *latest = start;
                    *out = path.clone();
                }
                headers(text, t, &path, before, latest, out);
            }
            DeValue::Array(items) => {
                for (i, item) in items.iter().enumerate() {
                    if let DeValue::Table(t) = item.get_ref() {
                        let p = format!("{path}[{i}]");
                        let s = item.span().start;
                        if s < before && s >= *latest && header(s) {
                            *latest = s;
                            *out = p.clone();
                        }
                        headers(text, t, &p, before, latest, out);
                    }
                }
            }
            _ => {}
        }
    }
}

fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(text: &str, needle: &str) -> Option<Located> {
        let i = text.find(needle).unwrap();
        key_at(text, i..i + needle.len())
    }

    #[test]
    fn headers_inline_tables_and_arrays() {
        let text = "[study]\nname = \"x\"\n[grid]\npoints = -1\n[defects]\nphi = { tol = -1 }\n\
                    [[sweep]]\nfactor = \"phi\"\n[[sweep]]\nvalues = [\"1 deg\", {}]\n";
        let k = |n| at(text, n).map(|l| l.key);
        assert_eq!(k("-1\n"), Some("grid.points".into()));
        assert_eq!(at(text, "-1\n").unwrap().value.as_deref(), Some("-1"));
        assert_eq!(k("-1 }"), Some("defects.phi.tol".into()));
        assert_eq!(k("{}"), Some("sweep[1].values[1]".into()));
        assert_eq!(k("factor"), Some("sweep[0].factor".into()));
        assert_eq!(k("[grid]"), Some("grid".into()));
    }

    #[test]
    fn a_repeated_key_is_named_with_its_table() {
        let text = "[study]\nname = \"x\"\n[bench]\naxis = \"vertical\"\naxis = \"horizontal\"\n";
        let second = text.rfind("axis").unwrap();
        assert_eq!(key_at(text, second..second + 4).unwrap().key, "bench.axis");
        let text = "[spec]\nmax_error = 1\n[spec]\nprobability = 0.9\n";
        let second = text.rfind("spec").unwrap();
        assert_eq!(key_at(text, second..second + 4).unwrap().key, "spec");
        // After an inline table, the key still belongs to the header's table.
        let text = "[defects]\nd = \"1 mm\"\nphi = { tol = \"1 deg\" }\nd = \"2 mm\"\n";
        let second = text.rfind("d =").unwrap();
        assert_eq!(key_at(text, second..second + 1).unwrap().key, "defects.d");
        let text = "[[sweep]]\nfactor = \"phi\"\nx = { a = 1 }\nfactor = \"d\"\n";
        let second = text.rfind("factor").unwrap();
        assert_eq!(
            key_at(text, second..second + 6).unwrap().key,
            "sweep[0].factor"
        );
    }
}
