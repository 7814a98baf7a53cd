//! Stage 1 of loading a URDF file: checks on the raw text before and after XML parsing (DTD and entity
//! declarations, unexpanded xacro, XML that is not well-formed), with offsets and lines of the original
//! text.

use super::NAMESPACE;
use crate::error::{Error, Result};
use std::path::Path;

/// The text with comments and CDATA sections blanked (every byte but newlines replaced by a space), so
/// that offsets and line numbers stay those of the original.
fn blank_comments(text: &str) -> Vec<u8> {
    let mut out = text.as_bytes().to_vec();
    let mut i = 0;
    while i < out.len() {
        let (open, close): (&[u8], &[u8]) = if out[i..].starts_with(b"<!--") {
            (b"<!--", b"-->")
        } else if out[i..].starts_with(b"<![CDATA[") {
            (b"<![CDATA[", b"]]>")
        } else {
            i += 1;
            continue;
        };
        let end = find(&out[i + open.len()..], close)
            .map(|k| i + open.len() + k + close.len())
            .unwrap_or(out.len());
        for b in &mut out[i..end] {
            if *b != b'\n' {
                *b = b' ';
            }
        }
        i = end;
    }
    out
}

/// The first offset of `needle` in `hay`.
fn find(hay: &[u8], needle: &[u8]) -> Option<usize> {
    hay.windows(needle.len()).position(|w| w == needle)
}

/// The first offset of `needle` in `hay`, ignoring ASCII case.
fn find_ignore_case(hay: &[u8], needle: &[u8]) -> Option<usize> {
    hay.windows(needle.len())
        .position(|w| w.eq_ignore_ascii_case(needle))
}

/// The 1-based line of byte offset `offset`.
fn line_of(text: &[u8], offset: usize) -> usize {
    text[..offset.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// Refuse DTD and entity declarations.
pub(super) fn refuse_dtd(text: &str, path: &Path) -> Result<()> {
    let blanked = blank_comments(text);
    for decl in ["<!DOCTYPE", "<!ENTITY"] {
        if let Some(at) = find_ignore_case(&blanked, decl.as_bytes()) {
            return Err(Error::input(
                path,
                format!("line {}", line_of(&blanked, at)),
                decl,
                "DTD and entity declarations are refused (entities can expand to huge or external \
                 content, and URDF needs none): remove them",
            ));
        }
    }
    Ok(())
}

/// The xacro expression starting at `s` (`${...}` or `$(...)`), shortened for messages.
fn xacro_expression(s: &str) -> String {
    let close = if s.starts_with("${") { '}' } else { ')' };
    let end = s.find(close).map(|k| k + 1).unwrap_or(s.len());
    s[..end].chars().take(60).collect()
}

/// Where `s` holds an unexpanded xacro expression, that expression.
pub(super) fn find_xacro(s: &str) -> Option<String> {
    let at = match (s.find("${"), s.find("$(")) {
        (Some(a), Some(b)) => a.min(b),
        (Some(a), None) | (None, Some(a)) => a,
        (None, None) => return None,
    };
    Some(xacro_expression(&s[at..]))
}

/// The message for unexpanded xacro.
pub(super) fn xacro_message(what: &str) -> String {
    format!(
        "unexpanded xacro {what}: this is a xacro file; expand it first (`xacro robot.urdf.xacro > \
         robot.urdf`)"
    )
}

/// The error for text that is not well-formed XML (or a xacro file that is not XML either).
pub(super) fn not_xml(text: &str, path: &Path, e: roxmltree::Error) -> Error {
    let blanked = blank_comments(text);
    let at = match (find(&blanked, b"${"), find(&blanked, b"$(")) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    };
    if let Some(at) = at {
        let expr = xacro_expression(&text[at..]);
        return Error::input(
            path,
            format!("line {}", line_of(&blanked, at)),
            "xacro",
            xacro_message(&format!("expression {expr:?}")),
        );
    }
    if let roxmltree::Error::UnknownNamespace(prefix, pos) = &e {
        let hint = match prefix.as_str() {
            "swarmlens" => format!("declare it: xmlns:swarmlens=\"{NAMESPACE}\""),
            "xacro" => {
                "an undeclared xacro prefix: this looks like an unexpanded xacro file; expand \
                        it first"
                    .to_string()
            }
            _ => "declare it with xmlns".to_string(),
        };
        return Error::input(
            path,
            format!("line {}", pos.row),
            format!("{prefix}:"),
            format!("namespace prefix {prefix:?} is not declared ({hint})"),
        );
    }
    Error::input(path, "document", "xml", format!("not well-formed XML: {e}"))
}

/// Whether `uri` is the xacro namespace (`http://ros.org/wiki/xacro`, with or without `www.`).
pub(super) fn is_xacro_namespace(uri: &str) -> bool {
    uri.trim_end_matches('/').ends_with("ros.org/wiki/xacro")
}
