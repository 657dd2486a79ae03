//! Integration tests, in one binary so that the dependency tree is linked once.

mod batch;
mod cli;
mod control;
mod episode;
mod hostile;
mod ltl;
mod panda;
mod planner;
mod robot;
mod sim;
mod strategies;
mod verify;

/// The partial files (`<name>.<pid>-<n>.partial`) anywhere under `dir`: an output written whole leaves none.
pub fn partial_files(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    let mut found = Vec::new();
    let mut folders = vec![dir.to_path_buf()];
    while let Some(folder) = folders.pop() {
        for entry in std::fs::read_dir(&folder).into_iter().flatten().flatten() {
            let path = entry.path();
            if entry.file_type().is_ok_and(|t| t.is_dir()) {
                folders.push(path);
            } else if path.to_string_lossy().ends_with(".partial") {
                found.push(path);
            }
        }
    }
    found
}
