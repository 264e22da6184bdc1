//! Grounding speed over the shipped corpus, like the paper's Table 4: DCG and ADCG inference
//! per instruction, by the number of objects in the world (bins of ten), with the shipped
//! models. Parsing is measured apart, since both models share it.
//!
//! `cargo bench -p grounding-service --bench grounding`

#![allow(clippy::unwrap_used, clippy::expect_used)]

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use grounding_service::corpus::format::{read_dir, shipped_dir};
use grounding_service::model::{Model, SHIPPED_ADCG, SHIPPED_DCG, infer};
use grounding_service::parse::{ParseTree, Parser};
use grounding_service::semantics::world::GroundingWorld;

/// Instructions timed per bin: enough to cover the constructs, few enough to finish.
const PER_BIN: usize = 24;

struct Case {
    world: GroundingWorld,
    text: String,
    tree: ParseTree,
}

fn corpus() -> Vec<Vec<Case>> {
    let (worlds, examples) = read_dir(&shipped_dir()).unwrap();
    let parser = Parser::shipped().unwrap();
    let mut bins: Vec<Vec<Case>> = (0..10).map(|_| Vec::new()).collect();
    for ex in &examples {
        let cw = &worlds[ex.world];
        let bin = (cw.object_count() / 10).min(9);
        if bins[bin].len() >= PER_BIN {
            continue;
        }
        let world = cw.grounding_world();
        let Some(tree) = parser.best(&ex.text, &world.names()) else {
            continue;
        };
        bins[bin].push(Case {
            world,
            text: ex.text.clone(),
            tree,
        });
    }
    bins
}

fn bench(c: &mut Criterion) {
    let bins = corpus();
    let models = [
        ("adcg", Model::from_bytes(SHIPPED_ADCG).unwrap()),
        ("dcg", Model::from_bytes(SHIPPED_DCG).unwrap()),
    ];
    for (name, model) in &models {
        let mut group = c.benchmark_group(format!("{name}/objects"));
        group.sample_size(10);
        for (bin, cases) in bins.iter().enumerate() {
            if cases.is_empty() {
                continue;
            }
            let label = format!("{}-{}", bin * 10, bin * 10 + 9);
            let mut next = 0;
            group.bench_function(BenchmarkId::from_parameter(label), |b| {
                b.iter(|| {
                    let case = &cases[next % cases.len()];
                    next += 1;
                    infer(model, &case.world, &case.tree)
                })
            });
        }
        group.finish();
    }
    let parser = Parser::shipped().unwrap();
    let mut group = c.benchmark_group("parse");
    group.sample_size(20);
    let cases: Vec<&Case> = bins.iter().flatten().collect();
    let mut next = 0;
    group.bench_function("cky", |b| {
        b.iter(|| {
            let case = cases[next % cases.len()];
            next += 1;
            parser.parse(&case.text, &case.world.names())
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
