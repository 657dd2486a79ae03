//! Generated scenes and tasks for tests and benchmarks: `n` regions on an arc in front of the robot, each with its
//! own label, and `m < n` objects, object `i` starting in region `i`. The task "put every object at its own label"
//! asks for object `i` in region `i + 1` all at once, so the planner has to shift the objects along, last first.

use std::collections::BTreeMap;
use std::path::Path;

use super::file::{FingerFile, GripperFile, ObjectFile, RegionFile, RobotFile, SceneFile, TableFile};
use super::{Binding, Error, Scene, TaskSpec};
use crate::ltl;

/// A scene with `objects` cuboids and `regions` regions, each with its own label (`objects < regions ≤ 16`).
pub fn scene(objects: usize, regions: usize) -> Result<Scene, Error> {
    scene_with_labels(&(0..regions).collect::<Vec<_>>(), objects)
}

/// A scene whose region `i` is labelled `l{labels[i]}` (labels may repeat), with `objects` cuboids, object `i`
/// starting in region `i` (`objects < labels.len() ≤ 16`).
pub fn scene_with_labels(labels: &[usize], objects: usize) -> Result<Scene, Error> {
    let path = Path::new("synthetic");
    let regions = labels.len();
    if objects >= regions || regions > 16 {
        return Err(Error::BadValue {
            path: path.into(),
            key: "synthetic".into(),
            message: format!("need objects < regions ≤ 16, got {objects} objects and {regions} regions"),
        });
    }
    let radius = 0.45;
    let spread = 160f64.to_radians();
    // 8 cm squares, smaller where neighbours on the arc would overlap (above 12 regions): two neighbours'
    // centres are a chord apart, at worst along a diagonal, so a side under `chord / √2` keeps them apart.
    let chord = if regions == 1 { f64::INFINITY } else { 2.0 * radius * (spread / (regions - 1) as f64 / 2.0).sin() };
    let room = chord / 2f64.sqrt();
    let side = if room > 0.08 { 0.08 } else { 0.95 * room };
    let regions: Vec<RegionFile> = labels
        .iter()
        .enumerate()
        .map(|(i, label)| {
            let angle = if regions == 1 { 0.0 } else { -spread / 2.0 + spread * i as f64 / (regions - 1) as f64 };
            RegionFile {
                name: format!("r{i}"),
                label: format!("l{label}"),
                centre: [radius * angle.cos(), radius * angle.sin()],
                size: [side, side],
                colour: "#808080".into(),
            }
        })
        .collect();
    let objects: Vec<ObjectFile> = (0..objects)
        .map(|i| ObjectFile {
            name: format!("o{i}"),
            size: [0.04, 0.04, 0.04],
            mass: 0.1,
            colour: "#c04040".into(),
            start: format!("r{i}"),
            friction: 0.8,
        })
        .collect();
    let file = SceneFile {
        name: Some(format!("synthetic_{}x{}", objects.len(), regions.len())),
        table: TableFile { top_height: 0.0, centre: [0.2, 0.0], size: [1.4, 1.4], thickness: 0.04 },
        walls: Vec::new(),
        robot: RobotFile {
            urdf: "jaco.urdf".into(),
            base: [0.0, 0.0],
            yaw: 0.0,
            home: vec![0.0; 6],
            preferred: None,
            reach: 0.6,
            min_reach: 0.15,
            tool_frame: "tool".into(),
            link_radius: 0.045,
            fingertip_radius: 0.008,
            // Planning only: the gripper is never simulated, so one finger per side stands for any hand.
            gripper: GripperFile {
                approach_axis: [0.0, 0.0, 1.0],
                closing_axis: [1.0, 0.0, 0.0],
                open: vec![0.0],
                closed: vec![1.0],
                speed: 1.0,
                fingers: ["left", "right"]
                    .map(|side| FingerFile { joints: vec![format!("{side}_finger")], tip: format!("{side}_tip") })
                    .to_vec(),
            },
        },
        regions,
        objects,
        planner: Default::default(),
        controller: Default::default(),
        simulation: Default::default(),
        randomize: None,
    };
    Scene::from_file(file, path)
}

/// "Every object at its own label": `F(p0 & p1 & …)` with `p_i` = object `o_i` at label `l_{i+1}`.
pub fn shift_task(scene: &Scene) -> TaskSpec {
    let n = scene.objects().len();
    let names: Vec<String> = (0..n).map(|i| format!("p{i}")).collect();
    let formula_text = format!("F({})", names.join(" & "));
    let formula = ltl::parse_co_safe(&formula_text).expect("a conjunction of atoms under F is co-safe");
    let bindings: BTreeMap<String, Binding> =
        (0..n).map(|i| (names[i].clone(), Binding { object: format!("o{i}"), label: format!("l{}", i + 1) })).collect();
    TaskSpec {
        path: "synthetic".into(),
        name: format!("shift_{n}"),
        sentence: Some("put every object at its own label".into()),
        scene: None,
        formula_text,
        formula,
        bindings,
        digest: String::new(),
    }
}
