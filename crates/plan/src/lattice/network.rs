//! The residual network the flow planner searches: unit capacities in
//! compressed rows, with a successive-shortest-paths minimum-cost flow
//! (its maximum flow is [`super::push_relabel`]).

/// A residual network with unit capacities, in compressed rows.
pub(super) struct Network {
    pub(super) start: Vec<u32>,
    pub(super) to: Vec<u32>,
    pub(super) rev: Vec<u32>,
    /// Per arc slot, whether it has room; of an arc and its reverse
    /// exactly one has (unit capacities, no flow to start with).
    pub(super) cap: Vec<bool>,
    pub(super) forward: Vec<bool>,
    /// Per arc slot, its cost (a reverse arc: minus its forward arc's);
    /// empty when only the flow's size matters.
    cost: Vec<i32>,
}

impl Network {
    /// The network of `arcs`, costing `costs[k]` for arc `k` when
    /// `costs` is not empty.
    pub(super) fn new(nodes: usize, arcs: &[(u32, u32)], costs: &[i32]) -> Network {
        let mut deg = vec![0u32; nodes + 1];
        for &(u, v) in arcs {
            deg[u as usize + 1] += 1;
            deg[v as usize + 1] += 1;
        }
        for i in 0..nodes {
            deg[i + 1] += deg[i];
        }
        let total = deg[nodes] as usize;
        let mut pos = deg.clone();
        let mut net = Network {
            start: deg,
            to: vec![0; total],
            rev: vec![0; total],
            cap: vec![false; total],
            forward: vec![false; total],
            cost: if costs.is_empty() {
                Vec::new()
            } else {
                vec![0; total]
            },
        };
        for (k, &(u, v)) in arcs.iter().enumerate() {
            let a = pos[u as usize] as usize;
            pos[u as usize] += 1;
            let b = pos[v as usize] as usize;
            pos[v as usize] += 1;
            net.to[a] = v;
            net.rev[a] = b as u32;
            net.cap[a] = true;
            net.forward[a] = true;
            net.to[b] = u;
            net.rev[b] = a as u32;
            if let Some(&c) = costs.get(k) {
                net.cost[a] = c;
                net.cost[b] = -c;
            }
        }
        net
    }

    /// Successive shortest paths (Dijkstra on reduced costs with Johnson
    /// potentials) from `s` to `t`, stopping at `want` units: of all flows
    /// of that size, one of least total cost. The network starts with no
    /// flow and non-negative costs.
    pub(super) fn min_cost_flow(&mut self, s: u32, t: u32, want: usize) -> usize {
        use std::cmp::Reverse;
        use std::collections::BinaryHeap;
        let n = self.start.len() - 1;
        let mut pot = vec![0i64; n];
        let mut dist = vec![i64::MAX; n];
        let mut via = vec![u32::MAX; n];
        let mut heap = BinaryHeap::new();
        let mut flow = 0;
        while flow < want {
            dist.fill(i64::MAX);
            via.fill(u32::MAX);
            dist[s as usize] = 0;
            heap.clear();
            heap.push(Reverse((0i64, s)));
            while let Some(Reverse((d, u))) = heap.pop() {
                if d > dist[u as usize] {
                    continue;
                }
                for a in self.arcs(u) {
                    if !self.cap[a] {
                        continue;
                    }
                    let v = self.to[a] as usize;
                    let nd = d + i64::from(self.cost[a]) + pot[u as usize] - pot[v];
                    if nd < dist[v] {
                        dist[v] = nd;
                        via[v] = a as u32;
                        heap.push(Reverse((nd, v as u32)));
                    }
                }
            }
            let reach = dist[t as usize];
            if reach == i64::MAX {
                break;
            }
            for (p, &d) in pot.iter_mut().zip(&dist) {
                *p += d.min(reach);
            }
            let mut v = t;
            while v != s {
                let a = via[v as usize] as usize;
                self.cap[a] = false;
                let r = self.rev[a] as usize;
                self.cap[r] = true;
                v = self.to[r];
            }
            flow += 1;
        }
        flow
    }

    /// Sends one unit along the nodes `path` (consecutive nodes joined by
    /// a forward arc with room); returns `false`, changing nothing, if
    /// some arc has none.
    pub(super) fn push_along(&mut self, path: &[u32]) -> bool {
        let mut used = Vec::with_capacity(path.len());
        for w in path.windows(2) {
            match self
                .arcs(w[0])
                .find(|&a| self.forward[a] && self.cap[a] && self.to[a] == w[1])
            {
                Some(a) => used.push(a),
                None => return false,
            }
        }
        for a in used {
            self.cap[a] = false;
            self.cap[self.rev[a] as usize] = true;
        }
        true
    }

    pub(super) fn arcs(&self, u: u32) -> std::ops::Range<usize> {
        self.start[u as usize] as usize..self.start[u as usize + 1] as usize
    }
}
