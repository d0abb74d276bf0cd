//! Companion of `benches/evaluate.rs` for instruction counts and for the peers' harnesses:
//!
//! ```sh
//! evalcount list                          # artifact name, file, regions, ntheta, nu
//! evalcount states NAME FILE              # write the benchmark states of NAME (see read_states)
//! evalcount run IMPL NAME FILE N          # evaluate the first N states of FILE with IMPL
//! ```
//! IMPL: c_double, c_float, rust_f64, rust_f32, tree, sequential. `run` does the same work
//! whatever N is except the loop, so `valgrind --tool=callgrind` of N = 0 and N = all gives the
//! instructions per evaluation by difference (bench/peers/eval_compare.sh does this).

use std::path::Path;
use tessera_tests::evalbench::{read_states, write_states, BenchSet, Impl, RUST_CONTROLLERS};

fn set_by_name(name: &str, states: Option<Vec<Vec<f64>>>) -> BenchSet {
    for r in RUST_CONTROLLERS {
        let a = tessera_tests::evalbench::load(r.0);
        if a.name == name {
            return BenchSet::new(r.0, states);
        }
    }
    panic!("no controller named {name} (see `evalcount list`)");
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args
        .iter()
        .map(String::as_str)
        .collect::<Vec<_>>()
        .as_slice()
    {
        ["list"] => {
            for r in RUST_CONTROLLERS {
                let a = tessera_tests::evalbench::load(r.0);
                println!(
                    "{} {} {} {} {}",
                    a.name,
                    r.0,
                    a.regions.len(),
                    a.dimensions.ntheta,
                    a.dimensions.nout
                );
            }
        }
        ["states", name, file] => {
            let set = set_by_name(name, None);
            write_states(Path::new(file), &set.states).unwrap();
            let ok = set.run(Impl::Sequential, set.states.len());
            eprintln!(
                "{name}: {} states ({ok} feasible) -> {file}",
                set.states.len()
            );
        }
        ["run", imp, name, file, n] => {
            let imp = Impl::parse(imp).expect("IMPL");
            let states = read_states(Path::new(file));
            let n: usize = n.parse().unwrap();
            assert!(n <= states.len());
            let set = set_by_name(name, Some(states));
            let ok = set.run(imp, n);
            println!("{} {name} n={n} ok={ok}", imp.label());
        }
        _ => {
            eprintln!("usage: evalcount list | states NAME FILE | run IMPL NAME FILE N");
            std::process::exit(2);
        }
    }
}
