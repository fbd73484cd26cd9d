//! Writing outputs so that nothing already written is lost: each file goes to a temporary name
//! in its folder and is renamed into place only once complete.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};

/// The temporary name beside `path`.
fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    // Keep the extension last: encoders pick the format from it.
    path.with_file_name(format!(".tmp-{}-{name}", std::process::id()))
}

/// A file being written under its temporary name: `commit` moves it into place; dropped
/// uncommitted (an error on the way), it is removed and what was at `path` stays.
pub struct TempFile {
    path: PathBuf,
    temp: PathBuf,
    committed: bool,
}

impl TempFile {
    pub fn new(path: &Path) -> TempFile {
        TempFile {
            path: path.to_path_buf(),
            temp: temp_path(path),
            committed: false,
        }
    }

    /// Where to write.
    pub fn temp(&self) -> &Path {
        &self.temp
    }

    pub fn commit(mut self) -> Result<()> {
        let moved = std::fs::rename(&self.temp, &self.path);
        self.committed = moved.is_ok();
        moved.with_context(|| format!("cannot move {} into place", self.path.display()))
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_file(&self.temp);
        }
    }
}

/// Writes `path` through `write`, which receives the temporary path to fill.
pub fn write_atomic_with(path: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let file = TempFile::new(path);
    write(file.temp())?;
    file.commit()
}

pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic_with(path, |temp| {
        std::fs::write(temp, bytes).with_context(|| format!("cannot write {}", path.display()))
    })
}

/// Makes `dir` ready for a run's files. A folder that already holds a run (its `marker` file)
/// is refused unless `force`, so that a finished run is never replaced by accident.
pub fn prepare_dir(dir: &Path, marker: &str, force: bool) -> Result<()> {
    if dir.join(marker).exists() && !force {
        bail!(
            "{} already holds a run ({marker} exists): choose another --out, or pass --force to replace it",
            dir.display()
        );
    }
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))
}

/// Refuses to replace an existing file unless `force`.
pub fn check_new_file(path: &Path, force: bool) -> Result<()> {
    if path.exists() && !force {
        bail!(
            "{} exists: choose another --out, or pass --force to replace it",
            path.display()
        );
    }
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent)
            .with_context(|| format!("cannot create {}", parent.display()))?;
    }
    Ok(())
}
