//! URDF loading: read a robot description file, validate it, and derive a [`RobotSpec`] from it.
//!
//! A file goes through four stages; the first error stops it, and every error names the file, the link
//! or joint (with its line where known) and the field.
//!
//! # 1. Pre-checks on the raw text
//! - DTD and entity declarations (`<!DOCTYPE`, `<!ENTITY`, outside comments) are refused: entities can
//!   expand to huge or external content, and no URDF needs them.
//! - The text must be well-formed XML (parsed with `roxmltree`), with `<robot>` as its root element.
//! - Unexpanded xacro is reported as such: an attribute value or element text containing `${` or `$(`,
//!   or an element in the xacro namespace (`<xacro:macro>`, `<xacro:include>`, ...), names the enclosing
//!   link or joint (else the element) and the attribute. Comments are not looked at, so generated files
//!   that quote their xacro source in comments load. A xacro file that is not even well-formed XML (an
//!   undeclared `xacro:` prefix, say) is reported as xacro when its text outside comments has `${` or `$(`.
//! - Every `<link>` and `<joint>` directly under `<robot>` has a `name`, unique among links (joints);
//!   there are at most [`MAX_LINKS`] links.
//!
//! # 2. The swarmlens extension element
//! One optional element directly inside `<robot>`, in the namespace [`NAMESPACE`] (declared on the element
//! or on `<robot>`; any prefix works):
//! ```xml
//! <swarmlens:robot xmlns:swarmlens="https://swarmlens.dev/urdf" drive="unicycle" radius="0.035"
//!     mass="1" max_force="1" max_speed="0.5" max_turn_rate="5" drag="2"/>
//! ```
//! Every attribute is optional. `drive` is `holonomic` or `unicycle`; the numbers must be finite, with
//! `radius`, `mass` and `max_speed` > 0 and `max_force`, `max_turn_rate` and `drag` >= 0. Any other
//! attribute, any content, a second such element, another element in the namespace, or one not directly
//! under `<robot>` is an error. Values given here have the source `"extension"` and take precedence over
//! what standard URDF gives; a world file's overrides ([`RobotSpec::with_overrides`]) take precedence
//! over both.
//!
//! # 3. The standard model (read with `urdf-rs`) and its validation
//! A failure of `urdf-rs` is reported with its message and the file name. Then:
//! - every number is finite (Rust parses `NaN` and `inf`): all origins' `xyz` and `rpy` (inertial, visual,
//!   collision, joint), masses, inertia entries, geometry sizes and mesh scales, colours, joint axes,
//!   limits, dynamics, calibration, mimic and safety-controller values;
//! - masses, geometry sizes and the `effort` and `velocity` limits are >= 0;
//! - every joint's parent and child link exist, each link is the child of at most one joint, the joints
//!   form no cycle, and exactly one link (the root) is no joint's child. The tree is walked iteratively.
//!
//! # 4. Derived values
//! Shapes are placed with the URDF conventions: an origin is a translation `xyz` and a fixed-axis
//! roll-pitch-yaw rotation `rpy` (R = Rz(yaw) Ry(pitch) Rx(roll)); a cylinder's and a capsule's axis is
//! the local z axis; joints are taken at zero position (only their origins count). *Primitive* shapes are
//! boxes, cylinders, spheres and capsules; meshes are never read (their files are usually unresolvable
//! `package://` URIs).
//! - **Base link** (the robot's body frame): the root link; except where the root is empty (no
//!   `<collision>` and no `<inertial>`, like a `base_footprint`), the first link below it, breadth-first
//!   through fixed joints in file order, that has a `<collision>`; the root again if there is none.
//! - **radius**, the disc the robot occupies in the plane: the circumscribed radius, about the base link's
//!   origin, of the planar (x-y) footprint of primitive collision shapes in the base link's frame, their
//!   offsets and rotations included: for a box the farthest of its 8 rotated corners; for a cylinder the
//!   farthest point of its two rotated end circles (`|offset_xy| + r` when its axis is vertical; else
//!   found by sampling each circle at 1440 points, then refining the best one by golden-section search,
//!   so exact to about 1e-12 m); for a sphere
//!   `|offset_xy| + r`; for a capsule the same for the spheres at its two ends. Shapes used:
//!   - `"urdf:base-collision"`: the base link's own primitive collision shapes, where it has any;
//!   - `"urdf:links-extent"`: otherwise (the base link has only meshes, or no collision at all) the
//!     primitive collision shapes of all other links, carried into the base frame through the joint
//!     origins;
//!   - missing when no link has a primitive collision shape. A derived radius must be > 0 unless the
//!     extension gives the radius.
//! - **mass** (`"urdf:inertial-sum"`): the sum of `<inertial><mass>` over every link of the tree (the mass
//!   often sits on child links such as an `inertial_link` or `chassis_link`). It must be > 0 unless the
//!   extension gives the mass (then the sum may be 0 and the derived value is missing).
//! - **Wheel joints**: continuous or revolute joints whose child link has a cylinder or sphere collision;
//!   the wheel's radius is the largest such radius on the child link. `"urdf:wheel-joints"` gives
//!   - **max_speed** = the minimum, over wheels whose `<limit velocity>` is > 0, of velocity x radius;
//!   - **max_force** = the sum, over wheels whose `<limit effort>` is > 0, of effort / radius;
//!
//!   each missing when no wheel has such a limit.
//! - **drive**, **max_turn_rate**, **drag**: never derived from standard URDF (wheel joints do not tell
//!   holonomic from differential drive); from the extension only, otherwise missing.
//! - **name**: the `<robot name>`, or the file stem when that is empty.

use super::{Drive, RobotSpec, Sourced};
use crate::error::{Error, Result};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use std::collections::{HashMap, HashSet, VecDeque};
use std::path::{Path, PathBuf};

/// The XML namespace of the swarmlens extension element.
pub const NAMESPACE: &str = "https://swarmlens.dev/urdf";

/// The most links a robot may have.
pub const MAX_LINKS: usize = 1000;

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

/// Load and validate a URDF file (see the [module documentation](self) for the rules).
pub fn load(path: PathBuf) -> Result<RobotSpec> {
    let text = std::fs::read_to_string(&path)
        .map_err(|e| Error::io(&path, format!("cannot read the URDF file: {e}")))?;
    parse(&text, &path)
}

/// Validate the URDF text `text` and derive a [`RobotSpec`] from it; `path` names the file in errors
/// and in [`RobotSpec::file`].
pub fn parse(text: &str, path: &Path) -> Result<RobotSpec> {
    refuse_dtd(text, path)?;
    let doc = match roxmltree::Document::parse(text) {
        Ok(doc) => doc,
        Err(e) => return Err(not_xml(text, path, e)),
    };
    let scan = Scan::new(&doc, path)?;
    let model = urdf_rs::read_from_string(text).map_err(|e| {
        Error::input(
            path,
            "robot",
            "urdf",
            format!("urdf-rs cannot read it: {e}"),
        )
    })?;
    check_numbers(&model, &scan, path)?;
    let tree = Tree::new(&model, &scan, path)?;
    derive(&model, &scan, &tree, path)
}

// ---------------------------------------------------------------------------------------------------
// Stage 1: raw text and XML pre-checks.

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
fn refuse_dtd(text: &str, path: &Path) -> Result<()> {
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
fn find_xacro(s: &str) -> Option<String> {
    let at = match (s.find("${"), s.find("$(")) {
        (Some(a), Some(b)) => a.min(b),
        (Some(a), None) | (None, Some(a)) => a,
        (None, None) => return None,
    };
    Some(xacro_expression(&s[at..]))
}

/// The message for unexpanded xacro.
fn xacro_message(what: &str) -> String {
    format!(
        "unexpanded xacro {what}: this is a xacro file; expand it first (`xacro robot.urdf.xacro > \
         robot.urdf`)"
    )
}

/// The error for text that is not well-formed XML (or a xacro file that is not XML either).
fn not_xml(text: &str, path: &Path, e: roxmltree::Error) -> Error {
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
fn is_xacro_namespace(uri: &str) -> bool {
    uri.trim_end_matches('/').ends_with("ros.org/wiki/xacro")
}

/// Values given by the extension element.
#[derive(Debug, Default)]
struct Extension {
    drive: Option<Drive>,
    radius: Option<f64>,
    mass: Option<f64>,
    max_force: Option<f64>,
    max_speed: Option<f64>,
    max_turn_rate: Option<f64>,
    drag: Option<f64>,
}

/// What the XML pass learns: where links and joints are, which links have an `<inertial>`, and the
/// extension's values.
#[derive(Debug)]
struct Scan {
    link_lines: HashMap<String, u32>,
    joint_lines: HashMap<String, u32>,
    has_inertial: HashSet<String>,
    extension: Extension,
}

impl Scan {
    fn new(doc: &roxmltree::Document, path: &Path) -> Result<Scan> {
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

    fn link(&self, name: &str) -> String {
        match self.link_lines.get(name) {
            Some(row) => format!("link {name} (line {row})"),
            None => format!("link {name}"),
        }
    }

    fn joint(&self, name: &str) -> String {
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
fn qualified_name(node: roxmltree::Node) -> String {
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

/// Read the extension element, if there is one.
fn read_extension(doc: &roxmltree::Document, path: &Path) -> Result<Extension> {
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

// ---------------------------------------------------------------------------------------------------
// Stage 3: numbers and the tree.

/// Checks numbers, naming the file and the context.
struct Numbers<'a> {
    path: &'a Path,
    context: String,
}

impl Numbers<'_> {
    fn finite(&self, field: &str, v: f64) -> Result<()> {
        if v.is_finite() {
            Ok(())
        } else {
            Err(Error::input(
                self.path,
                &self.context,
                field,
                format!("must be a finite number, got {v}"),
            ))
        }
    }

    fn non_negative(&self, field: &str, v: f64) -> Result<()> {
        self.finite(field, v)?;
        if v >= 0.0 {
            Ok(())
        } else {
            Err(Error::input(
                self.path,
                &self.context,
                field,
                format!("must be >= 0, got {v}"),
            ))
        }
    }

    fn finite_all(&self, field: &str, v: &[f64]) -> Result<()> {
        if v.iter().all(|x| x.is_finite()) {
            Ok(())
        } else {
            Err(Error::input(
                self.path,
                &self.context,
                field,
                format!("must be finite numbers, got {v:?}"),
            ))
        }
    }

    fn pose(&self, field: &str, pose: &urdf_rs::Pose) -> Result<()> {
        self.finite_all(&format!("{field}origin.xyz"), &pose.xyz[..])?;
        self.finite_all(&format!("{field}origin.rpy"), &pose.rpy[..])
    }

    fn geometry(&self, field: &str, g: &urdf_rs::Geometry) -> Result<()> {
        use urdf_rs::Geometry as G;
        match g {
            G::Box { size } => {
                for (k, v) in size.iter().enumerate() {
                    self.non_negative(&format!("{field}.box.size[{k}]"), *v)?;
                }
                Ok(())
            }
            G::Cylinder { radius, length } => {
                self.non_negative(&format!("{field}.cylinder.radius"), *radius)?;
                self.non_negative(&format!("{field}.cylinder.length"), *length)
            }
            G::Capsule { radius, length } => {
                self.non_negative(&format!("{field}.capsule.radius"), *radius)?;
                self.non_negative(&format!("{field}.capsule.length"), *length)
            }
            G::Sphere { radius } => self.non_negative(&format!("{field}.sphere.radius"), *radius),
            G::Mesh { scale, .. } => match scale {
                Some(s) => self.finite_all(&format!("{field}.mesh.scale"), &s[..]),
                None => Ok(()),
            },
        }
    }

    fn material(&self, field: &str, m: &urdf_rs::Material) -> Result<()> {
        match &m.color {
            Some(c) => self.finite_all(&format!("{field}.color.rgba"), &c.rgba[..]),
            None => Ok(()),
        }
    }
}

/// Check every number of the model.
fn check_numbers(model: &urdf_rs::Robot, scan: &Scan, path: &Path) -> Result<()> {
    for link in &model.links {
        let n = Numbers {
            path,
            context: scan.link(&link.name),
        };
        let inertial = &link.inertial;
        n.pose("inertial.", &inertial.origin)?;
        n.non_negative("inertial.mass", inertial.mass.value)?;
        let i = &inertial.inertia;
        for (name, v) in [
            ("ixx", i.ixx),
            ("ixy", i.ixy),
            ("ixz", i.ixz),
            ("iyy", i.iyy),
            ("iyz", i.iyz),
            ("izz", i.izz),
        ] {
            n.finite(&format!("inertial.inertia.{name}"), v)?;
        }
        for (k, v) in link.visual.iter().enumerate() {
            n.pose(&format!("visual[{k}]."), &v.origin)?;
            n.geometry(&format!("visual[{k}].geometry"), &v.geometry)?;
            if let Some(m) = &v.material {
                n.material(&format!("visual[{k}].material"), m)?;
            }
        }
        for (k, c) in link.collision.iter().enumerate() {
            n.pose(&format!("collision[{k}]."), &c.origin)?;
            n.geometry(&format!("collision[{k}].geometry"), &c.geometry)?;
        }
    }
    for joint in &model.joints {
        let n = Numbers {
            path,
            context: scan.joint(&joint.name),
        };
        n.pose("", &joint.origin)?;
        n.finite_all("axis.xyz", &joint.axis.xyz[..])?;
        let l = &joint.limit;
        n.finite("limit.lower", l.lower)?;
        n.finite("limit.upper", l.upper)?;
        n.non_negative("limit.effort", l.effort)?;
        n.non_negative("limit.velocity", l.velocity)?;
        if let Some(d) = &joint.dynamics {
            n.finite("dynamics.damping", d.damping)?;
            n.finite("dynamics.friction", d.friction)?;
        }
        if let Some(c) = &joint.calibration {
            for (name, v) in [("rising", c.rising), ("falling", c.falling)] {
                if let Some(v) = v {
                    n.finite(&format!("calibration.{name}"), v)?;
                }
            }
        }
        if let Some(m) = &joint.mimic {
            for (name, v) in [("multiplier", m.multiplier), ("offset", m.offset)] {
                if let Some(v) = v {
                    n.finite(&format!("mimic.{name}"), v)?;
                }
            }
        }
        if let Some(s) = &joint.safety_controller {
            n.finite("safety_controller.soft_lower_limit", s.soft_lower_limit)?;
            n.finite("safety_controller.soft_upper_limit", s.soft_upper_limit)?;
            n.finite("safety_controller.k_position", s.k_position)?;
            n.finite("safety_controller.k_velocity", s.k_velocity)?;
        }
    }
    for m in &model.materials {
        let n = Numbers {
            path,
            context: format!("material {}", m.name),
        };
        n.material("material", m)?;
    }
    Ok(())
}

/// The kinematic tree: links and joints by index.
#[derive(Debug)]
struct Tree {
    root: usize,
    /// For each joint, its (parent, child) link.
    ends: Vec<(usize, usize)>,
    /// For each link, the joint whose child it is.
    parent_joint: Vec<Option<usize>>,
    /// For each link, the joints whose parent it is, in file order.
    child_joints: Vec<Vec<usize>>,
}

impl Tree {
    fn new(model: &urdf_rs::Robot, scan: &Scan, path: &Path) -> Result<Tree> {
        let robot = format!("robot {}", model.name);
        if model.links.is_empty() {
            return Err(Error::input(path, robot, "link", "the robot has no <link>"));
        }
        if model.links.len() > MAX_LINKS {
            return Err(Error::input(
                path,
                robot,
                "link",
                format!("{} links, at most {MAX_LINKS} allowed", model.links.len()),
            ));
        }
        let mut index: HashMap<&str, usize> = HashMap::new();
        for (k, link) in model.links.iter().enumerate() {
            if index.insert(&link.name, k).is_some() {
                return Err(Error::input(
                    path,
                    scan.link(&link.name),
                    "name",
                    "a second link of this name",
                ));
            }
        }
        let n = model.links.len();
        let mut ends = Vec::with_capacity(model.joints.len());
        let mut parent_joint: Vec<Option<usize>> = vec![None; n];
        let mut child_joints: Vec<Vec<usize>> = vec![Vec::new(); n];
        for (j, joint) in model.joints.iter().enumerate() {
            let lookup = |field: &str, name: &str| -> Result<usize> {
                index.get(name).copied().ok_or_else(|| {
                    Error::input(
                        path,
                        scan.joint(&joint.name),
                        field,
                        format!("link {name:?} does not exist"),
                    )
                })
            };
            let parent = lookup("parent", &joint.parent.link)?;
            let child = lookup("child", &joint.child.link)?;
            if let Some(other) = parent_joint[child] {
                return Err(Error::input(
                    path,
                    scan.joint(&joint.name),
                    "child",
                    format!(
                        "link {} is already the child of joint {}; a link has at most one parent joint",
                        joint.child.link, model.joints[other].name
                    ),
                ));
            }
            parent_joint[child] = Some(j);
            child_joints[parent].push(j);
            ends.push((parent, child));
        }

        // Cycles: walk up from every link, iteratively; a link met twice on one walk closes a cycle.
        let mut state = vec![0u8; n]; // 0 unvisited, 1 on the current walk, 2 done
        for start in 0..n {
            let mut walk = Vec::new();
            let mut cur = start;
            while state[cur] == 0 {
                state[cur] = 1;
                walk.push(cur);
                match parent_joint[cur] {
                    Some(j) => cur = ends[j].0,
                    None => break,
                }
            }
            if state[cur] == 1 && parent_joint[cur].is_some() {
                if let Some(at) = walk.iter().position(|&l| l == cur) {
                    let mut joints: Vec<usize> =
                        walk[at..].iter().filter_map(|&l| parent_joint[l]).collect();
                    joints.reverse();
                    let closing = joints.iter().copied().max().unwrap_or(0);
                    let chain: Vec<String> = joints
                        .iter()
                        .map(|&j| {
                            let jt = &model.joints[j];
                            format!("{} -> {} ({})", jt.parent.link, jt.child.link, jt.name)
                        })
                        .collect();
                    return Err(Error::input(
                        path,
                        scan.joint(&model.joints[closing].name),
                        "child",
                        format!(
                            "closes a cycle of joints: {}; the links of a URDF form a tree",
                            chain.join(", ")
                        ),
                    ));
                }
            }
            for l in walk {
                state[l] = 2;
            }
        }

        let roots: Vec<usize> = (0..n).filter(|&l| parent_joint[l].is_none()).collect();
        match roots.as_slice() {
            [root] => Ok(Tree {
                root: *root,
                ends,
                parent_joint,
                child_joints,
            }),
            [] => Err(Error::input(
                path,
                robot,
                "joint",
                "no root link: every link is some joint's child",
            )),
            [first, second, ..] => {
                let names: Vec<&str> = roots
                    .iter()
                    .map(|&l| model.links[l].name.as_str())
                    .collect();
                Err(Error::input(
                    path,
                    scan.link(&model.links[*second].name),
                    "parent",
                    format!(
                        "a second root link besides {} (no joint has it as child; roots: {}): a URDF \
                         has exactly one root, connect it with a joint",
                        model.links[*first].name,
                        names.join(", ")
                    ),
                ))
            }
        }
    }

    /// Every link's pose in the root frame, joints at zero position.
    fn root_poses(&self, model: &urdf_rs::Robot) -> Vec<Isometry3<f64>> {
        let mut poses = vec![Isometry3::identity(); self.parent_joint.len()];
        let mut queue = VecDeque::from([self.root]);
        while let Some(l) = queue.pop_front() {
            for &j in &self.child_joints[l] {
                let child = self.ends[j].1;
                poses[child] = poses[l] * pose(&model.joints[j].origin);
                queue.push_back(child);
            }
        }
        poses
    }
}

// ---------------------------------------------------------------------------------------------------
// Stage 4: derived values.

/// A URDF origin as an isometry.
fn pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(p.xyz[0], p.xyz[1], p.xyz[2]),
        UnitQuaternion::from_euler_angles(p.rpy[0], p.rpy[1], p.rpy[2]),
    )
}

/// Planar distance of a point from the frame's origin.
fn planar(p: &Point3<f64>) -> f64 {
    p.x.hypot(p.y)
}

/// The largest planar distance from the origin of the circle with centre `c` spanned by `u` and `v`
/// (orthonormal in 3-D), radius `r`: sampled, then refined by golden-section search.
fn circle_extent(c: &Point3<f64>, u: &Vector3<f64>, v: &Vector3<f64>, r: f64) -> f64 {
    const SAMPLES: usize = 1440;
    let f = |t: f64| planar(&(c + r * (t.cos() * u + t.sin() * v)));
    let step = std::f64::consts::TAU / SAMPLES as f64;
    let (mut best_t, mut best) = (0.0, f(0.0));
    for k in 1..SAMPLES {
        let t = k as f64 * step;
        let d = f(t);
        if d > best {
            (best_t, best) = (t, d);
        }
    }
    let golden = (5f64.sqrt() - 1.0) / 2.0;
    let (mut a, mut b) = (best_t - step, best_t + step);
    for _ in 0..80 {
        let x1 = b - golden * (b - a);
        let x2 = a + golden * (b - a);
        if f(x1) < f(x2) {
            a = x1;
        } else {
            b = x2;
        }
    }
    best.max(f((a + b) / 2.0))
}

/// The planar circumscribed radius, about the frame's origin, of a primitive shape at pose `at`;
/// `None` for a mesh.
fn footprint(g: &urdf_rs::Geometry, at: &Isometry3<f64>) -> Option<f64> {
    use urdf_rs::Geometry as G;
    let centre = at * Point3::origin();
    let axis_end = |half: f64| at * Point3::new(0.0, 0.0, half);
    match g {
        G::Box { size } => {
            let (hx, hy, hz) = (size[0] / 2.0, size[1] / 2.0, size[2] / 2.0);
            let mut r: f64 = 0.0;
            for sx in [-1.0, 1.0] {
                for sy in [-1.0, 1.0] {
                    for sz in [-1.0, 1.0] {
                        r = r.max(planar(&(at * Point3::new(sx * hx, sy * hy, sz * hz))));
                    }
                }
            }
            Some(r)
        }
        G::Cylinder { radius, length } => {
            let axis = at.rotation * Vector3::z();
            if axis.x.abs() < 1e-12 && axis.y.abs() < 1e-12 {
                // Upright: both end circles project onto one circle about the centre.
                return Some(planar(&centre) + radius);
            }
            let u = at.rotation * Vector3::x();
            let v = at.rotation * Vector3::y();
            let top = circle_extent(&axis_end(length / 2.0), &u, &v, *radius);
            let bottom = circle_extent(&axis_end(-length / 2.0), &u, &v, *radius);
            Some(top.max(bottom))
        }
        G::Sphere { radius } => Some(planar(&centre) + radius),
        G::Capsule { radius, length } => {
            Some(planar(&axis_end(length / 2.0)).max(planar(&axis_end(-length / 2.0))) + radius)
        }
        G::Mesh { .. } => None,
    }
}

/// The largest footprint of `link`'s primitive collision shapes, the link at `at` in the base frame.
fn link_extent(link: &urdf_rs::Link, at: &Isometry3<f64>) -> Option<f64> {
    link.collision
        .iter()
        .filter_map(|c| footprint(&c.geometry, &(at * pose(&c.origin))))
        .reduce(f64::max)
}

/// The base link: the root, or below an empty root the first link with a collision through fixed
/// joints, breadth-first in file order.
fn base_link(model: &urdf_rs::Robot, scan: &Scan, tree: &Tree) -> usize {
    let root = &model.links[tree.root];
    if !root.collision.is_empty() || scan.has_inertial.contains(&root.name) {
        return tree.root;
    }
    let mut queue = VecDeque::from([tree.root]);
    while let Some(l) = queue.pop_front() {
        for &j in &tree.child_joints[l] {
            if model.joints[j].joint_type != urdf_rs::JointType::Fixed {
                continue;
            }
            let child = tree.ends[j].1;
            if !model.links[child].collision.is_empty() {
                return child;
            }
            queue.push_back(child);
        }
    }
    tree.root
}

/// Derive the spec from a validated model.
fn derive(model: &urdf_rs::Robot, scan: &Scan, tree: &Tree, path: &Path) -> Result<RobotSpec> {
    let ext = &scan.extension;
    let name = if model.name.is_empty() {
        path.file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default()
    } else {
        model.name.clone()
    };
    let base = base_link(model, scan, tree);
    let base_name = &model.links[base].name;

    // Radius.
    let poses = tree.root_poses(model);
    let to_base = poses[base].inverse();
    let own = link_extent(&model.links[base], &Isometry3::identity());
    let radius = match own {
        Some(r) => Some((r, "urdf:base-collision")),
        None => model
            .links
            .iter()
            .enumerate()
            .filter(|&(k, _)| k != base)
            .filter_map(|(k, link)| link_extent(link, &(to_base * poses[k])))
            .reduce(f64::max)
            .map(|r| (r, "urdf:links-extent")),
    };
    let radius = match radius {
        Some((r, rule)) if r > 0.0 => Sourced::from(r, rule),
        Some((r, rule)) if ext.radius.is_none() => {
            return Err(Error::input(
                path,
                scan.link(base_name),
                "collision",
                format!(
                    "the footprint radius derived from the collision shapes ({rule}) is {r}; it must be \
                     > 0 (or give radius in the swarmlens extension)"
                ),
            ));
        }
        _ => Sourced::missing(),
    };

    // Mass.
    let total: f64 = model.links.iter().map(|l| l.inertial.mass.value).sum();
    let mass = if total > 0.0 && total.is_finite() {
        Sourced::from(total, "urdf:inertial-sum")
    } else if ext.mass.is_some() {
        Sourced::missing()
    } else {
        return Err(Error::input(
            path,
            format!("robot {name}"),
            "inertial.mass",
            format!(
                "the <inertial><mass> values of all links sum to {total}; the total must be > 0 (or give \
                 mass in the swarmlens extension)"
            ),
        ));
    };

    // Wheel joints.
    let wheels: Vec<(&urdf_rs::Joint, f64)> = model
        .joints
        .iter()
        .zip(&tree.ends)
        .filter(|(j, _)| {
            matches!(
                j.joint_type,
                urdf_rs::JointType::Continuous | urdf_rs::JointType::Revolute
            )
        })
        .filter_map(|(j, &(_, child))| {
            model.links[child]
                .collision
                .iter()
                .filter_map(|c| match c.geometry {
                    urdf_rs::Geometry::Cylinder { radius, .. }
                    | urdf_rs::Geometry::Sphere { radius } => Some(radius),
                    _ => None,
                })
                .reduce(f64::max)
                .filter(|&r| r > 0.0)
                .map(|r| (j, r))
        })
        .collect();
    let max_speed = wheels
        .iter()
        .filter(|(j, _)| j.limit.velocity > 0.0)
        .map(|(j, r)| j.limit.velocity * r)
        .reduce(f64::min)
        .map_or_else(Sourced::missing, |v| Sourced::from(v, "urdf:wheel-joints"));
    let max_force = wheels
        .iter()
        .filter(|(j, _)| j.limit.effort > 0.0)
        .map(|(j, r)| j.limit.effort / r)
        .reduce(|a, b| a + b)
        .map_or_else(Sourced::missing, |v| Sourced::from(v, "urdf:wheel-joints"));

    const EXT: &str = "extension";
    Ok(RobotSpec {
        name,
        file: path.to_path_buf(),
        root_link: model.links[tree.root].name.clone(),
        base_link: base_name.clone(),
        radius: radius.overridden(ext.radius, EXT),
        mass: mass.overridden(ext.mass, EXT),
        drive: Sourced::missing().overridden(ext.drive, EXT),
        max_force: max_force.overridden(ext.max_force, EXT),
        max_speed: max_speed.overridden(ext.max_speed, EXT),
        max_turn_rate: Sourced::missing().overridden(ext.max_turn_rate, EXT),
        drag: Sourced::missing().overridden(ext.drag, EXT),
    })
}
