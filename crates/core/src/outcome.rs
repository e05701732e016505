//! The one taxonomy of how a retrieval ends: every [`Outcome`], what ends it and which summary
//! columns are then null. `tether simulate --help`, the study summary and docs/model.md §8 all
//! render [`OUTCOMES`]; nothing else lists the outcomes.

use serde::{Deserialize, Serialize};

/// How a retrieval ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Deployed length reached `events.completion_length_m`.
    Completed,
    /// Tension fell to zero (with `events.stop_at_slack`).
    Slack,
    /// |α| or |β| passed `events.wrapup_limit_rad`.
    Wrapup,
    /// The whole tether was deployed with `events.at_tether_end = "stop"`.
    TetherEnd,
    /// The satellite's altitude fell below `events.min_satellite_altitude_m`.
    AltitudeFloor,
    /// The tension at either end exceeded `tether.breaking_load_n`.
    TetherBroken,
    /// `events.time_limit_s` reached first, or the run's budget (`solver.max_steps` steps or
    /// the wall-clock limit) ran out; the error text says which budget.
    Timeout,
    /// Numerical failure (non-finite state, step size underflow), a cancelled run, or a study
    /// case that could not start.
    Failed,
}

/// One row of the taxonomy.
#[derive(Debug, Clone, Copy)]
pub struct OutcomeDoc {
    /// The outcome.
    pub outcome: Outcome,
    /// What ends the run with it.
    pub ends: &'static str,
    /// Which result columns are null in its rows.
    pub null_columns: &'static str,
}

/// Columns null for every outcome but `completed`.
const NULL_UNLESS_COMPLETED: &str = "retrieval_time_s";

/// Every outcome, in the order they are reported.
pub const OUTCOMES: &[OutcomeDoc] = &[
    OutcomeDoc {
        outcome: Outcome::Completed,
        ends: "the deployed length reached events.completion_length_m",
        null_columns: "none (for every outcome slack_*, first_* and axial_on_length_m are null \
                       when their event did not happen)",
    },
    OutcomeDoc {
        outcome: Outcome::Slack,
        ends: "the control tension fell to 0 N (events.stop_at_slack = true)",
        null_columns: NULL_UNLESS_COMPLETED,
    },
    OutcomeDoc {
        outcome: Outcome::Wrapup,
        ends: "the magnitude of alpha or beta passed events.wrapup_limit_rad",
        null_columns: NULL_UNLESS_COMPLETED,
    },
    OutcomeDoc {
        outcome: Outcome::TetherEnd,
        ends: "the whole tether was deployed with events.at_tether_end = \"stop\"",
        null_columns: NULL_UNLESS_COMPLETED,
    },
    OutcomeDoc {
        outcome: Outcome::AltitudeFloor,
        ends: "the satellite's altitude fell below events.min_satellite_altitude_m",
        null_columns: NULL_UNLESS_COMPLETED,
    },
    OutcomeDoc {
        outcome: Outcome::TetherBroken,
        ends: "the tension at the drum exit or the satellite exceeded tether.breaking_load_n",
        null_columns: NULL_UNLESS_COMPLETED,
    },
    OutcomeDoc {
        outcome: Outcome::Timeout,
        ends: "events.time_limit_s was reached first, or the run's budget ran out \
               (solver.max_steps steps or the wall-clock limit; the error says which)",
        null_columns: NULL_UNLESS_COMPLETED,
    },
    OutcomeDoc {
        outcome: Outcome::Failed,
        ends: "a numerical failure (non-finite state, step-size underflow) or a cancelled \
               run; in a study also a case whose parameters are invalid",
        null_columns: "retrieval_time_s; a case that could not start has every result column \
                       null but outcome and error",
    },
];

impl Outcome {
    /// Every outcome, in report order.
    pub const ALL: [Outcome; 8] = [
        Outcome::Completed,
        Outcome::Slack,
        Outcome::Wrapup,
        Outcome::TetherEnd,
        Outcome::AltitudeFloor,
        Outcome::TetherBroken,
        Outcome::Timeout,
        Outcome::Failed,
    ];

    /// Lower-case name as used in outputs (the serde name).
    pub fn as_str(self) -> &'static str {
        match self {
            Outcome::Completed => "completed",
            Outcome::Slack => "slack",
            Outcome::Wrapup => "wrapup",
            Outcome::TetherEnd => "tether_end",
            Outcome::AltitudeFloor => "altitude_floor",
            Outcome::TetherBroken => "tether_broken",
            Outcome::Timeout => "timeout",
            Outcome::Failed => "failed",
        }
    }

    /// The taxonomy row of this outcome.
    pub fn doc(self) -> &'static OutcomeDoc {
        OUTCOMES
            .iter()
            .find(|d| d.outcome == self)
            .unwrap_or(&OUTCOMES[OUTCOMES.len() - 1])
    }
}

/// The taxonomy as plain text, one outcome a paragraph (for `--help`).
pub fn outcomes_help() -> String {
    let mut s = String::from("Outcomes (column `outcome`):\n");
    for d in OUTCOMES {
        s.push_str(&format!(
            "  {:<15} {}; null: {}\n",
            d.outcome.as_str(),
            d.ends,
            d.null_columns
        ));
    }
    s
}

/// The taxonomy as a Markdown table (docs/model.md §8 is checked against it).
pub fn outcomes_markdown() -> String {
    let mut s =
        String::from("| outcome | what ends the run | null result columns |\n|---|---|---|\n");
    for d in OUTCOMES {
        s.push_str(&format!(
            "| `{}` | {} | {} |\n",
            d.outcome.as_str(),
            d.ends,
            d.null_columns
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_outcome_has_one_doc_row_in_order() {
        assert_eq!(OUTCOMES.len(), Outcome::ALL.len());
        for (d, o) in OUTCOMES.iter().zip(Outcome::ALL) {
            assert_eq!(d.outcome, o);
            assert_eq!(o.doc().outcome, o);
            assert!(outcomes_help().contains(o.as_str()));
        }
    }

    #[test]
    fn docs_carry_the_taxonomy() {
        let docs = include_str!("../../../docs/model.md");
        let table = outcomes_markdown();
        assert!(
            docs.contains(&table),
            "docs/model.md section 8 must hold this table:\n{table}"
        );
    }
}
