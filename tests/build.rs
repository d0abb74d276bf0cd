//! Compiles the C of every controller in `generated/` and `tests/fixtures/` with the `cc` crate
//! (`-std=c99 -O2`, on top of the crate's target defaults such as `-fPIC`) into the static
//! library `tessera_generated_c`, which is linked into `tessera_tests`:
//!
//! - `generated/<c_name>.json`: the double C as checked in (`generated/<c_name>.c`);
//! - `tests/fixtures/<c_name>.json`: the double C emitted here by `tessera::emit::c` (prefix
//!   `<c_name>`);
//! - both: the float C emitted here with the prefix `<c_name>_f32`.
//!
//! Artifacts without a search tree are skipped with a `cargo:warning` (the C needs the tree).
//! Two artifacts whose C prefixes coincide (same `c_name`, or one's `<c_name>_f32` the other's
//! `<c_name>`) would define the same symbols; the build fails with both paths instead.
//!
//! Writes `$OUT_DIR/c_controllers.rs`: the extern declarations and the table `C_CONTROLLERS`
//! (artifact name, JSON path relative to `tests/`, source directory, dimensions, both entry
//! points), included by `tessera_tests::evalbench`. Used by the C differential test
//! (`tests/tests/c_differential.rs`, every entry), the evaluation benchmark
//! (`benches/evaluate.rs`) and `examples/evalcount.rs` (the `generated/` entries).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use tessera::artifact::Artifact;
use tessera::emit::c::{c_name, emit_c, COptions, CReal};

fn main() {
    let manifest = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap());
    let out = PathBuf::from(std::env::var("OUT_DIR").unwrap());
    println!("cargo:rerun-if-changed=build.rs");

    // (table variant, directory, path of the directory relative to tests/)
    let sources = [
        ("Generated", manifest.join("../generated"), "../generated"),
        ("Fixture", manifest.join("fixtures"), "fixtures"),
    ];

    let mut build = cc::Build::new();
    build
        .std("c99")
        .opt_level(2)
        .warnings(false)
        .include(&sources[0].1)
        .include(&out);
    let mut decls = String::new();
    let mut table = String::new();
    // C prefix -> the JSON it came from, to refuse duplicate symbols.
    let mut prefixes: BTreeMap<String, PathBuf> = BTreeMap::new();
    let mut any = false;
    for (source, dir, relative) in &sources {
        println!("cargo:rerun-if-changed={}", dir.display());
        let mut jsons: Vec<PathBuf> = std::fs::read_dir(dir)
            .map(|d| d.filter_map(|e| e.ok()).map(|e| e.path()).collect())
            .unwrap_or_default();
        jsons.retain(|p| p.extension().is_some_and(|e| e == "json"));
        jsons.sort();

        for json in &jsons {
            println!("cargo:rerun-if-changed={}", json.display());
            let text = std::fs::read_to_string(json).unwrap();
            let artifact = match Artifact::from_json(&text) {
                Ok(a) if a.tree.is_some() => a,
                _ => {
                    println!(
                        "cargo:warning=skipping {} (not a readable artifact with a tree)",
                        json.display()
                    );
                    continue;
                }
            };
            let name = c_name(&artifact.name);
            let float_name = format!("{name}_f32");
            for prefix in [&name, &float_name] {
                if let Some(first) = prefixes.insert(prefix.clone(), json.clone()) {
                    panic!(
                        "tests/build.rs: {} and {} both give C symbols with the prefix `{prefix}` \
                         (c_name of their artifact names); rename one artifact",
                        first.display(),
                        json.display()
                    );
                }
            }
            let checked_in = dir.join(format!("{name}.c"));
            let double_c = if *source == "Generated" && checked_in.exists() {
                println!("cargo:rerun-if-changed={}", checked_in.display());
                println!(
                    "cargo:rerun-if-changed={}",
                    checked_in.with_extension("h").display()
                );
                checked_in
            } else {
                write_emitted(&artifact, CReal::Double, &name, &out)
            };
            let float_c = write_emitted(&artifact, CReal::Float, &float_name, &out);
            build.file(&double_c).file(&float_c);
            any = true;
            writeln!(
                decls,
                "    fn {name}_evaluate(theta: *const f64, u: *mut f64) -> c_int;\n    fn {float_name}_evaluate(theta: *const f32, u: *mut f32) -> c_int;"
            )
            .unwrap();
            let file = format!("{relative}/{}", json.file_name().unwrap().to_str().unwrap());
            writeln!(
                table,
                "    CController {{ artifact: {:?}, file: {file:?}, source: Source::{source}, c_name: {name:?}, ntheta: {}, nu: {}, double: {name}_evaluate, float: {float_name}_evaluate }},",
                artifact.name, artifact.dimensions.ntheta, artifact.dimensions.nout
            )
            .unwrap();
        }
    }
    if any {
        build.compile("tessera_generated_c");
    }
    let rust = format!(
        "// Written by tests/build.rs from generated/*.json and tests/fixtures/*.json.\nextern \"C\" {{\n{decls}}}\n\n/// The controllers of `generated/` and `tests/fixtures/` (with a tree), compiled from C.\npub static C_CONTROLLERS: &[CController] = &[\n{table}];\n"
    );
    std::fs::write(out.join("c_controllers.rs"), rust).unwrap();
}

fn write_emitted(artifact: &Artifact, real: CReal, name: &str, out: &Path) -> PathBuf {
    let files = emit_c(
        artifact,
        &COptions {
            real,
            name: Some(name.to_string()),
        },
    )
    .unwrap_or_else(|e| panic!("emit-c {}: {e}", artifact.name));
    std::fs::write(out.join(format!("{name}.h")), &files.header).unwrap();
    let c = out.join(format!("{name}.c"));
    std::fs::write(&c, &files.source).unwrap();
    c
}
