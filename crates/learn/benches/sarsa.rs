//! SARSA environment steps per second on the grid backend: whole paper runs (1000 episodes ×
//! ≤ 100 steps, fresh Q-table, 90% oracle, Algorithm 2), single thread.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use tabletop_grid::Scene;
use tabletop_learn::{DEFAULT_DENSE_BUDGET, Method, Mode, RunSpec, SarsaConfig};

fn paper_run(width: u32, height: u32) -> RunSpec {
    RunSpec {
        scene: Scene::paper(width, height).unwrap(),
        method: Method::oracle(0.9, Mode::Explore),
        sarsa: SarsaConfig::default(),
        episodes: 1000,
        max_steps: 100,
        seed: 7,
        eval_episodes: 0,
        dense_budget: DEFAULT_DENSE_BUDGET,
    }
}

fn sarsa(c: &mut Criterion) {
    let mut group = c.benchmark_group("sarsa_run");
    for (w, h) in [(3, 1), (6, 1), (3, 2)] {
        let spec = paper_run(w, h);
        let steps: u64 = spec.run().records.iter().map(|r| r.steps as u64).sum();
        group.throughput(Throughput::Elements(steps));
        group.bench_function(format!("{w}x{h}"), |b| b.iter(|| spec.run()));
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = sarsa
}
criterion_main!(benches);
