//! Plots in the paper's layout: angles, angular rates and control effort against time, one
//! column per axis (roll, pitch, yaw), every configuration overlaid, the gust window shaded,
//! steps without a feasible control marked with red dots. Written as SVG and PNG.
//!
//! Text needs a font: plotters' `ab_glyph` feature draws it from DejaVu Sans, embedded from
//! `generator/assets/DejaVuSans.ttf` (free licence, `assets/DejaVuSans-LICENSE.txt`), so PNGs
//! render identically on any machine without fontconfig or system fonts.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};

use super::scenario::Scenario;
use super::Run;

static FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// Picture size in pixels (also the SVG's size in user units).
pub const SIZE: (u32, u32) = (1800, 1150);

/// Distinguishable line colours (Okabe–Ito, colour-blind safe), cycled.
const PALETTE: [RGBColor; 7] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
];

/// A number for an axis tick or a caption, in a few significant digits.
pub(crate) fn short_number(v: f64) -> String {
    // Ticks computed as sums land on ±1e-16 instead of 0.
    if v.abs() < 1e-12 {
        "0".into()
    } else if v.abs() >= 1e-3 && v.abs() < 1000.0 {
        format!("{v:.4}")
            .trim_end_matches('0')
            .trim_end_matches('.')
            .to_string()
    } else {
        format!("{v:.1e}")
    }
}

/// Registers the embedded font with plotters (once per process); every picture calls it first.
pub(crate) fn register_embedded_font() -> Result<(), String> {
    static ONCE: std::sync::OnceLock<Result<(), String>> = std::sync::OnceLock::new();
    ONCE.get_or_init(|| {
        register_font("sans-serif", FontStyle::Normal, FONT)
            .map_err(|_| "the embedded plot font is not a valid TrueType font".to_string())
    })
    .clone()
}

/// Stages the figure as `svg` and `png` in `staged` (each drawn to a temporary file beside
/// its target; [`crate::output::Staged::commit`] renames them into place).
pub fn plot(
    scenario: &Scenario,
    runs: &[Run],
    svg: &Path,
    png: &Path,
    staged: &mut crate::output::Staged,
) -> Result<(), crate::output::WriteError> {
    staged.add_file(svg, |temp| {
        register_embedded_font()?;
        let root = SVGBackend::new(temp, SIZE).into_drawing_area();
        draw(&root, scenario, runs).map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())
    })?;
    staged.add_file(png, |temp| {
        let root = BitMapBackend::new(temp, SIZE).into_drawing_area();
        draw(&root, scenario, runs).map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())
    })
}

struct Panel {
    title: &'static str,
    ylabel: &'static str,
    /// Smallest half-height of the y axis, so that a signal that stays at 0 shows as a flat
    /// line on a sensible scale rather than as rounding noise.
    min_half_span: f64,
    value: fn(&super::Sample) -> f64,
}

/// Smallest half-height of the angle and rate axes (rad, rad/s).
const MIN_HALF_SPAN_STATE: f64 = 0.01;
/// Smallest half-height of the input axes (N, N m).
const MIN_HALF_SPAN_INPUT: f64 = 0.001;

const PANELS: [Panel; 9] = [
    Panel {
        title: "roll angle φ",
        ylabel: "φ (rad)",
        min_half_span: MIN_HALF_SPAN_STATE,
        value: |s| s.x[0],
    },
    Panel {
        title: "pitch angle θ",
        ylabel: "θ (rad)",
        min_half_span: MIN_HALF_SPAN_STATE,
        value: |s| s.x[2],
    },
    Panel {
        title: "yaw angle ψ",
        ylabel: "ψ (rad)",
        min_half_span: MIN_HALF_SPAN_STATE,
        value: |s| s.x[4],
    },
    Panel {
        title: "roll rate",
        ylabel: "dφ/dt (rad/s)",
        min_half_span: MIN_HALF_SPAN_STATE,
        value: |s| s.x[1],
    },
    Panel {
        title: "pitch rate",
        ylabel: "dθ/dt (rad/s)",
        min_half_span: MIN_HALF_SPAN_STATE,
        value: |s| s.x[3],
    },
    Panel {
        title: "yaw rate",
        ylabel: "dψ/dt (rad/s)",
        min_half_span: MIN_HALF_SPAN_STATE,
        value: |s| s.x[5],
    },
    Panel {
        title: "roll input U2 (applied)",
        ylabel: "U2 (N)",
        min_half_span: MIN_HALF_SPAN_INPUT,
        value: |s| s.applied[1],
    },
    Panel {
        title: "pitch input U3 (applied)",
        ylabel: "U3 (N)",
        min_half_span: MIN_HALF_SPAN_INPUT,
        value: |s| s.applied[2],
    },
    Panel {
        title: "yaw input U4 (applied)",
        ylabel: "U4 (N m)",
        min_half_span: MIN_HALF_SPAN_INPUT,
        value: |s| s.applied[3],
    },
];

/// Height (px) of one row of the legend strip under the title.
const LEGEND_ROW_HEIGHT: u32 = 40;

fn gust_shade() -> ShapeStyle {
    RGBColor(120, 120, 120).mix(0.15).filled()
}

/// The legend's entries: every configuration (kind 0, its colour), the gust window (kind 1),
/// the red "no feasible control" marker (kind 2).
type LegendItem = (String, Option<RGBColor>, u8);

fn legend_items(scenario: &Scenario, runs: &[Run]) -> Vec<LegendItem> {
    let mut items: Vec<(String, Option<RGBColor>, u8)> = runs
        .iter()
        .enumerate()
        .map(|(k, r)| (r.label.clone(), Some(PALETTE[k % PALETTE.len()]), 0))
        .collect();
    if let Some(g) = &scenario.gust {
        items.push((format!("gust window {}-{} s", g.start, g.end), None, 1));
    }
    if runs.iter().any(|r| r.samples.iter().any(|s| s.status != 0)) {
        items.push(("no feasible control (fallback)".into(), None, 2));
    }
    items
}

fn legend_font() -> TextStyle<'static> {
    ("sans-serif", 19).into_font().into()
}

/// The legend's entries split into rows that fit the figure's width (item indices per row)
/// and each entry's width in pixels.
fn legend_rows<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    items: &[LegendItem],
) -> (Vec<Vec<usize>>, Vec<i32>) {
    let font = legend_font();
    let (width, _) = area.dim_in_pixel();
    let widths: Vec<i32> = items
        .iter()
        .map(|(l, _, _)| {
            40 + area
                .estimate_text_size(l, &font)
                .map(|s| s.0 as i32)
                .unwrap_or(200)
                + 30
        })
        .collect();
    let mut rows: Vec<Vec<usize>> = vec![Vec::new()];
    let mut used = 0;
    for (k, w) in widths.iter().enumerate() {
        let row = rows.last_mut().expect("one row at least");
        if !row.is_empty() && used + w > width as i32 - 20 {
            rows.push(vec![k]);
            used = *w;
        } else {
            row.push(k);
            used += w;
        }
    }
    (rows, widths)
}

/// The legend for the whole figure, centred row by row.
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    items: &[LegendItem],
    rows: &[Vec<usize>],
    widths: &[i32],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let font = legend_font();
    let (width, _) = area.dim_in_pixel();
    for (r, row) in rows.iter().enumerate() {
        let y = (LEGEND_ROW_HEIGHT / 2 + r as u32 * LEGEND_ROW_HEIGHT) as i32;
        let total: i32 = row.iter().map(|&k| widths[k]).sum();
        let mut x = ((width as i32 - total) / 2).max(10);
        for &k in row {
            let (label, colour, kind) = &items[k];
            match (kind, colour) {
                (0, Some(c)) => area.draw(&PathElement::new(
                    vec![(x, y), (x + 32, y)],
                    c.stroke_width(3),
                ))?,
                (1, _) => {
                    area.draw(&Rectangle::new([(x, y - 9), (x + 32, y + 9)], gust_shade()))?
                }
                _ => area.draw(&Circle::new((x + 16, y), 4, RGBColor(220, 0, 0).filled()))?,
            }
            area.draw(&Text::new(label.clone(), (x + 40, y - 10), font.clone()))?;
            x += widths[k];
        }
    }
    Ok(())
}

/// The y range of a panel: the samples where a controller was in charge (a run that lost its
/// feasible set may fly off to thousands of radians under the fallback, which would flatten
/// every other line), or all samples if there are none such.
fn panel_range(panel: &Panel, samples: &[&super::Sample]) -> (f64, f64) {
    let range = |feasible_only: bool| {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for s in samples {
            if feasible_only && s.status != 0 {
                continue;
            }
            let v = (panel.value)(s);
            if v.is_finite() {
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
        (lo, hi)
    };
    let (mut lo, mut hi) = range(true);
    if !lo.is_finite() || !hi.is_finite() {
        (lo, hi) = range(false);
    }
    if !lo.is_finite() || !hi.is_finite() {
        (lo, hi) = (-1.0, 1.0);
    }
    let mid = 0.5 * (lo + hi);
    let half = (0.5 * (hi - lo)).max(panel.min_half_span);
    (mid - 1.08 * half, mid + 1.08 * half)
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    scenario: &Scenario,
    runs: &[Run],
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let title = scenario
        .title
        .clone()
        .unwrap_or_else(|| scenario.name.clone());
    let root = root
        .titled(&title, ("sans-serif", 30).into_font())
        .map_err(e)?;
    let items = legend_items(scenario, runs);
    let (rows, widths) = legend_rows(&root, &items);
    let (legend, grid) = root.split_vertically(LEGEND_ROW_HEIGHT * rows.len() as u32 + 4);
    draw_legend(&legend, &items, &rows, &widths).map_err(e)?;
    let cells = grid.split_evenly((3, 3));
    let t_end = scenario.duration;
    let samples: Vec<&super::Sample> = runs.iter().flat_map(|r| &r.samples).collect();
    for (panel, area) in PANELS.iter().zip(cells.iter()) {
        let (lo, hi) = panel_range(panel, &samples);
        // Values beyond the axis are drawn at its edge, and the caption says so.
        let clip = |v: f64| v.clamp(lo, hi);
        let clipped = samples
            .iter()
            .any(|s| !((lo..=hi).contains(&(panel.value)(s))));
        let caption = if clipped {
            format!("{} (clipped at the axis)", panel.title)
        } else {
            panel.title.to_string()
        };
        let mut chart = ChartBuilder::on(area)
            .caption(caption, ("sans-serif", 22).into_font())
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(85)
            .build_cartesian_2d(0.0..t_end, lo..hi)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .y_desc(panel.ylabel)
            .label_style(("sans-serif", 16).into_font())
            .axis_desc_style(("sans-serif", 18).into_font())
            .light_line_style(RGBColor(235, 235, 235))
            .x_labels(8)
            .x_label_formatter(&|v| {
                if (v - v.round()).abs() < 1e-9 {
                    format!("{v:.0}")
                } else {
                    format!("{v:.1}")
                }
            })
            .y_labels(7)
            .y_label_formatter(&|v| short_number(*v))
            .draw()
            .map_err(e)?;
        if let Some(g) = &scenario.gust {
            let shade = gust_shade();
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(g.start.min(t_end), lo), (g.end.min(t_end), hi)],
                    shade,
                )))
                .map_err(e)?;
        }
        for (k, r) in runs.iter().enumerate() {
            let colour = PALETTE[k % PALETTE.len()];
            let style = colour.stroke_width(2);
            chart
                .draw_series(LineSeries::new(
                    r.samples.iter().map(|s| (s.t, clip((panel.value)(s)))),
                    style,
                ))
                .map_err(e)?;
            let bad: Vec<(f64, f64)> = r
                .samples
                .iter()
                .filter(|s| s.status != 0)
                .map(|s| (s.t, clip((panel.value)(s))))
                .collect();
            if !bad.is_empty() {
                chart
                    .draw_series(
                        bad.into_iter()
                            .map(|p| Circle::new(p, 3, RGBColor(220, 0, 0).filled())),
                    )
                    .map_err(e)?;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::Sample;

    fn sample(phi: f64, status: u8) -> Sample {
        Sample {
            t: 0.0,
            x: [phi, 0.0, 0.0, 0.0, 0.0, 0.0],
            u: vec![],
            applied: [0.0; 4],
            omega_sq: [0.0; 4],
            omega_r: 0.0,
            wind_accel: [0.0; 3],
            status,
        }
    }

    /// A run that tumbles under the fallback does not set the axis; without feasible samples
    /// the axis covers everything.
    #[test]
    fn axis_follows_the_samples_under_control() {
        let roll = &PANELS[0];
        let (a, b, c) = (sample(0.6, 0), sample(-0.1, 0), sample(4000.0, 1));
        let (lo, hi) = panel_range(roll, &[&a, &b, &c]);
        assert!(lo < -0.1 && lo > -0.2 && hi > 0.6 && hi < 0.7, "{lo} {hi}");
        let (lo, hi) = panel_range(roll, &[&c]);
        assert!(lo < 4000.0 && hi > 4000.0, "{lo} {hi}");
        // A flat signal gets the minimum half-span, not rounding noise.
        let z = sample(0.0, 0);
        let (lo, hi) = panel_range(roll, &[&z]);
        assert!((hi - lo - 2.0 * 1.08 * MIN_HALF_SPAN_STATE).abs() < 1e-12);
    }
}
