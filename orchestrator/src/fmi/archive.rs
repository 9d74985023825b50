//! Unpacking a `.fmu` (a zip archive) into a private temporary folder.
//!
//! The archive is untrusted input: entry names that would land outside the folder (`../x`,
//! `/etc/x`, `C:\x`), symbolic links and archives that inflate beyond a size cap are refused
//! before anything is written, so a hostile FMU cannot overwrite files or fill the disk.

use std::fs;
use std::io::{self, Read};
use std::path::{Component, Path, PathBuf};

use thiserror::Error;

/// Upper bound on the total uncompressed size written to disk (the plant FMU is a few MB; a
/// Python-based FMU with its sources well under 100 MB).
pub const DEFAULT_MAX_EXTRACTED_BYTES: u64 = 2 * 1024 * 1024 * 1024;

#[derive(Debug, Error)]
pub enum ArchiveError {
    #[error("cannot read FMU file {path}: {source}")]
    Open { path: PathBuf, source: io::Error },
    #[error("{path} is not an FMU: not a valid zip archive ({source})")]
    NotAZip {
        path: PathBuf,
        source: zip::result::ZipError,
    },
    #[error("cannot read entry #{index} of {path}: {source}")]
    Entry {
        path: PathBuf,
        index: usize,
        source: zip::result::ZipError,
    },
    #[error(
        "zip entry {name:?} escapes the extraction folder (absolute path or `..`); refusing to extract"
    )]
    EscapingEntry { name: String },
    #[error("zip entry {name:?} is a symbolic link; FMUs must not contain links")]
    SymlinkEntry { name: String },
    #[error(
        "FMU would extract to more than {limit} bytes (entry {name:?} declares or inflates to more); refusing"
    )]
    TooLarge { name: String, limit: u64 },
    #[error("{path} is not an FMU: the archive has no modelDescription.xml at its root")]
    MissingModelDescription { path: PathBuf },
    #[error("cannot create temporary folder for the FMU: {0}")]
    TempDir(io::Error),
    #[error("cannot write extracted file {path}: {source}")]
    Write { path: PathBuf, source: io::Error },
}

/// An FMU unpacked into a temporary folder; the folder is deleted when this is dropped.
#[derive(Debug)]
pub struct ExtractedFmu {
    dir: tempfile::TempDir,
}

impl ExtractedFmu {
    /// Root of the unpacked archive (holds `modelDescription.xml`, `binaries/`, `resources/`).
    pub fn root(&self) -> &Path {
        self.dir.path()
    }

    pub fn model_description_path(&self) -> PathBuf {
        self.root().join("modelDescription.xml")
    }

    /// `resources/` folder (it may not exist; the FMU is still given its URI, as fmpy does).
    pub fn resources_dir(&self) -> PathBuf {
        self.root().join("resources")
    }
}

/// Unpack `path` with the default size cap.
pub fn extract(path: &Path) -> Result<ExtractedFmu, ArchiveError> {
    extract_with_limit(path, DEFAULT_MAX_EXTRACTED_BYTES)
}

/// Unpack `path`, refusing to write more than `max_bytes` in total.
pub fn extract_with_limit(path: &Path, max_bytes: u64) -> Result<ExtractedFmu, ArchiveError> {
    let file = fs::File::open(path).map_err(|source| ArchiveError::Open {
        path: path.to_owned(),
        source,
    })?;
    let mut zip =
        zip::ZipArchive::new(io::BufReader::new(file)).map_err(|source| ArchiveError::NotAZip {
            path: path.to_owned(),
            source,
        })?;

    // Check every name, link and declared size before writing anything.
    let mut declared_total: u64 = 0;
    let mut has_model_description = false;
    let mut entries = Vec::with_capacity(zip.len());
    for index in 0..zip.len() {
        let entry = zip
            .by_index_raw(index)
            .map_err(|source| ArchiveError::Entry {
                path: path.to_owned(),
                index,
                source,
            })?;
        let name = String::from_utf8_lossy(entry.name_raw()).into_owned();
        let relative = safe_relative_path(&name)?;
        if entry.is_symlink() {
            return Err(ArchiveError::SymlinkEntry { name });
        }
        declared_total = declared_total.saturating_add(entry.size());
        if declared_total > max_bytes {
            return Err(ArchiveError::TooLarge {
                name,
                limit: max_bytes,
            });
        }
        if relative == Path::new("modelDescription.xml") {
            has_model_description = true;
        }
        entries.push((relative, entry.is_dir()));
    }
    if !has_model_description {
        return Err(ArchiveError::MissingModelDescription {
            path: path.to_owned(),
        });
    }

    let dir = tempfile::Builder::new()
        .prefix("hess-fmu-")
        .tempdir()
        .map_err(ArchiveError::TempDir)?;
    let mut written: u64 = 0;
    for (index, (relative, is_dir)) in entries.into_iter().enumerate() {
        let target = dir.path().join(&relative);
        let write_err = |source| ArchiveError::Write {
            path: target.clone(),
            source,
        };
        if is_dir {
            fs::create_dir_all(&target).map_err(write_err)?;
            continue;
        }
        if let Some(parent) = target.parent() {
            fs::create_dir_all(parent).map_err(write_err)?;
        }
        let entry = zip.by_index(index).map_err(|source| ArchiveError::Entry {
            path: path.to_owned(),
            index,
            source,
        })?;
        // The declared size can lie: cap what is actually inflated too (one byte more than the
        // remaining budget tells "too large" apart from "exactly at the limit").
        let budget = max_bytes - written;
        let mut limited = entry.take(budget + 1);
        let mut out = fs::File::create(&target).map_err(write_err)?;
        let copied = io::copy(&mut limited, &mut out).map_err(write_err)?;
        if copied > budget {
            return Err(ArchiveError::TooLarge {
                name: relative.display().to_string(),
                limit: max_bytes,
            });
        }
        written += copied;
    }
    Ok(ExtractedFmu { dir })
}

/// The entry name as a relative path made only of normal components, or an error.
fn safe_relative_path(name: &str) -> Result<PathBuf, ArchiveError> {
    let escaping = || ArchiveError::EscapingEntry {
        name: name.to_owned(),
    };
    // Windows separators and drive letters are not special on Linux, but an archive written
    // with them is hostile or broken either way.
    if name.contains('\0') || name.contains('\\') || name.as_bytes().get(1) == Some(&b':') {
        return Err(escaping());
    }
    let mut relative = PathBuf::new();
    for component in Path::new(name).components() {
        match component {
            Component::Normal(part) => relative.push(part),
            Component::CurDir => {}
            Component::ParentDir | Component::RootDir | Component::Prefix(_) => {
                return Err(escaping());
            }
        }
    }
    if relative.as_os_str().is_empty() {
        return Err(escaping());
    }
    Ok(relative)
}

/// Read `path` fully into a string (used for `modelDescription.xml`).
pub(crate) fn read_to_string(path: &Path) -> io::Result<String> {
    let mut text = String::new();
    fs::File::open(path)?.read_to_string(&mut text)?;
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_names_are_accepted_and_escapes_refused() {
        assert_eq!(
            safe_relative_path("binaries/linux64/a.so").unwrap(),
            PathBuf::from("binaries/linux64/a.so")
        );
        assert_eq!(safe_relative_path("./x").unwrap(), PathBuf::from("x"));
        for bad in [
            "../x",
            "a/../../x",
            "/etc/passwd",
            "C:\\x",
            "a\\..\\x",
            "",
            "a/..",
        ] {
            assert!(safe_relative_path(bad).is_err(), "{bad:?} accepted");
        }
    }
}
