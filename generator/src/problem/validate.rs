//! From `ProblemSpec` to a validated `Problem`.
//!
//! Every error names the field path (`cost.Q`, `constraints.x_max[1]`, `modes[0].guard.k`),
//! what was expected, what was found, and how to fix it. Nothing here panics on bad input.

use nalgebra::{DMatrix, DVector};

use super::spec::{
    ConstraintsSpec, CostSpec, DomainSpec, KindSpec, Matrix, ParameterKindSpec, ParameterSpec,
    ProblemSpec, SystemSpec, TerminalCostSpec, TerminalSpec, Vector,
};
use super::{
    AffineSystem, Cftoc, Constraints, Cost, Domain, Guard, Mode, Parameter, ParameterKind, Problem,
    ProblemKind, TerminalConstraint,
};
use crate::linalg::{self, DEFINITENESS_TOL, SYMMETRY_TOL};
use crate::mpqp::MpQp;

/// A problem file could not be read, parsed or validated. `field` is the path of the offending
/// key (or the file path for I/O errors); `message` says what was expected, what was found and
/// how to fix it.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct ProblemError {
    pub field: String,
    pub message: String,
}

impl ProblemError {
    pub fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        ProblemError {
            field: field.into(),
            message: message.into(),
        }
    }
}

/// Largest accepted horizon (a guard against absurd allocations).
pub const MAX_HORIZON: i64 = 1000;

/// Largest magnitude of a finite number in a problem (matrices, weights, bounds, domain). The
/// pipeline multiplies pairs of them (condensed weights BᵀQB, the eigenvalue solver's squares,
/// the widths and centres of boxes), and a product of two numbers up to 1e150 stays below 1e300,
/// well inside f64 (1.8e308). Beyond it an overflow would surface later as a NaN eigenvalue or
/// an empty box; a bound that large is a mis-typed "unbounded", which is `inf`.
pub const MAX_MAGNITUDE: f64 = 1e150;

/// The error for a finite number beyond [`MAX_MAGNITUDE`], at `field`.
fn too_large<T>(field: String, v: f64) -> Res<T> {
    fail(
        field,
        format!(
            "{} is too large: a problem's numbers must be at most {MAX_MAGNITUDE:e} in \
             magnitude, so that products of two cannot overflow; fix: rescale the model (other \
             units), or write inf / -inf for an unbounded bound",
            describe(v)
        ),
    )
}

type Res<T> = Result<T, ProblemError>;

fn fail<T>(field: impl Into<String>, message: impl Into<String>) -> Res<T> {
    Err(ProblemError::new(field, message))
}

fn missing<T>(field: &str, fix: &str) -> Res<T> {
    fail(field, format!("missing required key; fix: {fix}"))
}

// ------------------------------------------------------------------------------------------
// Reading files and text
// ------------------------------------------------------------------------------------------

/// Reads and validates a problem file: `.json` files as JSON, `.toml` files as TOML.
pub fn load(path: &std::path::Path) -> Result<Problem, ProblemError> {
    let shown = path.display().to_string();
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    let is_json = match ext.as_deref() {
        Some("json") => true,
        Some("toml") => false,
        other => {
            return fail(
                shown,
                format!(
                    "expected a file ending in .toml or .json, found {}; fix: rename the file \
                     (the extension selects the format)",
                    match other {
                        Some(e) => format!("extension .{e}"),
                        None => "no extension".into(),
                    }
                ),
            )
        }
    };
    let text = std::fs::read_to_string(path).map_err(|e| {
        ProblemError::new(
            shown.clone(),
            format!("cannot read the problem file: {e}; fix: check the path and permissions"),
        )
    })?;
    let parsed = if is_json {
        parse_json(&text)
    } else {
        parse_toml(&text)
    };
    parsed.map_err(|mut e| {
        e.message = format!("{} (in {shown})", e.message);
        e
    })
}

/// Parses and validates a TOML problem description.
pub fn parse_toml(text: &str) -> Result<Problem, ProblemError> {
    validate(spec_from_toml(text)?)
}

/// Parses and validates a JSON problem description (the same keys as TOML).
pub fn parse_json(text: &str) -> Result<Problem, ProblemError> {
    validate(spec_from_json(text)?)
}

/// Parses TOML into the (unvalidated) spec; syntax and type errors carry line and column.
pub fn spec_from_toml(text: &str) -> Result<ProblemSpec, ProblemError> {
    toml::from_str::<ProblemSpec>(text).map_err(|e| {
        let msg = e.message().trim().to_string();
        let (line, col, offset) = match e.span() {
            Some(s) => {
                let (l, c) = line_col(text, s.start);
                (l, c, s.start)
            }
            None => (0, 0, 0),
        };
        let tree = toml::from_str::<serde_json::Value>(text).ok();
        let field = unknown_field_path(&msg, tree.as_ref())
            .or_else(|| toml_context_path(text, offset))
            .unwrap_or_else(|| "(file)".into());
        let at = if line > 0 {
            format!(" at line {line}, column {col}")
        } else {
            String::new()
        };
        ProblemError::new(field, format!("TOML error{at}: {msg}{}", fix_for(&msg)))
    })
}

/// Parses JSON into the (unvalidated) spec; syntax and type errors carry line and column and
/// the full path of the key they are at (`system.A[0][1]`). A UTF-8 byte-order mark is skipped
/// (RFC 8259 lets a parser ignore it; TOML files are read the same way); a top-level value that
/// is not an object is refused as such.
pub fn spec_from_json(text: &str) -> Result<ProblemSpec, ProblemError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    match text.trim_start().chars().next() {
        Some('{') | None => {}
        Some(c) => {
            let found = match c {
                '[' => "an array",
                '"' => "a string",
                c if c == '-' || c.is_ascii_digit() => "a number",
                't' | 'f' => "a boolean",
                'n' => "null",
                _ => "something that is not JSON",
            };
            return fail(
                "(file)",
                format!(
                    "a problem file is one JSON object `{{ \"name\": …, … }}`, found {found} at \
                     the top level; fix: give the problem's keys in one object"
                ),
            );
        }
    }
    serde_json::from_str::<ProblemSpec>(text).map_err(|e| {
        let full = e.to_string();
        // serde_json appends " at line L column C"; keep only the message part.
        let msg = match full.rfind(" at line ") {
            Some(i) => full[..i].to_string(),
            None => full.clone(),
        };
        let tree = serde_json::from_str::<serde_json::Value>(text).ok();
        let offset = offset_of(text, e.line(), e.column());
        let field = unknown_field_path(&msg, tree.as_ref())
            .or_else(|| json_path_at(text, offset))
            .unwrap_or_else(|| "(file)".into());
        ProblemError::new(
            field,
            format!(
                "JSON error at line {}, column {}: {msg}{}",
                e.line(),
                e.column(),
                fix_for(&msg)
            ),
        )
    })
}

fn fix_for(msg: &str) -> &'static str {
    if msg.starts_with("duplicate field") {
        "; fix: give the key once (the file gives it twice in one table)"
    } else if msg.starts_with("unknown field") {
        "; fix: remove the key or correct its spelling (key names are case-sensitive)"
    } else if msg.starts_with("unknown variant") {
        "; fix: use one of the listed values"
    } else if msg.starts_with("invalid type") || msg.starts_with("invalid value") {
        "; fix: numbers as numbers (or \"inf\"/\"-inf\"), matrices as arrays of rows"
    } else {
        ""
    }
}

fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = text.get(..offset).unwrap_or(text);
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

fn offset_of(text: &str, line: usize, col: usize) -> usize {
    let mut off = 0;
    for (i, l) in text.split_inclusive('\n').enumerate() {
        if i + 1 == line {
            let byte = l
                .char_indices()
                .nth(col.saturating_sub(1))
                .map_or(l.len(), |(b, _)| b);
            return off + byte;
        }
        off += l.len();
    }
    text.len()
}

/// For "unknown field `x`, expected one of `a`, `b`": the path of `x` in the parsed tree whose
/// sibling keys are all allowed.
fn unknown_field_path(msg: &str, tree: Option<&serde_json::Value>) -> Option<String> {
    let rest = msg.strip_prefix("unknown field `")?;
    let name = &rest[..rest.find('`')?];
    let allowed: Vec<&str> = msg.split('`').skip(3).step_by(2).collect();
    let mut found = Vec::new();
    if let Some(t) = tree {
        collect_key_paths(t, name, "", &mut found);
    }
    let pick = found
        .iter()
        .find(|(_, siblings)| {
            siblings
                .iter()
                .all(|s| s == name || allowed.contains(&s.as_str()))
        })
        .or(found.first())
        .map(|(p, _)| p.clone());
    Some(pick.unwrap_or_else(|| name.to_string()))
}

fn collect_key_paths(
    v: &serde_json::Value,
    name: &str,
    prefix: &str,
    out: &mut Vec<(String, Vec<String>)>,
) {
    match v {
        serde_json::Value::Object(map) => {
            for (k, child) in map {
                let path = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                if k == name {
                    out.push((path.clone(), map.keys().cloned().collect()));
                }
                collect_key_paths(child, name, &path, out);
            }
        }
        serde_json::Value::Array(items) => {
            for (i, child) in items.iter().enumerate() {
                collect_key_paths(child, name, &format!("{prefix}[{i}]"), out);
            }
        }
        _ => {}
    }
}

/// The `[section].key` in force at `offset` of a TOML text (a best-effort path for type errors).
fn toml_context_path(text: &str, offset: usize) -> Option<String> {
    let before = text.get(..offset.min(text.len())).unwrap_or(text);
    let upto_line_end = match text[before.len()..].find('\n') {
        Some(i) => &text[..before.len() + i],
        None => text,
    };
    let mut key: Option<String> = None;
    let mut header: Option<String> = None;
    for line in upto_line_end.lines().rev() {
        let t = line.trim();
        if t.starts_with('[') {
            let h = t.trim_start_matches('[');
            let h = h.split(']').next().unwrap_or("").trim();
            header = Some(h.to_string());
            break;
        }
        if key.is_none() {
            if let Some(eq) = t.find('=') {
                let k = t[..eq].trim().trim_matches('"');
                if !k.is_empty()
                    && k.chars()
                        .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '.')
                {
                    key = Some(k.to_string());
                }
            }
        }
    }
    match (header, key) {
        (Some(h), Some(k)) => Some(format!("{h}.{k}")),
        (Some(h), None) => Some(h),
        (None, Some(k)) => Some(k),
        (None, None) => None,
    }
}

/// The full path (`system.A[0][1]`) of the value being read at byte `offset` of a JSON text: the
/// keys and indices of the objects and arrays open there. A key whose value has not begun yet
/// (serde reports a duplicate key right after reading it) is the path's last step, so the
/// error lands on that key. `None` at the top level.
fn json_path_at(text: &str, offset: usize) -> Option<String> {
    enum Frame {
        /// The current key (once read) of an object.
        Object(Option<String>),
        /// The index of the current element of an array.
        Array(usize),
    }
    let bytes = text.as_bytes();
    let end = offset.min(bytes.len());
    let mut stack: Vec<Frame> = Vec::new();
    let mut i = 0;
    // In an object, whether the next string is a key (after `{` or `,`).
    let mut expect_key = false;
    while i < end {
        match bytes[i] {
            b'"' => {
                let start = i + 1;
                i += 1;
                while i < bytes.len() && bytes[i] != b'"' {
                    i += if bytes[i] == b'\\' { 2 } else { 1 };
                }
                if expect_key {
                    if let Some(Frame::Object(key)) = stack.last_mut() {
                        let raw = text.get(start..i.min(text.len())).unwrap_or("");
                        *key = Some(
                            serde_json::from_str::<String>(&format!("\"{raw}\""))
                                .unwrap_or_else(|_| raw.to_string()),
                        );
                    }
                    expect_key = false;
                }
            }
            b'{' => {
                stack.push(Frame::Object(None));
                expect_key = true;
            }
            b'[' => stack.push(Frame::Array(0)),
            b'}' | b']' => {
                stack.pop();
            }
            b',' => match stack.last_mut() {
                Some(Frame::Array(k)) => *k += 1,
                Some(Frame::Object(key)) => {
                    *key = None;
                    expect_key = true;
                }
                None => {}
            },
            _ => {}
        }
        i += 1;
    }
    let mut path = String::new();
    for frame in &stack {
        match frame {
            Frame::Object(Some(key)) => {
                if !path.is_empty() {
                    path.push('.');
                }
                path.push_str(key);
            }
            Frame::Object(None) => break,
            Frame::Array(k) => path.push_str(&format!("[{k}]")),
        }
    }
    (!path.is_empty()).then_some(path)
}

// ------------------------------------------------------------------------------------------
// Conversion helpers
// ------------------------------------------------------------------------------------------

/// A number for messages: plain with up to 6 decimals in a moderate range, else scientific.
fn num(v: f64) -> String {
    if !v.is_finite() {
        return describe(v);
    }
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if (1e-4..1e6).contains(&a) {
        let s = format!("{v:.6}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    } else {
        format!("{v:.3e}")
    }
}

fn describe(v: f64) -> String {
    if v.is_nan() {
        "NaN".into()
    } else if v == f64::INFINITY {
        "inf".into()
    } else if v == f64::NEG_INFINITY {
        "-inf".into()
    } else if v != 0.0 && !(1e-5..1e16).contains(&v.abs()) {
        // Shortest digits that read back exactly, with an exponent (`1e308`, not 309 digits).
        format!("{v:e}")
    } else {
        // Shortest digits that read back exactly (`11`, `0.1`).
        format!("{v}")
    }
}

/// A matrix given as rows: rectangular, finite. `cols_if_empty` is the column count of `[]`.
fn matrix(field: &str, rows: &Matrix, cols_if_empty: usize) -> Res<DMatrix<f64>> {
    if rows.is_empty() {
        return Ok(DMatrix::zeros(0, cols_if_empty));
    }
    let nc = rows[0].len();
    for (i, row) in rows.iter().enumerate() {
        if row.len() != nc {
            return fail(
                field,
                format!(
                    "ragged rows: expected every row to have {nc} entries (as row 0 does), found \
                     {} in row {i}; fix: write the matrix as an array of equally long rows",
                    row.len()
                ),
            );
        }
    }
    for (i, row) in rows.iter().enumerate() {
        for (j, &v) in row.iter().enumerate() {
            if !v.is_finite() {
                return fail(
                    format!("{field}[{i}][{j}]"),
                    format!(
                        "expected a finite number, found {}; fix: replace it by a finite value",
                        describe(v)
                    ),
                );
            }
            if v.abs() > MAX_MAGNITUDE {
                return too_large(format!("{field}[{i}][{j}]"), v);
            }
        }
    }
    Ok(DMatrix::from_fn(rows.len(), nc, |i, j| rows[i][j]))
}

fn shape_check(field: &str, m: &DMatrix<f64>, rows: usize, cols: usize, what: &str) -> Res<()> {
    if m.shape() != (rows, cols) {
        return fail(
            field,
            format!(
                "wrong shape: expected {rows}×{cols} ({what}), found {}×{}; fix: give {rows} \
                 row(s) of {cols} entr{}",
                m.nrows(),
                m.ncols(),
                if cols == 1 { "y" } else { "ies" }
            ),
        );
    }
    Ok(())
}

#[derive(Clone, Copy, PartialEq)]
enum Allow {
    Finite,
    /// Lower bounds: −∞ means unbounded.
    MinusInf,
    /// Upper bounds: +∞ means unbounded.
    PlusInf,
}

fn vector(field: &str, v: &Vector, len: usize, what: &str, allow: Allow) -> Res<DVector<f64>> {
    if v.len() != len {
        return fail(
            field,
            format!(
                "wrong length: expected {len} entries ({what}), found {}; fix: give exactly \
                 {len} entries",
                v.len()
            ),
        );
    }
    for (i, &x) in v.iter().enumerate() {
        let ok = x.is_finite()
            || (allow == Allow::MinusInf && x == f64::NEG_INFINITY)
            || (allow == Allow::PlusInf && x == f64::INFINITY);
        if !ok {
            let expected = match allow {
                Allow::Finite => "a finite number",
                Allow::MinusInf => "a finite number or -inf (unbounded below)",
                Allow::PlusInf => "a finite number or inf (unbounded above)",
            };
            return fail(
                format!("{field}[{i}]"),
                format!(
                    "expected {expected}, found {}; fix: replace it by a valid value",
                    describe(x)
                ),
            );
        }
        if x.is_finite() && x.abs() > MAX_MAGNITUDE {
            return too_large(format!("{field}[{i}]"), x);
        }
    }
    Ok(DVector::from_column_slice(v))
}

fn to_rows(m: &DMatrix<f64>) -> Matrix {
    (0..m.nrows())
        .map(|i| m.row(i).iter().copied().collect())
        .collect()
}

fn to_vec(v: &DVector<f64>) -> Vector {
    v.iter().copied().collect()
}

fn symmetric_check(field: &str, m: &DMatrix<f64>) -> Res<()> {
    if !m.is_square() {
        return fail(
            field,
            format!(
                "expected a square matrix, found {}×{}; fix: give as many rows as columns",
                m.nrows(),
                m.ncols()
            ),
        );
    }
    if linalg::is_symmetric(m, SYMMETRY_TOL) {
        return Ok(());
    }
    let n = m.nrows();
    let (mut wi, mut wj, mut worst) = (0, 0, -1.0);
    for i in 0..n {
        for j in (i + 1)..n {
            let d = (m[(i, j)] - m[(j, i)]).abs();
            if d > worst {
                (wi, wj, worst) = (i, j, d);
            }
        }
    }
    fail(
        field,
        format!(
            "expected a symmetric matrix (|M[i][j] − M[j][i]| ≤ {SYMMETRY_TOL:e}·max(1, max|M|)), \
             found {field}[{wi}][{wj}] = {} but {field}[{wj}][{wi}] = {}; fix: make it symmetric, \
             e.g. use ½(M + Mᵀ)",
            describe(m[(wi, wj)]),
            describe(m[(wj, wi)])
        ),
    )
}

/// Positive (semi)definiteness by the smallest eigenvalue of a symmetric matrix.
fn definiteness_check(field: &str, m: &DMatrix<f64>, strict: bool) -> Res<()> {
    let ev = linalg::symmetric_eigenvalues(m).ok_or_else(|| {
        ProblemError::new(
            field,
            "eigenvalues could not be computed (the matrix is not finite)",
        )
    })?;
    if ev.is_empty() {
        return Ok(());
    }
    if ev.iter().any(|v| !v.is_finite()) {
        // Entries within MAX_MAGNITUDE keep the solver finite; this is the guard behind it.
        return fail(
            field,
            "its eigenvalues overflow (an entry is too large for the eigenvalue computation); \
             fix: rescale the weights",
        );
    }
    let lmin = ev[0];
    let scale = ev.iter().fold(1.0f64, |a, v| a.max(v.abs()));
    let thr = DEFINITENESS_TOL * scale;
    let ok = if strict { lmin > thr } else { lmin >= -thr };
    if ok {
        return Ok(());
    }
    let (kind, cond) = if strict {
        ("positive definite", format!("> {thr:.3e}"))
    } else {
        ("positive semidefinite", format!("≥ {:.3e}", -thr))
    };
    fail(
        field,
        format!(
            "expected a {kind} matrix (smallest eigenvalue {cond}), found smallest eigenvalue \
             {}; fix: {}",
            num(lmin),
            if strict {
                "make every eigenvalue positive (e.g. add a multiple of the identity)"
            } else {
                "make every eigenvalue non-negative"
            }
        ),
    )
}

// ------------------------------------------------------------------------------------------
// Validation
// ------------------------------------------------------------------------------------------

/// Validates a parsed spec; on success `Problem.spec` is the spec with defaults filled in.
pub fn validate(spec: ProblemSpec) -> Result<Problem, ProblemError> {
    let name = match &spec.name {
        None => return missing("name", "add `name = \"my_problem\"` at the top of the file"),
        Some(n) if n.trim().is_empty() => {
            return fail(
                "name",
                "expected a non-empty string, found \"\"; fix: give the problem a name",
            )
        }
        Some(n) => n.clone(),
    };
    // The name becomes the artifact's file name (`tessera synth -o DIR` writes DIR/<name>.json).
    if let Err(e) = crate::output::check_name("name", &name) {
        return fail("name", e.detail());
    }
    match spec.kind.unwrap_or_default() {
        KindSpec::Cftoc => validate_cftoc(spec, name),
        KindSpec::Mpqp => validate_mpqp(spec, name),
    }
}

fn not_allowed(present: &[(&str, bool)], kind: &str, fix: &str) -> Res<()> {
    for (key, is) in present {
        if *is {
            return fail(
                *key,
                format!("this key is not allowed when kind = \"{kind}\"; fix: {fix}"),
            );
        }
    }
    Ok(())
}

struct SystemFields<'a> {
    a: &'a Option<Matrix>,
    b: &'a Option<Matrix>,
    c: &'a Option<Vector>,
    continuous: Option<bool>,
    ts: Option<f64>,
}

/// Validates one set of dynamics; returns the discrete system and the filled-in `c`.
fn system_from(prefix: &str, s: SystemFields<'_>) -> Res<(AffineSystem, Vector)> {
    let fa = format!("{prefix}.A");
    let fb = format!("{prefix}.B");
    let fc = format!("{prefix}.c");
    let fts = format!("{prefix}.ts");
    let Some(a) = s.a else {
        return missing(&fa, "give the state matrix A (nx×nx) as an array of rows");
    };
    let a = matrix(&fa, a, 0)?;
    if a.nrows() == 0 {
        return fail(
            &fa,
            "expected at least one state (a 1×1 matrix or larger), found an empty matrix",
        );
    }
    if !a.is_square() {
        return fail(
            &fa,
            format!(
                "not square: expected nx×nx, found {}×{}; fix: A needs one row and one column per \
                 state",
                a.nrows(),
                a.ncols()
            ),
        );
    }
    let nx = a.nrows();
    let Some(b) = s.b else {
        return missing(&fb, "give the input matrix B (nx×nu) as an array of rows");
    };
    let b = matrix(&fb, b, 0)?;
    if b.nrows() != nx {
        return fail(
            &fb,
            format!(
                "wrong shape: expected {nx}×nu (nx = {nx} rows, from {fa}), found {}×{}; fix: B \
                 needs one row per state",
                b.nrows(),
                b.ncols()
            ),
        );
    }
    if b.ncols() == 0 {
        return fail(
            &fb,
            format!("expected at least one input column, found {nx}×0"),
        );
    }
    let c = match s.c {
        Some(c) => vector(&fc, c, nx, &format!("nx = {nx}, from {fa}"), Allow::Finite)?,
        None => DVector::zeros(nx),
    };
    if let Some(ts) = s.ts {
        if !(ts.is_finite() && ts > 0.0) {
            return fail(
                &fts,
                format!(
                    "expected a sampling time > 0 (seconds), found {}; fix: give a positive ts",
                    describe(ts)
                ),
            );
        }
    }
    let filled_c = to_vec(&c);
    if s.continuous.unwrap_or(false) {
        let Some(ts) = s.ts else {
            return fail(
                &fts,
                "missing required key: continuous = true needs the sampling time ts (seconds) \
                 for the zero-order hold; fix: add e.g. `ts = 0.1`",
            );
        };
        let (ad, bd, cd) = linalg::discretize_zoh(&a, &b, &c, ts)
            .map_err(|e| ProblemError::new(prefix, format!("zero-order hold failed: {e}")))?;
        Ok((
            AffineSystem {
                a: ad,
                b: bd,
                c: cd,
            },
            filled_c,
        ))
    } else {
        Ok((AffineSystem { a, b, c }, filled_c))
    }
}

/// Hx x + Hu u ≤ k rows; at least one of Hx, Hu with k.
fn rows_from(
    prefix: &str,
    hx: &Option<Matrix>,
    hu: &Option<Matrix>,
    k: &Option<Vector>,
    nx: usize,
    nu: usize,
) -> Res<(DMatrix<f64>, DMatrix<f64>, DVector<f64>)> {
    let Some(kv) = k else {
        if hx.is_some() || hu.is_some() {
            return missing(
                &format!("{prefix}.k"),
                "rows Hx x + Hu u ≤ k need the right-hand side k (one entry per row)",
            );
        }
        return Ok((
            DMatrix::zeros(0, nx),
            DMatrix::zeros(0, nu),
            DVector::zeros(0),
        ));
    };
    if hx.is_none() && hu.is_none() {
        return fail(
            format!("{prefix}.k"),
            "given without Hx or Hu; fix: add Hx (rows×nx) and/or Hu (rows×nu), or remove k",
        );
    }
    let m = kv.len();
    let kvec = vector(&format!("{prefix}.k"), kv, m, "one per row", Allow::Finite)?;
    let fx = format!("{prefix}.Hx");
    let fu = format!("{prefix}.Hu");
    let hxm = match hx {
        Some(h) => {
            let h = matrix(&fx, h, nx)?;
            shape_check(&fx, &h, m, nx, &format!("rows of k = {m}, nx = {nx}"))?;
            h
        }
        None => DMatrix::zeros(m, nx),
    };
    let hum = match hu {
        Some(h) => {
            let h = matrix(&fu, h, nu)?;
            shape_check(&fu, &h, m, nu, &format!("rows of k = {m}, nu = {nu}"))?;
            h
        }
        None => DMatrix::zeros(m, nu),
    };
    Ok((hxm, hum, kvec))
}

fn bounds(
    prefix: &str,
    lo_key: &str,
    hi_key: &str,
    lo: &Option<Vector>,
    hi: &Option<Vector>,
    n: usize,
    what: &str,
) -> Res<(DVector<f64>, DVector<f64>)> {
    let flo = format!("{prefix}.{lo_key}");
    let fhi = format!("{prefix}.{hi_key}");
    let lo = match lo {
        Some(v) => vector(&flo, v, n, what, Allow::MinusInf)?,
        None => DVector::from_element(n, f64::NEG_INFINITY),
    };
    let hi = match hi {
        Some(v) => vector(&fhi, v, n, what, Allow::PlusInf)?,
        None => DVector::from_element(n, f64::INFINITY),
    };
    for i in 0..n {
        if lo[i] > hi[i] {
            return fail(
                format!("{flo}[{i}]"),
                format!(
                    "inverted bounds: expected {lo_key}[{i}] ≤ {hi_key}[{i}], found {lo_key}[{i}] \
                     = {} > {hi_key}[{i}] = {}; fix: swap or correct them",
                    describe(lo[i]),
                    describe(hi[i])
                ),
            );
        }
    }
    Ok((lo, hi))
}

fn validate_cftoc(spec: ProblemSpec, name: String) -> Res<Problem> {
    let mut filled = spec.clone();
    not_allowed(
        &[
            ("H", spec.h.is_some()),
            ("f", spec.f.is_some()),
            ("F", spec.f_theta.is_some()),
            ("A", spec.a.is_some()),
            ("b", spec.b.is_some()),
            ("B", spec.b_theta.is_some()),
            ("theta_min", spec.theta_min.is_some()),
            ("theta_max", spec.theta_max.is_some()),
            ("equalities", spec.equalities.is_some()),
            ("Y", spec.y.is_some()),
            ("c", spec.c.is_some()),
            ("c0", spec.c0.is_some()),
        ],
        "cftoc",
        "raw-mpQP keys need `kind = \"mpqp\"`; system matrices belong in [system]",
    )?;
    filled.kind = Some(KindSpec::Cftoc);

    // Horizon.
    let horizon = match spec.horizon {
        None => {
            return missing(
                "horizon",
                "add the prediction horizon N, an integer ≥ 1, e.g. `horizon = 5`",
            )
        }
        Some(n) if n < 1 => {
            return fail(
                "horizon",
                format!("expected an integer ≥ 1, found {n}; fix: give a positive horizon"),
            )
        }
        Some(n) if n > MAX_HORIZON => {
            return fail(
                "horizon",
                format!("expected an integer ≤ {MAX_HORIZON}, found {n}"),
            )
        }
        Some(n) => n as usize,
    };

    // Dynamics.
    let modes: Vec<Mode> = match (&spec.system, &spec.modes) {
        (Some(_), Some(_)) => {
            return fail(
                "modes",
                "both [system] and [[modes]] given; fix: use [system] for a linear problem or \
                 [[modes]] for a piecewise-affine one, not both",
            )
        }
        (None, None) => {
            return missing(
                "system",
                "add a [system] section with A and B (or [[modes]] for a PWA problem)",
            )
        }
        (Some(s), None) => {
            let (sys, c) = system_from(
                "system",
                SystemFields {
                    a: &s.a,
                    b: &s.b,
                    c: &s.c,
                    continuous: s.continuous,
                    ts: s.ts,
                },
            )?;
            filled.system = Some(SystemSpec {
                c: Some(c),
                continuous: Some(s.continuous.unwrap_or(false)),
                ..s.clone()
            });
            vec![Mode {
                system: sys,
                guard: None,
            }]
        }
        (None, Some(ms)) => {
            if ms.is_empty() {
                return fail("modes", "expected at least one [[modes]] entry, found none");
            }
            let mut out = Vec::new();
            let mut filled_modes = Vec::new();
            for (i, m) in ms.iter().enumerate() {
                let prefix = format!("modes[{i}]");
                let (sys, c) = system_from(
                    &prefix,
                    SystemFields {
                        a: &m.a,
                        b: &m.b,
                        c: &m.c,
                        continuous: m.continuous,
                        ts: m.ts,
                    },
                )?;
                if let Some(first) = out.first() {
                    let first: &Mode = first;
                    if sys.nx() != first.system.nx() || sys.nu() != first.system.nu() {
                        return fail(
                            format!("{prefix}.B"),
                            format!(
                                "expected the same sizes as modes[0] (nx = {}, nu = {}), found \
                                 nx = {}, nu = {}",
                                first.system.nx(),
                                first.system.nu(),
                                sys.nx(),
                                sys.nu()
                            ),
                        );
                    }
                }
                let guard = match &m.guard {
                    None => None,
                    Some(g) => {
                        let gp = format!("{prefix}.guard");
                        if g.k.is_none() && g.hx.is_none() && g.hu.is_none() {
                            return missing(&format!("{gp}.k"), "a guard needs Hx and/or Hu and k");
                        }
                        let (hx, hu, k) = rows_from(&gp, &g.hx, &g.hu, &g.k, sys.nx(), sys.nu())?;
                        Some(Guard { hx, hu, k })
                    }
                };
                let mut fm = m.clone();
                fm.c = Some(c);
                fm.continuous = Some(m.continuous.unwrap_or(false));
                filled_modes.push(fm);
                out.push(Mode { system: sys, guard });
            }
            filled.modes = Some(filled_modes);
            out
        }
    };
    let nx = modes[0].system.nx();
    let nu = modes[0].system.nu();
    let (a_name, b_name) = if spec.system.is_some() {
        ("system.A", "system.B")
    } else {
        ("modes[0].A", "modes[0].B")
    };

    // Cost.
    let Some(cs) = &spec.cost else {
        return missing(
            "cost",
            "add a [cost] section with Q (or its diagonal q) and R (or its diagonal r)",
        );
    };
    let q = weight(
        "cost",
        ("Q", &cs.q_matrix),
        ("q", &cs.q),
        nx,
        &format!("nx = {nx}, from {a_name}"),
        false,
    )?;
    let r = weight(
        "cost",
        ("R", &cs.r_matrix),
        ("r", &cs.r),
        nu,
        &format!("nu = {nu}, from {b_name}"),
        true,
    )?;
    let mut filled_cost: CostSpec = cs.clone();
    let p = match (&cs.p, cs.terminal_cost) {
        (Some(_), Some(_)) => {
            return fail(
                "cost.terminal_cost",
                "both P and terminal_cost given; fix: give the matrix P or terminal_cost = \
                 \"dare\" | \"Q\" | \"zero\", not both",
            )
        }
        (Some(pm), None) => {
            let p = matrix("cost.P", pm, 0)?;
            shape_check(
                "cost.P",
                &p,
                nx,
                nx,
                &format!("nx × nx, nx = {nx}, from {a_name}"),
            )?;
            symmetric_check("cost.P", &p)?;
            definiteness_check("cost.P", &p, false)?;
            p
        }
        (None, tc) => {
            let tc = tc.unwrap_or(TerminalCostSpec::Q);
            filled_cost.terminal_cost = Some(tc);
            match tc {
                TerminalCostSpec::Q => q.clone(),
                TerminalCostSpec::Zero => DMatrix::zeros(nx, nx),
                TerminalCostSpec::Dare => {
                    let s = &modes[0].system;
                    linalg::dare(&s.a, &s.b, &q, &r).map_err(|e| {
                        ProblemError::new(
                            "cost.terminal_cost",
                            format!("\"dare\" (on the discrete-time {a_name}, {b_name}): {e}"),
                        )
                    })?
                }
            }
        }
    };
    filled.cost = Some(filled_cost);

    // Constraints.
    let cons = spec.constraints.clone().unwrap_or_default();
    let (x_min, x_max) = bounds(
        "constraints",
        "x_min",
        "x_max",
        &cons.x_min,
        &cons.x_max,
        nx,
        &format!("nx = {nx}, from {a_name}"),
    )?;
    let (u_min, u_max) = bounds(
        "constraints",
        "u_min",
        "u_max",
        &cons.u_min,
        &cons.u_max,
        nu,
        &format!("nu = {nu}, from {b_name}"),
    )?;
    let (hx, hu, k) = rows_from("constraints", &cons.hx, &cons.hu, &cons.k, nx, nu)?;
    let terminal = match cons.terminal.unwrap_or_default() {
        TerminalSpec::None => TerminalConstraint::None,
        TerminalSpec::Origin => TerminalConstraint::Origin,
    };
    filled.constraints = Some(ConstraintsSpec {
        x_min: Some(to_vec(&x_min)),
        x_max: Some(to_vec(&x_max)),
        u_min: Some(to_vec(&u_min)),
        u_max: Some(to_vec(&u_max)),
        terminal: Some(cons.terminal.unwrap_or_default()),
        ..cons.clone()
    });

    // Domain.
    let ds = spec.domain.clone().unwrap_or_default();
    let dom_side = |key: &str, given: &Option<Vector>, state: &DVector<f64>| -> Res<DVector<f64>> {
        let field = format!("domain.{key}");
        match given {
            Some(v) => vector(
                &field,
                v,
                nx,
                &format!("nx = {nx}, from {a_name}; the parameter box must be finite"),
                Allow::Finite,
            ),
            None => {
                if let Some(i) = state.iter().position(|v| !v.is_finite()) {
                    return fail(
                        field,
                        format!(
                            "not given, and its default, the state box constraints.{key}, has \
                             the infinite entry [{i}] = {}; the domain must be finite; fix: add \
                             `[domain]` with `{key} = [...]` ({nx} finite entries) or bound \
                             constraints.{key}[{i}]",
                            describe(state[i])
                        ),
                    );
                }
                Ok(state.clone())
            }
        }
    };
    let dmin = dom_side("x_min", &ds.x_min, &x_min)?;
    let dmax = dom_side("x_max", &ds.x_max, &x_max)?;
    for i in 0..nx {
        if dmin[i] >= dmax[i] {
            return fail(
                format!("domain.x_min[{i}]"),
                format!(
                    "expected x_min[{i}] < x_max[{i}] (the box must have positive width), found \
                     x_min[{i}] = {} ≥ x_max[{i}] = {}; fix: correct the domain (it defaults to \
                     the state box)",
                    describe(dmin[i]),
                    describe(dmax[i])
                ),
            );
        }
    }
    filled.domain = Some(DomainSpec {
        x_min: Some(to_vec(&dmin)),
        x_max: Some(to_vec(&dmax)),
    });

    // Measured parameters.
    let parameters = match &spec.parameters {
        None => Vec::new(),
        Some(ps) => {
            let (params, filled_ps) = parameters_from(&spec, ps, nx, a_name)?;
            filled.parameters = Some(filled_ps);
            params
        }
    };

    Ok(Problem {
        name,
        kind: ProblemKind::Cftoc(Cftoc {
            horizon,
            modes,
            cost: Cost { q, r, p },
            constraints: Constraints {
                x_min,
                x_max,
                u_min,
                u_max,
                hx,
                hu,
                k,
                terminal,
            },
            domain: Domain {
                min: dmin,
                max: dmax,
            },
            parameters,
        }),
        spec: filled,
    })
}

/// True for a name usable as an identifier in generated code: `[A-Za-z_][A-Za-z0-9_]*`.
fn is_identifier(s: &str) -> bool {
    let mut chars = s.chars();
    matches!(chars.next(), Some(c) if c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// `[[parameters]]`: names, kinds, E (nx × size, discretised per mode for continuous systems)
/// and finite bounds with min < max. Returns the parameters and their filled-in specs.
fn parameters_from(
    spec: &ProblemSpec,
    ps: &[ParameterSpec],
    nx: usize,
    a_name: &str,
) -> Res<(Vec<Parameter>, Vec<ParameterSpec>)> {
    // Per mode: Some((continuous A, ts)) if the mode is continuous, None if discrete.
    type ContinuousA = Option<(DMatrix<f64>, f64)>;
    let mut timing: Vec<(String, ContinuousA)> = Vec::new();
    let mut push_timing = |prefix: String, a: &Option<Matrix>, cont: Option<bool>, ts| -> Res<()> {
        let t = if cont.unwrap_or(false) {
            let a = matrix(
                &format!("{prefix}.A"),
                a.as_ref().map_or(&Vec::new(), |a| a),
                0,
            )?;
            Some((a, ts))
        } else {
            None
        };
        timing.push((prefix, t));
        Ok(())
    };
    if let Some(s) = &spec.system {
        push_timing("system".into(), &s.a, s.continuous, s.ts.unwrap_or(0.0))?;
    }
    for (i, m) in spec.modes.iter().flatten().enumerate() {
        push_timing(
            format!("modes[{i}]"),
            &m.a,
            m.continuous,
            m.ts.unwrap_or(0.0),
        )?;
    }
    let mut names: Vec<String> = (1..=nx).map(|i| format!("x{i}")).collect();
    let mut out = Vec::new();
    let mut filled = Vec::new();
    for (i, p) in ps.iter().enumerate() {
        let prefix = format!("parameters[{i}]");
        let name = match &p.name {
            None => {
                return missing(
                    &format!("{prefix}.name"),
                    "give the parameter a name, e.g. `name = \"wind_phi\"` (it names the \
                     parameter's entries of θ in the artifact and in generated code)",
                )
            }
            Some(n) if !is_identifier(n) => {
                return fail(
                    format!("{prefix}.name"),
                    format!(
                        "expected an identifier (a letter or _, then letters, digits or _), \
                         found {n:?}; fix: rename it, e.g. \"wind_phi\""
                    ),
                )
            }
            Some(n) => n.clone(),
        };
        let kind = match p.kind.unwrap_or_default() {
            ParameterKindSpec::Disturbance => ParameterKind::Disturbance,
        };
        let fe = format!("{prefix}.E");
        let Some(es) = &p.e else {
            return missing(
                &fe,
                &format!(
                    "give the matrix E ({nx}×size: one row per state, one column per entry of \
                     the parameter) through which w enters x(k+1) = A x + B u + c + E w"
                ),
            );
        };
        let e = matrix(&fe, es, 0)?;
        if e.nrows() != nx || e.ncols() == 0 {
            return fail(
                &fe,
                format!(
                    "wrong shape: expected {nx}×size (nx = {nx} rows, from {a_name}; size ≥ 1 \
                     columns, one per entry of the parameter), found {}×{}; fix: write E as \
                     {nx} rows, e.g. [[0], [1], …] for a scalar parameter",
                    e.nrows(),
                    e.ncols()
                ),
            );
        }
        let size = e.ncols();
        let what = format!("size = {size}, the columns of {fe}");
        let fmin = format!("{prefix}.min");
        let fmax = format!("{prefix}.max");
        let Some(lo) = &p.min else {
            return missing(
                &fmin,
                &format!("give the lower bounds of the parameter ({size} finite entries)"),
            );
        };
        let Some(hi) = &p.max else {
            return missing(
                &fmax,
                &format!("give the upper bounds of the parameter ({size} finite entries)"),
            );
        };
        let lo = vector(&fmin, lo, size, &what, Allow::Finite)?;
        let hi = vector(&fmax, hi, size, &what, Allow::Finite)?;
        for j in 0..size {
            if lo[j] >= hi[j] {
                return fail(
                    format!("{fmin}[{j}]"),
                    format!(
                        "expected min[{j}] < max[{j}] (the parameter's range is part of the \
                         domain box and must have positive width), found min[{j}] = {} ≥ \
                         max[{j}] = {}; fix: correct the bounds",
                        num(lo[j]),
                        num(hi[j])
                    ),
                );
            }
        }
        let entry = Parameter {
            name: name.clone(),
            kind,
            min: lo.clone(),
            max: hi.clone(),
            e: Vec::new(),
        };
        for en in entry.entry_names() {
            if names.contains(&en) {
                return fail(
                    format!("{prefix}.name"),
                    format!(
                        "the θ entry name {en:?} is already taken (θ = [x1 … x{nx}, then the \
                         parameters' names]); fix: give every parameter a distinct name"
                    ),
                );
            }
            names.push(en);
        }
        let mut per_mode = Vec::new();
        for (mprefix, t) in &timing {
            match t {
                None => per_mode.push(e.clone()),
                Some((a, ts)) => {
                    let (_, ed, _) = linalg::discretize_zoh(a, &e, &DVector::zeros(nx), *ts)
                        .map_err(|err| {
                            ProblemError::new(
                                &fe,
                                format!("zero-order hold of E with {mprefix}.A failed: {err}"),
                            )
                        })?;
                    per_mode.push(ed);
                }
            }
        }
        out.push(Parameter {
            e: per_mode,
            ..entry
        });
        filled.push(ParameterSpec {
            name: Some(name),
            kind: Some(p.kind.unwrap_or_default()),
            e: Some(es.clone()),
            min: Some(to_vec(&lo)),
            max: Some(to_vec(&hi)),
        });
    }
    if out.is_empty() {
        return fail(
            "parameters",
            "an empty list of parameters; fix: remove `parameters` or add [[parameters]] entries",
        );
    }
    Ok((out, filled))
}

/// A weight given as a full matrix (`Q`) or as its diagonal (`q`): exactly one.
fn weight(
    section: &str,
    full: (&str, &Option<Matrix>),
    diag: (&str, &Option<Vector>),
    n: usize,
    what: &str,
    strict: bool,
) -> Res<DMatrix<f64>> {
    let ff = format!("{section}.{}", full.0);
    let fd = format!("{section}.{}", diag.0);
    let m = match (full.1, diag.1) {
        (Some(_), Some(_)) => {
            return fail(
                &fd,
                format!(
                    "both {} and {} given; fix: give exactly one (the full matrix or its \
                     diagonal)",
                    full.0, diag.0
                ),
            )
        }
        (None, None) => {
            return missing(
                &ff,
                &format!(
                    "give {} ({n}×{n} matrix) or {} (its diagonal, {n} entries)",
                    full.0, diag.0
                ),
            )
        }
        (Some(m), None) => {
            let m = matrix(&ff, m, 0)?;
            if !m.is_square() {
                return fail(
                    &ff,
                    format!(
                        "not square: expected {n}×{n} ({what}), found {}×{}",
                        m.nrows(),
                        m.ncols()
                    ),
                );
            }
            shape_check(&ff, &m, n, n, what)?;
            symmetric_check(&ff, &m)?;
            definiteness_check(&ff, &m, strict)?;
            m
        }
        (None, Some(d)) => {
            let d = vector(&fd, d, n, what, Allow::Finite)?;
            let m = DMatrix::from_diagonal(&d);
            definiteness_check(&fd, &m, strict)?;
            m
        }
    };
    Ok(m)
}

fn validate_mpqp(spec: ProblemSpec, name: String) -> Res<Problem> {
    not_allowed(
        &[
            ("horizon", spec.horizon.is_some()),
            ("system", spec.system.is_some()),
            ("modes", spec.modes.is_some()),
            ("cost", spec.cost.is_some()),
            ("constraints", spec.constraints.is_some()),
            ("domain", spec.domain.is_some()),
            ("parameters", spec.parameters.is_some()),
        ],
        "mpqp",
        "a raw mpQP is given by H, f, F, A, b, B, theta_min, theta_max (remove the CFTOC keys \
         or drop kind = \"mpqp\")",
    )?;
    let Some(hs) = &spec.h else {
        return missing("H", "give the Hessian H (n×n, symmetric positive definite)");
    };
    let h = matrix("H", hs, 0)?;
    if h.nrows() == 0 {
        return fail(
            "H",
            "expected at least one decision variable, found an empty matrix",
        );
    }
    if !h.is_square() {
        return fail(
            "H",
            format!(
                "not square: expected n×n, found {}×{}; fix: one row and column per decision \
                 variable",
                h.nrows(),
                h.ncols()
            ),
        );
    }
    symmetric_check("H", &h)?;
    definiteness_check("H", &h, true)?;
    let n = h.nrows();
    let Some(tmin) = &spec.theta_min else {
        return missing(
            "theta_min",
            "give the lower corner of the parameter box (p entries)",
        );
    };
    let Some(tmax) = &spec.theta_max else {
        return missing(
            "theta_max",
            "give the upper corner of the parameter box (p entries)",
        );
    };
    let p = tmin.len();
    if p == 0 {
        return fail(
            "theta_min",
            "expected at least one parameter, found an empty vector",
        );
    }
    let theta_min = vector(
        "theta_min",
        tmin,
        p,
        "p, the number of parameters",
        Allow::Finite,
    )?;
    let theta_max = vector(
        "theta_max",
        tmax,
        p,
        &format!("p = {p}, from theta_min"),
        Allow::Finite,
    )?;
    for i in 0..p {
        if theta_min[i] >= theta_max[i] {
            return fail(
                format!("theta_min[{i}]"),
                format!(
                    "inverted bounds: expected theta_min[{i}] < theta_max[{i}], found \
                     theta_min[{i}] = {} ≥ theta_max[{i}] = {}; fix: swap or correct them",
                    describe(theta_min[i]),
                    describe(theta_max[i])
                ),
            );
        }
    }
    let f = match &spec.f {
        Some(v) => vector("f", v, n, &format!("n = {n}, from H"), Allow::Finite)?,
        None => DVector::zeros(n),
    };
    let f_theta = match &spec.f_theta {
        Some(m) => {
            let m = matrix("F", m, p)?;
            shape_check(
                "F",
                &m,
                n,
                p,
                &format!("n × p, n = {n} from H, p = {p} from theta_min"),
            )?;
            m
        }
        None => DMatrix::zeros(n, p),
    };
    let (a, b) = match (&spec.a, &spec.b) {
        (Some(am), Some(bv)) => {
            let a = matrix("A", am, n)?;
            if a.ncols() != n {
                return fail(
                    "A",
                    format!(
                        "wrong shape: expected m×{n} (n = {n} columns, from H), found {}×{}",
                        a.nrows(),
                        a.ncols()
                    ),
                );
            }
            let m = a.nrows();
            let b = vector(
                "b",
                bv,
                m,
                &format!("m = {m}, the rows of A"),
                Allow::Finite,
            )?;
            (a, b)
        }
        (Some(_), None) => return missing("b", "A z ≤ b + Bθ needs b (one entry per row of A)"),
        (None, Some(_)) => {
            return missing("A", "b is given, so give the constraint matrix A (m×n)")
        }
        (None, None) => (DMatrix::zeros(0, n), DVector::zeros(0)),
    };
    let m = a.nrows();
    let b_theta = match &spec.b_theta {
        Some(bm) => {
            let bm = matrix("B", bm, p)?;
            shape_check(
                "B",
                &bm,
                m,
                p,
                &format!("m × p, m = {m} rows of A, p = {p}"),
            )?;
            bm
        }
        None => DMatrix::zeros(m, p),
    };
    let mut equalities = Vec::new();
    for (i, &e) in spec.equalities.iter().flatten().enumerate() {
        if e < 0 || e as u64 >= m as u64 {
            return fail(
                format!("equalities[{i}]"),
                format!(
                    "index out of range: expected a row index of A in 0..{m} (A has {m} rows), \
                     found {e}; fix: list 0-based row indices of A"
                ),
            );
        }
        equalities.push(e as usize);
    }
    equalities.sort_unstable();
    equalities.dedup();
    let y = match &spec.y {
        Some(ym) => {
            let ym = matrix("Y", ym, 0)?;
            shape_check("Y", &ym, p, p, &format!("p × p, p = {p}"))?;
            symmetric_check("Y", &ym)?;
            ym
        }
        None => DMatrix::zeros(p, p),
    };
    let c = match &spec.c {
        Some(v) => vector(
            "c",
            v,
            p,
            &format!("p = {p}, from theta_min"),
            Allow::Finite,
        )?,
        None => DVector::zeros(p),
    };
    let c0 = spec.c0.unwrap_or(0.0);
    if !c0.is_finite() {
        return fail(
            "c0",
            format!("expected a finite number, found {}", describe(c0)),
        );
    }
    let mpqp = MpQp {
        h,
        f,
        f_theta,
        a,
        b,
        b_theta,
        equalities,
        theta_min,
        theta_max,
        y,
        c,
        c0,
    };
    let filled = mpqp_to_spec(&mpqp, &name);
    Ok(Problem {
        name,
        kind: ProblemKind::MpQp(mpqp),
        spec: filled,
    })
}

/// The spec of a raw mpQP (every key written out).
pub fn mpqp_to_spec(m: &MpQp, name: &str) -> ProblemSpec {
    ProblemSpec {
        name: Some(name.to_string()),
        kind: Some(KindSpec::Mpqp),
        h: Some(to_rows(&m.h)),
        f: Some(to_vec(&m.f)),
        f_theta: Some(to_rows(&m.f_theta)),
        a: Some(to_rows(&m.a)),
        b: Some(to_vec(&m.b)),
        b_theta: Some(to_rows(&m.b_theta)),
        theta_min: Some(to_vec(&m.theta_min)),
        theta_max: Some(to_vec(&m.theta_max)),
        equalities: Some(m.equalities.iter().map(|&i| i as i64).collect()),
        y: Some(to_rows(&m.y)),
        c: Some(to_vec(&m.c)),
        c0: Some(m.c0),
        ..ProblemSpec::default()
    }
}

/// A raw mpQP as JSON in the problem-file format (`kind = "mpqp"`, keys H, f, F, A, b, B,
/// theta_min, theta_max, equalities, Y, c, c0); `parse_json` reads it back.
pub fn mpqp_to_json(m: &MpQp) -> String {
    mpqp_to_spec(m, "mpqp").to_json_pretty()
}

/// As [`mpqp_to_json`] with a chosen problem name.
pub fn mpqp_to_json_named(m: &MpQp, name: &str) -> String {
    mpqp_to_spec(m, name).to_json_pretty()
}

#[cfg(test)]
mod tests {
    use super::*;

    const DI: &str = r#"
name = "di"
horizon = 3
[system]
A = [[1, 1], [0, 1]]
B = [[0], [1]]
[cost]
Q = [[1, 0], [0, 1]]
R = [[1]]
[constraints]
x_min = [-10, -10]
x_max = [10, 10]
u_min = [-1]
u_max = [1]
"#;

    /// DI with one line replaced (`from` must occur in DI).
    fn di_with(from: &str, to: &str) -> String {
        assert!(DI.contains(from), "{from}");
        DI.replacen(from, to, 1)
    }

    fn err_of(text: &str) -> ProblemError {
        match parse_toml(text) {
            Ok(_) => panic!("expected an error for:\n{text}"),
            Err(e) => e,
        }
    }

    fn assert_msg(e: &ProblemError, field: &str, parts: &[&str]) {
        assert_eq!(e.field, field, "{e}");
        let s = e.to_string();
        for p in parts {
            assert!(s.contains(p), "message lacks {p:?}: {s}");
        }
    }

    fn problems_dir() -> std::path::PathBuf {
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../problems")
    }

    fn cftoc(p: &Problem) -> &Cftoc {
        match &p.kind {
            ProblemKind::Cftoc(c) => c,
            ProblemKind::MpQp(_) => panic!("not a CFTOC"),
        }
    }

    #[test]
    fn valid_double_integrator_and_defaults() {
        let p = parse_toml(DI).unwrap();
        let c = cftoc(&p);
        assert_eq!(c.horizon, 3);
        assert_eq!(c.cost.p, c.cost.q, "default terminal cost is Q");
        assert_eq!(c.constraints.terminal, TerminalConstraint::None);
        assert_eq!(c.domain.min.as_slice(), &[-10.0, -10.0]);
        assert_eq!(c.modes.len(), 1);
        assert!(c.modes[0].guard.is_none());
        let s = &p.spec;
        assert_eq!(s.kind, Some(KindSpec::Cftoc));
        assert_eq!(
            s.cost.as_ref().unwrap().terminal_cost,
            Some(TerminalCostSpec::Q)
        );
        assert_eq!(s.system.as_ref().unwrap().c, Some(vec![0.0, 0.0]));
        assert_eq!(
            s.constraints.as_ref().unwrap().terminal,
            Some(TerminalSpec::None)
        );
        // Deterministic JSON, re-readable, and it validates to the same problem.
        let j1 = p.spec_json();
        let p2 = parse_json(&j1).unwrap();
        assert_eq!(p2.spec_json(), j1);
        assert_eq!(cftoc(&p2).cost, c.cost);
    }

    #[test]
    fn infinite_bounds_survive_json() {
        let t = di_with("x_max = [10, 10]", "x_max = [10, inf]")
            + "[domain]\nx_min = [-1, -1]\nx_max = [1, 1]\n";
        let p = parse_toml(&t).unwrap();
        assert_eq!(cftoc(&p).constraints.x_max[1], f64::INFINITY);
        let j = p.spec_json();
        assert!(j.contains("\"inf\""), "{j}");
        let p2 = parse_json(&j).unwrap();
        assert_eq!(cftoc(&p2).constraints, cftoc(&p).constraints);
        // Omitted bounds become ±inf in the filled spec.
        let t = di_with("u_min = [-1]\n", "");
        let p = parse_toml(&t).unwrap();
        assert_eq!(cftoc(&p).constraints.u_min[0], f64::NEG_INFINITY);
    }

    #[test]
    fn error_wrong_dimension_b_rows() {
        let e = err_of(&di_with("B = [[0], [1]]", "B = [[0], [1], [2]]"));
        assert_msg(&e, "system.B", &["expected 2×nu", "found 3×1", "fix"]);
    }

    #[test]
    fn error_wrong_length_x_max() {
        let e = err_of(&di_with("x_max = [10, 10]", "x_max = [10, 10, 10]"));
        assert_msg(
            &e,
            "constraints.x_max",
            &["expected 2 entries", "found 3", "nx = 2"],
        );
    }

    #[test]
    fn error_non_square() {
        let e = err_of(&di_with(
            "A = [[1, 1], [0, 1]]",
            "A = [[1, 1, 0], [0, 1, 0]]",
        ));
        assert_msg(&e, "system.A", &["not square", "nx×nx", "found 2×3"]);
        let e = err_of(&di_with("Q = [[1, 0], [0, 1]]", "Q = [[1, 0]]"));
        assert_msg(&e, "cost.Q", &["not square", "expected 2×2", "found 1×2"]);
    }

    #[test]
    fn error_non_symmetric() {
        let e = err_of(&di_with("Q = [[1, 0], [0, 1]]", "Q = [[1, 0.5], [0, 1]]"));
        assert_msg(
            &e,
            "cost.Q",
            &["symmetric", "cost.Q[0][1] = 0.5", "cost.Q[1][0] = 0"],
        );
        let e = err_of("name = \"m\"\nkind = \"mpqp\"\nH = [[2, 1], [0, 2]]\ntheta_min = [0]\ntheta_max = [1]\n");
        assert_msg(&e, "H", &["symmetric"]);
    }

    #[test]
    fn error_indefinite() {
        let e = err_of(&di_with("Q = [[1, 0], [0, 1]]", "Q = [[1, 2], [2, 1]]"));
        assert_msg(
            &e,
            "cost.Q",
            &["positive semidefinite", "smallest eigenvalue -1;"],
        );
        let e = err_of(&di_with("R = [[1]]", "R = [[0]]"));
        assert_msg(
            &e,
            "cost.R",
            &["positive definite", "smallest eigenvalue 0;"],
        );
        let e = err_of(&di_with("R = [[1]]", "r = [-2]"));
        assert_msg(
            &e,
            "cost.r",
            &["positive definite", "smallest eigenvalue -2;"],
        );
        let e = err_of("name = \"m\"\nkind = \"mpqp\"\nH = [[1, 0], [0, -1]]\ntheta_min = [0]\ntheta_max = [1]\n");
        assert_msg(&e, "H", &["positive definite", "smallest eigenvalue -1;"]);
    }

    #[test]
    fn error_inverted_bounds() {
        let e = err_of(&di_with("x_min = [-10, -10]", "x_min = [-10, 11]"));
        assert_msg(
            &e,
            "constraints.x_min[1]",
            &["inverted", "x_min[1] = 11 > x_max[1] = 10"],
        );
    }

    #[test]
    fn error_nan() {
        let e = err_of(&di_with("A = [[1, 1], [0, 1]]", "A = [[1, nan], [0, 1]]"));
        assert_msg(&e, "system.A[0][1]", &["finite", "found NaN"]);
        let e = err_of(&di_with("u_max = [1]", "u_max = [nan]"));
        assert_msg(&e, "constraints.u_max[0]", &["found NaN"]);
        let e = err_of(&di_with("x_min = [-10, -10]", "x_min = [-10, inf]"));
        assert_msg(&e, "constraints.x_min[1]", &["-inf", "found inf"]);
    }

    #[test]
    fn error_horizon() {
        let e = err_of(&di_with("horizon = 3", "horizon = 0"));
        assert_msg(&e, "horizon", &["≥ 1", "found 0"]);
        let e = err_of(&di_with("horizon = 3", "horizon = -2"));
        assert_msg(&e, "horizon", &["found -2"]);
        let e = err_of(&di_with("horizon = 3", ""));
        assert_msg(&e, "horizon", &["missing required key"]);
    }

    #[test]
    fn error_unknown_key() {
        let e = err_of(&di_with("u_max = [1]", "u_max = [1]\numax = [2]"));
        assert_msg(
            &e,
            "constraints.umax",
            &["unknown field `umax`", "line 15", "column 1"],
        );
        let e = err_of(&di_with("name = \"di\"", "name = \"di\"\nhorizn = 3"));
        assert_msg(&e, "horizn", &["unknown field"]);
        let e = err_of(&di_with("R = [[1]]", "R = [[1]]\nq_diag = [1]"));
        assert_msg(&e, "cost.q_diag", &["unknown field", "expected one of"]);
    }

    #[test]
    fn error_missing_required() {
        let e = err_of(&di_with("B = [[0], [1]]", ""));
        assert_msg(&e, "system.B", &["missing required key"]);
        let e = err_of(&di_with("name = \"di\"", ""));
        assert_msg(&e, "name", &["missing required key"]);
        let e = err_of(&di_with("Q = [[1, 0], [0, 1]]", ""));
        assert_msg(&e, "cost.Q", &["missing required key", "q (its diagonal"]);
        let e = err_of("name = \"m\"\nkind = \"mpqp\"\nH = [[2]]\ntheta_max = [1]\n");
        assert_msg(&e, "theta_min", &["missing required key"]);
    }

    #[test]
    fn error_ts() {
        let e = err_of(&di_with(
            "B = [[0], [1]]",
            "B = [[0], [1]]\ncontinuous = true\nts = -0.1",
        ));
        assert_msg(&e, "system.ts", &["> 0", "found -0.1"]);
        let e = err_of(&di_with(
            "B = [[0], [1]]",
            "B = [[0], [1]]\ncontinuous = true\nts = 0",
        ));
        assert_msg(&e, "system.ts", &["found 0"]);
        let e = err_of(&di_with(
            "B = [[0], [1]]",
            "B = [[0], [1]]\ncontinuous = true",
        ));
        assert_msg(
            &e,
            "system.ts",
            &["missing", "continuous = true", "ts = 0.1"],
        );
    }

    #[test]
    fn error_equalities_out_of_range() {
        let t = "name = \"m\"\nkind = \"mpqp\"\nH = [[2]]\nA = [[1], [-1]]\nb = [1, 1]\nequalities = [0, 2]\ntheta_min = [0]\ntheta_max = [1]\n";
        let e = err_of(t);
        assert_msg(&e, "equalities[1]", &["out of range", "0..2", "found 2"]);
    }

    #[test]
    fn error_ragged() {
        let e = err_of(&di_with("A = [[1, 1], [0, 1]]", "A = [[1, 1], [0]]"));
        assert_msg(&e, "system.A", &["ragged", "2 entries", "found 1 in row 1"]);
    }

    #[test]
    fn error_domain_not_finite() {
        let t = di_with("x_max = [10, 10]", "x_max = [10, inf]");
        let e = err_of(&t);
        assert_msg(
            &e,
            "domain.x_max",
            &["not given", "constraints.x_max", "[1] = inf", "[domain]"],
        );
        let t = DI.to_string() + "[domain]\nx_min = [-1, -inf]\nx_max = [1, 1]\n";
        let e = err_of(&t);
        assert_msg(&e, "domain.x_min[1]", &["finite", "found -inf"]);
    }

    #[test]
    fn error_toml_syntax_has_line_and_column() {
        let e = err_of("name = \"x\"\nhorizon = [1,\n");
        assert!(
            e.message.contains("line 2") || e.message.contains("line 3"),
            "{e}"
        );
        assert!(e.message.contains("column"), "{e}");
        let e = err_of(&di_with("horizon = 3", "horizon = \"three\""));
        assert_msg(&e, "horizon", &["invalid type", "line 3"]);
    }

    #[test]
    fn error_json() {
        let e = parse_json("{\"name\": \"x\", \"horizon\": 2, \"bogus\": 1}").unwrap_err();
        assert_msg(&e, "bogus", &["unknown field", "line 1"]);
        let e = parse_json("{\"name\": \"x\",\n \"horizon\": }").unwrap_err();
        assert!(e.message.contains("line 2"), "{e}");
    }

    #[test]
    fn error_mixed_kinds_and_pairs() {
        let e = err_of(&(DI.to_string().replace("[system]", "H = [[1]]\n[system]")));
        assert_msg(&e, "H", &["not allowed", "kind = \"mpqp\""]);
        let e = err_of(&di_with("R = [[1]]", "R = [[1]]\nr = [1]"));
        assert_msg(&e, "cost.r", &["exactly one"]);
        let e = err_of(&di_with(
            "R = [[1]]",
            "R = [[1]]\nP = [[1, 0], [0, 1]]\nterminal_cost = \"zero\"",
        ));
        assert_msg(&e, "cost.terminal_cost", &["not both"]);
        let e = err_of(&di_with("R = [[1]]", "R = [[1]]\nterminal_cost = \"lqr\""));
        assert_msg(&e, "cost.terminal_cost", &["unknown variant", "dare"]);
    }

    #[test]
    fn error_dare_not_stabilisable() {
        let t = di_with("B = [[0], [1]]", "B = [[0], [0]]")
            .replace("R = [[1]]", "R = [[1]]\nterminal_cost = \"dare\"");
        let e = err_of(&t);
        assert_msg(&e, "cost.terminal_cost", &["stabilis", "dare"]);
    }

    #[test]
    fn load_errors_name_the_path() {
        let e = load(std::path::Path::new("/nonexistent/dir/p.toml")).unwrap_err();
        assert!(e.field.contains("/nonexistent/dir/p.toml"), "{e}");
        assert!(e.message.contains("cannot read"), "{e}");
        let e = load(std::path::Path::new("/nonexistent/p.yaml")).unwrap_err();
        assert!(e.message.contains(".toml or .json"), "{e}");
    }

    #[test]
    fn mpqp_json_round_trip() {
        let p = load(&problems_dir().join("small_mpqp.toml")).unwrap();
        let ProblemKind::MpQp(m) = &p.kind else {
            panic!("not an mpQP")
        };
        let j = mpqp_to_json(m);
        let back = parse_json(&j).unwrap();
        let ProblemKind::MpQp(m2) = &back.kind else {
            panic!("not an mpQP")
        };
        assert_eq!(m, m2);
        assert_eq!(m.equalities, vec![5]);
        let pj = load(&problems_dir().join("small_mpqp.json")).unwrap();
        let ProblemKind::MpQp(m3) = &pj.kind else {
            panic!("not an mpQP")
        };
        assert_eq!(m, m3, "the TOML and JSON files hold the same mpQP");
        assert_eq!(p.spec_json(), pj.spec_json());
    }

    #[test]
    fn every_problem_file_loads() {
        let mut count = 0;
        let mut entries: Vec<_> = std::fs::read_dir(problems_dir())
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| {
                matches!(
                    p.extension().and_then(|e| e.to_str()),
                    Some("toml" | "json")
                )
            })
            .collect();
        entries.sort();
        for path in &entries {
            let p = load(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            let _ = crate::condense::condense_problem(&p);
            count += 1;
        }
        assert!(count >= 9, "found only {count} problem files");
    }

    #[test]
    fn odd_inputs_are_errors_not_panics() {
        let cases = [
            String::new(),
            "name = 3".into(),
            "[system]".into(),
            di_with("A = [[1, 1], [0, 1]]", "A = []"),
            di_with("A = [[1, 1], [0, 1]]", "A = [[]]"),
            di_with("B = [[0], [1]]", "B = [[], []]"),
            di_with("Q = [[1, 0], [0, 1]]", "Q = []"),
            di_with("R = [[1]]", "R = [[1e308]]\nP = [[inf, 0], [0, 1]]"),
            di_with("horizon = 3", "horizon = 1.5"),
            di_with("horizon = 3", "horizon = 100000"),
            di_with("B = [[0], [1]]", "B = [[0], [1]]\ncontinuous = true\nts = 1e300"),
            di_with("A = [[1, 1], [0, 1]]", "A = [[1e300, 1], [0, 1]]")
                .replace("R = [[1]]", "R = [[1]]\nterminal_cost = \"dare\""),
            di_with("u_max = [1]", "u_max = [1]\nk = [1]"),
            di_with("u_max = [1]", "u_max = [1]\nHx = [[1, 0]]\nk = [1, 2]"),
            di_with("u_max = [1]", "u_max = [1]\nterminal = \"somewhere\""),
            DI.to_string() + "[domain]\nx_min = [1, 1]\nx_max = [1, 2]\n",
            DI.to_string() + "[[modes]]\nA = [[1]]\nB = [[1]]\n",
            "name = \"m\"\nkind = \"mpqp\"\nH = [[2]]\nA = [[1]]\ntheta_min = [0]\ntheta_max = [1]\n".into(),
            "name = \"m\"\nkind = \"mpqp\"\nH = [[2]]\ntheta_min = []\ntheta_max = []\n".into(),
            "name = \"m\"\nkind = \"mpqp\"\nH = [[2]]\nb = [inf]\nA = [[1]]\ntheta_min = [0]\ntheta_max = [1]\n".into(),
            "name = \"m\"\nkind = \"mpqp\"\nH = [[2]]\nequalities = [-1]\ntheta_min = [0]\ntheta_max = [1]\n".into(),
        ];
        for t in &cases {
            let e = parse_toml(t).expect_err(t);
            assert!(!e.field.is_empty() && !e.message.is_empty(), "{t}: {e}");
        }
        for j in [
            "",
            "[]",
            "{",
            "{\"name\": null}",
            "{\"name\": \"x\", \"horizon\": 1e999}",
        ] {
            assert!(parse_json(j).is_err(), "{j}");
        }
    }

    #[test]
    fn parameters_validated_and_errors_name_the_field() {
        let par = |body: &str| format!("{DI}[[parameters]]\n{body}\n");
        let ok = par("name = \"w\"\nE = [[0], [1]]\nmin = [-1]\nmax = [2]");
        let p = parse_toml(&ok).unwrap();
        let c = cftoc(&p);
        assert_eq!((c.nw(), c.ntheta()), (1, 3));
        assert_eq!(c.theta_min().as_slice(), &[-10.0, -10.0, -1.0]);
        assert_eq!(p.theta_names(), vec!["x1", "x2", "w"]);
        let filled = p.spec.parameters.as_ref().unwrap();
        assert_eq!(filled[0].kind, Some(ParameterKindSpec::Disturbance));
        // Round trip through JSON.
        let p2 = parse_json(&p.spec_json()).unwrap();
        assert_eq!(p2.spec_json(), p.spec_json());
        assert_eq!(cftoc(&p2).parameters, c.parameters);
        let cases: [(&str, &str, &[&str]); 9] = [
            (
                "E = [[0], [1]]\nmin = [-1]\nmax = [1]",
                "parameters[0].name",
                &["missing"],
            ),
            (
                "name = \"1w\"\nE = [[0], [1]]\nmin = [-1]\nmax = [1]",
                "parameters[0].name",
                &["identifier"],
            ),
            (
                "name = \"x2\"\nE = [[0], [1]]\nmin = [-1]\nmax = [1]",
                "parameters[0].name",
                &["already taken"],
            ),
            (
                "name = \"w\"\nmin = [-1]\nmax = [1]",
                "parameters[0].E",
                &["missing", "2×size"],
            ),
            (
                "name = \"w\"\nE = [[0, 1]]\nmin = [-1]\nmax = [1]",
                "parameters[0].E",
                &["wrong shape", "found 1×2"],
            ),
            (
                "name = \"w\"\nE = [[0], [1]]\nmax = [1]",
                "parameters[0].min",
                &["missing"],
            ),
            (
                "name = \"w\"\nE = [[0], [1]]\nmin = [-1, 0]\nmax = [1]",
                "parameters[0].min",
                &["wrong length", "expected 1"],
            ),
            (
                "name = \"w\"\nE = [[0], [1]]\nmin = [1]\nmax = [1]",
                "parameters[0].min[0]",
                &["positive width"],
            ),
            (
                "name = \"w\"\nE = [[0], [1]]\nmin = [-inf]\nmax = [1]",
                "parameters[0].min[0]",
                &["finite"],
            ),
        ];
        for (body, field, parts) in cases {
            assert_msg(&err_of(&par(body)), field, parts);
        }
        let e = err_of(&par(
            "name = \"w\"\nkind = \"wind\"\nE = [[0], [1]]\nmin = [-1]\nmax = [1]",
        ));
        assert!(e.message.contains("unknown variant"), "{e}");
        let e = err_of(&par("name = \"w\"\nF = [[0], [1]]\nmin = [-1]\nmax = [1]"));
        assert!(
            e.field.contains("F") && e.message.contains("unknown field"),
            "{e}"
        );
        let two = par("name = \"w\"\nE = [[0], [1]]\nmin = [-1]\nmax = [1]")
            + "[[parameters]]\nname = \"w\"\nE = [[1], [0]]\nmin = [0]\nmax = [1]\n";
        assert_msg(
            &err_of(&two),
            "parameters[1].name",
            &["already taken", "distinct"],
        );
        let raw = "name = \"m\"\nkind = \"mpqp\"\nH = [[2]]\ntheta_min = [0]\ntheta_max = [1]\n\
                   [[parameters]]\nname = \"w\"\n";
        assert_msg(&err_of(raw), "parameters", &["not allowed"]);
    }

    #[test]
    fn quadrotor_files_check_values() {
        let dir = problems_dir();
        for (file, ts01) in [
            ("quadrotor_m1_torques_ts01_n4.toml", true),
            ("quadrotor_m1_torques_ts01_n4_xN0.toml", true),
            ("quadrotor_m1_paper_ts05_n4_xN0.toml", false),
        ] {
            let p = load(&dir.join(file)).unwrap();
            let c = cftoc(&p);
            let s = &c.modes[0].system;
            // Column of δU2 and δU4 in this file's input ordering.
            let (u2, u4) = if s.nu() == 3 { (0, 2) } else { (1, 3) };
            let (e_phi, e_dphi, e_psi, e_dpsi) = if ts01 {
                (0.21, 4.2, 0.561798, 11.235955)
            } else {
                (5.25, 21.0, 14.0449, 56.1798)
            };
            assert!((s.b[(0, u2)] - e_phi).abs() < 1e-9, "{file}: {}", s.b);
            assert!((s.b[(1, u2)] - e_dphi).abs() < 1e-9, "{file}");
            assert!((s.b[(4, u4)] - e_psi).abs() < 1e-4, "{file}");
            assert!((s.b[(5, u4)] - e_dpsi).abs() < 1e-4, "{file}");
            let ts = if ts01 { 0.1 } else { 0.5 };
            assert!((s.a[(0, 1)] - ts).abs() < 1e-14 && (s.a[(0, 0)] - 1.0).abs() < 1e-14);
            assert_eq!(c.horizon, 4);
            assert_eq!(c.cost.p, c.cost.q);
            let xn0 = file.contains("xN0");
            assert_eq!(c.constraints.terminal == TerminalConstraint::Origin, xn0);
            assert!((c.domain.max[4] - std::f64::consts::PI).abs() < 1e-15);
            if s.nu() == 5 {
                assert!(s.b.column(0).norm() == 0.0 && s.b.column(4).norm() == 0.0);
                assert_eq!(c.constraints.u_max[4], 633.0);
            }
        }
        // The double integrators use the DARE terminal cost.
        let p = load(&dir.join("double_integrator_n5.toml")).unwrap();
        let c = cftoc(&p);
        let res = linalg::dare_residual(
            &c.modes[0].system.a,
            &c.modes[0].system.b,
            &c.cost.q,
            &c.cost.r,
            &c.cost.p,
        )
        .unwrap();
        assert!(res.norm() < 1e-9);
    }
}
