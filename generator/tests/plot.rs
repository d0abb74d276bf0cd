//! `tessera plot` and `tessera::partition_plot`: the slice's polygons are exactly where the
//! controller answers, region by region; the command writes readable SVG and PNG and refuses bad
//! arguments by name.

use std::path::{Path, PathBuf};
use std::process::Command;

use tessera::artifact::Artifact;
use tessera::evaluate::{evaluate, Evaluation};
use tessera::partition_plot::{slice_polygons, Slice, SlicePolygon};

const BIN: &str = env!("CARGO_BIN_EXE_tessera");

fn repo(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(rel)
}

fn load(rel: &str) -> Artifact {
    Artifact::from_bytes(&std::fs::read(repo(rel)).unwrap()).unwrap()
}

/// Some(true) when (x, y) lies inside the convex polygon by more than `margin`, Some(false)
/// outside by more than it, None in between.
fn inside(p: &SlicePolygon, x: f64, y: f64, margin: f64) -> Option<bool> {
    let v = &p.vertices;
    let mut worst = f64::NEG_INFINITY;
    for (i, a) in v.iter().enumerate() {
        let b = v[(i + 1) % v.len()];
        let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
        let len = (ex * ex + ey * ey).sqrt();
        if len == 0.0 {
            continue;
        }
        // Counter-clockwise: inside is to the left of every edge.
        let outward = ((x - a[0]) * ey - (y - a[1]) * ex) / len;
        worst = worst.max(outward);
    }
    if worst < -margin {
        Some(true)
    } else if worst > margin {
        Some(false)
    } else {
        None
    }
}

#[test]
fn slice_polygons_are_exactly_where_each_region_answers() {
    let cases = [
        ("generated/double_integrator_n10.json", "x1,x2", None),
        (
            "generated/quadrotor_m1_paper_ts05.json",
            "x1,x2",
            Some("x3=0.05,x4=-0.2"),
        ),
        (
            "generated/quadrotor_m1_paper_ts05_wind.json",
            "x3,x4",
            Some("x1=0.1,gust_phi=0.4"),
        ),
        // PWA: regions of different mode sequences overlap; the evaluator's pick (the lowest
        // value) must be one of the polygons covering the point.
        ("tests/fixtures/pwa_two_mode_n3.json", "x1,x2", None),
    ];
    for (file, axes, at) in cases {
        let a = load(file);
        let slice = Slice::parse(&a, Some(axes), at).unwrap();
        let polygons = slice_polygons(&a, &slice);
        assert!(polygons.len() >= 3, "{file}: {} polygons", polygons.len());
        let [i, j] = slice.axes;
        let (x0, x1, y0, y1) = (
            a.domain.min[i],
            a.domain.max[i],
            a.domain.min[j],
            a.domain.max[j],
        );
        let margin = 1e-7 * (x1 - x0).max(y1 - y0);
        let n = 150;
        let (mut ok, mut outside, mut near) = (0, 0, 0);
        for gx in 0..n {
            for gy in 0..n {
                let x = x0 + (x1 - x0) * (gx as f64 + 0.5) / n as f64;
                let y = y0 + (y1 - y0) * (gy as f64 + 0.5) / n as f64;
                let sides: Vec<Option<bool>> =
                    polygons.iter().map(|p| inside(p, x, y, margin)).collect();
                if sides.iter().any(Option::is_none) {
                    near += 1;
                    continue;
                }
                let covering: Vec<usize> = polygons
                    .iter()
                    .zip(&sides)
                    .filter(|(_, s)| **s == Some(true))
                    .map(|(p, _)| p.region)
                    .collect();
                match evaluate(&a, &slice.theta(x, y)).unwrap() {
                    Evaluation::Ok { region, .. } if a.overlapping => {
                        assert!(
                            covering.contains(&region),
                            "{file} at ({x}, {y}): {covering:?}"
                        );
                        ok += 1;
                    }
                    Evaluation::Ok { region, .. } => {
                        assert_eq!(covering, vec![region], "{file} at ({x}, {y})");
                        ok += 1;
                    }
                    Evaluation::Outside => {
                        assert!(covering.is_empty(), "{file} at ({x}, {y}): {covering:?}");
                        outside += 1;
                    }
                    Evaluation::NonFinite => unreachable!(),
                }
            }
        }
        assert!(ok > 0 && outside > 0, "{file}: {ok} ok, {outside} outside");
        assert!(near * 20 < n * n, "{file}: {near} grid points at an edge");
    }
}

#[test]
fn plot_writes_svg_and_png_and_names_bad_arguments() {
    let dir = std::env::temp_dir().join(format!("tessera-plot-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let artifact = repo("generated/quadrotor_m1_paper_ts05_wind.json");
    let run = |args: &[&str]| Command::new(BIN).args(args).output().unwrap();
    let svg = dir.join("slice.svg");
    let out = run(&[
        "plot",
        artifact.to_str().unwrap(),
        "-o",
        svg.to_str().unwrap(),
        "--slice",
        "x1,x2",
        "--at",
        "gust_phi=0.5",
        "--color",
        "u2",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("quadrotor_m1_paper_ts05_wind: x1 × x2, colour: u2"));
    assert!(text.contains("gust_phi = 0.5"));
    assert!(text.matches("<polygon").count() >= 3);
    let png = dir.join("slice.png");
    for colour in ["law", "region", "cost", "sequence"] {
        let out = run(&[
            "plot",
            artifact.to_str().unwrap(),
            "-o",
            png.to_str().unwrap(),
            "--color",
            colour,
        ]);
        assert!(
            out.status.success(),
            "{colour}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let bytes = std::fs::read(&png).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
    }
    for (args, says) in [
        (vec!["--slice", "x1,nope"], "no parameter named \"nope\""),
        (vec!["--slice", "x1,x1"], "must differ"),
        (vec!["--at", "x1=0.1"], "that entry varies"),
        (vec!["--at", "x3=abc"], "not a finite number"),
        (
            vec!["--color", "speed"],
            "expected region, law, sequence, cost or an output",
        ),
    ] {
        let mut all = vec![
            "plot",
            artifact.to_str().unwrap(),
            "-o",
            svg.to_str().unwrap(),
        ];
        all.extend(args.iter());
        let out = run(&all);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(says), "{args:?}: {err}");
    }
    let out = run(&[
        "plot",
        artifact.to_str().unwrap(),
        "-o",
        dir.join("a.pdf").to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains(".svg or .png"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn line_intervals_are_exactly_where_each_region_answers() {
    use tessera::partition_plot::{line_intervals, Line};
    let cases = [
        (
            "generated/double_integrator_n10.json",
            "x2=-6:6",
            Some("x1=0.5"),
        ),
        (
            "generated/quadrotor_m1_paper_ts05_wind.json",
            "x1",
            Some("gust_phi=0.5,x2=0.1"),
        ),
    ];
    for (file, line, at) in cases {
        let a = load(file);
        let line = Line::parse(&a, line, at).unwrap();
        let intervals = line_intervals(&a, &line);
        assert!(intervals.len() >= 3, "{file}: {intervals:?}");
        let margin = 1e-7 * (line.to - line.from);
        let (mut answered, mut outside) = (0, 0);
        for k in 0..=4000 {
            let t = line.from + (line.to - line.from) * (k as f64 + 0.37) / 4001.0;
            if intervals
                .iter()
                .any(|&(_, a, b)| (t - a).abs() < margin || (t - b).abs() < margin)
            {
                continue;
            }
            match evaluate(&a, &line.theta(t)).unwrap() {
                Evaluation::Ok { region, .. } => {
                    answered += 1;
                    assert!(
                        intervals
                            .iter()
                            .any(|&(r, lo, hi)| r == region && lo < t && t < hi),
                        "{file}: t = {t} answered by region {region}, whose interval misses it"
                    );
                }
                _ => {
                    outside += 1;
                    assert!(
                        intervals.iter().all(|&(_, lo, hi)| !(lo < t && t < hi)),
                        "{file}: t = {t} is outside, yet inside an interval"
                    );
                }
            }
        }
        assert!(
            answered > 1000,
            "{file}: {answered} answered, {outside} outside"
        );
    }
}

#[test]
fn plot_draws_a_cut_and_a_trajectory_and_refuses_bad_ones() {
    let dir = std::env::temp_dir().join(format!("tessera-plot-line-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let run = |args: &[&str]| Command::new(BIN).args(args).output().unwrap();
    let artifact = repo("generated/double_integrator_n10.json");
    let artifact = artifact.to_str().unwrap();
    let svg = dir.join("line.svg");
    let out = run(&[
        "plot",
        artifact,
        "-o",
        svg.to_str().unwrap(),
        "--line",
        "x2=-6:6",
        "--at",
        "x1=0.5",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("double_integrator_n10: x2 from -6 to 6"));
    assert!(text.contains("x1 = 0.5"));
    // One panel per output and one for the value.
    assert!(
        text.contains(">\nu1\n<") && text.contains(">\nvalue\n<"),
        "{text}"
    );

    // A trajectory CSV as `tessera simulate` writes it (two controllers, extra columns).
    let csv = dir.join("run.csv");
    std::fs::write(
        &csv,
        "controller,t,phi,dphi,status\nA,0,3,-1,ok\nA,1,2,-0.5,ok\nA,2,1,0,ok\nB,0,-4,2,ok\nB,1,-2,1,ok\n",
    )
    .unwrap();
    let plain = dir.join("plain.svg");
    let with = dir.join("with.svg");
    let out = run(&["plot", artifact, "-o", plain.to_str().unwrap()]);
    assert!(out.status.success());
    let out = run(&[
        "plot",
        artifact,
        "-o",
        with.to_str().unwrap(),
        "--trajectory",
        csv.to_str().unwrap(),
        "--trajectory-columns",
        "phi,dphi",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("2 trajectories"));
    let lines = |p: &Path| {
        std::fs::read_to_string(p)
            .unwrap()
            .matches("<polyline")
            .count()
    };
    assert!(lines(&with) >= lines(&plain) + 2);
    let with_text = std::fs::read_to_string(&with).unwrap();
    assert!(with_text.contains(">\nA\n<") && with_text.contains(">\nB\n<"));

    let bad = dir.join("bad.csv");
    std::fs::write(&bad, "controller,phi,dphi\nA,1,2\nA,x,2\n").unwrap();
    for (args, says) in [
        (
            vec!["--trajectory", csv.to_str().unwrap()],
            "no column named \"x1\"",
        ),
        (
            vec![
                "--trajectory",
                bad.to_str().unwrap(),
                "--trajectory-columns",
                "phi,dphi",
            ],
            "line 3, column phi: \"x\" is not a finite number",
        ),
        (vec!["--line", "x3"], "no parameter named \"x3\""),
        (vec!["--line", "x1=5:-5"], "FROM must be below TO"),
        (vec!["--line", "x1=-50:5"], "outside the domain"),
        (vec!["--line", "x1", "--at", "x2=99"], "outside the domain"),
        (vec!["--line", "x1", "--at", "x1=1"], "that entry varies"),
        (
            vec!["--line", "x1", "--slice", "x1,x2"],
            "cannot be used with",
        ),
    ] {
        let mut all = vec!["plot", artifact, "-o", svg.to_str().unwrap()];
        all.extend(args.iter());
        let out = run(&all);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(says), "{args:?}: {err}");
    }
    // A refused plot leaves the earlier picture as it was.
    assert!(std::fs::read_to_string(&svg)
        .unwrap()
        .contains("x2 from -6 to 6"));
    let _ = std::fs::remove_dir_all(&dir);
}
