//! `tessera generate`: the checked-in controllers under `generated/`, rebuilt from their problem
//! files (the "sourcegen" pattern: a test runs the same code in check mode and fails, naming the
//! command, when a checked-in file is stale).
//!
//! `generated/manifest.toml` lists the controllers:
//!
//! ```toml
//! [[controller]]
//! problem = "problems/double_integrator_n10.toml"   # relative to the workspace root
//! ```
//!
//! For each controller named `<name>` (the problem's `name`) the files are
//! `generated/<name>.json` (artifact), `generated/<name>.rs` (Rust, f64), with the C
//! emitter `generated/<name>.h` and `generated/<name>.c` (double), and `generated/<name>.slice.svg`
//! (the default slice of its partition, [`crate::partition_plot`]); plus `generated/registry.rs`,
//! which lists every Rust module for the `tessera` binary. The workspace root is the
//! parent of the manifest's directory. Synthesis is deterministic, so regenerating an unchanged
//! problem rewrites identical bytes.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::emit::rust::{emit_rust_file, RustOptions};
use crate::synth::{synthesize, SynthOptions};

/// The command that rewrites `generated/`, quoted in every staleness message.
pub const REGENERATE_COMMAND: &str = "cargo run --release -- generate";

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Manifest {
    controller: Vec<ControllerEntry>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ControllerEntry {
    /// Problem file, relative to the workspace root.
    problem: PathBuf,
}

#[derive(Debug, thiserror::Error)]
pub enum GenerateError {
    #[error("cannot read `{path}`: {message}")]
    Io { path: PathBuf, message: String },
    #[error("manifest `{path}`: {message} (expected `[[controller]]` tables with `problem = \"problems/X.toml\"`)")]
    Manifest { path: PathBuf, message: String },
    #[error("controller `{problem}`: {message}")]
    Controller { problem: PathBuf, message: String },
}

/// One output file and what it should contain.
#[derive(Clone, Debug)]
pub struct GeneratedFile {
    pub path: PathBuf,
    pub contents: String,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Rewrite files whose contents differ.
    Write,
    /// Only compare; report stale files.
    Check,
}

#[derive(Clone, Debug, Default)]
pub struct Report {
    /// Files whose contents were (Write) or would be (Check) changed, or are missing.
    pub stale: Vec<PathBuf>,
    /// Files that already matched.
    pub fresh: Vec<PathBuf>,
    /// Files under `generated/` that no controller produces (besides the manifest).
    pub orphans: Vec<PathBuf>,
}

impl Report {
    pub fn is_fresh(&self) -> bool {
        self.stale.is_empty() && self.orphans.is_empty()
    }
}

/// The files of one controller, from its problem file.
pub fn render(root: &Path, problem: &Path) -> Result<Vec<GeneratedFile>, GenerateError> {
    let err = |message: String| GenerateError::Controller {
        problem: problem.to_path_buf(),
        message,
    };
    let p = crate::problem::load(&root.join(problem)).map_err(|e| err(e.to_string()))?;
    let artifact = synthesize(&p, &SynthOptions::default()).map_err(|e| err(e.to_string()))?;
    let dir = root.join("generated");
    let rust =
        emit_rust_file(&artifact, &RustOptions::default()).map_err(|e| err(e.to_string()))?;
    let mut files = vec![
        GeneratedFile {
            path: dir.join(format!("{}.json", artifact.name)),
            contents: artifact.to_json(),
        },
        GeneratedFile {
            path: dir.join(format!("{}.rs", artifact.name)),
            contents: rust,
        },
    ];
    files.extend(render_c(&artifact, &dir).map_err(err)?);
    files.push(render_slice(&artifact, &dir).map_err(err)?);
    Ok(files)
}

/// The default slice of a controller, `generated/<name>.slice.svg`: θ's first two entries at
/// the domain's centre, coloured by distinct law (and by mode sequence for a PWA artifact), so
/// that a review of a regenerated controller shows what moved, not only that counts changed.
/// A controller whose θ has one entry gets the cut along it instead.
fn render_slice(artifact: &crate::artifact::Artifact, dir: &Path) -> Result<GeneratedFile, String> {
    use crate::partition_plot::{line_svg, slice_svg, Colouring, Line, Slice};
    let svg = if artifact.dimensions.ntheta >= 2 {
        let slice = Slice::parse(artifact, None, None)?;
        let colouring = if artifact.overlapping {
            Colouring::Sequence
        } else {
            Colouring::Law
        };
        slice_svg(artifact, &slice, colouring, &[])?.0
    } else {
        let line = Line::parse(artifact, &artifact.dimensions.theta_names[0], None)?;
        line_svg(artifact, &line)?.0
    };
    Ok(GeneratedFile {
        path: dir.join(format!("{}.slice.svg", artifact.name)),
        contents: svg,
    })
}

/// The C files of a controller (double precision; `tessera emit-c --float` for firmware without
/// a double-precision FPU).
fn render_c(
    artifact: &crate::artifact::Artifact,
    dir: &Path,
) -> Result<Vec<GeneratedFile>, String> {
    let c = crate::emit::c::emit_c(artifact, &crate::emit::c::COptions::default())
        .map_err(|e| e.to_string())?;
    Ok(vec![
        GeneratedFile {
            path: dir.join(format!("{}.h", c.name)),
            contents: c.header,
        },
        GeneratedFile {
            path: dir.join(format!("{}.c", c.name)),
            contents: c.source,
        },
    ])
}

/// The file name of the registry that `include!`s every generated Rust module (see
/// [`render_registry`]).
pub const REGISTRY_FILE: &str = "registry.rs";

/// `generated/registry.rs`: every generated Rust module, for the `tessera` binary (feature
/// `shipped`), which includes this file so that `tessera simulate` and the demo fly exactly the
/// code that ships. It expects a macro `shipped_controller!(module)` at the include site.
fn render_registry(dir: &Path, files: &[GeneratedFile]) -> GeneratedFile {
    let mut names: Vec<String> = files
        .iter()
        .filter(|f| f.path.extension().is_some_and(|e| e == "rs"))
        .filter_map(|f| f.path.file_stem().map(|s| s.to_string_lossy().into_owned()))
        .collect();
    names.sort();
    let mut text = String::from(
        "// @generated by `tessera generate` from generated/manifest.toml; do not edit.\n\
         // Every controller under generated/, for the tessera binary (feature `shipped`).\n\n",
    );
    for n in &names {
        text.push_str(&format!(
            "include!(concat!(env!(\"CARGO_MANIFEST_DIR\"), \"/../generated/{n}.rs\"));\n"
        ));
    }
    text.push_str("\n/// (artifact name, evaluator) of every shipped controller.\n");
    text.push_str("pub const SHIPPED: &[Shipped] = &[\n");
    for n in &names {
        let m = crate::emit::rust::module_name(n);
        text.push_str(&format!("    shipped_controller!({m}),\n"));
    }
    text.push_str("];\n");
    GeneratedFile {
        path: dir.join(REGISTRY_FILE),
        contents: text,
    }
}

/// Regenerates (or checks) every controller of the manifest. `progress` is called with each
/// problem path before it is synthesised.
pub fn run(
    manifest: &Path,
    mode: Mode,
    mut progress: impl FnMut(&Path),
) -> Result<Report, GenerateError> {
    let text = std::fs::read_to_string(manifest).map_err(|e| GenerateError::Io {
        path: manifest.to_path_buf(),
        message: e.to_string(),
    })?;
    let parsed: Manifest = toml::from_str(&text).map_err(|e| GenerateError::Manifest {
        path: manifest.to_path_buf(),
        message: e.to_string(),
    })?;
    let generated_dir = manifest.parent().unwrap_or(Path::new("."));
    let root = generated_dir.parent().unwrap_or(Path::new("."));
    let mut report = Report::default();
    let mut produced = vec![manifest.to_path_buf()];
    let mut files = Vec::new();
    for entry in &parsed.controller {
        progress(&entry.problem);
        files.extend(render(root, &entry.problem)?);
    }
    files.push(render_registry(generated_dir, &files));
    // Every stale file staged, then all renamed into place: a failure changes none of them.
    let mut staged = crate::output::Staged::new();
    let io = |e: crate::output::WriteError| GenerateError::Io {
        path: e.path,
        message: e.source.to_string(),
    };
    for file in files {
        let current = std::fs::read_to_string(&file.path).ok();
        if current.as_deref() == Some(file.contents.as_str()) {
            report.fresh.push(file.path.clone());
        } else {
            if mode == Mode::Write {
                staged.add(&file.path, &file.contents).map_err(io)?;
            }
            report.stale.push(file.path.clone());
        }
        produced.push(file.path);
    }
    staged.commit().map_err(io)?;
    let listing = std::fs::read_dir(generated_dir).map_err(|e| GenerateError::Io {
        path: generated_dir.to_path_buf(),
        message: e.to_string(),
    })?;
    let mut orphans: Vec<PathBuf> = listing
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file() && !produced.iter().any(|q| same_file(q, p)))
        .collect();
    orphans.sort();
    report.orphans = orphans;
    Ok(report)
}

fn same_file(a: &Path, b: &Path) -> bool {
    a.file_name() == b.file_name()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("tessera-generate-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("generated")).unwrap();
        std::fs::create_dir_all(dir.join("problems")).unwrap();
        let di = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../problems/double_integrator_n2.toml"
        );
        std::fs::copy(di, dir.join("problems/di.toml")).unwrap();
        std::fs::write(
            dir.join("generated/manifest.toml"),
            "[[controller]]\nproblem = \"problems/di.toml\"\n",
        )
        .unwrap();
        dir
    }

    #[test]
    fn write_then_check_is_fresh_and_a_touched_file_is_stale() {
        let dir = scratch("cycle");
        let manifest = dir.join("generated/manifest.toml");
        let first = run(&manifest, Mode::Check, |_| {}).unwrap();
        assert!(!first.is_fresh(), "nothing written yet");
        run(&manifest, Mode::Write, |_| {}).unwrap();
        let again = run(&manifest, Mode::Check, |_| {}).unwrap();
        assert!(again.is_fresh(), "{again:?}");
        let rs = again
            .fresh
            .iter()
            .find(|p| p.extension().is_some_and(|e| e == "rs"))
            .unwrap();
        std::fs::write(rs, "// edited by hand\n").unwrap();
        std::fs::write(dir.join("generated/leftover.c"), "").unwrap();
        let stale = run(&manifest, Mode::Check, |_| {}).unwrap();
        assert_eq!(stale.stale, vec![rs.clone()]);
        assert_eq!(stale.orphans.len(), 1);
    }

    #[test]
    fn a_bad_manifest_names_the_fix() {
        let dir = scratch("bad");
        let manifest = dir.join("generated/manifest.toml");
        std::fs::write(&manifest, "[[controller]]\nproblme = \"x\"\n").unwrap();
        let e = run(&manifest, Mode::Check, |_| {}).unwrap_err().to_string();
        assert!(e.contains("problme") && e.contains("[[controller]]"), "{e}");
    }
}
