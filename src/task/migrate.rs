//! Files written before the task modifiers became lists: the old flat keys, refused with the new form
//! named, and rewritten by `swarmlens migrate`.
//!
//! Until then an assembly world's `[task]` table held every experiment as a key of its own. They are now
//! entries of three lists ([`super::reward`], [`crate::dynamics`], [`super::assembly::ObserveExtra`]):
//!
//! | old `[task]` key | new form |
//! |---|---|
//! | `team_reward = w` | `[[task.reward]] term = "team", weight = w` |
//! | `shaping = a`, `spacing_shaping = b`, `shaping_gamma = g` | `[[task.reward]] term = "potential", weight = a, spacing = b, gamma = g` |
//! | `difference_reward = w` | `[[task.reward]] term = "difference", weight = w` |
//! | `spacing_cost = w` | `[[task.reward]] term = "spacing_cost", weight = w` |
//! | `crowding_difference = w` | `[[task.reward]] term = "crowding_difference", weight = w` |
//! | `shield_cost = w` | `[[task.reward]] term = "shield_cost", weight = w` |
//! | `reflex_gain = k`, `reflex_range = r` | `[[dynamics.filter]] kind = "reflex", gain = k, range = r` |
//! | `shield_range = r` | `[[dynamics.filter]] kind = "shield", range = r` |
//! | `centroid_obs = true` | `[task] observe_extra = ["voronoi_centroid"]` |
//!
//! The reward terms are written in the order the old code added them (team share, potential,
//! difference, spacing cost, crowding, shield cost), so a migrated world's rewards are the same bit for
//! bit. A key at its old default (0, false) is dropped. A controller config's `[meanshift]` keys `lloyd`,
//! `site` and `site_spacing` become `[[meanshift.term]]` entries the same way.

use crate::error::{Error, Result};
use std::path::Path;
use toml_edit::{value, ArrayOfTables, DocumentMut, Item, Table};

/// The old `[task]` keys and where each went.
const MOVED_TASK_KEYS: [(&str, &str); 12] = [
    ("team_reward", "[[task.reward]] term = \"team\", weight = W"),
    (
        "shaping",
        "[[task.reward]] term = \"potential\", weight = W",
    ),
    (
        "spacing_shaping",
        "[[task.reward]] term = \"potential\", spacing = W",
    ),
    (
        "shaping_gamma",
        "[[task.reward]] term = \"potential\", gamma = W",
    ),
    (
        "difference_reward",
        "[[task.reward]] term = \"difference\", weight = W",
    ),
    (
        "spacing_cost",
        "[[task.reward]] term = \"spacing_cost\", weight = W",
    ),
    (
        "crowding_difference",
        "[[task.reward]] term = \"crowding_difference\", weight = W",
    ),
    (
        "shield_cost",
        "[[task.reward]] term = \"shield_cost\", weight = W",
    ),
    (
        "reflex_gain",
        "[[dynamics.filter]] kind = \"reflex\", gain = W",
    ),
    (
        "reflex_range",
        "[[dynamics.filter]] kind = \"reflex\", range = W",
    ),
    (
        "shield_range",
        "[[dynamics.filter]] kind = \"shield\", range = W",
    ),
    (
        "centroid_obs",
        "[task] observe_extra = [\"voronoi_centroid\"]",
    ),
];

/// The `--set` spelling of where an old key went.
fn set_form(key: &str, v: &str) -> String {
    match key {
        "team_reward" => format!("task.reward.team.weight={v}"),
        "shaping" => format!("task.reward.potential.weight={v}"),
        "spacing_shaping" => format!("task.reward.potential.spacing={v}"),
        "shaping_gamma" => format!("task.reward.potential.gamma={v}"),
        "difference_reward" => format!("task.reward.difference.weight={v}"),
        "spacing_cost" => format!("task.reward.spacing_cost.weight={v}"),
        "crowding_difference" => format!("task.reward.crowding_difference.weight={v}"),
        "shield_cost" => format!("task.reward.shield_cost.weight={v}"),
        "reflex_gain" => format!("dynamics.filter.reflex.gain={v}"),
        "reflex_range" => format!("dynamics.filter.reflex.range={v}"),
        "shield_range" => format!("dynamics.filter.shield.range={v}"),
        _ => "task.observe_extra=[\"voronoi_centroid\"]".to_string(),
    }
}

/// Refuse a `[task]` table of `file` (whose text is `text`, empty when unknown) that uses an old flat
/// key: the error names the key, its line where the text has it, and the new form in a file and on the
/// command line.
pub fn refuse_moved_keys(task: &toml::Table, file: &Path, text: &str) -> Result<()> {
    let line_of = |key: &str| {
        text.lines().position(|l| {
            l.trim_start()
                .strip_prefix(key)
                .is_some_and(|r| r.trim_start().starts_with('='))
        })
    };
    // the first one in the file
    let Some((key, form, line)) = MOVED_TASK_KEYS
        .iter()
        .filter(|(k, _)| task.contains_key(*k))
        .map(|(k, f)| (*k, *f, line_of(k)))
        .min_by_key(|(_, _, l)| l.unwrap_or(usize::MAX))
    else {
        return Ok(());
    };
    let v = task[key].to_string();
    let message = format!(
        "has moved: write `{}` (or run `swarmlens migrate {}`); on the command line `--set {}`",
        form.replace('W', &v),
        file.display(),
        set_form(key, &v)
    );
    Err(match line {
        Some(k) => Error::parse_at(file, k + 1, "task", key, message),
        None => Error::input(file, "task", key, message),
    })
}

/// The number a TOML item holds (a float or an integer).
fn number(item: &Item) -> Option<f64> {
    item.as_float()
        .or_else(|| item.as_integer().map(|i| i as f64))
}

/// Whether an old key's value is its old default (0, false): a key to drop.
fn at_default(item: &Item) -> bool {
    number(item) == Some(0.0) || item.as_bool() == Some(false)
}

/// A table of typed entries' fields, in order, skipping absent ones.
fn entry(tag: &str, name: &str, fields: &[(&str, Option<Item>)]) -> Table {
    let mut t = Table::new();
    t.insert(tag, value(name));
    for (k, v) in fields {
        if let Some(v) = v {
            t.insert(k, v.clone());
        }
    }
    t
}

/// Rewrite an old world file's text: the moved `[task]` keys become list entries ([the table
/// above](self)). `None` when the text has none of them. Comments and layout elsewhere are kept.
pub fn migrate_world(text: &str, file: &Path) -> Result<Option<String>> {
    let mut doc: DocumentMut = text
        .parse()
        .map_err(|e: toml_edit::TomlError| Error::input(file, "toml", "toml", e.to_string()))?;
    let Some(task) = doc.get_mut("task").and_then(Item::as_table_mut) else {
        return Ok(None);
    };
    if !MOVED_TASK_KEYS.iter().any(|(k, _)| task.contains_key(k)) {
        return Ok(None);
    }
    // the comments written above the old keys, kept above the new entries
    let mut comments = String::new();
    for (k, _) in MOVED_TASK_KEYS {
        if let Some(prefix) = task
            .key(k)
            .and_then(|key| key.leaf_decor().prefix())
            .and_then(|p| p.as_str())
        {
            for l in prefix.lines().filter(|l| l.trim_start().starts_with('#')) {
                comments.push_str(l.trim_start());
                comments.push('\n');
            }
        }
    }
    let mut take = |k: &str| task.remove(k).filter(|v| !at_default(v));
    let team = take("team_reward");
    let shaping = take("shaping");
    let spacing_shaping = take("spacing_shaping");
    let difference = take("difference_reward");
    let spacing_cost = take("spacing_cost");
    let crowding = take("crowding_difference");
    let shield_cost = take("shield_cost");
    let reflex_gain = take("reflex_gain");
    let shield_range = take("shield_range");
    let centroid = take("centroid_obs");
    let gamma = task.remove("shaping_gamma");
    let reflex_range = task.remove("reflex_range");
    let mut reward = ArrayOfTables::new();
    let weight = |w: Option<Item>| [("weight", w)];
    if let Some(w) = team {
        reward.push(entry("term", "team", &weight(Some(w))));
    }
    if shaping.is_some() || spacing_shaping.is_some() {
        reward.push(entry(
            "term",
            "potential",
            &[
                ("weight", shaping),
                ("spacing", spacing_shaping),
                ("gamma", gamma),
            ],
        ));
    }
    for (name, w) in [
        ("difference", difference),
        ("spacing_cost", spacing_cost),
        ("crowding_difference", crowding),
        ("shield_cost", shield_cost),
    ] {
        if let Some(w) = w {
            reward.push(entry("term", name, &weight(Some(w))));
        }
    }
    if centroid.is_some() {
        let mut extra = toml_edit::Array::new();
        extra.push("voronoi_centroid");
        task.insert("observe_extra", value(extra));
    }
    let mut filter = ArrayOfTables::new();
    if let Some(g) = reflex_gain {
        filter.push(entry(
            "kind",
            "reflex",
            &[("gain", Some(g)), ("range", reflex_range)],
        ));
    }
    if let Some(r) = shield_range {
        filter.push(entry("kind", "shield", &[("range", Some(r))]));
    }
    if !comments.is_empty() {
        let first = reward
            .iter_mut()
            .next()
            .or_else(|| filter.iter_mut().next());
        match first {
            Some(t) => t.decor_mut().set_prefix(format!("\n{comments}")),
            None => task.decor_mut().set_suffix(format!("\n{comments}")),
        }
    }
    if !reward.is_empty() {
        task.insert("reward", Item::ArrayOfTables(reward));
    }
    if !filter.is_empty() {
        let mut dynamics = Table::new();
        dynamics.set_implicit(true);
        dynamics.insert("filter", Item::ArrayOfTables(filter));
        doc.insert("dynamics", Item::Table(dynamics));
    }
    Ok(Some(doc.to_string()))
}

/// Rewrite an old controller config's text: `[meanshift]` `lloyd`, `site`, `site_spacing` become
/// `[[meanshift.term]]` entries. `None` when the text has none of them.
pub fn migrate_controller_config(text: &str, file: &Path) -> Result<Option<String>> {
    let mut doc: DocumentMut = text
        .parse()
        .map_err(|e: toml_edit::TomlError| Error::input(file, "toml", "toml", e.to_string()))?;
    let Some(ms) = doc.get_mut("meanshift").and_then(Item::as_table_mut) else {
        return Ok(None);
    };
    if !["lloyd", "site", "site_spacing"]
        .iter()
        .any(|k| ms.contains_key(k))
    {
        return Ok(None);
    }
    let lloyd = ms.remove("lloyd").filter(|v| !at_default(v));
    let site = ms.remove("site").filter(|v| !at_default(v));
    let spacing = ms.remove("site_spacing");
    let mut terms = ArrayOfTables::new();
    if let Some(g) = lloyd {
        terms.push(entry("kind", "lloyd", &[("gain", Some(g))]));
    }
    if let Some(g) = site {
        terms.push(entry(
            "kind",
            "site",
            &[("gain", Some(g)), ("spacing", spacing)],
        ));
    }
    if !terms.is_empty() {
        ms.insert("term", Item::ArrayOfTables(terms));
    }
    Ok(Some(doc.to_string()))
}

/// Refuse a controller config's `[meanshift]` table that uses an old flat key, naming the new form.
pub fn refuse_moved_meanshift_keys(ms: &toml::Table, file: &Path) -> Result<()> {
    for (key, form) in [
        ("lloyd", "[[meanshift.term]] kind = \"lloyd\", gain = W"),
        ("site", "[[meanshift.term]] kind = \"site\", gain = W"),
        (
            "site_spacing",
            "[[meanshift.term]] kind = \"site\", spacing = W",
        ),
    ] {
        if let Some(v) = ms.get(key) {
            return Err(Error::input(
                file,
                "meanshift",
                key,
                format!(
                    "has moved: write `{}` (or run `swarmlens migrate {}`)",
                    form.replace('W', &v.to_string()),
                    file.display()
                ),
            ));
        }
    }
    Ok(())
}
