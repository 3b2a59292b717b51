//! Criterion benchmark of the environment: one env step and one 100-env batched step, random actions.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use mwm_pipe::envs::BatchedEnv;
use mwm_pipe::maze::rng::FastRng;
use mwm_pipe::maze::{Action, EnvConfig, MazeEnv, Variant};

fn env_steps(c: &mut Criterion) {
    let config = EnvConfig::new(Variant::NorthPoster.layout());
    let mut group = c.benchmark_group("env");
    let mut rng = FastRng::new(1);
    let mut env = MazeEnv::new(config, 0);
    env.reset();
    group.throughput(Throughput::Elements(1));
    group.bench_function("single_step", |b| {
        b.iter(|| {
            if env.step(Action::ALL[rng.below(4) as usize]).done {
                env.reset();
            }
        })
    });
    let mut batch = BatchedEnv::new(config, 100, 0, &[]).expect("no aux tasks");
    let mut actions = vec![Action::Nothing; 100];
    group.throughput(Throughput::Elements(100));
    group.bench_function("batched_100_step", |b| {
        b.iter(|| {
            for a in actions.iter_mut() {
                *a = Action::ALL[rng.below(4) as usize];
            }
            batch.step(&actions);
        })
    });
    group.finish();
}

criterion_group!(benches, env_steps);
criterion_main!(benches);
