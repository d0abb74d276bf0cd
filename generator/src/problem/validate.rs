//! From `ProblemSpec` to a validated `Problem`. Owned by the problem-format work item.

#[derive(Debug, thiserror::Error)]
#[error("{field}: {message}")]
pub struct ProblemError {
    pub field: String,
    pub message: String,
}
