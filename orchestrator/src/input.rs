//! Input files read under a size bound: a file (or a device such as `/dev/zero`) is never read
//! past its bound, so no input can make ARSOn allocate without limit.

use std::io::Read as _;
use std::path::Path;

/// Largest configuration file (`arson run --config`), in bytes: 1 MiB.
pub const MAX_CONFIG_BYTES: u64 = 1 << 20;
/// Largest sweep file, in bytes: 1 MiB.
pub const MAX_SWEEP_BYTES: u64 = 1 << 20;
/// Largest trace file (`plot-run`, `replay`), in bytes: 1 GiB.
pub const MAX_TRACE_BYTES: u64 = 1 << 30;
/// Largest area file (`arson coverage --area-file`), in bytes: 64 MiB.
pub const MAX_AREA_BYTES: u64 = 64 << 20;

/// Why an input file could not be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ReadError {
    /// Opening or reading failed.
    #[error("{0}")]
    Io(String),
    /// The file holds more than its bound.
    #[error("it holds more than {}, the most a {what} may hold", size_text(*limit))]
    TooLarge {
        /// What kind of file (`config file`, `sweep file`, `trace`).
        what: &'static str,
        /// The bound in bytes.
        limit: u64,
    },
    /// The file is not UTF-8 text.
    #[error("it is not UTF-8 text ({0})")]
    NotText(String),
}

/// A size in bytes as people write it (`1 MiB`, `1 GiB`, `512 bytes`).
pub fn size_text(bytes: u64) -> String {
    const UNITS: [(&str, u64); 3] = [("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)];
    for (unit, size) in UNITS {
        if bytes >= size && bytes.is_multiple_of(size) {
            return format!("{} {unit}", bytes / size);
        }
    }
    format!("{bytes} bytes")
}

/// `path` opened, with its length if it is a regular file. A regular file says its length: one
/// too long is refused unread, one short enough is read into a buffer of its size. A device or
/// a pipe is read up to the bound.
fn open_within(
    path: &Path,
    limit: u64,
    what: &'static str,
) -> Result<(std::fs::File, Option<u64>), ReadError> {
    let file = std::fs::File::open(path).map_err(|e| ReadError::Io(e.to_string()))?;
    let known = file
        .metadata()
        .ok()
        .filter(std::fs::Metadata::is_file)
        .map(|m| m.len());
    if known.is_some_and(|len| len > limit) {
        return Err(ReadError::TooLarge { what, limit });
    }
    Ok((file, known))
}

/// A file read as a stream under its bound: reading past `limit` bytes fails with the text of
/// [`ReadError::TooLarge`] (so a stream's memory is that of what its reader keeps, never the
/// file's).
#[derive(Debug)]
pub struct Bounded {
    inner: std::io::Take<std::fs::File>,
    what: &'static str,
    limit: u64,
}

impl std::io::Read for Bounded {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        if self.inner.limit() == 0 {
            return Err(std::io::Error::other(
                ReadError::TooLarge {
                    what: self.what,
                    limit: self.limit,
                }
                .to_string(),
            ));
        }
        Ok(n)
    }
}

/// Opens `path` to be read as a stream of at most `limit` bytes: a regular file that says it
/// is longer is refused unopened, anything else fails once it gives more (see [`Bounded`]).
pub fn open_bounded(
    path: &Path,
    limit: u64,
    what: &'static str,
) -> Result<std::io::BufReader<Bounded>, ReadError> {
    let (file, _) = open_within(path, limit, what)?;
    Ok(std::io::BufReader::with_capacity(
        1 << 16,
        Bounded {
            inner: file.take(limit.saturating_add(1)),
            what,
            limit,
        },
    ))
}

/// Reads the text of `path`, refusing it once it holds more than `limit` bytes (never reading
/// more than `limit + 1`). `what` names the kind of file in the refusal.
pub fn read_text(path: &Path, limit: u64, what: &'static str) -> Result<String, ReadError> {
    let (file, known) = open_within(path, limit, what)?;
    let mut bytes = Vec::with_capacity(known.map_or(0, |len| len as usize + 1));
    file.take(limit.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(|e| ReadError::Io(e.to_string()))?;
    if bytes.len() as u64 > limit {
        return Err(ReadError::TooLarge { what, limit });
    }
    String::from_utf8(bytes).map_err(|e| ReadError::NotText(e.utf8_error().to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_at_its_bound_is_read_and_one_byte_more_is_refused() {
        let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
        let path = dir.path().join("f.toml");
        std::fs::write(&path, "a".repeat(16)).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(
            read_text(&path, 16, "config file").as_deref(),
            Ok(&*"a".repeat(16))
        );
        assert_eq!(
            read_text(&path, 15, "config file"),
            Err(ReadError::TooLarge {
                what: "config file",
                limit: 15
            })
        );
    }

    #[test]
    fn an_endless_device_is_refused_after_its_bound() {
        let e = read_text(Path::new("/dev/zero"), MAX_CONFIG_BYTES, "config file");
        assert_eq!(
            e.map_err(|e| e.to_string()),
            Err("it holds more than 1 MiB, the most a config file may hold".to_string())
        );
    }

    #[test]
    fn bytes_that_are_not_text_are_refused() {
        let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
        let path = dir.path().join("f.toml");
        std::fs::write(&path, [0xff, 0xfe]).unwrap_or_else(|e| panic!("{e}"));
        assert!(matches!(
            read_text(&path, 16, "config file"),
            Err(ReadError::NotText(_))
        ));
    }

    #[test]
    fn sizes_read_as_people_write_them() {
        assert_eq!(size_text(1 << 20), "1 MiB");
        assert_eq!(size_text(1 << 30), "1 GiB");
        assert_eq!(size_text(1000), "1000 bytes");
    }
}
