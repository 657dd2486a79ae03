//! What a run touched (issue 10): the deepest interpenetration of the hand (or the cuboid it holds) with anything
//! else, every new contact with a cuboid the current action is not about, how far any cuboid moved that no action
//! moved (a knocked object), and how far a held cuboid slipped in the hand.
//!
//! **Which cuboids an action is about**: the one it grasps, carries or places, and for a move the one lying where
//! the hand goes (the next grasp's). Each cuboid has a reference position: where it started, where a person put it
//! (an interference), or where it came to rest after the last action about it (taken when the next action starts,
//! so a placed cuboid's settling is not a knock). A cuboid that is not held and not about the current action is
//! knocked by its distance from that reference.

use crate::scene::ObjectId;
use crate::sim::{Body, HandPart, Observation};

/// The contact figures of a run (the report's `contacts`).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ContactReport {
    /// Deepest interpenetration between the hand or the held cuboid and any other body (m).
    pub max_penetration_m: f64,
    /// How many times the hand or the held cuboid began touching a cuboid its action was not about.
    pub unplanned_touches: usize,
    /// Largest displacement of a cuboid that no action moved (m).
    pub max_knock_m: f64,
    /// The cuboid that moved `max_knock_m`, when one moved at all.
    pub knocked_object: Option<String>,
    /// Largest movement of a held cuboid relative to the hand since its grasp (m).
    pub max_grasp_slip_m: f64,
}

/// A contact the action did not ask for, as it began.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NewTouch {
    pub part: HandPart,
    pub object: ObjectId,
}

/// The running bookkeeping behind a [`ContactReport`].
pub struct ContactWatch {
    reference: Vec<[f64; 3]>,
    about: Vec<ObjectId>,
    /// Unplanned (part, cuboid) pairs touching at the last tick.
    touching: Vec<(HandPart, ObjectId)>,
    /// The first knock past the limit: object, displacement (m).
    knocked: Option<(ObjectId, f64)>,
    /// The largest displacement at the last tick (m).
    current: f64,
    limit: f64,
    report: ContactReport,
}

impl ContactWatch {
    /// Every cuboid's reference is where it lies in `first`; a knock beyond `limit` (m) is remembered.
    pub fn new(first: &Observation, limit: f64) -> ContactWatch {
        ContactWatch {
            reference: first.objects.iter().map(|p| p.position).collect(),
            about: Vec::new(),
            touching: Vec::new(),
            knocked: None,
            current: 0.0,
            limit,
            report: ContactReport::default(),
        }
    }

    /// A new action starts, about `about`: the cuboids the last action was about are rebased where they rest.
    pub fn start_action(&mut self, about: Vec<ObjectId>, now: &Observation) {
        for o in std::mem::replace(&mut self.about, about) {
            self.rebase(o, now);
        }
    }

    /// A person (or a test) put `object` where it is in `now`.
    pub fn rebase(&mut self, object: ObjectId, now: &Observation) {
        self.reference[object.index()] = now.objects[object.index()].position;
    }

    /// One tick's observation; returns the unplanned touches that began in it.
    pub fn observe(&mut self, obs: &Observation, names: impl Fn(ObjectId) -> String) -> Vec<NewTouch> {
        let r = &mut self.report;
        r.max_grasp_slip_m = r.max_grasp_slip_m.max(obs.held_slip);
        for t in &obs.touches {
            r.max_penetration_m = r.max_penetration_m.max(t.depth);
        }
        let unplanned: Vec<(HandPart, ObjectId)> = obs
            .touches
            .iter()
            .filter_map(|t| match t.other {
                Body::Object(o) if !self.about.contains(&o) => Some((t.part, o)),
                _ => None,
            })
            .collect();
        let new: Vec<NewTouch> = unplanned
            .iter()
            .filter(|pair| !self.touching.contains(pair))
            .map(|&(part, object)| NewTouch { part, object })
            .collect();
        r.unplanned_touches += new.len();
        self.touching = unplanned;
        self.current = 0.0;
        for (i, pose) in obs.objects.iter().enumerate() {
            let o = ObjectId(i as u8);
            if obs.attached == Some(o) || self.about.contains(&o) {
                continue;
            }
            let d = distance(pose.position, self.reference[i]);
            self.current = self.current.max(d);
            if d > r.max_knock_m {
                r.max_knock_m = d;
                r.knocked_object = Some(names(o));
            }
            if d > self.limit && self.knocked.is_none() {
                self.knocked = Some((o, d));
            }
        }
        new
    }

    /// The first cuboid knocked beyond the limit, and by how much (m).
    pub fn knocked(&self) -> Option<(ObjectId, f64)> {
        self.knocked
    }

    /// The largest displacement of a cuboid no action moved, at the last tick (m).
    pub fn current_knock(&self) -> f64 {
        self.current
    }

    pub fn report(&self) -> &ContactReport {
        &self.report
    }
}

fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// "palm", "finger 2" or "the held pen".
pub fn part_name(part: HandPart, names: impl Fn(ObjectId) -> String) -> String {
    match part {
        HandPart::Palm => "palm".into(),
        HandPart::Finger(f) => format!("finger {}", f + 1),
        HandPart::Held(o) => format!("the held {}", names(o)),
    }
}
