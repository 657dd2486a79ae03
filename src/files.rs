//! Files written whole or not at all: the text goes to `<name>.partial` beside the target, which is then renamed
//! into place, so a file at the target's name is never half-written.

use std::path::{Path, PathBuf};

/// `<path>.partial`, beside `path`.
pub(crate) fn partial_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().map(|n| n.to_os_string()).unwrap_or_default();
    name.push(".partial");
    path.with_file_name(name)
}

/// Writes `text` to `path` whole, or leaves nothing (not even the partial file) and returns the error.
pub(crate) fn write_whole(path: &Path, text: &str) -> std::io::Result<()> {
    let partial = partial_path(path);
    std::fs::write(&partial, text).and_then(|()| std::fs::rename(&partial, path)).inspect_err(|_| {
        let _ = std::fs::remove_file(&partial);
    })
}
