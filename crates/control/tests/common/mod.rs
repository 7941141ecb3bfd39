//! What the exhaustive model checks share.

/// Which states can reach a state `done` says is one, over the reversed
/// edges `back` (`back[s]`: the states with an edge into `s`): a search
/// backward from every such state.
pub fn reaching(back: &[Vec<u32>], done: impl Fn(usize) -> bool) -> Vec<bool> {
    let mut live = vec![false; back.len()];
    let mut stack: Vec<u32> = (0..back.len() as u32)
        .filter(|&i| done(i as usize))
        .collect();
    for &i in &stack {
        live[i as usize] = true;
    }
    while let Some(i) = stack.pop() {
        for &p in &back[i as usize] {
            if !live[p as usize] {
                live[p as usize] = true;
                stack.push(p);
            }
        }
    }
    live
}
