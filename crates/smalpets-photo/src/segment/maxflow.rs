//! Boykov–Kolmogorov max-flow / min-cut ("An Experimental Comparison of Min-Cut/Max-Flow
//! Algorithms for Energy Minimization in Vision", PAMI 2004), the solver every GrabCut
//! uses. No crate on crates.io offers it (`maxflow`, `graphcut`, `grabcut`, `mincut`,
//! `boykov_kolmogorov` do not exist; `pathfinding`'s Edmonds–Karp is far too slow on
//! image grids), so this is a compact port of the algorithm: two search trees grown from
//! the terminals, augmentation along the path where they meet, adoption of orphans with
//! the timestamp/distance heuristic. Arcs come in sister pairs (`a ^ 1`), so residual
//! capacities of both directions sit side by side. Capacities are `f32`; a bottleneck arc
//! reaches exactly zero (x − x), so termination does not depend on a tolerance.

use std::collections::VecDeque;

const NONE: u32 = u32::MAX;
const TERMINAL: u32 = u32::MAX - 1;
const ORPHAN: u32 = u32::MAX - 2;

#[derive(Clone, Copy)]
struct Node {
    first_arc: u32,
    /// Arc from this node towards its parent in its tree, or `NONE`/`TERMINAL`/`ORPHAN`.
    parent: u32,
    /// Residual terminal capacity: > 0 towards the source, < 0 towards the sink.
    tr_cap: f32,
    in_sink_tree: bool,
    active: bool,
    ts: u32,
    dist: u32,
}

#[derive(Clone, Copy)]
struct Arc {
    head: u32,
    next: u32,
    r_cap: f32,
}

/// A graph with a source and a sink terminal; after [`Graph::maxflow`], each node is on
/// the source or the sink side of a minimum cut.
pub struct Graph {
    nodes: Vec<Node>,
    arcs: Vec<Arc>,
    flow: f64,
    active: VecDeque<u32>,
    orphans: VecDeque<u32>,
    time: u32,
}

fn has_parent(p: u32) -> bool {
    p != NONE
}

impl Graph {
    /// A graph of `n` nodes without edges; `edges_hint` reserves room for that many edges.
    pub fn new(n: usize, edges_hint: usize) -> Self {
        let node = Node {
            first_arc: NONE,
            parent: NONE,
            tr_cap: 0.0,
            in_sink_tree: false,
            active: false,
            ts: 0,
            dist: 0,
        };
        Self {
            nodes: vec![node; n],
            arcs: Vec::with_capacity(2 * edges_hint),
            flow: 0.0,
            active: VecDeque::new(),
            orphans: VecDeque::new(),
            time: 0,
        }
    }

    /// Adds capacities from the source to node `i` and from `i` to the sink (both ≥ 0).
    pub fn add_tweights(&mut self, i: usize, to_source: f32, to_sink: f32) {
        let n = &mut self.nodes[i];
        let delta = n.tr_cap;
        let (mut cs, mut ct) = (to_source, to_sink);
        if delta > 0.0 {
            cs += delta;
        } else {
            ct -= delta;
        }
        self.flow += f64::from(cs.min(ct));
        n.tr_cap = cs - ct;
    }

    /// Adds an edge `i → j` of capacity `cap` and `j → i` of capacity `rev_cap` (both ≥ 0).
    pub fn add_edge(&mut self, i: usize, j: usize, cap: f32, rev_cap: f32) {
        debug_assert!(i != j && cap >= 0.0 && rev_cap >= 0.0);
        let a = self.arcs.len() as u32;
        self.arcs.push(Arc {
            head: j as u32,
            next: self.nodes[i].first_arc,
            r_cap: cap,
        });
        self.nodes[i].first_arc = a;
        self.arcs.push(Arc {
            head: i as u32,
            next: self.nodes[j].first_arc,
            r_cap: rev_cap,
        });
        self.nodes[j].first_arc = a + 1;
    }

    /// Whether node `i` ends on the source side of the minimum cut (free nodes go to the sink).
    pub fn is_source(&self, i: usize) -> bool {
        let n = &self.nodes[i];
        has_parent(n.parent) && !n.in_sink_tree
    }

    fn set_active(&mut self, i: u32) {
        let n = &mut self.nodes[i as usize];
        if !n.active {
            n.active = true;
            self.active.push_back(i);
        }
    }

    fn next_active(&mut self) -> Option<u32> {
        while let Some(i) = self.active.pop_front() {
            let n = &mut self.nodes[i as usize];
            n.active = false;
            if has_parent(n.parent) {
                return Some(i);
            }
        }
        None
    }

    fn arcs_of(&self, i: u32) -> impl Iterator<Item = u32> + '_ {
        let mut a = self.nodes[i as usize].first_arc;
        std::iter::from_fn(move || {
            (a != NONE).then(|| {
                let cur = a;
                a = self.arcs[cur as usize].next;
                cur
            })
        })
    }

    /// Computes the maximum flow (= the minimum cut's cost) and the cut itself.
    pub fn maxflow(&mut self) -> f64 {
        for i in 0..self.nodes.len() as u32 {
            let n = &mut self.nodes[i as usize];
            n.ts = 0;
            if n.tr_cap != 0.0 {
                n.in_sink_tree = n.tr_cap < 0.0;
                n.parent = TERMINAL;
                n.dist = 1;
                self.set_active(i);
            } else {
                n.parent = NONE;
            }
        }
        let mut current: Option<u32> = None;
        loop {
            let i = match current.filter(|&c| has_parent(self.nodes[c as usize].parent)) {
                Some(c) => c,
                None => match self.next_active() {
                    Some(c) => c,
                    None => break,
                },
            };
            let bridge = self.grow(i);
            self.time += 1;
            match bridge {
                Some(a) => {
                    // Keep `i` marked active while it is the current node, so it is not queued twice.
                    self.nodes[i as usize].active = true;
                    self.augment(a);
                    while let Some(o) = self.orphans.pop_front() {
                        self.adopt(o);
                    }
                    self.nodes[i as usize].active = false;
                    current = Some(i);
                }
                None => current = None,
            }
        }
        self.flow
    }

    /// Grows the tree of `i` by one node's neighbourhood; returns an arc from the source
    /// tree to the sink tree when the trees touch.
    fn grow(&mut self, i: u32) -> Option<u32> {
        let sink = self.nodes[i as usize].in_sink_tree;
        let (its, idist) = (self.nodes[i as usize].ts, self.nodes[i as usize].dist);
        let mut a = self.nodes[i as usize].first_arc;
        while a != NONE {
            let arc = self.arcs[a as usize];
            let out_cap = if sink {
                self.arcs[(a ^ 1) as usize].r_cap
            } else {
                arc.r_cap
            };
            if out_cap > 0.0 {
                let j = arc.head;
                let nj = &mut self.nodes[j as usize];
                if !has_parent(nj.parent) {
                    nj.in_sink_tree = sink;
                    nj.parent = a ^ 1;
                    nj.ts = its;
                    nj.dist = idist + 1;
                    self.set_active(j);
                } else if nj.in_sink_tree != sink {
                    return Some(if sink { a ^ 1 } else { a });
                } else if nj.ts <= its && nj.dist > idist {
                    nj.parent = a ^ 1;
                    nj.ts = its;
                    nj.dist = idist + 1;
                }
            }
            a = arc.next;
        }
        None
    }

    fn set_orphan_front(&mut self, i: u32) {
        self.nodes[i as usize].parent = ORPHAN;
        self.orphans.push_front(i);
    }

    /// Pushes the bottleneck flow along source tree → `middle` → sink tree.
    fn augment(&mut self, middle: u32) {
        let tail = self.arcs[(middle ^ 1) as usize].head;
        let head = self.arcs[middle as usize].head;
        let mut b = self.arcs[middle as usize].r_cap;
        let mut i = tail;
        loop {
            let a = self.nodes[i as usize].parent;
            if a == TERMINAL {
                break;
            }
            b = b.min(self.arcs[(a ^ 1) as usize].r_cap);
            i = self.arcs[a as usize].head;
        }
        b = b.min(self.nodes[i as usize].tr_cap);
        let mut i = head;
        loop {
            let a = self.nodes[i as usize].parent;
            if a == TERMINAL {
                break;
            }
            b = b.min(self.arcs[a as usize].r_cap);
            i = self.arcs[a as usize].head;
        }
        b = b.min(-self.nodes[i as usize].tr_cap);

        self.arcs[(middle ^ 1) as usize].r_cap += b;
        self.arcs[middle as usize].r_cap -= b;
        for (start, sink) in [(tail, false), (head, true)] {
            let mut i = start;
            loop {
                let a = self.nodes[i as usize].parent;
                if a == TERMINAL {
                    break;
                }
                // Flow runs parent → i in the source tree and i → parent in the sink tree.
                let (fwd, back) = if sink { (a, a ^ 1) } else { (a ^ 1, a) };
                self.arcs[back as usize].r_cap += b;
                self.arcs[fwd as usize].r_cap -= b;
                let next = self.arcs[a as usize].head;
                if self.arcs[fwd as usize].r_cap == 0.0 {
                    self.set_orphan_front(i);
                }
                i = next;
            }
            let n = &mut self.nodes[i as usize];
            n.tr_cap += if sink { b } else { -b };
            if n.tr_cap == 0.0 {
                self.set_orphan_front(i);
            }
        }
        self.flow += f64::from(b);
    }

    /// Finds a new parent for orphan `i` in its own tree, or frees it.
    fn adopt(&mut self, i: u32) {
        let sink = self.nodes[i as usize].in_sink_tree;
        // Residual capacity from the neighbour `head(a0)` into `i` along the tree's direction.
        let cap_in = |g: &Self, a0: u32| {
            if sink {
                g.arcs[a0 as usize].r_cap
            } else {
                g.arcs[(a0 ^ 1) as usize].r_cap
            }
        };
        let mut d_min = u32::MAX;
        let mut a0_min = NONE;
        let arcs: Vec<u32> = self.arcs_of(i).collect();
        for &a0 in &arcs {
            if cap_in(self, a0) <= 0.0 {
                continue;
            }
            let mut j = self.arcs[a0 as usize].head;
            let nj = self.nodes[j as usize];
            if nj.in_sink_tree != sink || !has_parent(nj.parent) {
                continue;
            }
            // Does j still reach the terminal? Count the distance on the way.
            let mut d = 0u32;
            loop {
                let n = self.nodes[j as usize];
                if n.ts == self.time {
                    d += n.dist;
                    break;
                }
                d += 1;
                if n.parent == TERMINAL {
                    let n = &mut self.nodes[j as usize];
                    n.ts = self.time;
                    n.dist = 1;
                    break;
                }
                if n.parent == ORPHAN {
                    d = u32::MAX;
                    break;
                }
                j = self.arcs[n.parent as usize].head;
            }
            if d == u32::MAX {
                continue;
            }
            if d < d_min {
                a0_min = a0;
                d_min = d;
            }
            let mut j = self.arcs[a0 as usize].head;
            while self.nodes[j as usize].ts != self.time {
                let n = &mut self.nodes[j as usize];
                n.ts = self.time;
                n.dist = d;
                d -= 1;
                j = self.arcs[n.parent as usize].head;
            }
        }
        if a0_min != NONE {
            let n = &mut self.nodes[i as usize];
            n.parent = a0_min;
            n.ts = self.time;
            n.dist = d_min + 1;
            return;
        }
        // No way back to the terminal: free `i`, wake its neighbours, orphan its children.
        for &a0 in &arcs {
            let j = self.arcs[a0 as usize].head;
            let nj = self.nodes[j as usize];
            if nj.in_sink_tree != sink || !has_parent(nj.parent) {
                continue;
            }
            if cap_in(self, a0) > 0.0 {
                self.set_active(j);
            }
            if nj.parent != TERMINAL
                && nj.parent != ORPHAN
                && self.arcs[nj.parent as usize].head == i
            {
                self.nodes[j as usize].parent = ORPHAN;
                self.orphans.push_back(j);
            }
        }
        self.nodes[i as usize].parent = NONE;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use smalpets_core::rng::{Rng, SeededRng, seeded};

    /// A small integer capacity, zero with probability `p_zero`.
    fn cap(rng: &mut SeededRng, p_zero: f32) -> f32 {
        if rng.random::<f32>() < p_zero {
            0.0
        } else {
            (rng.random::<f32>() * 10.0).round()
        }
    }

    /// Cost of the cut that puts `src[i]` nodes on the source side.
    fn cut_cost(t: &[(f32, f32)], e: &[(usize, usize, f32, f32)], src: &[bool]) -> f64 {
        let mut c = 0.0f64;
        for (i, &(cs, ct)) in t.iter().enumerate() {
            c += f64::from(if src[i] { ct } else { cs });
        }
        for &(i, j, cap, rev) in e {
            if src[i] && !src[j] {
                c += f64::from(cap);
            }
            if src[j] && !src[i] {
                c += f64::from(rev);
            }
        }
        c
    }

    #[test]
    fn matches_brute_force_min_cut_on_random_small_graphs() {
        let mut rng = seeded(11);
        for trial in 0..400 {
            let n = 2 + trial % 8;
            let t: Vec<(f32, f32)> = (0..n)
                .map(|_| (cap(&mut rng, 0.3), cap(&mut rng, 0.3)))
                .collect();
            let mut e = Vec::new();
            for i in 0..n {
                for j in i + 1..n {
                    if rng.random::<f32>() < 0.5 {
                        e.push((i, j, cap(&mut rng, 0.1), cap(&mut rng, 0.1)));
                    }
                }
            }
            let mut g = Graph::new(n, e.len());
            for (i, &(cs, ct)) in t.iter().enumerate() {
                g.add_tweights(i, cs, ct);
            }
            for &(i, j, cap, rev) in &e {
                g.add_edge(i, j, cap, rev);
            }
            let flow = g.maxflow();
            let best = (0..1u32 << n)
                .map(|m| {
                    let src: Vec<bool> = (0..n).map(|i| m >> i & 1 == 1).collect();
                    cut_cost(&t, &e, &src)
                })
                .fold(f64::INFINITY, f64::min);
            let src: Vec<bool> = (0..n).map(|i| g.is_source(i)).collect();
            assert!(
                (flow - best).abs() < 1e-6,
                "trial {trial}: flow {flow}, min cut {best}"
            );
            assert!(
                (cut_cost(&t, &e, &src) - best).abs() < 1e-6,
                "trial {trial}: the returned cut is not minimal"
            );
        }
    }
}
