//! A run's time history: the row kinds, the one table of trajectory columns (name with its
//! unit suffix, and how the value is computed from the time, the physical state and the
//! model's outputs) and the column store [`Trajectory`].

use crate::model::Outputs;
use crate::state::StateLayout;
use serde::{Deserialize, Serialize};

/// Why a trajectory row was recorded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RowKind {
    /// Regular sample.
    Sample,
    /// Start of the run.
    Start,
    /// In-plane thruster latched on.
    InplaneOn,
    /// Out-of-plane thruster latched on.
    OutofplaneOn,
    /// Tether-aligned thruster latched on.
    AxialOn,
    /// The whole tether deployed: the drum brake stopped the reel (or the run ends there).
    TetherEnd,
    /// The drum brake released (the torque law commands reel-in).
    BrakeRelease,
    /// End of the run (its outcome is in the summary).
    End,
}

impl RowKind {
    /// Lower-case name.
    pub fn as_str(self) -> &'static str {
        match self {
            RowKind::Sample => "sample",
            RowKind::Start => "start",
            RowKind::InplaneOn => "inplane_on",
            RowKind::OutofplaneOn => "outofplane_on",
            RowKind::AxialOn => "axial_on",
            RowKind::TetherEnd => "tether_end",
            RowKind::BrakeRelease => "brake_release",
            RowKind::End => "end",
        }
    }
}

/// What a trajectory column is computed from: the time, the physical state and the outputs.
struct TrajectoryRow<'a> {
    t: f64,
    sl: StateLayout,
    y: &'a [f64],
    out: &'a Outputs,
}

/// One trajectory column: its name (unit in the suffix) and its value at a row.
struct TrajectoryColumn {
    name: &'static str,
    value: fn(&TrajectoryRow) -> f64,
}

/// The trajectory's columns before the modal coordinates `q1_m`…`qν_m`, in file order: names
/// and values from one table, so they cannot be matched wrongly by position.
const TRAJECTORY_COLUMNS: &[TrajectoryColumn] = &[
    TrajectoryColumn {
        name: "t_s",
        value: |r| r.t,
    },
    TrajectoryColumn {
        name: "length_m",
        value: |r| r.y[r.sl.length()],
    },
    TrajectoryColumn {
        name: "length_rate_m_per_s",
        value: |r| r.y[r.sl.reel_rate()],
    },
    TrajectoryColumn {
        name: "alpha_rad",
        value: |r| r.y[r.sl.alpha()],
    },
    TrajectoryColumn {
        name: "beta_rad",
        value: |r| r.y[r.sl.beta()],
    },
    TrajectoryColumn {
        name: "alpha_rate_rad_per_s",
        value: |r| r.y[r.sl.alpha_rate()],
    },
    TrajectoryColumn {
        name: "beta_rate_rad_per_s",
        value: |r| r.y[r.sl.beta_rate()],
    },
    TrajectoryColumn {
        name: "tension_exit_n",
        value: |r| r.out.tension_exit_n,
    },
    TrajectoryColumn {
        name: "tension_sat_n",
        value: |r| r.out.tension_sat_n,
    },
    TrajectoryColumn {
        name: "tension_exit_modal_n",
        value: |r| r.out.tension_exit_modal_n,
    },
    TrajectoryColumn {
        name: "tension_sat_modal_n",
        value: |r| r.out.tension_sat_modal_n,
    },
    TrajectoryColumn {
        name: "thrust_inplane_n",
        value: |r| r.out.thrust_inplane_n,
    },
    TrajectoryColumn {
        name: "thrust_outofplane_n",
        value: |r| r.out.thrust_outofplane_n,
    },
    TrajectoryColumn {
        name: "thrust_axial_n",
        value: |r| r.out.thrust_axial_n,
    },
    TrajectoryColumn {
        name: "commanded_length_m",
        value: |r| r.out.commanded_length_m,
    },
    TrajectoryColumn {
        name: "drum_force_n",
        value: |r| r.out.drum_force_n,
    },
    TrajectoryColumn {
        name: "distance_m",
        value: |r| r.out.distance_m,
    },
    TrajectoryColumn {
        name: "satellite_altitude_m",
        value: |r| r.out.satellite_altitude_m,
    },
    TrajectoryColumn {
        name: "brake_force_n",
        value: |r| r.out.brake_force_n,
    },
    TrajectoryColumn {
        name: "impulse_total_n_s",
        value: |r| {
            r.y[r.sl.impulse_inplane()] + r.y[r.sl.impulse_outofplane()] + r.y[r.sl.impulse_axial()]
        },
    },
];

/// A time history: columns of equal length. Units in the column names.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trajectory {
    /// Number of modes (columns `q1_m`…).
    pub nu: usize,
    /// Row kind.
    pub kind: Vec<RowKind>,
    /// Column names in order, then the values row-major by column: `columns[c][row]`.
    pub names: Vec<String>,
    /// Column data.
    pub columns: Vec<Vec<f64>>,
}

impl Trajectory {
    pub(super) fn new(nu: usize) -> Self {
        let mut names: Vec<String> = TRAJECTORY_COLUMNS
            .iter()
            .map(|c| c.name.to_string())
            .collect();
        for i in 0..nu {
            names.push(format!("q{}_m", i + 1));
        }
        let columns = vec![Vec::new(); names.len()];
        Trajectory {
            nu,
            kind: Vec::new(),
            names,
            columns,
        }
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.kind.len()
    }

    /// True when there are no rows.
    pub fn is_empty(&self) -> bool {
        self.kind.is_empty()
    }

    /// Column by name.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| self.columns[i].as_slice())
    }

    /// Appends a row at time `t` [s] from the physical state `y` and the outputs there.
    pub(super) fn push(&mut self, kind: RowKind, t: f64, y: &[f64], o: &Outputs) {
        let sl = StateLayout::new(self.nu);
        let row = TrajectoryRow { t, sl, y, out: o };
        for (col, c) in self.columns.iter_mut().zip(TRAJECTORY_COLUMNS) {
            col.push((c.value)(&row));
        }
        let first_mode = TRAJECTORY_COLUMNS.len();
        for (i, col) in self.columns[first_mode..].iter_mut().enumerate() {
            col.push(y[sl.modal(i)]);
        }
        self.kind.push(kind);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Params;
    use crate::simulate::{simulate, RunOptions};

    /// The trajectory's names come from the column table, are unique, carry an SI unit suffix,
    /// and each column's values follow its name: a run's `length_m` column ends at the
    /// summary's final length and `t_s` at its end time.
    #[test]
    fn trajectory_columns_are_named_from_one_table() {
        let tr = Trajectory::new(3);
        assert_eq!(tr.names.len(), TRAJECTORY_COLUMNS.len() + 3);
        let mut seen = std::collections::HashSet::new();
        for n in &tr.names {
            assert!(seen.insert(n.clone()), "duplicate column {n}");
            let unit_ok = ["_s", "_m", "_rad", "_n", "_n_s", "_m_per_s", "_rad_per_s"]
                .iter()
                .any(|u| n.ends_with(u));
            assert!(unit_ok, "column {n} has no unit suffix");
        }
        let mut p = Params::paper_thrust();
        p.events.time_limit_s = 2000.0;
        let opts = RunOptions {
            sample_interval_s: Some(500.0),
            ..RunOptions::default()
        };
        let (s, tr) = simulate(&p, &opts).expect("valid preset");
        let tr = tr.expect("trajectory asked for");
        let last = |name: &str| *tr.column(name).and_then(|c| c.last()).expect("column");
        assert_eq!(last("length_m"), s.final_length_m);
        assert_eq!(last("t_s"), s.end_time_s);
        assert_eq!(last("impulse_total_n_s"), s.total_impulse_n_s);
    }
}
