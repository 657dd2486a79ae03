//! The planner: the paper's tasks on the paper's scene, lazy search against a brute-force product, unsatisfiable
//! tasks and bad scenes.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use ltl_twin::ltl::{self, Dfa, Letter, StateId, TranslateOptions};
use ltl_twin::scene::{self, Binding, ObjectId, Scene, TaskBindings, TaskSpec, synthetic};
use ltl_twin::task::{self, AbstractNode, Abstraction, Action, Location, PlanOptions, Search, Spot};
use petgraph::graph::{Graph, NodeIndex};
use proptest::prelude::*;

use super::strategies::{ATOMS, co_safe_formula};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn paper(task: &str) -> (TaskSpec, Scene, TaskBindings, Dfa) {
    let task = TaskSpec::load(&root().join(task)).unwrap();
    let scene = Scene::load(task.scene.as_ref().unwrap()).unwrap();
    let bindings = scene.bind(&task).unwrap();
    let dfa = Dfa::translate(&task.formula, &TranslateOptions::default()).unwrap();
    (task, scene, bindings, dfa)
}

fn plan_with(scene: &Scene, bindings: &TaskBindings, dfa: &Dfa, search: Search) -> Result<task::Plan, task::Error> {
    task::plan(scene, bindings, dfa, &PlanOptions::with(search))
}

#[test]
fn both_paper_tasks_get_verified_plans_of_equal_cost_from_dijkstra_and_a_star() {
    for file in ["specs/task1.toml", "specs/task2.toml"] {
        let (task, scene, bindings, dfa) = paper(file);
        let dijkstra = plan_with(&scene, &bindings, &dfa, Search::Dijkstra).unwrap();
        let astar = plan_with(&scene, &bindings, &dfa, Search::AStar).unwrap();
        for plan in [&dijkstra, &astar] {
            assert_eq!(task::verify(&scene, &bindings, &task.formula, plan), Ok(()), "{file}");
            assert!(dfa.is_accepting(plan.nodes.last().unwrap().dfa_state));
        }
        assert!((dijkstra.cost - astar.cost).abs() < 1e-9, "{file}: {} vs {}", dijkstra.cost, astar.cost);
        assert!(astar.stats.product_nodes_generated < dijkstra.stats.product_nodes_generated);
    }
}

#[test]
fn task_one_clears_a_person_area_once_the_salad_is_served() {
    let (_, scene, bindings, dfa) = paper("specs/task1.toml");
    let plan = plan_with(&scene, &bindings, &dfa, Search::Dijkstra).unwrap();
    let pers = scene.find_label("pers").unwrap();
    let salad = scene.find_object("salad").unwrap();
    let is_pers = |l: Location| l.region().is_some_and(|r| scene.region(r).label == pers);
    let served = plan.nodes.iter().position(|n| is_pers(n.node.object_location(salad))).expect("the salad is served");
    let both_full = |n: &AbstractNode| {
        scene.region_ids().filter(|&r| scene.region(r).label == pers).all(|r| n.object_at(r).is_some())
    };
    assert!(both_full(&plan.nodes[served].node), "serving the salad fills both person areas");
    let cleared = plan.nodes[served..].iter().any(|n| !both_full(&n.node));
    assert!(cleared, "a person area is cleared afterwards so that the meat can be served");
}

#[test]
fn actions_read_as_the_paper_describes_them() {
    let (_, scene, bindings, dfa) = paper("specs/task2.toml");
    let plan = plan_with(&scene, &bindings, &dfa, Search::AStar).unwrap();
    let text: Vec<String> = plan.actions.iter().map(|a| a.action.describe(&scene)).collect();
    assert_eq!(
        &text[..4],
        ["move to pers_right", "grasp book at pers_right", "carry book to book", "place book at book"]
    );
    // Actions tile the node path.
    assert_eq!(plan.actions.first().unwrap().from, 0);
    assert_eq!(plan.actions.last().unwrap().to, plan.nodes.len() - 1);
    assert!(plan.actions.windows(2).all(|w| w[0].to == w[1].from));
    assert!(plan.actions.iter().all(|a| !matches!(a.action, Action::Move { to: Location::Transit })));
}

#[test]
fn the_paper_abstraction_has_the_40_656_nodes_the_readme_states() {
    let (_, scene, ..) = paper("specs/task1.toml");
    assert_eq!(Abstraction::new(&scene).reachable_node_count(usize::MAX), Some(40_656));
    assert_eq!(Abstraction::new(&scene).reachable_node_count(40_655), None, "one node past the budget");
}

#[test]
fn task_one_costs_what_its_legs_add_up_to_by_hand() {
    // From scenes/assistive_table.toml, written out here so that a wrong travel function cannot pass: the transit
    // point (0.30, 0.0) at 0.20 m above the table, and the region centres on the table top.
    let leg = |x: f64, y: f64| ((x - 0.30f64).powi(2) + y.powi(2) + 0.20f64.powi(2)).sqrt();
    let (wait, pers, prep, heat) = (leg(0.35, 0.40), leg(0.58, 0.12), leg(0.35, -0.40), leg(0.05, -0.50));
    // transit→wait, wait→pers_left, pers_left→pers_right, pers_right→wait, wait→prep, prep→heat, heat→pers_right
    // (each via transit: two legs), four grasps and four places at 0.05.
    let by_hand = wait
        + (wait + pers)
        + (pers + pers)
        + (pers + wait)
        + (wait + prep)
        + (prep + heat)
        + (heat + pers)
        + 8.0 * 0.05;
    let (_, scene, bindings, dfa) = paper("specs/task1.toml");
    for search in [Search::Dijkstra, Search::AStar] {
        let plan = plan_with(&scene, &bindings, &dfa, search).unwrap();
        assert!((plan.cost - by_hand).abs() < 1e-9, "{search:?}: {} vs {by_hand}", plan.cost);
    }
    assert!((by_hand - 6.110).abs() < 5e-4, "the README's figure: {by_hand}");
}

#[test]
fn the_verifier_rejects_every_kind_of_corrupted_plan() {
    use task::VerifyError;
    let (task, scene, bindings, dfa) = paper("specs/task1.toml");
    let plan = plan_with(&scene, &bindings, &dfa, Search::AStar).unwrap();
    let verify = |p: &task::Plan| task::verify(&scene, &bindings, &task.formula, p);
    assert_eq!(verify(&plan), Ok(()));
    let corrupt = |f: &dyn Fn(&mut task::Plan)| {
        let mut p = plan.clone();
        f(&mut p);
        verify(&p)
    };
    assert_eq!(corrupt(&|p| p.nodes.clear()), Err(VerifyError::Empty));
    assert_eq!(corrupt(&|p| drop(p.nodes.remove(0))), Err(VerifyError::WrongStart));
    assert!(matches!(corrupt(&|p| drop(p.nodes.remove(3))), Err(VerifyError::BadStep { .. })));
    assert!(matches!(
        corrupt(&|p| p.nodes[5].label.push("p_mp".into())),
        Err(VerifyError::WrongLabel { index: 5, .. })
    ));
    assert!(matches!(corrupt(&|p| p.cost += 0.01), Err(VerifyError::CostMismatch { .. })));
    // The tolerance is relative: 3e-9 on a cost of 6.1 is rounding, not a wrong cost.
    assert_eq!(corrupt(&|p| p.cost += 3e-9), Ok(()));
    // Cut short: every step legal and the cost right, but the trace does not satisfy the formula.
    let cut = corrupt(&|p| {
        p.nodes.truncate(10);
        p.cost = p.costs[9];
    });
    assert_eq!(cut, Err(VerifyError::NotSatisfied));
    // Two objects in one region: the node itself is invalid.
    let (salad, book) = (scene.find_object("salad").unwrap(), scene.find_object("book").unwrap());
    let shared = corrupt(&|p| {
        let n = &p.nodes[1].node;
        let mut locations = n.object_locations().to_vec();
        locations[salad.index()] = locations[book.index()];
        p.nodes[1].node = Abstraction::new(&scene).node(n.action, n.end_effector, n.held, &locations);
    });
    assert!(
        matches!(&shared, Err(VerifyError::BadNode { index: 1, reason }) if reason.contains("share")),
        "{shared:?}"
    );
}

#[test]
fn two_objects_that_must_share_a_single_region_label_have_no_plan() {
    let (_, scene, ..) = paper("specs/task1.toml");
    let text = "formula = \"F(p_mh & p_sh)\"\n[propositions]\np_mh = { object = \"meat\", label = \"heat\" }\n\
                p_sh = { object = \"salad\", label = \"heat\" }\n";
    let task = TaskSpec::parse(text, Path::new("unsat.toml")).unwrap();
    let bindings = scene.bind(&task).unwrap();
    let dfa = Dfa::translate(&task.formula, &TranslateOptions::default()).unwrap();
    for search in [Search::Dijkstra, Search::AStar] {
        let err = plan_with(&scene, &bindings, &dfa, search).unwrap_err();
        let task::Error::NoPlan { explored, .. } = err else { panic!("{err:?}") };
        assert!(explored > 10_000, "the whole reachable product is explored: {explored}");
        assert!(err.to_string().starts_with("no plan: ") && err.to_string().contains("explored"), "{err}");
    }
}

#[test]
fn no_plan_names_the_likely_reason_when_the_scene_cannot_hold_what_the_task_asks() {
    let (_, scene, ..) = paper("specs/task1.toml");
    let text = std::fs::read_to_string(root().join("scenes/assistive_table.toml")).unwrap();
    // The book 13 cm long: it fits the person areas (14 cm) and no other region (12 cm).
    let long_book = text.replace("size = [0.09, 0.06, 0.025]", "size = [0.13, 0.06, 0.025]");
    let long_book = Scene::parse(&long_book, &root().join("scenes/long_book.toml")).unwrap();
    let bind = |p: &str| {
        let [name, object, label] = p.split(':').collect::<Vec<_>>()[..] else { panic!("{p}") };
        format!("{name} = {{ object = \"{object}\", label = \"{label}\" }}\n")
    };
    for (scene, formula, props, reason) in [
        (
            &scene,
            "F(p_mp & p_sp & p_bp)",
            &["p_mp:meat:pers", "p_sp:salad:pers", "p_bp:book:pers"][..],
            Some(
                "the task needs the meat, the salad and the book at `pers` at once (`p_mp & p_sp & p_bp`), but the \
                 scene has 2 regions labelled `pers` (pers_left, pers_right)",
            ),
        ),
        (
            &scene,
            "F p_sh & F(p_mh & X F(p_mh & p_sh))",
            &["p_mh:meat:heat", "p_sh:salad:heat"],
            Some("the task needs the meat and the salad at `heat` at once (`p_sh & p_mh`), but the scene has 1 region"),
        ),
        (
            &scene,
            "F(a & b)",
            &["a:meat:heat", "b:meat:pers"],
            Some(
                "the task needs the meat at `heat` and at `pers` at once (`a` and `b`), and no region has both labels",
            ),
        ),
        (
            &long_book,
            "F p_bh",
            &["p_bh:book:heat"],
            Some("the task needs the book at `heat` (`p_bh`), but no region labelled `heat` fits its 0.130 x 0.060 m"),
        ),
        // Every letter is possible; the order is not (the node after the start is a move, where the meat is
        // still at prep): no reason is made up.
        (&scene, "X p_mh", &["p_mh:meat:heat"], None),
    ] {
        let props: String = props.iter().map(|p| bind(p)).collect();
        let text = format!("formula = \"{formula}\"\n[propositions]\n{props}");
        let task = TaskSpec::parse(&text, Path::new("unsat.toml")).unwrap();
        let bindings = scene.bind(&task).unwrap();
        let dfa = Dfa::translate(&task.formula, &TranslateOptions::default()).unwrap();
        let err = plan_with(scene, &bindings, &dfa, Search::AStar).unwrap_err();
        let task::Error::NoPlan { reason: got, .. } = &err else { panic!("{formula}: {err:?}") };
        match reason {
            Some(reason) => {
                assert!(got.as_deref().is_some_and(|g| g.starts_with(reason)), "{formula}: {err}");
                assert!(err.to_string().starts_with(&format!("no plan: {reason}")), "{err}");
                assert!(err.to_string().ends_with(" product nodes)"), "{err}");
            }
            None => {
                assert_eq!(got, &None, "{formula}: {err}");
                assert!(err.to_string().contains("no reachable state of the scene satisfies the task"), "{err}");
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------------------------
// Lazy search against brute force on small generated scenes.

/// Regions on an arc with the given label indices, `objects` cuboids starting in the first regions.
fn small_scene(labels: &[usize], objects: usize) -> Scene {
    synthetic::scene_with_labels(labels, objects).unwrap()
}

/// The letter of a node, recomputed from the scene (not the planner's labeller).
fn letter_of(scene: &Scene, bindings: &TaskBindings, dfa: &Dfa, node: &AbstractNode) -> Letter {
    let holds = |name: &String| {
        let p = bindings.get(name).unwrap();
        node.object_location(p.object).region().is_some_and(|r| scene.region(r).label == p.label)
    };
    Letter(dfa.propositions().iter().enumerate().filter(|(_, p)| holds(p)).map(|(i, _)| 1 << i).sum())
}

/// Cheapest accepting cost in the explicitly built product, by petgraph's Dijkstra.
fn brute_force_cost(scene: &Scene, bindings: &TaskBindings, dfa: &Dfa) -> Option<f64> {
    let abstraction = Abstraction::new(scene);
    let start = abstraction.start();
    let z0 = dfa.step(dfa.start(), letter_of(scene, bindings, dfa, &start));
    brute_force_cost_from(&abstraction, bindings, dfa, start, z0)
}

/// Cheapest accepting cost from `(start, z0)` in the explicitly built product of `abstraction` (spots and all).
fn brute_force_cost_from(
    abstraction: &Abstraction,
    bindings: &TaskBindings,
    dfa: &Dfa,
    start: AbstractNode,
    z0: StateId,
) -> Option<f64> {
    let scene = abstraction.scene();
    let mut graph: Graph<(AbstractNode, StateId), f64> = Graph::new();
    let mut index: HashMap<(AbstractNode, StateId), NodeIndex> = HashMap::new();
    let mut id = |graph: &mut Graph<_, _>, key| *index.entry(key).or_insert_with(|| graph.add_node(key));
    let mut abstract_nodes = vec![start];
    let mut seen = std::collections::HashSet::from([start]);
    let mut successors = Vec::new();
    while let Some(u) = abstract_nodes.pop() {
        successors.clear();
        abstraction.successors(&u, &mut successors);
        for &(v, cost) in &successors {
            for z in 0..dfa.state_count() as u32 {
                let z = StateId(z);
                let from = id(&mut graph, (u, z));
                let to = id(&mut graph, (v, dfa.step(z, letter_of(scene, bindings, dfa, &v))));
                graph.add_edge(from, to, cost);
            }
            if seen.insert(v) {
                abstract_nodes.push(v);
            }
        }
    }
    let start = id(&mut graph, (start, z0));
    let costs = petgraph::algo::dijkstra(&graph, start, None, |e| *e.weight());
    costs.iter().filter(|(n, _)| dfa.is_accepting(graph[**n].1)).map(|(_, c)| *c).min_by(f64::total_cmp)
}

/// The names of a letter's propositions.
fn names(dfa: &Dfa, letter: Letter) -> Vec<String> {
    dfa.propositions().iter().enumerate().filter(|(i, _)| letter.contains(*i)).map(|(_, p)| p.clone()).collect()
}

/// A mid-task start: where a walk through the product leads, the labels read before it and the DFA state.
struct MidTask<'a> {
    abstraction: Abstraction<'a>,
    node: AbstractNode,
    history: Vec<Vec<String>>,
    z: StateId,
}

/// Walks the product from the scene's start, taking successor `choice % n` at each step and stopping short of
/// the rejecting sink and of acceptance; then, if `spot` names an object lying in a region, moves it to a spot of
/// its own off the regions (graspable or not), as an observation of a fallen cuboid would.
fn mid_task<'a>(
    scene: &'a Scene,
    bindings: &TaskBindings,
    dfa: &Dfa,
    choices: &[usize],
    spot: Option<(usize, bool)>,
) -> MidTask<'a> {
    let plain = Abstraction::new(scene);
    let letter = |n: &AbstractNode| letter_of(scene, bindings, dfa, n);
    let mut node = plain.start();
    let mut before = dfa.start();
    let mut history = Vec::new();
    let mut successors = Vec::new();
    for &choice in choices {
        successors.clear();
        plain.successors(&node, &mut successors);
        let (next, _) = successors[choice % successors.len()];
        let z = dfa.step(before, letter(&node));
        let z_next = dfa.step(z, letter(&next));
        if dfa.distance_to_accepting(z_next).is_none_or(|d| d == 0) {
            break;
        }
        history.push(names(dfa, letter(&node)));
        before = z;
        node = next;
    }
    let mut spots = vec![None; scene.objects().len()];
    let mut locations = node.object_locations().to_vec();
    let mut end_effector = node.end_effector;
    if let Some((o, graspable)) = spot.map(|(o, g)| (o % scene.objects().len(), g))
        && locations[o].region().is_some()
    {
        spots[o] = Some(Spot { centre: [0.02 * o as f64, -0.3], graspable });
        if end_effector == locations[o] {
            end_effector = Location::Transit;
        }
        locations[o] = Location::Spot(ObjectId(o as u8));
    }
    let abstraction = Abstraction::with_spots(scene, &spots);
    let node = abstraction.node(node.action, end_effector, node.held, &locations);
    let z = dfa.step(before, letter(&node));
    MidTask { abstraction, node, history, z }
}

/// A task over the scene's objects `o0…` and labels, binding each of [`ATOMS`] as `atom_bindings` says.
fn random_task(
    scene: &Scene,
    formula: ltl::Formula,
    atom_bindings: &[(usize, usize)],
) -> (TaskSpec, TaskBindings, Dfa) {
    let used: Vec<String> = scene.labels().to_vec();
    let bindings_file = ATOMS
        .iter()
        .zip(atom_bindings)
        .map(|(a, &(o, l))| (a.to_string(), Binding { object: format!("o{o}"), label: used[l % used.len()].clone() }))
        .collect();
    let formula = ltl::CoSafe::new(formula).unwrap();
    let task = TaskSpec::in_memory("random", formula, bindings_file);
    let bindings = scene.bind(&task).unwrap();
    let dfa = Dfa::translate(&task.formula, &TranslateOptions::default()).unwrap();
    (task, bindings, dfa)
}

/// xorshift64 from `seed`: a fixed, reproducible sequence of walks.
fn xorshift(mut seed: u64) -> impl FnMut() -> u64 {
    move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        seed
    }
}

#[test]
fn plans_from_random_mid_task_states_of_the_paper_scene_are_verified_and_equally_cheap_from_both_searches() {
    let mut next = xorshift(0x9e37_79b9_7f4a_7c15);
    let mut checked = 0;
    for file in ["specs/task1.toml", "specs/task2.toml"] {
        let (task, scene, bindings, dfa) = paper(file);
        for _ in 0..40 {
            let choices: Vec<usize> = (0..(next() % 30) as usize).map(|_| next() as usize).collect();
            let spot = next().is_multiple_of(3).then(|| ((next() % 4) as usize, next().is_multiple_of(2)));
            let start = mid_task(&scene, &bindings, &dfa, &choices, spot);
            if dfa.is_accepting(start.z) {
                continue;
            }
            let from = task::Start { node: start.node, dfa_state: start.z };
            let plan = |search| task::plan_from(&start.abstraction, &bindings, &dfa, from, &PlanOptions::with(search));
            match (plan(Search::Dijkstra), plan(Search::AStar)) {
                (Ok(d), Ok(a)) => {
                    assert!((d.cost - a.cost).abs() < 1e-9, "{file}: {} vs {}", d.cost, a.cost);
                    for p in [&d, &a] {
                        let verdict = task::verify_from(
                            &start.abstraction,
                            &bindings,
                            &task.formula,
                            &start.node,
                            &start.history,
                            p,
                        );
                        assert_eq!(verdict, Ok(()), "{file} from {:?}", start.node);
                    }
                    checked += 1;
                }
                (Err(task::Error::NoPlan { .. }), Err(task::Error::NoPlan { .. })) => {}
                (d, a) => panic!("{file}: Dijkstra {d:?}, A* {a:?}"),
            }
        }
    }
    assert!(checked >= 60, "{checked} mid-task plans checked");
}

#[test]
fn a_heuristic_kept_across_the_replans_of_an_episode_finds_the_plans_a_fresh_one_finds() {
    let mut next = xorshift(0x2545_f491_4f6c_dd1d);
    for file in ["specs/task1.toml", "specs/task2.toml"] {
        let (_, scene, bindings, dfa) = paper(file);
        // One cache for every start, as one episode keeps it; starts with spots change the shortest leg.
        let mut cache = task::HeuristicCache::default();
        for _ in 0..30 {
            let choices: Vec<usize> = (0..(next() % 30) as usize).map(|_| next() as usize).collect();
            let spot = next().is_multiple_of(2).then(|| ((next() % 4) as usize, next().is_multiple_of(2)));
            let start = mid_task(&scene, &bindings, &dfa, &choices, spot);
            let from = task::Start { node: start.node, dfa_state: start.z };
            let options = PlanOptions::with(Search::AStar);
            let fresh = task::plan_from(&start.abstraction, &bindings, &dfa, from, &options);
            let kept = task::plan_from_with(&start.abstraction, &bindings, &dfa, from, &options, &mut cache);
            match (fresh, kept) {
                (Ok(f), Ok(k)) => {
                    assert!((f.cost - k.cost).abs() < 1e-9, "{file}: {} vs {}", f.cost, k.cost);
                    assert_eq!(f.actions, k.actions, "{file} from {:?}", start.node);
                }
                (Err(task::Error::NoPlan { .. }), Err(task::Error::NoPlan { .. })) => {}
                (f, k) => panic!("{file}: fresh {f:?}, kept {k:?}"),
            }
        }
    }
}

fn small_problem() -> impl Strategy<Value = (Vec<usize>, usize, ltl::Formula, Vec<(usize, usize)>)> {
    (3..=6usize, 1..=4usize).prop_filter("fewer objects than regions", |(r, o)| o < r).prop_flat_map(
        |(regions, objects)| {
            (
                proptest::collection::vec(0..3usize, regions),
                Just(objects),
                co_safe_formula(),
                proptest::collection::vec((0..objects, 0..3usize), ATOMS.len()),
            )
        },
    )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn plans_from_mid_task_states_cost_what_brute_force_costs_and_pass_the_verifier(
        (labels, objects, formula, atom_bindings) in small_problem(),
        choices in proptest::collection::vec(0..64usize, 0..14),
        spot in proptest::option::of((0..3usize, any::<bool>())),
    ) {
        let scene = small_scene(&labels, objects);
        let (task, bindings, dfa) = random_task(&scene, formula, &atom_bindings);
        let start = mid_task(&scene, &bindings, &dfa, &choices, spot);
        prop_assume!(!dfa.is_accepting(start.z) && dfa.distance_to_accepting(start.z).is_some());
        let expected = brute_force_cost_from(&start.abstraction, &bindings, &dfa, start.node, start.z);
        for search in [Search::Dijkstra, Search::AStar] {
            let from = task::Start { node: start.node, dfa_state: start.z };
            match (task::plan_from(&start.abstraction, &bindings, &dfa, from, &PlanOptions::with(search)), expected) {
                (Ok(plan), Some(cost)) => {
                    prop_assert!((plan.cost - cost).abs() < 1e-9, "{search:?}: {} vs brute force {cost}", plan.cost);
                    let verdict = task::verify_from(&start.abstraction, &bindings, &task.formula, &start.node, &start.history, &plan);
                    prop_assert_eq!(verdict, Ok(()));
                }
                (Err(task::Error::NoPlan { .. }), None) => {}
                (got, expected) => prop_assert!(false, "{search:?}: {got:?} but brute force says {expected:?}"),
            }
        }
    }

    #[test]
    fn lazy_dijkstra_and_a_star_cost_what_a_brute_force_product_search_costs(
        (labels, objects, formula, atom_bindings) in small_problem()
    ) {
        let scene = small_scene(&labels, objects);
        let (task, bindings, dfa) = random_task(&scene, formula, &atom_bindings);
        let expected = brute_force_cost(&scene, &bindings, &dfa);
        prop_assume!(expected != Some(0.0), "a task met at the start tests nothing here");
        for search in [Search::Dijkstra, Search::AStar] {
            match (plan_with(&scene, &bindings, &dfa, search), expected) {
                (Ok(plan), Some(cost)) => {
                    prop_assert!((plan.cost - cost).abs() < 1e-9, "{search:?}: {} vs brute force {cost}", plan.cost);
                    prop_assert_eq!(task::verify(&scene, &bindings, &task.formula, &plan), Ok(()));
                }
                (Err(task::Error::NoPlan { .. }), None) => {}
                (got, expected) => prop_assert!(false, "{search:?}: {got:?} but brute force says {expected:?}"),
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------------------------
// Bad scenes.

fn paper_scene_text() -> String {
    std::fs::read_to_string(root().join("scenes/assistive_table.toml")).unwrap()
}

fn scene_error(edit: impl Fn(String) -> String) -> scene::Error {
    let text = edit(paper_scene_text());
    Scene::parse(&text, &root().join("scenes/bad.toml")).expect_err("the edited scene is bad")
}

#[test]
fn every_bad_scene_is_refused_with_its_own_error_naming_the_file() {
    let cases: Vec<(&str, scene::Error)> = vec![
        ("unknown start region", scene_error(|t| t.replace("start = \"prep\"", "start = \"kitchen\""))),
        ("two objects in one region", scene_error(|t| t.replace("start = \"wait\"", "start = \"prep\""))),
        ("object too large", scene_error(|t| t.replace("size = [0.06, 0.06, 0.04]", "size = [0.20, 0.06, 0.04]"))),
        ("overlapping regions", scene_error(|t| t.replace("centre = [0.05, -0.50]", "centre = [0.30, -0.40]"))),
        ("out of reach", scene_error(|t| t.replace("centre = [0.58, 0.12]", "centre = [0.62, 0.40]"))),
        ("malformed TOML", scene_error(|t| t.replace("[table]", "[table"))),
        ("unknown field", scene_error(|t| t.replace("mass = 0.15", "weight = 0.15"))),
        ("bad colour", scene_error(|t| t.replace("\"#404040\"", "\"grey\""))),
    ];
    for (what, err) in &cases {
        let message = err.to_string();
        assert!(message.contains("bad.toml"), "{what}: {message}");
    }
    let kinds: Vec<bool> = vec![
        matches!(&cases[0].1, scene::Error::UnknownRegion { name, .. } if name == "kitchen"),
        matches!(&cases[1].1, scene::Error::SharedStart { region, .. } if region == "prep"),
        matches!(&cases[2].1, scene::Error::ObjectTooLarge { object, .. } if object == "meat"),
        matches!(&cases[3].1, scene::Error::OverlappingRegions { .. }),
        matches!(&cases[4].1, scene::Error::OutOfReach { region, .. } if region == "pers_left"),
        matches!(&cases[5].1, scene::Error::Toml { .. }),
        matches!(&cases[6].1, scene::Error::Toml { message, .. } if message.contains("weight")),
        matches!(&cases[7].1, scene::Error::BadValue { key, .. } if key == "region.prep.colour"),
    ];
    for ((what, err), ok) in cases.iter().zip(kinds) {
        assert!(ok, "{what}: {err:?}");
    }
}

#[test]
fn a_task_naming_an_object_or_label_the_scene_lacks_is_refused() {
    let scene = Scene::parse(&paper_scene_text(), &root().join("scenes/assistive_table.toml")).unwrap();
    let task = |object: &str, label: &str| {
        let text = format!("formula = \"F p\"\n[propositions]\np = {{ object = \"{object}\", label = \"{label}\" }}\n");
        scene.bind(&TaskSpec::parse(&text, Path::new("specs/t.toml")).unwrap()).unwrap_err()
    };
    assert!(
        matches!(task("soup", "heat"), scene::Error::UnknownObject { name, known, .. } if name == "soup" && known.len() == 4)
    );
    assert!(matches!(task("meat", "oven"), scene::Error::UnknownLabel { name, .. } if name == "oven"));
    assert!(task("meat", "oven").to_string().contains("specs/t.toml"));
}

#[test]
fn a_start_node_naming_what_the_scene_does_not_have_is_refused_not_a_panic() {
    let (_, scene, bindings, dfa) = paper("specs/task1.toml");
    let abstraction = Abstraction::new(&scene);
    let start = abstraction.start();
    let locations: Vec<Location> = scene.object_ids().map(|o| start.object_location(o)).collect();
    // The end effector at the spot of a 41st object (it indexed past the spots).
    let node = abstraction.node(task::ActionKind::Move, Location::Spot(ObjectId(40)), None, &locations);
    let from = task::Start { node, dfa_state: dfa.start() };
    let err = task::plan_from(&abstraction, &bindings, &dfa, from, &PlanOptions::default()).unwrap_err();
    assert!(err.to_string().contains("the end effector is at a spot that is not there"), "{err}");
}
