//! `tessera report`: one self-contained HTML page per artifact — what `tessera info --review`
//! says, the tree's statistics, default slices and a cut as inline SVG, the last verification
//! (when given), the problem it came from and a table of the regions. No script, no stylesheet
//! or font from elsewhere: the page opens offline and can be archived beside the controller.

use std::fmt::Write;
use std::path::{Path, PathBuf};

use crate::artifact::Artifact;
use crate::partition_plot::{line_svg, slice_svg, Colouring, Line, Slice};
use crate::sim::plot::short_number;

/// At most this many regions are listed in the page's table (the rest are counted): the
/// paper's M = 3 (14 971) fits, the M = 5 (92 840) would make a page of 60 MB.
pub const REPORT_MAX_REGIONS: usize = 20_000;

/// `text` with `&`, `<`, `>` and `"` escaped for HTML.
fn escape(text: &str) -> String {
    let mut s = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => s.push_str("&amp;"),
            '<' => s.push_str("&lt;"),
            '>' => s.push_str("&gt;"),
            '"' => s.push_str("&quot;"),
            c => s.push(c),
        }
    }
    s
}

/// An SVG document as an element to inline (without its XML declaration).
fn inline_svg(svg: &str) -> &str {
    match svg.find("<svg") {
        Some(i) => &svg[i..],
        None => svg,
    }
}

/// One output's law as text: `u1 = 0.5·x1 − 2·x2 + 0.1`.
fn law_text(artifact: &Artifact, gain: &[f64], offset: f64, name: &str) -> String {
    let names = &artifact.dimensions.theta_names;
    let mut s = format!("{name} =");
    let mut first = true;
    for (g, n) in gain.iter().zip(names) {
        // Coefficients that print as 0 (rounding noise below 1e-12) are left out.
        if short_number(*g) == "0" {
            continue;
        }
        let sign = if *g < 0.0 {
            "−"
        } else if first {
            ""
        } else {
            "+"
        };
        let _ = write!(s, " {sign}{}·{n}", short_number(g.abs()));
        first = false;
    }
    if short_number(offset) != "0" || first {
        let sign = if offset < 0.0 {
            "−"
        } else if first {
            ""
        } else {
            "+"
        };
        let _ = write!(s, " {sign}{}", short_number(offset.abs()));
    }
    s
}

/// The page for `artifact`; `verification` is the JSON that `tessera verify --json` wrote.
pub fn report_html(
    artifact: &Artifact,
    verification: Option<&serde_json::Value>,
) -> Result<String, String> {
    let a = artifact;
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <title>{name} — Tessera report</title>\n<style>\n\
         body {{ font-family: sans-serif; margin: 2em auto; max-width: 1250px; color: #222; }}\n\
         pre {{ background: #f6f6f6; padding: 0.8em; overflow-x: auto; }}\n\
         table {{ border-collapse: collapse; }}\n\
         td, th {{ border: 1px solid #ccc; padding: 0.2em 0.5em; text-align: left; vertical-align: top; }}\n\
         .passed {{ color: #060; font-weight: bold; }} .failed {{ color: #a00; font-weight: bold; }}\n\
         svg {{ max-width: 100%; height: auto; }}\n</style>\n</head>\n<body>\n\
         <h1>{name}</h1>\n<p>{kind:?} artifact written by tessera {version}, problem hash <code>{hash}</code>.</p>\n",
        name = escape(&a.name),
        kind = a.kind,
        version = escape(&a.tool_version),
        hash = escape(&a.problem_hash),
    );
    let _ = write!(
        h,
        "<h2 id=\"summary\">Summary</h2>\n<pre>{}</pre>\n",
        escape(&crate::review::summary(a))
    );
    // The tree's statistics, one per row.
    match &a.tree {
        Some(t) => {
            let s = &t.stats;
            let rows: [(&str, String); 11] = [
                ("depth", s.depth.to_string()),
                ("nodes", s.nodes.to_string()),
                ("leaves", s.leaves.to_string()),
                ("hyperplanes", s.hyperplanes.to_string()),
                ("distinct laws", s.laws.to_string()),
                (
                    "candidates per leaf, at most",
                    s.max_candidates_per_leaf.to_string(),
                ),
                (
                    "worst-case comparisons",
                    s.worst_case_comparisons.to_string(),
                ),
                (
                    "worst-case boundary checks",
                    s.worst_case_boundary_checks.to_string(),
                ),
                (
                    "worst-case multiply-adds",
                    s.worst_case_multiply_adds.to_string(),
                ),
                ("tables, f64 (bytes)", s.bytes_f64.to_string()),
                ("tables, f32 (bytes)", s.bytes_f32.to_string()),
            ];
            h.push_str("<h2 id=\"tree\">Search tree</h2>\n<table>\n");
            for (k, v) in rows {
                let _ = writeln!(h, "<tr><th>{k}</th><td>{v}</td></tr>");
            }
            h.push_str("</table>\n");
        }
        None => h.push_str(
            "<h2 id=\"tree\">Search tree</h2>\n<p>None: the artifact was synthesised with \
             <code>--no-tree</code>; evaluators search the regions one by one.</p>\n",
        ),
    }
    if let Some(v) = verification {
        h.push_str(&verification_section(v));
    }
    // Default pictures: the slice through θ's first two entries at the domain's centre (by
    // law, and by mode sequence for a PWA artifact) and the cut along θ's first entry.
    h.push_str("<h2 id=\"slices\">Slices</h2>\n");
    if a.dimensions.ntheta >= 2 {
        let slice = Slice::parse(a, None, None)?;
        let mut colourings = vec![Colouring::Law];
        if a.overlapping {
            colourings.push(Colouring::Sequence);
        }
        for c in colourings {
            let (svg, summary) = slice_svg(a, &slice, c, &[])?;
            let _ = write!(
                h,
                "<figure>\n{}\n<figcaption>{} ({} polygons)</figcaption>\n</figure>\n",
                inline_svg(&svg),
                escape(&summary.title),
                summary.polygons
            );
        }
    } else {
        h.push_str("<p>θ has one entry: no slice (see the cut below).</p>\n");
    }
    let first = &a.dimensions.theta_names[0];
    let line = Line::parse(a, first, None)?;
    let (svg, summary) = line_svg(a, &line)?;
    let _ = write!(
        h,
        "<h2 id=\"cut\">Cut along {}</h2>\n<figure>\n{}\n<figcaption>{} ({} region pieces, \
         {} of {} samples outside)</figcaption>\n</figure>\n",
        escape(first),
        inline_svg(&svg),
        escape(&summary.title),
        summary.pieces,
        summary.outside,
        summary.samples
    );
    h.push_str(&regions_section(a));
    let problem = serde_json::to_string_pretty(&a.problem).unwrap_or_default();
    let _ = write!(
        h,
        "<h2 id=\"problem\">Problem</h2>\n<details><summary>The problem the artifact was \
         synthesised from (as embedded in it)</summary>\n<pre>{}</pre>\n</details>\n\
         </body>\n</html>\n",
        escape(&problem)
    );
    Ok(h)
}

/// The verification's verdict, its scalar fields and its failures.
fn verification_section(v: &serde_json::Value) -> String {
    let mut h = String::from("<h2 id=\"verification\">Verification</h2>\n");
    let passed = v.get("passed").and_then(serde_json::Value::as_bool);
    let _ = writeln!(
        h,
        "<p>Result: {}</p>",
        match passed {
            Some(true) => "<span class=\"passed\">PASSED</span>",
            Some(false) => "<span class=\"failed\">FAILED</span>",
            None => "unknown (the JSON has no <code>passed</code> field)",
        }
    );
    if let Some(map) = v.as_object() {
        h.push_str("<table>\n");
        for (k, x) in map {
            let text = match x {
                serde_json::Value::Number(n) => match n.as_f64() {
                    // Errors of 1e-14 are not "0": small and large values in exponent form.
                    Some(f) if n.is_f64() && f != 0.0 && !(1e-3..1e6).contains(&f.abs()) => {
                        format!("{f:.2e}")
                    }
                    Some(f) if n.is_f64() => short_number(f),
                    _ => n.to_string(),
                },
                serde_json::Value::Bool(b) => b.to_string(),
                serde_json::Value::String(s) => s.clone(),
                _ => continue,
            };
            let _ = writeln!(
                h,
                "<tr><th>{}</th><td>{}</td></tr>",
                escape(k),
                escape(&text)
            );
        }
        h.push_str("</table>\n");
        if let Some(failures) = map.get("failures").and_then(|f| f.as_array()) {
            if !failures.is_empty() {
                h.push_str("<ul>\n");
                for f in failures {
                    let text = f.as_str().map_or_else(|| f.to_string(), str::to_string);
                    let _ = writeln!(h, "<li>{}</li>", escape(&text));
                }
                h.push_str("</ul>\n");
            }
        }
    }
    h
}

/// A row per region (the first [`REPORT_MAX_REGIONS`]): active set or mode sequence, law, and
/// the value at the region's Chebyshev centre.
fn regions_section(a: &Artifact) -> String {
    let mut h = format!("<h2 id=\"regions\">Regions ({})</h2>\n", a.regions.len());
    if a.regions.len() > REPORT_MAX_REGIONS {
        let _ = writeln!(
            h,
            "<p>The first {REPORT_MAX_REGIONS} of {} are listed; <code>tessera info</code> and \
             the artifact itself hold all of them.</p>",
            a.regions.len()
        );
    }
    let _ = writeln!(
        h,
        "<table>\n<tr><th>region</th><th>{}</th><th>law</th><th>value at its centre</th></tr>",
        if a.overlapping {
            "mode sequence, active set"
        } else {
            "active set"
        }
    );
    for (i, r) in a.regions.iter().take(REPORT_MAX_REGIONS).enumerate() {
        let set = if a.overlapping {
            format!("{:?}, {:?}", r.mode_sequence, r.active_set)
        } else {
            format!("{:?}", r.active_set)
        };
        let law: Vec<String> = r
            .law
            .gain
            .iter()
            .zip(&r.law.offset)
            .zip(&a.dimensions.output_names)
            .map(|((g, o), n)| escape(&law_text(a, g, *o, n)))
            .collect();
        let _ = writeln!(
            h,
            "<tr><td>{i}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            escape(&set),
            law.join("<br>"),
            short_number(r.value.at(&r.center))
        );
    }
    h.push_str("</table>\n");
    h
}

/// Writes `DIR/<name>.html` (through a temporary file, [`crate::output::write_file`]); reads
/// the verification JSON from `verify_json` when given.
pub fn write_report(
    artifact: &Artifact,
    dir: &Path,
    verify_json: Option<&Path>,
) -> Result<PathBuf, String> {
    let verification = match verify_json {
        None => None,
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .map_err(|e| format!("--verify-json {}: {e}", p.display()))?;
            Some(
                serde_json::from_str::<serde_json::Value>(&text).map_err(|e| {
                    format!(
                    "--verify-json {}: not JSON ({e}); pass the file `tessera verify --json` wrote",
                    p.display()
                )
                })?,
            )
        }
    };
    let html = report_html(artifact, verification.as_ref())?;
    crate::output::check_name("name", &artifact.name).map_err(|e| e.to_string())?;
    std::fs::create_dir_all(dir)
        .map_err(|e| format!("cannot create output directory `{}`: {e}", dir.display()))?;
    let path = dir.join(format!("{}.html", artifact.name));
    crate::output::write_file(&path, html.as_bytes()).map_err(|e| e.to_string())?;
    Ok(path)
}
