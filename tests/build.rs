//! Compiles every controller in `generated/` into the static library `tessera_generated_c`, for
//! the evaluation benchmark (`benches/evaluate.rs`) and `examples/evalcount.rs`: the double C as
//! checked in (`generated/<c_name>.c`), and float C emitted here by `tessera::emit::c` with the
//! prefix `<c_name>_f32`. Writes `$OUT_DIR/c_controllers.rs`: the extern declarations and the
//! table `C_CONTROLLERS` (artifact name, dimensions, both entry points). Flags: `-std=c99 -O2`,
//! as in `tests/tests/c_differential.rs`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use tessera::artifact::Artifact;
use tessera::emit::c::{c_name, emit_c, COptions, CReal};

fn main() {
    let manifest = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap());
    let generated = manifest.join("../generated");
    let out = PathBuf::from(std::env::var("OUT_DIR").unwrap());
    println!("cargo:rerun-if-changed={}", generated.display());
    println!("cargo:rerun-if-changed=build.rs");

    let mut jsons: Vec<PathBuf> = std::fs::read_dir(&generated)
        .map(|d| d.filter_map(|e| e.ok()).map(|e| e.path()).collect())
        .unwrap_or_default();
    jsons.retain(|p| p.extension().is_some_and(|e| e == "json"));
    jsons.sort();

    let mut build = cc::Build::new();
    build
        .std("c99")
        .opt_level(2)
        .warnings(false)
        .include(&generated)
        .include(&out);
    let mut decls = String::new();
    let mut table = String::new();
    let mut any = false;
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
        let checked_in = generated.join(format!("{name}.c"));
        let double_c = if checked_in.exists() {
            println!("cargo:rerun-if-changed={}", checked_in.display());
            checked_in
        } else {
            write_emitted(&artifact, CReal::Double, &name, &out)
        };
        let float_name = format!("{name}_f32");
        let float_c = write_emitted(&artifact, CReal::Float, &float_name, &out);
        build.file(&double_c).file(&float_c);
        any = true;
        writeln!(
            decls,
            "    fn {name}_evaluate(theta: *const f64, u: *mut f64) -> c_int;\n    fn {float_name}_evaluate(theta: *const f32, u: *mut f32) -> c_int;"
        )
        .unwrap();
        writeln!(
            table,
            "    CController {{ artifact: {:?}, c_name: {name:?}, ntheta: {}, nu: {}, double: {name}_evaluate, float: {float_name}_evaluate }},",
            artifact.name, artifact.dimensions.ntheta, artifact.dimensions.nout
        )
        .unwrap();
    }
    if any {
        build.compile("tessera_generated_c");
    }
    let rust = format!(
        "// Written by tests/build.rs from generated/*.json.\nextern \"C\" {{\n{decls}}}\n\n/// The controllers in `generated/`, compiled from C.\npub static C_CONTROLLERS: &[CController] = &[\n{table}];\n"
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
