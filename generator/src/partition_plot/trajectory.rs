//! Closed-loop trajectories read from a `tessera simulate` CSV, to draw over a slice.

use std::path::Path;

use plotters::style::RGBColor;

use crate::points::{detect_separator, split_row};

/// One controller's trajectory on the slice's two axes.
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectory {
    /// The CSV's `controller` column (or the file name when it has none).
    pub label: String,
    pub points: Vec<[f64; 2]>,
}

/// At most this many trajectories of one CSV are drawn (a scenario flies a few controllers).
pub const MAX_TRAJECTORIES: usize = 8;

/// The trajectories in the CSV at `path`: columns `x` and `y` (by header name), one trajectory
/// per value of the `controller` column, in order of first appearance. Rows whose status is not
/// `ok` are kept (the state is still the plant's); rows with a non-numeric cell in either column
/// are refused with their line number.
pub fn read_trajectories(path: &Path, x: &str, y: &str) -> Result<Vec<Trajectory>, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("--trajectory {}: {e}", path.display()))?;
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
    let mut lines = text.lines().enumerate();
    let Some((_, header)) = lines.next() else {
        return Err(format!(
            "--trajectory {}: the file is empty",
            path.display()
        ));
    };
    // Rows split as `tessera eval --points` splits them (separator of the first row, quotes).
    let separator = detect_separator(header);
    let split = |number: usize, line: &str| {
        split_row(line, separator).map_err(|(c, m)| {
            format!(
                "--trajectory {}: line {number}, column {c}: {m}",
                path.display()
            )
        })
    };
    let header = split(1, header)?;
    let columns: Vec<&str> = header.iter().map(|c| c.trim()).collect();
    let find = |name: &str| {
        columns.iter().position(|c| *c == name).ok_or_else(|| {
            format!(
                "--trajectory {}: no column named {name:?} (its columns are {}); name the two \
                 columns with --trajectory-columns X,Y",
                path.display(),
                columns.join(", ")
            )
        })
    };
    let (cx, cy) = (find(x)?, find(y)?);
    let label_column = columns.iter().position(|c| *c == "controller");
    let fallback = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let mut out: Vec<Trajectory> = Vec::new();
    for (number, line) in lines {
        if line.trim().is_empty() {
            continue;
        }
        let cells = split(number + 1, line)?;
        let cell = |c: usize, name: &str| -> Result<f64, String> {
            let raw = cells.get(c).map(|s| s.trim()).unwrap_or("");
            raw.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    format!(
                        "--trajectory {}: line {}, column {name}: {raw:?} is not a finite number",
                        path.display(),
                        number + 1
                    )
                })
        };
        let point = [cell(cx, x)?, cell(cy, y)?];
        let label = label_column
            .and_then(|c| cells.get(c))
            .map_or(fallback.clone(), |s| s.trim().to_string());
        match out.iter().position(|t| t.label == label) {
            Some(k) => out[k].points.push(point),
            None if out.len() < MAX_TRAJECTORIES => out.push(Trajectory {
                label,
                points: vec![point],
            }),
            None => {}
        }
    }
    if out.is_empty() {
        return Err(format!(
            "--trajectory {}: the file has a header but no rows",
            path.display()
        ));
    }
    Ok(out)
}

/// The line colour of the `k`-th trajectory: dark, so it reads over any fill.
pub(super) fn overlay_colour(k: usize) -> RGBColor {
    const COLOURS: [RGBColor; 4] = [
        RGBColor(0, 0, 0),
        RGBColor(180, 0, 0),
        RGBColor(0, 0, 170),
        RGBColor(0, 110, 0),
    ];
    COLOURS[k % COLOURS.len()]
}
