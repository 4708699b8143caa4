use convoi_core::frames::Pose2;
use convoi_core::reference::ReferencePath;
use convoi_daemon::pipeline::control::ControlLoop;
use convoi_daemon::pipeline::slots::{InputSlots, Odometry};
fn main() {
    let (_, platform) =
        convoi_daemon::simulation::platform_for(convoi_sim::Family::Corridor).unwrap();
    let scen = convoi_sim::builtin_scenarios()
        .into_iter()
        .find(|(n, _)| n == "corridor_right")
        .unwrap()
        .1;
    let mut world =
        convoi_sim::World::new(scen.clone(), &platform, convoi_sim::SimOptions::default());
    let slots = InputSlots::default();
    let mut c = ControlLoop::new(&platform);
    slots.put_goal(0.0, scen.goal());
    // Reference: the route's waypoints as a path (odom = world).
    slots.put_reference(Some(ReferencePath {
        points: vec![(2.5, -0.9), (5.0, -0.9)],
        capture_pose: Pose2::default(),
        context: "corridor".into(),
        extrapolated: 0,
    }));
    for i in 0..200 {
        let t = world.time();
        slots.put_scan(t, world.scan());
        let o = world.odometry();
        slots.put_odom(
            t,
            Odometry {
                pose: o.pose,
                v: o.v,
                w: o.w,
            },
        );
        let out = c.step(t, &slots);
        if i % 5 == 0 {
            println!(
                "t={t:.1} pose=({:.2},{:.2},{:.2}) v={:.2} cmd=({:.3},{:.3}) {:?}",
                o.pose.x, o.pose.y, o.pose.yaw, o.v, out.command.v, out.command.w, out.status
            );
        }
        world.step(out.command.v, out.command.w, 0.1);
    }
}
