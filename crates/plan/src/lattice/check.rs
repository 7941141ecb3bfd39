//! The last check of a plan: its waits can all be met.

use swarmform_core::LatticeAssignment;

/// Checks that the waits can all be met: no robot waits, directly or
/// through others, for itself to move on.
pub(super) fn acyclic(robots: &[LatticeAssignment]) -> Result<(), String> {
    // Node (i, k): robot i entering path index k; it follows (i, k - 1)
    // and every (j, index) it waits for.
    let base: Vec<usize> = robots
        .iter()
        .scan(0, |acc, r| {
            let b = *acc;
            *acc += r.path.len();
            Some(b)
        })
        .collect();
    let total = base
        .last()
        .map_or(0, |&b| b + robots.last().map_or(0, |r| r.path.len()));
    let mut indegree = vec![0u32; total];
    let mut next: Vec<Vec<usize>> = vec![Vec::new(); total];
    for (i, r) in robots.iter().enumerate() {
        for k in 1..r.path.len() {
            let node = base[i] + k;
            next[node - 1].push(node);
            indegree[node] += 1;
            // A turn at k - 1 comes before entering k.
            for w in r.after[k].iter().chain(&r.turn_after[k - 1]) {
                let j = w.robot as usize;
                // A turn at an index, or leaving it, comes before entering
                // the next one: waiting for the entry is stronger, so no
                // cycle is missed.
                let idx = (w.index as usize + usize::from(w.turned || w.left))
                    .min(robots[j].path.len() - 1);
                next[base[j] + idx].push(node);
                indegree[node] += 1;
            }
        }
    }
    let mut ready: Vec<usize> = (0..total).filter(|&v| indegree[v] == 0).collect();
    let mut seen = 0;
    while let Some(v) = ready.pop() {
        seen += 1;
        for &u in &next[v] {
            indegree[u] -= 1;
            if indegree[u] == 0 {
                ready.push(u);
            }
        }
    }
    if seen == total {
        Ok(())
    } else {
        Err(format!("{} moves wait in a cycle", total - seen))
    }
}
