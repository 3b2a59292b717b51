//! The native backend against its libtorch oracle: losses, total and per-term gradients, acting,
//! and whole PPO updates, from identical weights and data. Needs libtorch: Cargo.toml builds this
//! file only with the `tch` feature (`cargo test --release --features tch --test backends`).

use mwm_pipe::agent::model::ModelSpec;
use mwm_pipe::agent::params::TrainParams;
use mwm_pipe::agent::ppo::Trainer;
use mwm_pipe::agent::{
    BackendKind, CategoricalLoss, LossConfig, LossWeights, Losses, Minibatch, NativeNet,
    NumericLoss, TchNet,
};
use mwm_pipe::aux_tasks::{AuxTask, AuxTasks};
use mwm_pipe::maze::rng::FastRng;
use mwm_pipe::maze::{Side, Variant};

struct Data {
    steps: usize,
    envs: usize,
    obs: Vec<f32>,
    h0: Vec<f32>,
    masks: Vec<f32>,
    actions: Vec<u8>,
    old_log_probs: Vec<f32>,
    old_values: Vec<f32>,
    returns: Vec<f32>,
    advantages: Vec<f32>,
    aux: Vec<f32>,
}

impl Data {
    fn minibatch(&self) -> Minibatch<'_> {
        Minibatch {
            steps: self.steps,
            envs: self.envs,
            obs: &self.obs,
            h0: &self.h0,
            masks: &self.masks,
            actions: &self.actions,
            old_log_probs: &self.old_log_probs,
            old_values: &self.old_values,
            returns: &self.returns,
            advantages: &self.advantages,
            aux_targets: &self.aux,
        }
    }
}

fn uniform(rng: &mut FastRng, lo: f32, hi: f32) -> f32 {
    lo + (hi - lo) * rng.next_f64() as f32
}

fn spec() -> ModelSpec {
    ModelSpec::for_tasks(
        16,
        &[
            AuxTask::GoalDistance,
            AuxTask::FacedWall,
            AuxTask::AngleDistance(Side::North),
            AuxTask::LeftRight(Side::East),
        ],
    )
}

/// Random but plausible data: some episode boundaries, ratios inside and outside the clip range,
/// value predictions on both sides of the value clip.
fn data(spec: &ModelSpec, seed: u64) -> Data {
    let (steps, envs) = (16, 10);
    let m = steps * envs;
    let mut rng = FastRng::new(seed);
    let mut r = |lo, hi| uniform(&mut rng, lo, hi);
    let obs = (0..m * spec.obs_dim).map(|_| r(-2.0, 2.0)).collect();
    let h0 = (0..envs * spec.width).map(|_| r(-0.8, 0.8)).collect();
    let masks = (0..m)
        .map(|_| if r(0.0, 1.0) < 0.1 { 0.0 } else { 1.0 })
        .collect();
    let actions = (0..m).map(|_| (r(0.0, 3.999)) as u8).collect();
    let old_log_probs = (0..m).map(|_| (0.25f32).ln() + r(-0.4, 0.4)).collect();
    let old_values = (0..m).map(|_| r(-0.5, 0.5)).collect();
    let returns = (0..m).map(|_| r(-1.0, 2.0)).collect();
    let advantages = (0..m).map(|_| r(-2.0, 2.0)).collect();
    let mut aux = Vec::new();
    for _ in 0..m {
        for h in &spec.aux_heads {
            aux.push(match h.kind {
                mwm_pipe::agent::HeadKind::Numeric => r(0.0, 1.0),
                mwm_pipe::agent::HeadKind::Categorical(c) => (r(0.0, c as f32 - 0.001)).floor(),
            });
        }
    }
    Data {
        steps,
        envs,
        obs,
        h0,
        masks,
        actions,
        old_log_probs,
        old_values,
        returns,
        advantages,
        aux,
    }
}

/// Initial weights with non-zero biases and a policy head large enough to move the ratios.
fn params(spec: &ModelSpec, seed: u64) -> Vec<f32> {
    let layout = spec.layout();
    let mut p = layout.init(seed);
    let mut rng = FastRng::new(seed + 100);
    for e in &layout.entries {
        for v in &mut p[e.offset..e.offset + e.len] {
            if e.shape.len() == 1 {
                *v = uniform(&mut rng, -0.3, 0.3);
            } else if e.name.starts_with("policy") || e.name.starts_with("aux") {
                *v *= 60.0;
            }
        }
    }
    p
}

const PAPER: LossConfig = LossConfig {
    clip: 0.2,
    clip_value_loss: true,
    categorical: CategoricalLoss::DoubleSoftmax,
    numeric: NumericLoss::HalfMse,
};

/// Unit roundoff of f32.
const U32: f64 = f32::EPSILON as f64 / 2.0;

/// λ of the probabilistic rounding-error bound (Higham & Mary 2019): a sum of n float32 terms is off
/// by more than λ·√n·u·Σ|terms| with probability at most 2·exp(−λ²/2) (1.5e-8 for λ = 6).
const LAMBDA: f64 = 6.0;

/// Checks every entry of `grad` against the f64 oracle `oracle`: `|grad − oracle| ≤ λ·√n·u·A + u·|oracle|`
/// (times `sides` when the oracle itself ran in float32), where `A` is the magnitude of the sum forming
/// the entry (`TchNet::gradient_magnitudes`) and `n` the number of samples summed.
///
/// Why this bound: a gradient entry is a sum over the minibatch's samples (and time steps); after
/// cancellation the sum can be far smaller than its terms (a saturated softmax head's bias: terms of
/// ±1e-3 summing to 1e-5), and then any float32 implementation — libtorch's own kernels included, and
/// differently on different CPUs — is off by about u·Σ|terms|, not by u·|sum|. The bound depends only on
/// the data, so the test passes or fails the same on every machine, and it stays tight where the sum
/// is well-conditioned: a formula wrong by 1e-3 relative exceeds it (see
/// `the_gradient_check_catches_a_formula_off_by_1e_3`).
fn check_gradients(
    spec: &ModelSpec,
    mags: &[f32],
    oracle: &[f32],
    grad: &[f32],
    samples: usize,
    sides: f64,
) -> Result<f64, String> {
    let mut worst_ratio = 0.0f64;
    for e in &spec.layout().entries {
        for j in e.offset..e.offset + e.len {
            let (g, o, a) = (f64::from(grad[j]), f64::from(oracle[j]), f64::from(mags[j]));
            let allowed =
                sides * (LAMBDA * (samples as f64).sqrt() * U32 * a + U32 * o.abs()) + 1e-30;
            let dev = (g - o).abs();
            worst_ratio = worst_ratio.max(dev / allowed);
            if dev > allowed {
                return Err(format!(
                    "{}[{}]: native {g:e} vs oracle {o:e}: |Δ| {dev:e} > allowed {allowed:e} (Σ|terms| {a:e})",
                    e.name,
                    j - e.offset
                ));
            }
        }
    }
    Ok(worst_ratio)
}

/// Native losses and gradient vs the oracle of `kind`, gradients checked by [`check_gradients`].
fn compare(
    spec: &ModelSpec,
    cfg: &LossConfig,
    w: &LossWeights,
    seed: u64,
    kind: tch::Kind,
) -> (Losses, Losses) {
    let p = params(spec, seed);
    let d = data(spec, seed);
    let mut native = NativeNet::new(spec.clone());
    let oracle = TchNet::new(spec.clone(), kind);
    let n = p.len();
    let (mut gn, mut gt) = (vec![0.0f32; n], vec![0.0f32; n]);
    let ln = native.loss_and_grad(&p, &d.minibatch(), cfg, w, &mut gn);
    let lt = oracle.loss_and_grad(&p, &d.minibatch(), cfg, w, &mut gt);
    let mags = TchNet::new(spec.clone(), tch::Kind::Double).gradient_magnitudes(
        &p,
        &d.minibatch(),
        cfg,
        w,
    );
    let sides = if kind == tch::Kind::Float { 2.0 } else { 1.0 };
    if let Err(e) = check_gradients(spec, &mags, &gt, &gn, d.steps * d.envs, sides) {
        panic!("{e} ({w:?})");
    }
    (ln, lt)
}

fn assert_losses_close(a: &Losses, b: &Losses, tol: f32) {
    for (name, x, y) in [
        ("policy", a.policy, b.policy),
        ("value", a.value, b.value),
        ("entropy", a.entropy, b.entropy),
        ("aux", a.aux, b.aux),
        ("approx_kl", a.approx_kl, b.approx_kl),
        ("clip_fraction", a.clip_fraction, b.clip_fraction),
    ] {
        assert!(
            (x - y).abs() <= tol * y.abs().max(1.0),
            "{name}: {x} vs {y}"
        );
    }
}

const TOTAL: LossWeights = LossWeights {
    policy: 1.0,
    value: 0.5,
    entropy: 0.01,
    aux: 1.0,
};

#[test]
fn losses_and_gradients_match_libtorch_f64() {
    let spec = spec();
    for seed in [1, 2, 3] {
        let (ln, lt) = compare(&spec, &PAPER, &TOTAL, seed, tch::Kind::Double);
        assert_losses_close(&ln, &lt, 1e-6);
        assert!(
            ln.clip_fraction > 0.05 && ln.clip_fraction < 0.95,
            "the data exercises clipping: {}",
            ln.clip_fraction
        );
    }
}

/// The test of the test: the native gradient with one tensor's backward formula scaled by 1 + 1e-3
/// fails the check, for every tensor of the network (the Left-Right head's bias, whose gradient is
/// a sum that cancels to 1e-4 of its terms, among them), while the unchanged gradient passes.
#[test]
fn the_gradient_check_catches_a_formula_off_by_1e_3() {
    let spec = spec();
    let p = params(&spec, 1);
    let d = data(&spec, 1);
    let n = p.len();
    let mut g = vec![0.0f32; n];
    NativeNet::new(spec.clone()).loss_and_grad(&p, &d.minibatch(), &PAPER, &TOTAL, &mut g);
    let mut oracle = vec![0.0f32; n];
    let f64_net = TchNet::new(spec.clone(), tch::Kind::Double);
    f64_net.loss_and_grad(&p, &d.minibatch(), &PAPER, &TOTAL, &mut oracle);
    let mags = f64_net.gradient_magnitudes(&p, &d.minibatch(), &PAPER, &TOTAL);
    let m = d.steps * d.envs;
    let ratio = check_gradients(&spec, &mags, &oracle, &g, m, 1.0).unwrap();
    assert!(ratio < 1.0);
    let layout = spec.layout();
    assert!(layout.get("aux3.left_right_e.bias").is_some());
    for e in &layout.entries {
        let mut wrong = g.clone();
        for v in &mut wrong[e.offset..e.offset + e.len] {
            *v *= 1.0 + 1e-3;
        }
        let caught = check_gradients(&spec, &mags, &oracle, &wrong, m, 1.0);
        assert!(
            caught.is_err(),
            "{} off by 1e-3 passes (worst ratio {caught:?})",
            e.name
        );
    }
}

#[test]
fn losses_and_gradients_match_libtorch_f32() {
    let spec = spec();
    let (ln, lt) = compare(&spec, &PAPER, &TOTAL, 4, tch::Kind::Float);
    assert_losses_close(&ln, &lt, 1e-6);
}

#[test]
fn each_loss_term_gradient_matches_separately() {
    let spec = spec();
    let only = [
        LossWeights {
            policy: 1.0,
            value: 0.0,
            entropy: 0.0,
            aux: 0.0,
        },
        LossWeights {
            policy: 0.0,
            value: 1.0,
            entropy: 0.0,
            aux: 0.0,
        },
        LossWeights {
            policy: 0.0,
            value: 0.0,
            entropy: 1.0,
            aux: 0.0,
        },
        LossWeights {
            policy: 0.0,
            value: 0.0,
            entropy: 0.0,
            aux: 1.0,
        },
    ];
    for w in only {
        compare(&spec, &PAPER, &w, 5, tch::Kind::Double);
    }
}

#[test]
fn variants_of_the_loss_match_too() {
    let spec = spec();
    let standard = LossConfig {
        categorical: CategoricalLoss::Standard,
        ..PAPER
    };
    let (ln, lt) = compare(&spec, &standard, &TOTAL, 6, tch::Kind::Double);
    assert_losses_close(&ln, &lt, 1e-6);
    let mse = LossConfig {
        numeric: NumericLoss::Mse,
        ..PAPER
    };
    let (ln, lt) = compare(&spec, &mse, &TOTAL, 10, tch::Kind::Double);
    assert_losses_close(&ln, &lt, 1e-6);
    let only_aux = LossWeights {
        policy: 0.0,
        value: 0.0,
        entropy: 0.0,
        aux: 1.0,
    };
    let numeric_only = ModelSpec::for_tasks(16, &[AuxTask::GoalDistance]);
    let (d, p) = (data(&numeric_only, 11), params(&numeric_only, 11));
    let n = numeric_only.layout().total;
    let (mut g_half, mut g_full) = (vec![0.0; n], vec![0.0; n]);
    let mut net = NativeNet::new(numeric_only);
    let l_half = net.loss_and_grad(&p, &d.minibatch(), &PAPER, &only_aux, &mut g_half);
    let l_full = net.loss_and_grad(&p, &d.minibatch(), &mse, &only_aux, &mut g_full);
    assert!(
        (l_full.aux - 2.0 * l_half.aux).abs() < 1e-6,
        "plain MSE is twice ½·MSE"
    );
    for (a, b) in g_full.iter().zip(&g_half) {
        assert!((a - 2.0 * b).abs() <= 1e-6 * a.abs().max(1e-3));
    }
    let unclipped = LossConfig {
        clip_value_loss: false,
        ..PAPER
    };
    let (ln, lt) = compare(&spec, &unclipped, &TOTAL, 7, tch::Kind::Double);
    assert_losses_close(&ln, &lt, 1e-6);
    let wide = ModelSpec::for_tasks(
        64,
        &[AuxTask::QuadrantPosition, AuxTask::TerminalPrediction],
    );
    let (ln, lt) = compare(&wide, &PAPER, &TOTAL, 8, tch::Kind::Double);
    assert_losses_close(&ln, &lt, 1e-6);
}

#[test]
fn double_softmax_cross_entropy_is_bounded_as_the_spec_says() {
    // One 2-class LR head, outputs forced by its bias alone.
    let spec = ModelSpec::for_tasks(16, &[AuxTask::LeftRight(Side::East)]);
    let layout = spec.layout();
    let mut d = data(&spec, 9);
    d.aux.iter_mut().for_each(|y| *y = 1.0);
    let mut native = NativeNet::new(spec.clone());
    let w = layout.get("aux0.left_right_e.weight").unwrap().clone();
    let b = layout.get("aux0.left_right_e.bias").unwrap().clone();
    let mut loss_for = |bias: [f32; 2]| {
        let mut p = layout.init(1);
        p[w.offset..w.offset + w.len]
            .iter_mut()
            .for_each(|v| *v = 0.0);
        p[b.offset..b.offset + 2].copy_from_slice(&bias);
        let mut g = vec![0.0; p.len()];
        native
            .loss_and_grad(&p, &d.minibatch(), &PAPER, &TOTAL, &mut g)
            .aux
    };
    let chance = loss_for([0.0, 0.0]);
    assert!(
        (chance - 2f32.ln()).abs() < 1e-5,
        "chance = log 2, got {chance}"
    );
    assert!(
        (loss_for([-50.0, 50.0]) - (1.0 + (-1f32).exp()).ln()).abs() < 1e-5,
        "lower bound log(1+e⁻¹)"
    );
    assert!(
        (loss_for([50.0, -50.0]) - (1.0 + 1f32.exp()).ln()).abs() < 1e-5,
        "upper bound log(1+e)"
    );
}

#[test]
fn acting_matches_libtorch() {
    let spec = spec();
    let p = params(&spec, 11);
    let d = data(&spec, 11);
    let n = 10;
    let obs = &d.obs[..n * spec.obs_dim];
    let mut native = NativeNet::new(spec.clone());
    let oracle = TchNet::new(spec.clone(), tch::Kind::Double);
    let (mut hn, mut ht) = (d.h0.clone(), d.h0.clone());
    let (mut ln, mut lt) = (vec![0.0; n * 4], vec![0.0; n * 4]);
    let (mut vn, mut vt) = (vec![0.0; n], vec![0.0; n]);
    native.act(&p, obs, &mut hn, &mut ln, &mut vn, None);
    oracle.act(&p, obs, &mut ht, &mut lt, &mut vt, None);
    for (a, b) in hn
        .iter()
        .chain(&ln)
        .chain(&vn)
        .zip(ht.iter().chain(&lt).chain(&vt))
    {
        assert!((a - b).abs() < 1e-5, "{a} vs {b}");
    }
}

/// Policy, value, entropy and aux loss of one update.
type CurveRow = (f64, f64, f64, f64);

fn small_run(backend: BackendKind) -> (Vec<f32>, Vec<CurveRow>) {
    let config = TrainParams {
        variant: Variant::NorthPoster,
        aux: AuxTasks(vec![AuxTask::FacedWall, AuxTask::GoalDistance]),
        envs: 20,
        minibatches: 4,
        total_steps: 20 * 16 * 2,
        backend,
        seed: 3,
        ..TrainParams::default()
    }
    .to_config()
    .unwrap();
    let mut t = Trainer::new(config).unwrap();
    let mut curve = Vec::new();
    for _ in 0..2 {
        let s = t.train_update();
        curve.push((s.policy_loss, s.value_loss, s.entropy, s.aux_loss));
    }
    (t.params.clone(), curve)
}

#[test]
fn full_ppo_updates_agree_between_backends() {
    let (pn, cn) = small_run(BackendKind::Native);
    let (pt, ct) = small_run(BackendKind::Tch);
    let worst = pn
        .iter()
        .zip(&pt)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f32, f32::max);
    assert!(
        worst <= 1e-4,
        "parameters differ by {worst:e} after two updates"
    );
    let init = mwm_pipe::agent::model::ModelSpec::for_tasks(
        16,
        &[AuxTask::FacedWall, AuxTask::GoalDistance],
    )
    .layout()
    .init(3);
    let moved = pn
        .iter()
        .zip(&init)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f32, f32::max);
    assert!(moved > 1e-3, "the updates changed the weights ({moved:e})");
    for (a, b) in cn.iter().zip(&ct) {
        for (x, y) in [(a.0, b.0), (a.1, b.1), (a.2, b.2), (a.3, b.3)] {
            assert!((x - y).abs() <= 1e-4 * y.abs().max(1.0), "{x} vs {y}");
        }
    }
}
