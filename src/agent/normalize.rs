//! Observation and reward normalisation as SB3's `VecNormalize(gamma=0.99)` does it (§D.2).

/// Running mean and (population) variance with Chan's parallel update; float64 as in SB3.
#[derive(Debug, Clone, PartialEq)]
pub struct RunningMeanStd {
    pub mean: Vec<f64>,
    pub var: Vec<f64>,
    pub count: f64,
}

impl RunningMeanStd {
    pub fn new(dim: usize) -> Self {
        RunningMeanStd {
            mean: vec![0.0; dim],
            var: vec![1.0; dim],
            count: 1e-4,
        }
    }

    /// Folds in a batch of `rows.len() / dim` rows.
    pub fn update(&mut self, rows: &[f64]) {
        let dim = self.mean.len();
        let n = rows.len() / dim;
        if n == 0 {
            return;
        }
        let nf = n as f64;
        let mut b_mean = vec![0.0; dim];
        for row in rows.chunks_exact(dim) {
            for (m, v) in b_mean.iter_mut().zip(row) {
                *m += v;
            }
        }
        b_mean.iter_mut().for_each(|m| *m /= nf);
        let mut b_var = vec![0.0; dim];
        for row in rows.chunks_exact(dim) {
            for ((s, v), m) in b_var.iter_mut().zip(row).zip(&b_mean) {
                *s += (v - m) * (v - m);
            }
        }
        b_var.iter_mut().for_each(|s| *s /= nf);
        let tot = self.count + nf;
        for k in 0..dim {
            let delta = b_mean[k] - self.mean[k];
            self.mean[k] += delta * nf / tot;
            let m_a = self.var[k] * self.count;
            let m_b = b_var[k] * nf;
            self.var[k] = (m_a + m_b + delta * delta * self.count * nf / tot) / tot;
        }
        self.count = tot;
    }
}

/// Clip of normalised observations and rewards.
pub const CLIP: f64 = 10.0;
/// Variance epsilon.
pub const EPSILON: f64 = 1e-8;

/// Training-mode normaliser of a batch of envs.
#[derive(Debug, Clone, PartialEq)]
pub struct VecNormalize {
    pub obs_rms: RunningMeanStd,
    pub ret_rms: RunningMeanStd,
    returns: Vec<f64>,
    gamma: f64,
}

impl VecNormalize {
    pub fn new(obs_dim: usize, envs: usize, gamma: f64) -> Self {
        VecNormalize {
            obs_rms: RunningMeanStd::new(obs_dim),
            ret_rms: RunningMeanStd::new(1),
            returns: vec![0.0; envs],
            gamma,
        }
    }

    pub fn save(&self, w: &mut crate::snapshot::Writer) {
        for rms in [&self.obs_rms, &self.ret_rms] {
            w.f64s(&rms.mean);
            w.f64s(&rms.var);
            w.f64(rms.count);
        }
        w.f64s(&self.returns);
    }

    pub fn load(
        &mut self,
        r: &mut crate::snapshot::Reader,
    ) -> Result<(), crate::snapshot::SnapshotError> {
        for rms in [&mut self.obs_rms, &mut self.ret_rms] {
            r.f64s_into(&mut rms.mean)?;
            r.f64s_into(&mut rms.var)?;
            rms.count = r.f64()?;
        }
        r.f64s_into(&mut self.returns)
    }

    /// At reset: the return accumulators restart and the initial observations update `obs_rms`.
    pub fn reset(&mut self, raw_obs: &[f64], out: &mut [f32]) {
        self.returns.iter_mut().for_each(|r| *r = 0.0);
        self.obs_rms.update(raw_obs);
        normalize_obs(&self.obs_rms, raw_obs, out);
    }

    /// After a step: update statistics, write normalised observations and rewards.
    pub fn step(
        &mut self,
        raw_obs: &[f64],
        rewards: &[f64],
        dones: &[bool],
        obs_out: &mut [f32],
        rew_out: &mut [f32],
    ) {
        self.obs_rms.update(raw_obs);
        for (ret, r) in self.returns.iter_mut().zip(rewards) {
            *ret = *ret * self.gamma + r;
        }
        self.ret_rms.update(&self.returns);
        normalize_obs(&self.obs_rms, raw_obs, obs_out);
        let scale = (self.ret_rms.var[0] + EPSILON).sqrt();
        for (o, r) in rew_out.iter_mut().zip(rewards) {
            *o = (r / scale).clamp(-CLIP, CLIP) as f32;
        }
        for (ret, &d) in self.returns.iter_mut().zip(dones) {
            if d {
                *ret = 0.0;
            }
        }
    }
}

/// `clip((o − mean)/√(var + 1e-8), ±10)` cast to f32 (also the eval-mode transform).
pub fn normalize_obs(rms: &RunningMeanStd, raw: &[f64], out: &mut [f32]) {
    let dim = rms.mean.len();
    for (row_in, row_out) in raw.chunks_exact(dim).zip(out.chunks_exact_mut(dim)) {
        for k in 0..dim {
            let v = (row_in[k] - rms.mean[k]) / (rms.var[k] + EPSILON).sqrt();
            row_out[k] = v.clamp(-CLIP, CLIP) as f32;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn running_stats_equal_batch_stats_after_many_updates() {
        let data: Vec<f64> = (0..1000).map(|k| ((k * 37) % 101) as f64 * 0.1).collect();
        let mut rms = RunningMeanStd::new(1);
        for chunk in data.chunks(100) {
            rms.update(chunk);
        }
        let mean = data.iter().sum::<f64>() / 1000.0;
        let var = data.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / 1000.0;
        assert!((rms.mean[0] - mean).abs() < 1e-6, "{} {mean}", rms.mean[0]);
        assert!((rms.var[0] - var).abs() < 1e-5, "{} {var}", rms.var[0]);
        assert!((rms.count - 1000.0001).abs() < 1e-9);
    }

    #[test]
    fn goal_reward_is_scaled_by_return_std_and_clipped() {
        let mut vn = VecNormalize::new(1, 2, 0.99);
        let mut o = vec![0.0f32; 2];
        let mut r = vec![0.0f32; 2];
        vn.reset(&[0.0, 0.0], &mut o);
        vn.step(&[1.0, 1.0], &[1.0, 0.0], &[true, false], &mut o, &mut r);
        assert_eq!(r[1], 0.0);
        // ret_rms after one update from (mean 0, var 1, count 1e-4) with batch [1, 0]: var ≈ 0.25.
        let want = (1.0 / (vn.ret_rms.var[0] + 1e-8).sqrt()).min(10.0) as f32;
        assert!((r[0] - want).abs() < 1e-6);
        assert!(r[0] > 1.9 && r[0] < 2.1, "{}", r[0]);
        // The finished env's return accumulator restarted.
        vn.step(&[1.0, 1.0], &[0.0, 0.0], &[false, false], &mut o, &mut r);
        assert_eq!(r, vec![0.0, 0.0]);
    }
}
