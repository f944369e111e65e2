//! `fitted.toml`: the study a fit started from, with its unit set to the
//! fitted one (docs/record.md, "Fitting the unit"). Each fitted parameter
//! becomes a normal distribution about its value with its standard
//! uncertainty, and the fit's correlations its `[correlation]` pairs, so
//! that every other command (run, reduce, simulate) runs on the measured unit
//! with the fit's uncertainty as a state of knowledge (JCGM 101 §6.4.8).

use crate::analysis::fit::{Fit, Fitted};
use crate::error::{Error, Result};
use crate::model::factors::Factor;
use crate::study::Study;
use toml::{Table, Value};

pub const FILE: &str = "fitted.toml";

fn table_at<'a>(doc: &'a mut Table, path: &[&str]) -> &'a mut Table {
    let mut t = doc;
    for key in path {
        let entry = t
            .entry(key.to_string())
            .or_insert_with(|| Value::Table(Table::new()));
        if !entry.is_table() {
            *entry = Value::Table(Table::new());
        }
        t = entry.as_table_mut().expect("made a table above");
    }
    t
}

/// `{ dist = "normal", mean = "v unit", sd = "u unit" }` (numbers where the
/// quantity is dimensionless).
fn distribution(f: &Fitted) -> Value {
    let unit = f.parameter.unit();
    let q = |v: f64| {
        if unit == "1" {
            Value::Float(v)
        } else {
            Value::String(format!("{v} {unit}"))
        }
    };
    let mut t = Table::new();
    t.insert("dist".into(), Value::String("normal".into()));
    t.insert("mean".into(), q(f.value));
    t.insert("sd".into(), q(f.u));
    Value::Table(t)
}

/// Set `f`'s key in the study's document.
fn set(doc: &mut Table, f: &Fitted) -> Result<()> {
    let key = f.parameter.study_key();
    let value = distribution(f);
    if let Factor::Lot(p) = f.parameter.0 {
        // A corner of a loop written by its zeros and poles: its table in the list.
        if let (Some(open), Some(close)) = (key.find('['), key.find(']')) {
            let (section, rest) = key.split_at(open);
            let mut path: Vec<&str> = section.split('.').collect();
            let list = path.pop().expect("a corner's key names its list");
            let index: usize = rest[1..close - open]
                .parse()
                .expect("a corner's key has its index");
            let part = &key[close + 2..];
            // A channel's section that takes its corners from [gyro.loop]
            // gets its own copy of the list, to set this channel's corner in.
            let inherited = doc
                .get("gyro")
                .and_then(|g| g.get("loop"))
                .and_then(|l| l.get(list))
                .cloned();
            let t = table_at(doc, &path);
            if !t.contains_key(list) {
                if let Some(l) = inherited {
                    t.insert(list.to_string(), l);
                }
            }
            let Some(corner) = t
                .get_mut(list)
                .and_then(Value::as_array_mut)
                .and_then(|c| c.get_mut(index))
            else {
                return Err(Error::invalid(
                    "fitted.toml",
                    key.as_str(),
                    "…",
                    "the study does not write this corner in a list of zeros or poles that \
                     fitted.toml can set it in: write the channel's zeros and poles in its \
                     own section",
                ));
            };
            if !corner.is_table() {
                let mut c = Table::new();
                c.insert("freq".into(), corner.clone());
                *corner = Value::Table(c);
            }
            corner
                .as_table_mut()
                .expect("made a table above")
                .insert(part.to_string(), value);
            return Ok(());
        }
        // [gyro.loop]'s key serves both channels; a channel's own would override it.
        if p.channel() == Some(crate::model::lot::Channel::Both) {
            let name = key.rsplit('.').next().expect("a key has a name");
            for channel in ["loop_x", "loop_y"] {
                if let Some(t) = doc
                    .get_mut("gyro")
                    .and_then(|g| g.get_mut(channel))
                    .and_then(Value::as_table_mut)
                {
                    t.remove(name);
                }
            }
        }
    }
    let mut path: Vec<&str> = key.split('.').collect();
    let name = path.pop().expect("a key has a name");
    table_at(doc, &path).insert(name.to_string(), value);
    Ok(())
}

/// Where the study's text first opens top-level table `key` (`[key]`,
/// `[key.…]`, `[[key]]`); past the end where it does not.
fn first_mention(text: &str, key: &str) -> usize {
    let mut at = 0;
    for line in text.lines() {
        let t = line.trim_start().trim_start_matches('[');
        if line.trim_start().starts_with('[')
            && t.strip_prefix(key)
                .is_some_and(|rest| rest.starts_with(']') || rest.starts_with('.'))
        {
            return at;
        }
        at += line.len() + 1;
    }
    usize::MAX
}

/// The text of `fitted.toml`, checked by reading it back as a study.
pub fn text(study: &Study, fit: &Fit, record: &str, results_dir: &str) -> Result<String> {
    let mut doc: Table = study
        .text
        .trim_start_matches('\u{feff}')
        .parse()
        .map_err(|e| {
            Error::invalid(
                &study.source,
                "(the study)",
                "…",
                format!("does not read back ({e})"),
            )
        })?;
    let name = format!("{} (fitted to {record})", study.name);
    let header = table_at(&mut doc, &["study"]);
    header.insert("name".into(), Value::String(name));
    if study.kind == crate::study::StudyKind::Point {
        // A point study evaluates one combination; the fitted unit is a
        // state of knowledge, which an uncertainty study states.
        header.insert("kind".into(), Value::String("uncertainty".into()));
        header.insert("samples".into(), Value::Integer(100_000));
    }
    for f in &fit.parameters {
        set(&mut doc, f)?;
    }
    // The fit's correlations replace any pair of the study's that names a
    // fitted key: the fit is what is known of them now.
    let keys: Vec<&str> = fit.parameters.iter().map(|f| f.parameter.key()).collect();
    let correlation = table_at(&mut doc, &["correlation"]);
    correlation.retain(|pair, _| !pair.split(',').any(|k| keys.contains(&k.trim())));
    let p = keys.len();
    for a in 0..p {
        for b in a + 1..p {
            let r = fit.correlation[a * p + b];
            if r != 0.0 {
                correlation.insert(format!("{}, {}", keys[a], keys[b]), Value::Float(r));
            }
        }
    }
    if correlation.is_empty() {
        doc.remove("correlation");
    }
    table_at(&mut doc, &["outputs"]).insert("dir".into(), Value::String(results_dir.into()));
    // The sections in the study's order (a table serializes its keys sorted).
    let mut sections: Vec<(usize, String)> = doc
        .keys()
        .map(|k| (first_mention(&study.text, k), k.clone()))
        .collect();
    sections.sort();
    let mut body = String::new();
    for (_, k) in sections {
        let mut one = Table::new();
        one.insert(k.clone(), doc[&k].clone());
        let part = toml::to_string(&one)
            .map_err(|e| Error::invalid(&study.source, "(the study)", "…", e.to_string()))?;
        body.push_str(&part);
        body.push('\n');
    }
    let held: Vec<String> = fit
        .held
        .iter()
        .map(|(k, v, u)| format!("{k} = {} {u}", crate::units::plain(*v)))
        .collect();
    let mut text = format!(
        "# {study_name}, with its unit fitted to the bench record {record} by gyrotol fit\n\
         # (fit.json beside this file): each fitted parameter ({keys}) a normal\n\
         # distribution about its value with its standard uncertainty, their\n\
         # correlations under [correlation]. Run, reduce or simulate it as any study.\n",
        study_name = study.name,
        keys = keys.join(", "),
    );
    if !held.is_empty() {
        text.push_str(&format!(
            "# Held at the study's nominal values in the fit, and still distributed here:\n# {}.\n",
            held.join(", ")
        ));
    }
    text.push('\n');
    text.push_str(&body);
    Ok(text)
}
