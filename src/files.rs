//! Files written whole or not at all: the bytes go to a new partial file beside the target
//! (`<name>.<pid>-<n>.partial`), which is then synced and renamed into place, so a file at the target's name is never
//! half-written. And input files: read with a size bound, regular files only where a FIFO would block, the bounds of
//! the numbers in them, and their fingerprints.

use std::path::{Path, PathBuf};

/// The largest magnitude a number of a scene or URDF may have: far beyond any length (m), mass (kg), speed, effort or
/// gain of a tabletop arm and scene, far below where arithmetic on it overflows.
pub(crate) const MAX_MAGNITUDE: f64 = 1e6;

/// The smallest a positive number of a scene or URDF may be (a subnormal size, step or limit is no physical value).
pub(crate) const MIN_POSITIVE: f64 = 1e-6;

/// A partial name beside `path`: `<name>.<process>-<n>.partial`, `n` counting this process's calls, with a UTF-8
/// `<name>` cut to its first 200 bytes (so that a target whose name the file system takes has a partial name it
/// takes too).
fn partial_path(path: &Path) -> PathBuf {
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let mut name = path.file_name().map(|n| n.to_os_string()).unwrap_or_default();
    if let Some(text) = name.to_str().filter(|t| t.len() > 200) {
        let cut = (0..=200).rev().find(|&i| text.is_char_boundary(i)).unwrap_or(0);
        name = text[..cut].into();
    }
    name.push(format!(".{}-{n}.partial", std::process::id()));
    path.with_file_name(name)
}

/// Creates a new partial file beside `path`, never one that exists: two writers of one target (two runs here, or
/// two machines or containers with the same process ids on a shared folder) never write into, rename or remove each
/// other's partial file; the last rename wins, and each file renamed into place is whole.
fn create_partial(path: &Path) -> std::io::Result<(PathBuf, std::fs::File)> {
    let mut taken = None;
    for _ in 0..1000 {
        let partial = partial_path(path);
        match std::fs::OpenOptions::new().write(true).create_new(true).open(&partial) {
            Ok(file) => return Ok((partial, file)),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => taken = Some(e),
            Err(e) => return Err(e),
        }
    }
    Err(taken.expect("the loop ran"))
}

/// Writes `bytes` to `path` whole, or leaves nothing (not even the partial file) and returns the error. The partial
/// file is synced before the rename, so that a full disk is an error here, not a short file later.
pub(crate) fn write_whole(path: &Path, bytes: impl AsRef<[u8]>) -> std::io::Result<()> {
    fill_whole(path, |file| std::io::Write::write_all(file, bytes.as_ref()))
}

/// Copies the file `from` to `to` whole, or leaves nothing (as [`write_whole`]).
pub(crate) fn copy_whole(from: &Path, to: &Path) -> std::io::Result<()> {
    let mut source = std::fs::File::open(from)?;
    fill_whole(to, |file| std::io::copy(&mut source, file).map(drop))
}

/// A new partial file beside `path`, filled by `fill`, synced and renamed to `path`; removed on any error.
fn fill_whole(path: &Path, fill: impl FnOnce(&mut std::fs::File) -> std::io::Result<()>) -> std::io::Result<()> {
    let (partial, mut file) = create_partial(path)?;
    let filled = fill(&mut file).and_then(|()| file.sync_all());
    drop(file);
    filled.and_then(|()| std::fs::rename(&partial, path)).inspect_err(|_| {
        let _ = std::fs::remove_file(&partial);
    })
}

/// Checks that `path` (in an existing folder) can be written whole, by making its partial file and removing it.
pub(crate) fn check_creatable(path: &Path) -> std::io::Result<()> {
    let (probe, _) = create_partial(path)?;
    std::fs::remove_file(&probe)
}

/// Opens `path` for reading if it is a regular file (a FIFO would block the read, a device never end it).
pub(crate) fn open_regular(path: &Path) -> std::io::Result<std::fs::File> {
    if std::fs::metadata(path)?.is_file() {
        std::fs::File::open(path)
    } else {
        Err(std::io::Error::new(std::io::ErrorKind::InvalidInput, "not a regular file"))
    }
}

/// An input file's fingerprint (batch outputs keep those of their task, scene and URDF): 64-bit FNV-1a over its text,
/// carriage returns left out (a checkout with Windows line endings is the same file), as 16 hex digits. Not
/// cryptographic: it tells edits apart, not attacks.
pub(crate) fn digest(text: &str) -> String {
    let hash = text
        .bytes()
        .filter(|&b| b != b'\r')
        .fold(0xcbf2_9ce4_8422_2325u64, |h, b| (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3));
    format!("{hash:016x}")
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
