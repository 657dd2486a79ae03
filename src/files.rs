//! Files written whole or not at all: the text goes to `<name>.partial` beside the target, which is then renamed
//! into place, so a file at the target's name is never half-written. And input files read with a size bound, and
//! the bounds of the numbers in them.

use std::path::{Path, PathBuf};

/// The largest magnitude a number of a scene or URDF may have: far beyond any length (m), mass (kg), speed, effort or
/// gain of a tabletop arm and scene, far below where arithmetic on it overflows.
pub(crate) const MAX_MAGNITUDE: f64 = 1e6;

/// The smallest a positive number of a scene or URDF may be (a subnormal size, step or limit is no physical value).
pub(crate) const MIN_POSITIVE: f64 = 1e-6;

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

/// The largest input file (scene, task, URDF, golden) read: far above any real one, far below the memory.
pub(crate) const MAX_INPUT_BYTES: u64 = 64 << 20;

/// Reads a text input file of at most [`MAX_INPUT_BYTES`] (so that `/dev/zero` or a huge file named by mistake is
/// refused, not read until the memory runs out), without a leading byte-order mark (which would shift every column
/// of the first line in messages).
pub(crate) fn read_input(path: &Path) -> std::io::Result<String> {
    use std::io::Read;
    let mut text = String::new();
    std::fs::File::open(path)?.take(MAX_INPUT_BYTES + 1).read_to_string(&mut text)?;
    if text.len() as u64 > MAX_INPUT_BYTES {
        let message = format!("larger than {} MiB, the most an input file may be", MAX_INPUT_BYTES >> 20);
        return Err(std::io::Error::new(std::io::ErrorKind::InvalidData, message));
    }
    if text.starts_with('\u{feff}') {
        text.drain(..'\u{feff}'.len_utf8());
    }
    Ok(text)
}
