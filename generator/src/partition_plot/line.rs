//! A 1-D cut through θ (`tessera plot --line`): each output and the value along a segment, the
//! region boundaries marked.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{fixed_point, svg_string, theta_index, titled_page, write_picture, Draw};
use crate::artifact::Artifact;
use crate::evaluate::{containment_tolerance, Evaluation, SequentialSearch};
use crate::sim::plot::short_number;

/// Evenly spaced states evaluated along the segment, besides every region boundary on it.
pub const LINE_SAMPLES: usize = 1200;

/// A panel's vertical range spans at least this fraction of max(1, |values|).
const MIN_RELATIVE_SPAN: f64 = 1e-6;

/// The segment drawn: θ[axis] runs from `from` to `to`, every other entry is `at`'s.
#[derive(Clone, Debug, PartialEq)]
pub struct Line {
    pub axis: usize,
    pub from: f64,
    pub to: f64,
    /// A full θ; its entry on `axis` is ignored.
    pub at: Vec<f64>,
}

impl Line {
    /// From `--line NAME` (the domain's extent) or `--line NAME=FROM:TO` and `--at NAME=VALUE,…`
    /// (default: the domain's centre).
    pub fn parse(artifact: &Artifact, line: &str, at: Option<&str>) -> Result<Self, String> {
        let (name, range) = match line.split_once('=') {
            Some((n, r)) => (n, Some(r)),
            None => (line, None),
        };
        let axis = theta_index(artifact, name, "--line")?;
        let d = &artifact.domain;
        let (from, to) = match range {
            None => (d.min[axis], d.max[axis]),
            Some(r) => {
                let (a, b) = r
                    .split_once(':')
                    .ok_or_else(|| format!("--line {line:?}: expected NAME or NAME=FROM:TO"))?;
                let number = |s: &str| {
                    s.trim()
                        .parse::<f64>()
                        .ok()
                        .filter(|v| v.is_finite())
                        .ok_or_else(|| format!("--line {line:?}: {s:?} is not a finite number"))
                };
                (number(a)?, number(b)?)
            }
        };
        if !(from < to) {
            return Err(format!("--line {line:?}: FROM must be below TO"));
        }
        if from < d.min[axis] || to > d.max[axis] {
            return Err(format!(
                "--line {line:?}: outside the domain, where {} lies in [{}, {}]",
                name.trim(),
                short_number(d.min[axis]),
                short_number(d.max[axis])
            ));
        }
        let at = fixed_point(artifact, at, &[axis])?;
        Ok(Self { axis, from, to, at })
    }

    /// θ at `t` on the segment.
    pub fn theta(&self, t: f64) -> Vec<f64> {
        let mut theta = self.at.clone();
        theta[self.axis] = t;
        theta
    }
}

/// Every region's interval on the segment, `(region, from, to)` in region order; regions that
/// miss the segment (or meet it in a point) are left out. Exact: each row a·θ ≤ b is linear in
/// θ[axis] along the segment.
pub fn line_intervals(artifact: &Artifact, line: &Line) -> Vec<(usize, f64, f64)> {
    artifact
        .regions
        .iter()
        .enumerate()
        .filter_map(|(region, r)| {
            let (mut lo, mut hi) = (line.from, line.to);
            for (row, b) in r.a.iter().zip(&r.b) {
                let fixed: f64 = row
                    .iter()
                    .zip(&line.at)
                    .enumerate()
                    .filter(|(k, _)| *k != line.axis)
                    .map(|(_, (a, t))| a * t)
                    .sum();
                let (slope, room) = (row[line.axis], b - fixed);
                if slope > 0.0 {
                    hi = hi.min(room / slope);
                } else if slope < 0.0 {
                    lo = lo.max(room / slope);
                } else if room < 0.0 {
                    return None;
                }
            }
            (lo < hi).then_some((region, lo, hi))
        })
        .collect()
}

/// What [`plot_line`] drew.
#[derive(Clone, Debug, PartialEq)]
pub struct LineSummary {
    /// Region intervals on the segment.
    pub pieces: usize,
    /// Samples where the controller answered "outside".
    pub outside: usize,
    pub samples: usize,
    pub title: String,
}

/// Writes the cut to `path` (`.svg` or `.png`).
pub fn plot_line(artifact: &Artifact, line: &Line, path: &Path) -> Result<LineSummary, String> {
    let (picture, summary) = line_picture(artifact, line);
    write_picture(&picture, path)?;
    Ok(summary)
}

/// The cut as an SVG document.
pub fn line_svg(artifact: &Artifact, line: &Line) -> Result<(String, LineSummary), String> {
    let (picture, summary) = line_picture(artifact, line);
    Ok((svg_string(&picture)?, summary))
}

/// One panel: a quantity's pieces, each a run of samples answered by one region.
struct Panel {
    label: String,
    pieces: Vec<Vec<(f64, f64)>>,
}

struct LinePicture {
    title: String,
    subtitle: String,
    xlabel: String,
    range: (f64, f64),
    boundaries: Vec<f64>,
    panels: Vec<Panel>,
}

fn line_picture(artifact: &Artifact, line: &Line) -> (LinePicture, LineSummary) {
    let intervals = line_intervals(artifact, line);
    // The view is where regions lie (padded by 4 %), since the feasible part of the segment
    // can be a small fraction of it (the paper's M = 3: ±0.05 of ±1.57 in roll).
    let (mut v0, mut v1) = intervals
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &(_, a, b)| {
            (l.min(a), h.max(b))
        });
    if v0 < v1 {
        let pad = 0.04 * (v1 - v0);
        (v0, v1) = ((v0 - pad).max(line.from), (v1 + pad).min(line.to));
    } else {
        (v0, v1) = (line.from, line.to);
    }
    let mut ts: Vec<f64> = (0..=LINE_SAMPLES)
        .map(|k| v0 + (v1 - v0) * k as f64 / LINE_SAMPLES as f64)
        .chain(intervals.iter().flat_map(|&(_, a, b)| [a, b]))
        .collect();
    ts.sort_by(f64::total_cmp);
    ts.dedup();
    let mut boundaries: Vec<f64> = intervals
        .iter()
        .flat_map(|&(_, a, b)| [a, b])
        .filter(|&t| t > v0 && t < v1)
        .collect();
    boundaries.sort_by(f64::total_cmp);
    boundaries.dedup();
    let nout = artifact.dimensions.nout;
    let tol = containment_tolerance(artifact);
    // Per sample: the answering region, its outputs and value (the reference evaluator, its
    // rows packed once for all samples).
    let search = SequentialSearch::new(artifact);
    let answers: Vec<Option<(usize, Vec<f64>, f64)>> = ts
        .iter()
        .map(|&t| {
            let theta = line.theta(t);
            match search.evaluate(&theta) {
                Ok(Evaluation::Ok { region, output }) => {
                    let value = artifact.regions[region].value.at(&theta);
                    Some((region, output, value))
                }
                _ => None,
            }
        })
        .collect();
    let outside = answers.iter().filter(|a| a.is_none()).count();
    let mut panels: Vec<Panel> = artifact
        .dimensions
        .output_names
        .iter()
        .map(|n| Panel {
            label: n.clone(),
            pieces: Vec::new(),
        })
        .chain(std::iter::once(Panel {
            label: "value".into(),
            pieces: Vec::new(),
        }))
        .collect();
    let mut k = 0;
    while k < ts.len() {
        let Some((region, _, _)) = answers[k] else {
            k += 1;
            continue;
        };
        let mut end = k;
        while end + 1 < ts.len() && answers[end + 1].as_ref().is_some_and(|a| a.0 == region) {
            end += 1;
        }
        // The piece runs on to the next sample when the region still holds there, so that a
        // continuous law is drawn without gaps at its boundaries.
        let r = &artifact.regions[region];
        let mut run: Vec<(f64, Vec<f64>, f64)> = (k..=end)
            .filter_map(|i| answers[i].as_ref().map(|a| (ts[i], a.1.clone(), a.2)))
            .collect();
        if let Some(&t) = ts.get(end + 1) {
            let theta = line.theta(t);
            if r.contains(&theta, tol) {
                run.push((t, r.law.apply(&theta), r.value.at(&theta)));
            }
        }
        for (o, panel) in panels.iter_mut().enumerate() {
            panel.pieces.push(
                run.iter()
                    .map(|(t, u, v)| (*t, if o < nout { u[o] } else { *v }))
                    .collect(),
            );
        }
        k = end + 1;
    }
    let names = &artifact.dimensions.theta_names;
    let fixed: Vec<String> = (0..names.len())
        .filter(|&k| k != line.axis)
        .map(|k| format!("{} = {}", names[k], short_number(line.at[k])))
        .collect();
    let title = format!(
        "{}: {} from {} to {}",
        artifact.name,
        names[line.axis],
        short_number(line.from),
        short_number(line.to)
    );
    let subtitle = format!(
        "{} region pieces, {} of {} samples outside{}{}",
        intervals.len(),
        outside,
        ts.len(),
        if fixed.is_empty() { "" } else { "; " },
        fixed.join(", ")
    );
    let summary = LineSummary {
        pieces: intervals.len(),
        outside,
        samples: ts.len(),
        title: title.clone(),
    };
    let picture = LinePicture {
        title,
        subtitle,
        xlabel: names[line.axis].clone(),
        range: (v0, v1),
        boundaries,
        panels,
    };
    (picture, summary)
}

impl Draw for LinePicture {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        let root = titled_page(root, &self.title)?;
        let (caption, body) = root.split_vertically(30);
        caption
            .draw(&Text::new(
                self.subtitle.clone(),
                (20, 5),
                ("sans-serif", 17).into_font(),
            ))
            .map_err(e)?;
        let areas = body.split_evenly((self.panels.len(), 1));
        let (x0, x1) = self.range;
        for (i, (panel, area)) in self.panels.iter().zip(&areas).enumerate() {
            let (lo, hi) = panel
                .pieces
                .iter()
                .flatten()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), p| {
                    (l.min(p.1), h.max(p.1))
                });
            // At least MIN_RELATIVE_SPAN of the values' size tall, so that rounding noise on
            // an output that is zero along the cut (1e-13) is drawn flat, not magnified.
            let (lo, hi) = if lo.is_finite() {
                let size = lo.abs().max(hi.abs()).max(1.0);
                let span = (hi - lo).max(MIN_RELATIVE_SPAN * size);
                let mid = 0.5 * (lo + hi);
                (mid - 0.56 * span, mid + 0.56 * span)
            } else {
                (-1.0, 1.0)
            };
            let last = i + 1 == self.panels.len();
            let mut chart = ChartBuilder::on(area)
                .margin(8)
                .x_label_area_size(if last { 45 } else { 20 })
                .y_label_area_size(90)
                .build_cartesian_2d(x0..x1, lo..hi)
                .map_err(e)?;
            let mut mesh = chart.configure_mesh();
            mesh.y_desc(&panel.label)
                .label_style(("sans-serif", 14).into_font())
                .axis_desc_style(("sans-serif", 17).into_font())
                .light_line_style(RGBColor(238, 238, 238))
                .x_label_formatter(&|v| short_number(*v))
                .y_label_formatter(&|v| short_number(*v));
            if last {
                mesh.x_desc(&self.xlabel);
            }
            mesh.draw().map_err(e)?;
            for &b in &self.boundaries {
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        vec![(b, lo), (b, hi)],
                        RGBColor(200, 200, 200).stroke_width(1),
                    )))
                    .map_err(e)?;
            }
            for piece in &panel.pieces {
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        piece.clone(),
                        RGBColor(30, 70, 160).stroke_width(2),
                    )))
                    .map_err(e)?;
            }
        }
        Ok(())
    }
}
