//! Time per evaluation of the controllers in `generated/`: generated C (double as checked in,
//! float emitted by `build.rs`), generated Rust (`include_controller!`, f64 and f32), the tree
//! evaluator (`tessera::tree::evaluate_tree`) and sequential search (`tessera::evaluate`), each
//! on the same fixed states (`tessera_tests::evalbench::bench_states`: 10 000 feasible states
//! and 1 000 outside the feasible set, shuffled). One benchmark iteration evaluates all 11 000
//! states, so ns per evaluation = the reported time / 11 000 (divan's item throughput shows the
//! same). The boundary checks are always on: outside states return "outside".
//!
//! ```sh
//! cargo bench -p tessera-tests --bench evaluate
//! ```
//! `bench/peers/eval_compare.sh` runs this next to the peers and prints the table.

use divan::counter::ItemsCount;
use divan::Bencher;
use std::sync::OnceLock;
use tessera_tests::evalbench::{BenchSet, Impl, RUST_CONTROLLERS};

fn sets() -> &'static Vec<BenchSet> {
    static SETS: OnceLock<Vec<BenchSet>> = OnceLock::new();
    SETS.get_or_init(|| {
        RUST_CONTROLLERS
            .iter()
            .map(|r| BenchSet::new(r.0, None))
            .collect()
    })
}

fn names() -> Vec<&'static str> {
    sets().iter().map(|s| s.artifact.name.as_str()).collect()
}

fn bench(bencher: Bencher, name: &str, imp: Impl) {
    let set = sets().iter().find(|s| s.artifact.name == name).unwrap();
    let n = set.states.len();
    bencher
        .counter(ItemsCount::new(n))
        .bench(|| set.run(imp, n));
}

#[divan::bench(args = names())]
fn c_double(b: Bencher, name: &str) {
    bench(b, name, Impl::CDouble)
}
#[divan::bench(args = names())]
fn c_float(b: Bencher, name: &str) {
    bench(b, name, Impl::CFloat)
}
#[divan::bench(args = names())]
fn rust_f64(b: Bencher, name: &str) {
    bench(b, name, Impl::RustF64)
}
#[divan::bench(args = names())]
fn rust_f32(b: Bencher, name: &str) {
    bench(b, name, Impl::RustF32)
}
#[divan::bench(args = names())]
fn tree(b: Bencher, name: &str) {
    bench(b, name, Impl::Tree)
}
#[divan::bench(args = names(), sample_count = 20)]
fn sequential(b: Bencher, name: &str) {
    bench(b, name, Impl::Sequential)
}

fn main() {
    divan::main();
}
