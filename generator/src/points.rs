//! The states file of `tessera eval --points`: one state per row, `ntheta` numbers each.
//!
//! - A UTF-8 byte-order mark at the start is skipped.
//! - The separator is the first row's: `,` if it has one (outside quotes), else `;`, else
//!   white space (spaces and tabs, any number); every row must use it. Spaces around a `,` or
//!   `;` separated entry are ignored.
//! - An entry may be quoted (`"1.5"`, with `""` for a quote inside); the text between the
//!   quotes must be a number.
//! - The first row is a header when every one of its entries is not a number, or when the
//!   caller says so ([`Header::Present`], `--header`). A first row that mixes numbers and other
//!   text is an error, not a header.
//! - Blank rows at the end are ignored; a blank row before the last state is an error (it would
//!   misalign the output with the input).
//! - Every other row is a state: exactly one per row, in order, so the output has one row per
//!   input row. Any entry that is not a number is an error naming its row and column.

/// Whether the first row is a header.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Header {
    /// A header if no entry of the first row is a number.
    Auto,
    /// The first row is a header (`--header`).
    Present,
}

/// The separator of a points file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Separator {
    Comma,
    Semicolon,
    Whitespace,
}

impl Separator {
    fn describe(self) -> &'static str {
        match self {
            Separator::Comma => "`,`",
            Separator::Semicolon => "`;`",
            Separator::Whitespace => "white space",
        }
    }
}

/// A parsed points file.
#[derive(Clone, Debug, PartialEq)]
pub struct Points {
    /// The header's entries, when the first row is a header.
    pub header: Option<Vec<String>>,
    /// The states, in file order.
    pub states: Vec<Vec<f64>>,
    pub separator: Separator,
}

/// A row that cannot be read: its 1-based line number, the column when one entry is at
/// fault, and what is wrong with the fix.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("row {row}{}: {message}", column.map(|c| format!(", column {c}")).unwrap_or_default())]
pub struct PointsError {
    pub row: usize,
    pub column: Option<usize>,
    pub message: String,
}

/// Splits a row at `sep` outside double quotes and unquotes each entry (trimmed). Errors name
/// the 1-based column.
pub(crate) fn split_row(line: &str, sep: Separator) -> Result<Vec<String>, (usize, String)> {
    let mut fields = Vec::new();
    let mut field = String::new();
    let mut quoted = false;
    let mut in_quotes = false;
    let mut after_quote = false;
    let mut started = false;
    let mut chars = line.chars().peekable();
    let is_sep = |c: char| match sep {
        Separator::Comma => c == ',',
        Separator::Semicolon => c == ';',
        Separator::Whitespace => c == ' ' || c == '\t',
    };
    let push = |field: &mut String, quoted: bool, fields: &mut Vec<String>| {
        let f = if quoted {
            std::mem::take(field)
        } else {
            std::mem::take(field).trim().to_string()
        };
        fields.push(f);
    };
    while let Some(c) = chars.next() {
        let column = fields.len() + 1;
        if in_quotes {
            if c == '"' {
                if chars.peek() == Some(&'"') {
                    chars.next();
                    field.push('"');
                } else {
                    in_quotes = false;
                    after_quote = true;
                }
            } else {
                field.push(c);
            }
            continue;
        }
        if is_sep(c) {
            if sep == Separator::Whitespace && !started {
                continue; // runs of white space are one separator
            }
            push(&mut field, quoted, &mut fields);
            (quoted, after_quote, started) = (false, false, false);
            continue;
        }
        if c == ' ' || c == '\t' {
            if !after_quote {
                field.push(c);
            }
            continue;
        }
        if after_quote {
            return Err((
                column,
                format!("text after a closing quote (`{c}`); fix: put the whole entry in quotes"),
            ));
        }
        if c == '"' {
            if !field.trim().is_empty() {
                return Err((
                    column,
                    "a quote inside an unquoted entry; fix: quote the whole entry".into(),
                ));
            }
            field.clear();
            (quoted, in_quotes, started) = (true, true, true);
            continue;
        }
        field.push(c);
        started = true;
    }
    if in_quotes {
        return Err((
            fields.len() + 1,
            "a quote that is not closed; fix: close it with `\"`".into(),
        ));
    }
    if started || sep != Separator::Whitespace || fields.is_empty() {
        push(&mut field, quoted, &mut fields);
    }
    Ok(fields)
}

/// The separator of the first row: `,` if it has one outside quotes, else `;`, else white
/// space between entries, else `,` (one entry).
pub(crate) fn detect_separator(line: &str) -> Separator {
    let mut in_quotes = false;
    let (mut semicolon, mut space) = (false, false);
    for c in line.trim().chars() {
        match c {
            '"' => in_quotes = !in_quotes,
            ',' if !in_quotes => return Separator::Comma,
            ';' if !in_quotes => semicolon = true,
            ' ' | '\t' if !in_quotes => space = true,
            _ => {}
        }
    }
    if semicolon {
        Separator::Semicolon
    } else if space {
        Separator::Whitespace
    } else {
        Separator::Comma
    }
}

fn number(entry: &str) -> Option<f64> {
    entry.trim().parse::<f64>().ok()
}

/// Reads a points file for an artifact with `names.len()` parameters (the names are for the
/// messages). See the module documentation for the rules.
pub fn parse_points(text: &str, names: &[String], header: Header) -> Result<Points, PointsError> {
    let ntheta = names.len();
    let shown = names.join(", ");
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let lines: Vec<&str> = text.lines().collect();
    let Some(last) = lines.iter().rposition(|l| !l.trim().is_empty()) else {
        return Err(PointsError {
            row: 1,
            column: None,
            message: format!(
                "the file has no rows; fix: write one state per row ({ntheta} numbers: {shown})"
            ),
        });
    };
    let separator = detect_separator(lines[0]);
    let mut out = Points {
        header: None,
        states: Vec::new(),
        separator,
    };
    let layout = format!(
        "each row holds {ntheta} numbers separated by {}: {shown}",
        separator.describe()
    );
    for (i, line) in lines[..=last].iter().enumerate() {
        let row = i + 1;
        let fail = |column: Option<usize>, message: String| PointsError {
            row,
            column,
            message,
        };
        if line.trim().is_empty() {
            return Err(fail(
                None,
                format!(
                    "the row is empty, and a state follows; fix: delete the empty row ({layout})"
                ),
            ));
        }
        let fields = split_row(line, separator).map_err(|(c, m)| fail(Some(c), m))?;
        if i == 0 {
            let numeric: Vec<bool> = fields.iter().map(|f| number(f).is_some()).collect();
            let is_header = match header {
                Header::Present => true,
                Header::Auto if numeric.iter().all(|n| !n) => true,
                Header::Auto if numeric.iter().all(|n| *n) => false,
                Header::Auto => {
                    let c = numeric.iter().position(|n| !n).unwrap_or(0);
                    return Err(fail(
                        Some(c + 1),
                        format!(
                            "`{}` is not a number, but other entries of the first row are: a header has no numbers, a state only numbers; fix: correct the row, or pass --header if it is a header ({layout})",
                            fields[c]
                        ),
                    ));
                }
            };
            if is_header {
                if fields.len() != ntheta {
                    return Err(fail(
                        None,
                        format!(
                            "the header has {} entries, expected {ntheta} ({shown}); fix: one name per parameter, separated by {}",
                            fields.len(),
                            separator.describe()
                        ),
                    ));
                }
                out.header = Some(fields);
                continue;
            }
        }
        let mut state = Vec::with_capacity(ntheta);
        for (c, f) in fields.iter().enumerate() {
            match number(f) {
                Some(x) => state.push(x),
                None => {
                    let hint = if separator == Separator::Semicolon && f.contains(',') {
                        " (a decimal comma is not read; write `1.5`, not `1,5`)"
                    } else if separator != Separator::Comma && f.contains(',') {
                        " (this file is not separated by `,`: its first row sets the separator)"
                    } else {
                        ""
                    };
                    return Err(fail(
                        Some(c + 1),
                        format!("`{f}` is not a number{hint} ({layout})"),
                    ));
                }
            }
        }
        if state.len() != ntheta {
            return Err(fail(
                None,
                format!(
                    "{} entries, expected {ntheta} ({shown}; separated by {})",
                    state.len(),
                    separator.describe()
                ),
            ));
        }
        out.states.push(state);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(n: usize) -> Vec<String> {
        (1..=n).map(|i| format!("x{i}")).collect()
    }

    fn ok(text: &str, n: usize) -> Points {
        parse_points(text, &names(n), Header::Auto).unwrap_or_else(|e| panic!("{text:?}: {e}"))
    }

    fn err(text: &str, n: usize, header: Header) -> String {
        parse_points(text, &names(n), header)
            .map(|p| panic!("{text:?} parsed as {p:?}"))
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn separators_quotes_and_a_byte_order_mark_give_the_same_states() {
        let want = vec![vec![1.5, -2.0], vec![0.0, 3e-3]];
        for text in [
            "1.5,-2\n0,3e-3\n",
            "\u{feff}1.5,-2\n0,3e-3\n",
            "1.5 , -2\r\n0,\t3e-3\r\n",
            "1.5;-2\n0;3e-3",
            "1.5 -2\n  0\t\t3e-3  \n",
            "\"1.5\",\"-2\"\n\"0\", 3e-3\n",
            "\"1.5\";\"-2\"\n0;\"3e-3\"\n",
            "\"1.5\" \"-2\"\n0 3e-3\n\n\n",
            "x1,x2\n1.5,-2\n0,3e-3\n",
            "\u{feff}\"x1\";\"x 2\"\n1.5;-2\n0;3e-3\n",
        ] {
            assert_eq!(ok(text, 2).states, want, "{text:?}");
        }
        assert_eq!(
            ok("\u{feff}x1 x2\n1 2\n", 2).header,
            Some(vec!["x1".to_string(), "x2".to_string()])
        );
        assert_eq!(ok("1;2\n", 2).separator, Separator::Semicolon);
        // One column: every row is a state; `nan` and `inf` are numbers (the evaluator says
        // `nonfinite`).
        assert_eq!(ok("0.5\nnan\n-inf\n", 1).states.len(), 3);
        assert_eq!(ok("\u{feff}1\n2\n3\n", 1).states, [[1.0], [2.0], [3.0]]);
    }

    #[test]
    fn a_header_only_where_every_entry_is_text_or_declared() {
        assert_eq!(ok("t\n1\n", 1).header, Some(vec!["t".into()]));
        assert_eq!(ok("1\n2\n", 1).header, None);
        // A declared header is taken even if it looks like numbers.
        let p = parse_points("1,2\n3,4\n", &names(2), Header::Present).unwrap();
        assert_eq!(p.states, [[3.0, 4.0]]);
        // A first row that mixes numbers and text is neither: an error at its column.
        let e = err("1.5,abc\n1,2\n", 2, Header::Auto);
        assert!(
            e.starts_with("row 1, column 2: `abc` is not a number"),
            "{e}"
        );
        assert!(e.contains("--header"), "{e}");
        // A header of the wrong width.
        let e = err("a,b,c\n1,2\n", 2, Header::Auto);
        assert!(
            e.starts_with("row 1: the header has 3 entries, expected 2"),
            "{e}"
        );
    }

    #[test]
    fn bad_rows_are_errors_that_name_row_and_column() {
        for (text, n, says) in [
            ("1,2\n3,x\n", 2, "row 2, column 2: `x` is not a number"),
            (
                "1;2\n1,5;2\n",
                2,
                "row 2, column 1: `1,5` is not a number (a decimal comma",
            ),
            (
                "1 2\n3,4\n",
                2,
                "row 2, column 1: `3,4` is not a number (this file is not separated by `,`",
            ),
            ("1,2\n\n3,4\n", 2, "row 2: the row is empty"),
            ("1,2\n3\n", 2, "row 2: 1 entries, expected 2"),
            (
                "1,2\n\"3,4\n",
                2,
                "row 2, column 1: a quote that is not closed",
            ),
            (
                "1,2\n\"3\"4,5\n",
                2,
                "row 2, column 1: text after a closing quote",
            ),
            (
                "1,2\n3\"4\",5\n",
                2,
                "row 2, column 1: a quote inside an unquoted entry",
            ),
            (
                "1,2\n\"3,4\",5\n",
                2,
                "row 2, column 1: `3,4` is not a number",
            ),
            ("", 1, "row 1: the file has no rows"),
            ("\u{feff}\n \n", 1, "row 1: the file has no rows"),
            ("1,2\n3,\n", 2, "row 2, column 2: `` is not a number"),
        ] {
            let e = err(text, n, Header::Auto);
            assert!(e.starts_with(says), "{text:?}: {e}");
        }
    }
}
