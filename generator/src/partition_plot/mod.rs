//! Pictures of a controller's partition: a 2-D slice through θ (`tessera plot`).
//!
//! Two entries of θ vary, the others are fixed (by default at the domain's centre). On that
//! plane every region is the slice box cut by the region's half-spaces with the fixed entries
//! substituted, a convex polygon computed exactly (Sutherland–Hodgman clipping, one half-plane at
//! a time), not a raster. Each polygon is filled by its colouring (region, distinct law, mode
//! sequence, one input at the polygon's centroid, or the search tree's multiply-adds there) and
//! outlined; what no polygon covers is where the controller says "outside". The view is the
//! polygons' bounding box (the feasible set can be far smaller than the domain).
//!
//! Overlapping (PWA) artifacts: regions of different mode sequences overlap and the lowest
//! value wins, along curves (the values are quadratic), not along region edges. Polygons are
//! drawn in decreasing order of their value at their centroid, so the one that wins there lies
//! on top; the winner's true boundary inside an overlap is not drawn.

use std::collections::BTreeMap;
use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::artifact::Artifact;
use crate::sim::plot::short_number;

mod line;
mod trajectory;
pub use line::{line_intervals, line_svg, plot_line, Line, LineSummary};
use trajectory::overlay_colour;
pub use trajectory::{read_trajectories, Trajectory, MAX_TRAJECTORIES};

/// What fills a polygon.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Colouring {
    /// One colour per region.
    Region,
    /// One colour per distinct law (bit-identical gains and offsets).
    Law,
    /// One colour per mode sequence (PWA artifacts).
    Sequence,
    /// The value of output `k` at the polygon's centroid, on a colour scale.
    Input(usize),
    /// The search tree's multiply-adds to evaluate the polygon's centroid, on a colour scale.
    Cost,
}

impl Colouring {
    /// `region`, `law`, `sequence`, `cost`, or an output's name or `u<k>` (1-based).
    pub fn parse(artifact: &Artifact, text: &str) -> Result<Self, String> {
        match text {
            "region" => return Ok(Self::Region),
            "law" => return Ok(Self::Law),
            "sequence" => return Ok(Self::Sequence),
            "cost" => return Ok(Self::Cost),
            _ => {}
        }
        let names = &artifact.dimensions.output_names;
        names
            .iter()
            .position(|n| n == text)
            .map(Self::Input)
            .ok_or_else(|| {
                format!(
                    "--color {text:?}: expected region, law, sequence, cost or an output ({})",
                    names.join(", ")
                )
            })
    }
}

/// The plane drawn: θ[axes[0]] and θ[axes[1]] vary, every other entry is `at`'s.
#[derive(Clone, Debug, PartialEq)]
pub struct Slice {
    pub axes: [usize; 2],
    /// A full θ; its entries on `axes` are ignored.
    pub at: Vec<f64>,
}

impl Slice {
    /// From `--slice NAME,NAME` (default: the first two entries) and `--at NAME=VALUE,…`
    /// (default: the domain's centre), names as in the artifact's θ.
    pub fn parse(
        artifact: &Artifact,
        slice: Option<&str>,
        at: Option<&str>,
    ) -> Result<Self, String> {
        let names = &artifact.dimensions.theta_names;
        if names.len() < 2 {
            return Err(format!(
                "the artifact's parameter has {} entry; a slice needs two",
                names.len()
            ));
        }
        let index = |name: &str, flag: &str| theta_index(artifact, name, flag);
        let axes = match slice {
            None => [0, 1],
            Some(s) => {
                let parts: Vec<&str> = s.split(',').collect();
                if parts.len() != 2 {
                    return Err(format!("--slice {s:?}: expected two names, NAME,NAME"));
                }
                let (a, b) = (index(parts[0], "--slice")?, index(parts[1], "--slice")?);
                if a == b {
                    return Err(format!("--slice {s:?}: the two entries must differ"));
                }
                [a, b]
            }
        };
        let point = fixed_point(artifact, at, &axes)?;
        Ok(Self { axes, at: point })
    }

    /// θ at (x, y) of the plane.
    pub fn theta(&self, x: f64, y: f64) -> Vec<f64> {
        let mut t = self.at.clone();
        t[self.axes[0]] = x;
        t[self.axes[1]] = y;
        t
    }
}

/// The index of θ's entry `name`, or an error naming `flag` and the artifact's names.
fn theta_index(artifact: &Artifact, name: &str, flag: &str) -> Result<usize, String> {
    let names = &artifact.dimensions.theta_names;
    names.iter().position(|n| n == name.trim()).ok_or_else(|| {
        format!(
            "{flag}: no parameter named {name:?} (the artifact's are {})",
            names.join(", ")
        )
    })
}

/// A full θ from `--at NAME=VALUE,…` (default: the domain's centre); the entries in `free`
/// vary and may not be fixed. Every value must lie in the domain.
fn fixed_point(artifact: &Artifact, at: Option<&str>, free: &[usize]) -> Result<Vec<f64>, String> {
    let d = &artifact.domain;
    let mut point: Vec<f64> = d
        .min
        .iter()
        .zip(&d.max)
        .map(|(l, h)| 0.5 * (l + h))
        .collect();
    for assignment in at
        .into_iter()
        .flat_map(|s| s.split(','))
        .filter(|s| !s.is_empty())
    {
        let (name, value) = assignment
            .split_once('=')
            .ok_or_else(|| format!("--at {assignment:?}: expected NAME=VALUE"))?;
        let i = theta_index(artifact, name, "--at")?;
        if free.contains(&i) {
            return Err(format!(
                "--at {name}: that entry varies (an axis of the slice or the line); fix only the others"
            ));
        }
        let v: f64 = value
            .trim()
            .parse()
            .ok()
            .filter(|v: &f64| v.is_finite())
            .ok_or_else(|| format!("--at {assignment:?}: {value:?} is not a finite number"))?;
        if v < d.min[i] || v > d.max[i] {
            return Err(format!(
                "--at {assignment:?}: outside the domain, where {name} lies in [{}, {}]",
                short_number(d.min[i]),
                short_number(d.max[i])
            ));
        }
        point[i] = v;
    }
    Ok(point)
}

/// One region on the plane: a convex polygon, vertices counter-clockwise.
#[derive(Clone, Debug, PartialEq)]
pub struct SlicePolygon {
    pub region: usize,
    pub vertices: Vec<[f64; 2]>,
}

impl SlicePolygon {
    pub fn area(&self) -> f64 {
        signed_area(&self.vertices)
    }

    /// The centroid (the mean of the vertices for a degenerate polygon).
    pub fn centroid(&self) -> [f64; 2] {
        let a = self.area();
        let v = &self.vertices;
        if a <= 0.0 {
            let n = v.len().max(1) as f64;
            return [
                v.iter().map(|p| p[0]).sum::<f64>() / n,
                v.iter().map(|p| p[1]).sum::<f64>() / n,
            ];
        }
        let (mut cx, mut cy) = (0.0, 0.0);
        for (i, p) in v.iter().enumerate() {
            let q = v[(i + 1) % v.len()];
            let cross = p[0] * q[1] - q[0] * p[1];
            cx += (p[0] + q[0]) * cross;
            cy += (p[1] + q[1]) * cross;
        }
        [cx / (6.0 * a), cy / (6.0 * a)]
    }
}

fn signed_area(v: &[[f64; 2]]) -> f64 {
    let mut s = 0.0;
    for (i, p) in v.iter().enumerate() {
        let q = v[(i + 1) % v.len()];
        s += p[0] * q[1] - q[0] * p[1];
    }
    0.5 * s
}

/// The part of the convex polygon `poly` where a·(x, y) ≤ b.
fn clip(poly: &[[f64; 2]], a: [f64; 2], b: f64) -> Vec<[f64; 2]> {
    let side = |p: &[f64; 2]| a[0] * p[0] + a[1] * p[1] - b;
    let mut out = Vec::with_capacity(poly.len() + 1);
    for (i, p) in poly.iter().enumerate() {
        let q = &poly[(i + 1) % poly.len()];
        let (sp, sq) = (side(p), side(q));
        if sp <= 0.0 {
            out.push(*p);
        }
        if (sp < 0.0 && sq > 0.0) || (sp > 0.0 && sq < 0.0) {
            let t = sp / (sp - sq);
            out.push([p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])]);
        }
    }
    out
}

/// Every region's polygon on the slice, within the domain's box on the two axes; regions that
/// miss the plane (or meet it in a segment or a point) are left out.
pub fn slice_polygons(artifact: &Artifact, slice: &Slice) -> Vec<SlicePolygon> {
    let [i, j] = slice.axes;
    let d = &artifact.domain;
    let frame = vec![
        [d.min[i], d.min[j]],
        [d.max[i], d.min[j]],
        [d.max[i], d.max[j]],
        [d.min[i], d.max[j]],
    ];
    artifact
        .regions
        .iter()
        .enumerate()
        .filter_map(|(region, r)| {
            let mut poly = frame.clone();
            for (row, b) in r.a.iter().zip(&r.b) {
                let fixed: f64 = row
                    .iter()
                    .zip(&slice.at)
                    .enumerate()
                    .filter(|(k, _)| *k != i && *k != j)
                    .map(|(_, (a, t))| a * t)
                    .sum();
                poly = clip(&poly, [row[i], row[j]], b - fixed);
                if poly.len() < 3 {
                    return None;
                }
            }
            (signed_area(&poly) > 0.0).then_some(SlicePolygon {
                region,
                vertices: poly,
            })
        })
        .collect()
}

/// Picture size in pixels (also the SVG's size in user units).
pub const SIZE: (u32, u32) = (1200, 1000);

/// At most this many classes (regions, laws, sequences) get a legend entry each.
const LEGEND_MAX: usize = 12;

/// What [`plot_slice`] drew.
#[derive(Clone, Debug, PartialEq)]
pub struct PlotSummary {
    pub polygons: usize,
    /// Distinct classes of the colouring (for a colour scale: 0).
    pub classes: usize,
    pub title: String,
}

/// A polygon's fill: a class or a value on the scale.
enum Fill {
    Class(usize),
    Value(f64),
}

/// Writes the slice to `path` (`.svg` or `.png`), with `overlays` drawn over it.
pub fn plot_slice(
    artifact: &Artifact,
    slice: &Slice,
    colouring: Colouring,
    overlays: &[Trajectory],
    path: &Path,
) -> Result<PlotSummary, String> {
    let (picture, summary) = slice_picture(artifact, slice, colouring, overlays)?;
    write_picture(&picture, path)?;
    Ok(summary)
}

/// The slice as an SVG document (for pages that inline it, `tessera report`).
pub fn slice_svg(
    artifact: &Artifact,
    slice: &Slice,
    colouring: Colouring,
    overlays: &[Trajectory],
) -> Result<(String, PlotSummary), String> {
    let (picture, summary) = slice_picture(artifact, slice, colouring, overlays)?;
    Ok((svg_string(&picture)?, summary))
}

/// A picture that draws itself on any plotters backend.
trait Draw {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String>
    where
        DB::ErrorType: 'static;
}

/// Draws `picture` to a temporary file beside `path` (`.svg` or `.png`) and renames it into
/// place ([`crate::output::Staged`]).
fn write_picture(picture: &impl Draw, path: &Path) -> Result<(), String> {
    crate::sim::plot::register_embedded_font()?;
    let extension = path.extension().and_then(|e| e.to_str()).unwrap_or("");
    let mut staged = crate::output::Staged::new();
    let added = match extension {
        "svg" => {
            let svg = svg_string(picture)?;
            staged.add_file(path, |temp| {
                std::fs::write(temp, svg.as_bytes()).map_err(|e| e.to_string())
            })
        }
        "png" => staged.add_file(path, |temp| {
            let root = BitMapBackend::new(temp, SIZE).into_drawing_area();
            picture.draw(&root)?;
            root.present().map_err(|e| e.to_string())
        }),
        _ => {
            return Err(format!(
                "-o {}: the picture is written as .svg or .png",
                path.display()
            ))
        }
    };
    added.map_err(|e| e.to_string())?;
    staged.commit().map_err(|e| e.to_string())?;
    Ok(())
}

/// A white page with `title` on top: the area below the title.
fn titled_page<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
) -> Result<DrawingArea<DB, Shift>, String>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    root.titled(title, ("sans-serif", 26).into_font())
        .map_err(|e| e.to_string())
}

/// `picture` as an SVG document.
fn svg_string(picture: &impl Draw) -> Result<String, String> {
    crate::sim::plot::register_embedded_font()?;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        picture.draw(&root)?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

/// The slice's polygons, fills, labels and legend, ready to draw.
fn slice_picture(
    artifact: &Artifact,
    slice: &Slice,
    colouring: Colouring,
    overlays: &[Trajectory],
) -> Result<(SlicePicture, PlotSummary), String> {
    if let Colouring::Input(k) = colouring {
        if k >= artifact.dimensions.nout {
            return Err(format!("output {k} does not exist"));
        }
    }
    if colouring == Colouring::Cost && artifact.tree.is_none() {
        return Err(
            "--color cost needs the artifact's search tree (synthesise without --no-tree)".into(),
        );
    }
    let mut polygons = slice_polygons(artifact, slice);
    // Overlapping artifacts: the lowest value at the centroid is drawn last, on top.
    if artifact.overlapping {
        let mut keyed: Vec<(f64, SlicePolygon)> = polygons
            .into_iter()
            .map(|p| {
                let c = p.centroid();
                (
                    artifact.regions[p.region]
                        .value
                        .at(&slice.theta(c[0], c[1])),
                    p,
                )
            })
            .collect();
        keyed.sort_by(|(v, p), (w, q)| w.total_cmp(v).then(p.region.cmp(&q.region)));
        polygons = keyed.into_iter().map(|(_, p)| p).collect();
    }
    let mut classes: BTreeMap<Vec<u64>, usize> = BTreeMap::new();
    let mut class_of = |key: Vec<u64>| {
        let n = classes.len();
        *classes.entry(key).or_insert(n)
    };
    let fills: Vec<Fill> = polygons
        .iter()
        .map(|p| {
            let r = &artifact.regions[p.region];
            let c = p.centroid();
            let theta = slice.theta(c[0], c[1]);
            match colouring {
                Colouring::Region => Fill::Class(p.region),
                Colouring::Law => Fill::Class(class_of(
                    r.law
                        .gain
                        .iter()
                        .flatten()
                        .chain(&r.law.offset)
                        .map(|v| v.to_bits())
                        .collect(),
                )),
                Colouring::Sequence => Fill::Class(class_of(
                    r.mode_sequence.iter().map(|&m| m as u64).collect(),
                )),
                Colouring::Input(k) => Fill::Value(r.law.apply(&theta)[k]),
                Colouring::Cost => Fill::Value(
                    artifact
                        .tree
                        .as_ref()
                        .and_then(|t| {
                            crate::tree::evaluation_cost(t, &artifact.domain, &theta).ok()
                        })
                        .map_or(f64::NAN, |c| c.multiply_adds as f64),
                ),
            }
        })
        .collect();
    let class_count = match colouring {
        Colouring::Region => polygons.len(),
        Colouring::Law | Colouring::Sequence => classes.len(),
        _ => 0,
    };
    let names = &artifact.dimensions.theta_names;
    let fixed: Vec<String> = (0..names.len())
        .filter(|k| !slice.axes.contains(k))
        .map(|k| format!("{} = {}", names[k], short_number(slice.at[k])))
        .collect();
    let what = match colouring {
        Colouring::Region => "region".to_string(),
        Colouring::Law => "distinct law".to_string(),
        Colouring::Sequence => "mode sequence".to_string(),
        Colouring::Input(k) => artifact.dimensions.output_names[k].clone(),
        Colouring::Cost => "multiply-adds of the tree".to_string(),
    };
    let title = format!(
        "{}: {} × {}, colour: {what}",
        artifact.name, names[slice.axes[0]], names[slice.axes[1]]
    );
    let subtitle = if fixed.is_empty() {
        format!("{} polygons", polygons.len())
    } else {
        format!("{} polygons; {}", polygons.len(), fixed.join(", "))
    };
    let legend = legend(artifact, colouring, &polygons, &classes);
    let summary = PlotSummary {
        polygons: polygons.len(),
        classes: class_count,
        title: title.clone(),
    };
    let picture = SlicePicture {
        polygons,
        fills,
        title,
        subtitle,
        xlabel: names[slice.axes[0]].clone(),
        ylabel: names[slice.axes[1]].clone(),
        legend,
        overlays: overlays.to_vec(),
    };
    Ok((picture, summary))
}

/// Legend entries (label, class) when there are few classes.
fn legend(
    artifact: &Artifact,
    colouring: Colouring,
    polygons: &[SlicePolygon],
    classes: &BTreeMap<Vec<u64>, usize>,
) -> Vec<(String, usize)> {
    match colouring {
        Colouring::Sequence if classes.len() <= LEGEND_MAX => {
            let mut seen = BTreeMap::new();
            for p in polygons {
                let s = &artifact.regions[p.region].mode_sequence;
                let key: Vec<u64> = s.iter().map(|&m| m as u64).collect();
                seen.entry(classes[&key])
                    .or_insert_with(|| format!("{s:?}"));
            }
            seen.into_iter().map(|(c, l)| (l, c)).collect()
        }
        Colouring::Region if polygons.len() <= LEGEND_MAX => polygons
            .iter()
            .map(|p| (format!("region {}", p.region), p.region))
            .collect(),
        _ => Vec::new(),
    }
}

/// A class's colour: hues spread by the golden ratio, so neighbours in numbering differ.
fn class_colour(class: usize) -> RGBColor {
    let h = (class as f64 * 0.618_033_988_749_895).fract();
    let (r, g, b) = HSLColor(h, 0.55, 0.62).rgb();
    RGBColor(r, g, b)
}

/// A value's colour on a blue–yellow scale (t ∈ [0, 1]); grey for NaN.
fn scale_colour(t: f64) -> RGBColor {
    if !t.is_finite() {
        return RGBColor(160, 160, 160);
    }
    let t = t.clamp(0.0, 1.0);
    let lerp = |a: f64, b: f64| (a + (b - a) * t).round() as u8;
    RGBColor(lerp(40.0, 250.0), lerp(60.0, 220.0), lerp(150.0, 30.0))
}

struct SlicePicture {
    polygons: Vec<SlicePolygon>,
    fills: Vec<Fill>,
    title: String,
    subtitle: String,
    xlabel: String,
    ylabel: String,
    legend: Vec<(String, usize)>,
    overlays: Vec<Trajectory>,
}

impl SlicePicture {
    fn view(&self) -> ((f64, f64), (f64, f64)) {
        let (mut x0, mut x1, mut y0, mut y1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        // The trajectories drawn over the slice are in view too.
        let overlay_points = self.overlays.iter().flat_map(|t| &t.points);
        for v in self
            .polygons
            .iter()
            .flat_map(|p| &p.vertices)
            .chain(overlay_points)
        {
            x0 = x0.min(v[0]);
            x1 = x1.max(v[0]);
            y0 = y0.min(v[1]);
            y1 = y1.max(v[1]);
        }
        if !(x0 < x1 && y0 < y1) {
            return ((-1.0, 1.0), (-1.0, 1.0));
        }
        let (px, py) = (0.04 * (x1 - x0), 0.04 * (y1 - y0));
        ((x0 - px, x1 + px), (y0 - py, y1 + py))
    }
}

impl Draw for SlicePicture {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        let root = titled_page(root, &self.title)?;
        let values: Vec<f64> = self
            .fills
            .iter()
            .filter_map(|f| match f {
                Fill::Value(v) if v.is_finite() => Some(*v),
                _ => None,
            })
            .collect();
        let (lo, hi) = values
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
                (l.min(*v), h.max(*v))
            });
        let scaled = !values.is_empty();
        let (plot_area, side) = root.split_horizontally(SIZE.0 - 220);
        let ((x0, x1), (y0, y1)) = self.view();
        let mut chart = ChartBuilder::on(&plot_area)
            .caption(&self.subtitle, ("sans-serif", 18).into_font())
            .margin(14)
            .x_label_area_size(50)
            .y_label_area_size(90)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc(&self.xlabel)
            .y_desc(&self.ylabel)
            .label_style(("sans-serif", 15).into_font())
            .axis_desc_style(("sans-serif", 18).into_font())
            .light_line_style(RGBColor(238, 238, 238))
            .x_label_formatter(&|v| short_number(*v))
            .y_label_formatter(&|v| short_number(*v))
            .draw()
            .map_err(e)?;
        for (p, fill) in self.polygons.iter().zip(&self.fills) {
            let colour = match fill {
                Fill::Class(c) => class_colour(*c),
                Fill::Value(v) => scale_colour(if hi > lo { (v - lo) / (hi - lo) } else { 0.5 }),
            };
            let pts: Vec<(f64, f64)> = p.vertices.iter().map(|v| (v[0], v[1])).collect();
            chart
                .draw_series(std::iter::once(Polygon::new(pts.clone(), colour.filled())))
                .map_err(e)?;
            let mut ring = pts;
            ring.push(ring[0]);
            chart
                .draw_series(std::iter::once(PathElement::new(
                    ring,
                    RGBColor(60, 60, 60).stroke_width(1),
                )))
                .map_err(e)?;
        }
        // Trajectories over the polygons: a dark line each, a ring at the start.
        for (k, t) in self.overlays.iter().enumerate() {
            let colour = overlay_colour(k);
            let pts: Vec<(f64, f64)> = t.points.iter().map(|p| (p[0], p[1])).collect();
            chart
                .draw_series(std::iter::once(PathElement::new(
                    pts.clone(),
                    colour.stroke_width(3),
                )))
                .map_err(e)?;
            if let Some(&start) = pts.first() {
                chart
                    .draw_series(std::iter::once(Circle::new(
                        start,
                        7,
                        colour.stroke_width(3),
                    )))
                    .map_err(e)?;
            }
        }
        let font = ("sans-serif", 16).into_font();
        let below = 120 + 30 * self.legend.len().max(if scaled { 20 } else { 0 }) as i32;
        for (k, t) in self.overlays.iter().enumerate() {
            let y = below + 30 + 30 * k as i32;
            side.draw(&Rectangle::new(
                [(10, y + 8), (36, y + 12)],
                overlay_colour(k).filled(),
            ))
            .map_err(e)?;
            side.draw(&Text::new(t.label.clone(), (44, y + 2), font.clone()))
                .map_err(e)?;
        }
        if scaled {
            // A colour bar: 20 steps from the smallest value (bottom) to the largest (top).
            let steps = 20;
            for s in 0..steps {
                let t = s as f64 / (steps - 1) as f64;
                let y = 700 - s * 25;
                side.draw(&Rectangle::new(
                    [(30, y - 25), (70, y)],
                    scale_colour(t).filled(),
                ))
                .map_err(e)?;
            }
            side.draw(&Text::new(short_number(hi), (80, 200), font.clone()))
                .map_err(e)?;
            side.draw(&Text::new(short_number(lo), (80, 690), font.clone()))
                .map_err(e)?;
        } else {
            for (row, (label, class)) in self.legend.iter().enumerate() {
                let y = 120 + row as i32 * 30;
                side.draw(&Rectangle::new(
                    [(10, y), (36, y + 20)],
                    class_colour(*class).filled(),
                ))
                .map_err(e)?;
                side.draw(&Text::new(label.clone(), (44, y + 2), font.clone()))
                    .map_err(e)?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clipping_a_square_by_a_diagonal_halves_it() {
        let square = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        let half = clip(&square, [1.0, 1.0], 1.0);
        assert!((signed_area(&half) - 0.5).abs() < 1e-15, "{half:?}");
        assert!(clip(&square, [1.0, 0.0], -0.5).is_empty());
        assert_eq!(clip(&square, [1.0, 0.0], 2.0), square.to_vec());
    }
}
