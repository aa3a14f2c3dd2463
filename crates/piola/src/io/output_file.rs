//! Output files that a killed or failing run never leaves half written:
//! whole files replaced through a temporary file and a rename, and
//! append-only files that a failed append cuts back to where it began.

use std::fs::{self, File, OpenOptions};
use std::io::{self, BufWriter, Seek, SeekFrom, Write};
use std::path::Path;

/// Writes `path` through `path.partial` and a rename, so a reader (or a
/// run killed while writing) sees the old file or the new one, never a
/// part. With `sync` the data reach the disk before the rename (a power
/// loss keeps one of the two as well).
pub fn write_atomically(
    path: &Path,
    sync: bool,
    write: impl FnOnce(&mut BufWriter<File>) -> io::Result<()>,
) -> io::Result<()> {
    let mut partial = path.as_os_str().to_owned();
    partial.push(".partial");
    let written = (|| {
        let mut w = BufWriter::new(File::create(&partial)?);
        write(&mut w)?;
        let file = w.into_inner().map_err(|e| e.into_error())?;
        if sync {
            file.sync_all()?;
        }
        fs::rename(&partial, path)
    })();
    if written.is_err() {
        let _ = fs::remove_file(&partial);
    }
    written
}

/// A file written by whole appends: each [`AppendFile::append`] lands
/// entirely or, after [`AppendFile::cut`], not at all.
pub struct AppendFile {
    file: File,
    len: u64,
}

impl AppendFile {
    /// A new file at `path` (replacing any old one) holding `head`.
    pub fn create(path: &Path, head: &[u8]) -> io::Result<Self> {
        let mut appended = Self {
            file: File::create(path)?,
            len: 0,
        };
        appended.append(head)?;
        Ok(appended)
    }

    /// The existing file at `path`, cut to its first `len` bytes.
    pub fn reopen(path: &Path, len: u64) -> io::Result<Self> {
        let mut appended = Self {
            file: OpenOptions::new().write(true).open(path)?,
            len,
        };
        appended.cut(len)?;
        Ok(appended)
    }

    /// Bytes in the file.
    pub fn len(&self) -> u64 {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Appends `bytes`; on failure the file ends where it did before.
    pub fn append(&mut self, bytes: &[u8]) -> io::Result<()> {
        let written = self.file.write_all(bytes);
        match written {
            Ok(()) => {
                self.len += bytes.len() as u64;
                Ok(())
            }
            Err(e) => {
                self.cut(self.len)?;
                Err(e)
            }
        }
    }

    /// Drops everything after the first `len` bytes.
    pub fn cut(&mut self, len: u64) -> io::Result<()> {
        self.file.set_len(len)?;
        self.file.seek(SeekFrom::Start(len))?;
        self.len = len;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> std::path::PathBuf {
        let dir =
            std::env::temp_dir().join(format!("piola-output-file-{name}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn an_atomic_write_that_fails_keeps_the_old_file_and_no_partial() {
        let dir = scratch("atomic");
        let path = dir.join("a.txt");
        write_atomically(&path, true, |w| w.write_all(b"old")).unwrap();
        let failed = write_atomically(&path, false, |w| {
            w.write_all(b"new, half")?;
            Err(io::Error::other("disk full"))
        });
        assert!(failed.is_err());
        assert_eq!(fs::read(&path).unwrap(), b"old");
        assert_eq!(fs::read_dir(&dir).unwrap().count(), 1, "no .partial left");
        write_atomically(&path, false, |w| w.write_all(b"new")).unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"new");
    }

    #[test]
    fn a_cut_append_file_continues_where_it_was_cut() {
        let dir = scratch("append");
        let path = dir.join("log.csv");
        let mut log = AppendFile::create(&path, b"head\n").unwrap();
        log.append(b"row 1\n").unwrap();
        let mark = log.len();
        log.append(b"row 2 of a frame that failed\n").unwrap();
        log.cut(mark).unwrap();
        log.append(b"row 2\n").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"head\nrow 1\nrow 2\n");
        let mut reopened = AppendFile::reopen(&path, 5).unwrap();
        reopened.append(b"row 1'\n").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"head\nrow 1'\n");
    }
}
