//! Interference: what a person (or bad luck) does to the world during an episode, to show and test that the
//! closed loop repairs it. Actions are counted over the whole episode, in the order the episode starts them
//! (a replan's new actions continue the count; a retried grasp keeps its number).

use crate::scene::{ObjectId, RegionId, Scene};
use crate::task::{Action, Plan};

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
        }
    }

    /// Checks the disturbance before anything runs. Always: a nudge is finite, a moved object fits its region.
    /// When the world is `Predictable` at the action (no earlier interference can have changed the plan), also
    /// against what the plan expects then: the action exists, a moved object is not held and its region is free,
    /// a drop falls in a carry. Returns why not. At run time the world may differ (after a replan): an
    /// interference that no longer applies is skipped, with an event.
    pub fn check(&self, scene: &Scene, plan: &Plan, world: Foresight) -> Result<(), String> {
        match self.interference {
            Interference::Nudge { delta, .. } if delta.iter().any(|d| !d.is_finite()) => {
                return Err("the displacement must be finite".into());
            }
            Interference::Move { object, region } if !scene.object(object).fits(scene.region(region)) => {
                return Err(format!("{} does not fit {}", scene.object(object).name, scene.region(region).name));
            }
            _ if world == Foresight::AfterInterference => return Ok(()),
            _ => {}
        }
        let Some(planned) = plan.actions.get(self.action) else {
            return Err(format!("the plan has actions 1 to {}", plan.actions.len()));
        };
        let node = &plan.nodes[planned.from].node;
        match self.interference {
            Interference::Nudge { .. } => Ok(()),
            Interference::Move { object, region } => {
                move_blocker(scene, node.held, |r| node.object_at(r), object, region)
            }
            Interference::Drop => match planned.action {
                Action::Carry { .. } => Ok(()),
                other => Err(format!(
                    "action {} is `{}`, not a carry: only a held cuboid can slip",
                    self.action + 1,
                    other.describe(scene)
                )),
            },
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

/// Checks every disturbance of an episode (see [`Disturbance::check`]); the index of the first that fails, with
/// why.
pub fn check_all(scene: &Scene, plan: &Plan, disturbances: &[Disturbance]) -> Result<(), (usize, String)> {
    let first = disturbances.iter().map(|d| d.action).min();
    for (i, d) in disturbances.iter().enumerate() {
        let world = if Some(d.action) == first { Foresight::Predictable } else { Foresight::AfterInterference };
        d.check(scene, plan, world).map_err(|reason| (i, reason))?;
    }
    Ok(())
}
