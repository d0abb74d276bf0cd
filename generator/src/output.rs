//! Names that become file names, and files written so that a failure never loses one.
//!
//! Every command that turns a name into a file name (`synth` writing `DIR/<name>.json`,
//! `simulate`, `emit-c --name`, `generate`, `tessera model quadrotor --name`, the build-script
//! [`Builder`](crate::emit::rust::Builder)) checks it with [`check_name`]: letters, digits, `_`,
//! `-` and `.`, starting with a letter, a digit or `_`, at most [`MAX_NAME_LEN`] characters. A
//! name that passes cannot name a path outside its directory (`/`, `..`), a hidden file or a
//! control character.
//!
//! Every file a command writes goes through [`Staged`] (or [`write_file`], one staged file):
//! the bytes go to a temporary file in the target's directory
//! (`.<stem>.tessera-tmp-<pid>-<n>.<ext>`), which is flushed to disk (`fsync`) before it is
//! renamed over the target, and the directory is synced after the rename (a replaced file keeps
//! its permissions; a symbolic link at the target is replaced, not written through). A write
//! that fails (disk full, file size limit, permissions, a directory in the way) leaves the
//! previous file as it was and removes the temporary file. A multi-file output (`.h` + `.c`, an
//! artifact and its sources) writes every temporary file before the first rename and checks
//! that no target is a directory, so a failed write leaves all the old files; only a crash
//! between two renames (microseconds) can leave some new and some old. Concurrent writers of
//! the same file each rename a complete file: the last one wins.

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Longest name accepted by [`check_name`], in characters (every accepted character is one
/// byte): far below every file system's 255-byte limit, with room for a suffix (`_metrics.json`,
/// a hash) and an extension.
pub const MAX_NAME_LEN: usize = 64;

/// A name that cannot be used as a file name, with the field it came from.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{field} = {}", self.detail())]
pub struct NameError {
    /// Where the name came from (`name`, `--name`, `-o`).
    pub field: String,
    pub name: String,
    /// What is wrong with it.
    pub problem: String,
    /// The name with every other character replaced by `_`, trimmed to the length.
    pub suggestion: String,
}

impl NameError {
    /// The message without the field: the name, what is wrong, the rule and the fix.
    pub fn detail(&self) -> String {
        format!(
            "{:?}: {}; it names output files, so use {}; fix: use a name such as {:?}",
            self.name,
            self.problem,
            name_rule(),
            self.suggestion
        )
    }
}

/// The rule of [`check_name`] in words.
pub fn name_rule() -> String {
    format!(
        "letters, digits, `_`, `-` and `.`, starting with a letter, a digit or `_`, at most {MAX_NAME_LEN} characters"
    )
}

/// Checks a name that becomes (part of) a file name: ASCII letters, digits, `_`, `-`, `.`;
/// not empty, not starting with `.` or `-` (no `.`, `..`, hidden files, or names read as
/// options), at most [`MAX_NAME_LEN`] characters. `field` names where it came from in the error.
pub fn check_name(field: &str, name: &str) -> Result<(), NameError> {
    let fail = |problem: String| {
        Err(NameError {
            field: field.into(),
            name: name.into(),
            problem,
            suggestion: suggest_name(name),
        })
    };
    if name.is_empty() {
        return fail("the name is empty".into());
    }
    let len = name.chars().count();
    if len > MAX_NAME_LEN {
        return fail(format!("{len} characters, more than {MAX_NAME_LEN}"));
    }
    if let Some(c) = name.chars().find(|c| !allowed(*c)) {
        let what = match c {
            '/' | '\\' => "a path separator".to_string(),
            c if c.is_control() => format!("the control character {:?}", c),
            c => format!("{c:?}"),
        };
        return fail(format!("it contains {what}"));
    }
    if name.starts_with(['.', '-']) {
        return fail(format!("it starts with `{}`", &name[..1]));
    }
    Ok(())
}

fn allowed(c: char) -> bool {
    c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.')
}

/// `name` made acceptable to [`check_name`]: every other character `_`, leading `.`/`-` turned
/// into `_`, cut to [`MAX_NAME_LEN`]; `controller` for an empty name.
pub fn suggest_name(name: &str) -> String {
    let mut s: String = name
        .chars()
        .map(|c| if allowed(c) { c } else { '_' })
        .take(MAX_NAME_LEN)
        .collect();
    if s.starts_with(['.', '-']) {
        s.replace_range(..1, "_");
    }
    if s.is_empty() {
        s = "controller".into();
    }
    s
}

/// A file that could not be written, and why.
#[derive(Debug, thiserror::Error)]
#[error("cannot write `{}`: {source}", path.display())]
pub struct WriteError {
    pub path: PathBuf,
    pub source: std::io::Error,
}

/// What a written file replaced.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Replaced {
    /// There was no file.
    Nothing,
    /// A file with the same bytes.
    Same,
    /// A file with other bytes.
    Different,
}

/// One file written by [`Staged::commit`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Written {
    pub path: PathBuf,
    pub replaced: Replaced,
}

/// Files written to temporary files first and renamed into place together by
/// [`Staged::commit`]; dropped without a commit, it removes its temporary files and leaves the
/// targets as they were.
#[derive(Default)]
pub struct Staged {
    files: Vec<StagedFile>,
}

struct StagedFile {
    temp: PathBuf,
    target: PathBuf,
    replaced: Replaced,
}

/// Distinguishes the temporary files of one process (threads included).
static COUNTER: AtomicU64 = AtomicU64::new(0);

/// A temporary path beside `target`, keeping its extension (the plot backends choose the
/// format by it): `DIR/.<stem>.tessera-tmp-<pid>-<n>.<ext>`.
fn temp_path(target: &Path) -> PathBuf {
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let stem = target
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let ext = target
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    target.with_file_name(format!(
        ".{stem}.tessera-tmp-{}-{n}{ext}",
        std::process::id()
    ))
}

/// Compares the file at `path` with `contents` without reading more than needed.
fn compare_existing(path: &Path, contents: Option<&[u8]>) -> Replaced {
    let Ok(meta) = std::fs::metadata(path) else {
        return Replaced::Nothing;
    };
    match contents {
        Some(c) if meta.len() == c.len() as u64 => match std::fs::read(path) {
            Ok(old) if old == c => Replaced::Same,
            _ => Replaced::Different,
        },
        _ => Replaced::Different,
    }
}

impl Staged {
    pub fn new() -> Self {
        Self::default()
    }

    /// Writes `contents` to a temporary file beside `path` and syncs it; `path` itself is
    /// untouched until [`Staged::commit`].
    pub fn add(&mut self, path: &Path, contents: impl AsRef<[u8]>) -> Result<(), WriteError> {
        let contents = contents.as_ref();
        self.add_with(path, Some(contents), |temp| {
            let mut f = std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(temp)?;
            f.write_all(contents)?;
            f.flush()
        })
    }

    /// Like [`Staged::add`] for a writer that takes a path (the plot backends): `write` writes
    /// the temporary path it is given, which keeps `path`'s extension.
    pub fn add_file(
        &mut self,
        path: &Path,
        write: impl FnOnce(&Path) -> Result<(), String>,
    ) -> Result<(), WriteError> {
        self.add_with(path, None, |temp| {
            write(temp).map_err(std::io::Error::other)
        })
    }

    fn add_with(
        &mut self,
        path: &Path,
        contents: Option<&[u8]>,
        write: impl FnOnce(&Path) -> std::io::Result<()>,
    ) -> Result<(), WriteError> {
        let fail = |source| WriteError {
            path: path.to_path_buf(),
            source,
        };
        if path.file_name().is_none() {
            return Err(fail(std::io::Error::other("the path names no file")));
        }
        let temp = temp_path(path);
        let result = write(&temp).and_then(|()| {
            // A replaced file keeps its permissions.
            if let Ok(meta) = std::fs::metadata(path) {
                std::fs::set_permissions(&temp, meta.permissions())?;
            }
            std::fs::File::open(&temp)?.sync_all()
        });
        if let Err(e) = result {
            let _ = std::fs::remove_file(&temp);
            return Err(fail(e));
        }
        self.files.push(StagedFile {
            temp,
            target: path.to_path_buf(),
            replaced: compare_existing(path, contents),
        });
        Ok(())
    }

    /// Adds the files of `other` (staged elsewhere, e.g. on another thread) to this set.
    pub fn append(&mut self, mut other: Staged) {
        self.files.append(&mut other.files);
    }

    /// Renames every staged file into place, in the order added, after checking that no target
    /// is a directory; then syncs the directories. On an error before the first rename no
    /// target has changed.
    pub fn commit(mut self) -> Result<Vec<Written>, WriteError> {
        for f in &self.files {
            if f.target.is_dir() {
                return Err(WriteError {
                    path: f.target.clone(),
                    source: std::io::Error::other("a directory is in the way; remove or rename it"),
                });
            }
        }
        let files = std::mem::take(&mut self.files);
        let mut written = Vec::with_capacity(files.len());
        let mut dirs: Vec<PathBuf> = Vec::new();
        let mut files = files.into_iter();
        while let Some(f) = files.next() {
            if let Err(source) = std::fs::rename(&f.temp, &f.target) {
                let _ = std::fs::remove_file(&f.temp);
                for rest in files {
                    let _ = std::fs::remove_file(&rest.temp);
                }
                return Err(WriteError {
                    path: f.target,
                    source,
                });
            }
            let dir = f
                .target
                .parent()
                .filter(|d| !d.as_os_str().is_empty())
                .unwrap_or(Path::new("."))
                .to_path_buf();
            if !dirs.contains(&dir) {
                dirs.push(dir);
            }
            written.push(Written {
                path: f.target,
                replaced: f.replaced,
            });
        }
        for dir in dirs {
            // Makes the renames durable; not every platform can open a directory, and the
            // files themselves are already on disk, so a failure here is not an error.
            if let Ok(d) = std::fs::File::open(&dir) {
                let _ = d.sync_all();
            }
        }
        Ok(written)
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        for f in &self.files {
            let _ = std::fs::remove_file(&f.temp);
        }
    }
}

/// Writes one file through a temporary file and a rename (see the module documentation).
pub fn write_file(path: &Path, contents: impl AsRef<[u8]>) -> Result<Written, WriteError> {
    let mut staged = Staged::new();
    staged.add(path, contents)?;
    let mut written = staged.commit()?;
    Ok(written.remove(0))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp_dir(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("tessera-output-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn listing(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    #[test]
    fn names_that_escape_or_hide_are_refused_with_the_field_and_the_rule() {
        for ok in [
            "di10",
            "quadrotor_m1_paper_ts05_gust",
            "a.b-c_1",
            "X",
            "1st",
        ] {
            assert_eq!(check_name("name", ok), Ok(()), "{ok}");
        }
        let long = "a".repeat(MAX_NAME_LEN + 1);
        for (bad, says) in [
            ("/abs/evil", "path separator"),
            ("../../escaped", "path separator"),
            (".", "starts with `.`"),
            ("..", "starts with `.`"),
            (".hidden", "starts with `.`"),
            ("-o", "starts with `-`"),
            ("a\nb", "control character"),
            ("", "empty"),
            ("a b", "' '"),
            ("ü", "'ü'"),
            ("a\\b", "path separator"),
            (long.as_str(), "65 characters"),
        ] {
            let e = check_name("name", bad).unwrap_err();
            let text = e.to_string();
            assert!(text.starts_with("name = "), "{text}");
            assert!(text.contains(says), "{bad:?}: {text}");
            assert!(text.contains("at most 64 characters"), "{text}");
            assert!(text.contains("fix: use a name such as"), "{text}");
            assert_eq!(check_name("name", &e.suggestion), Ok(()), "{text}");
        }
        assert_eq!(check_name("name", &"a".repeat(MAX_NAME_LEN)), Ok(()));
        assert_eq!(suggest_name("../../escaped"), "_._.._escaped");
    }

    #[test]
    fn a_staged_write_renames_complete_files_and_reports_what_it_replaced() {
        let dir = temp_dir("staged");
        let (h, c) = (dir.join("x.h"), dir.join("x.c"));
        let mut s = Staged::new();
        s.add(&h, "header").unwrap();
        s.add(&c, "source").unwrap();
        assert!(!h.exists() && !c.exists(), "nothing in place before commit");
        let w = s.commit().unwrap();
        assert_eq!(w[0].replaced, Replaced::Nothing);
        assert_eq!(std::fs::read_to_string(&h).unwrap(), "header");
        assert_eq!(write_file(&h, "header").unwrap().replaced, Replaced::Same);
        assert_eq!(
            write_file(&h, "other").unwrap().replaced,
            Replaced::Different
        );
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt as _;
            std::fs::set_permissions(&h, std::fs::Permissions::from_mode(0o600)).unwrap();
            write_file(&h, "again").unwrap();
            let mode = std::fs::metadata(&h).unwrap().permissions().mode() & 0o777;
            assert_eq!(mode, 0o600, "a replaced file keeps its permissions");
        }
        assert_eq!(listing(&dir), ["x.c", "x.h"], "no temporary file left");
    }

    #[test]
    fn a_failed_staged_write_leaves_every_old_file_and_no_temporary_file() {
        let dir = temp_dir("failed");
        let (h, c) = (dir.join("x.h"), dir.join("x.c"));
        std::fs::write(&h, "old header").unwrap();
        std::fs::create_dir(&c).unwrap();
        let mut s = Staged::new();
        s.add(&h, "new header").unwrap();
        s.add(&c, "new source").unwrap();
        let e = s.commit().unwrap_err();
        assert_eq!(e.path, c);
        assert!(e.to_string().contains("directory is in the way"), "{e}");
        assert_eq!(std::fs::read_to_string(&h).unwrap(), "old header");
        assert_eq!(listing(&dir), ["x.c", "x.h"]);

        // A writer that fails, and a staged set dropped without a commit.
        let mut s = Staged::new();
        s.add(&h, "new header").unwrap();
        let e = s
            .add_file(&dir.join("x.png"), |_| Err("no space left".into()))
            .unwrap_err();
        assert!(e.to_string().contains("no space left"), "{e}");
        drop(s);
        assert_eq!(std::fs::read_to_string(&h).unwrap(), "old header");
        assert_eq!(listing(&dir), ["x.c", "x.h"]);
        // A missing directory: the error names the target.
        let e = write_file(&dir.join("missing/x.json"), "{}").unwrap_err();
        assert!(e.to_string().contains("missing/x.json"), "{e}");
    }

    #[test]
    fn temporary_files_keep_the_extension_and_are_hidden() {
        let t = temp_path(Path::new("out/fig6.png"));
        let name = t.file_name().unwrap().to_string_lossy().into_owned();
        assert!(name.starts_with(".fig6.tessera-tmp-"), "{name}");
        assert_eq!(t.extension().unwrap(), "png");
        assert_eq!(t.parent().unwrap(), Path::new("out"));
    }
}
