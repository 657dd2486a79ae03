//! What a run touched (issue 10): the deepest interpenetration of the hand (or the cuboid it holds) with anything
//! else, every new contact with a cuboid the current action is not about, how far any cuboid moved that no action
//! moved (a knocked object), and how far a held cuboid slipped in the hand.
//!
//! **Which cuboids an action is about**: the one it grasps, carries or places, and for a move the one lying where
//! the hand goes (the next grasp's). Each cuboid has a reference position: where it started, or where it came to
//! rest after the last action about it or after a person moved it (taken when the next action starts, so neither a
//! placed cuboid's settling nor a lifted one's fall is a knock). A cuboid that is not held and not about the
//! current action is knocked by its distance from that reference.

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
    /// The cuboid that moved `max_knock_m`, once that is at least [`KNOCK_NOISE_M`] (less is the physics settling,
    /// not a knock).
    pub knocked_object: Option<String>,
    /// Largest movement of a held cuboid relative to the hand since its grasp (m).
    pub max_grasp_slip_m: f64,
}

/// How far a cuboid no action moved may drift while the physics settles (0.5 mm, the bound the outcome checks of
/// `tests/outcomes.sh` allow): below it a knock names no cuboid (the paper runs' largest is about 0.01 mm).
pub const KNOCK_NOISE_M: f64 = 0.0005;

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

    /// A person (or a test) moved `object`: it is not watched for knocks until the next action starts, and its
    /// reference is then where it came to rest (a cuboid set down or lifted starts at rest; it may still fall).
    pub fn moved_by_person(&mut self, object: ObjectId) {
        if !self.about.contains(&object) {
            self.about.push(object);
        }
    }

    fn rebase(&mut self, object: ObjectId, now: &Observation) {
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
        // The cuboid knocked farthest beyond the limit this tick (the first tick to have one fails the action).
        let mut worst: Option<(ObjectId, f64)> = None;
        for (i, pose) in obs.objects.iter().enumerate() {
            let o = ObjectId(i as u8);
            if obs.attached == Some(o) || self.about.contains(&o) {
                continue;
            }
            let d = distance(pose.position, self.reference[i]);
            self.current = self.current.max(d);
            if d > r.max_knock_m {
                r.max_knock_m = d;
                r.knocked_object = (d >= KNOCK_NOISE_M).then(|| names(o));
            }
            if d > self.limit && worst.is_none_or(|(_, w)| d > w) {
                worst = Some((o, d));
            }
        }
        self.knocked = self.knocked.or(worst);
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

/// Euclidean distance (m).
pub(super) fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::episode::testkit::{BOOK, MEAT, PEN, SALAD, at_rest, paper_scene};
    use crate::sim::Touch;

    fn name(o: ObjectId) -> String {
        ["meat", "salad", "book", "pen"][o.index()].to_string()
    }

    fn touch(part: HandPart, other: Body, depth: f64) -> Touch {
        Touch { part, other, depth }
    }

    #[test]
    fn distances_are_euclidean_and_parts_are_named() {
        assert_eq!(distance([1.0, 2.0, 3.0], [4.0, 6.0, 15.0]), 13.0);
        assert_eq!(distance([4.0, 6.0, 15.0], [1.0, 2.0, 3.0]), 13.0);
        assert_eq!(part_name(HandPart::Palm, name), "palm");
        assert_eq!(part_name(HandPart::Finger(1), name), "finger 2");
        assert_eq!(part_name(HandPart::Held(PEN), name), "the held pen");
    }

    #[test]
    fn a_touch_the_action_is_not_about_counts_once_as_it_begins_and_depth_and_slip_keep_their_maxima() {
        let scene = paper_scene();
        let mut obs = at_rest(&scene);
        let mut watch = ContactWatch::new(&obs, 0.02);
        watch.start_action(vec![MEAT], &obs);
        obs.touches = vec![
            touch(HandPart::Palm, Body::Object(BOOK), 0.001),
            touch(HandPart::Finger(0), Body::Object(MEAT), 0.004),
            touch(HandPart::Finger(1), Body::Table, 0.002),
        ];
        obs.held_slip = 0.003;
        assert_eq!(watch.observe(&obs, name), [NewTouch { part: HandPart::Palm, object: BOOK }]);
        obs.touches[1].depth = 0.0;
        obs.held_slip = 0.001;
        obs.touches.push(touch(HandPart::Finger(2), Body::Object(BOOK), 0.0));
        assert_eq!(
            watch.observe(&obs, name),
            [NewTouch { part: HandPart::Finger(2), object: BOOK }],
            "the palm still touches"
        );
        obs.touches.clear();
        assert!(watch.observe(&obs, name).is_empty());
        obs.touches = vec![touch(HandPart::Held(MEAT), Body::Object(SALAD), 0.0)];
        assert_eq!(watch.observe(&obs, name), [NewTouch { part: HandPart::Held(MEAT), object: SALAD }]);
        let r = watch.report();
        assert_eq!((r.unplanned_touches, r.max_penetration_m, r.max_grasp_slip_m), (3, 0.004, 0.003));
        assert_eq!((r.max_knock_m, r.knocked_object.clone()), (0.0, None));
        assert_eq!((watch.knocked(), watch.current_knock()), (None, 0.0));
    }

    #[test]
    fn a_drift_below_the_settling_noise_is_measured_but_names_no_knocked_cuboid() {
        let scene = paper_scene();
        let mut obs = at_rest(&scene);
        let mut watch = ContactWatch::new(&obs, 0.01);
        obs.objects[BOOK.index()].position[0] += 9e-6;
        watch.observe(&obs, name);
        assert_eq!((watch.report().max_knock_m > 8e-6, watch.report().knocked_object.clone()), (true, None));
        obs.objects[BOOK.index()].position[0] += KNOCK_NOISE_M;
        watch.observe(&obs, name);
        assert_eq!(watch.report().knocked_object.as_deref(), Some("book"));
    }

    #[test]
    fn a_cuboid_no_action_moved_is_knocked_by_its_distance_from_its_reference_and_past_the_limit_remembered() {
        let scene = paper_scene();
        let mut obs = at_rest(&scene);
        let mut watch = ContactWatch::new(&obs, 0.25);
        watch.start_action(vec![MEAT], &obs);
        // The meat the action is about and a held salad may move; the book and the pen may not.
        obs.objects[MEAT.index()].position[0] += 0.3;
        obs.objects[SALAD.index()].position[2] += 0.3;
        obs.attached = Some(SALAD);
        watch.observe(&obs, name);
        assert_eq!((watch.knocked(), watch.current_knock(), watch.report().knocked_object.clone()), (None, 0.0, None));

        // The book and the pen knocked the same distance, exactly the limit (0.5 + 0.25 is exact in binary).
        let (book, pen) = (BOOK.index(), PEN.index());
        obs.objects[book].position = [0.5, 0.0, 1.0];
        obs.objects[pen].position = [0.5, 0.0, 1.0];
        let mut watch = ContactWatch::new(&obs, 0.25);
        obs.objects[book].position[0] = 0.75;
        obs.objects[pen].position[0] = 0.75;
        watch.observe(&obs, name);
        assert_eq!((watch.knocked(), watch.current_knock()), (None, 0.25));
        assert_eq!((watch.report().max_knock_m, watch.report().knocked_object.as_deref()), (0.25, Some("book")));
        obs.objects[pen].position[0] = 0.875;
        watch.observe(&obs, name);
        assert_eq!((watch.knocked(), watch.current_knock()), (Some((PEN, 0.375)), 0.375));
        assert_eq!(watch.report().knocked_object.as_deref(), Some("pen"));
        // Back in place: the current knock drops, the maximum and the first knock stay.
        obs.objects[pen].position[0] = 0.5;
        obs.objects[book].position[0] = 1.5;
        watch.observe(&obs, name);
        assert_eq!((watch.knocked(), watch.current_knock()), (Some((PEN, 0.375)), 1.0));
        obs.objects[book].position[0] = 0.5;
        watch.observe(&obs, name);
        assert_eq!(watch.current_knock(), 0.0);
        assert_eq!((watch.report().max_knock_m, watch.report().knocked_object.as_deref()), (1.0, Some("book")));
        // Two past the limit in one tick: the farther is the knock (the failure and `knocked_object` agree).
        let mut watch = ContactWatch::new(&obs, 0.25);
        obs.objects[book].position[0] = 0.875;
        obs.objects[pen].position[0] = 1.0;
        watch.observe(&obs, name);
        assert_eq!(watch.knocked(), Some((PEN, 0.5)));
        assert_eq!(watch.report().knocked_object.as_deref(), Some("pen"));
    }

    #[test]
    fn a_cuboid_is_rebased_where_it_rests_when_the_next_action_starts_or_a_person_puts_it_down() {
        let scene = paper_scene();
        let mut obs = at_rest(&scene);
        let mut watch = ContactWatch::new(&obs, 0.01);
        watch.start_action(vec![MEAT], &obs);
        obs.objects[MEAT.index()].position[0] += 0.2; // carried and placed
        watch.observe(&obs, name);
        watch.start_action(vec![SALAD], &obs);
        watch.observe(&obs, name);
        assert_eq!((watch.knocked(), watch.current_knock()), (None, 0.0), "the meat rests where it was placed");
        obs.objects[BOOK.index()].position[1] += 0.1; // a person moves the book; it falls 1 cm
        watch.moved_by_person(BOOK);
        watch.moved_by_person(BOOK);
        watch.observe(&obs, name);
        obs.objects[BOOK.index()].position[2] -= 0.01;
        watch.observe(&obs, name);
        assert_eq!((watch.knocked(), watch.current_knock()), (None, 0.0));
        watch.start_action(vec![PEN], &obs);
        obs.objects[BOOK.index()].position[2] -= 0.005;
        watch.observe(&obs, name);
        assert!((watch.current_knock() - 0.005).abs() < 1e-12, "knocked from where it came to rest");
        obs.objects[BOOK.index()].position[2] += 0.005;
        obs.objects[MEAT.index()].position[0] += 0.02;
        watch.observe(&obs, name);
        assert_eq!(watch.knocked().map(|(o, _)| o), Some(MEAT), "no longer about the action, the meat is knocked");
    }
}
