//! serde types mirroring the problem file keys.
//!
//! Every key is optional at this level (so that a missing key is reported by validation with
//! its field path rather than by serde); unknown keys are rejected (`deny_unknown_fields`).
//! Numbers may be written as numbers or, for ±∞ and NaN, as TOML `inf`/`-inf`/`nan` or as the
//! strings `"inf"`, `"-inf"`, `"+inf"`, `"infinity"`, `"-infinity"`, `"nan"` (JSON has no
//! literal for them). Serialisation writes non-finite numbers as `"inf"`/`"-inf"`/`"nan"`, so
//! `serde_json` output is lossless and deterministic (fields in declaration order).

use serde::{Deserialize, Serialize};

/// A vector as written in a file.
pub type Vector = Vec<f64>;
/// A matrix as written in a file: an array of rows.
pub type Matrix = Vec<Vec<f64>>;

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum KindSpec {
    #[default]
    Cftoc,
    Mpqp,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum TerminalCostSpec {
    /// P = the stabilising solution of the discrete algebraic Riccati equation.
    #[serde(rename = "dare")]
    Dare,
    /// P = Q (the default when neither `P` nor `terminal_cost` is given).
    #[serde(rename = "Q")]
    Q,
    /// P = 0.
    #[serde(rename = "zero")]
    Zero,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TerminalSpec {
    #[default]
    None,
    Origin,
}

/// The whole file. CFTOC keys (`horizon`, `system`/`modes`, `cost`, `constraints`, `domain`) and
/// raw-mpQP keys (`H`, `f`, `F`, `A`, `b`, `B`, `theta_min`, `theta_max`, `equalities`, `Y`,
/// `c`, `c0`) are mutually exclusive, selected by `kind`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProblemSpec {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kind: Option<KindSpec>,
    /// Kept signed so that a negative horizon gets a validation message, not a serde one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub horizon: Option<i64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub system: Option<SystemSpec>,
    /// PWA modes (`[[modes]]`), an alternative to `[system]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub modes: Option<Vec<ModeSpec>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cost: Option<CostSpec>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub constraints: Option<ConstraintsSpec>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub domain: Option<DomainSpec>,
    /// Measured parameters (`[[parameters]]`): entries of θ beyond x(0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub parameters: Option<Vec<ParameterSpec>>,

    // ---- kind = "mpqp" ----
    #[serde(
        rename = "H",
        default,
        with = "real::opt_mat",
        skip_serializing_if = "Option::is_none"
    )]
    pub h: Option<Matrix>,
    #[serde(
        default,
        with = "real::opt_vec",
        skip_serializing_if = "Option::is_none"
    )]
    pub f: Option<Vector>,
    #[serde(
        rename = "F",
        default,
        with = "real::opt_mat",
        skip_serializing_if = "Option::is_none"
    )]
    pub f_theta: Option<Matrix>,
    #[serde(
        rename = "A",
        default,
        with = "real::opt_mat",
        skip_serializing_if = "Option::is_none"
    )]
    pub a: Option<Matrix>,
    #[serde(
        default,
        with = "real::opt_vec",
        skip_serializing_if = "Option::is_none"
    )]
    pub b: Option<Vector>,
    #[serde(
        rename = "B",
        default,
        with = "real::opt_mat",
        skip_serializing_if = "Option::is_none"
    )]
    pub b_theta: Option<Matrix>,
    #[serde(
        default,
        with = "real::opt_vec",
        skip_serializing_if = "Option::is_none"
    )]
    pub theta_min: Option<Vector>,
    #[serde(
        default,
        with = "real::opt_vec",
        skip_serializing_if = "Option::is_none"
    )]
    pub theta_max: Option<Vector>,
    /// Row indices of `A` that hold with equality (signed so that −1 gets a clear message).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub equalities: Option<Vec<i64>>,
    #[serde(
        rename = "Y",
        default,
        with = "real::opt_mat",
        skip_serializing_if = "Option::is_none"
    )]
    pub y: Option<Matrix>,
    #[serde(
        default,
        with = "real::opt_vec",
        skip_serializing_if = "Option::is_none"
    )]
    pub c: Option<Vector>,
    #[serde(
        default,
        with = "real::opt_num",
        skip_serializing_if = "Option::is_none"
    )]
    pub c0: Option<f64>,
}

impl ProblemSpec {
    /// Deterministic compact JSON (the form embedded in artifacts and hashed).
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).unwrap_or_default()
    }
    /// Deterministic pretty JSON (same content as [`ProblemSpec::to_json`]).
    pub fn to_json_pretty(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }
}

/// `[system]`: x⁺ = A x + B u + c, or ẋ = A x + B u + c with `continuous = true`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SystemSpec {
    #[serde(
        rename = "A",
        default,
        with = "real::opt_mat",
        skip_serializing_if = "Option::is_none"
    )]
    pub a: Option<Matrix>,
    #[serde(
        rename = "B",
        default,
        with = "real::opt_mat",
        skip_serializing_if = "Option::is_none"
    )]
    pub b: Option<Matrix>,
    #[serde(
        default,
        with = "real::opt_vec",
        skip_serializing_if = "Option::is_none"
    )]
    pub c: Option<Vector>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub continuous: Option<bool>,
    #[serde(
        default,
        with = "real::opt_num",
        skip_serializing_if = "Option::is_none"
    )]
    pub ts: Option<f64>,
}

/// `[[modes]]`: the fields of `[system]` plus the region where the mode is valid.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModeSpec {
    #[serde(
        rename = "A",
        default,
        with = "real::opt_mat",
        skip_serializing_if = "Option::is_none"
    )]
    pub a: Option<Matrix>,
    #[serde(
        rename = "B",
        default,
        with = "real::opt_mat",
        skip_serializing_if = "Option::is_none"
    )]
    pub b: Option<Matrix>,
    #[serde(
        default,
        with = "real::opt_vec",
        skip_serializing_if = "Option::is_none"
    )]
    pub c: Option<Vector>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub continuous: Option<bool>,
    #[serde(
        default,
        with = "real::opt_num",
        skip_serializing_if = "Option::is_none"
    )]
    pub ts: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub guard: Option<GuardSpec>,
}

/// `guard = { Hx, Hu, k }`: the mode is valid where Hx x + Hu u ≤ k.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GuardSpec {
    #[serde(
        rename = "Hx",
        default,
        with = "real::opt_mat",
        skip_serializing_if = "Option::is_none"
    )]
    pub hx: Option<Matrix>,
    #[serde(
        rename = "Hu",
        default,
        with = "real::opt_mat",
        skip_serializing_if = "Option::is_none"
    )]
    pub hu: Option<Matrix>,
    #[serde(
        default,
        with = "real::opt_vec",
        skip_serializing_if = "Option::is_none"
    )]
    pub k: Option<Vector>,
}

/// `[cost]`: Σ x(k)ᵀQx(k) + u(k)ᵀRu(k) (k = 0..N−1) + x(N)ᵀPx(N), no ½.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CostSpec {
    #[serde(
        rename = "Q",
        default,
        with = "real::opt_mat",
        skip_serializing_if = "Option::is_none"
    )]
    pub q_matrix: Option<Matrix>,
    #[serde(
        rename = "R",
        default,
        with = "real::opt_mat",
        skip_serializing_if = "Option::is_none"
    )]
    pub r_matrix: Option<Matrix>,
    /// Diagonal of Q (alternative to `Q`).
    #[serde(
        default,
        with = "real::opt_vec",
        skip_serializing_if = "Option::is_none"
    )]
    pub q: Option<Vector>,
    /// Diagonal of R (alternative to `R`).
    #[serde(
        default,
        with = "real::opt_vec",
        skip_serializing_if = "Option::is_none"
    )]
    pub r: Option<Vector>,
    #[serde(
        rename = "P",
        default,
        with = "real::opt_mat",
        skip_serializing_if = "Option::is_none"
    )]
    pub p: Option<Matrix>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub terminal_cost: Option<TerminalCostSpec>,
}

/// `[constraints]`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConstraintsSpec {
    #[serde(
        default,
        with = "real::opt_vec",
        skip_serializing_if = "Option::is_none"
    )]
    pub x_min: Option<Vector>,
    #[serde(
        default,
        with = "real::opt_vec",
        skip_serializing_if = "Option::is_none"
    )]
    pub x_max: Option<Vector>,
    #[serde(
        default,
        with = "real::opt_vec",
        skip_serializing_if = "Option::is_none"
    )]
    pub u_min: Option<Vector>,
    #[serde(
        default,
        with = "real::opt_vec",
        skip_serializing_if = "Option::is_none"
    )]
    pub u_max: Option<Vector>,
    #[serde(
        rename = "Hx",
        default,
        with = "real::opt_mat",
        skip_serializing_if = "Option::is_none"
    )]
    pub hx: Option<Matrix>,
    #[serde(
        rename = "Hu",
        default,
        with = "real::opt_mat",
        skip_serializing_if = "Option::is_none"
    )]
    pub hu: Option<Matrix>,
    #[serde(
        default,
        with = "real::opt_vec",
        skip_serializing_if = "Option::is_none"
    )]
    pub k: Option<Vector>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub terminal: Option<TerminalSpec>,
}

/// `[domain]`: the parameter (x(0)) box to partition.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DomainSpec {
    #[serde(
        default,
        with = "real::opt_vec",
        skip_serializing_if = "Option::is_none"
    )]
    pub x_min: Option<Vector>,
    #[serde(
        default,
        with = "real::opt_vec",
        skip_serializing_if = "Option::is_none"
    )]
    pub x_max: Option<Vector>,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ParameterKindSpec {
    /// A measured disturbance w entering the dynamics as E w, constant over the horizon.
    #[default]
    Disturbance,
}

/// `[[parameters]]`: a measured parameter the controller receives at run time besides x(0).
/// `x(k+1) = A x(k) + B u(k) + c + E w` (continuous systems: ẋ = … + E w, discretised with them).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParameterSpec {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kind: Option<ParameterKindSpec>,
    /// nx × size: the columns through which w enters the dynamics.
    #[serde(
        rename = "E",
        default,
        with = "real::opt_mat",
        skip_serializing_if = "Option::is_none"
    )]
    pub e: Option<Matrix>,
    #[serde(
        default,
        with = "real::opt_vec",
        skip_serializing_if = "Option::is_none"
    )]
    pub min: Option<Vector>,
    #[serde(
        default,
        with = "real::opt_vec",
        skip_serializing_if = "Option::is_none"
    )]
    pub max: Option<Vector>,
}

/// Numbers that survive JSON: ±∞ and NaN are read from TOML literals or strings and written as
/// strings.
pub mod real {
    use serde::de::{self, Visitor};
    use serde::{Deserialize, Deserializer, Serialize, Serializer};
    use std::fmt;

    #[derive(Clone, Copy, Debug, PartialEq)]
    pub struct Real(pub f64);

    impl Serialize for Real {
        fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
            let v = self.0;
            if v.is_finite() {
                s.serialize_f64(v)
            } else if v.is_nan() {
                s.serialize_str("nan")
            } else if v > 0.0 {
                s.serialize_str("inf")
            } else {
                s.serialize_str("-inf")
            }
        }
    }

    struct RealVisitor;

    impl<'de> Visitor<'de> for RealVisitor {
        type Value = Real;
        fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
            f.write_str("a number (or \"inf\", \"-inf\", \"nan\")")
        }
        fn visit_f64<E: de::Error>(self, v: f64) -> Result<Real, E> {
            Ok(Real(v))
        }
        fn visit_i64<E: de::Error>(self, v: i64) -> Result<Real, E> {
            Ok(Real(v as f64))
        }
        fn visit_u64<E: de::Error>(self, v: u64) -> Result<Real, E> {
            Ok(Real(v as f64))
        }
        fn visit_str<E: de::Error>(self, v: &str) -> Result<Real, E> {
            match v.trim().to_ascii_lowercase().as_str() {
                "inf" | "+inf" | "infinity" | "+infinity" => Ok(Real(f64::INFINITY)),
                "-inf" | "-infinity" => Ok(Real(f64::NEG_INFINITY)),
                "nan" | "+nan" | "-nan" => Ok(Real(f64::NAN)),
                _ => Err(E::invalid_value(de::Unexpected::Str(v), &self)),
            }
        }
    }

    impl<'de> Deserialize<'de> for Real {
        fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Real, D::Error> {
            d.deserialize_any(RealVisitor)
        }
    }

    pub mod opt_num {
        use super::*;
        pub fn serialize<S: Serializer>(v: &Option<f64>, s: S) -> Result<S::Ok, S::Error> {
            v.map(Real).serialize(s)
        }
        pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
            Ok(Some(Real::deserialize(d)?.0))
        }
    }

    pub mod opt_vec {
        use super::*;
        pub fn serialize<S: Serializer>(v: &Option<Vec<f64>>, s: S) -> Result<S::Ok, S::Error> {
            v.as_ref()
                .map(|v| v.iter().copied().map(Real).collect::<Vec<_>>())
                .serialize(s)
        }
        pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<Vec<f64>>, D::Error> {
            let v = Vec::<Real>::deserialize(d)?;
            Ok(Some(v.into_iter().map(|r| r.0).collect()))
        }
    }

    pub mod opt_mat {
        use super::*;
        pub fn serialize<S: Serializer>(
            v: &Option<Vec<Vec<f64>>>,
            s: S,
        ) -> Result<S::Ok, S::Error> {
            v.as_ref()
                .map(|m| {
                    m.iter()
                        .map(|row| row.iter().copied().map(Real).collect::<Vec<_>>())
                        .collect::<Vec<_>>()
                })
                .serialize(s)
        }
        pub fn deserialize<'de, D: Deserializer<'de>>(
            d: D,
        ) -> Result<Option<Vec<Vec<f64>>>, D::Error> {
            let m = Vec::<Vec<Real>>::deserialize(d)?;
            Ok(Some(
                m.into_iter()
                    .map(|row| row.into_iter().map(|r| r.0).collect())
                    .collect(),
            ))
        }
    }
}
