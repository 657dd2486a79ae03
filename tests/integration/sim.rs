//! The physics twin alone: the arm holds and tracks commands, objects rest on the table.

use ltl_twin::sim::{SimOptions, SimWorld};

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
    // A joint-1 velocity of 0.2 rad/s for 1 s.
    sim.command(&[0.2, 0.0, 0.0, 0.0, 0.0, 0.0]);
    for _ in 0..second {
        sim.step();
    }
    let moved = sim.observe();
    let c = rig.model.joint(rig.arm.joints[0]).coordinate.unwrap();
    let travelled = moved.q[c] - held.q[c];
    println!("joint 1 travelled {travelled:.4} rad of 0.2, velocity {:.4}", moved.q_dot[c]);
    assert!((travelled - 0.2).abs() < 0.01, "{travelled}");
    // The instantaneous velocity rings around the command at 8 ms steps; the position follows it closely.
    assert!((moved.q_dot[c] - 0.2).abs() < 0.05, "{}", moved.q_dot[c]);
}
