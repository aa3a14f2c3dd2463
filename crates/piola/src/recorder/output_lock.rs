//! `DIR/.piola.lock`: an exclusive advisory lock (`flock` on Unix,
//! `LockFileEx` on Windows) that a recording holds on its output directory
//! for as long as it lives, so two runs never write into one directory.
//! The operating system releases it when the process ends, however it
//! ends; the file itself stays (deleting it could let two runs lock two
//! different files of the same name).

use std::fs::{self, File, OpenOptions, TryLockError};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::Path;

pub const FILE_NAME: &str = ".piola.lock";

/// The held lock; dropping it releases the directory.
pub struct OutputLock {
    _file: File,
}

impl OutputLock {
    /// Locks `dir` (created if missing), or fails at once, naming the
    /// process that holds it.
    pub fn acquire(dir: &Path) -> Result<Self, String> {
        let path = dir.join(FILE_NAME);
        let fail = |e: std::io::Error| format!("{}: {e}", path.display());
        fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(fail)?;
        match file.try_lock() {
            Ok(()) => {
                file.set_len(0).map_err(fail)?;
                file.seek(SeekFrom::Start(0)).map_err(fail)?;
                writeln!(file, "{}", std::process::id()).map_err(fail)?;
                Ok(Self { _file: file })
            }
            Err(TryLockError::WouldBlock) => {
                let mut holder = String::new();
                let _ = file.read_to_string(&mut holder);
                let holder = match holder.trim() {
                    "" => "another process".to_string(),
                    pid => format!("process {pid}"),
                };
                Err(format!(
                    "{}: another run is writing here ({holder}); wait for it to end or choose another output directory",
                    dir.display()
                ))
            }
            Err(TryLockError::Error(e)) => Err(fail(e)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_locked_directory_refuses_a_second_lock_until_the_first_is_dropped() {
        let dir = std::env::temp_dir().join(format!("piola-lock-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        let first = OutputLock::acquire(&dir).unwrap();
        // A second open file description conflicts even within one process.
        let message = OutputLock::acquire(&dir).err().unwrap();
        assert!(
            message.contains(&format!(
                "another run is writing here (process {})",
                std::process::id()
            )),
            "{message}"
        );
        drop(first);
        OutputLock::acquire(&dir).unwrap();
        fs::remove_dir_all(&dir).unwrap();
    }
}
