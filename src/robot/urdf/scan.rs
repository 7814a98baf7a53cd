//! Stage 1 of loading a URDF file, on the parsed XML: the root element, the names and lines of links and
//! joints, unexpanded xacro elements and expressions, and the extension element (read by
//! [`super::extension`]).

use super::extension::{read_extension, Extension};
use super::text::{find_xacro, is_xacro_namespace, xacro_message};
use super::MAX_LINKS;
use crate::error::{Error, Result};
use std::collections::{HashMap, HashSet};
use std::path::Path;

/// What the XML pass learns: where links and joints are, which links have an `<inertial>`, and the
/// extension's values.
#[derive(Debug)]
pub(super) struct Scan {
    link_lines: HashMap<String, u32>,
    joint_lines: HashMap<String, u32>,
    pub(super) has_inertial: HashSet<String>,
    pub(super) extension: Extension,
}

impl Scan {
    pub(super) fn new(doc: &roxmltree::Document, path: &Path) -> Result<Scan> {
        let line = |node: roxmltree::Node| doc.text_pos_at(node.range().start).row;
        let root = doc.root_element();
        if root.tag_name().name() != "robot" || root.tag_name().namespace().is_some() {
            return Err(Error::input(
                path,
                format!("line {}", line(root)),
                "root element",
                format!(
                    "is <{}>, a URDF's root element is <robot>",
                    root.tag_name().name()
                ),
            ));
        }
        check_xacro(doc, path)?;

        let mut scan = Scan {
            link_lines: HashMap::new(),
            joint_lines: HashMap::new(),
            has_inertial: HashSet::new(),
            extension: Extension::default(),
        };
        let mut links = 0usize;
        for node in root.children().filter(|n| n.is_element()) {
            let tag = node.tag_name();
            if tag.namespace().is_some() {
                continue;
            }
            let kind = match tag.name() {
                "link" => "link",
                "joint" => "joint",
                _ => continue,
            };
            let row = line(node);
            let Some(name) = node.attribute("name") else {
                return Err(Error::input(
                    path,
                    format!("{kind} (line {row})"),
                    "name",
                    "missing",
                ));
            };
            let lines = if kind == "link" {
                links += 1;
                if links > MAX_LINKS {
                    return Err(Error::input(
                        path,
                        format!("link {name} (line {row})"),
                        "link",
                        format!("more than {MAX_LINKS} links: a swarm robot needs far fewer"),
                    ));
                }
                if node
                    .children()
                    .any(|c| c.is_element() && c.tag_name().name() == "inertial")
                {
                    scan.has_inertial.insert(name.to_string());
                }
                &mut scan.link_lines
            } else {
                &mut scan.joint_lines
            };
            if let Some(first) = lines.get(name) {
                return Err(Error::input(
                    path,
                    format!("{kind} {name} (line {row})"),
                    "name",
                    format!("a second {kind} of this name (the first is at line {first})"),
                ));
            }
            lines.insert(name.to_string(), row);
        }
        scan.extension = read_extension(doc, path)?;
        Ok(scan)
    }

    pub(super) fn link(&self, name: &str) -> String {
        match self.link_lines.get(name) {
            Some(row) => format!("link {name} (line {row})"),
            None => format!("link {name}"),
        }
    }

    pub(super) fn joint(&self, name: &str) -> String {
        match self.joint_lines.get(name) {
            Some(row) => format!("joint {name} (line {row})"),
            None => format!("joint {name}"),
        }
    }
}

/// The context naming `node`: its enclosing link or joint, else the element itself; with its line.
fn element_context(doc: &roxmltree::Document, node: roxmltree::Node) -> String {
    let enclosing = node.ancestors().filter(|a| a.is_element()).find(|a| {
        matches!(a.tag_name().name(), "link" | "joint")
            && a.tag_name().namespace().is_none()
            && a.parent_element() == Some(doc.root_element())
    });
    let (what, at) = match enclosing {
        Some(e) => (
            format!(
                "{} {}",
                e.tag_name().name(),
                e.attribute("name").unwrap_or("(unnamed)")
            ),
            e,
        ),
        None => {
            let e = if node.is_element() {
                Some(node)
            } else {
                node.parent_element()
            };
            match e {
                Some(e) => (format!("<{}>", qualified_name(e)), e),
                None => ("document".to_string(), node),
            }
        }
    };
    format!("{what} (line {})", doc.text_pos_at(at.range().start).row)
}

/// An element's name with the prefix it was written with.
pub(super) fn qualified_name(node: roxmltree::Node) -> String {
    let tag = node.tag_name();
    match tag.namespace().and_then(|uri| node.lookup_prefix(uri)) {
        Some(prefix) if !prefix.is_empty() => format!("{prefix}:{}", tag.name()),
        _ => tag.name().to_string(),
    }
}

/// Report unexpanded xacro: xacro elements, `${`/`$(` in attribute values or text.
fn check_xacro(doc: &roxmltree::Document, path: &Path) -> Result<()> {
    for node in doc.descendants() {
        if node.is_element() {
            if node.tag_name().namespace().is_some_and(is_xacro_namespace) {
                return Err(Error::input(
                    path,
                    element_context(doc, node),
                    format!("<{}>", qualified_name(node)),
                    xacro_message("element"),
                ));
            }
            for attr in node.attributes() {
                if let Some(expr) = find_xacro(attr.value()) {
                    return Err(Error::input(
                        path,
                        element_context(doc, node),
                        format!("<{}> {}", node.tag_name().name(), attr.name()),
                        xacro_message(&format!("expression {expr:?}")),
                    ));
                }
            }
        } else if node.is_text() {
            if let Some(expr) = node.text().and_then(find_xacro) {
                let parent = node
                    .parent_element()
                    .map(|p| p.tag_name().name())
                    .unwrap_or("");
                return Err(Error::input(
                    path,
                    element_context(doc, node),
                    format!("<{parent}> text"),
                    xacro_message(&format!("expression {expr:?}")),
                ));
            }
        }
    }
    Ok(())
}
