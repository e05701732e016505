//! The three fuzz targets and the properties an accepted input must keep. A target never
//! returns an error to the fuzzer for bad input — rejection is the expected outcome; what it
//! reports is a panic (caught) or a broken property, as [`Verdict::Broken`].

use crate::RUN_WALL_LIMIT_S;
use bytes::Bytes;
use std::panic::{catch_unwind, AssertUnwindSafe};
use tether_core::{Params, RunOptions};
use tether_runner::config;
use tether_runner::study::dataset::{batch_rows, read_bytes};
use tether_runner::study::spec::Study;

/// What is fuzzed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Target {
    /// Study specs (`tether study check` / `run`).
    Spec,
    /// Parameter files (`tether config` / `simulate --config`).
    Params,
    /// Part files (the dataset reader).
    Parquet,
}

impl Target {
    /// Every target.
    pub const ALL: [Target; 3] = [Target::Spec, Target::Params, Target::Parquet];

    /// Name on the command line and of its corpus folder.
    pub fn name(self) -> &'static str {
        match self {
            Target::Spec => "spec",
            Target::Params => "params",
            Target::Parquet => "parquet",
        }
    }

    /// Target by name.
    pub fn by_name(name: &str) -> Option<Target> {
        Target::ALL.into_iter().find(|t| t.name() == name)
    }

    /// File extension of its inputs.
    pub fn extension(self) -> &'static str {
        match self {
            Target::Parquet => "parquet",
            _ => "toml",
        }
    }

    /// Mixed into the campaign seed so that targets draw different streams.
    pub fn salt(self) -> u64 {
        match self {
            Target::Spec => 0x5bec,
            Target::Params => 0x9a4a,
            Target::Parquet => 0x9a2e,
        }
    }
}

/// The result of one execution.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    /// Accepted by validation, every property held.
    Accepted {
        /// The input was also simulated.
        simulated: bool,
    },
    /// Refused with an error (the expected way for bad input to end).
    Rejected,
    /// A panic or a broken property.
    Broken(String),
}

/// Runs one input through a target; `simulate` also runs a case of an accepted input.
pub fn run_one(target: Target, input: &[u8], simulate: bool) -> Verdict {
    let outcome = crate::in_target(|| {
        catch_unwind(AssertUnwindSafe(|| match target {
            Target::Spec => spec(input, simulate),
            Target::Params => params(input, simulate),
            Target::Parquet => parquet(input),
        }))
    });
    outcome.unwrap_or_else(|payload| {
        let msg = payload
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_else(|| "(no message)".into());
        Verdict::Broken(format!("panic: {msg}"))
    })
}

fn spec(input: &[u8], simulate: bool) -> Verdict {
    let Ok(text) = std::str::from_utf8(input) else {
        return Verdict::Rejected;
    };
    let Ok(study) = Study::from_text(text, "fuzz.toml", None, "fuzz") else {
        return Verdict::Rejected;
    };
    if let Err(broken) = spec_properties(&study) {
        return Verdict::Broken(broken);
    }
    let simulated = simulate && study.total() > 0;
    if simulated {
        if let Ok(p) = &study.case(0).params {
            run_bounded(p);
        }
    }
    Verdict::Accepted { simulated }
}

/// What `run`, `--resume`, `rerun` and the readers rely on in an accepted spec.
fn spec_properties(study: &Study) -> Result<(), String> {
    let again = Study::from_text(&study.study_toml(), "study.toml", None, "fuzz")
        .map_err(|e| format!("study.toml of an accepted spec does not validate: {e:#}"))?;
    if again.hash() != study.hash() {
        return Err("study.toml of an accepted spec has another spec hash".into());
    }
    let mut columns: Vec<&str> = study.inputs().iter().map(|c| c.column.as_str()).collect();
    columns.sort_unstable();
    if let Some(w) = columns.windows(2).find(|w| w[0] == w[1]) {
        return Err(format!("two input columns named `{}`", w[0]));
    }
    let total = study.total();
    if total == 0 {
        return Err("an accepted spec has no case".into());
    }
    for id in [0, total / 2, total - 1] {
        let c = study.case(id);
        if c.values.len() != study.inputs().len() {
            return Err(format!("case {id} has {} input values", c.values.len()));
        }
    }
    Ok(())
}

fn params(input: &[u8], simulate: bool) -> Verdict {
    let Ok(text) = std::str::from_utf8(input) else {
        return Verdict::Rejected;
    };
    let Ok(p) =
        config::parse_param_text(text, "fuzz.toml").and_then(|t| config::finish(t, "fuzz.toml"))
    else {
        return Verdict::Rejected;
    };
    let printed = config::to_commented_toml(&p, "round trip");
    let again =
        config::parse_param_text(&printed, "printed").and_then(|t| config::finish(t, "printed"));
    match again {
        Ok(q) if q == p => {}
        Ok(_) => return Verdict::Broken("`tether config` output reads back different".into()),
        Err(e) => {
            return Verdict::Broken(format!("`tether config` output does not read back: {e}"))
        }
    }
    let _model = tether_core::Model::new(&p);
    if simulate {
        run_bounded(&p);
    }
    Verdict::Accepted {
        simulated: simulate,
    }
}

/// Simulates under the fuzzer's wall-clock budget; any outcome is fine, a panic is not.
fn run_bounded(p: &Params) {
    let opts = RunOptions {
        sample_interval_s: None,
        wall_limit_s: Some(RUN_WALL_LIMIT_S),
        cancel: None,
    };
    let _ = tether_core::simulate(p, &opts);
}

/// The runner's reader ([`read_bytes`], the guarded decode behind every dataset read) on a
/// mutated part file: an error is fine, a panic is not.
fn parquet(input: &[u8]) -> Verdict {
    match read_bytes(Bytes::copy_from_slice(input), "fuzz.parquet") {
        Ok(batches) => {
            for b in &batches {
                let _ = batch_rows(b);
            }
            Verdict::Accepted { simulated: false }
        }
        Err(_) => Verdict::Rejected,
    }
}
