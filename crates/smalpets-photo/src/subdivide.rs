//! Midpoint (1-to-4) subdivision of the body mesh, so that per-vertex colours can hold
//! the photo's detail: the built-in body's faces are a few photo pixels across, two
//! levels bring them to about a pixel. Each new vertex remembers the edge it splits,
//! so positions of any pose subdivide the same way and the left/right symmetry map
//! carries over (the midpoint of (a, b) mirrors to the midpoint of (sym a, sym b)).

use std::collections::HashMap;

/// A subdivided topology: faces over the original vertices plus edge midpoints.
#[derive(Debug, Clone, PartialEq)]
pub struct Subdivision {
    pub faces: Vec<[u32; 3]>,
    /// Number of vertices after subdivision.
    pub num_verts: usize,
    /// Per level, each vertex's two parents in the previous level's numbering (`(i, i)`
    /// for a vertex carried over, the split edge for a midpoint).
    steps: Vec<Vec<(u32, u32)>>,
}

impl Subdivision {
    /// `levels` rounds of midpoint subdivision of `faces` over `num_verts` vertices.
    pub fn new(faces: &[[u32; 3]], num_verts: usize, levels: usize) -> Self {
        let mut faces = faces.to_vec();
        let mut n = num_verts;
        let mut steps = Vec::new();
        for _ in 0..levels {
            let mut mid: HashMap<(u32, u32), u32> = HashMap::new();
            let mut step: Vec<(u32, u32)> = (0..n as u32).map(|i| (i, i)).collect();
            let mut out = Vec::with_capacity(4 * faces.len());
            for f in &faces {
                let mut m = [0u32; 3];
                for k in 0..3 {
                    let (a, b) = (f[k], f[(k + 1) % 3]);
                    let key = (a.min(b), a.max(b));
                    m[k] = *mid.entry(key).or_insert_with(|| {
                        step.push(key);
                        (step.len() - 1) as u32
                    });
                }
                let [a, b, c] = *f;
                out.extend_from_slice(&[[a, m[0], m[2]], [m[0], b, m[1]], [m[2], m[1], c], m]);
            }
            n = step.len();
            faces = out;
            steps.push(step);
        }
        Self {
            faces,
            num_verts: n,
            steps,
        }
    }

    /// Subdivided positions (or any per-vertex attribute of width `dim`) from the
    /// original ones.
    pub fn apply(&self, values: &[f32], dim: usize) -> Vec<f32> {
        let mut cur = values.to_vec();
        for step in &self.steps {
            let mut next = Vec::with_capacity(step.len() * dim);
            for &(a, b) in step {
                for c in 0..dim {
                    next.push(0.5 * (cur[a as usize * dim + c] + cur[b as usize * dim + c]));
                }
            }
            cur = next;
        }
        cur
    }

    /// The mirror map of the subdivided vertices from the original one.
    pub fn symmetry(&self, sym: &[u32]) -> Vec<u32> {
        let mut cur = sym.to_vec();
        for step in &self.steps {
            let index: HashMap<(u32, u32), u32> = step
                .iter()
                .enumerate()
                .map(|(i, &k)| (k, i as u32))
                .collect();
            cur = step
                .iter()
                .enumerate()
                .map(|(i, &(a, b))| {
                    let (sa, sb) = (cur[a as usize], cur[b as usize]);
                    let key = if a == b {
                        (sa, sa)
                    } else {
                        (sa.min(sb), sa.max(sb))
                    };
                    // An edge whose mirror is not an edge cannot occur on a mirrored
                    // mesh; such a vertex maps to itself.
                    index.get(&key).copied().unwrap_or(i as u32)
                })
                .collect();
        }
        cur
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_level_quadruples_faces_and_mirrors_midpoints() {
        // Two triangles mirrored across x = 0: vertices 0 (x=-1) ↔ 2 (x=1), 1 and 3 on the axis.
        let faces = [[0, 1, 3], [2, 3, 1]];
        let verts = [-1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, -1.0, 0.0];
        let s = Subdivision::new(&faces, 4, 1);
        assert_eq!(s.faces.len(), 8);
        assert_eq!(s.num_verts, 4 + 5);
        let v = s.apply(&verts, 3);
        let sym = s.symmetry(&[2, 1, 0, 3]);
        for i in 0..s.num_verts {
            let j = sym[i] as usize;
            assert!((v[3 * i] + v[3 * j]).abs() < 1e-6, "x mirrors");
            assert!((v[3 * i + 1] - v[3 * j + 1]).abs() < 1e-6, "y stays");
        }
        let two = Subdivision::new(&faces, 4, 2);
        assert_eq!(two.faces.len(), 32);
        assert_eq!(two.apply(&verts, 3).len(), 3 * two.num_verts);
    }
}
