//! Maximum flow by push-relabel (Goldberg and Tarjan, 1988), highest label
//! first, with the two heuristics that make it fast in practice (Cherkassky
//! and Goldberg, 1997): global relabelling, a breadth-first search from
//! the sink that sets every label to its exact distance, and the gap
//! heuristic, which drops every node above a label no node has any more
//! (none of them can reach the sink).
//!
//! On the time-expanded lattice Dinic's algorithm spends most of its time
//! in a long tail of phases, each a search of the whole graph that finds a
//! few longer augmenting paths (the 1,024-robot alternating instance at its
//! lower bound: 85 phases, 3.1 s); push-relabel finds the same maximum in
//! 0.3 s.

use super::network::Network;

const NONE: u32 = u32::MAX;

/// Labels, excesses and the lists push-relabel keeps.
struct State {
    /// Distance-to-sink estimate per node; `dead` once it cannot reach
    /// the sink.
    label: Vec<u32>,
    excess: Vec<i32>,
    /// Per node, the next arc slot to try.
    current: Vec<u32>,
    /// Nodes with excess by label: a stack per label through `next_active`.
    active: Vec<u32>,
    next_active: Vec<u32>,
    /// Every live node by label, doubly linked, for the gap heuristic.
    first: Vec<u32>,
    next: Vec<u32>,
    prev: Vec<u32>,
    /// The highest label with an active node, and with any node.
    top: u32,
    highest: u32,
    dead: u32,
}

impl State {
    fn activate(&mut self, v: u32) {
        let l = self.label[v as usize];
        self.next_active[v as usize] = self.active[l as usize];
        self.active[l as usize] = v;
        self.top = self.top.max(l);
    }

    fn link(&mut self, v: u32) {
        let l = self.label[v as usize] as usize;
        let f = self.first[l];
        self.next[v as usize] = f;
        self.prev[v as usize] = NONE;
        if f != NONE {
            self.prev[f as usize] = v;
        }
        self.first[l] = v;
        self.highest = self.highest.max(l as u32);
    }

    fn unlink(&mut self, v: u32) {
        let (p, n) = (self.prev[v as usize], self.next[v as usize]);
        if p == NONE {
            self.first[self.label[v as usize] as usize] = n;
        } else {
            self.next[p as usize] = n;
        }
        if n != NONE {
            self.prev[n as usize] = p;
        }
    }

    /// Gives `v` label `l`, dropping every node above `v`'s old label
    /// where it was the last one there.
    fn relabel(&mut self, v: u32, l: u32) {
        let old = self.label[v as usize];
        self.unlink(v);
        if self.first[old as usize] == NONE {
            for k in old..=self.highest {
                let mut u = self.first[k as usize];
                while u != NONE {
                    self.label[u as usize] = self.dead;
                    u = self.next[u as usize];
                }
                self.first[k as usize] = NONE;
            }
            self.highest = old.saturating_sub(1);
            self.label[v as usize] = self.dead;
            return;
        }
        self.label[v as usize] = l;
        if l < self.dead {
            self.link(v);
        }
    }
}

impl Network {
    /// A maximum preflow from `s` to `t`, keeping the flow already in the
    /// network, with a unit of excess already on each node of `stuck`
    /// (there by flow from `s`, as a preflow leaves it): every unit that
    /// can still get to `t` does. Returns the excess per node: at `t` the
    /// units it adds, elsewhere units that cannot reach `t`.
    pub(super) fn max_preflow(&mut self, s: u32, t: u32, stuck: &[u32]) -> Vec<i32> {
        let n = self.start.len() - 1;
        let mut st = State {
            label: vec![0; n],
            excess: vec![0; n],
            current: vec![0; n],
            active: vec![NONE; n + 1],
            next_active: vec![NONE; n],
            first: vec![NONE; n + 1],
            next: vec![NONE; n],
            prev: vec![NONE; n],
            top: 0,
            highest: 0,
            dead: n as u32,
        };
        for a in self.arcs(s) {
            if self.cap[a] {
                self.cap[a] = false;
                self.cap[self.rev[a] as usize] = true;
                st.excess[self.to[a] as usize] += 1;
            }
        }
        for &v in stuck {
            st.excess[v as usize] += 1;
        }
        // Work (arcs scanned in relabelling) between global relabels.
        let every = 6 * n + self.to.len();
        while self.global_relabel(&mut st, s, t) {
            let mut work = 0;
            while work < every {
                while st.top > 0 && st.active[st.top as usize] == NONE {
                    st.top -= 1;
                }
                let v = st.active[st.top as usize];
                if v == NONE {
                    break;
                }
                st.active[st.top as usize] = st.next_active[v as usize];
                if st.label[v as usize] != st.top {
                    continue; // dropped by a gap
                }
                work += self.discharge(&mut st, v, s, t);
            }
            if work < every {
                break;
            }
        }
        st.excess
    }

    /// Sets every label to its distance to `t` in the residual graph and
    /// lists the nodes; whether any node with excess can still reach `t`.
    fn global_relabel(&self, st: &mut State, s: u32, t: u32) -> bool {
        st.label.fill(st.dead);
        st.label[t as usize] = 0;
        // Breadth first from `t` over the arcs into each node with room:
        // an arc's reverse has room exactly when it has none (unit
        // capacities, [`Network`]), so the search reads only its own slots.
        let mut queue = vec![t];
        let mut head = 0;
        while let Some(&v) = queue.get(head) {
            head += 1;
            let next = st.label[v as usize] + 1;
            for a in self.arcs(v) {
                let u = self.to[a];
                if !self.cap[a] && u != s && st.label[u as usize] == st.dead {
                    st.label[u as usize] = next;
                    queue.push(u);
                }
            }
        }
        st.active.fill(NONE);
        st.first.fill(NONE);
        (st.top, st.highest) = (0, 0);
        let mut any = false;
        for v in 0..st.dead {
            st.current[v as usize] = self.start[v as usize];
            if st.label[v as usize] < st.dead {
                st.link(v);
                if v != t && st.excess[v as usize] > 0 {
                    st.activate(v);
                    any = true;
                }
            }
        }
        any
    }

    /// Pushes `v`'s excess downhill, relabelling it when it has no
    /// admissible arc left; returns the arcs scanned in relabelling.
    fn discharge(&mut self, st: &mut State, v: u32, s: u32, t: u32) -> usize {
        let vi = v as usize;
        let mut work = 0;
        while st.excess[vi] > 0 {
            let end = self.start[vi + 1];
            if st.current[vi] == end {
                let mut low = st.dead;
                for a in self.arcs(v) {
                    if self.cap[a] {
                        low = low.min(st.label[self.to[a] as usize].saturating_add(1));
                    }
                }
                work += (end - self.start[vi]) as usize + 12;
                st.relabel(v, low.min(st.dead));
                st.current[vi] = self.start[vi];
                if st.label[vi] >= st.dead {
                    return work;
                }
                continue;
            }
            let a = st.current[vi] as usize;
            let w = self.to[a];
            if self.cap[a] && st.label[vi] == st.label[w as usize] + 1 {
                self.cap[a] = false;
                self.cap[self.rev[a] as usize] = true;
                st.excess[vi] -= 1;
                st.excess[w as usize] += 1;
                if st.excess[w as usize] == 1 && w != t && w != s {
                    st.activate(w);
                }
            } else {
                st.current[vi] += 1;
            }
        }
        work
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use std::collections::VecDeque;

    /// Units by breadth-first augmenting paths (Edmonds-Karp), the reference.
    fn augmenting(net: &mut Network, s: u32, t: u32) -> usize {
        let n = net.start.len() - 1;
        let mut flow = 0;
        loop {
            let mut via = vec![u32::MAX; n];
            let mut queue = VecDeque::from([s]);
            while let Some(v) = queue.pop_front() {
                for a in net.arcs(v) {
                    let w = net.to[a];
                    if net.cap[a] && w != s && via[w as usize] == u32::MAX {
                        via[w as usize] = a as u32;
                        queue.push_back(w);
                    }
                }
            }
            if via[t as usize] == u32::MAX {
                return flow;
            }
            let mut v = t;
            while v != s {
                let a = via[v as usize] as usize;
                net.cap[a] = false;
                net.cap[net.rev[a] as usize] = true;
                v = net.to[net.rev[a] as usize];
            }
            flow += 1;
        }
    }

    #[test]
    fn push_relabel_leaves_a_maximum_flow_on_random_acyclic_networks() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        for case in 0..300 {
            // Source 0, sink 1, the rest in layers; arcs only go to a
            // later layer (as steps go forward in a time-expanded graph).
            let layers = rng.gen_range(1..6);
            let width = rng.gen_range(1..6);
            let node = |l: usize, k: usize| (2 + l * width + k) as u32;
            let mut arcs = Vec::new();
            for k in 0..width {
                if rng.gen_bool(0.7) {
                    arcs.push((0, node(0, k)));
                }
                if rng.gen_bool(0.7) {
                    arcs.push((node(layers - 1, k), 1));
                }
            }
            for l in 0..layers {
                for k in 0..width {
                    for l2 in l + 1..layers {
                        for k2 in 0..width {
                            if rng.gen_bool(0.3) {
                                arcs.push((node(l, k), node(l2, k2)));
                            }
                        }
                    }
                }
            }
            let nodes = 2 + layers * width;
            let mut pr = Network::new(nodes, &arcs, &[]);
            let mut reference = Network::new(nodes, &arcs, &[]);
            let excess = pr.max_preflow(0, 1, &[]);
            let got = excess[1] as usize;
            assert_eq!(got, augmenting(&mut reference, 0, 1), "case {case}");
            // A preflow: what enters every other node leaves it, but for
            // its excess, which cannot reach the sink.
            let mut balance = vec![0i64; nodes];
            for v in 0..nodes as u32 {
                for a in pr.arcs(v) {
                    if pr.forward[a] && !pr.cap[a] {
                        balance[v as usize] -= 1;
                        balance[pr.to[a] as usize] += 1;
                    }
                }
            }
            assert_eq!(
                &balance[2..],
                &excess[2..]
                    .iter()
                    .map(|&e| i64::from(e))
                    .collect::<Vec<_>>()[..],
                "case {case}"
            );
            assert!(balance[2..].iter().all(|&b| b >= 0), "case {case}");
            // Of an arc and its reverse, exactly one has room (what the
            // global relabelling reads).
            assert!((0..pr.to.len()).all(|a| pr.cap[a] != pr.cap[pr.rev[a] as usize]));
            assert_eq!(balance[1], got as i64, "case {case}");
        }
    }
}
