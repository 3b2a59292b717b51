//! N environments stepped together with auto-reset, writing into contiguous buffers (the reference's
//! `SubprocVecEnv` + `Monitor`, plus the terminal-prediction target of its tensor wrapper).

use crate::aux_tasks::{AuxKind, AuxTask};
use crate::maze::geometry::OBS_DIM;
use crate::maze::{Action, EnvConfig, MazeEnv, Obstacle};
use std::collections::VecDeque;

/// A finished episode, as the reference's `Monitor` reports it (raw, unnormalised rewards).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FinishedEpisode {
    pub env: usize,
    pub length: u32,
    pub ret: f64,
    pub success: bool,
}

/// Running mean of recent finished-episode lengths that normalises the TP target (§B.2 notes):
/// one deque of at most 200 lengths shared by all envs, initialised with the single value 200.
#[derive(Debug, Clone)]
struct RecentLengths {
    lengths: VecDeque<u32>,
    sum: u64,
}

const RECENT_LENGTHS_CAPACITY: usize = 200;
const RECENT_LENGTHS_INITIAL: u32 = 200;

impl RecentLengths {
    fn new() -> Self {
        RecentLengths {
            lengths: VecDeque::from([RECENT_LENGTHS_INITIAL]),
            sum: u64::from(RECENT_LENGTHS_INITIAL),
        }
    }

    fn mean(&self) -> f64 {
        self.sum as f64 / self.lengths.len() as f64
    }

    fn push(&mut self, len: u32) {
        if self.lengths.len() == RECENT_LENGTHS_CAPACITY {
            if let Some(old) = self.lengths.pop_front() {
                self.sum -= u64::from(old);
            }
        }
        self.lengths.push_back(len);
        self.sum += u64::from(len);
    }
}

/// Error for an auxiliary task the batched env cannot produce a target for.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("auxiliary task `{0}` has no supervised target (it is a reward task); pass it in the env config's reward shaping instead")]
pub struct NotSupervised(pub String);

/// `n` environments; env `r` draws its starts from NumPy's stream after `seed(seed + r)`.
///
/// After [`BatchedEnv::step`] the buffers hold, per env: the observation (the new episode's first one
/// if the env finished and was reset), the raw reward, the done flag, and one target per supervised
/// aux task describing the post-action state (the terminal state for finished envs; TP is computed
/// after the reset, so it is 0 on terminal steps).
#[derive(Debug, Clone)]
pub struct BatchedEnv {
    envs: Vec<MazeEnv>,
    tasks: Vec<AuxTask>,
    /// `n × 24` raw observations, float64 as the reference stacks them.
    pub obs: Vec<f64>,
    pub reward: Vec<f64>,
    pub done: Vec<bool>,
    /// `n × tasks.len()` targets, float32 (the training dtype).
    pub aux: Vec<f32>,
    /// Episodes that finished during the last step, in env order.
    pub finished: Vec<FinishedEpisode>,
    episode_return: Vec<f64>,
    recent_lengths: RecentLengths,
}

impl BatchedEnv {
    /// Builds `n` envs and resets them (`n × 24` observations are ready in `obs`).
    pub fn new(
        config: EnvConfig,
        n: usize,
        seed: u32,
        tasks: &[AuxTask],
    ) -> Result<Self, NotSupervised> {
        if let Some(t) = tasks.iter().find(|t| t.kind() == AuxKind::Reward) {
            return Err(NotSupervised(t.name().to_string()));
        }
        let envs = (0..n)
            .map(|r| MazeEnv::new(config, seed.wrapping_add(r as u32)))
            .collect();
        let mut b = BatchedEnv {
            envs,
            tasks: tasks.to_vec(),
            obs: vec![0.0; n * OBS_DIM],
            reward: vec![0.0; n],
            done: vec![false; n],
            aux: vec![0.0; n * tasks.len()],
            finished: Vec::new(),
            episode_return: vec![0.0; n],
            recent_lengths: RecentLengths::new(),
        };
        b.reset();
        Ok(b)
    }

    pub fn len(&self) -> usize {
        self.envs.len()
    }

    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    pub fn envs(&self) -> &[MazeEnv] {
        &self.envs
    }

    /// Supervised targets written to `aux`, in column order.
    pub fn tasks(&self) -> &[AuxTask] {
        &self.tasks
    }

    /// Writes the state of every env and the episode accumulators.
    pub fn save(&self, w: &mut crate::snapshot::Writer) {
        w.u64(self.envs.len() as u64);
        for e in &self.envs {
            e.save(w);
        }
        w.f64s(&self.episode_return);
        w.u32s(
            &self
                .recent_lengths
                .lengths
                .iter()
                .copied()
                .collect::<Vec<_>>(),
        );
    }

    /// Restores what [`BatchedEnv::save`] wrote (the env count must match).
    pub fn load(
        &mut self,
        r: &mut crate::snapshot::Reader,
    ) -> Result<(), crate::snapshot::SnapshotError> {
        let n = r.u64()?;
        if n != self.envs.len() as u64 {
            return Err(crate::snapshot::SnapshotError(format!(
                "{n} envs in the snapshot, {} configured",
                self.envs.len()
            )));
        }
        for (k, e) in self.envs.iter_mut().enumerate() {
            e.load(r)?;
            self.obs[k * OBS_DIM..(k + 1) * OBS_DIM].copy_from_slice(e.observation());
        }
        r.f64s_into(&mut self.episode_return)?;
        let lengths = r.u32s()?;
        self.recent_lengths.sum = lengths.iter().map(|&l| u64::from(l)).sum();
        self.recent_lengths.lengths = lengths.into();
        Ok(())
    }

    /// Resets every env (draws new starts) and clears the episode accumulators.
    pub fn reset(&mut self) {
        for (r, env) in self.envs.iter_mut().enumerate() {
            env.reset();
            self.obs[r * OBS_DIM..(r + 1) * OBS_DIM].copy_from_slice(env.observation());
        }
        self.episode_return.iter_mut().for_each(|v| *v = 0.0);
        self.done.iter_mut().for_each(|d| *d = false);
        self.reward.iter_mut().for_each(|v| *v = 0.0);
        self.finished.clear();
    }

    /// Steps every env with its action; finished envs are reset at once.
    ///
    /// # Panics
    /// If `actions.len()` differs from the number of envs (a caller bug, not user input).
    pub fn step(&mut self, actions: &[Action]) {
        assert_eq!(actions.len(), self.envs.len(), "one action per env");
        self.finished.clear();
        let mean_len = self.recent_lengths.mean();
        let k = self.tasks.len();
        for (r, (env, &action)) in self.envs.iter_mut().zip(actions).enumerate() {
            let out = env.step(action);
            self.reward[r] = out.reward;
            self.done[r] = out.done;
            self.episode_return[r] += out.reward;
            let pose = env.pose();
            let targets = &mut self.aux[r * k..(r + 1) * k];
            for (slot, task) in targets.iter_mut().zip(&self.tasks) {
                if let Some(v) = task.target(&pose) {
                    *slot = v as f32;
                }
            }
            if out.done {
                self.finished.push(FinishedEpisode {
                    env: r,
                    length: env.steps(),
                    ret: self.episode_return[r],
                    success: out.collision == Some(Obstacle::Goal),
                });
                self.episode_return[r] = 0.0;
                env.reset();
            }
            for (slot, task) in targets.iter_mut().zip(&self.tasks) {
                if *task == AuxTask::TerminalPrediction {
                    *slot = (f64::from(env.steps()) / mean_len) as f32;
                }
            }
            self.obs[r * OBS_DIM..(r + 1) * OBS_DIM].copy_from_slice(env.observation());
        }
        for ep in &self.finished {
            self.recent_lengths.push(ep.length);
        }
    }
}
