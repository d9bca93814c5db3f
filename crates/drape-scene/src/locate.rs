//! Mapping keys to source positions and positions to keys, from toml's spanned document.

use std::ops::Range;

use toml::de::{DeTable, DeValue};

/// The parsed document with spans, for pointing errors at lines.
pub struct Locator<'a> {
    source: &'a str,
    root: Option<DeTable<'a>>,
}

impl<'a> Locator<'a> {
    /// Parses `source` for its spans (a syntax error leaves an empty locator).
    pub fn new(source: &'a str) -> Self {
        let root = DeTable::parse(source).ok().map(|t| t.into_inner());
        Locator { source, root }
    }

    /// Span of the key at dotted `path` (e.g. `cloth.mass`, or `collider[1].radius` for the
    /// second table of an array), if present in the file.
    pub fn key_span(&self, path: &str) -> Option<Range<usize>> {
        let mut table = self.root.as_ref()?;
        let mut parts = path.split('.').peekable();
        while let Some(part) = parts.next() {
            let (name, index) = match part.split_once('[') {
                Some((name, rest)) => (name, rest.strip_suffix(']')?.parse::<usize>().ok()),
                None => (part, None),
            };
            let (key, value) = table.iter().find(|(k, _)| k.get_ref().as_ref() == name)?;
            let value = match (index, value.get_ref()) {
                (Some(i), DeValue::Array(items)) => items.get(i)?,
                (Some(_), _) => return None,
                (None, _) => value,
            };
            if parts.peek().is_none() {
                return Some(if index.is_some() { value.span() } else { key.span() });
            }
            match value.get_ref() {
                DeValue::Table(t) => table = t,
                _ => return None,
            }
        }
        None
    }

    /// Whether the key at dotted `path` is written in the file.
    pub fn has(&self, path: &str) -> bool {
        self.key_span(path).is_some()
    }

    /// Dotted path of the innermost key whose value (or key) contains byte `offset`.
    pub fn key_at(&self, offset: usize) -> Option<String> {
        let mut path = Vec::new();
        find_key(self.root.as_ref()?, offset, &mut path).then(|| path.join("."))
    }

    /// 1-based (line, column) of byte `offset`.
    pub fn line_column(&self, offset: usize) -> (usize, usize) {
        let before = &self.source[..offset.min(self.source.len())];
        let line = before.matches('\n').count() + 1;
        let column = before.rfind('\n').map_or(before.len(), |nl| before.len() - nl - 1) + 1;
        (line, column)
    }
}

/// Depth-first search for the key/value pair spanning `offset`, filling `path` (tables in
/// arrays named `key[i]`).
fn find_key(table: &DeTable, offset: usize, path: &mut Vec<String>) -> bool {
    for (key, value) in table.iter() {
        path.push(key.get_ref().to_string());
        if let DeValue::Table(inner) = value.get_ref()
            && find_key(inner, offset, path)
        {
            return true;
        }
        if let DeValue::Array(items) = value.get_ref() {
            for (i, item) in items.iter().enumerate() {
                if let DeValue::Table(inner) = item.get_ref() {
                    let name = path.pop().unwrap_or_default();
                    path.push(format!("{}[{i}]", key.get_ref()));
                    if find_key(inner, offset, path) || item.span().contains(&offset) {
                        return true;
                    }
                    path.pop();
                    path.push(name);
                }
            }
        }
        let (ks, vs) = (key.span(), value.span());
        if !matches!(value.get_ref(), DeValue::Table(_)) && (ks.contains(&offset) || (ks.start..vs.end).contains(&offset)) {
            return true;
        }
        path.pop();
    }
    false
}
