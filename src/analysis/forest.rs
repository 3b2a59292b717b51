//! A deterministic random forest for small tabular classification (a few dozen numeric features, a
//! handful of classes, hundreds to thousands of rows): Breiman's recipe of CART trees grown on
//! bootstrap samples, Gini impurity, and a random subset of features tried at each split; class
//! probabilities are the mean of the trees' leaf class frequencies.
//!
//! Everything is reproducible from the seed alone: each tree draws from its own generator, so the
//! forest is bitwise the same whether its trees are grown on one thread or several. A fitted forest
//! flattens into one [`Table`] (one row per node) so it can be a cached Parquet stage output, and
//! [`Forest::from_table`] checks such a table fully before trusting it, since a file on disk may have
//! been edited or truncated by anything.

use crate::maze::rng::FastRng;
use crate::schemas::strategy_model::ForestNodes;
use crate::table::{Table, TableError};
use std::fmt::Display;
use std::str::FromStr;

/// Hyper-parameters of [`Forest::fit`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ForestParams {
    /// Number of trees (at least 1).
    pub trees: usize,
    /// Maximum number of splits on any root-to-leaf path (0 makes every tree a single leaf).
    pub max_depth: usize,
    /// Fewest bootstrap draws a leaf may hold (at least 1); a split leaving fewer on either side is
    /// not considered.
    pub min_samples_leaf: usize,
    /// Features tried at each split; `None` is `round(√n_features)`, the usual choice for
    /// classification, which decorrelates the trees without starving them of good splits.
    pub features_per_split: Option<usize>,
    /// Seed of the whole forest.
    pub seed: u64,
}

impl Default for ForestParams {
    fn default() -> Self {
        ForestParams {
            trees: 200,
            max_depth: 12,
            min_samples_leaf: 1,
            features_per_split: None,
            seed: 0,
        }
    }
}

/// Error fitting a forest or reading one from a table; names the offending row and feature, or
/// tree and node.
#[derive(Debug, thiserror::Error)]
pub enum ForestError {
    #[error("no training rows")]
    NoRows,
    #[error("the training rows have no features")]
    NoFeatures,
    #[error("{rows} training rows but {labels} labels")]
    LabelCount { rows: usize, labels: usize },
    #[error("{rows} training rows or {features} features is more than a forest can index")]
    TooLarge { rows: usize, features: usize },
    #[error("row {row} has {found} features, row 0 has {expected}")]
    Ragged {
        row: usize,
        found: usize,
        expected: usize,
    },
    #[error("row {row}: label {label} is not below n_classes = {n_classes}")]
    Label {
        row: usize,
        label: usize,
        n_classes: usize,
    },
    #[error("row {row}, feature {feature}: value {value} is not finite")]
    NonFinite {
        row: usize,
        feature: usize,
        value: f64,
    },
    #[error("{name} = {value}: {message}")]
    Param {
        name: &'static str,
        value: String,
        message: String,
    },
    #[error(transparent)]
    Table(#[from] TableError),
    #[error("{table}: metadata `{key}`: {message}")]
    Meta {
        table: String,
        key: String,
        message: String,
    },
    #[error("{table}: row {row}: {message}")]
    Layout {
        table: String,
        row: usize,
        message: String,
    },
    #[error("{table}: tree {tree}, node {node}: {message}")]
    Node {
        table: String,
        tree: usize,
        node: usize,
        message: String,
    },
}

/// One tree node. Indices are `u32` so a node is 24 bytes and a tree of a few thousand nodes stays
/// in the L1/L2 cache while rows run down it.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Node {
    /// Rows with `row[feature] <= threshold` go to `left`, the others (NaN included) to `right`.
    Split {
        feature: u32,
        threshold: f64,
        left: u32,
        right: u32,
    },
    /// The `leaf`-th class distribution of the tree.
    Leaf { leaf: u32 },
}

/// Nodes in preorder (root first, every split's children after it) and the leaves' class
/// distributions, `n_classes` values per leaf, stored flat so a prediction reads one contiguous slice.
#[derive(Debug, Clone, PartialEq)]
struct Tree {
    nodes: Vec<Node>,
    proba: Vec<f64>,
}

impl Tree {
    /// The `leaf`-th class distribution.
    fn distribution(&self, leaf: u32, n_classes: usize) -> &[f64] {
        let at = leaf as usize * n_classes;
        &self.proba[at..at + n_classes]
    }

    /// The class distribution of the leaf `row` falls into.
    fn leaf(&self, row: &[f64], n_classes: usize) -> &[f64] {
        let mut i = 0;
        loop {
            match self.nodes[i] {
                Node::Split {
                    feature,
                    threshold,
                    left,
                    right,
                } => {
                    i = if row[feature as usize] <= threshold {
                        left
                    } else {
                        right
                    } as usize;
                }
                Node::Leaf { leaf } => return self.distribution(leaf, n_classes),
            }
        }
    }

    /// Adds to `out[r·k..(r+1)·k]` (`k` classes) the class distribution of the leaf each row `r` of a
    /// block of `n` rows reaches; `columns` holds the block feature-major (`columns[f·n + r]`).
    ///
    /// Rather than walking each row from the root (a chain of dependent loads per row, and a
    /// mispredicted branch at about every other node), the whole block descends at once: each split
    /// [`partition`]s its rows' indices in `order` as fitting partitioned the samples, so every node
    /// is read once per block, the comparisons are independent of one another, and no row takes a
    /// step past its leaf. `order` and `stack` are the caller's buffers, reused across trees.
    fn route(
        &self,
        columns: &[f64],
        n: usize,
        k: usize,
        out: &mut [f64],
        order: &mut Vec<u32>,
        stack: &mut Vec<(u32, usize, usize)>,
    ) {
        order.clear();
        order.extend(0..n as u32);
        stack.clear();
        stack.push((0, 0, n));
        while let Some((node, lo, hi)) = stack.pop() {
            match self.nodes[node as usize] {
                Node::Leaf { leaf } => {
                    let p = self.distribution(leaf, k);
                    for &r in &order[lo..hi] {
                        let r = r as usize;
                        for (a, b) in out[r * k..(r + 1) * k].iter_mut().zip(p) {
                            *a += b;
                        }
                    }
                }
                Node::Split {
                    feature,
                    threshold,
                    left,
                    right,
                } => {
                    let f = feature as usize;
                    let column = &columns[f * n..(f + 1) * n];
                    let mid = lo + partition(&mut order[lo..hi], column, threshold);
                    if mid < hi {
                        stack.push((right, mid, hi));
                    }
                    if lo < mid {
                        stack.push((left, lo, mid));
                    }
                }
            }
        }
    }
}

/// Rows per block of [`Forest::predict_proba_many`]: a block of a few dozen features (~250 KB at 30)
/// stays in the L2 cache while every tree routes it, and is large enough that a node's fixed cost is
/// shared by many rows.
const BLOCK: usize = 1024;

/// A fitted random forest. One row is predicted by [`Forest::predict_proba`] or [`Forest::predict`];
/// many rows, several times faster, by [`Forest::predict_proba_many`] or [`Forest::predict_many`].
#[derive(Debug, Clone, PartialEq)]
pub struct Forest {
    n_classes: usize,
    n_features: usize,
    params: ForestParams,
    trees: Vec<Tree>,
    oob_accuracy: Option<f64>,
    importances: Vec<f64>,
    /// Each class's share of the training rows.
    class_shares: Vec<f64>,
}

/// The training data as the tree growers read it: feature-major, so gathering one feature over a
/// node's samples walks one contiguous column.
struct Data<'a> {
    columns: Vec<Vec<f64>>,
    y: &'a [usize],
    n_classes: usize,
    features_per_split: usize,
    max_depth: usize,
    min_samples_leaf: usize,
}

/// One grown tree plus what the forest needs from its fit: which rows its bootstrap drew (for the
/// out-of-bag estimate) and its impurity decrease per feature (for the importances).
struct Grown {
    tree: Tree,
    in_bag: Vec<bool>,
    gains: Vec<f64>,
}

/// The best split found at a node.
struct Split {
    feature: usize,
    threshold: f64,
    /// `Σ left_count² / n_left + Σ right_count² / n_right`: larger is purer (see [`best_split`]).
    score: f64,
}

/// A node waiting to be grown: its samples `samples[lo..hi]`, depth, and the split node whose
/// `left` or `right` it becomes.
struct Task {
    lo: usize,
    hi: usize,
    depth: usize,
    parent: Option<(usize, bool)>,
}

/// Reusable buffers of one tree's growth, so a node allocates nothing.
struct Scratch {
    features: Vec<usize>,
    pairs: Vec<(f64, usize)>,
    left: Vec<usize>,
    right: Vec<usize>,
}

/// The threshold between two neighbouring distinct values `a < b` of a sorted feature: their
/// midpoint, the threshold farthest from both training values and so the least sensitive to where
/// unseen values between them fall. When `a` and `b` are adjacent floats the midpoint rounds to one of
/// them; falling back to `a` keeps the training partition exact (`a` left, `b` right).
fn midpoint(a: f64, b: f64) -> f64 {
    // Halving first cannot overflow, unlike `(a + b) / 2` near ±f64::MAX.
    let mid = a / 2.0 + b / 2.0;
    if a <= mid && mid < b {
        mid
    } else {
        a
    }
}

/// Reorders the row indices `part` so those whose value in `column` is `<= threshold` come first, and
/// returns how many they are. A branch-free Lomuto pass: every index is swapped into place and the
/// boundary advances by the comparison's outcome, so the CPU never guesses a comparison (random
/// data would make it guess wrong half the time) and each step's comparison is independent of the
/// previous ones. The order within each side is not kept; nothing depends on it.
fn partition(part: &mut [u32], column: &[f64], threshold: f64) -> usize {
    let mut mid = 0;
    for i in 0..part.len() {
        let r = part[i];
        let goes_left = column[r as usize] <= threshold;
        part[i] = part[mid];
        part[mid] = r;
        mid += usize::from(goes_left);
    }
    mid
}

/// Index of the largest value, the lowest index on ties (so equal votes go to the lower class).
fn arg_max(values: &[f64]) -> usize {
    let mut best = 0;
    for (k, &v) in values.iter().enumerate() {
        if v > values[best] {
            best = k;
        }
    }
    best
}

/// The best Gini split of the node holding `samples` (class counts `counts`), or `None` when no
/// tried feature can split it within `min_samples_leaf`.
///
/// Minimising the children's size-weighted Gini impurity `n_l·(1 − Σp_l²) + n_r·(1 − Σp_r²)` is
/// maximising `Σc_l²/n_l + Σc_r²/n_r` (`c` class counts); those sums of squares update in O(1) as one
/// sample moves from right to left, so a feature costs one sort plus one pass over the node.
///
/// Features are tried in a random order until `features_per_split` of them have been found that
/// are not constant on the node: a constant feature offers no split, and counting it would turn nodes
/// into leaves merely because the draw was unlucky (scikit-learn does the same).
fn best_split(
    data: &Data,
    samples: &[u32],
    counts: &[usize],
    rng: &mut FastRng,
    scratch: &mut Scratch,
) -> Option<Split> {
    let n = samples.len();
    let min_leaf = data.min_samples_leaf;
    let parent_sq: u64 = counts.iter().map(|&c| (c as u64) * (c as u64)).sum();
    let n_features = scratch.features.len();
    let mut best: Option<Split> = None;
    let mut tried = 0;
    for k in 0..n_features {
        if tried == data.features_per_split {
            break;
        }
        // One step of a Fisher–Yates shuffle: a uniform draw among the features not yet tried.
        let j = k + rng.below((n_features - k) as u32) as usize;
        scratch.features.swap(k, j);
        let f = scratch.features[k];
        let column = &data.columns[f];
        scratch.pairs.clear();
        scratch.pairs.extend(
            samples
                .iter()
                .map(|&i| (column[i as usize], data.y[i as usize])),
        );
        scratch.pairs.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        let pairs = &scratch.pairs;
        if pairs[0].0 == pairs[n - 1].0 {
            continue;
        }
        tried += 1;
        scratch.left.iter_mut().for_each(|c| *c = 0);
        scratch.right.copy_from_slice(counts);
        let (mut left_sq, mut right_sq) = (0u64, parent_sq);
        for i in 0..n - 1 {
            let c = pairs[i].1;
            left_sq += 2 * scratch.left[c] as u64 + 1;
            scratch.left[c] += 1;
            right_sq -= 2 * scratch.right[c] as u64 - 1;
            scratch.right[c] -= 1;
            let (n_left, n_right) = (i + 1, n - i - 1);
            if pairs[i].0 == pairs[i + 1].0 || n_left < min_leaf || n_right < min_leaf {
                continue;
            }
            let score = left_sq as f64 / n_left as f64 + right_sq as f64 / n_right as f64;
            if best.as_ref().is_none_or(|b| score > b.score) {
                best = Some(Split {
                    feature: f,
                    threshold: midpoint(pairs[i].0, pairs[i + 1].0),
                    score,
                });
            }
        }
    }
    best
}

/// Grows one tree on a bootstrap sample drawn from `FastRng::new(seed)`.
///
/// Nodes are grown from an explicit stack rather than by recursion, so a deep tree cannot overflow a
/// thread's stack; taking the left child first numbers the nodes in preorder.
fn grow(data: &Data, seed: u64) -> Grown {
    let n = data.y.len();
    let k = data.n_classes;
    let mut rng = FastRng::new(seed);
    let mut in_bag = vec![false; n];
    let mut samples: Vec<u32> = (0..n)
        .map(|_| {
            let i = rng.below(n as u32);
            in_bag[i as usize] = true;
            i
        })
        .collect();
    let mut scratch = Scratch {
        features: (0..data.columns.len()).collect(),
        pairs: Vec::with_capacity(n),
        left: vec![0; k],
        right: vec![0; k],
    };
    let mut gains = vec![0.0; data.columns.len()];
    let mut nodes: Vec<Node> = Vec::new();
    let mut proba: Vec<f64> = Vec::new();
    let mut counts = vec![0usize; k];
    let mut stack = vec![Task {
        lo: 0,
        hi: n,
        depth: 0,
        parent: None,
    }];
    while let Some(task) = stack.pop() {
        let index = nodes.len();
        if let Some((parent, is_left)) = task.parent {
            if let Node::Split { left, right, .. } = &mut nodes[parent] {
                *if is_left { left } else { right } = index as u32;
            }
        }
        let node_samples = &mut samples[task.lo..task.hi];
        let size = node_samples.len();
        counts.iter_mut().for_each(|c| *c = 0);
        for &i in node_samples.iter() {
            counts[data.y[i as usize]] += 1;
        }
        let pure = counts.contains(&size);
        let split = if pure || task.depth >= data.max_depth || size < 2 * data.min_samples_leaf {
            None
        } else {
            best_split(data, node_samples, &counts, &mut rng, &mut scratch)
        };
        let Some(split) = split else {
            nodes.push(Node::Leaf {
                leaf: (proba.len() / k) as u32,
            });
            proba.extend(counts.iter().map(|&c| c as f64 / size as f64));
            continue;
        };
        let parent_sq: u64 = counts.iter().map(|&c| (c as u64) * (c as u64)).sum();
        gains[split.feature] += (split.score - parent_sq as f64 / size as f64).max(0.0);
        let i = partition(node_samples, &data.columns[split.feature], split.threshold);
        nodes.push(Node::Split {
            feature: split.feature as u32,
            threshold: split.threshold,
            left: 0,
            right: 0,
        });
        stack.push(Task {
            lo: task.lo + i,
            hi: task.hi,
            depth: task.depth + 1,
            parent: Some((index, false)),
        });
        stack.push(Task {
            lo: task.lo,
            hi: task.lo + i,
            depth: task.depth + 1,
            parent: Some((index, true)),
        });
    }
    Grown {
        tree: Tree { nodes, proba },
        in_bag,
        gains,
    }
}

/// The seeds of the trees: the first `trees` outputs of `FastRng::new(seed)`. Tree `t` depends only
/// on `seed` and `t`, never on which thread grows it or when, and a larger forest with the same seed
/// starts with the same trees.
fn tree_seeds(seed: u64, trees: usize) -> Vec<u64> {
    let mut master = FastRng::new(seed);
    (0..trees).map(|_| master.next_u64()).collect()
}

/// Per-feature importances from the trees' impurity decreases: each tree's normalised to sum 1 (so
/// every tree has one vote whatever its size), averaged, normalised again. Uniform when no tree split
/// at all (a single class, or `max_depth = 0`): then no feature is preferred.
fn importances(grown: &[Grown], n_features: usize) -> Vec<f64> {
    let mut total = vec![0.0; n_features];
    for g in grown {
        let sum: f64 = g.gains.iter().sum();
        if sum > 0.0 {
            for (t, &v) in total.iter_mut().zip(&g.gains) {
                *t += v / sum;
            }
        }
    }
    let sum: f64 = total.iter().sum();
    if sum > 0.0 {
        total.iter().map(|&v| v / sum).collect()
    } else {
        vec![1.0 / n_features as f64; n_features]
    }
}

/// The accuracy of each training row's prediction by the trees whose bootstrap left it out, over the
/// rows at least one tree left out: an honest held-out estimate that costs no data. `None` when every
/// tree drew every row.
fn oob_accuracy(x: &[Vec<f64>], y: &[usize], n_classes: usize, grown: &[Grown]) -> Option<f64> {
    let k = n_classes;
    let n = y.len();
    let mut votes = vec![0.0; n * k];
    for g in grown {
        for i in (0..n).filter(|&i| !g.in_bag[i]) {
            let leaf = g.tree.leaf(&x[i], k);
            for (v, p) in votes[i * k..(i + 1) * k].iter_mut().zip(leaf) {
                *v += p;
            }
        }
    }
    let (mut scored, mut correct) = (0usize, 0usize);
    for (i, v) in votes.chunks_exact(k).enumerate() {
        if grown.iter().any(|g| !g.in_bag[i]) {
            scored += 1;
            correct += usize::from(arg_max(v) == y[i]);
        }
    }
    (scored > 0).then(|| correct as f64 / scored as f64)
}

/// Checks `params` against the data's `n_features` and returns the features tried per split.
fn check_params(params: &ForestParams, n_features: usize) -> Result<usize, ForestError> {
    if params.trees == 0 || params.trees > u32::MAX as usize {
        return Err(param_error(
            "trees",
            params.trees,
            "must be at least 1 and fit in u32",
        ));
    }
    if params.min_samples_leaf == 0 {
        return Err(param_error("min_samples_leaf", 0, "must be at least 1"));
    }
    match params.features_per_split {
        Some(m) if m == 0 || m > n_features => Err(param_error(
            "features_per_split",
            m,
            &format!("must be between 1 and the {n_features} features"),
        )),
        Some(m) => Ok(m),
        None => Ok(((n_features as f64).sqrt().round() as usize).max(1)),
    }
}

fn param_error(name: &'static str, value: impl Display, message: &str) -> ForestError {
    ForestError::Param {
        name,
        value: value.to_string(),
        message: message.to_string(),
    }
}

impl Forest {
    /// Fits a forest on one thread; see [`Forest::fit_with_threads`].
    pub fn fit(
        x: &[Vec<f64>],
        y: &[usize],
        n_classes: usize,
        params: &ForestParams,
    ) -> Result<Forest, ForestError> {
        Forest::fit_with_threads(x, y, n_classes, params, 1)
    }

    /// Fits a forest on rows `x` (equal lengths, finite values) with labels `y` (each below
    /// `n_classes`), growing the trees on up to `threads` threads. The result is bitwise the same
    /// for any `threads`, because every tree has its own generator; the count is a parameter so a
    /// pipeline stage can stay within the threads it was granted.
    pub fn fit_with_threads(
        x: &[Vec<f64>],
        y: &[usize],
        n_classes: usize,
        params: &ForestParams,
        threads: usize,
    ) -> Result<Forest, ForestError> {
        let first = x.first().ok_or(ForestError::NoRows)?;
        let n_features = first.len();
        if n_features == 0 {
            return Err(ForestError::NoFeatures);
        }
        if x.len() != y.len() {
            return Err(ForestError::LabelCount {
                rows: x.len(),
                labels: y.len(),
            });
        }
        // Node indices are u32 and a tree has fewer than twice as many nodes as rows.
        if x.len() > (u32::MAX / 2) as usize || n_features > u32::MAX as usize {
            return Err(ForestError::TooLarge {
                rows: x.len(),
                features: n_features,
            });
        }
        for (row, values) in x.iter().enumerate() {
            if values.len() != n_features {
                return Err(ForestError::Ragged {
                    row,
                    found: values.len(),
                    expected: n_features,
                });
            }
            if let Some((feature, &value)) = values.iter().enumerate().find(|(_, v)| !v.is_finite())
            {
                return Err(ForestError::NonFinite {
                    row,
                    feature,
                    value,
                });
            }
        }
        if let Some((row, &label)) = y.iter().enumerate().find(|(_, &l)| l >= n_classes) {
            return Err(ForestError::Label {
                row,
                label,
                n_classes,
            });
        }
        let features_per_split = check_params(params, n_features)?;
        if threads == 0 {
            return Err(param_error("threads", 0, "must be at least 1"));
        }
        let data = Data {
            columns: (0..n_features)
                .map(|f| x.iter().map(|r| r[f]).collect())
                .collect(),
            y,
            n_classes,
            features_per_split,
            max_depth: params.max_depth,
            min_samples_leaf: params.min_samples_leaf,
        };
        let seeds = tree_seeds(params.seed, params.trees);
        let grown: Vec<Grown> = if threads == 1 {
            seeds.iter().map(|&s| grow(&data, s)).collect()
        } else {
            // Contiguous chunks joined in order: tree t stays at index t.
            let chunk = seeds.len().div_ceil(threads);
            std::thread::scope(|scope| {
                let handles: Vec<_> = seeds
                    .chunks(chunk)
                    .map(|part| {
                        let data = &data;
                        scope.spawn(move || part.iter().map(|&s| grow(data, s)).collect::<Vec<_>>())
                    })
                    .collect();
                handles
                    .into_iter()
                    .flat_map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
                    .collect()
            })
        };
        Ok(Forest {
            n_classes,
            n_features,
            params: params.clone(),
            oob_accuracy: oob_accuracy(x, y, n_classes, &grown),
            importances: importances(&grown, n_features),
            class_shares: (0..n_classes)
                .map(|c| y.iter().filter(|&&l| l == c).count() as f64 / y.len() as f64)
                .collect(),
            trees: grown.into_iter().map(|g| g.tree).collect(),
        })
    }

    /// Class probabilities of `row`: the mean over trees of the class frequencies in the leaf it
    /// reaches. A NaN feature value takes the right branch of every split on it.
    ///
    /// # Panics
    /// If `row` does not have [`Forest::n_features`] values (a caller's bug, like a wrong index).
    pub fn predict_proba(&self, row: &[f64]) -> Vec<f64> {
        assert_eq!(
            row.len(),
            self.n_features,
            "the forest was fitted on {} features",
            self.n_features
        );
        let mut p = vec![0.0; self.n_classes];
        for tree in &self.trees {
            for (a, b) in p.iter_mut().zip(tree.leaf(row, self.n_classes)) {
                *a += b;
            }
        }
        let n = self.trees.len() as f64;
        p.iter_mut().for_each(|a| *a /= n);
        p
    }

    /// [`Forest::predict_proba`] of every row, bitwise the same but several times faster: each tree
    /// routes a whole block of rows at once (see `Tree::route`) instead of every row walking every
    /// tree in turn. The way to predict more than a handful of rows.
    ///
    /// # Panics
    /// As [`Forest::predict_proba`], for any row.
    pub fn predict_proba_many(&self, rows: &[Vec<f64>]) -> Vec<Vec<f64>> {
        for row in rows {
            assert_eq!(
                row.len(),
                self.n_features,
                "the forest was fitted on {} features",
                self.n_features
            );
        }
        let k = self.n_classes;
        let nf = self.n_features;
        let mut out = vec![0.0; rows.len() * k];
        let mut columns = Vec::with_capacity(BLOCK.min(rows.len()) * nf);
        let (mut order, mut stack) = (Vec::new(), Vec::new());
        for (block, block_out) in rows.chunks(BLOCK).zip(out.chunks_mut(BLOCK * k)) {
            columns.clear();
            for f in 0..nf {
                columns.extend(block.iter().map(|r| r[f]));
            }
            for tree in &self.trees {
                tree.route(&columns, block.len(), k, block_out, &mut order, &mut stack);
            }
        }
        // The same sums in the same (tree) order as `predict_proba`, so the same bits.
        let n = self.trees.len() as f64;
        out.chunks_exact(k)
            .map(|p| p.iter().map(|a| a / n).collect())
            .collect()
    }

    /// The most probable class of `row`, the lowest on ties.
    ///
    /// # Panics
    /// As [`Forest::predict_proba`].
    pub fn predict(&self, row: &[f64]) -> usize {
        arg_max(&self.predict_proba(row))
    }

    /// [`Forest::predict`] of every row, by way of [`Forest::predict_proba_many`].
    ///
    /// # Panics
    /// As [`Forest::predict_proba`], for any row.
    pub fn predict_many(&self, rows: &[Vec<f64>]) -> Vec<usize> {
        self.predict_proba_many(rows)
            .iter()
            .map(|p| arg_max(p))
            .collect()
    }

    /// Out-of-bag accuracy computed at fit time: each training row predicted by the trees whose
    /// bootstrap sample left it out, an honest held-out estimate that costs no data. `None` if every
    /// tree drew every row.
    pub fn oob_accuracy(&self) -> Option<f64> {
        self.oob_accuracy
    }

    /// Mean-decrease-in-impurity importance of each feature, summing to 1.
    pub fn importances(&self) -> Vec<f64> {
        self.importances.clone()
    }

    /// Each class's share of the rows the forest was fitted on (its prior), summing to 1: what a
    /// caller divides the class probabilities by to weigh every class the same.
    pub fn class_shares(&self) -> &[f64] {
        &self.class_shares
    }

    pub fn n_classes(&self) -> usize {
        self.n_classes
    }

    pub fn n_features(&self) -> usize {
        self.n_features
    }

    pub fn n_trees(&self) -> usize {
        self.trees.len()
    }

    pub fn params(&self) -> &ForestParams {
        &self.params
    }

    /// The forest as a table, one row per node, trees in order and each tree's nodes in preorder:
    /// `tree`, `node`, `feature` (−1 at a leaf), `threshold` (NaN at a leaf), `left`/`right` (child
    /// node numbers in the same tree, −1 at a leaf) and `proba` (the class distribution at a leaf,
    /// empty otherwise). The metadata holds the shape, the parameters, the out-of-bag accuracy and the
    /// importances, floats in Rust's shortest round-trip notation so reading them back is exact.
    pub fn to_table(&self, name: &str) -> Table {
        let rows: usize = self.trees.iter().map(|t| t.nodes.len()).sum();
        let mut nodes = ForestNodes {
            tree: Vec::with_capacity(rows),
            node: Vec::with_capacity(rows),
            feature: Vec::with_capacity(rows),
            threshold: Vec::with_capacity(rows),
            left: Vec::with_capacity(rows),
            right: Vec::with_capacity(rows),
            proba: Vec::with_capacity(rows),
        };
        let k = self.n_classes;
        for (t, tree) in self.trees.iter().enumerate() {
            for (i, node) in tree.nodes.iter().enumerate() {
                nodes.tree.push(t as u32);
                nodes.node.push(i as u32);
                match *node {
                    Node::Split {
                        feature: f,
                        threshold: th,
                        left: l,
                        right: r,
                    } => {
                        nodes.feature.push(i64::from(f));
                        nodes.threshold.push(th);
                        nodes.left.push(i64::from(l));
                        nodes.right.push(i64::from(r));
                        nodes.proba.push(Vec::new());
                    }
                    Node::Leaf { leaf } => {
                        nodes.feature.push(-1);
                        nodes.threshold.push(f64::NAN);
                        nodes.left.push(-1);
                        nodes.right.push(-1);
                        nodes.proba.push(tree.distribution(leaf, k).to_vec());
                    }
                }
            }
        }
        let p = &self.params;
        let importances: Vec<String> = self.importances.iter().map(|v| format!("{v:?}")).collect();
        let shares: Vec<String> = self.class_shares.iter().map(|v| format!("{v:?}")).collect();
        let mut table = nodes.into_table();
        table.name = name.to_string();
        table = table
            .with_meta(META_N_CLASSES, k.to_string())
            .with_meta(META_N_FEATURES, self.n_features.to_string())
            .with_meta(META_TREES, p.trees.to_string())
            .with_meta(META_MAX_DEPTH, p.max_depth.to_string())
            .with_meta(META_MIN_SAMPLES_LEAF, p.min_samples_leaf.to_string())
            .with_meta(
                META_FEATURES_PER_SPLIT,
                p.features_per_split
                    .map_or_else(|| AUTO.to_string(), |m| m.to_string()),
            )
            .with_meta(META_SEED, p.seed.to_string())
            .with_meta(META_IMPORTANCES, importances.join(","))
            .with_meta(META_CLASS_SHARES, shares.join(","));
        if let Some(a) = self.oob_accuracy {
            table = table.with_meta(META_OOB_ACCURACY, format!("{a:?}"));
        }
        table
    }

    /// Reads a forest written by [`Forest::to_table`], checking every column, metadata value and node
    /// (rows ordered by tree then node, children after their parent and inside the tree, every node
    /// but the root the child of exactly one split, features below `n_features`, finite thresholds,
    /// leaf distributions of `n_classes` probabilities summing to 1), so a damaged file is an error
    /// naming the tree and node instead of a wrong prediction or a panic.
    pub fn from_table(table: &Table) -> Result<Forest, ForestError> {
        let name = &table.name;
        let meta_err = |key: &str, message: String| ForestError::Meta {
            table: name.clone(),
            key: key.to_string(),
            message,
        };
        let n_classes: usize = parse_meta(table, META_N_CLASSES)?;
        let n_features: usize = parse_meta(table, META_N_FEATURES)?;
        if n_classes == 0 || n_features == 0 || n_features > u32::MAX as usize {
            return Err(meta_err(
                if n_classes == 0 {
                    META_N_CLASSES
                } else {
                    META_N_FEATURES
                },
                "must be at least 1 (and n_features fit in u32)".into(),
            ));
        }
        let features_per_split = match table.meta(META_FEATURES_PER_SPLIT) {
            Some(AUTO) => None,
            _ => Some(parse_meta(table, META_FEATURES_PER_SPLIT)?),
        };
        let params = ForestParams {
            trees: parse_meta(table, META_TREES)?,
            max_depth: parse_meta(table, META_MAX_DEPTH)?,
            min_samples_leaf: parse_meta(table, META_MIN_SAMPLES_LEAF)?,
            features_per_split,
            seed: parse_meta(table, META_SEED)?,
        };
        check_params(&params, n_features)?;
        let oob_accuracy = match table.meta(META_OOB_ACCURACY) {
            None => None,
            Some(_) => {
                let a: f64 = parse_meta(table, META_OOB_ACCURACY)?;
                if !(0.0..=1.0).contains(&a) {
                    return Err(meta_err(META_OOB_ACCURACY, format!("{a} is not in [0, 1]")));
                }
                Some(a)
            }
        };
        let importances = parse_distribution(table, META_IMPORTANCES, n_features)?;
        let class_shares = parse_distribution(table, META_CLASS_SHARES, n_classes)?;

        let ForestNodes {
            tree: tree_col,
            node: node_col,
            feature,
            threshold,
            left,
            right,
            proba,
        } = ForestNodes::from_table(table)?;
        let rows = tree_col.len();
        for (column, len) in [
            ("node", node_col.len()),
            ("feature", feature.len()),
            ("threshold", threshold.len()),
            ("left", left.len()),
            ("right", right.len()),
            ("proba", proba.len()),
        ] {
            if len != rows {
                return Err(ForestError::Layout {
                    table: name.clone(),
                    row: len.min(rows),
                    message: format!("column `{column}` has {len} rows, `tree` has {rows}"),
                });
            }
        }

        // Each tree's rows: a contiguous run, trees numbered 0, 1, … and nodes 0, 1, … within.
        // `starts[t]`: the row of tree t's root.
        let mut starts: Vec<usize> = Vec::new();
        for r in 0..rows {
            let (t, i) = (tree_col[r] as usize, node_col[r] as usize);
            let expected_node = match starts.last() {
                Some(&start) if t + 1 == starts.len() => r - start,
                _ if t == starts.len() => {
                    starts.push(r);
                    0
                }
                _ => {
                    return Err(ForestError::Layout {
                        table: name.clone(),
                        row: r,
                        message: format!(
                            "tree {t} out of order: rows must be sorted by tree (0, 1, …) then node"
                        ),
                    })
                }
            };
            if i != expected_node {
                return Err(ForestError::Node {
                    table: name.clone(),
                    tree: t,
                    node: i,
                    message: format!("out of order: expected node {expected_node} at row {r}"),
                });
            }
        }
        if starts.len() != params.trees {
            return Err(meta_err(
                META_TREES,
                format!(
                    "says {} trees, the table has {}",
                    params.trees,
                    starts.len()
                ),
            ));
        }

        let mut trees = Vec::with_capacity(starts.len());
        for (t, &start) in starts.iter().enumerate() {
            let end = starts.get(t + 1).map_or(rows, |&s| s);
            let n_nodes = end - start;
            let node_err = |node: usize, message: String| ForestError::Node {
                table: name.clone(),
                tree: t,
                node,
                message,
            };
            let mut nodes = Vec::with_capacity(n_nodes);
            let mut leaf_proba = Vec::new();
            let mut parents = vec![0u32; n_nodes];
            for i in 0..n_nodes {
                let r = start + i;
                if feature[r] < 0 {
                    if feature[r] != -1 || left[r] != -1 || right[r] != -1 {
                        return Err(node_err(
                            i,
                            "a leaf must have feature, left and right −1".into(),
                        ));
                    }
                    if !threshold[r].is_nan() {
                        return Err(node_err(i, "a leaf must have threshold NaN".into()));
                    }
                    let p = &proba[r];
                    if p.len() != n_classes {
                        return Err(node_err(
                            i,
                            format!(
                                "leaf has {} class probabilities, n_classes is {n_classes}",
                                p.len()
                            ),
                        ));
                    }
                    let sum: f64 = p.iter().sum();
                    if p.iter().any(|v| !(0.0..=1.0).contains(v)) || (sum - 1.0).abs() > 1e-9 {
                        return Err(node_err(
                            i,
                            format!("leaf probabilities {p:?} are not a distribution"),
                        ));
                    }
                    nodes.push(Node::Leaf {
                        leaf: (leaf_proba.len() / n_classes) as u32,
                    });
                    leaf_proba.extend_from_slice(p);
                } else {
                    let f = feature[r];
                    if f >= n_features as i64 {
                        return Err(node_err(
                            i,
                            format!("feature {f} is not below n_features = {n_features}"),
                        ));
                    }
                    if !threshold[r].is_finite() {
                        return Err(node_err(
                            i,
                            format!("threshold {} is not finite", threshold[r]),
                        ));
                    }
                    if !proba[r].is_empty() {
                        return Err(node_err(i, "a split must have an empty proba".into()));
                    }
                    let mut child = |side: &str, c: i64| -> Result<u32, ForestError> {
                        if c <= i as i64 || c >= n_nodes as i64 {
                            return Err(node_err(
                                i,
                                format!(
                                    "{side} child {c} is not after the node and inside the tree \
                                     ({n_nodes} nodes)"
                                ),
                            ));
                        }
                        parents[c as usize] += 1;
                        Ok(c as u32)
                    };
                    let (l, rt) = (child("left", left[r])?, child("right", right[r])?);
                    nodes.push(Node::Split {
                        feature: f as u32,
                        threshold: threshold[r],
                        left: l,
                        right: rt,
                    });
                }
            }
            if let Some(i) = (1..n_nodes).find(|&i| parents[i] != 1) {
                return Err(node_err(
                    i,
                    format!("is the child of {} splits, not exactly one", parents[i]),
                ));
            }
            trees.push(Tree {
                nodes,
                proba: leaf_proba,
            });
        }
        Ok(Forest {
            n_classes,
            n_features,
            params,
            trees,
            oob_accuracy,
            importances,
            class_shares,
        })
    }
}

const META_N_CLASSES: &str = "forest.n_classes";
const META_N_FEATURES: &str = "forest.n_features";
const META_TREES: &str = "forest.trees";
const META_MAX_DEPTH: &str = "forest.max_depth";
const META_MIN_SAMPLES_LEAF: &str = "forest.min_samples_leaf";
const META_FEATURES_PER_SPLIT: &str = "forest.features_per_split";
const META_SEED: &str = "forest.seed";
const META_OOB_ACCURACY: &str = "forest.oob_accuracy";
const META_IMPORTANCES: &str = "forest.importances";
const META_CLASS_SHARES: &str = "forest.class_shares";
/// `features_per_split` = `None` in the metadata.
const AUTO: &str = "auto";

fn parse_meta<T: FromStr>(table: &Table, key: &str) -> Result<T, ForestError>
where
    T::Err: Display,
{
    let err = |message: String| ForestError::Meta {
        table: table.name.clone(),
        key: key.to_string(),
        message,
    };
    let text = table.meta(key).ok_or_else(|| err("is missing".into()))?;
    text.parse()
        .map_err(|e| err(format!("cannot parse `{text}`: {e}")))
}

/// `n` comma-separated values in [0, 1] summing to 1 (the importances, the class shares).
fn parse_distribution(table: &Table, key: &str, n: usize) -> Result<Vec<f64>, ForestError> {
    let err = |message: String| ForestError::Meta {
        table: table.name.clone(),
        key: key.to_string(),
        message,
    };
    let text = table.meta(key).ok_or_else(|| err("is missing".into()))?;
    let values = text
        .split(',')
        .map(|v| {
            v.parse::<f64>()
                .map_err(|e| err(format!("cannot parse `{v}`: {e}")))
        })
        .collect::<Result<Vec<f64>, _>>()?;
    let sum: f64 = values.iter().sum();
    if values.len() != n
        || values.iter().any(|v| !(0.0..=1.0).contains(v))
        || (sum - 1.0).abs() > 1e-9
    {
        return Err(err(format!(
            "expected {n} values in [0, 1] summing to 1, found {} summing to {sum}",
            values.len()
        )));
    }
    Ok(values)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn noisy_rows(
        n: usize,
        features: usize,
        classes: usize,
        seed: u64,
    ) -> (Vec<Vec<f64>>, Vec<usize>) {
        let mut rng = FastRng::new(seed);
        let y: Vec<usize> = (0..n).map(|_| rng.below(classes as u32) as usize).collect();
        let x = y
            .iter()
            .map(|&c| {
                (0..features)
                    .map(|f| rng.next_f64() + if f == 0 { c as f64 * 0.3 } else { 0.0 })
                    .collect()
            })
            .collect();
        (x, y)
    }

    #[test]
    fn midpoint_keeps_the_partition_even_between_adjacent_floats() {
        assert_eq!(midpoint(1.0, 2.0), 1.5);
        let a = 1.0_f64;
        let b = f64::from_bits(a.to_bits() + 1);
        assert_eq!(midpoint(a, b), a, "a ≤ t < b");
        let big = midpoint(f64::MAX / 2.0 * 1.5, f64::MAX);
        assert!(big.is_finite() && big < f64::MAX);
        let tiny = f64::from_bits(1);
        assert_eq!(midpoint(0.0, tiny), 0.0);
    }

    #[test]
    fn a_larger_forest_with_the_same_seed_starts_with_the_same_trees() {
        let (x, y) = noisy_rows(150, 6, 3, 1);
        let small = ForestParams {
            trees: 5,
            seed: 9,
            ..ForestParams::default()
        };
        let large = ForestParams {
            trees: 12,
            ..small.clone()
        };
        let a = Forest::fit(&x, &y, 3, &small).unwrap();
        let b = Forest::fit(&x, &y, 3, &large).unwrap();
        assert_eq!(a.trees[..], b.trees[..5]);
        assert_ne!(b.trees[5], b.trees[6], "different trees draw differently");
    }

    #[test]
    fn trees_respect_max_depth_and_children_follow_parents() {
        let (x, y) = noisy_rows(300, 5, 4, 2);
        let params = ForestParams {
            trees: 8,
            max_depth: 3,
            ..ForestParams::default()
        };
        let forest = Forest::fit(&x, &y, 4, &params).unwrap();
        for tree in &forest.trees {
            // Depth of each node, from its parent's (preorder: parents come first).
            let mut depth = vec![0usize; tree.nodes.len()];
            let mut leaves = 0;
            for (i, node) in tree.nodes.iter().enumerate() {
                match *node {
                    Node::Split { left, right, .. } => {
                        for c in [left, right] {
                            assert!(c as usize > i);
                            depth[c as usize] = depth[i] + 1;
                        }
                    }
                    Node::Leaf { .. } => leaves += 1,
                }
            }
            assert_eq!(
                depth.iter().max(),
                Some(&3),
                "noisy labels use the whole depth"
            );
            assert_eq!(leaves * 4, tree.proba.len());
            for p in tree.proba.chunks_exact(4) {
                assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn routing_a_block_reaches_the_leaves_single_walks_do() {
        let (x, y) = noisy_rows(400, 6, 3, 4);
        let params = ForestParams {
            trees: 5,
            ..ForestParams::default()
        };
        let forest = Forest::fit(&x, &y, 3, &params).unwrap();
        let mut rows = noisy_rows(300, 6, 3, 5).0;
        rows[0][0] = f64::NAN;
        rows[1] = vec![f64::NAN; 6];
        let n = rows.len();
        let columns: Vec<f64> = (0..6)
            .flat_map(|f| rows.iter().map(move |r| r[f]))
            .collect();
        let (mut order, mut stack) = (Vec::new(), Vec::new());
        for tree in &forest.trees {
            let mut out = vec![0.0; n * 3];
            tree.route(&columns, n, 3, &mut out, &mut order, &mut stack);
            for (r, row) in rows.iter().enumerate() {
                assert_eq!(&out[r * 3..(r + 1) * 3], tree.leaf(row, 3), "row {r}");
            }
        }
    }

    #[test]
    fn min_samples_leaf_bounds_every_leaf() {
        let (x, y) = noisy_rows(200, 4, 2, 3);
        let params = ForestParams {
            trees: 4,
            max_depth: 50,
            min_samples_leaf: 10,
            ..ForestParams::default()
        };
        let forest = Forest::fit(&x, &y, 2, &params).unwrap();
        // Replay the bootstrap of tree 0 and count its draws reaching each leaf.
        let seed = tree_seeds(params.seed, params.trees)[0];
        let mut rng = FastRng::new(seed);
        let tree = &forest.trees[0];
        let mut per_leaf = std::collections::HashMap::new();
        for _ in 0..x.len() {
            let i = rng.below(x.len() as u32) as usize;
            let leaf = tree.leaf(&x[i], 2).as_ptr();
            *per_leaf.entry(leaf).or_insert(0usize) += 1;
        }
        assert!(per_leaf.len() > 2, "the tree did split");
        assert!(per_leaf.values().all(|&c| c >= 10), "{per_leaf:?}");
    }
}
