//! Interference: what a person (or bad luck) does to the world during an episode, to show and test that the
//! closed loop repairs it. Actions are counted over the whole episode, in the order the episode starts them
//! (a replan's new actions continue the count; a retried grasp keeps its number).

use super::ActionNumber;
use crate::scene::{ObjectId, RegionId, Scene};
use crate::task::{AbstractNode, Abstraction, Action, Location, Plan};

/// One kind of interference.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Interference {
    /// As the action starts, `object` slides by `delta` (m), at rest.
    Nudge { object: ObjectId, delta: [f64; 3] },
    /// As the action starts, a person sets `object` down upright, axis aligned, at the centre of `region`.
    Move { object: ObjectId, region: RegionId },
    /// The held cuboid slips from the gripper once the tool has covered `fraction` (between 0 and 1) of the way of
    /// the action's carrying phase, and falls wherever physics takes it.
    Drop { fraction: f64 },
    /// As the action starts, a person moves a cuboid that is not in the gripper to a free region it fits and
    /// that is clear of the hand, as `Move` does: pair `pick % n` of the `n` such (cuboid, region) pairs in the
    /// world as observed then (a batch's random interference; `pick` comes from the episode's seed).
    MoveAny { pick: u64 },
}

impl Interference {
    /// A drop halfway through the carry (`--drop N`).
    pub const HALFWAY_DROP: Interference = Interference::Drop { fraction: 0.5 };

    pub fn is_drop(&self) -> bool {
        matches!(self, Interference::Drop { .. })
    }
}

/// How much is known of the world when an interference happens, before the episode runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Foresight {
    /// No earlier interference: the world is the one the first plan expects.
    Predictable,
    /// An earlier interference may have changed the plan: only what holds in any world can be checked.
    AfterInterference,
}

/// An interference during one action.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Disturbance {
    /// The action it happens in.
    pub action: ActionNumber,
    pub interference: Interference,
}

impl Disturbance {
    /// "salad moved to cool", "meat slid by (0.030, 0.000, 0.000) m", "the held cuboid slips".
    pub fn describe(&self, scene: &Scene) -> String {
        match self.interference {
            Interference::Nudge { object, delta } if delta[0] == 0.0 && delta[1] == 0.0 && delta[2] != 0.0 => {
                format!("{} lifted by {:.3} m", scene.object(object).name, delta[2])
            }
            Interference::Nudge { object, delta } => {
                format!("{} slid by ({:.3}, {:.3}, {:.3}) m", scene.object(object).name, delta[0], delta[1], delta[2])
            }
            Interference::Move { object, region } => {
                format!("{} moved to {}", scene.object(object).name, scene.region(region).name)
            }
            Interference::Drop { fraction: 0.5 } => "the held cuboid slips".to_string(),
            Interference::Drop { fraction } => format!("the held cuboid slips at {fraction} of the carry"),
            Interference::MoveAny { .. } => "a person moves a cuboid to a free region".to_string(),
        }
    }

    /// What the disturbance was to do, for one that was skipped (said as an intention, not as an event): "move
    /// salad to cool", "slide meat by (0.030, 0.000, 0.000) m", "lift meat by 0.300 m", "let the held cuboid slip".
    pub fn intent(&self, scene: &Scene) -> String {
        match self.interference {
            Interference::Nudge { object, delta } if delta[0] == 0.0 && delta[1] == 0.0 && delta[2] != 0.0 => {
                format!("lift {} by {:.3} m", scene.object(object).name, delta[2])
            }
            Interference::Nudge { object, delta } => {
                format!("slide {} by ({:.3}, {:.3}, {:.3}) m", scene.object(object).name, delta[0], delta[1], delta[2])
            }
            Interference::Move { object, region } => {
                format!("move {} to {}", scene.object(object).name, scene.region(region).name)
            }
            Interference::Drop { fraction: 0.5 } => "let the held cuboid slip".to_string(),
            Interference::Drop { fraction } => format!("let the held cuboid slip at {fraction} of the carry"),
            Interference::MoveAny { .. } => "move a cuboid to a free region".to_string(),
        }
    }

    /// The checks of [`Disturbance::check`] that hold in any world, whatever the plan: a nudge is finite, upward or
    /// level, and smaller than the table; a moved object fits its region; a drop's fraction lies strictly between
    /// 0 and 1.
    pub fn check_values(&self, scene: &Scene) -> Result<(), String> {
        let table = &scene.table;
        match self.interference {
            Interference::Nudge { delta, .. } if delta.iter().any(|d| !d.is_finite()) => {
                Err("the displacement must be finite".into())
            }
            Interference::Nudge { delta, .. } if delta[2] < 0.0 => {
                Err("the displacement must not point down into the table".into())
            }
            Interference::Nudge { delta, .. }
                if delta[0].hypot(delta[1]).hypot(delta[2]) > table.size[0].hypot(table.size[1]) =>
            {
                Err("the displacement is larger than the table".into())
            }
            Interference::Drop { fraction } if !(fraction > 0.0 && fraction < 1.0) => {
                Err(format!("the fraction of the carry must lie between 0 and 1 (not {fraction})"))
            }
            Interference::Move { object, region } if !scene.object(object).fits(scene.region(region)) => {
                Err(format!("{} does not fit {}", scene.object(object).name, scene.region(region).name))
            }
            _ => Ok(()),
        }
    }

    /// Checks the disturbance before anything runs. Always: a nudge is finite, upward or level, and small
    /// enough to stay on the table; a moved object fits its region. When the world is `Predictable` (no earlier
    /// action was interfered with), also against `node`, the world the plan expects as the action starts (with any
    /// earlier interference of the same action applied; a move updates it): the action exists, a moved or nudged
    /// object is not held, a moved one goes to a free region, a nudged one stays on the table, a drop falls in a
    /// carry. Returns why not. At run time the world may differ (after a replan): an interference that no longer
    /// applies is skipped, with an event.
    pub fn check(&self, scene: &Scene, plan: &Plan, world: Foresight, node: &mut AbstractNode) -> Result<(), String> {
        self.check_values(scene)?;
        match self.interference {
            Interference::MoveAny { .. } => return Ok(()),
            _ if world == Foresight::AfterInterference => return Ok(()),
            _ => {}
        }
        let Some(planned) = plan.actions.get(self.action.index()) else {
            return Err(format!("the plan has actions 1 to {}", plan.actions.len()));
        };
        match self.interference {
            // Where the hand will be, and how low, is known only as it happens: that is checked at run time.
            Interference::Nudge { object, delta } => {
                let from = node.object_location(object).region().map(|r| scene.region(r).centre);
                nudge_blocker(scene, node.held, None, object, from, delta)?;
                // Every cuboid in a region lies upright, axis aligned, at its centre (the world the plan expects).
                let at = |o: ObjectId| {
                    node.object_location(o).region().map(|r| {
                        let c = scene.region(r).centre;
                        let size = scene.object(o).size;
                        ([c[0], c[1], scene.resting_height(o)], [size[0] / 2.0, size[1] / 2.0, size[2] / 2.0])
                    })
                };
                let others: Vec<(ObjectId, BoxAt)> = scene.object_ids().filter_map(|o| Some((o, at(o)?))).collect();
                match at(object) {
                    Some(here) => nudge_into_cuboid(scene, object, here, delta, &others),
                    None => Ok(()),
                }
            }
            Interference::Move { object, region } => {
                move_blocker(scene, node.held, |r| node.object_at(r), None, object, region)?;
                let mut locations = node.object_locations().to_vec();
                locations[object.index()] = Location::Region(region);
                *node = Abstraction::new(scene).node(node.action, node.end_effector, node.held, &locations);
                Ok(())
            }
            Interference::Drop { .. } => match planned.action {
                Action::Carry { .. } => Ok(()),
                other => Err(format!(
                    "action {} is `{}`, not a carry: only a held cuboid can slip",
                    self.action,
                    other.describe(scene)
                )),
            },
            Interference::MoveAny { .. } => Ok(()),
        }
    }
}

/// How deep a cuboid reaches into the hand where it lies (`now`) and where an interference would put it (`then`), in
/// metres, measured against the hand's colliders at run time ([`crate::sim::SimWorld::hand_overlap`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct HandOverlap {
    pub(crate) now: f64,
    pub(crate) then: f64,
}

impl HandOverlap {
    /// Contact noise: a cuboid set against the fingers touches them by about this much.
    const SLACK: f64 = 0.001;

    /// Would the interference set the cuboid into the hand: deeper, by more than contact noise, than it is in the
    /// hand already (a cuboid in the open hand may be pushed within it; `now` is 0 for one clear of it)?
    pub(crate) fn sets_into_hand(self) -> bool {
        self.then > self.now + Self::SLACK
    }
}

/// Why `object` cannot slide by `delta` when `held` is in the gripper, the object's centre lies at `from`
/// (horizontally; `None` when that is not known) and `hand` says how deep it would reach into the hand (`None` before the run).
pub(crate) fn nudge_blocker(
    scene: &Scene,
    held: Option<ObjectId>,
    hand: Option<HandOverlap>,
    object: ObjectId,
    from: Option<[f64; 2]>,
    delta: [f64; 3],
) -> Result<(), String> {
    let name = &scene.object(object).name;
    if held == Some(object) {
        return Err(format!("{name} is in the gripper then"));
    }
    let Some(from) = from else { return Ok(()) };
    if !scene.on_table([from[0] + delta[0], from[1] + delta[1]]) {
        Err(format!("{name} would leave the table"))
    } else if let Some(h) = hand.filter(|h| h.sets_into_hand()) {
        Err(format!("{name} would be pushed {:.0} mm into the hand", h.then * 1e3))
    } else {
        Ok(())
    }
}

/// A cuboid as an axis-aligned box: its centre and half extents (m), world axes.
pub(crate) type BoxAt = ([f64; 3], [f64; 3]);

/// The axis-aligned box of a cuboid lying as `lying` with its centre at `centre`.
pub(crate) fn box_at(centre: [f64; 3], lying: &crate::scene::LyingBox) -> BoxAt {
    let (c, s) = (lying.yaw.cos().abs(), lying.yaw.sin().abs());
    let [a, b] = lying.extents;
    (centre, [(c * a + s * b) / 2.0, (s * a + c * b) / 2.0, lying.height / 2.0])
}

/// Why `object`, its box `at` before the nudge, cannot slide by `delta`: it would end inside another cuboid's box
/// (deeper than contact noise, 1 mm, along every axis). `others` are the other cuboids' boxes.
pub(crate) fn nudge_into_cuboid(
    scene: &Scene,
    object: ObjectId,
    at: BoxAt,
    delta: [f64; 3],
    others: &[(ObjectId, BoxAt)],
) -> Result<(), String> {
    let (centre, half) = at;
    let to = [centre[0] + delta[0], centre[1] + delta[1], centre[2] + delta[2]];
    let inside = |(c, h): &BoxAt| (0..3).all(|k| (to[k] - c[k]).abs() < half[k] + h[k] - HandOverlap::SLACK);
    match others.iter().find(|(o, b)| *o != object && inside(b)) {
        Some((other, _)) => {
            Err(format!("{} would be pushed into {}", scene.object(object).name, scene.object(*other).name))
        }
        None => Ok(()),
    }
}

/// Why a person cannot set `object` down in `region` when `held` is in the gripper, `occupant(r)` lies in `r` and
/// `hand` says how deep it would reach into the hand there (`None` before the run).
pub(crate) fn move_blocker(
    scene: &Scene,
    held: Option<ObjectId>,
    occupant: impl Fn(RegionId) -> Option<ObjectId>,
    hand: Option<HandOverlap>,
    object: ObjectId,
    region: RegionId,
) -> Result<(), String> {
    let (o, r) = (scene.object(object), scene.region(region));
    if held == Some(object) {
        return Err(format!("{} is in the gripper then", o.name));
    }
    if !o.fits(r) {
        return Err(format!("{} does not fit {}", o.name, r.name));
    }
    match occupant(region) {
        Some(other) if other != object => Err(format!("{} is occupied by {} then", r.name, scene.object(other).name)),
        _ => match hand.filter(|h| h.sets_into_hand()) {
            Some(h) => Err(format!("it would be set {:.0} mm into the hand, in {} then", h.then * 1e3, r.name)),
            None => Ok(()),
        },
    }
}

/// Is the tool, horizontally, within `clearance` of the circle around `region`'s footprint?
fn near_hand(scene: &Scene, region: RegionId, tool: [f64; 3], clearance: f64) -> bool {
    let r = scene.region(region);
    let reach = r.size[0].hypot(r.size[1]) / 2.0 + clearance;
    (r.centre[0] - tool[0]).hypot(r.centre[1] - tool[1]) < reach
}

/// The move a `MoveAny { pick }` stands for when the world is `node`, `attached` is in the gripper and the tool is
/// at `tool`: pair `pick % n` of the `n` (cuboid, region) pairs, cuboids outer and regions inner in id order, that
/// [`move_blocker`] allows into a free region clear of the hand (its centre farther from the tool, horizontally,
/// than half its diagonal plus `clearance`: out of the fingers' reach). `None` when there is no such pair.
pub(crate) fn resolve_move_any(
    scene: &Scene,
    node: &AbstractNode,
    attached: Option<ObjectId>,
    tool: [f64; 3],
    clearance: f64,
    pick: u64,
) -> Option<Interference> {
    let pairs: Vec<Interference> = scene
        .object_ids()
        .flat_map(|object| scene.region_ids().map(move |region| (object, region)))
        .filter(|&(object, region)| {
            node.object_at(region).is_none()
                && !near_hand(scene, region, tool, clearance)
                && move_blocker(scene, attached, |r| node.object_at(r), None, object, region).is_ok()
        })
        .map(|(object, region)| Interference::Move { object, region })
        .collect();
    (!pairs.is_empty()).then(|| pairs[(pick % pairs.len() as u64) as usize])
}

/// Checks every disturbance of an episode (see [`Disturbance::check`]), those of the first interfered action in
/// order; the index of the first that fails, with why.
pub fn check_all(scene: &Scene, plan: &Plan, disturbances: &[Disturbance]) -> Result<(), (usize, String)> {
    let first =
        disturbances.iter().filter(|d| !matches!(d.interference, Interference::MoveAny { .. })).map(|d| d.action).min();
    let mut node = first.and_then(|a| plan.actions.get(a.index())).map(|a| plan.nodes[a.from].node);
    for (i, d) in disturbances.iter().enumerate() {
        let predictable = Some(d.action) == first && node.is_some();
        let world = if predictable { Foresight::Predictable } else { Foresight::AfterInterference };
        let mut scratch = node.unwrap_or_else(|| plan.nodes[0].node);
        d.check(scene, plan, world, &mut scratch).map_err(|reason| (i, reason))?;
        if predictable {
            node = Some(scratch);
        } else if Some(d.action) == first {
            // The action does not exist: say so.
            return Err((i, format!("the plan has actions 1 to {}", plan.actions.len())));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::episode::testkit::{BOOK, MEAT, SALAD, paper_scene, paper_scene_edited, region, task1};
    use crate::scene::synthetic;

    fn nudge(action: usize, object: ObjectId, delta: [f64; 3]) -> Disturbance {
        Disturbance { action: ActionNumber::from_index(action), interference: Interference::Nudge { object, delta } }
    }

    fn moved(action: usize, object: ObjectId, to: RegionId) -> Disturbance {
        Disturbance {
            action: ActionNumber::from_index(action),
            interference: Interference::Move { object, region: to },
        }
    }

    fn drop(action: usize) -> Disturbance {
        Disturbance { action: ActionNumber::from_index(action), interference: Interference::HALFWAY_DROP }
    }

    /// `d` checked against Task 1's plan, as the world it expects when the action starts (`Predictable`), and
    /// with nothing known (`AfterInterference`).
    fn check(scene: &Scene, d: Disturbance) -> [Result<(), String>; 2] {
        let (_, plan) = task1(scene);
        let mut node = plan.actions.get(d.action.index()).map_or(plan.nodes[0].node, |a| plan.nodes[a.from].node);
        [Foresight::Predictable, Foresight::AfterInterference].map(|world| d.check(scene, &plan, world, &mut node))
    }

    fn err(s: &str) -> Result<(), String> {
        Err(s.to_string())
    }

    #[test]
    fn every_disturbance_is_described_in_words() {
        let scene = paper_scene();
        assert_eq!(nudge(0, MEAT, [0.03, -0.001, 0.0]).describe(&scene), "meat slid by (0.030, -0.001, 0.000) m");
        // Straight up is a lift, not a slide.
        assert_eq!(nudge(0, MEAT, [0.0, 0.0, 0.3]).describe(&scene), "meat lifted by 0.300 m");
        assert_eq!(nudge(0, MEAT, [0.01, 0.0, 0.3]).describe(&scene), "meat slid by (0.010, 0.000, 0.300) m");
        assert_eq!(moved(0, SALAD, region(&scene, "cool")).describe(&scene), "salad moved to cool");
        assert_eq!(drop(0).describe(&scene), "the held cuboid slips");
        let early = Disturbance { interference: Interference::Drop { fraction: 0.25 }, ..drop(0) };
        assert_eq!(early.describe(&scene), "the held cuboid slips at 0.25 of the carry");
        let any = Disturbance { action: ActionNumber::from_index(0), interference: Interference::MoveAny { pick: 3 } };
        assert_eq!(any.describe(&scene), "a person moves a cuboid to a free region");
        // Skipped, each is said as what it was to do.
        let intents = [
            moved(0, SALAD, region(&scene, "cool")).intent(&scene),
            nudge(0, MEAT, [0.03, -0.001, 0.0]).intent(&scene),
            nudge(0, MEAT, [0.0, 0.0, 0.3]).intent(&scene),
            drop(0).intent(&scene),
            early.intent(&scene),
            any.intent(&scene),
        ];
        let expected = [
            "move salad to cool",
            "slide meat by (0.030, -0.001, 0.000) m",
            "lift meat by 0.300 m",
            "let the held cuboid slip",
            "let the held cuboid slip at 0.25 of the carry",
            "move a cuboid to a free region",
        ];
        assert_eq!(intents, expected);
    }

    #[test]
    fn a_nudge_must_be_finite_level_or_upward_and_smaller_than_the_table_in_any_world() {
        let scene = paper_scene();
        let always = |e: &str| [err(e), err(e)];
        // Task 1's action 1 moves to wait; the meat lies at prep, (0.35, -0.40).
        assert_eq!(check(&scene, nudge(0, MEAT, [f64::NAN, 0.0, 0.0])), always("the displacement must be finite"));
        assert_eq!(check(&scene, nudge(0, MEAT, [0.0, f64::INFINITY, 0.0])), always("the displacement must be finite"));
        assert_eq!(
            check(&scene, nudge(0, MEAT, [0.0, 0.0, -1e-6])),
            always("the displacement must not point down into the table")
        );
        assert_eq!(check(&scene, nudge(0, MEAT, [0.01, 0.02, 0.0])), [Ok(()), Ok(())]);
        assert_eq!(check(&scene, nudge(0, MEAT, [0.01, 0.02, 0.05])), [Ok(()), Ok(())]);
        // As large as the table's diagonal is allowed (only a predictable world then knows it leaves the table).
        let [x, y] = scene.table.size;
        assert_eq!(check(&scene, nudge(0, MEAT, [x, y, 0.0]))[1], Ok(()));
        assert_eq!(
            check(&scene, nudge(0, MEAT, [x, y * (1.0 + 1e-9), 0.0])),
            always("the displacement is larger than the table")
        );
    }

    #[test]
    fn a_nudge_in_a_predictable_world_must_keep_its_region_centre_on_the_table_and_not_touch_the_held_cuboid() {
        let scene = paper_scene();
        let leaves = err("meat would leave the table");
        // Off the far edge (x 0.80) one way, the right edge (y -0.70) the other; the opposite nudges stay on it.
        assert_eq!(check(&scene, nudge(0, MEAT, [0.5, 0.0, 0.0])), [leaves.clone(), Ok(())]);
        assert_eq!(check(&scene, nudge(0, MEAT, [-0.3, 0.0, 0.0])), [Ok(()), Ok(())]);
        // 0.5 m toward -x it would end in the pen (at -0.10, -0.40).
        assert_eq!(check(&scene, nudge(0, MEAT, [-0.5, 0.0, 0.0]))[0], err("meat would be pushed into pen"));
        assert_eq!(check(&scene, nudge(0, MEAT, [0.0, -0.35, 0.0])), [leaves, Ok(())]);
        assert_eq!(check(&scene, nudge(0, MEAT, [0.0, 0.35, 0.0])), [Ok(()), Ok(())]);
        // Action 3 carries the salad.
        assert_eq!(check(&scene, nudge(2, SALAD, [0.01, 0.0, 0.0])), [err("salad is in the gripper then"), Ok(())]);
        assert_eq!(check(&scene, nudge(2, MEAT, [0.01, 0.0, 0.0])), [Ok(()), Ok(())]);
    }

    #[test]
    fn a_nudge_into_another_cuboid_is_refused_in_a_predictable_world() {
        let scene = paper_scene();
        // The meat lies at prep (0.35, -0.40); the salad at wait (0.35, 0.40), 0.80 m along y.
        assert_eq!(check(&scene, nudge(0, MEAT, [0.0, 0.78, 0.0])), [err("meat would be pushed into salad"), Ok(())]);
        // Beside it (6.5 cm apart: the half widths add to 6.5 cm), over it, or just touching: allowed.
        assert_eq!(check(&scene, nudge(0, MEAT, [0.0, 0.735, 0.0])), [Ok(()), Ok(())]);
        assert_eq!(check(&scene, nudge(0, MEAT, [0.0, 0.78, 0.05])), [Ok(()), Ok(())]);
        assert_eq!(check(&scene, nudge(0, MEAT, [0.0, 0.7355, 0.0])), [Ok(()), Ok(())]);
        assert_eq!(check(&scene, nudge(0, MEAT, [0.0, 0.737, 0.0])), [err("meat would be pushed into salad"), Ok(())]);
    }

    #[test]
    fn the_box_of_a_turned_cuboid_covers_its_footprint() {
        let lying = crate::scene::LyingBox::upright([0.09, 0.06, 0.025], std::f64::consts::FRAC_PI_2);
        let (_, half) = box_at([0.0; 3], &lying);
        assert!((half[0] - 0.03).abs() < 1e-12 && (half[1] - 0.045).abs() < 1e-12 && half[2] == 0.0125, "{half:?}");
    }

    #[test]
    fn a_move_needs_a_region_the_cuboid_fits_that_is_free_then_and_a_cuboid_out_of_the_gripper() {
        let scene = paper_scene();
        let (cool, wait, prep) = (region(&scene, "cool"), region(&scene, "wait"), region(&scene, "prep"));
        assert_eq!(check(&scene, moved(0, MEAT, cool)), [Ok(()), Ok(())]);
        assert_eq!(check(&scene, moved(0, MEAT, prep)), [Ok(()), Ok(())], "back where it lies");
        assert_eq!(check(&scene, moved(0, MEAT, wait)), [err("wait is occupied by salad then"), Ok(())]);
        assert_eq!(check(&scene, moved(2, SALAD, cool)), [err("salad is in the gripper then"), Ok(())]);

        // The book region made smaller than the meat (6 cm): refused in any world.
        let small = paper_scene_edited(|t| {
            t.replace("centre = [-0.12, 0.40]\nsize = [0.12, 0.12]", "centre = [-0.12, 0.40]\nsize = [0.05, 0.05]")
        });
        let book_region = region(&small, "book");
        assert_eq!(
            check(&small, moved(0, MEAT, book_region)),
            [err("meat does not fit book"), err("meat does not fit book")]
        );
    }

    #[test]
    fn a_move_in_a_predictable_world_updates_the_world_the_next_check_sees() {
        let scene = paper_scene();
        let (_, plan) = task1(&scene);
        let cool = region(&scene, "cool");
        let mut node = plan.nodes[plan.actions[0].from].node;
        moved(0, MEAT, cool).check(&scene, &plan, Foresight::Predictable, &mut node).unwrap();
        assert_eq!(node.object_location(MEAT), Location::Region(cool));
        assert_eq!(node.object_location(SALAD), plan.nodes[0].node.object_location(SALAD));
        let mut unchanged = node;
        moved(0, SALAD, region(&scene, "heat"))
            .check(&scene, &plan, Foresight::AfterInterference, &mut unchanged)
            .unwrap();
        assert_eq!(unchanged, node, "nothing is known after an interference");
    }

    #[test]
    fn only_a_carry_can_drop_its_cuboid_and_only_actions_of_the_plan_can_be_interfered_with() {
        let scene = paper_scene();
        assert_eq!(check(&scene, drop(2)), [Ok(()), Ok(())]);
        assert_eq!(
            check(&scene, drop(1)),
            [err("action 2 is `grasp salad at wait`, not a carry: only a held cuboid can slip"), Ok(())]
        );
        assert_eq!(check(&scene, drop(15)), [err("the plan has actions 1 to 15"), Ok(())]);
        assert_eq!(check(&scene, nudge(15, MEAT, [0.01, 0.0, 0.0])), [err("the plan has actions 1 to 15"), Ok(())]);
        let any = Disturbance { action: ActionNumber::from_index(99), interference: Interference::MoveAny { pick: 0 } };
        assert_eq!(check(&scene, any), [Ok(()), Ok(())], "a random move is resolved when it happens");
    }

    #[test]
    fn the_blocker_of_a_move_names_the_held_cuboid_the_misfit_or_the_occupant() {
        let scene = paper_scene();
        let cool = region(&scene, "cool");
        let nobody = |_: RegionId| None;
        assert_eq!(move_blocker(&scene, None, nobody, None, MEAT, cool), Ok(()));
        assert_eq!(move_blocker(&scene, Some(MEAT), nobody, None, MEAT, cool), err("meat is in the gripper then"));
        assert_eq!(move_blocker(&scene, Some(BOOK), nobody, None, MEAT, cool), Ok(()));
        assert_eq!(
            move_blocker(&scene, None, |_| Some(SALAD), None, MEAT, cool),
            err("cool is occupied by salad then")
        );
        assert_eq!(move_blocker(&scene, None, |_| Some(MEAT), None, MEAT, cool), Ok(()));
        // Set 4 mm into the fingers it is blocked; against them (contact noise) or in an open hand it already
        // reaches into, it is not.
        let overlap = |now, then| Some(HandOverlap { now, then });
        let into = move_blocker(&scene, None, nobody, overlap(0.0, 0.004), MEAT, cool);
        assert_eq!(into, err("it would be set 4 mm into the hand, in cool then"));
        assert_eq!(move_blocker(&scene, None, nobody, overlap(0.0, 0.0008), MEAT, cool), Ok(()));
        assert_eq!(move_blocker(&scene, None, nobody, overlap(0.004, 0.0045), MEAT, cool), Ok(()));
        // A nudge is held to the same test where it ends.
        let from = Some([0.05, 0.45]);
        let pushed = nudge_blocker(&scene, None, overlap(0.0, 0.006), MEAT, from, [0.01, 0.06, 0.0]);
        assert_eq!(pushed, err("meat would be pushed 6 mm into the hand"));
        assert_eq!(nudge_blocker(&scene, None, overlap(0.0, 0.0), MEAT, from, [0.01, 0.06, 0.0]), Ok(()));
        assert_eq!(nudge_blocker(&scene, None, None, MEAT, from, [0.01, 0.06, 0.0]), Ok(()), "before the run");
        let small = paper_scene_edited(|t| {
            t.replace("centre = [0.05, 0.50]\nsize = [0.12, 0.12]", "centre = [0.05, 0.50]\nsize = [0.12, 0.05]")
        });
        assert_eq!(move_blocker(&small, None, nobody, None, MEAT, cool), err("meat does not fit cool"));
    }

    #[test]
    fn a_random_move_picks_among_the_free_regions_a_cuboid_out_of_the_gripper_fits_away_from_the_hand() {
        let scene = paper_scene();
        let start = Abstraction::new(&scene).start();
        let name = |m: Option<Interference>| match m {
            Some(Interference::Move { object, region }) => {
                format!("{} to {}", scene.object(object).name, scene.region(region).name)
            }
            other => format!("{other:?}"),
        };
        let all = |attached, tool, clearance| {
            (0..40)
                .map(|pick| name(resolve_move_any(&scene, &start, attached, tool, clearance, pick)))
                .collect::<Vec<_>>()
        };
        // At the transit point, every region is clear of the hand: the free ones are heat, cool, book and
        // pers_left, and every cuboid fits each.
        let transit = [0.3, 0.0, 0.95];
        let free = ["heat", "cool", "book", "pers_left"];
        let pairs: Vec<String> =
            ["meat", "salad", "book", "pen"].iter().flat_map(|o| free.map(|r| format!("{o} to {r}"))).collect();
        assert_eq!(all(None, transit, 0.1)[..16], pairs[..]);
        assert_eq!(all(None, transit, 0.1)[16..32], pairs[..], "the pick wraps around");
        assert_eq!(all(Some(MEAT), transit, 0.1)[..12], pairs[4..]);
        // Over cool (centre 0.05, 0.50): cool is too near the hand, by any clearance; 0.25 m away more regions are.
        let over_cool = all(None, [0.05, 0.5, 0.9], 0.0);
        assert!(over_cool[..12].iter().all(|p| !p.ends_with("to cool")), "{over_cool:?}");
        assert_eq!(over_cool[12], over_cool[0]);
        // 0.227 m from book's centre and 0.25 m from cool's (both half diagonals 0.085 m): with 0.16 m of
        // clearance book is too near the hand and cool is not; with 0.17 m both are.
        assert_eq!(all(None, [0.05, 0.25, 0.9], 0.16)[..3], ["meat to heat", "meat to cool", "meat to pers_left"]);
        assert_eq!(all(None, [0.05, 0.25, 0.9], 0.17)[..2], ["meat to heat", "meat to pers_left"]);
        // A book region smaller than any cuboid takes none.
        let small = paper_scene_edited(|t| {
            t.replace("centre = [-0.12, 0.40]\nsize = [0.12, 0.12]", "centre = [-0.12, 0.40]\nsize = [0.05, 0.05]")
        });
        let start = Abstraction::new(&small).start();
        let picks: Vec<_> = (0..12).map(|pick| resolve_move_any(&small, &start, None, transit, 0.1, pick)).collect();
        assert!(
            picks
                .iter()
                .all(|m| matches!(m, Some(Interference::Move { region, .. }) if small.region(*region).name != "book"))
        );
        // The only cuboid in the gripper: no move.
        let one = synthetic::scene(1, 2).unwrap();
        let first = Abstraction::new(&one).start();
        assert_eq!(resolve_move_any(&one, &first, Some(ObjectId(0)), transit, 0.1, 3), None);
        assert!(resolve_move_any(&one, &first, None, [0.0, 0.0, 1.0], 0.0, 3).is_some());
    }

    #[test]
    fn check_all_checks_the_first_interfered_action_in_order_and_later_ones_in_any_world() {
        let scene = paper_scene();
        let (_, plan) = task1(&scene);
        let (cool, heat) = (region(&scene, "cool"), region(&scene, "heat"));
        let any = |action| Disturbance {
            action: ActionNumber::from_index(action),
            interference: Interference::MoveAny { pick: 1 },
        };
        assert_eq!(check_all(&scene, &plan, &[]), Ok(()));
        assert_eq!(check_all(&scene, &plan, &[nudge(0, MEAT, [0.01, 0.0, 0.0]), drop(4)]), Ok(()));
        assert_eq!(
            check_all(&scene, &plan, &[any(5), drop(0)]),
            Err((1, "action 1 is `move to wait`, not a carry: only a held cuboid can slip".into()))
        );
        assert_eq!(check_all(&scene, &plan, &[drop(2), any(0)]), Ok(()));
        // Two moves in one action: the second sees the first's result.
        assert_eq!(
            check_all(&scene, &plan, &[moved(0, MEAT, cool), moved(0, BOOK, cool)]),
            Err((1, "cool is occupied by meat then".into()))
        );
        assert_eq!(check_all(&scene, &plan, &[moved(0, MEAT, cool), moved(0, BOOK, heat)]), Ok(()));
        // Later actions: only what holds in any world.
        assert_eq!(check_all(&scene, &plan, &[moved(0, MEAT, cool), moved(3, BOOK, cool)]), Ok(()));
        assert_eq!(
            check_all(&scene, &plan, &[moved(0, MEAT, cool), nudge(3, BOOK, [0.0, 0.0, -0.1])]),
            Err((1, "the displacement must not point down into the table".into()))
        );
        assert_eq!(check_all(&scene, &plan, &[drop(15)]), Err((0, "the plan has actions 1 to 15".into())));
        assert_eq!(check_all(&scene, &plan, &[drop(15), drop(2)]), Ok(()), "a replan may make the plan longer");
    }
}
