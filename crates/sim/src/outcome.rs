//! How a run stands, judged from the truth: which robot holds which
//! target, whether the formation is complete, and why a run is over short
//! of completion.

use crate::metrics::FaultMetrics;
use crate::scenario::Scenario;
use crate::state::State;
use swarmform_control::{Phase, Status};

/// For each robot, the target index of the lattice cell it stands within
/// half a cell of, if any.
pub fn holding(s: &Scenario, state: &State) -> Vec<Option<usize>> {
    let t = &s.target;
    state
        .bodies
        .iter()
        .map(|b| {
            let rel = (b.pose.p - t.origin) * (1.0 / t.cell);
            let cell = (rel.x.round() as i32, rel.y.round() as i32);
            let idx = *state.target_index.get(&cell)?;
            (b.pose.p.dist(t.cell_pos(cell)) <= 0.5 * t.cell).then_some(idx)
        })
        .collect()
}

/// Every target held by exactly one robot, every robot stopped, and none
/// still on its way by its own report (a robot that pauses short of its
/// target to settle has not finished); `held` is a buffer of one count per
/// target.
pub fn formation_complete(
    s: &Scenario,
    state: &State,
    statuses: &[Status],
    held: &mut Vec<u32>,
) -> bool {
    if !state.bodies.iter().all(crate::body::Body::stopped) {
        return false;
    }
    if statuses.iter().any(|st| st.phase.underway()) {
        return false;
    }
    held.clear();
    held.resize(s.target.len(), 0);
    for idx in holding(s, state).into_iter().flatten() {
        held[idx] += 1;
    }
    held.iter().all(|&h| h == 1)
}

/// Robots in `phase`, by id.
pub fn in_phase(statuses: &[Status], phase: Phase) -> Vec<u32> {
    statuses
        .iter()
        .enumerate()
        .filter(|(_, s)| s.phase == phase)
        .map(|(i, _)| i as u32)
        .collect()
}

/// What became of the robots.
pub fn fault_metrics(state: &State, statuses: &[Status]) -> FaultMetrics {
    FaultMetrics {
        injected: state.faults.len(),
        crashed: in_phase(statuses, Phase::Crashed),
        evicted: in_phase(statuses, Phase::Evicted),
        blocked: in_phase(statuses, Phase::Blocked),
    }
}

/// Why the run is over short of completion, in numbers.
pub fn end_reason(s: &Scenario, state: &State, statuses: &[Status]) -> String {
    let f = fault_metrics(state, statuses);
    let live = state.bodies.len() - f.crashed.len() - f.evicted.len();
    let unfilled = s.target.len()
        - holding(s, state)
            .into_iter()
            .flatten()
            .collect::<std::collections::BTreeSet<_>>()
            .len();
    let mut parts = Vec::new();
    for (name, ids) in [
        ("crashed", &f.crashed),
        ("evicted", &f.evicted),
        ("blocked", &f.blocked),
    ] {
        if !ids.is_empty() {
            parts.push(format!("{name} {}", id_list(ids)));
        }
    }
    // Robots standing further than half a cell from every target (an
    // estimate far off, or a push).
    let off: Vec<u32> = holding(s, state)
        .iter()
        .enumerate()
        .filter(|(i, h)| h.is_none() && !state.effects.crashed[*i])
        .map(|(i, _)| i as u32)
        .filter(|i| !f.blocked.contains(i) && !f.evicted.contains(i))
        .collect();
    if !off.is_empty() {
        parts.push(format!("off every target {}", id_list(&off)));
    }
    let mut count = vec![0u32; s.target.len()];
    for t in holding(s, state).into_iter().flatten() {
        count[t] += 1;
    }
    let shared: Vec<u32> = (0..count.len() as u32)
        .filter(|&t| count[t as usize] > 1)
        .collect();
    if !shared.is_empty() {
        parts.push(format!("targets held by two robots {}", id_list(&shared)));
    }
    let mut why = format!(
        "{live} live robots for {} targets ({}); {unfilled} targets unfilled",
        s.target.len(),
        if parts.is_empty() {
            "no faults".to_string()
        } else {
            parts.join("; ")
        }
    );
    if !s.radio.global {
        let k = radio_parts(s, state);
        if k > 1 {
            why.push_str(&format!(
                "; the local radio graph of the live robots is split into {k} parts"
            ));
        }
    }
    why
}

/// Why `max_time` ended the run.
pub fn timeout_reason(s: &Scenario, state: &State, statuses: &[Status]) -> String {
    let busy: Vec<u32> = statuses
        .iter()
        .enumerate()
        .filter(|(_, st)| !st.terminated)
        .map(|(i, _)| i as u32)
        .collect();
    format!(
        "max_time {} s passed with robots {} still busy; {}",
        s.max_time,
        id_list(&busy),
        end_reason(s, state, statuses)
    )
}

/// Connected parts of the local radio graph among robots not crashed.
fn radio_parts(s: &Scenario, state: &State) -> usize {
    let bodies = &state.bodies;
    let alive: Vec<usize> = (0..bodies.len())
        .filter(|&i| !state.effects.crashed[i])
        .collect();
    let r = s.radio.local_range;
    let mut part = vec![usize::MAX; bodies.len()];
    let mut parts = 0;
    for &start in &alive {
        if part[start] != usize::MAX {
            continue;
        }
        part[start] = parts;
        let mut stack = vec![start];
        while let Some(i) = stack.pop() {
            for &j in &alive {
                if part[j] == usize::MAX && bodies[i].pose.p.dist(bodies[j].pose.p) <= r {
                    part[j] = parts;
                    stack.push(j);
                }
            }
        }
        parts += 1;
    }
    parts
}

/// `[1, 2, 3]`, or the first ten and a count.
fn id_list(ids: &[u32]) -> String {
    let shown: Vec<String> = ids.iter().take(10).map(u32::to_string).collect();
    if ids.len() > 10 {
        format!("[{}, ... {} in all]", shown.join(", "), ids.len())
    } else {
        format!("[{}]", shown.join(", "))
    }
}
