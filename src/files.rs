//! Files written whole or not at all: the bytes go to a partial file beside the target (`<name>.<pid>-<n>.partial`),
//! which is then synced and renamed into place, so a file at the target's name is never half-written. And input files read with a size bound, and
//! the bounds of the numbers in them.

use std::path::{Path, PathBuf};

/// The largest magnitude a number of a scene or URDF may have: far beyond any length (m), mass (kg), speed, effort or
/// gain of a tabletop arm and scene, far below where arithmetic on it overflows.
pub(crate) const MAX_MAGNITUDE: f64 = 1e6;

/// The smallest a positive number of a scene or URDF may be (a subnormal size, step or limit is no physical value).
pub(crate) const MIN_POSITIVE: f64 = 1e-6;

/// A new partial name beside `path`: `<name>.<process>-<n>.partial`, unique to this process and call, so that two
/// runs writing one target at once never write into, rename or remove each other's partial file (the last rename
/// wins, and each file renamed into place is whole).
pub(crate) fn partial_path(path: &Path) -> PathBuf {
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let mut name = path.file_name().map(|n| n.to_os_string()).unwrap_or_default();
    name.push(format!(".{}-{n}.partial", std::process::id()));
    path.with_file_name(name)
}

/// Writes `bytes` to `path` whole, or leaves nothing (not even the partial file) and returns the error. The partial
/// file is synced before the rename, so that a full disk is an error here, not a short file later.
pub(crate) fn write_whole(path: &Path, bytes: impl AsRef<[u8]>) -> std::io::Result<()> {
    use std::io::Write;
    let partial = partial_path(path);
    let written = std::fs::File::create(&partial).and_then(|mut file| {
        file.write_all(bytes.as_ref())?;
        file.sync_all()
    });
    written.and_then(|()| std::fs::rename(&partial, path)).inspect_err(|_| {
        let _ = std::fs::remove_file(&partial);
    })
}

/// Copies the regular file `from` to `to` whole, or leaves nothing at `to`'s partial name (as [`write_whole`]).
pub(crate) fn copy_whole(from: &Path, to: &Path) -> std::io::Result<()> {
    let partial = partial_path(to);
    let copied = std::fs::copy(from, &partial).and_then(|_| std::fs::File::open(&partial)?.sync_all());
    copied.and_then(|()| std::fs::rename(&partial, to)).inspect_err(|_| {
        let _ = std::fs::remove_file(&partial);
    })
}

/// Checks that files can be made in `dir` (an existing folder), by making one at a partial name and removing it.
pub(crate) fn check_dir_writable(dir: &Path) -> std::io::Result<()> {
    let probe = partial_path(&dir.join("probe"));
    std::fs::File::create(&probe)?;
    std::fs::remove_file(&probe)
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
