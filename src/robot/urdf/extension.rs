//! Stage 2 of loading a URDF file: the swarmlens extension element (`<swarmlens:robot .../>`) and its
//! values.

use super::scan::qualified_name;
use super::NAMESPACE;
use crate::error::{Error, Result};
use crate::robot::Drive;
use std::path::Path;

/// The attributes the extension element accepts.
const EXTENSION_ATTRIBUTES: &[&str] = &[
    "drive",
    "radius",
    "mass",
    "max_force",
    "max_speed",
    "max_turn_rate",
    "drag",
];

/// Values given by the extension element.
#[derive(Debug, Default)]
pub(super) struct Extension {
    pub(super) drive: Option<Drive>,
    pub(super) radius: Option<f64>,
    pub(super) mass: Option<f64>,
    pub(super) max_force: Option<f64>,
    pub(super) max_speed: Option<f64>,
    pub(super) max_turn_rate: Option<f64>,
    pub(super) drag: Option<f64>,
}

/// Read the extension element, if there is one.
pub(super) fn read_extension(doc: &roxmltree::Document, path: &Path) -> Result<Extension> {
    let line = |node: roxmltree::Node| doc.text_pos_at(node.range().start).row;
    let mut found: Option<roxmltree::Node> = None;
    for node in doc.descendants().filter(|n| n.is_element()) {
        let tag = node.tag_name();
        let ours = tag.namespace() == Some(NAMESPACE);
        let our_prefix = tag
            .namespace()
            .and_then(|uri| node.lookup_prefix(uri))
            .is_some_and(|p| p == "swarmlens");
        if !ours && !our_prefix {
            continue;
        }
        let ctx = format!("<{}> (line {})", qualified_name(node), line(node));
        if !ours {
            return Err(Error::input(
                path,
                ctx,
                "xmlns:swarmlens",
                format!(
                    "the swarmlens prefix is bound to {:?}; the extension's namespace is {NAMESPACE:?}",
                    tag.namespace().unwrap_or("")
                ),
            ));
        }
        if tag.name() != "robot" {
            return Err(Error::input(
                path,
                ctx,
                "element",
                "unknown swarmlens element (the only one is <swarmlens:robot>)",
            ));
        }
        if node.parent_element() != Some(doc.root_element()) {
            return Err(Error::input(
                path,
                ctx,
                "element",
                "the extension element must be a direct child of <robot>",
            ));
        }
        if let Some(first) = found {
            return Err(Error::input(
                path,
                ctx,
                "element",
                format!(
                    "a second extension element (the first is at line {})",
                    line(first)
                ),
            ));
        }
        found = Some(node);
    }
    let Some(node) = found else {
        return Ok(Extension::default());
    };
    let ctx = format!("<{}> (line {})", qualified_name(node), line(node));
    if node
        .children()
        .any(|c| c.is_element() || c.text().is_some_and(|t| !t.trim().is_empty()))
    {
        return Err(Error::input(
            path,
            ctx,
            "content",
            "the extension element takes attributes only, no content",
        ));
    }
    let mut ext = Extension::default();
    for attr in node.attributes() {
        let name = attr.name();
        if attr.namespace().is_some() || !EXTENSION_ATTRIBUTES.contains(&name) {
            let shown = match attr.namespace().and_then(|uri| node.lookup_prefix(uri)) {
                Some(prefix) => format!("{prefix}:{name}"),
                None => name.to_string(),
            };
            return Err(Error::input(
                path,
                &ctx,
                shown,
                format!(
                    "unknown attribute (known: {})",
                    EXTENSION_ATTRIBUTES.join(", ")
                ),
            ));
        }
        let value = attr.value();
        if name == "drive" {
            ext.drive = Some(
                value
                    .trim()
                    .parse::<Drive>()
                    .map_err(|m| Error::input(path, &ctx, name, m))?,
            );
            continue;
        }
        let v: f64 = value
            .trim()
            .parse()
            .map_err(|_| Error::input(path, &ctx, name, format!("{value:?} is not a number")))?;
        let positive = matches!(name, "radius" | "mass" | "max_speed");
        let ok = v.is_finite() && if positive { v > 0.0 } else { v >= 0.0 };
        if !ok {
            return Err(Error::input(
                path,
                &ctx,
                name,
                format!(
                    "must be finite and {}, got {v}",
                    if positive { "> 0" } else { ">= 0" }
                ),
            ));
        }
        let slot = match name {
            "radius" => &mut ext.radius,
            "mass" => &mut ext.mass,
            "max_force" => &mut ext.max_force,
            "max_speed" => &mut ext.max_speed,
            "max_turn_rate" => &mut ext.max_turn_rate,
            _ => &mut ext.drag,
        };
        *slot = Some(v);
    }
    Ok(ext)
}
