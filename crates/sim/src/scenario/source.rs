//! Where a scenario's text came from: lines for errors, and `--set`
//! overrides applied to the document before validation.

use super::*;
use std::collections::BTreeSet;

impl Source<'_> {
    pub(super) fn line_of_offset(&self, off: usize) -> usize {
        self.text[..off.min(self.text.len())].matches('\n').count() + 1
    }

    pub(super) fn line_of_key(&self, key: &str) -> Option<usize> {
        let doc = self.doc.as_ref()?;
        let mut item = doc.as_item();
        for part in key.split('.') {
            item = match part.split_once('[') {
                Some((name, idx)) => {
                    let i: usize = idx.trim_end_matches(']').parse().ok()?;
                    let arr = item.get(name)?;
                    match arr.as_array_of_tables() {
                        Some(a) => {
                            let t = a.get(i)?;
                            if let Some(rest) = key.split_once('.').map(|(_, r)| r) {
                                return t
                                    .get(rest)
                                    .and_then(|v| v.span())
                                    .or_else(|| t.span())
                                    .map(|sp| self.line_of_offset(sp.start));
                            }
                            return t.span().map(|sp| self.line_of_offset(sp.start));
                        }
                        None => arr.get(i)?,
                    }
                }
                None => item.get(part)?,
            };
        }
        let span = item
            .span()
            .or_else(|| item.as_table().and_then(|t| t.span()))?;
        Some(self.line_of_offset(span.start))
    }

    pub(super) fn err(&self, key: &str, message: impl Into<String>) -> ScenarioError {
        let mut message = message.into();
        let line = if self.overridden.contains(key) {
            message.push_str(" (value from --set)");
            None
        } else {
            self.line_of_key(key)
        };
        ScenarioError {
            file: self.file.clone(),
            key: Some(key.to_string()),
            line,
            message,
        }
    }
}

pub(super) fn apply_overrides(
    src: &mut Source<'_>,
    overrides: &[String],
) -> Result<RawScenario, ScenarioError> {
    let mut doc: toml_edit::DocumentMut =
        src.text
            .parse()
            .map_err(|e: toml_edit::TomlError| ScenarioError {
                file: src.file.clone(),
                key: None,
                line: None,
                message: e.to_string(),
            })?;
    for o in overrides {
        let set_err = |m: String| ScenarioError {
            file: src.file.clone(),
            key: None,
            line: None,
            message: format!("--set {o}: {m}"),
        };
        let (key, value) = o
            .split_once('=')
            .ok_or_else(|| set_err("expected key=value".into()))?;
        let key = key.trim();
        let parts: Vec<&str> = key.split('.').collect();
        if key.is_empty() || parts.iter().any(|p| p.is_empty()) {
            return Err(set_err("empty key".into()));
        }
        // A TOML value if it parses as one; otherwise a bare word (a name
        // or a path) is a string, and anything that reads as the start of
        // an array, table, quoted string or number is a syntax error.
        let text = value.trim();
        let value: toml_edit::Value = match text.parse() {
            Ok(v) => v,
            Err(e) if meant_as_toml(text) => {
                return Err(set_err(format!(
                    "not a TOML value: {}",
                    one_line(&e.to_string())
                )))
            }
            Err(_) => toml_edit::Value::from(text),
        };
        let mut table = doc.as_table_mut();
        for p in &parts[..parts.len() - 1] {
            if !table.contains_key(p) {
                let mut t = toml_edit::Table::new();
                t.set_implicit(true);
                table.insert(p, toml_edit::Item::Table(t));
            }
            table = table
                .get_mut(p)
                .and_then(|i| i.as_table_mut())
                .ok_or_else(|| set_err(format!("`{p}` is not a table")))?;
        }
        table.insert(parts[parts.len() - 1], toml_edit::Item::Value(value));
        src.overridden.insert(key.to_string());
    }
    let text = doc.to_string();
    toml::from_str(&text).map_err(|e| {
        // The file alone parsed, so the error is in a value set: name it.
        match e
            .span()
            .and_then(|sp| overridden_key_at(&text, sp, &src.overridden))
        {
            Some(key) => src.err(&key, one_line(e.message())),
            None => ScenarioError {
                file: src.file.clone(),
                key: None,
                line: None,
                message: format!("after --set: {}", one_line(e.message())),
            },
        }
    })
}

/// The overridden key whose value in `text` overlaps `span`.
fn overridden_key_at(
    text: &str,
    span: std::ops::Range<usize>,
    overridden: &BTreeSet<String>,
) -> Option<String> {
    let doc = toml_edit::ImDocument::parse(text).ok()?;
    overridden
        .iter()
        .find(|key| {
            let mut item = doc.as_item();
            for part in key.split('.') {
                match item.get(part) {
                    Some(i) => item = i,
                    None => return false,
                }
            }
            item.span()
                .is_some_and(|s| s.start < span.end.max(span.start + 1) && span.start < s.end)
        })
        .cloned()
}

/// Whether `text`, which is not a TOML value, was meant as one: it opens
/// an array, an inline table or a quoted string, or starts as a number
/// does (a bare word or a path such as `ekf` or `shapes/a.png` is taken
/// as a string instead).
fn meant_as_toml(text: &str) -> bool {
    let mut chars = text.chars();
    match chars.next() {
        Some('[' | '{' | '"' | '\'') => true,
        Some('0'..='9') => true,
        Some('+' | '-') => chars.next().is_some_and(|c| c.is_ascii_digit() || c == '.'),
        Some('.') => chars.next().is_some_and(|c| c.is_ascii_digit()),
        _ => false,
    }
}

/// Folds a multi-line parser message onto one line.
pub(super) fn one_line(m: &str) -> String {
    m.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join("; ")
}
