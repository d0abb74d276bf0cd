//! From `ProblemSpec` to a validated `Problem`. Owned by the problem-format work item.

#[derive(Debug, thiserror::Error)]
#[error("{field}: {message}")]
pub struct ProblemError {
    pub field: String,
    pub message: String,
}

pub fn load(path: &std::path::Path) -> Result<super::Problem, ProblemError> {
    Err(ProblemError {
        field: path.display().to_string(),
        message: "problem loading not built yet".into(),
    })
}
