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

/// The partial files and the output folders this process has made and neither kept nor removed yet, for
/// [`abandon_unfinished_outputs`]. Each is made, renamed and removed with the lock held, so none is missed.
struct Open {
    partials: Vec<PathBuf>,
    /// Removed with what they hold ([`StagingFolder`]).
    staging: Vec<PathBuf>,
    /// Removed if empty ([`MadeFolders`]).
    folders: Vec<PathBuf>,
}

static OPEN: std::sync::Mutex<Open> =
    std::sync::Mutex::new(Open { partials: Vec::new(), staging: Vec::new(), folders: Vec::new() });

fn open_outputs() -> std::sync::MutexGuard<'static, Open> {
    OPEN.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// Removes the partial files this process has open, its staging folders and the output folders it made that are
/// still empty, and keeps the lock, so that no other is made or renamed into place: for a process that ends at once
/// (a second SIGINT, or a signal while it translates or plans), so that it leaves nothing behind. Call it only just
/// before the process ends: every writer of a whole file blocks from then on.
pub fn abandon_unfinished_outputs() {
    let mut open = open_outputs();
    for partial in &open.partials {
        let _ = std::fs::remove_file(partial);
    }
    for folder in &open.staging {
        let _ = std::fs::remove_dir_all(folder);
    }
    open.folders.sort_by_key(|f| std::cmp::Reverse(f.components().count()));
    for folder in &open.folders {
        let _ = std::fs::remove_dir(folder);
    }
    std::mem::forget(open);
}

/// Folders made for an output ([`MadeFolders::make`]): removed again, those still empty, when dropped before
/// [`MadeFolders::keep`] (an output refused or stopped after its folders were made, or whose file could not be
/// written), and by [`abandon_unfinished_outputs`].
#[derive(Debug, Default)]
pub(crate) struct MadeFolders(Vec<PathBuf>);

impl MadeFolders {
    /// Makes `folder` and the folders above it that are missing.
    pub(crate) fn make(folder: &Path) -> std::io::Result<MadeFolders> {
        let missing = |a: &&Path| !a.as_os_str().is_empty() && std::fs::symlink_metadata(a).is_err();
        let made = MadeFolders(folder.ancestors().take_while(missing).map(Path::to_owned).collect());
        open_outputs().folders.extend(made.0.iter().cloned());
        // On an error the drop removes those made.
        std::fs::create_dir_all(folder)?;
        Ok(made)
    }

    /// The output is written: its folders stay.
    pub(crate) fn keep(mut self) {
        let mut open = open_outputs();
        for folder in self.0.drain(..) {
            closed(&mut open.folders, &folder);
        }
    }
}

impl Drop for MadeFolders {
    fn drop(&mut self) {
        if self.0.is_empty() {
            return;
        }
        let mut open = open_outputs();
        // Deepest first; only an empty folder is removed.
        for folder in &self.0 {
            let _ = std::fs::remove_dir(folder);
            closed(&mut open.folders, folder);
        }
    }
}

/// A folder made to gather an output's files in before they are moved into place (a merge's): removed, with what
/// is left in it, when dropped, and by [`abandon_unfinished_outputs`].
#[derive(Debug)]
pub(crate) struct StagingFolder(PathBuf);

impl StagingFolder {
    /// Makes the folder `path` (which must not exist).
    pub(crate) fn make(path: &Path) -> std::io::Result<StagingFolder> {
        let mut open = open_outputs();
        std::fs::create_dir(path)?;
        open.staging.push(path.to_owned());
        Ok(StagingFolder(path.to_owned()))
    }

    pub(crate) fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for StagingFolder {
    fn drop(&mut self) {
        let mut open = open_outputs();
        let _ = std::fs::remove_dir_all(&self.0);
        closed(&mut open.staging, &self.0);
    }
}

/// Creates a new partial file beside `path`, never one that exists: two writers of one target (two runs here, or
/// two machines or containers with the same process ids on a shared folder) never write into, rename or remove each
/// other's partial file; the last rename wins, and each file renamed into place is whole.
fn create_partial(path: &Path) -> std::io::Result<(PathBuf, std::fs::File)> {
    let mut open = open_outputs();
    let mut taken = None;
    for _ in 0..1000 {
        let partial = partial_path(path);
        match std::fs::OpenOptions::new().write(true).create_new(true).open(&partial) {
            Ok(file) => {
                open.partials.push(partial.clone());
                return Ok((partial, file));
            }
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => taken = Some(e),
            Err(e) => return Err(e),
        }
    }
    Err(taken.expect("the loop ran"))
}

/// Takes `path` off a list of [`Open`] (it was renamed, kept or removed).
fn closed(open: &mut Vec<PathBuf>, path: &Path) {
    open.retain(|p| p != path);
}

/// Writes `bytes` to `path` whole, or leaves nothing (not even the partial file) and returns the error. The partial
/// file is synced before the rename, so that a full disk is an error here, not a short file later.
pub(crate) fn write_whole(path: &Path, bytes: impl AsRef<[u8]>) -> std::io::Result<()> {
    let mut partial = PartialFile::create(path)?;
    std::io::Write::write_all(&mut partial, bytes.as_ref())?;
    partial.commit()
}

/// Copies the file `from` to `to` whole, or leaves nothing (as [`write_whole`]).
pub(crate) fn copy_whole(from: &Path, to: &Path) -> std::io::Result<()> {
    let mut source = std::fs::File::open(from)?;
    let mut partial = PartialFile::create(to)?;
    std::io::copy(&mut source, &mut partial)?;
    partial.commit()
}

/// A file being written whole: a new partial file beside its target, written to (it is a [`std::io::Write`]) and then
/// either [committed](PartialFile::commit), synced and renamed to the target, or dropped, and removed. A writer that
/// streams (the recorder) holds one for the whole run.
#[derive(Debug)]
pub(crate) struct PartialFile {
    partial: PathBuf,
    target: PathBuf,
    /// Open until the commit (which closes it before the rename).
    file: Option<std::fs::File>,
    /// Renamed to the target: the drop has nothing to remove.
    renamed: bool,
    /// The target's folders this file made (removed with it, unless it is renamed into place).
    made: MadeFolders,
}

impl PartialFile {
    /// Creates the partial file of `target`, and its folder if it is missing.
    pub(crate) fn create(target: &Path) -> std::io::Result<PartialFile> {
        let made = MadeFolders::make(folder(target))?;
        let (partial, file) = create_partial(target)?;
        Ok(PartialFile { partial, target: target.to_owned(), file: Some(file), renamed: false, made })
    }

    /// Syncs what was written to the disk: a full disk is an error here, not a short file later.
    pub(crate) fn sync(&mut self) -> std::io::Result<()> {
        self.file().sync_all()
    }

    /// Syncs the partial file ([`PartialFile::sync`]) and renames it to the target; on an error the partial file is
    /// removed.
    pub(crate) fn commit(mut self) -> std::io::Result<()> {
        let file = self.file.take().expect("open until the commit");
        file.sync_all()?;
        drop(file);
        let mut open = open_outputs();
        if let Err(e) = std::fs::rename(&self.partial, &self.target) {
            // Released first: the drop takes it to remove the partial file.
            drop(open);
            return Err(e);
        }
        closed(&mut open.partials, &self.partial);
        drop(open);
        self.renamed = true;
        std::mem::take(&mut self.made).keep();
        Ok(())
    }

    fn file(&mut self) -> &mut std::fs::File {
        self.file.as_mut().expect("open until the commit")
    }
}

impl std::io::Write for PartialFile {
    fn write(&mut self, bytes: &[u8]) -> std::io::Result<usize> {
        std::io::Write::write(self.file(), bytes)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        std::io::Write::flush(self.file())
    }
}

impl Drop for PartialFile {
    fn drop(&mut self) {
        self.file = None;
        if !self.renamed {
            let mut open = open_outputs();
            let _ = std::fs::remove_file(&self.partial);
            closed(&mut open.partials, &self.partial);
        }
        // Then `made` is dropped: the folders go too, unless renamed.
    }
}

/// The folder of `path` (`.` for a bare file name).
fn folder(path: &Path) -> &Path {
    path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."))
}

/// Checks that `path` can be written whole, by making its partial file and removing it, without making its folder:
/// if that is missing, the probe goes to the nearest existing folder above it, where the missing ones would be
/// made (a file there, or anything not a folder, is an error here rather than when the file is written).
pub(crate) fn check_creatable(path: &Path) -> std::io::Result<()> {
    let existing = folder(path).ancestors().find(|a| a.as_os_str().is_empty() || std::fs::symlink_metadata(a).is_ok());
    let existing = existing.filter(|a| !a.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let Ok(meta) = std::fs::metadata(existing) else {
        let message = format!("{} is a symbolic link to nothing", existing.display());
        return Err(std::io::Error::new(std::io::ErrorKind::NotFound, message));
    };
    if !meta.is_dir() {
        let message = format!("{} is not a folder", existing.display());
        return Err(std::io::Error::new(std::io::ErrorKind::NotADirectory, message));
    }
    let probe =
        if existing == folder(path) { path.to_owned() } else { existing.join(path.file_name().unwrap_or_default()) };
    let (partial, _) = create_partial(&probe)?;
    let mut open = open_outputs();
    let removed = std::fs::remove_file(&partial);
    closed(&mut open.partials, &partial);
    removed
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
