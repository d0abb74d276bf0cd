//! Model builders: physical models turned into ordinary problem files (`tessera model …`).
//!
//! A builder returns a [`ProblemSpec`] (so its output is a normal problem file that
//! `tessera synth` loads and validates like any other) plus a header comment that records the
//! command that generated it. Builders never panic on bad options: every error is a
//! [`ModelError`] naming the option and the fix.

pub mod quadrotor;

use std::path::Path;

use crate::problem::ProblemSpec;

/// An option of a model builder is out of range or inconsistent.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{option}: {message}")]
pub struct ModelError {
    /// The option, as written on the command line (`--modes`, `--ts`, …).
    pub option: String,
    /// What was expected, what was found, and the fix.
    pub message: String,
}

impl ModelError {
    pub fn new(option: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            option: option.into(),
            message: message.into(),
        }
    }
}

/// A built model: the problem and the comment lines (without `#`) for the file's header.
#[derive(Clone, Debug)]
pub struct BuiltModel {
    pub spec: ProblemSpec,
    pub header: Vec<String>,
}

impl BuiltModel {
    /// The problem file as TOML: the header as `#` comments, then the spec. Deterministic.
    pub fn to_toml(&self) -> Result<String, ModelError> {
        let body = toml::to_string(&self.spec).map_err(|e| {
            ModelError::new(
                "output",
                format!("cannot serialise the problem as TOML: {e}"),
            )
        })?;
        let mut out = String::new();
        for line in &self.header {
            out.push_str("# ");
            out.push_str(line);
            out.push('\n');
        }
        out.push_str(&body);
        Ok(out)
    }
}

/// `tessera model <MODEL>`: the models that can be built.
#[derive(Clone, Debug, clap::Subcommand)]
pub enum ModelCommand {
    /// The quadrotor attitude model of the paper (docs/quadrotor-model.md).
    Quadrotor(quadrotor::QuadrotorArgs),
}

/// Runs a `tessera model` command: builds the model and writes the problem file. Returns the
/// line to print.
pub fn run(command: &ModelCommand) -> Result<String, ModelError> {
    match command {
        ModelCommand::Quadrotor(args) => {
            let (options, output) = args.to_options()?;
            let built = quadrotor::build(&options, &args.command_line())?;
            write(&built, &output)
        }
    }
}

fn write(built: &BuiltModel, output: &Path) -> Result<String, ModelError> {
    let text = built.to_toml()?;
    // Round trip: the file must load as a normal problem file.
    crate::problem::parse_toml(&text).map_err(|e| {
        ModelError::new(
            "output",
            format!(
                "the generated problem does not validate ({e}); this is a bug in the model builder"
            ),
        )
    })?;
    if let Some(dir) = output.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| {
            ModelError::new(
                "-o",
                format!("cannot create directory `{}`: {e}", dir.display()),
            )
        })?;
    }
    crate::output::write_file(output, text)
        .map_err(|e| ModelError::new("-o", format!("{e}; fix: check the path")))?;
    Ok(format!(
        "{}: {} mode(s), horizon {} -> {}",
        built.spec.name.as_deref().unwrap_or("?"),
        built.spec.modes.as_ref().map_or(1, Vec::len),
        built.spec.horizon.unwrap_or(0),
        output.display()
    ))
}
