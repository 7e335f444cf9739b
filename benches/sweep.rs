//! One sweep cell: 20 seeded trials (r = 40 px, 20 stickers, 5-frame
//! window) rendered and measured with all four methods, on one core.

use criterion::{Criterion, criterion_group, criterion_main};
use spinbench::sweep::grid::{DEFAULT_SWEEP, SweepConfig};
use spinbench::sweep::run::run_cell;

fn bench(c: &mut Criterion) {
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let cfg = SweepConfig::from_toml(DEFAULT_SWEEP).unwrap();
    let cell = *cfg
        .cells()
        .iter()
        .find(|c| {
            c.polar_deg == 45.0
                && c.deg_per_frame == 6.0
                && c.sticker_count == 20
                && c.radius_px == 40.0
                && c.window == 5
                && c.noise_dn == 2.0
                && c.sticker_size == 0.1
        })
        .unwrap();
    c.bench_function("sweep cell: 20 trials x 4 methods, r=40px (1 core)", |b| {
        b.iter(|| one.install(|| run_cell(&cfg, &cell).len()))
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = bench
}
criterion_main!(benches);
