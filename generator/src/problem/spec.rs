//! serde types mirroring the problem file keys. Owned by the problem-format work item.

use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ProblemSpec {}
