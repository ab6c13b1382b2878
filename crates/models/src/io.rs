//! Reading and writing the crate's files: whole-text reads with the path in the error, and
//! atomic writes that never replace an existing file (a leaf module: the model files and
//! SIM2GP's own file both use it).

use std::io::Write;
use std::path::Path;

use crate::error::{ModelError, Result};

pub(crate) fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|source| ModelError::Io {
        path: path.display().to_string(),
        source,
    })
}

/// Write `text` to a temporary sibling of `path`, then link it into place: `path` appears
/// complete or not at all, and an existing `path` is an error (never replaced).
pub(crate) fn write_atomic(path: &Path, text: &str) -> Result<()> {
    let io = |source| ModelError::Io {
        path: path.display().to_string(),
        source,
    };
    if path.exists() {
        return Err(io(std::io::Error::new(
            std::io::ErrorKind::AlreadyExists,
            "exists (a model file is never replaced)",
        )));
    }
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty());
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir
        .unwrap_or(Path::new("."))
        .join(format!(".{name}.tmp-{}", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(text.as_bytes())?;
        f.sync_all()?;
        std::fs::hard_link(&tmp, path)
    })();
    let _ = std::fs::remove_file(&tmp);
    result.map_err(io)
}
