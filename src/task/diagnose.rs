//! Why no plan exists: a cheap analysis run only when the product search comes back empty, to name the likely
//! cause in the error rather than only what was explored.
//!
//! The relaxation: any arrangement of the objects is reachable from any other (a person could set them down so),
//! where an arrangement puts every object in a region it fits (at most one object per region) or one object in the
//! gripper. A letter of the DFA is *possible* when some arrangement makes exactly its propositions true; per object
//! that is a choice among the locations whose propositions about that object are the letter's (a proposition is
//! about one object), so a letter is possible iff a bipartite matching places every object (Kuhn's augmenting
//! paths). If no accepting DFA state is reachable from the start's state through possible letters, the task asks
//! for an arrangement the scene cannot hold; among the impossible letters that would lead on toward acceptance,
//! the one with the fewest propositions is explained: one object at two labels at once, an object no region of its
//! label fits, or more objects wanted at a label than the scene has regions with that label. When an accepting
//! state is reachable through possible letters, the cause lies in what the relaxation leaves out (the order of the
//! moves, objects that cannot be grasped) and no reason is given.

use crate::ltl::{Dfa, Letter, StateId};
use crate::scene::{LabelId, ObjectId, RegionId, Scene};

/// The likely reason no plan reaches acceptance from DFA state `from`, if the relaxation finds one. `bits[o][r]` is
/// the letter's bits that hold when object `o` lies in region `r` (the search's labeller).
pub(crate) fn no_plan_reason(scene: &Scene, bits: &[Vec<u32>], dfa: &Dfa, from: StateId) -> Option<String> {
    let letters = dfa.letter_count();
    let objects: Vec<ObjectId> = scene.object_ids().collect();
    // The propositions about each object.
    let about: Vec<u32> = bits.iter().map(|per_region| per_region.iter().fold(0, |a, b| a | b)).collect();
    let possible: Vec<bool> = (0..letters as u32).map(|l| arrangement(scene, bits, &about, &objects, l)).collect();
    let mut reached = vec![false; dfa.state_count()];
    reached[from.index()] = true;
    let mut queue = vec![from];
    while let Some(z) = queue.pop() {
        if dfa.is_accepting(z) {
            return None;
        }
        for l in (0..letters as u32).filter(|&l| possible[l as usize]) {
            let next = dfa.step(z, Letter(l));
            if !std::mem::replace(&mut reached[next.index()], true) {
                queue.push(next);
            }
        }
    }
    // The impossible letters that would take a reached state on toward acceptance: the smallest is explained.
    let (possible, reached) = (&possible, &reached);
    let wanted = (0..dfa.state_count() as u32).map(StateId).filter(|z| reached[z.index()]).flat_map(|z| {
        (0..letters as u32).filter(move |&l| {
            let next = dfa.step(z, Letter(l));
            !possible[l as usize] && !reached[next.index()] && dfa.distance_to_accepting(next).is_some()
        })
    });
    let letter = wanted.min_by_key(|&l| (l.count_ones(), l))?;
    Some(explain(scene, bits, dfa, letter))
}

/// Is there an arrangement whose letter is exactly `letter`?
fn arrangement(scene: &Scene, bits: &[Vec<u32>], about: &[u32], objects: &[ObjectId], letter: u32) -> bool {
    // Locations: the regions, then the gripper (holding at most one object, where no proposition holds).
    let gripper = scene.regions().len();
    let allowed: Vec<Vec<usize>> = objects
        .iter()
        .map(|&o| {
            let want = letter & about[o.index()];
            let mut places: Vec<usize> = (scene.region_ids())
                .filter(|&r| bits[o.index()][r.index()] == want && fits(scene, o, r))
                .map(|r| r.index())
                .collect();
            if want == 0 {
                places.push(gripper);
            }
            places
        })
        .collect();
    let mut holder: Vec<Option<usize>> = vec![None; gripper + 1];
    (0..objects.len()).all(|o| augment(o, &allowed, &mut holder, &mut vec![false; gripper + 1]))
}

/// Kuhn's augmenting path for object `o`.
fn augment(o: usize, allowed: &[Vec<usize>], holder: &mut [Option<usize>], seen: &mut [bool]) -> bool {
    for &place in &allowed[o] {
        if std::mem::replace(&mut seen[place], true) {
            continue;
        }
        if holder[place].is_none_or(|other| augment(other, allowed, holder, seen)) {
            holder[place] = Some(o);
            return true;
        }
    }
    false
}

/// The object fits the region, or starts there (the planner places objects only where they fit).
fn fits(scene: &Scene, o: ObjectId, r: RegionId) -> bool {
    let object = scene.object(o);
    object.start == r || object.fits(scene.region(r))
}

/// Why no arrangement gives `letter`, in the scene's names.
fn explain(scene: &Scene, bits: &[Vec<u32>], dfa: &Dfa, letter: u32) -> String {
    let names = dfa.names(Letter(letter));
    let at_once = format!("`{}`", names.join(" & "));
    // Each wanted proposition as (object, label).
    let mut wanted: Vec<(ObjectId, LabelId, &str)> = Vec::new();
    for (i, name) in dfa.propositions().iter().enumerate().filter(|&(i, _)| letter >> i & 1 == 1) {
        for o in scene.object_ids() {
            if let Some(r) = scene.region_ids().find(|r| bits[o.index()][r.index()] >> i & 1 == 1) {
                wanted.push((o, scene.region(r).label, name.as_str()));
            }
        }
    }
    let object_name = |o: ObjectId| scene.object(o).name.as_str();
    let label_name = |l: LabelId| scene.label_name(l);
    // One object at two labels.
    for (k, &(o, l, p)) in wanted.iter().enumerate() {
        if let Some(&(_, other, q)) = wanted[k + 1..].iter().find(|&&(o2, l2, _)| o2 == o && l2 != l) {
            return format!(
                "the task needs the {} at `{}` and at `{}` at once (`{p}` and `{q}`), and no region has both labels",
                object_name(o),
                label_name(l),
                label_name(other)
            );
        }
    }
    let regions_labelled = |l: LabelId| scene.region_ids().filter(move |&r| scene.region(r).label == l);
    // An object that no region of its label fits.
    for &(o, l, p) in &wanted {
        if !regions_labelled(l).any(|r| fits(scene, o, r)) {
            let size = scene.object(o).size;
            return format!(
                "the task needs the {} at `{}` (`{p}`), but no region labelled `{}` fits its {:.3} x {:.3} m footprint",
                object_name(o),
                label_name(l),
                label_name(l),
                size[0],
                size[1]
            );
        }
    }
    // More objects wanted at a label than it has regions.
    for label in (0..scene.labels().len()).map(|i| LabelId(i as u8)) {
        let mut objects: Vec<ObjectId> = wanted.iter().filter(|w| w.1 == label).map(|w| w.0).collect();
        objects.sort();
        objects.dedup();
        let regions: Vec<&str> = regions_labelled(label).map(|r| scene.region(r).name.as_str()).collect();
        if objects.len() > regions.len() {
            let listed: Vec<&str> = objects.iter().map(|&o| object_name(o)).collect();
            return format!(
                "the task needs {} at `{}` at once ({at_once}), but the scene has {} labelled `{}` ({})",
                and_list(&listed),
                label_name(label),
                count(regions.len(), "region"),
                label_name(label),
                regions.join(", ")
            );
        }
    }
    format!("the task needs {at_once} at once, and the scene's regions cannot hold the objects so")
}

/// `the meat, the salad and the book`.
fn and_list(names: &[&str]) -> String {
    let the: Vec<String> = names.iter().map(|n| format!("the {n}")).collect();
    match the.split_last() {
        Some((last, rest)) if !rest.is_empty() => format!("{} and {last}", rest.join(", ")),
        _ => the.join(""),
    }
}

/// `1 region`, `2 regions`.
fn count(n: usize, noun: &str) -> String {
    if n == 1 { format!("1 {noun}") } else { format!("{n} {noun}s") }
}
