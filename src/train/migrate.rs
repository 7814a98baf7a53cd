//! Training configs written before the experimental options became `[[learn.extension]]` entries
//! ([`super::extension`]): the old spellings (`[learn] n_step`, `actor_delay`, `store_applied`,
//! `bc_weight`, the `[imitate]` table, the top-level `init` table), the error that refuses them with the
//! form to write instead, and the rewrite of a file into the new form with its comments and layout kept
//! (`swarmlens migrate`).
//!
//! An old key holding its default value (`n_step = 1`, `actor_delay = 0`, `store_applied = false`,
//! `bc_weight = 0.0`, an empty `init`) becomes no entry; any other value becomes an entry with the same
//! value, carrying the comments around the key. The new entries follow the `[learn]` table: the `init`
//! entries first (in the order of the file), then `imitate`, then the `[learn]` keys in their order.

use crate::error::{Error, Result};
use std::path::Path;
use toml_edit::{ArrayOfTables, DocumentMut, Item, Key, Table, Value};

/// The keys of `[learn]` that became entries: (old key, entry kind, the entry's key for the value).
const LEARN_KEYS: [(&str, &str, Option<&str>); 4] = [
    ("n_step", "n_step", Some("steps")),
    ("actor_delay", "actor_delay", Some("updates")),
    ("store_applied", "store_applied", None),
    ("bc_weight", "bc", Some("weight")),
];

/// Whether an old `[learn]` key's value is its default (no entry).
fn is_default(old_key: &str, v: &Item) -> bool {
    match old_key {
        "n_step" => v.as_integer() == Some(1),
        "actor_delay" => v.as_integer() == Some(0),
        "store_applied" => v.as_bool() == Some(false),
        "bc_weight" => v.as_float() == Some(0.0) || v.as_integer() == Some(0),
        _ => false,
    }
}

/// A value as the file writes it, without the whitespace and comment around it.
fn written(v: &Item) -> String {
    match v.as_value() {
        Some(v) => v.clone().decorated("", "").to_string(),
        None => v.to_string().trim().to_string(),
    }
}

/// Refuse a config that uses an old key: an [`Error::input`] naming the old key and the new form to
/// write. A text that is no TOML passes (the config's parser reports it with its line).
pub(super) fn refuse_old_keys(path: &Path, text: &str) -> Result<()> {
    let Ok(doc) = text.parse::<DocumentMut>() else {
        return Ok(());
    };
    let rewrite = format!("`swarmlens migrate {}` rewrites the file", path.display());
    if let Some(learn) = doc.get("learn").and_then(Item::as_table_like) {
        for (old, kind, new_key) in LEARN_KEYS {
            let Some(v) = learn.get(old) else { continue };
            let message = if is_default(old, v) {
                format!(
                    "`[learn] {old} = {}` is the default, now written as no entry: remove the \
                     line ({rewrite})",
                    written(v)
                )
            } else {
                let value = new_key.map_or(String::new(), |k| format!(", {k} = {}", written(v)));
                format!(
                    "`[learn] {old}` has moved: write `[[learn.extension]] kind = \"{kind}\"{value}` \
                     ({rewrite})"
                )
            };
            return Err(Error::input(path, "[learn]", old, message));
        }
    }
    if let Some(im) = doc.get("imitate").and_then(Item::as_table_like) {
        let keys: Vec<String> = im
            .iter()
            .map(|(k, v)| format!(", {k} = {}", written(v)))
            .collect();
        return Err(Error::input(
            path,
            "train",
            "imitate",
            format!(
                "`[imitate]` has moved: write `[[learn.extension]] kind = \"imitate\"{}` ({rewrite})",
                keys.concat()
            ),
        ));
    }
    if let Some(init) = doc.get("init").and_then(Item::as_table_like) {
        let message = match init.iter().next() {
            None => format!("an empty `init` is no entry: remove it ({rewrite})"),
            Some((team, model)) => format!(
                "`init` has moved: write one `[[learn.extension]] kind = \"init\", team = \"{team}\", \
                 model = {}` per team ({rewrite})",
                written(model)
            ),
        };
        return Err(Error::input(path, "train", "init", message));
    }
    Ok(())
}

/// Rewrite the training config `text` (read from `path`) into the current form: the old keys (this
/// module's docs list them) become `[[learn.extension]]` entries, defaults are dropped, and everything else
/// (comments, blank lines, the order of keys) stays as written. `None` when the text uses no old key (it is
/// already current); an error naming the line when it is no TOML.
pub fn migrate_train_config(path: &Path, text: &str) -> Result<Option<String>> {
    let mut doc: DocumentMut = text.parse().map_err(|e: toml_edit::TomlError| {
        let at = e.span().map_or(0, |s| s.start.min(text.len()));
        let line = text[..at].matches('\n').count() + 1;
        Error::parse_at(path, line, "toml", "toml", e.message())
    })?;
    let mut entries = Vec::new();
    let mut changed = false;
    if let Some((key, item)) = doc.as_table_mut().remove_entry("init") {
        changed = true;
        let mut prefix = header_comments(&key, &item);
        if let Some(init) = item.as_table_like() {
            for (team, model) in init.iter() {
                let mut e = entry("init", prefix.take());
                e.insert("team", toml_edit::value(team));
                moved(&mut e, "model", init.key(team), model.clone());
                entries.push(e);
            }
        }
    }
    if let Some((key, item)) = doc.as_table_mut().remove_entry("imitate") {
        changed = true;
        let mut e = entry("imitate", header_comments(&key, &item));
        if let Some(im) = item.as_table_like() {
            for (k, v) in im.iter() {
                moved(&mut e, k, im.key(k), v.clone());
            }
        }
        entries.push(e);
    }
    if let Some(learn) = doc.get_mut("learn").and_then(Item::as_table_like_mut) {
        let mut found: Vec<(usize, &str, Option<&str>, Key, Item)> = Vec::new();
        for (old, kind, new_key) in LEARN_KEYS {
            let at = learn.iter().position(|(k, _)| k == old);
            if let Some(at) = at {
                let key = learn.key(old).cloned().unwrap_or_else(|| Key::new(old));
                let item = learn.remove(old).unwrap_or(Item::None);
                found.push((at, kind, new_key, key, item));
            }
        }
        changed |= !found.is_empty();
        found.sort_by_key(|f| f.0);
        for (_, kind, new_key, key, item) in found {
            if is_default(key.get(), &item) {
                continue;
            }
            let mut e = entry(kind, key.leaf_decor().prefix().cloned());
            match new_key {
                Some(k) => moved(&mut e, k, None, item),
                // a flag: the entry is the whole setting; its comment goes with `kind`
                None => {
                    if let (Some(kind_value), Some(old)) = (e.get_mut("kind"), item.as_value()) {
                        if let Some(v) = kind_value.as_value_mut() {
                            *v.decor_mut() = old.decor().clone();
                        }
                    }
                }
            }
            entries.push(e);
        }
    }
    if !changed {
        return Ok(None);
    }
    if !entries.is_empty() {
        let learn = doc
            .as_table_mut()
            .entry("learn")
            .or_insert_with(toml_edit::table);
        append_entries(path, learn, entries)?;
    }
    Ok(Some(doc.to_string()))
}

/// A new entry `kind = "..."`, with the comment lines `prefix` above its header (after a blank line).
fn entry(kind: &str, prefix: Option<toml_edit::RawString>) -> Table {
    let mut e = Table::new();
    let comments = prefix
        .as_ref()
        .and_then(|p| p.as_str())
        .map(str::trim_start);
    if let Some(c) = comments.filter(|c| !c.is_empty()) {
        e.decor_mut().set_prefix(format!("\n{c}"));
    }
    e.insert("kind", toml_edit::value(kind));
    e
}

/// The comment lines above an old table (`[imitate]`) or above its key (`imitate = { ... }`).
fn header_comments(key: &Key, item: &Item) -> Option<toml_edit::RawString> {
    match item {
        Item::Table(t) => t.decor().prefix().cloned(),
        _ => key.leaf_decor().prefix().cloned(),
    }
}

/// Insert `item` into `e` as `new_key`, with the comment lines above `old_key` and the comment after the
/// value; a value from an inline table (no comment) takes the new table's default spacing.
fn moved(e: &mut Table, new_key: &str, old_key: Option<&Key>, mut item: Item) {
    let mut key = Key::new(new_key);
    if let Some(p) = old_key.and_then(|k| k.leaf_decor().prefix()) {
        key.leaf_decor_mut().set_prefix(p.clone());
    }
    if let Some(v) = item.as_value_mut() {
        let commented = v
            .decor()
            .suffix()
            .and_then(|s| s.as_str())
            .is_some_and(|s| s.contains('#'));
        if !commented {
            v.decor_mut().clear();
        }
    }
    e.insert_formatted(&key, item);
}

/// Add `entries` to `learn`'s `extension` list (an array of tables after a `[learn]` table, an inline
/// array in an inline `learn = { ... }`), after any entries it already has.
fn append_entries(path: &Path, learn: &mut Item, entries: Vec<Table>) -> Result<()> {
    let refuse = |what: &str| {
        Error::input(
            path,
            "[learn]",
            "extension",
            format!("is {what}, not a list of tables: cannot add the migrated entries"),
        )
    };
    match learn {
        Item::Table(t) => {
            let list = t
                .entry("extension")
                .or_insert_with(|| Item::ArrayOfTables(ArrayOfTables::new()));
            match list {
                Item::ArrayOfTables(a) => entries.into_iter().for_each(|e| a.push(e)),
                Item::Value(Value::Array(a)) => entries
                    .into_iter()
                    .for_each(|e| a.push(e.into_inline_table())),
                other => return Err(refuse(other.type_name())),
            }
        }
        Item::Value(Value::InlineTable(t)) => {
            let list = t
                .entry("extension")
                .or_insert(Value::Array(Default::default()));
            match list {
                Value::Array(a) => entries
                    .into_iter()
                    .for_each(|e| a.push(e.into_inline_table())),
                other => return Err(refuse(other.type_name())),
            }
        }
        other => return Err(refuse(other.type_name())),
    }
    Ok(())
}
