//! Fixtures of the episode's unit tests: the paper's scene and Task 1, and observations made by hand.

use std::path::Path;

use crate::ltl::{Dfa, TranslateOptions};
use crate::scene::{LyingBox, ObjectId, ObjectPose, RegionId, Scene, TaskSpec};
use crate::sim::{Observation, Support};
use crate::task::{self, Plan, PlanOptions};

pub const MEAT: ObjectId = ObjectId(0);
pub const SALAD: ObjectId = ObjectId(1);
pub const BOOK: ObjectId = ObjectId(2);
pub const PEN: ObjectId = ObjectId(3);

const PAPER_SCENE: &str = include_str!("../../scenes/assistive_table.toml");

/// The paper's scene (`scenes/assistive_table.toml`).
pub fn paper_scene() -> Scene {
    paper_scene_edited(|text| text.to_string())
}

/// The paper's scene with its text changed by `edit` first.
pub fn paper_scene_edited(edit: impl Fn(&str) -> String) -> Scene {
    Scene::parse(&edit(PAPER_SCENE), Path::new("scenes/assistive_table.toml")).expect("the paper's scene loads")
}

pub fn region(scene: &Scene, name: &str) -> RegionId {
    scene.find_region(name).expect("a region of the paper's scene")
}

/// The paper's Task 1 on `scene`: its DFA and its plan (15 actions: move to wait, grasp salad at wait, carry salad to
/// pers_left, …).
pub fn task1(scene: &Scene) -> (Dfa, Plan) {
    let task = TaskSpec::parse(include_str!("../../specs/task1.toml"), Path::new("specs/task1.toml")).unwrap();
    let bindings = scene.bind(&task).unwrap();
    let dfa = Dfa::translate(&task.formula, &TranslateOptions::default()).unwrap();
    let plan = task::plan(scene, &bindings, &dfa, &PlanOptions::default()).unwrap();
    (dfa, plan)
}

/// Every object at rest, upright and axis aligned at the centre of its start region; nothing held or touched.
pub fn at_rest(scene: &Scene) -> Observation {
    let n = scene.objects().len();
    let objects = scene
        .object_ids()
        .map(|o| {
            let c = scene.region(scene.object(o).start).centre;
            ObjectPose { position: [c[0], c[1], scene.resting_height(o)], yaw: 0.0 }
        })
        .collect();
    Observation {
        time: 0.0,
        q: Vec::new(),
        q_dot: Vec::new(),
        objects,
        object_speeds: vec![0.0; n],
        object_boxes: scene.objects().iter().map(|o| LyingBox::upright(o.size, 0.0)).collect(),
        object_contacts: vec![vec![Support::Table]; n],
        attached: None,
        held_slip: 0.0,
        touches: Vec::new(),
        gripper_settled: true,
    }
}

/// A successful report whose objects ended as `objects` (name, region, position); every other field empty.
pub fn report_ending(objects: &[(&str, Option<&str>, [f64; 3])]) -> super::EpisodeReport {
    super::EpisodeReport {
        success: true,
        accepted: true,
        failure: None,
        actions: Vec::new(),
        replans: Vec::new(),
        interferences: Vec::new(),
        observed_trace: Vec::new(),
        dfa_states: Vec::new(),
        final_objects: objects
            .iter()
            .map(|&(name, region, position)| super::FinalObject {
                name: name.into(),
                region: region.map(str::to_string),
                held: false,
                position,
                yaw: 0.0,
            })
            .collect(),
        min_constraint_distance_m: 0.0,
        contacts: super::ContactReport::default(),
        qp: super::QpStats::default(),
        sim_time_s: 0.0,
    }
}
