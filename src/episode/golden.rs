//! Placement regression checks: the final placement of every object, written as a golden file and compared with
//! later runs (`ltl-twin run --write-golden FILE`, `--expect FILE --tolerance M`; the project's own goldens in
//! `tests/golden/` use the same code).
//!
//! The file is JSON: `{"final_objects": {"<object>": {"region": "<region>" | null, "position": [x, y, z]}, …}}`
//! (world metres). A run matches its golden when every object of the golden is in the run, rests in the same
//! region (or in none, if the golden says `null`), and lies within the tolerance of the golden position
//! (Euclidean distance).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::EpisodeReport;

/// Errors of reading or writing a golden file.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{}: cannot read the golden file", path.display())]
    Read { path: PathBuf, source: std::io::Error },
    #[error("{}: not a golden file: {message} (expected {{\"final_objects\": {{NAME: {{\"region\", \"position\": [x, y, z]}}}}}})", path.display())]
    Parse { path: PathBuf, message: String },
    #[error("{}: cannot write the golden file", path.display())]
    Write { path: PathBuf, source: std::io::Error },
    #[error("{}: `final_objects.{object}`: {message}", path.display())]
    NotOfScene { path: PathBuf, object: String, message: String },
}

/// One object's golden placement.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GoldenObject {
    pub region: Option<String>,
    pub position: [f64; 3],
}

/// The final placement of every object of a run.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Golden {
    pub final_objects: BTreeMap<String, GoldenObject>,
}

/// One object compared with its golden placement.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct PlacementCheck {
    pub object: String,
    pub expected_region: Option<String>,
    /// `None` when the run has no such object.
    pub got_region: Option<Option<String>>,
    pub expected: [f64; 3],
    pub got: Option<[f64; 3]>,
    /// Distance between the two positions (m); infinite when the object is missing.
    pub distance_m: f64,
    pub ok: bool,
}

impl Golden {
    /// The golden of a run: where its objects ended.
    pub fn of(report: &EpisodeReport) -> Golden {
        let final_objects = report
            .final_objects
            .iter()
            .map(|o| (o.name.clone(), GoldenObject { region: o.region.clone(), position: o.position }))
            .collect();
        Golden { final_objects }
    }

    pub fn load(path: &Path) -> Result<Golden, Error> {
        let text = crate::files::read_input(path).map_err(|source| Error::Read { path: path.to_owned(), source })?;
        serde_json::from_str(&text).map_err(|e| Error::Parse { path: path.to_owned(), message: e.to_string() })
    }

    /// Checks, before a run, that the golden (read from `path`) is one of `scene`: every object and region it
    /// names is the scene's, every position within a scene's bounds (JSON has no NaN or infinity, but 1e308 is a
    /// number). A golden of another scene is bad input, not a failed run.
    pub fn check_scene(&self, path: &Path, scene: &crate::scene::Scene) -> Result<(), Error> {
        for (name, object) in &self.final_objects {
            let bad = |message: String| Error::NotOfScene { path: path.to_owned(), object: name.clone(), message };
            if scene.find_object(name).is_none() {
                return Err(bad(format!("the scene `{}` has no object `{name}`", scene.name)));
            }
            if let Some(region) = object.region.as_deref().filter(|r| scene.find_region(r).is_none()) {
                return Err(bad(format!("the scene `{}` has no region `{region}`", scene.name)));
            }
            if !object.position.iter().all(|v| v.abs() <= crate::files::MAX_MAGNITUDE) {
                return Err(bad("`position`: every value must be a number from -1e6 to 1e6, as in a scene".into()));
            }
        }
        Ok(())
    }

    /// Writes the golden as pretty JSON, whole or not at all (a temporary file renamed into place).
    pub fn save(&self, path: &Path) -> Result<(), Error> {
        let text = serde_json::to_string_pretty(self).expect("a golden serialises") + "\n";
        crate::files::write_whole(path, &text).map_err(|source| Error::Write { path: path.to_owned(), source })
    }

    /// Every golden object compared with the run, then every object of the run the golden lacks (never `ok`);
    /// the run matches when every row is `ok`.
    pub fn compare(&self, report: &EpisodeReport, tolerance: f64) -> Vec<PlacementCheck> {
        let unexpected =
            report.final_objects.iter().filter(|o| !self.final_objects.contains_key(&o.name)).map(|o| PlacementCheck {
                object: o.name.clone(),
                expected_region: None,
                got_region: Some(o.region.clone()),
                expected: [f64::NAN; 3],
                got: Some(o.position),
                distance_m: f64::INFINITY,
                ok: false,
            });
        let mut rows: Vec<PlacementCheck> = self
            .final_objects
            .iter()
            .map(|(name, expected)| {
                let got = report.final_objects.iter().find(|o| &o.name == name);
                let distance_m =
                    got.map_or(f64::INFINITY, |g| super::contacts::distance(g.position, expected.position));
                let same_region = got.is_some_and(|g| g.region == expected.region);
                PlacementCheck {
                    object: name.clone(),
                    expected_region: expected.region.clone(),
                    got_region: got.map(|g| g.region.clone()),
                    expected: expected.position,
                    got: got.map(|g| g.position),
                    distance_m,
                    ok: same_region && distance_m <= tolerance,
                }
            })
            .collect();
        rows.extend(unexpected);
        rows
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::episode::testkit::report_ending;

    const RUN: &[(&str, Option<&str>, [f64; 3])] =
        &[("meat", Some("heat"), [0.05, -0.5, 0.77]), ("salad", None, [0.3, 0.1, 0.775])];

    fn golden() -> Golden {
        Golden::of(&report_ending(RUN))
    }

    #[test]
    fn a_golden_holds_every_final_object_and_survives_a_save_and_a_load() {
        let g = golden();
        assert_eq!(g.final_objects.len(), 2);
        assert_eq!(g.final_objects["meat"], GoldenObject { region: Some("heat".into()), position: RUN[0].2 });
        assert_eq!(g.final_objects["salad"], GoldenObject { region: None, position: RUN[1].2 });

        let dir = std::env::temp_dir().join(format!("ltl-twin-golden-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("g.json");
        g.save(&path).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.starts_with("{\n  \"final_objects\"") && text.ends_with("}\n"), "{text}");
        assert_eq!(Golden::load(&path).unwrap(), g);

        std::fs::write(&path, r#"{"final_objects": {"meat": {"region": "heat"}}}"#).unwrap();
        let message = Golden::load(&path).unwrap_err().to_string();
        assert!(message.contains("g.json: not a golden file: missing field `position`"), "{message}");
        assert!(matches!(Golden::load(&dir.join("absent.json")), Err(Error::Read { .. })));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_same_run_matches_its_golden_row_by_row() {
        let rows = golden().compare(&report_ending(RUN), 0.0);
        assert_eq!(rows.len(), 2);
        assert!(rows.iter().all(|r| r.ok && r.distance_m == 0.0), "{rows:?}");
        assert_eq!(rows[1].object, "salad");
        assert_eq!(rows[1].got, Some(RUN[1].2));
        assert_eq!(rows[1].got_region, Some(None));
    }

    #[test]
    fn a_placement_is_ok_up_to_the_tolerance_as_a_euclidean_distance_in_the_same_region() {
        // The meat 3-4-12 cm away from its golden position: 13 cm.
        let mut moved = RUN.to_vec();
        moved[0].2 = [0.05 + 0.03, -0.5 - 0.04, 0.77 + 0.12];
        let rows = golden().compare(&report_ending(&moved), 0.13);
        assert!((rows[0].distance_m - 0.13).abs() < 1e-12, "{}", rows[0].distance_m);
        let at = |tolerance: f64| golden().compare(&report_ending(&moved), tolerance)[0].ok;
        assert!(at(rows[0].distance_m), "a distance equal to the tolerance is within it");
        assert!(!at(rows[0].distance_m * (1.0 - 1e-9)));
        assert!(rows[1].ok, "the salad did not move");

        let mut elsewhere = RUN.to_vec();
        elsewhere[0].1 = Some("cool");
        let rows = golden().compare(&report_ending(&elsewhere), 1.0);
        assert!(!rows[0].ok && rows[0].distance_m == 0.0);
        assert_eq!(rows[0].got_region, Some(Some("cool".into())));
        assert_eq!(rows[0].expected_region, Some("heat".into()));
    }

    #[test]
    fn a_missing_object_and_an_object_the_golden_lacks_are_rows_that_fail() {
        let rows = golden().compare(&report_ending(&[RUN[1], ("pen", Some("pen"), [0.0, 0.0, 0.0])]), 1.0);
        assert_eq!(
            rows.iter().map(|r| (r.object.as_str(), r.ok)).collect::<Vec<_>>(),
            [("meat", false), ("salad", true), ("pen", false)]
        );
        assert_eq!((rows[0].got, rows[0].got_region.clone(), rows[0].distance_m), (None, None, f64::INFINITY));
        assert_eq!(rows[2].got, Some([0.0; 3]));
        assert_eq!(rows[2].distance_m, f64::INFINITY);
    }
}
