//! `include_controller!`: compiles a Tessera artifact (the JSON that `tessera synth` writes) into
//! a `no_std`, allocation-free, `forbid(unsafe_code)` Rust module at the call site.
//!
//! ```text
//! tessera_macros::include_controller!("controllers/attitude.json");
//! tessera_macros::include_controller!(
//!     "controllers/attitude.json",
//!     name = attitude,        // module name (default: the artifact's name)
//!     precision = f32,        // f64 (default) or f32
//!     vis = pub(crate),       // pub (default), pub(crate), pub(super), pub(in path), private
//! );
//! // attitude::evaluate(&theta) -> Result<[f32; attitude::NU], attitude::EvalError>
//! ```
//!
//! The path is relative to the calling crate's `CARGO_MANIFEST_DIR`. The crate is rebuilt when
//! the artifact changes (the expansion `include_bytes!`s it). A missing file, a wrong schema
//! version, a corrupt artifact or one without a search tree is a compile error at the literal,
//! saying how to fix it.
//!
//! This crate depends on `tessera` without its `synthesis` feature: a downstream build compiles
//! the artifact types and the emitter only, no solver.

use proc_macro2::{Span, TokenStream as TokenStream2};
use quote::{quote, quote_spanned};
use std::path::{Path, PathBuf};
use syn::parse::{Parse, ParseStream};
use syn::{Ident, LitStr, Token};
use tessera::artifact::Artifact;
use tessera::emit::rust::{emit_rust, Precision, RustOptions};

/// See the crate documentation.
#[proc_macro]
pub fn include_controller(input: proc_macro::TokenStream) -> proc_macro::TokenStream {
    expand(input.into()).into()
}

struct Input {
    path: LitStr,
    options: RustOptions,
}

impl Parse for Input {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let path: LitStr = input.parse().map_err(|e| {
            syn::Error::new(
                e.span(),
                "include_controller! expects the artifact's path as a string literal first, \
                 e.g. include_controller!(\"controllers/attitude.json\", name = attitude)",
            )
        })?;
        let mut options = RustOptions::default();
        let mut seen: Vec<String> = Vec::new();
        while !input.is_empty() {
            input.parse::<Token![,]>()?;
            if input.is_empty() {
                break;
            }
            let key: Ident = input.parse()?;
            let key_name = key.to_string();
            if seen.contains(&key_name) {
                return Err(syn::Error::new(
                    key.span(),
                    format!("option `{key_name}` given twice"),
                ));
            }
            input.parse::<Token![=]>()?;
            match key_name.as_str() {
                "name" => {
                    let name: Ident = input.parse()?;
                    options.name = Some(name.to_string());
                }
                "precision" => {
                    let p: Ident = input.parse()?;
                    options.precision = p
                        .to_string()
                        .parse::<Precision>()
                        .map_err(|msg| syn::Error::new(p.span(), msg))?;
                }
                "vis" => {
                    if input.peek(Ident) && input.fork().parse::<Ident>()? == "private" {
                        input.parse::<Ident>()?;
                        options.visibility = String::new();
                    } else {
                        let vis: syn::Visibility = input.parse()?;
                        if matches!(vis, syn::Visibility::Inherited) {
                            return Err(input.error(
                                "expected a visibility: pub, pub(crate), pub(super), pub(in path) or private",
                            ));
                        }
                        options.visibility = quote!(#vis).to_string();
                    }
                }
                _ => {
                    return Err(syn::Error::new(
                        key.span(),
                        format!(
                            "unknown option `{key_name}`; the options are name = <ident>, \
                             precision = f64|f32, vis = pub|pub(crate)|pub(super)|private"
                        ),
                    ))
                }
            }
            seen.push(key_name);
        }
        Ok(Input { path, options })
    }
}

fn compile_error(span: Span, message: &str) -> TokenStream2 {
    quote_spanned!(span=> ::core::compile_error!(#message);)
}

fn manifest_dir() -> PathBuf {
    std::env::var_os("CARGO_MANIFEST_DIR")
        .map(PathBuf::from)
        .or_else(|| std::env::current_dir().ok())
        .unwrap_or_default()
}

/// The whole macro, on `proc_macro2` tokens (so it can be tested outside a compiler run).
/// Every failure is a `compile_error!` spanned at the offending token.
pub(crate) fn expand(input: TokenStream2) -> TokenStream2 {
    let input: Input = match syn::parse2(input) {
        Ok(input) => input,
        Err(e) => return e.to_compile_error(),
    };
    expand_in(&input, &manifest_dir())
}

fn expand_in(input: &Input, base: &Path) -> TokenStream2 {
    let span = input.path.span();
    let given = input.path.value();
    let path = base.join(&given);
    let path = path.canonicalize().unwrap_or(path);
    let shown = path.display();
    let bytes = match std::fs::read(&path) {
        Ok(bytes) => bytes,
        Err(e) => {
            return compile_error(
                span,
                &format!(
                    "include_controller!: cannot read artifact `{shown}`: {e}. The path is \
                     relative to the calling crate's manifest directory ({}); fix the path, or \
                     write the artifact there with `tessera synth <problem.toml> -o <dir>`",
                    base.display()
                ),
            )
        }
    };
    let artifact = match Artifact::from_bytes(&bytes) {
        Ok(artifact) => artifact,
        Err(e) => {
            return compile_error(span, &format!("include_controller!: `{shown}`: {e}"));
        }
    };
    let module = match emit_rust(&artifact, &input.options) {
        Ok(module) => module,
        Err(e) => {
            return compile_error(span, &format!("include_controller!: `{shown}`: {e}"));
        }
    };
    let tracked = path.to_string_lossy().into_owned();
    quote! {
        #module
        // Rebuild when the artifact changes.
        const _: &[u8] = ::core::include_bytes!(#tracked);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fixtures() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/fixtures")
    }

    fn run(tokens: TokenStream2) -> String {
        expand(tokens).to_string()
    }

    #[test]
    fn missing_file_is_a_compile_error_with_the_path_and_the_fix() {
        let out = run(quote!("no/such/artifact.json"));
        assert!(out.contains("compile_error"), "{out}");
        assert!(out.contains("no/such/artifact.json"), "{out}");
        assert!(out.contains("manifest directory"), "{out}");
        assert!(out.contains("tessera synth"), "{out}");
    }

    /// The macro is built without the solver, so nothing else turns on serde_json's exact
    /// float parsing (clarabel does in the workspace): without `float_roundtrip` these numbers
    /// of the double-integrator fixture read one ulp off, the controller compiled other
    /// numbers than the file holds, and the content hash called the file edited.
    #[test]
    fn json_numbers_are_read_exactly_without_the_solver() {
        for text in [
            "-0.9469705582094425",
            "-1.2439288539037145",
            "0.24558996769412278",
        ] {
            let exact: f64 = text.parse().unwrap();
            let read: serde_json::Value = serde_json::from_str(text).unwrap();
            assert_eq!(read.as_f64().unwrap().to_bits(), exact.to_bits(), "{text}");
        }
        let out = run(quote!("../tests/fixtures/double_integrator_n2.json"));
        assert!(!out.contains("compile_error"), "{out}");
    }

    #[test]
    fn wrong_schema_version_says_regenerate() {
        let dir = std::env::temp_dir().join(format!("tessera-macros-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let good = std::fs::read_to_string(fixtures().join("scalar_clip.json")).unwrap();
        let old = good.replacen("\"schema_version\": 2", "\"schema_version\": 0", 1);
        assert_ne!(good, old);
        let path = dir.join("old.json");
        std::fs::write(&path, old).unwrap();
        let lit = path.to_string_lossy().into_owned();
        let out = run(quote!(#lit));
        assert!(out.contains("compile_error"), "{out}");
        assert!(out.contains("schema_version 0"), "{out}");
        assert!(out.contains("regenerate it with `tessera synth`"), "{out}");

        std::fs::write(&path, "{ \"schema_version\": 2, \"name\": ").unwrap();
        let out = run(quote!(#lit));
        assert!(
            out.contains("compile_error") && out.contains("not valid JSON"),
            "{out}"
        );

        // Structurally wrong but sealed (as a buggy writer would leave it): the structural
        // check names the field.
        let mut corrupt: Artifact = Artifact::from_json(&good).unwrap();
        corrupt.dimensions.ntheta = 2;
        std::fs::write(&path, corrupt.to_json()).unwrap();
        let out = run(quote!(#lit));
        assert!(
            out.contains("compile_error") && out.contains("corrupt"),
            "{out}"
        );
        std::fs::remove_dir_all(&dir).ok();
    }

    /// A file edited after synthesis is a compile error naming the part that changed, for each
    /// edit `tessera verify`, `eval`, `info` and `emit-c` refuse too (generator/tests/reliability.rs):
    /// the domain, a law of the tree, a deleted region, a hash, the embedded problem; in JSON
    /// and in CBOR.
    #[test]
    fn an_edited_artifact_is_a_compile_error_naming_what_changed() {
        let dir = std::env::temp_dir().join(format!("tessera-macros-ed-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let good = std::fs::read_to_string(fixtures().join("double_integrator_n2.json")).unwrap();
        let doc: serde_json::Value = serde_json::from_str(&good).unwrap();
        type Edit = fn(&mut serde_json::Value);
        let edits: [(&str, Edit, &str); 6] = [
            (
                "domain",
                |d| d["domain"]["min"][0] = 9.0.into(),
                "`domain` changed",
            ),
            (
                "law",
                |d| d["tree"]["laws"][0]["offset"][0] = 0.5.into(),
                "`tree` changed",
            ),
            (
                "region",
                |d| {
                    d["regions"].as_array_mut().unwrap().pop();
                },
                "`regions` changed",
            ),
            (
                "hash",
                |d| d["content_hash"]["domain"] = "fnv1a64:0000000000000000".into(),
                "`domain` changed",
            ),
            (
                "problem",
                |d| d["problem"]["horizon"] = 3.into(),
                "`problem` changed",
            ),
            (
                "problem_hash",
                |d| d["problem_hash"] = "fnv1a64:0000000000000000".into(),
                "`problem` changed",
            ),
        ];
        for (what, edit, says) in edits {
            let mut edited = doc.clone();
            edit(&mut edited);
            let json = dir.join(format!("{what}.json"));
            std::fs::write(&json, serde_json::to_string_pretty(&edited).unwrap()).unwrap();
            let mut cbor_bytes = Vec::new();
            ciborium::into_writer(&edited, &mut cbor_bytes).unwrap();
            let cbor = dir.join(format!("{what}.cbor"));
            std::fs::write(&cbor, cbor_bytes).unwrap();
            for path in [json, cbor] {
                let lit = path.to_string_lossy().into_owned();
                let out = run(quote!(#lit));
                assert!(
                    out.contains("compile_error")
                        && out.contains("content hash mismatch")
                        && out.contains(says)
                        && out.contains("re-run `tessera synth`"),
                    "{what} ({lit}): {out}"
                );
            }
        }
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn a_cbor_artifact_gives_the_same_module_as_its_json() {
        let dir = std::env::temp_dir().join(format!("tessera-macros-cbor-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let json = fixtures()
            .join("pwa_two_mode_n3.json")
            .canonicalize()
            .unwrap();
        let artifact = Artifact::from_json(&std::fs::read_to_string(&json).unwrap()).unwrap();
        let cbor = dir.join("pwa_two_mode_n3.cbor");
        std::fs::write(&cbor, artifact.to_cbor()).unwrap();
        let cbor = cbor.canonicalize().unwrap();
        let (json, cbor) = (
            json.to_string_lossy().into_owned(),
            cbor.to_string_lossy().into_owned(),
        );
        let (from_json, from_cbor) = (run(quote!(#json)), run(quote!(#cbor)));
        assert!(!from_cbor.contains("compile_error"), "{from_cbor}");
        // The modules differ only in the path that `include_bytes!` tracks.
        assert!(
            from_json.replace(&json, "PATH") == from_cbor.replace(&cbor, "PATH"),
            "the modules from {json} and {cbor} differ"
        );
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn artifact_without_tree_says_resynthesise() {
        let dir = std::env::temp_dir().join(format!("tessera-macros-nt-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut artifact = Artifact::from_json(
            &std::fs::read_to_string(fixtures().join("scalar_clip.json")).unwrap(),
        )
        .unwrap();
        artifact.tree = None;
        let path = dir.join("no_tree.json");
        std::fs::write(&path, artifact.to_json()).unwrap();
        let lit = path.to_string_lossy().into_owned();
        let out = run(quote!(#lit));
        assert!(out.contains("compile_error"), "{out}");
        assert!(
            out.contains("no search tree") && out.contains("tessera synth"),
            "{out}"
        );
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn options_are_parsed_and_bad_options_are_errors() {
        let out = run(quote!(
            "../tests/fixtures/scalar_clip.json",
            name = clip,
            precision = f32,
            vis = pub(crate)
        ));
        assert!(!out.contains("compile_error"), "{out}");
        assert!(out.contains("pub (crate) mod clip"), "{out}");
        assert!(out.contains("pub type Real = f32"), "{out}");
        assert!(out.contains("include_bytes"), "{out}");

        let out = run(quote!("../tests/fixtures/scalar_clip.json", vis = private,));
        assert!(
            out.contains("mod scalar_clip") && !out.contains("pub mod"),
            "{out}"
        );

        for bad in [
            quote!("x.json", colour = red),
            quote!("x.json", precision = f16),
            quote!("x.json", name = clip, name = clip),
            quote!(x_json),
            quote!(),
        ] {
            let out = run(bad.clone());
            assert!(out.contains("compile_error"), "{bad}: {out}");
        }
    }
}
