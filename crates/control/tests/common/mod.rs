//! What the exhaustive model checks share.

use rustc_hash::FxHashMap;
use std::hash::Hash;
use std::rc::Rc;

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

/// The number of state `s` among those `seen`, in the `order` found,
/// numbering it next if it is new (then also `true`).
pub fn number<M: Eq + Hash>(
    seen: &mut FxHashMap<Rc<M>, u32>,
    order: &mut Vec<Rc<M>>,
    s: M,
) -> (u32, bool) {
    if let Some(&id) = seen.get(&s) {
        return (id, false);
    }
    let id = order.len() as u32;
    let s = Rc::new(s);
    seen.insert(s.clone(), id);
    order.push(s);
    (id, true)
}
