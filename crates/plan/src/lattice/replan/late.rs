//! Robots that move once the rest have arrived (docs/lattice.md, R4): a
//! robot that stays in the new plan only because a robot that takes part
//! stands in its way (a robot on the lattice a cell behind it, where it
//! must back out to) may move once every robot that moves has reached the
//! end of its path.

use super::Replanner;
use swarmform_core::{millimetres, LatticeAssignment, Reached, ReplanRequest};

/// Whether a plan keeps its robot where it stands.
fn stays(plan: &LatticeAssignment) -> bool {
    plan.path.windows(2).all(|w| w[0] == w[1])
}

impl Replanner {
    /// For the robots of `plans` (one per robot of `request`) that stay
    /// off every target: where the robots that move will have ended, with
    /// everything else that stays, is planned round as robots that will
    /// not move again, and the robots that can move then do, each of their
    /// first turns and legs waiting until every robot that moves in
    /// `plans` has reached the end of its path. Nothing in `plans` moves
    /// near them before that: they stay in it, and it was planned round
    /// them. Where that plan fails, or moves none of them, `plans` is kept.
    pub(super) fn move_after_the_rest(
        &self,
        request: &ReplanRequest,
        plans: &mut [LatticeAssignment],
    ) {
        let robots = &request.robots;
        let on_target =
            |k: usize| robots[k].pose.is_none() && self.setup.targets.contains(&robots[k].cell);
        let late: Vec<usize> = (0..robots.len())
            .filter(|&k| stays(&plans[k]) && !on_target(k))
            .collect();
        let movers: Vec<usize> = (0..robots.len()).filter(|&k| !stays(&plans[k])).collect();
        if late.is_empty() || movers.is_empty() {
            return;
        }
        let mut others = request.others.clone();
        for (k, plan) in plans.iter().enumerate() {
            if !late.contains(&k) {
                if let Some(&end) = plan.path.last() {
                    others.push(millimetres(end));
                }
            }
        }
        others.sort_unstable();
        others.dedup();
        let after = ReplanRequest {
            robots: late.iter().map(|&k| robots[k]).collect(),
            others,
            driving: request.driving.clone(),
        };
        let Ok(later) = self.plan_stage(&after) else {
            return;
        };
        let barrier: Vec<Reached> = movers
            .iter()
            .map(|&k| Reached {
                robot: robots[k].robot,
                index: plans[k].path.len().saturating_sub(1) as u32,
                turned: false,
                left: false,
            })
            .collect();
        for (&k, mut plan) in late.iter().zip(later) {
            if stays(&plan) {
                continue;
            }
            // Every turn and leg up to its first move off where it stands.
            let first = (1..plan.path.len())
                .find(|&i| plan.path[i] != plan.path[i - 1])
                .unwrap_or(plan.path.len());
            for waits in plan.after.iter_mut().take(first + 1).skip(1) {
                waits.extend(barrier.iter().copied());
            }
            for waits in plan.turn_after.iter_mut().take(first) {
                waits.extend(barrier.iter().copied());
            }
            plans[k] = plan;
        }
    }
}
