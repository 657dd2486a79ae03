//! The physics twin alone: the arm holds and tracks commands, objects rest on the table.

use ltl_twin::control::{Controller, Target};
use ltl_twin::episode::contacts::ContactWatch;
use ltl_twin::robot::{self, KinematicsData};
use ltl_twin::sim::{Body, GripperCommand, SimOptions, SimWorld};

use super::control::Rig;

#[test]
fn the_arm_holds_still_and_tracks_velocity_commands() {
    let rig = Rig::paper();
    let mut sim = SimWorld::new(&rig.scene, &rig.model, &rig.arm, SimOptions::for_scene(&rig.scene)).unwrap();
    let second = (1.0 / rig.scene.simulation.physics_step).round() as usize;
    let start = sim.observe();
    for _ in 0..second {
        sim.step();
    }
    let held = sim.observe();
    let drift = start.q.iter().zip(&held.q).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    println!("drift after 1 s at rest: {drift:.2e} rad");
    assert!(drift < 1e-3, "{drift}");
    // Objects rest on the table.
    for (o, pose) in rig.scene.objects().iter().zip(&held.objects) {
        let expected = rig.scene.table.top_height + o.size[2] / 2.0;
        assert!((pose.position[2] - expected).abs() < 2e-3, "{}: {:?}", o.name, pose.position);
    }
    // Every arm joint at its own velocity for 1 s, both signs, within each joint's speed limit: each travels its
    // command's distance within 2 %, and over the last 0.1 s moves at its command within 2 %.
    let command = [0.2, -0.15, 0.1, 0.3, -0.25, 0.35];
    sim.command(&command);
    let mut tail_start = None;
    for k in 0..second {
        if k == second - second / 10 {
            tail_start = Some(sim.observe());
        }
        sim.step();
    }
    let (moved, tail_start) = (sim.observe(), tail_start.unwrap());
    let tail_time = moved.time - tail_start.time;
    for (i, (&j, &wanted)) in rig.arm.joints.iter().zip(&command).enumerate() {
        let c = rig.model.joint(j).coordinate.unwrap();
        let travelled = moved.q[c] - held.q[c];
        let velocity = (moved.q[c] - tail_start.q[c]) / tail_time;
        println!("joint {}: travelled {travelled:.4} rad of {wanted}, then {velocity:.4} rad/s", i + 1);
        assert!((travelled - wanted).abs() <= 0.02 * wanted.abs(), "joint {}: travelled {travelled}", i + 1);
        assert!((velocity - wanted).abs() <= 0.02 * wanted.abs(), "joint {}: {velocity} rad/s", i + 1);
    }
}

/// Drives the arm with the controller toward `target` for `seconds`; returns the lowest the tool point went.
fn drive(rig: &Rig, sim: &mut SimWorld, watch: &mut ContactWatch, target: &Target, seconds: f64) -> f64 {
    let mut controller = Controller::new(&rig.model, &rig.arm, &rig.scene).unwrap();
    let mut data = KinematicsData::new(&rig.model);
    data.world_from_root = robot::mount_pose(rig.scene.robot.base, rig.scene.robot.yaw);
    let mut lowest = f64::INFINITY;
    let ticks = (seconds / rig.scene.simulation.control_period).round() as usize;
    for _ in 0..ticks {
        let obs = sim.observe();
        robot::forward_kinematics(&rig.model, &mut data, &obs.q);
        lowest = lowest.min(data.world_from_link(rig.arm.tool).translation.z);
        let tick = controller.step(&data, target);
        sim.command(&tick.velocities);
        sim.step();
        watch.observe(&sim.observe(), |o| rig.scene.object(o).name.clone());
    }
    lowest
}

fn above(centre: [f64; 2], height: f64) -> Target {
    let w = 0.004;
    Target {
        height,
        region: Some([centre[0] - w, centre[1] - w, centre[0] + w, centre[1] + w]),
        closing_direction: None,
        obstacles: Vec::new(),
        held_radius: 0.0,
        floor: None,
    }
}

#[test]
fn the_hand_driven_down_onto_a_cuboid_stops_on_it_and_the_touch_is_reported() {
    let rig = Rig::paper();
    let scene = &rig.scene;
    let top = scene.table.top_height;
    let salad = scene.find_object("salad").unwrap();
    let salad_top = top + scene.object(salad).size[2];
    // The tool as low as the controller lets it go with the fingers closed: fingertips at the table clearance.
    let low = top + 0.045;
    let mut results = Vec::new();
    for region in ["wait", "cool"] {
        // `wait` holds the salad, `cool` is empty. The controller is told of no obstacle: only the physics can stop
        // the hand.
        let centre = scene.region(scene.find_region(region).unwrap()).centre;
        let mut sim = SimWorld::new(scene, &rig.model, &rig.arm, SimOptions::for_scene(scene)).unwrap();
        let mut watch = ContactWatch::new(&sim.observe(), 0.01);
        sim.set_gripper(GripperCommand::Close);
        drive(&rig, &mut sim, &mut watch, &above(centre, top + 0.2), 4.0);
        let lowest = drive(&rig, &mut sim, &mut watch, &above(centre, low), 6.0);
        let obs = sim.observe();
        let on_salad: Vec<_> = obs.touches.iter().filter(|t| t.other == Body::Object(salad)).collect();
        println!(
            "{region}: lowest tool point {:.1} mm above the table, touches {:?}",
            (lowest - top) * 1e3,
            obs.touches
        );
        println!("{region}: {:?}", watch.report());
        results.push((lowest, on_salad.len(), watch.report().clone(), obs.objects[salad.index()].position));
    }
    let (over_salad, touches, report, salad_at) = &results[0];
    let (over_empty, _, empty_report, _) = &results[1];
    // Over the empty region the tool point goes down to its target; over the salad the hand stops on the salad's
    // top (the closed fingers, pressed with the arm's full effort, fold around it: finger motors are weak), and no
    // part of the hand sinks into it more than a few mm.
    assert!((over_empty - low).abs() < 0.003, "{over_empty}");
    assert!(*over_salad > salad_top - 0.007, "into the salad: tool point at {over_salad}, its top {salad_top}");
    assert!(*touches > 0, "the fingers rest on the salad");
    assert!(report.unplanned_touches >= 1 && report.max_penetration_m < 0.007, "{report:?}");
    assert_eq!(empty_report.unplanned_touches, 0, "{empty_report:?}");
    // Pressed from above, the salad stays where it was (and is not pushed into the table).
    let start = scene.region(scene.find_region("wait").unwrap()).centre;
    assert!((salad_at[0] - start[0]).hypot(salad_at[1] - start[1]) < 0.005, "{salad_at:?}");
    assert!((salad_at[2] - (top + scene.object(salad).size[2] / 2.0)).abs() < 0.002, "{salad_at:?}");
}

#[test]
fn the_hand_swept_sideways_through_a_cuboid_knocks_it_and_the_knock_is_measured() {
    let rig = Rig::paper();
    let scene = &rig.scene;
    let top = scene.table.top_height;
    let pen = scene.find_object("pen").unwrap();
    let start = scene.region(scene.find_region("pen").unwrap()).centre;
    let mut sim = SimWorld::new(scene, &rig.model, &rig.arm, SimOptions::for_scene(scene)).unwrap();
    let mut watch = ContactWatch::new(&sim.observe(), 0.01);
    sim.set_gripper(GripperCommand::Close);
    // Down beside the pen (10 cm toward the table's centre), then straight across where it lies.
    let beside = [start[0], start[1] + 0.1];
    drive(&rig, &mut sim, &mut watch, &above(beside, top + 0.2), 4.0);
    drive(&rig, &mut sim, &mut watch, &above(beside, top + 0.045), 4.0);
    assert_eq!(watch.report().unplanned_touches, 0, "nothing touched before the sweep: {:?}", watch.report());
    drive(&rig, &mut sim, &mut watch, &above([start[0], start[1] - 0.1], top + 0.045), 6.0);
    let at = sim.observe().objects[pen.index()].position;
    let report = watch.report();
    println!("pen at {at:?}; {report:?}");
    assert!(report.unplanned_touches >= 1, "{report:?}");
    assert_eq!(report.knocked_object.as_deref(), Some("pen"));
    assert!(report.max_knock_m > 0.02, "{report:?}");
    assert_eq!(watch.knocked().map(|(o, _)| o), Some(pen), "past the 1 cm limit");
    assert!((at[0] - start[0]).hypot(at[1] - start[1]) > 0.02, "the pen was pushed: {at:?}");
}
