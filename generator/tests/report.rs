//! `tessera report`: a self-contained page that says what the artifact is, checked as a person
//! would read it — rendered by headless Chromium (installed by `.ci/run`), its text checked for
//! the artifact's numbers and its screenshot written for a look.

use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_tessera");

fn repo(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(rel)
}

fn tessera(args: &[&str]) -> std::process::Output {
    Command::new(BIN).args(args).output().unwrap()
}

fn ok(out: std::process::Output) -> String {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The first Chromium on the PATH, if any.
fn chromium() -> Option<&'static str> {
    ["chromium", "chromium-browser", "google-chrome"]
        .into_iter()
        .find(|c| {
            Command::new(c)
                .arg("--version")
                .output()
                .is_ok_and(|o| o.status.success())
        })
}

/// Chromium's headless run on `page` with `args`: its stdout.
fn headless(browser: &str, page: &Path, args: &[&str]) -> String {
    let url = format!("file://{}", page.display());
    let out = Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--hide-scrollbars",
        ])
        .args(args)
        .arg(&url)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{browser} on {url}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn report_pages_say_what_the_artifact_is_and_render_offline() {
    let dir = std::env::temp_dir().join(format!("tessera-report-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let d = dir.to_str().unwrap();

    // A linear controller of generated/ and a PWA one synthesised here, verified.
    let linear = repo("generated/double_integrator_n10.json");
    ok(tessera(&["report", linear.to_str().unwrap(), "-o", d]));
    ok(tessera(&[
        "synth",
        repo("problems/pwa_two_mode_n3.toml").to_str().unwrap(),
        "-o",
        d,
        "--quiet",
    ]));
    let pwa = dir.join("pwa_two_mode_n3.json");
    let verification = ok(tessera(&[
        "verify",
        pwa.to_str().unwrap(),
        "--samples",
        "200",
        "--json",
    ]));
    let verify_json = dir.join("verify.json");
    std::fs::write(&verify_json, &verification).unwrap();
    ok(tessera(&[
        "report",
        pwa.to_str().unwrap(),
        "-o",
        d,
        "--verify-json",
        verify_json.to_str().unwrap(),
    ]));

    let pages = [
        (
            dir.join("double_integrator_n10.html"),
            vec![
                "regions: 83, distinct laws: 7",
                "Regions (83)",
                "x1 × x2, colour: distinct law",
                "Cut along x1",
            ],
        ),
        (
            dir.join("pwa_two_mode_n3.html"),
            vec![
                "Verification",
                "PASSED",
                "colour: mode sequence",
                "mode sequence, active set",
                "pwa: 2 modes",
            ],
        ),
    ];
    for (page, says) in &pages {
        let html = std::fs::read_to_string(page).unwrap();
        // Self-contained: nothing fetched, nothing run.
        for forbidden in ["<script", "src=\"http", "href=\"http", "@import", "url("] {
            assert!(!html.contains(forbidden), "{}: {forbidden}", page.display());
        }
        assert!(html.matches("<svg").count() >= 2, "{}", page.display());
        for s in says {
            assert!(html.contains(s), "{}: {s:?} missing", page.display());
        }
    }
    // A verification that is not JSON is refused by name, and no page is left half-written.
    let bad = dir.join("bad.json");
    std::fs::write(&bad, "not json").unwrap();
    let out = tessera(&[
        "report",
        pwa.to_str().unwrap(),
        "-o",
        d,
        "--verify-json",
        bad.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("not JSON"));
    assert!(std::fs::read_to_string(&pages[1].0)
        .unwrap()
        .contains("PASSED"));

    let Some(browser) = chromium() else {
        eprintln!(
            "SKIPPED the rendering half: no chromium on the PATH (`.ci/run` installs it; \
             `apt-get install chromium`)"
        );
        let _ = std::fs::remove_dir_all(&dir);
        return;
    };
    for (page, says) in &pages {
        // The text as the browser laid it out (the DOM after parsing).
        let dom = headless(browser, page, &["--dump-dom"]);
        for s in says {
            let s = s.replace('&', "&amp;");
            assert!(dom.contains(&s), "{}: {s:?} not rendered", page.display());
        }
        let shot = page.with_extension("png");
        headless(
            browser,
            page,
            &[
                &format!("--screenshot={}", shot.display()),
                "--window-size=1300,3000",
            ],
        );
        let png = std::fs::read(&shot).unwrap();
        assert_eq!(&png[1..4], b"PNG", "{}", shot.display());
        // A blank page compresses to a few kilobytes; this one has tables and pictures.
        assert!(
            png.len() > 50_000,
            "{}: {} bytes",
            shot.display(),
            png.len()
        );
        eprintln!("screenshot: {}", shot.display());
    }
    let _ = std::fs::remove_dir_all(&dir);
}
