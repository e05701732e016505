//! `tether study rerun DIR --case ID [--trajectory FILE]`: rebuilds case ID from the dataset's
//! own `study.toml`, runs it again and compares the new row with the stored one column by column,
//! bit for bit (reals by their IEEE-754 bits, nulls as nulls). Optionally writes the case's time
//! history (Parquet or CSV by extension).

use super::dataset::{self, Cell};
use super::exec::{existing_study, run_case};
use super::frame::column_names;
use super::spec::Study;
use crate::InputError;
use anyhow::Result;
use std::path::Path;

/// Re-runs one case; an error (exit 1) when the row is not reproduced.
pub fn run(dir: &Path, case: u64, trajectory: Option<&Path>) -> Result<()> {
    let study = checked_study(dir, case, trajectory)?;
    let (names, stored) = stored_row(dir, &study, case)?;
    // The row exactly as the study computed it (same trajectory recording, which counts evaluations).
    let res = run_case(&study, case, false);
    let batch = dataset::cases_batch(&study, &[&res.row])?;
    let new_names = column_names(&batch);
    let new = dataset::batch_rows(&batch)
        .into_iter()
        .next()
        .unwrap_or_default();
    if new_names != names {
        anyhow::bail!(
            "case {case}: the stored columns differ from this engine's ({} vs {})",
            names.len(),
            new_names.len()
        );
    }
    let differ = print_columns(&names, &stored, &new)?;
    if let Some(p) = trajectory {
        let traj = match res.traj {
            Some(t) => Some(t),
            None => run_case(&study, case, true).traj,
        };
        write_trajectory(&study, case, traj, p)?;
    }
    if differ > 0 {
        anyhow::bail!(
            "case {case}: {differ} of {} columns differ from the stored row",
            names.len()
        );
    }
    crate::outln!(
        "case {case}: all {} columns reproduced bit for bit",
        names.len()
    );
    Ok(())
}

/// The study of `dir`, after checking the case id and the trajectory file's extension.
fn checked_study(dir: &Path, case: u64, trajectory: Option<&Path>) -> Result<Study> {
    let study = existing_study(dir)?.ok_or_else(|| {
        InputError(format!(
            "{}: no study.toml: not a study dataset",
            dir.display()
        ))
    })?;
    if case >= study.total() {
        return Err(InputError(format!(
            "--case {case}: expected a case id below {} (study `{}`)",
            study.total(),
            study.name()
        ))
        .into());
    }
    if let Some(p) = trajectory {
        if !matches!(
            p.extension().and_then(|e| e.to_str()),
            Some("parquet") | Some("csv")
        ) {
            return Err(InputError(format!(
                "--trajectory {}: expected a file ending in .parquet or .csv",
                p.display()
            ))
            .into());
        }
    }
    Ok(study)
}

/// The column names and the stored row of `case` from its part file.
fn stored_row(dir: &Path, study: &Study, case: u64) -> Result<(Vec<String>, Vec<Cell>)> {
    let part = case / study.cases_per_part();
    let path = dir.join("cases").join(dataset::part_name(part));
    if !path.exists() {
        return Err(InputError(format!(
            "case {case}: its part file {} is not on disk (finish the study with --resume)",
            path.display()
        ))
        .into());
    }
    let mut stored = None;
    let mut names = Vec::new();
    for b in dataset::read_file(&path, None)? {
        names = column_names(&b);
        if let Some(r) = dataset::batch_rows(&b)
            .into_iter()
            .find(|r| r.first() == Some(&Cell::U(case)))
        {
            stored = Some(r);
        }
    }
    let stored =
        stored.ok_or_else(|| anyhow::anyhow!("case {case}: not found in {}", path.display()))?;
    Ok((names, stored))
}

/// Prints the stored and rerun values column by column; returns how many differ.
fn print_columns(names: &[String], stored: &[Cell], new: &[Cell]) -> Result<usize> {
    let mut differ = 0;
    crate::outln!("{:<34} {:<26} {:<26} same", "column", "stored", "rerun");
    for ((n, a), b) in names.iter().zip(stored).zip(new) {
        let same = a == b;
        differ += usize::from(!same);
        let clip = |s: String| {
            if s.len() > 26 {
                format!(
                    "{}…",
                    &s[..s.char_indices().nth(24).map_or(s.len(), |c| c.0)]
                )
            } else {
                s
            }
        };
        crate::outln!(
            "{n:<34} {:<26} {:<26} {}",
            clip(a.to_string()),
            clip(b.to_string()),
            if same { "yes" } else { "NO" }
        );
    }
    Ok(differ)
}

/// Writes the case's time history to `p` (Parquet or CSV), with the part's provenance.
fn write_trajectory(
    study: &Study,
    case: u64,
    traj: Option<tether_core::Trajectory>,
    p: &Path,
) -> Result<()> {
    match traj {
        Some(t) => {
            let part = case / study.cases_per_part();
            let meta = dataset::provenance(study, part)
                .into_iter()
                .chain([("tether.case_id".to_string(), case.to_string())])
                .collect::<Vec<_>>();
            crate::traj_io::write_file(p, &t, &meta)?;
            crate::outln!(
                "trajectory of case {case}: {} rows in {}",
                t.len(),
                p.display()
            );
        }
        None => crate::outln!("case {case} did not start: no trajectory"),
    }
    Ok(())
}
