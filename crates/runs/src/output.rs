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

/// Draws `figure` to `temp`, a PNG that is to go to `path`: a failure names `path`.
pub fn draw_png(
    figure: &tabletop_report::Figure,
    temp: &Path,
    path: &Path,
    (width, height): (u32, u32),
) -> Result<()> {
    figure
        .save_png(temp, width, height)
        .map_err(|e| anyhow::anyhow!("cannot write {}: {}", path.display(), e.message))
}

/// Draws `figure` to the PNG `path`, atomically.
pub fn write_png(path: &Path, figure: &tabletop_report::Figure, size: (u32, u32)) -> Result<()> {
    write_atomic_with(path, |temp| draw_png(figure, temp, path, size))
}

/// Makes `dir` ready for a run's files. A folder that already holds a run (its `marker` file)
/// is refused unless `force`, so that a finished run is never replaced by accident. Replacing
/// one removes its marker before anything new is written, then the files in `stale` (what a
/// resume would read): a replacement that fails part-way leaves a folder that reads as
/// unfinished, never the old run's mark beside the new run's files.
pub fn prepare_dir(dir: &Path, marker: &str, force: bool, stale: &[&str]) -> Result<()> {
    if dir.join(marker).exists() && !force {
        bail!(
            "{} already holds a run ({marker} exists): choose another --out, or pass --force to replace it",
            dir.display()
        );
    }
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    if force {
        for name in std::iter::once(&marker).chain(stale) {
            let path = dir.join(name);
            match std::fs::remove_file(&path) {
                Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                    return Err(e).with_context(|| format!("cannot remove {}", path.display()));
                }
                _ => {}
            }
        }
    }
    Ok(())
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

/// The lock a run holds on what it writes: an output folder (`.tabletop.lock` in it) or an
/// output file (`.NAME.tabletop.lock` beside it), holding the process id, made with
/// `create_new` so that two runs cannot both take it. A second run is refused with the first's
/// id; a lock whose process is gone (a killed run) is taken over, with the temporary files that
/// dead processes left in the folder. Removed on drop.
#[derive(Debug)]
pub struct OutputLock {
    path: std::path::PathBuf,
}

pub const LOCK_FILE: &str = ".tabletop.lock";

impl OutputLock {
    /// The lock of output folder `dir` (made if missing).
    pub fn acquire(dir: &Path) -> Result<OutputLock> {
        Self::take(dir, dir, LOCK_FILE.into())
    }

    /// The lock of output file `path` (its folder made if missing).
    pub fn acquire_file(path: &Path) -> Result<OutputLock> {
        let dir = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        Self::take(path, dir, format!(".{name}{LOCK_FILE}"))
    }

    /// Takes `dir/name`, the lock of `target`.
    fn take(target: &Path, dir: &Path, name: String) -> Result<OutputLock> {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let path = dir.join(name);
        for _ in 0..3 {
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&path)
            {
                Ok(mut file) => {
                    use std::io::Write;
                    if let Err(e) = write!(file, "{}", std::process::id()) {
                        // A full disk: leave no empty lock behind.
                        drop(file);
                        let _ = std::fs::remove_file(&path);
                        return Err(e).with_context(|| format!("cannot write {}", path.display()));
                    }
                    remove_stale_temps(dir, None);
                    if target == dir {
                        // A folder's lock covers its subfolders too (a sweep's `runs/`).
                        for sub in std::fs::read_dir(dir).into_iter().flatten().flatten() {
                            if sub.file_type().is_ok_and(|t| t.is_dir()) {
                                remove_stale_temps(&sub.path(), None);
                            }
                        }
                    }
                    return Ok(OutputLock { path });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let holder = std::fs::read_to_string(&path).unwrap_or_default();
                    match holder.trim().parse::<u32>() {
                        Ok(pid) if process_alive(pid) => bail!(
                            "{} is in use by another run (process {pid}, {}): wait for it to end, or choose another --out",
                            target.display(),
                            path.display()
                        ),
                        // Its process is gone, or it is still being written: a stale lock.
                        _ => {
                            let _ = std::fs::remove_file(&path);
                        }
                    }
                }
                Err(e) => {
                    return Err(e).with_context(|| format!("cannot create {}", path.display()));
                }
            }
        }
        bail!(
            "{}: cannot take the lock {}",
            target.display(),
            path.display()
        )
    }
}

impl Drop for OutputLock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// Takes the lock of output file `path`, then refuses to replace it unless `force`: a second
/// run on the same file is refused while the first writes it, and a finished file is not
/// replaced by accident.
pub fn claim_new_file(path: &Path, force: bool) -> Result<OutputLock> {
    let lock = OutputLock::acquire_file(path)?;
    check_new_file(path, force)?;
    Ok(lock)
}

/// Removes the temporary files that a killed process left for `path` (`.tmp-PID-name` beside
/// it): a file written outside any locked folder, such as `train --rerun`'s.
pub fn remove_stale_temps_of(path: &Path) {
    if let (Some(dir), Some(name)) = (path.parent(), path.file_name()) {
        let dir = if dir.as_os_str().is_empty() {
            Path::new(".")
        } else {
            dir
        };
        remove_stale_temps(dir, Some(&name.to_string_lossy()));
    }
}

/// Removes the temporary files (`.tmp-PID-name`, for the file `only` when given) that a killed
/// process left in `dir`.
fn remove_stale_temps(dir: &Path, only: Option<&str>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        let pid = name
            .strip_prefix(".tmp-")
            .and_then(|rest| rest.split_once('-'))
            .filter(|(_, of)| only.is_none_or(|only| *of == only))
            .and_then(|(pid, _)| pid.parse::<u32>().ok());
        if pid.is_some_and(|pid| !process_alive(pid)) {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

/// Whether process `pid` runs (as `/proc` shows it; without `/proc`, it is taken to run).
fn process_alive(pid: u32) -> bool {
    let proc_root = Path::new("/proc");
    !proc_root.is_dir() || proc_root.join(pid.to_string()).exists()
}
