//! Where a loaded dataset came from: the `tether.*` metadata of its part files, the spec as
//! run and the manifests, collected into one [`Provenance`] record that `summarize --json`,
//! `compare` and the report print. Fields where parts disagree list every distinct value.

use super::manifest::Manifest;
use super::spec::Study;
use crate::InputError;
use anyhow::{Context, Result};
use serde::Serialize;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Where a run came from: one value per field, or every distinct value when parts disagree.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Provenance {
    /// Dataset directory.
    pub dataset: String,
    /// Study name.
    pub study: String,
    /// Engine name and version (`tether 0.1.0`); several when parts were written by different builds.
    pub engine: Vec<String>,
    /// Git revision(s) of the build(s) that wrote the parts.
    pub git_revision: Vec<String>,
    /// SHA-256 of the canonical spec.
    pub spec_sha256: String,
    /// Study seed.
    pub seed: String,
    /// Design name.
    pub design: String,
    /// Cases the spec defines.
    pub cases_total: Option<u64>,
    /// Case rows on disk.
    pub cases_on_disk: u64,
    /// Manifest status (`complete`, `interrupted`, …; several for shards).
    pub status: Vec<String>,
    /// First start time of the run (UTC).
    pub started_utc: Option<String>,
    /// Last finish time of the run (UTC).
    pub finished_utc: Option<String>,
}

/// Distinct values of the `tether.*` footer keys over several part files.
pub type PartMetadata = BTreeMap<String, BTreeSet<String>>;

/// Adds the `tether.*` key-value metadata of the part file at `path` to `meta` (the spec text
/// and the per-part keys left out: they are not provenance).
pub fn add_part_metadata(path: &Path, meta: &mut PartMetadata) -> Result<()> {
    for (k, v) in super::integrity::footer(path)? {
        let per_part = matches!(
            k.as_str(),
            "tether.study_toml" | "tether.part" | "tether.case_ids"
        );
        if k.starts_with("tether.") && !per_part {
            meta.entry(k).or_default().insert(v);
        }
    }
    Ok(())
}

/// The manifests of a dataset directory (`manifest*.json`; none while a first run is going on).
fn manifests(dir: &Path) -> Result<Vec<Manifest>> {
    let mut out = Vec::new();
    let Ok(rd) = std::fs::read_dir(dir) else {
        return Ok(out);
    };
    let mut paths: Vec<PathBuf> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .map(|n| n.to_string_lossy())
                .is_some_and(|n| n.starts_with("manifest") && n.ends_with(".json"))
        })
        .collect();
    paths.sort();
    for p in paths {
        let text =
            std::fs::read_to_string(&p).with_context(|| format!("{}: cannot read", p.display()))?;
        let m: Manifest = serde_json::from_str(&text)
            .map_err(|e| InputError(format!("{}: not a tether manifest: {e}", p.display())))?;
        out.push(m);
    }
    Ok(out)
}

/// The provenance of the dataset in `dir` from its parts' metadata, its spec and manifests.
pub fn provenance(
    dir: &Path,
    meta: &PartMetadata,
    study: Option<&Study>,
    rows: usize,
) -> Result<Provenance> {
    let all = |k: &str| -> Vec<String> {
        meta.get(k)
            .map(|s| s.iter().cloned().collect())
            .unwrap_or_default()
    };
    let one = |k: &str| all(k).join(" | ");
    let ms = manifests(dir)?;
    Ok(Provenance {
        dataset: dir.display().to_string(),
        study: one("tether.study"),
        engine: all("tether.engine"),
        git_revision: all("tether.git_revision"),
        spec_sha256: one("tether.spec_sha256"),
        seed: one("tether.seed"),
        design: one("tether.design"),
        cases_total: study.map(|s| s.total()),
        cases_on_disk: rows as u64,
        status: ms
            .iter()
            .map(|m| m.status.clone())
            .collect::<BTreeSet<_>>()
            .into_iter()
            .collect(),
        started_utc: ms
            .iter()
            .flat_map(|m| m.runs.iter().map(|r| r.started_utc.clone()))
            .min(),
        finished_utc: ms
            .iter()
            .flat_map(|m| m.runs.iter().map(|r| r.finished_utc.clone()))
            .max(),
    })
}
