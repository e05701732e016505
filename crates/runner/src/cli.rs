//! Command-line interface: `tether simulate`, `tether config`, `tether presets`,
//! `tether study …`, `tether paper` and `tether docs`.

use crate::{config, docs, paper, report, study, traj_io, InputError};
use anyhow::{Context, Result};
use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;
use std::time::Instant;
use tether_core::{RunOptions, PRESETS};

/// Monte Carlo engine for Shuttle-based tethered-satellite retrieval (Banerjee & Kane, AIAA 82-1421).
#[derive(Debug, Parser)]
#[command(name = "tether", version, about, long_about = None)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run one retrieval and print its summary.
    #[command(after_long_help = tether_core::outcomes_help())]
    Simulate(SimulateArgs),
    /// Print the full resolved parameter file as commented TOML (or the parameter table as
    /// Markdown).
    Config(ConfigArgs),
    /// List the named presets.
    Presets,
    /// Regenerate the paper's figures and tables (results/paper/).
    Paper(paper::PaperArgs),
    /// Re-run the generated blocks of the Markdown docs: `--check` or `--write`.
    Docs(docs::DocsArgs),
    /// Monte Carlo and sweep studies.
    Study {
        /// Study subcommand.
        #[command(subcommand)]
        cmd: study::StudyCmd,
    },
}

/// Where parameters come from.
#[derive(Debug, Args, Clone, Default)]
pub struct ParamArgs {
    /// Start from a named preset (see `tether presets`); default paper-thrust.
    #[arg(long, value_name = "NAME", conflicts_with = "config")]
    pub preset: Option<String>,
    /// Start from a parameter file (TOML, full or partial; may name `preset = "..."`).
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    /// Override one parameter, e.g. `--set tether.modes=4` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
}

/// `tether config` arguments.
#[derive(Debug, Args)]
pub struct ConfigArgs {
    /// Parameters.
    #[command(flatten)]
    pub params: ParamArgs,
    /// Print the parameter table as Markdown (docs/parameters.md: key, unit, valid values,
    /// value, meaning, source) instead of TOML.
    #[arg(long)]
    pub markdown: bool,
}

/// `tether simulate` arguments.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Parameters.
    #[command(flatten)]
    pub params: ParamArgs,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
    /// Write the time history to FILE.parquet or FILE.csv.
    #[arg(long, value_name = "FILE")]
    pub trajectory: Option<PathBuf>,
    /// Trajectory sample interval [s] (events are always recorded).
    #[arg(
        long,
        value_name = "SECONDS",
        default_value_t = 60.0,
        allow_negative_numbers = true
    )]
    pub sample_interval: f64,
    /// Wall-clock limit of the run [s]; a run still going then ends as `timeout` (the step
    /// budget is `solver.max_steps`).
    #[arg(
        long,
        value_name = "SECONDS",
        default_value_t = tether_core::DEFAULT_WALL_LIMIT_S,
        allow_negative_numbers = true
    )]
    pub wall_limit: f64,
}

/// Parses the command line and runs it.
pub fn run() -> Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Simulate(a) => simulate(a),
        Command::Config(a) => print_config(&a),
        Command::Presets => {
            let text: String = PRESETS
                .iter()
                .map(|p| format!("{:<20} {}\n", p.name, p.description))
                .collect();
            emit(&text)
        }
        Command::Study { cmd } => study::run(cmd),
        Command::Paper(a) => paper::run(a),
        Command::Docs(a) => docs::run(a),
    }
}

fn print_config(a: &ConfigArgs) -> Result<()> {
    let ParamArgs {
        preset,
        config: file,
        sets,
    } = &a.params;
    let p = config::resolve(preset.as_deref(), file.as_deref(), sets)?;
    let source = match (preset, file) {
        (Some(name), _) => format!("preset {name}"),
        (None, Some(f)) => format!("file {}", f.display()),
        (None, None) => "preset paper-thrust".to_string(),
    };
    let source = if sets.is_empty() {
        source
    } else {
        format!("{source} with --set")
    };
    if a.markdown {
        return emit(&config::to_markdown(&p, &source));
    }
    let header = format!(
        "tether {} parameter file ({source})",
        env!("CARGO_PKG_VERSION")
    );
    emit(&config::to_commented_toml(&p, &header))
}

fn simulate(a: SimulateArgs) -> Result<()> {
    let p = config::resolve(
        a.params.preset.as_deref(),
        a.params.config.as_deref(),
        &a.params.sets,
    )?;
    if !(a.sample_interval.is_finite() && a.sample_interval > 0.0) {
        return Err(InputError(format!(
            "--sample-interval {}: expected a positive number of seconds",
            a.sample_interval
        ))
        .into());
    }
    if let Some(path) = &a.trajectory {
        crate::atomic::check_destination("--trajectory", path, &["parquet", "csv"])?;
    }
    if !(a.wall_limit.is_finite() && a.wall_limit > 0.0) {
        return Err(InputError(format!(
            "--wall-limit {}: expected a positive number of seconds",
            a.wall_limit
        ))
        .into());
    }
    if a.trajectory.is_some() {
        tether_core::check_trajectory_size(p.events.time_limit_s, a.sample_interval)
            .map_err(|e| InputError(format!("--sample-interval: {e}")))?;
    }
    let opts = RunOptions {
        sample_interval_s: a.trajectory.as_ref().map(|_| a.sample_interval),
        wall_limit_s: Some(a.wall_limit),
        cancel: None,
    };
    let start = Instant::now();
    let (summary, traj) = tether_core::simulate(&p, &opts).context("cannot start the run")?;
    let wall = start.elapsed().as_secs_f64();
    if let (Some(path), Some(traj)) = (&a.trajectory, &traj) {
        let meta = vec![
            (
                "engine".to_string(),
                format!("tether {}", env!("CARGO_PKG_VERSION")),
            ),
            (
                "params_toml".to_string(),
                config::to_commented_toml(&p, "parameters of this run"),
            ),
        ];
        traj_io::write_file(path, traj, &meta)?;
    }
    if a.json {
        let mut v = serde_json::to_value(&summary)?;
        if let Some(o) = v.as_object_mut() {
            o.insert("wall_time_s".into(), serde_json::json!(wall));
        }
        emit(&format!("{}\n", serde_json::to_string_pretty(&v)?))
    } else {
        let mut text = report::summary_table(&summary);
        text.push_str(&format!("{:<20} {:.3} ms\n", "wall time", wall * 1e3));
        if let Some(path) = &a.trajectory {
            text.push_str(&format!("{:<20} {}\n", "trajectory", path.display()));
        }
        emit(&text)
    }
}

/// Writes to stdout; a closed pipe (`tether … | head`) ends the program quietly.
pub fn emit(text: &str) -> Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|_| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => std::process::exit(0),
        Err(e) => Err(e).context("cannot write to stdout"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn cli_debug_assert() {
        Cli::command().debug_assert();
    }
}
