//! What the library has to say to people while it works, apart from what it
//! returns: a note that a killed run's leftovers were removed, a warning about
//! a figure. Everything goes through [`note`] and [`warning`], so that the
//! program using the library decides where it goes ([`set_sink`]): gyrotol
//! prints it on stderr, with control characters made visible; a library user
//! may collect it. Without a sink, notices go to stderr as they are.

use std::sync::OnceLock;

/// One notice: a note (something done that the user did not ask for) or a
/// warning (a result to read with care).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Notice<'a> {
    Note(&'a str),
    Warning(&'a str),
    /// A step of long work (a search's round), printed as it is.
    Step(&'a str),
}

type Sink = Box<dyn Fn(Notice) + Send + Sync>;

static SINK: OnceLock<Sink> = OnceLock::new();

/// Where notices go from now on; the first call wins (false for a later one).
pub fn set_sink(sink: impl Fn(Notice) + Send + Sync + 'static) -> bool {
    SINK.set(Box::new(sink)).is_ok()
}

fn emit(n: Notice) {
    match SINK.get() {
        Some(sink) => sink(n),
        None => match n {
            Notice::Note(t) => eprintln!("note: {t}"),
            Notice::Warning(t) => eprintln!("warning: {t}"),
            Notice::Step(t) => eprintln!("{t}"),
        },
    }
}

pub fn note(text: impl std::fmt::Display) {
    emit(Notice::Note(&text.to_string()));
}

pub fn warning(text: impl std::fmt::Display) {
    emit(Notice::Warning(&text.to_string()));
}

pub fn step(text: impl std::fmt::Display) {
    emit(Notice::Step(&text.to_string()));
}

/// `text` with its control characters but newlines and tabs written as
/// `\u{1b}`, so that a file name holding an escape sequence cannot clear or
/// redraw the terminal it is printed on.
pub fn printable(text: &str) -> std::borrow::Cow<'_, str> {
    let odd = |c: char| c.is_control() && c != '\n' && c != '\t';
    if !text.chars().any(odd) {
        return text.into();
    }
    text.chars()
        .map(|c| {
            if odd(c) {
                format!("\\u{{{:x}}}", c as u32)
            } else {
                c.to_string()
            }
        })
        .collect::<String>()
        .into()
}

#[cfg(test)]
mod tests {
    use super::printable;

    #[test]
    fn control_characters_are_made_visible() {
        assert_eq!(printable("plain\tname\n"), "plain\tname\n");
        assert_eq!(
            printable("a\u{1b}[2Jb\u{7f}\u{85}"),
            "a\\u{1b}[2Jb\\u{7f}\\u{85}"
        );
    }
}
