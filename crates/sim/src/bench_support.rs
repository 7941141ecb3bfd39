//! Scenarios for benchmarks.

use crate::scenario::{Scenario, ScenarioError};

/// A square start block of about `n` robots (rounded down to a square) and a
/// square target block 5 m to its right, planner `direct`, no avoidance.
pub fn step_scenario(n: usize) -> Result<Scenario, ScenarioError> {
    let side = (n as f64).sqrt().floor().max(1.0) as usize;
    let text = format!(
        "name = \"bench {side}x{side}\"\n[planner]\nkind = \"direct\"\n[start]\nshape = \"rectangle\"\nwidth = {side}\nheight = {side}\n[target]\nshape = \"rectangle\"\nwidth = {side}\nheight = {side}\norigin = [{}, 0.0]\n",
        side as f64 * 0.25 + 5.0
    );
    Scenario::from_toml("bench", &text, &[])
}

/// The world of [`step_scenario`] and its fleet, each robot driving to the target cell of
/// the same index: the blocks are translates, so this is the natural
/// assignment, and it skips the O(n^3) optimal assignment that would
/// dominate setup at 10,000 robots.
pub fn step_world(
    n: usize,
) -> Result<(crate::World, swarmform_control::fleet::InProcess), ScenarioError> {
    use swarmform_control::behavior::Direct;
    use swarmform_control::Controller;
    let s = step_scenario(n)?;
    let (_, targets) = crate::plan::positions(&s);
    let mut order: Vec<usize> = (0..targets.len()).collect();
    // Targets in reading order, like the robots.
    order.sort_by(|&a, &b| {
        targets[b]
            .y
            .total_cmp(&targets[a].y)
            .then(targets[a].x.total_cmp(&targets[b].x))
    });
    let ctrls = order
        .iter()
        .enumerate()
        .map(|(i, &t)| {
            Box::new(Direct::new(
                crate::plan::robot_config(&s, i as u32),
                targets[t],
            )) as Box<dyn Controller>
        })
        .collect();
    let fleet = swarmform_control::fleet::InProcess::new(ctrls);
    let world = crate::World::new(s, &fleet);
    Ok((world, fleet))
}
