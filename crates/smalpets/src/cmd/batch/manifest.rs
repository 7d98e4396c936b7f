//! The batch manifest: one item per row of a CSV file (a header row names the columns)
//! or per line of a JSONL file, each an id, an input and the options of its fit.
//!
//! Columns (JSON keys): `id` and `input` are required; `family`, `preset`, `seed`,
//! `mask`, `rect` and `options` are optional and mean what `smalpets fit`'s flags of
//! the same names mean. `options` holds `--option NAME=VALUE` overrides: a JSON list of
//! strings, or in CSV one cell with the overrides separated by spaces or `;`. Relative
//! paths are read from the manifest's own folder, so a manifest and its inputs move
//! together. An input is a photo by its extension (.png, .jpg, .jpeg), a views folder
//! when it is a folder, and a 3D asset otherwise.

use std::collections::HashSet;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};

use crate::cmd::fit::PresetArg;
use smalpets_photo::segment::Rect;

/// What an item fits.
#[derive(Debug, Clone, PartialEq)]
pub enum Input {
    Asset(PathBuf),
    Views(PathBuf),
    Photo(PathBuf),
}

/// One item of the manifest.
#[derive(Debug, Clone)]
pub struct Item {
    /// Names the item's output folder: letters, digits, `-`, `_` and `.`.
    pub id: String,
    pub input: Input,
    pub family: Option<String>,
    pub preset: Option<PresetArg>,
    pub seed: Option<u64>,
    pub mask: Option<PathBuf>,
    pub rect: Option<Rect>,
    pub options: Vec<String>,
}

/// A row as written, before its values are checked.
#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Row {
    id: String,
    input: String,
    #[serde(default)]
    family: Option<String>,
    #[serde(default)]
    preset: Option<String>,
    #[serde(default)]
    seed: Option<serde_json::Value>,
    #[serde(default)]
    mask: Option<String>,
    #[serde(default)]
    rect: Option<String>,
    #[serde(default)]
    options: Option<Options>,
}

/// `options` as a JSON list, or one string of overrides.
#[derive(Debug, serde::Deserialize)]
#[serde(untagged)]
enum Options {
    List(Vec<String>),
    Text(String),
}

/// Reads and checks the manifest at `path`: CSV, or JSONL when its name ends in
/// `.jsonl` (or `.ndjson`).
pub fn read(path: &Path) -> anyhow::Result<Vec<Item>> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("{}: cannot read the manifest", path.display()))?;
    let name = path.to_string_lossy().to_ascii_lowercase();
    let rows = if name.ends_with(".jsonl") || name.ends_with(".ndjson") {
        jsonl_rows(&text, path)?
    } else {
        csv_rows(&text, path)?
    };
    let base = path.parent().unwrap_or(Path::new("."));
    let mut seen = HashSet::new();
    let mut items = Vec::with_capacity(rows.len());
    for (line, row) in rows {
        let at = |problem: String| anyhow::anyhow!("{} line {line}: {problem}", path.display());
        let item = check(row, base).map_err(|e| at(format!("{e:#}")))?;
        if !seen.insert(item.id.clone()) {
            return Err(at(format!("the id `{}` is used twice", item.id)));
        }
        items.push(item);
    }
    if items.is_empty() {
        bail!("{}: the manifest lists no items", path.display());
    }
    Ok(items)
}

fn csv_rows(text: &str, path: &Path) -> anyhow::Result<Vec<(usize, Row)>> {
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_reader(text.as_bytes());
    let mut rows = Vec::new();
    for record in reader.deserialize::<Row>() {
        let row = record.map_err(|e| {
            let line = e.position().map_or(0, |p| p.line());
            anyhow::anyhow!("{} line {line}: {}", path.display(), csv_problem(&e))
        })?;
        rows.push((rows.len() + 2, row));
    }
    Ok(rows)
}

/// A CSV error in words, without the reader's own position (the caller gives the line).
fn csv_problem(e: &csv::Error) -> String {
    match e.kind() {
        csv::ErrorKind::Deserialize { err, .. } => err.to_string(),
        csv::ErrorKind::UnequalLengths {
            expected_len, len, ..
        } => format!("{len} cells where the header has {expected_len}"),
        _ => e.to_string(),
    }
}

fn jsonl_rows(text: &str, path: &Path) -> anyhow::Result<Vec<(usize, Row)>> {
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'))
        .map(|(i, l)| {
            serde_json::from_str::<Row>(l)
                .map(|r| (i + 1, r))
                .map_err(|e| anyhow::anyhow!("{} line {}: {e}", path.display(), i + 1))
        })
        .collect()
}

/// A row's values checked, its paths read from `base`.
fn check(row: Row, base: &Path) -> anyhow::Result<Item> {
    let id = row.id.trim().to_string();
    let safe = !id.is_empty()
        && !id.starts_with('.')
        && id
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'));
    if !safe {
        bail!(
            "the id `{id}` cannot name a folder (use letters, digits, `-`, `_` and `.`, not first)"
        );
    }
    let path = |p: &str| -> anyhow::Result<PathBuf> {
        if p.trim().is_empty() {
            bail!("an empty path");
        }
        Ok(base.join(p.trim()))
    };
    let input = path(&row.input).context("input")?;
    let lower = input.to_string_lossy().to_ascii_lowercase();
    let input = if [".png", ".jpg", ".jpeg"].iter().any(|e| lower.ends_with(e)) {
        Input::Photo(input)
    } else if input.is_dir() {
        Input::Views(input)
    } else {
        Input::Asset(input)
    };
    let nonempty = |v: Option<String>| v.filter(|s| !s.trim().is_empty());
    let preset = match nonempty(row.preset) {
        Some(p) => Some(
            <PresetArg as clap::ValueEnum>::from_str(p.trim(), true)
                .map_err(|_| anyhow::anyhow!("preset `{p}` is not fast, default or paper"))?,
        ),
        None => None,
    };
    let seed = match row.seed {
        None | Some(serde_json::Value::Null) => None,
        Some(serde_json::Value::Number(n)) => Some(
            n.as_u64()
                .with_context(|| format!("seed {n} is not a whole number ≥ 0"))?,
        ),
        Some(serde_json::Value::String(s)) if s.trim().is_empty() => None,
        Some(serde_json::Value::String(s)) => Some(
            s.trim()
                .parse()
                .with_context(|| format!("seed `{s}` is not a whole number ≥ 0"))?,
        ),
        Some(v) => bail!("seed {v} is not a whole number ≥ 0"),
    };
    let photo_only = |what: &str| {
        if matches!(input, Input::Photo(_)) {
            Ok(())
        } else {
            Err(anyhow::anyhow!("{what} is for photo inputs only"))
        }
    };
    let mask = match nonempty(row.mask) {
        Some(m) => {
            photo_only("mask")?;
            Some(path(&m)?)
        }
        None => None,
    };
    let rect = match nonempty(row.rect) {
        Some(r) => {
            photo_only("rect")?;
            Some(
                r.parse::<Rect>()
                    .map_err(|e| anyhow::anyhow!("rect: {e}"))?,
            )
        }
        None => None,
    };
    let options = match row.options {
        None => Vec::new(),
        Some(Options::List(l)) => l,
        Some(Options::Text(t)) => t
            .split(|c: char| c == ';' || c.is_whitespace())
            .filter(|s| !s.is_empty())
            .map(str::to_string)
            .collect(),
    };
    if let Some(o) = options.iter().find(|o| !o.contains('=')) {
        bail!("option `{o}` is not NAME=VALUE");
    }
    Ok(Item {
        id,
        input,
        family: nonempty(row.family).map(|f| f.trim().to_string()),
        preset,
        seed,
        mask,
        rect,
        options,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn csv_and_jsonl_read_alike() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir(dir.path().join("views")).unwrap();
        let csv = write(
            dir.path(),
            "m.csv",
            "id,input,preset,options\n# a comment\ndog-1, dog.glb ,fast,stage1_iters=10;stage2_iters=5\ncat,views,,\nrex,rex.jpg,default,\n",
        );
        let jsonl = write(
            dir.path(),
            "m.jsonl",
            "{\"id\": \"dog-1\", \"input\": \"dog.glb\", \"preset\": \"fast\", \"options\": [\"stage1_iters=10\", \"stage2_iters=5\"]}\n\n{\"id\": \"cat\", \"input\": \"views\"}\n{\"id\": \"rex\", \"input\": \"rex.jpg\", \"preset\": \"default\", \"seed\": 3}\n",
        );
        for m in [csv, jsonl] {
            let items = read(&m).unwrap();
            assert_eq!(items.len(), 3);
            assert_eq!(items[0].id, "dog-1");
            assert_eq!(items[0].input, Input::Asset(dir.path().join("dog.glb")));
            assert!(matches!(items[0].preset, Some(PresetArg::Fast)));
            assert_eq!(items[0].options, ["stage1_iters=10", "stage2_iters=5"]);
            assert_eq!(items[1].input, Input::Views(dir.path().join("views")));
            assert!(items[1].preset.is_none() && items[1].options.is_empty());
            assert_eq!(items[2].input, Input::Photo(dir.path().join("rex.jpg")));
        }
    }

    #[test]
    fn bad_manifests_name_the_line_and_the_problem() {
        let dir = tempfile::tempdir().unwrap();
        for (text, want) in [
            (
                "id,input\na,x.glb\na,y.glb\n",
                "line 3: the id `a` is used twice",
            ),
            (
                "id,input\n../up,x.glb\n",
                "line 2: the id `../up` cannot name a folder",
            ),
            ("id,input,colour\na,x.glb,red\n", "unknown field `colour`"),
            (
                "id,input,preset\na,x.glb,slow\n",
                "preset `slow` is not fast",
            ),
            (
                "id,input,options\na,x.glb,lots\n",
                "option `lots` is not NAME=VALUE",
            ),
            (
                "id,input,mask\na,x.glb,m.png\n",
                "mask is for photo inputs only",
            ),
            ("id,input\n", "lists no items"),
        ] {
            let m = write(dir.path(), "m.csv", text);
            let e = format!("{:#}", read(&m).unwrap_err());
            assert!(e.contains(want), "{text:?}: {e}");
            assert!(e.contains("m.csv"), "{e}");
        }
        let m = write(dir.path(), "m.jsonl", "{\"id\": \"a\"}\n");
        let e = format!("{:#}", read(&m).unwrap_err());
        assert!(e.contains("line 1") && e.contains("input"), "{e}");
    }
}
