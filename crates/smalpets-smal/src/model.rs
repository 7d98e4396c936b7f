//! The in-memory body model shared by every loader, the builder and LBS.
//!
//! Layouts are flat `Vec<f32>` in row-major order so they map one-to-one onto the
//! tensors of the model file and onto numpy arrays of the official pickle.

/// A sparse matrix stored by rows: row `r` holds `(col, value)` pairs
/// `entries[offsets[r]..offsets[r + 1]]`. Used for the joint regressor (joint → vertices)
/// and for skinning weights (vertex → joints).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SparseRows {
    pub offsets: Vec<u32>,
    pub cols: Vec<u32>,
    pub values: Vec<f32>,
}

impl SparseRows {
    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// The `(col, value)` pairs of row `r`.
    pub fn row(&self, r: usize) -> impl Iterator<Item = (usize, f32)> + '_ {
        let (a, b) = (self.offsets[r] as usize, self.offsets[r + 1] as usize);
        self.cols[a..b]
            .iter()
            .zip(&self.values[a..b])
            .map(|(&c, &v)| (c as usize, v))
    }

    /// Builds from a dense row-major `rows × cols` matrix, keeping entries with |v| > `eps`.
    pub fn from_dense(dense: &[f32], rows: usize, cols: usize, eps: f32) -> Self {
        let mut out = SparseRows {
            offsets: vec![0],
            ..Default::default()
        };
        for r in 0..rows {
            for c in 0..cols {
                let v = dense[r * cols + c];
                if v.abs() > eps {
                    out.cols.push(c as u32);
                    out.values.push(v);
                }
            }
            out.offsets.push(out.cols.len() as u32);
        }
        out
    }

    /// The dense row-major `rows × cols` matrix.
    pub fn to_dense(&self, cols: usize) -> Vec<f32> {
        let mut d = vec![0.0; self.rows() * cols];
        for r in 0..self.rows() {
            for (c, v) in self.row(r) {
                d[r * cols + c] += v;
            }
        }
        d
    }
}

/// A shape family (cat, dog, horse, …): a Gaussian prior over β.
#[derive(Debug, Clone, PartialEq)]
pub struct ShapeFamily {
    pub name: String,
    /// Mean β, length = number of shape coefficients.
    pub mean: Vec<f32>,
    /// Covariance, row-major `n × n` with n = `mean.len()`.
    pub cov: Vec<f32>,
}

/// A Gaussian prior over the full pose vector (35 × 3 axis-angle, root included).
#[derive(Debug, Clone, PartialEq)]
pub struct PosePrior {
    /// Mean pose, length = 3 × joints.
    pub mean: Vec<f32>,
    /// Precision (inverse covariance) or its Cholesky-like factor `pic` with
    /// `pic · picᵀ = Σ⁻¹`, row-major `n × n`; the loss is ‖(θ − μ)ᵀ pic‖².
    pub pic: Vec<f32>,
}

/// A SMAL-style body model. Invariants (checked by `validate`): every array agrees in
/// size with `v_template`, `faces` and `parents`; `parents` is a tree rooted at joint 0
/// (`parents[0] == -1`, `parents[j] < j` not required but acyclic); skinning weights are
/// non-negative and sum to 1 per vertex; every number is finite.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyModel {
    /// Human-readable name ("built-in quadruped", "smal_CVPR2017", …).
    pub name: String,
    /// Template vertices, `V × 3`, in the SMAL frame (x forward, y left, z up).
    pub v_template: Vec<f32>,
    /// Triangles, `F × 3`, counter-clockwise seen from outside.
    pub faces: Vec<[u32; 3]>,
    /// Shape directions, `K × V × 3` (β_k scales direction k).
    pub shapedirs: Vec<f32>,
    /// Pose blend shapes, `P × V × 3` with P = 9 × (J − 1), driven by (R_j − I) of the
    /// non-root joints; absent for models without them.
    pub posedirs: Option<Vec<f32>>,
    /// Joint regressor, `J` rows over `V` columns.
    pub j_regressor: SparseRows,
    /// Skinning weights, `V` rows over `J` columns.
    pub weights: SparseRows,
    /// Parent of each joint; -1 for the root.
    pub parents: Vec<i32>,
    pub joint_names: Vec<String>,
    /// Mirror partner of each vertex (left ↔ right; centre vertices map to themselves).
    pub sym_idx: Option<Vec<u32>>,
    /// Per-face part label (index into `joint_names`), when known.
    pub face_parts: Option<Vec<u32>>,
    pub families: Vec<ShapeFamily>,
    pub pose_prior: Option<PosePrior>,
}

impl BodyModel {
    pub fn num_verts(&self) -> usize {
        self.v_template.len() / 3
    }
    pub fn num_faces(&self) -> usize {
        self.faces.len()
    }
    pub fn num_joints(&self) -> usize {
        self.parents.len()
    }
    pub fn num_betas(&self) -> usize {
        let v = self.num_verts() * 3;
        self.shapedirs.len().checked_div(v).unwrap_or(0)
    }
    /// Index of a joint by its exact name.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joint_names.iter().position(|n| n == name)
    }
    /// A family prior by name (case-insensitive).
    pub fn family(&self, name: &str) -> Option<&ShapeFamily> {
        self.families
            .iter()
            .find(|f| f.name.eq_ignore_ascii_case(name))
    }
}

/// SMAL's 35 joint names in model order; the built-in quadruped uses the same.
pub const SMAL_JOINT_NAMES: [&str; 35] = [
    "pelvis",
    "pelvis0",
    "spine",
    "spine0",
    "spine1",
    "spine2",
    "spine3",
    "LLeg1",
    "LLeg2",
    "LLeg3",
    "LFoot",
    "RLeg1",
    "RLeg2",
    "RLeg3",
    "RFoot",
    "Neck",
    "Head",
    "LLegBack1",
    "LLegBack2",
    "LLegBack3",
    "LFootBack",
    "RLegBack1",
    "RLegBack2",
    "RLegBack3",
    "RFootBack",
    "Tail1",
    "Tail2",
    "Tail3",
    "Tail4",
    "Tail5",
    "Tail6",
    "Tail7",
    "Mouth",
    "LEar",
    "REar",
];

/// A leg's joints (SMAL names), from the body out to the paw (shoulder or hip, elbow
/// or knee, wrist or hock, paw), and whether it is a front leg.
pub struct Leg {
    pub joints: [&'static str; 4],
    pub front: bool,
}

/// The four legs of SMAL's tree (and the built-in quadruped's): the fit's leg search
/// swings them, the gaits swing them, the ground lock turns them, a fitted body's
/// posture is read off their heights.
pub const LEGS: [Leg; 4] = [
    Leg {
        joints: ["LLegBack1", "LLegBack2", "LLegBack3", "LFootBack"],
        front: false,
    },
    Leg {
        joints: ["LLeg1", "LLeg2", "LLeg3", "LFoot"],
        front: true,
    },
    Leg {
        joints: ["RLegBack1", "RLegBack2", "RLegBack3", "RFootBack"],
        front: false,
    },
    Leg {
        joints: ["RLeg1", "RLeg2", "RLeg3", "RFoot"],
        front: true,
    },
];

/// SMAL's kinematic tree: the parent of each joint in [`SMAL_JOINT_NAMES`] (-1: root).
pub const SMAL_PARENTS: [i32; 35] = [
    -1, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 6, 11, 12, 13, 6, 15, 0, 17, 18, 19, 0, 21, 22, 23, 0, 25,
    26, 27, 28, 29, 30, 16, 16, 16,
];
