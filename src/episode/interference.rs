//! Interference: what a person (or bad luck) does to the world during an episode, to show and test that the
//! closed loop repairs it. Actions are counted over the whole episode, in the order the episode starts them
//! (a replan's new actions continue the count; a retried grasp keeps its number).

use crate::scene::{ObjectId, RegionId, Scene};
use crate::task::{AbstractNode, Abstraction, Action, Location, Plan};

/// One kind of interference.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Interference {
    /// As the action starts, `object` slides by `delta` (m), at rest.
    Nudge { object: ObjectId, delta: [f64; 3] },
    /// As the action starts, a person sets `object` down upright, axis aligned, at the centre of `region`.
    Move { object: ObjectId, region: RegionId },
    /// The held cuboid slips from the gripper halfway through the action's carrying phase and falls wherever
    /// physics takes it.
    Drop,
    /// As the action starts, a person moves a cuboid that is not in the gripper to a free region it fits and
    /// that is clear of the hand, as `Move` does: pair `pick % n` of the `n` such (cuboid, region) pairs in the
    /// world as observed then (a batch's random interference; `pick` comes from the episode's seed).
    MoveAny { pick: u64 },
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
    /// The action it happens in: 0 for the first action the episode starts.
    pub action: usize,
    pub interference: Interference,
}

impl Disturbance {
    /// "salad moved to cool", "meat slid by (0.030, 0.000, 0.000) m", "the held cuboid slips".
    pub fn describe(&self, scene: &Scene) -> String {
        match self.interference {
            Interference::Nudge { object, delta } => {
                format!("{} slid by ({:.3}, {:.3}, {:.3}) m", scene.object(object).name, delta[0], delta[1], delta[2])
            }
            Interference::Move { object, region } => {
                format!("{} moved to {}", scene.object(object).name, scene.region(region).name)
            }
            Interference::Drop => "the held cuboid slips".to_string(),
            Interference::MoveAny { .. } => "a person moves a cuboid to a free region".to_string(),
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
        let table = &scene.table;
        match self.interference {
            Interference::Nudge { delta, .. } if delta.iter().any(|d| !d.is_finite()) => {
                return Err("the displacement must be finite".into());
            }
            Interference::Nudge { delta, .. } if delta[2] < 0.0 => {
                return Err("the displacement must not point down into the table".into());
            }
            Interference::Nudge { delta, .. } if delta[0].hypot(delta[1]) > table.size[0].hypot(table.size[1]) => {
                return Err("the displacement is larger than the table".into());
            }
            Interference::Move { object, region } if !scene.object(object).fits(scene.region(region)) => {
                return Err(format!("{} does not fit {}", scene.object(object).name, scene.region(region).name));
            }
            Interference::MoveAny { .. } => return Ok(()),
            _ if world == Foresight::AfterInterference => return Ok(()),
            _ => {}
        }
        let Some(planned) = plan.actions.get(self.action) else {
            return Err(format!("the plan has actions 1 to {}", plan.actions.len()));
        };
        match self.interference {
            Interference::Nudge { object, delta } => {
                if node.held == Some(object) {
                    return Err(format!("{} is in the gripper then", scene.object(object).name));
                }
                let Location::Region(r) = node.object_location(object) else { return Ok(()) };
                let c = scene.region(r).centre;
                if !scene.on_table([c[0] + delta[0], c[1] + delta[1]]) {
                    return Err(format!("{} would leave the table", scene.object(object).name));
                }
                Ok(())
            }
            Interference::Move { object, region } => {
                move_blocker(scene, node.held, |r| node.object_at(r), object, region)?;
                let mut locations = node.object_locations().to_vec();
                locations[object.index()] = Location::Region(region);
                *node = Abstraction::new(scene).node(node.action, node.end_effector, node.held, &locations);
                Ok(())
            }
            Interference::Drop => match planned.action {
                Action::Carry { .. } => Ok(()),
                other => Err(format!(
                    "action {} is `{}`, not a carry: only a held cuboid can slip",
                    self.action + 1,
                    other.describe(scene)
                )),
            },
            Interference::MoveAny { .. } => Ok(()),
        }
    }
}

/// Why a person cannot set `object` down in `region` when `held` is in the gripper and `occupant(r)` lies in `r`.
pub(crate) fn move_blocker(
    scene: &Scene,
    held: Option<ObjectId>,
    occupant: impl Fn(RegionId) -> Option<ObjectId>,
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
        _ => Ok(()),
    }
}

/// Checks every disturbance of an episode (see [`Disturbance::check`]), those of the first interfered action in
/// order; the index of the first that fails, with why.
pub fn check_all(scene: &Scene, plan: &Plan, disturbances: &[Disturbance]) -> Result<(), (usize, String)> {
    let first =
        disturbances.iter().filter(|d| !matches!(d.interference, Interference::MoveAny { .. })).map(|d| d.action).min();
    let mut node = first.and_then(|a| plan.actions.get(a)).map(|a| plan.nodes[a.from].node);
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
