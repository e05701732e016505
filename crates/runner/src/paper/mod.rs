//! `tether paper`: reproduces Banerjee & Kane, *Tethered Satellite Retrieval with Thruster
//! Augmented Control* (AIAA 82-1421) from the model. It runs the paper's three cases (presets
//! `paper-thrust`, `paper-tension-only`, `paper-fast`) and the stationkeeping check, draws PNG
//! figures analogous to the paper's Figs. 1–9 (thrust-augmented solid, tension-only dashed),
//! and writes `README.md` with the paper's headline numbers beside ours (relative errors and the
//! project's tolerances), the parameter set with its plausible ranges, and a one-at-a-time
//! sensitivity table (each unknown parameter at both ends of its range). Everything is
//! deterministic: the same binary writes the same bytes; there are no timestamps. `--check`
//! regenerates into a temporary folder and compares with the committed files.
//!
//! Fonts: plotters draws text with `ab_glyph` from a DejaVu Sans subset embedded in the binary
//! (`assets/DejaVuSans-subset.ttf`, Bitstream Vera licence in `assets/DejaVuSans-LICENSE.txt`),
//! so no system font or fontconfig is needed.

mod cases;
mod figures;
mod format;
mod readme;
mod unknowns;
mod values;

use crate::atomic::write_atomic;
use anyhow::{anyhow, bail, Context, Result};
use cases::{headline, run_traj, Cases, Headline};
use plotters::style::FontStyle;
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use tether_core::{Params, Summary, Trajectory};
use unknowns::{CHOICES, UNKNOWNS};

/// The embedded font (DejaVu Sans, subset to Latin-1, Greek and a few symbols).
pub(crate) static FONT: &[u8] = include_bytes!("../../assets/DejaVuSans-subset.ttf");
/// Font family name registered with plotters.
pub(crate) const FAMILY: &str = "sans-serif";

/// `tether paper` arguments.
#[derive(Debug, clap::Args)]
pub struct PaperArgs {
    /// Folder for the figures and README.md.
    #[arg(long, value_name = "DIR", default_value = "results/paper")]
    pub out: PathBuf,
    /// Regenerate into a temporary folder and compare with the files in --out instead of
    /// writing; fails listing every file that differs.
    #[arg(long)]
    pub check: bool,
}

/// Trajectory sample interval of the figure runs [s].
const SAMPLE_S: f64 = 30.0;

/// Runs `tether paper`.
pub fn run(args: PaperArgs) -> Result<()> {
    plotters::style::register_font(FAMILY, FontStyle::Normal, FONT)
        .map_err(|_| anyhow!("the embedded font cannot be parsed"))?;
    if args.check {
        let tmp = std::env::temp_dir().join(format!("tether-paper-check-{}", std::process::id()));
        let result = generate(&tmp).and_then(|files| compare(&tmp, &args.out, &files));
        let _ = std::fs::remove_dir_all(&tmp);
        let n = result?;
        crate::outln!(
            "{}: all {n} files match a fresh regeneration",
            args.out.display()
        );
        Ok(())
    } else {
        let files = generate(&args.out)?;
        for f in &files {
            crate::outln!("wrote {}", args.out.join(f).display());
        }
        Ok(())
    }
}

/// Compares every generated file in `fresh` with the one in `committed`.
fn compare(fresh: &Path, committed: &Path, files: &[String]) -> Result<usize> {
    let mut bad = Vec::new();
    for f in files {
        let a = std::fs::read(fresh.join(f)).with_context(|| format!("reading fresh {f}"))?;
        match std::fs::read(committed.join(f)) {
            Ok(b) if a == b => {}
            Ok(_) => bad.push(format!("{f} differs")),
            Err(e) => bad.push(format!("{f}: {e}")),
        }
    }
    if !bad.is_empty() {
        bail!(
            "{} does not match a fresh `tether paper` ({}); regenerate with `tether paper --out {}`",
            committed.display(),
            bad.join(", "),
            committed.display()
        );
    }
    Ok(files.len())
}

/// Runs everything and writes the figures and README.md into `out`; returns the file names.
fn generate(out: &Path) -> Result<Vec<String>> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let runs: Vec<(Summary, Trajectory)> = [
        Params::paper_thrust,
        Params::paper_tension_only,
        Params::paper_fast,
        Params::stationkeeping,
    ]
    .par_iter()
    .map(|build| run_traj(&build(), SAMPLE_S))
    .collect::<Result<_>>()?;
    let cases = Cases {
        thrust: &runs[0],
        tension: &runs[1],
        fast: &runs[2],
        sk: &runs[3],
    };
    let mut files = figures::figures(out, &cases)?;

    let nominal = headline(&|_| {})?;
    let sens: Vec<(usize, f64, Headline)> = UNKNOWNS
        .iter()
        .enumerate()
        .flat_map(|(i, u)| [(i, u.lo), (i, u.hi)])
        .collect::<Vec<_>>()
        .into_par_iter()
        .map(|(i, v)| {
            let u = &UNKNOWNS[i];
            headline(&|p: &mut Params| (u.set)(p, v)).map(|h| (i, v, h))
        })
        .collect::<Result<_>>()?;
    let choices: Vec<Headline> = CHOICES
        .par_iter()
        .map(|c| headline(&c.apply))
        .collect::<Result<_>>()?;
    let readme = readme::readme(&cases, &nominal, &sens, &choices);
    write_atomic(&out.join("README.md"), readme.as_bytes())?;
    files.push("README.md".into());
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::format::fmt_thousands;
    use super::*;

    #[test]
    fn thousands_separator() {
        assert_eq!(fmt_thousands(35_300.0), "35,300");
        assert_eq!(fmt_thousands(999.4), "999");
        assert_eq!(fmt_thousands(-1_234_567.0), "-1,234,567");
        assert_eq!(fmt_thousands(f64::NAN), "-");
    }

    #[test]
    fn unknown_ranges_bracket_the_nominal_set() {
        // docs/model.md §6: every nominal value lies inside its plausible range.
        let p = Params::paper_thrust();
        for u in UNKNOWNS {
            let v = (u.get)(&p);
            assert!(
                u.lo <= v * (1.0 + 1e-12) && v <= u.hi * (1.0 + 1e-12),
                "{}: {v} outside [{}, {}]",
                u.key,
                u.lo,
                u.hi
            );
            let mut q = p.clone();
            (u.set)(&mut q, v);
            assert!(
                ((u.get)(&q) / v - 1.0).abs() < 1e-12 || v == 0.0,
                "{}",
                u.key
            );
        }
    }

    #[test]
    fn embedded_font_registers() {
        assert!(plotters::style::register_font(FAMILY, FontStyle::Normal, FONT).is_ok());
    }
}
