//! Output conventions shared by every command: human-readable text on stderr/stdout, and with
//! `--json` exactly one JSON object (the command's summary) as the last line of stdout.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use serde::Serialize;

/// Where a command's messages go.
#[derive(Clone, Copy, Debug)]
pub struct Out {
    /// `--json`: machine-readable summary as the last stdout line.
    pub json: bool,
    /// `--quiet`: no progress or human text.
    pub quiet: bool,
}

impl Out {
    /// Human-readable line (stdout without `--json`, stderr with it, so stdout stays parseable).
    pub fn say(&self, msg: impl AsRef<str>) {
        if self.quiet {
            return;
        }
        if self.json {
            eprintln!("{}", msg.as_ref());
        } else {
            println!("{}", msg.as_ref());
        }
    }

    /// Progress / diagnostics: always stderr.
    pub fn progress(&self, msg: impl AsRef<str>) {
        if !self.quiet {
            eprintln!("{}", msg.as_ref());
        }
    }

    /// With `--json`, print the summary as one line on stdout.
    pub fn summary<T: Serialize>(&self, value: &T) -> Result<()> {
        if self.json {
            let s = serde_json::to_string(value).context("serialising the summary")?;
            let mut out = std::io::stdout().lock();
            writeln!(out, "{s}")?;
        }
        Ok(())
    }
}

/// Write pretty JSON to a file, creating parent folders.
pub fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    let s = serde_json::to_string_pretty(value)?;
    std::fs::write(path, s).with_context(|| format!("cannot write {}", path.display()))
}

/// Refuse an output folder that exists and is not empty (as `gprl train` does): results are
/// never written over earlier ones.
pub fn refuse_non_empty_dir(dir: &Path, flag: &str) -> Result<()> {
    if dir.exists() {
        let non_empty = !dir.is_dir()
            || std::fs::read_dir(dir)
                .with_context(|| format!("cannot read {}", dir.display()))?
                .next()
                .is_some();
        if non_empty {
            anyhow::bail!(
                "{flag} {}: exists and is not an empty directory; refusing to overwrite (choose another {flag} or remove it)",
                dir.display()
            );
        }
    }
    Ok(())
}

/// Refuse an output file whose extension is not one of `exts` (the format follows the
/// extension, so `x.png` must not receive GIF bytes).
pub fn check_extension(path: &Path, flag: &str, exts: &[&str]) -> Result<()> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext {
        Some(e) if exts.contains(&e.as_str()) => Ok(()),
        _ => anyhow::bail!(
            "{flag} {}: the file name must end in .{} (the format follows the extension)",
            path.display(),
            exts.join(" or .")
        ),
    }
}

/// Check, before a long run, that `path` can be written: its parent folder is created and a
/// probe file is created in it and removed (nothing is left at `path` itself).
pub fn check_writable(path: &Path, flag: &str) -> Result<()> {
    let dir = match path.parent().filter(|d| !d.as_os_str().is_empty()) {
        Some(d) => d.to_path_buf(),
        None => PathBuf::from("."),
    };
    std::fs::create_dir_all(&dir)
        .with_context(|| format!("{flag} {}: cannot create {}", path.display(), dir.display()))?;
    if path.is_dir() {
        anyhow::bail!("{flag} {}: is a directory", path.display());
    }
    let probe = dir.join(format!(".gprl-probe-{}", std::process::id()));
    std::fs::File::create(&probe).with_context(|| {
        format!(
            "{flag} {}: cannot write in {}",
            path.display(),
            dir.display()
        )
    })?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// Check, before a long run, that the output folder `dir` can be made: absent or empty, its
/// parent folder created and writable (a probe file is created there and removed). `dir`
/// itself is not created: [`write_new_dir`] publishes it at the end.
pub fn check_dir_writable(dir: &Path, flag: &str) -> Result<()> {
    refuse_non_empty_dir(dir, flag)?;
    let parent = match dir.parent().filter(|d| !d.as_os_str().is_empty()) {
        Some(d) => d.to_path_buf(),
        None => PathBuf::from("."),
    };
    std::fs::create_dir_all(&parent).with_context(|| {
        format!(
            "{flag} {}: cannot create {}",
            dir.display(),
            parent.display()
        )
    })?;
    let probe = parent.join(format!(".gprl-probe-{}", std::process::id()));
    std::fs::File::create(&probe).with_context(|| {
        format!(
            "{flag} {}: cannot write in {}",
            dir.display(),
            parent.display()
        )
    })?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// Refuse an output file that already exists (checked before the work starts, so nothing is
/// computed only to be thrown away): results are never written over earlier ones.
pub fn refuse_existing_file(path: &Path, flag: &str) -> Result<()> {
    if path.symlink_metadata().is_ok() {
        anyhow::bail!(
            "{flag} {}: exists; refusing to overwrite (choose another {flag} or remove it)",
            path.display()
        );
    }
    Ok(())
}

/// Write a new file atomically: `write` fills a temporary file in the same folder (with the same
/// extension, as formats follow it), which is then published at `path` without replacing
/// anything (a file that appeared there meanwhile is refused, not overwritten). The temporary
/// file is removed on every error, so a failed or refused write leaves nothing behind.
pub fn write_new_file(
    path: &Path,
    flag: &str,
    write: impl FnOnce(&Path) -> Result<()>,
) -> Result<()> {
    use std::sync::atomic::{AtomicUsize, Ordering};
    static SERIAL: AtomicUsize = AtomicUsize::new(0);
    refuse_existing_file(path, flag)?;
    ensure_parent(path)?;
    let dir = match path.parent().filter(|d| !d.as_os_str().is_empty()) {
        Some(d) => d.to_path_buf(),
        None => PathBuf::from("."),
    };
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let ext = path
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    crate::interrupt::watch_dir(&dir);
    let tmp = dir.join(format!(
        ".{stem}.tmp-{}-{}{ext}",
        std::process::id(),
        SERIAL.fetch_add(1, Ordering::Relaxed)
    ));
    if let Err(e) = write(&tmp) {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    // A hard link publishes the file atomically and fails if `path` exists; file systems
    // without hard links fall back to a checked rename.
    let published = match std::fs::hard_link(&tmp, path) {
        Ok(()) => {
            let _ = std::fs::remove_file(&tmp);
            Ok(())
        }
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => refuse_existing_file(path, flag),
        Err(_) => refuse_existing_file(path, flag).and_then(|()| {
            std::fs::rename(&tmp, path).with_context(|| format!("cannot write {}", path.display()))
        }),
    };
    if published.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    published
}

/// Write a new output folder atomically: `write` fills a hidden temporary sibling
/// `.NAME.tmp-PID-N/` (created empty), which is then renamed to `dir` — `dir` must be absent or
/// an empty folder, checked before and again at the rename. `write` returns the paths it wrote,
/// given under the temporary folder; they come back under `dir`. The temporary folder is removed
/// on every error, and on an interrupt ([`crate::interrupt`]).
pub fn write_new_dir(
    dir: &Path,
    flag: &str,
    write: impl FnOnce(&Path) -> Result<Vec<PathBuf>>,
) -> Result<Vec<PathBuf>> {
    refuse_non_empty_dir(dir, flag)?;
    ensure_parent(dir)?;
    let parent = match dir.parent().filter(|d| !d.as_os_str().is_empty()) {
        Some(d) => d.to_path_buf(),
        None => PathBuf::from("."),
    };
    let name = dir
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    crate::interrupt::watch_dir(&parent);
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or(0);
    let tmp = parent.join(format!(".{name}.tmp-{}-{nanos}", std::process::id()));
    std::fs::create_dir(&tmp).with_context(|| format!("cannot create {}", tmp.display()))?;
    let published = write(&tmp).and_then(|paths| {
        refuse_non_empty_dir(dir, flag)?;
        if dir.is_dir() {
            // empty: rename(2) replaces an empty folder atomically on Linux.
            let _ = std::fs::remove_dir(dir);
        }
        std::fs::rename(&tmp, dir).with_context(|| format!("cannot write {}", dir.display()))?;
        Ok(paths
            .into_iter()
            .map(|p| match p.strip_prefix(&tmp) {
                Ok(rel) => dir.join(rel),
                Err(_) => p,
            })
            .collect())
    });
    if published.is_err() {
        let _ = std::fs::remove_dir_all(&tmp);
    }
    published
}

/// Create the parent folder of an output path.
pub fn ensure_parent(path: &Path) -> Result<PathBuf> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    Ok(path.to_path_buf())
}
