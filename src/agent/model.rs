//! The actor-critic's shape, its flat parameter layout (shared by both backends and the checkpoint
//! table) and its initialisation (REFERENCE_SPEC §C).
//!
//! ```text
//! obs (24) ─► GRU(24→H) ─► h ─┬─► actor0 (H, tanh) ─► actor1 (H, tanh) ─┬─► policy head (4 logits)
//!                             │                                       └─► aux heads
//!                             └─► critic0 (H, tanh) ─► critic1 (H, tanh) ─► value head (1)
//! ```
//! Every matrix is stored row-major as PyTorch stores it: `(out, in)`.

use crate::aux_tasks::{AuxKind, AuxTask};
use crate::maze::rng::FastRng;
use nalgebra::DMatrix;

/// Output kind of one auxiliary head.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HeadKind {
    /// `Linear(H, 1)`, trained by ½·MSE.
    Numeric,
    /// `Linear(H, classes)` → softmax probabilities.
    Categorical(usize),
}

/// One auxiliary head attached to the final actor layer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AuxHead {
    pub task: AuxTask,
    pub kind: HeadKind,
}

impl AuxHead {
    pub fn outputs(&self) -> usize {
        match self.kind {
            HeadKind::Numeric => 1,
            HeadKind::Categorical(c) => c,
        }
    }
}

/// The network's sizes and heads.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ModelSpec {
    pub obs_dim: usize,
    /// Hidden width of the GRU and every MLP layer (16 in the paper, 64 for the comparison agents).
    pub width: usize,
    pub actions: usize,
    pub aux_heads: Vec<AuxHead>,
}

impl ModelSpec {
    /// The paper's network for a condition: one head per supervised task (reward tasks have none).
    pub fn for_tasks(width: usize, tasks: &[AuxTask]) -> ModelSpec {
        let aux_heads = tasks
            .iter()
            .filter_map(|&task| match task.kind() {
                AuxKind::Numeric => Some(AuxHead {
                    task,
                    kind: HeadKind::Numeric,
                }),
                AuxKind::Categorical { classes } => Some(AuxHead {
                    task,
                    kind: HeadKind::Categorical(classes),
                }),
                AuxKind::Reward => None,
            })
            .collect();
        ModelSpec {
            obs_dim: crate::maze::geometry::OBS_DIM,
            width,
            actions: 4,
            aux_heads,
        }
    }

    pub fn numeric_heads(&self) -> usize {
        self.aux_heads
            .iter()
            .filter(|h| h.kind == HeadKind::Numeric)
            .count()
    }

    /// The tensors in the reference's parameter order (§C.2).
    pub fn layout(&self) -> ParamLayout {
        let (i, h, a) = (self.obs_dim, self.width, self.actions);
        let mut l = ParamLayout::default();
        l.push("gru.weight_ih", &[3 * h, i], 1.0);
        l.push("gru.weight_hh", &[3 * h, h], 1.0);
        l.push("gru.bias_ih", &[3 * h], 0.0);
        l.push("gru.bias_hh", &[3 * h], 0.0);
        let sqrt2 = std::f32::consts::SQRT_2;
        for k in 0..2 {
            l.push(&format!("critic{k}.weight"), &[h, h], sqrt2);
            l.push(&format!("critic{k}.bias"), &[h], 0.0);
            l.push(&format!("actor{k}.weight"), &[h, h], sqrt2);
            l.push(&format!("actor{k}.bias"), &[h], 0.0);
        }
        l.push("critic_head.weight", &[1, h], sqrt2);
        l.push("critic_head.bias", &[1], 0.0);
        for (k, head) in self.aux_heads.iter().enumerate() {
            let gain = match head.kind {
                HeadKind::Numeric => sqrt2,
                HeadKind::Categorical(_) => 0.01,
            };
            l.push(
                &format!("aux{k}.{}.weight", head.task.name()),
                &[head.outputs(), h],
                gain,
            );
            l.push(
                &format!("aux{k}.{}.bias", head.task.name()),
                &[head.outputs()],
                0.0,
            );
        }
        l.push("policy.weight", &[a, h], 0.01);
        l.push("policy.bias", &[a], 0.0);
        l
    }
}

/// One tensor of the flat parameter vector.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamEntry {
    pub name: String,
    pub shape: Vec<usize>,
    pub offset: usize,
    pub len: usize,
    /// Orthogonal-init gain for matrices; biases start at zero.
    pub gain: f32,
}

/// All tensors of a model laid end to end in one `Vec<f32>`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ParamLayout {
    pub entries: Vec<ParamEntry>,
    pub total: usize,
}

impl ParamLayout {
    fn push(&mut self, name: &str, shape: &[usize], gain: f32) {
        let len = shape.iter().product();
        self.entries.push(ParamEntry {
            name: name.to_string(),
            shape: shape.to_vec(),
            offset: self.total,
            len,
            gain,
        });
        self.total += len;
    }

    pub fn get(&self, name: &str) -> Option<&ParamEntry> {
        self.entries.iter().find(|e| e.name == name)
    }

    /// Fresh parameters: orthogonal matrices with their gains, zero biases (§C.2).
    pub fn init(&self, seed: u64) -> Vec<f32> {
        let mut rng = FastRng::new(seed);
        let mut params = vec![0.0f32; self.total];
        for e in &self.entries {
            if let [rows, cols] = e.shape[..] {
                let w = orthogonal(rows, cols, e.gain, &mut rng);
                params[e.offset..e.offset + e.len].copy_from_slice(&w);
            }
        }
        params
    }
}

/// Standard normal by Box–Muller.
fn normal(rng: &mut FastRng) -> f64 {
    let u1 = 1.0 - rng.next_f64();
    let u2 = rng.next_f64();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// PyTorch's `orthogonal_`: QR of a Gaussian matrix (transposed if wide), columns signed by diag(R),
/// scaled by `gain`. Returns the `rows × cols` matrix row-major.
pub fn orthogonal(rows: usize, cols: usize, gain: f32, rng: &mut FastRng) -> Vec<f32> {
    let (r, c) = if rows < cols {
        (cols, rows)
    } else {
        (rows, cols)
    };
    let a = DMatrix::<f64>::from_fn(r, c, |_, _| normal(rng));
    let qr = a.qr();
    let mut q = qr.q();
    let rm = qr.r();
    for j in 0..c {
        if rm[(j, j)] < 0.0 {
            q.column_mut(j).neg_mut();
        }
    }
    let mut out = vec![0.0f32; rows * cols];
    for i in 0..rows {
        for j in 0..cols {
            let v = if rows < cols { q[(j, i)] } else { q[(i, j)] };
            out[i * cols + j] = gain * v as f32;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_network_has_3189_parameters() {
        let spec = ModelSpec::for_tasks(16, &[]);
        assert_eq!(spec.layout().total, 3189);
        let names: Vec<String> = spec
            .layout()
            .entries
            .iter()
            .map(|e| e.name.clone())
            .collect();
        assert_eq!(names[0], "gru.weight_ih");
        assert_eq!(names[4], "critic0.weight");
        assert_eq!(names[6], "actor0.weight");
        assert_eq!(names[12], "critic_head.weight");
        assert_eq!(names.last().unwrap(), "policy.bias");
    }

    #[test]
    fn aux_heads_sit_before_the_policy_head() {
        let spec = ModelSpec::for_tasks(
            16,
            &[
                AuxTask::FacedWall,
                AuxTask::GoalDistance,
                AuxTask::ExploreBonus,
            ],
        );
        assert_eq!(spec.aux_heads.len(), 2);
        let l = spec.layout();
        assert_eq!(l.entries[14].shape, vec![4, 16]);
        assert_eq!(l.entries[16].shape, vec![1, 16]);
        assert_eq!(l.total, 3189 + 4 * 17 + 17);
    }

    #[test]
    fn orthogonal_init_has_orthonormal_columns_or_rows() {
        let mut rng = FastRng::new(3);
        for (rows, cols) in [(48, 24), (16, 16), (4, 16)] {
            let w = orthogonal(rows, cols, 1.0, &mut rng);
            let m = DMatrix::from_row_slice(rows, cols, &w).map(f64::from);
            let gram = if rows >= cols {
                m.transpose() * &m
            } else {
                &m * m.transpose()
            };
            let n = rows.min(cols);
            for i in 0..n {
                for j in 0..n {
                    let want = if i == j { 1.0 } else { 0.0 };
                    assert!(
                        (gram[(i, j)] - want).abs() < 1e-5,
                        "{rows}x{cols} ({i},{j})"
                    );
                }
            }
        }
        let w = orthogonal(4, 16, 0.01, &mut rng);
        let row_norm: f32 = w[..16].iter().map(|v| v * v).sum::<f32>().sqrt();
        assert!((row_norm - 0.01).abs() < 1e-6);
    }
}
