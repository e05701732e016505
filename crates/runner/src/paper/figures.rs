//! The figures: the paper's Figs. 1–9 analogues and the stationkeeping check, drawn with plotters
//! into PNG files written atomically.

use super::cases::Cases;
use super::FAMILY;
use anyhow::{anyhow, Context, Result};
use plotters::prelude::*;
use std::path::Path;
use tether_core::Trajectory;

/// One curve: x in hours.
pub(super) struct Curve {
    pub(super) label: String,
    pub(super) x: Vec<f64>,
    pub(super) y: Vec<f64>,
    pub(super) dashed: bool,
    pub(super) color: RGBColor,
}

/// One panel of a figure.
pub(super) struct Panel {
    pub(super) y_label: String,
    pub(super) curves: Vec<Curve>,
}

pub(super) const SOLID: RGBColor = RGBColor(0, 0, 0);
pub(super) const DASHED: RGBColor = RGBColor(200, 30, 30);

pub(super) fn col(tr: &Trajectory, name: &str) -> Vec<f64> {
    tr.column(name).map(|c| c.to_vec()).unwrap_or_default()
}

pub(super) fn hours(tr: &Trajectory) -> Vec<f64> {
    col(tr, "t_s").iter().map(|t| t / 3600.0).collect()
}

pub(super) fn curve(tr: &Trajectory, name: &str, scale: f64, label: &str, dashed: bool) -> Curve {
    Curve {
        label: label.into(),
        x: hours(tr),
        y: col(tr, name).iter().map(|v| v * scale).collect(),
        dashed,
        color: if dashed { DASHED } else { SOLID },
    }
}

/// One figure: its file, its README caption, the title drawn on it and its panels — one table,
/// so that a file, its caption and its content cannot fall out of step.
pub(super) struct Figure {
    /// File name in the output folder.
    pub(super) file: &'static str,
    /// Caption in the README's figure list.
    pub(super) caption: &'static str,
    /// Title drawn above the panels.
    title: &'static str,
    /// The panels, from the four runs.
    panels: fn(&Cases) -> Vec<Panel>,
}

const WITH: &str = "tension + thrust control";
const ALONE: &str = "tension control alone";

/// A panel of one column of the thrust (solid) and tension-only (dashed) runs.
fn pair(c: &Cases, name: &str, scale: f64, y_label: &str) -> Panel {
    Panel {
        y_label: y_label.into(),
        curves: vec![
            curve(&c.thrust.1, name, scale, WITH, false),
            curve(&c.tension.1, name, scale, ALONE, true),
        ],
    }
}

/// A panel of one column of one run.
fn one(tr: &Trajectory, name: &str, scale: f64, y_label: &str, label: &str) -> Panel {
    Panel {
        y_label: y_label.into(),
        curves: vec![curve(tr, name, scale, label, false)],
    }
}

/// The figures, in the paper's order.
pub(super) const FIGURES: &[Figure] = &[
    Figure {
        file: "fig1_tension.png",
        caption: "Fig. 1, tether tension at the drum exit with (solid) and without (dashed) thruster augmentation.",
        title: "Fig. 1  Tether tension with and without thruster augmentation",
        panels: |c| vec![pair(c, "tension_exit_n", 1.0, "tension at drum exit [N]")],
    },
    Figure {
        file: "fig2_length.png",
        caption: "Fig. 2, deployed tether length.",
        title: "Fig. 2  Deployed tether length",
        panels: |c| vec![pair(c, "length_m", 1e-3, "deployed length [km]")],
    },
    Figure {
        file: "fig3_out_of_plane.png",
        caption: "Fig. 3, out-of-plane angle beta.",
        title: "Fig. 3  Out-of-plane behaviour",
        panels: |c| vec![pair(c, "beta_rad", 1.0, "out-of-plane angle β [rad]")],
    },
    Figure {
        file: "fig4_in_plane.png",
        caption: "Fig. 4, in-plane angle alpha.",
        title: "Fig. 4  In-plane behaviour",
        panels: |c| vec![pair(c, "alpha_rad", 1.0, "in-plane angle α [rad]")],
    },
    Figure {
        file: "fig5_thrust.png",
        caption: "Fig. 5, side thrust, eps = 1.27: out-of-plane (solid) and in-plane (dashed).",
        title: "Fig. 5  Thrust time histories (ε = 1.27)",
        panels: |c| {
            vec![Panel {
                y_label: "side thrust [N]".into(),
                curves: vec![
                    curve(&c.thrust.1, "thrust_outofplane_n", 1.0, "out-of-plane F₂", false),
                    curve(&c.thrust.1, "thrust_inplane_n", 1.0, "in-plane F₁", true),
                ],
            }]
        },
    },
    Figure {
        file: "fig6_fast_length_angles.png",
        caption: "Fig. 6, fast retrieval (eps = 2.00): length, in-plane and out-of-plane angle.",
        title: "Fig. 6  Fast retrieval with thruster augmented tension control (ε = 2.00)",
        panels: |c| {
            vec![
                one(&c.fast.1, "length_m", 1e-3, "length [km]", "deployed length"),
                one(&c.fast.1, "alpha_rad", 1.0, "α [rad]", "in-plane angle"),
                one(&c.fast.1, "beta_rad", 1.0, "β [rad]", "out-of-plane angle"),
            ]
        },
    },
    Figure {
        file: "fig7_fast_rate_tension.png",
        caption: "Fig. 7, fast retrieval: reel-in rate and tether tension.",
        title: "Fig. 7  Tether tension and retrieval rate for fast retrieval",
        panels: |c| {
            vec![
                one(&c.fast.1, "length_rate_m_per_s", -1.0, "reel-in rate [m/s]", "reel-in rate −u₁"),
                one(&c.fast.1, "tension_exit_n", 1.0, "tension [N]", "tension at drum exit"),
            ]
        },
    },
    Figure {
        file: "fig8_fast_inplane_thrust.png",
        caption: "Fig. 8, fast retrieval: in-plane thrust.",
        title: "Fig. 8  In-plane thrust for fast retrieval",
        panels: |c| vec![one(&c.fast.1, "thrust_inplane_n", 1.0, "in-plane thrust F₁ [N]", "in-plane F₁")],
    },
    Figure {
        file: "fig9_fast_outofplane_thrust.png",
        caption: "Fig. 9, fast retrieval: out-of-plane thrust.",
        title: "Fig. 9  Out-of-plane thrust for fast retrieval",
        panels: |c| {
            vec![one(&c.fast.1, "thrust_outofplane_n", 1.0, "out-of-plane thrust F₂ [N]", "out-of-plane F₂")]
        },
    },
    Figure {
        file: "fig10_stationkeeping.png",
        caption: "Not in the paper: stationkeeping at 100 km with the drum locked, the angles' equilibrium and amplitude.",
        title: "Stationkeeping at 100 km, drum locked, thrusters off",
        panels: |c| {
            vec![
                one(&c.sk.1, "alpha_rad", 1.0, "α [rad]", "in-plane angle"),
                one(&c.sk.1, "beta_rad", 1.0, "β [rad]", "out-of-plane angle"),
            ]
        },
    },
];

/// Draws every figure into `out`; returns the file names.
pub(super) fn figures(out: &Path, c: &Cases) -> Result<Vec<String>> {
    let mut files = Vec::new();
    for f in FIGURES {
        draw(&out.join(f.file), f.title, &(f.panels)(c))
            .with_context(|| format!("drawing {}", f.file))?;
        files.push(f.file.to_string());
    }
    Ok(files)
}

/// Draws panels stacked vertically, sharing the time axis [h].
pub(super) fn draw(path: &Path, title: &str, panels: &[Panel]) -> Result<()> {
    crate::atomic::write_atomic_with(path, |tmp| draw_into(tmp, title, panels))
}

/// [`draw`] into a file at `path` (not atomic by itself).
fn draw_into(path: &Path, title: &str, panels: &[Panel]) -> Result<()> {
    let height = 150 + 330 * panels.len() as u32;
    let root = BitMapBackend::new(path, (960, height)).into_drawing_area();
    let e = |e: DrawingAreaErrorKind<_>| anyhow!("plotting: {e}");
    root.fill(&WHITE).map_err(e)?;
    let root = root.titled(title, (FAMILY, 24).into_font()).map_err(e)?;
    let areas = root.split_evenly((panels.len(), 1));
    let x_max = panels
        .iter()
        .flat_map(|p| p.curves.iter().flat_map(|c| c.x.iter().copied()))
        .fold(0.0f64, f64::max);
    let x_max = (x_max * 1.02).max(1e-3);
    for (panel, area) in panels.iter().zip(areas.iter()) {
        let (mut lo, mut hi) = panel
            .curves
            .iter()
            .flat_map(|c| c.y.iter().copied())
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            });
        if !(lo.is_finite() && hi.is_finite()) {
            (lo, hi) = (0.0, 1.0);
        }
        if lo > 0.0 && lo < 0.3 * hi {
            lo = 0.0;
        }
        if hi < 0.0 && hi > 0.3 * lo {
            hi = 0.0;
        }
        let pad = ((hi - lo) * 0.05).max(1e-9);
        let (lo, hi) = (lo - pad, hi + pad);
        let mut chart = ChartBuilder::on(area)
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(80)
            .build_cartesian_2d(0.0..x_max, lo..hi)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc("time [h]")
            .y_desc(panel.y_label.as_str())
            .label_style((FAMILY, 15))
            .axis_desc_style((FAMILY, 17))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(e)?;
        for c in &panel.curves {
            let style = ShapeStyle::from(&c.color).stroke_width(2);
            let pts: Vec<(f64, f64)> = c.x.iter().copied().zip(c.y.iter().copied()).collect();
            let color = c.color;
            if c.dashed {
                chart
                    .draw_series(DashedLineSeries::new(pts, 10, 6, style))
                    .map_err(e)?
                    .label(c.label.as_str())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 8, y)], color.stroke_width(2))
                    });
            } else {
                chart
                    .draw_series(LineSeries::new(pts, style))
                    .map_err(e)?
                    .label(c.label.as_str())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                    });
            }
        }
        crate::study::figures::draw_legend(&mut chart, SeriesLabelPosition::UpperRight, 15, 0.85)?;
    }
    root.present().map_err(e)?;
    Ok(())
}
