//! The long fuzz mode: `tether-fuzz [--target spec|params|parquet|all] [--executions N]
//! [--seed S] [--save DIR]`. Prints executions, acceptance and the slowest execution per target;
//! saves each finding under DIR/<target>/ (default `crates/fuzz/corpus`, replayed by the
//! regression test) and exits 1 if there was any.

use std::path::PathBuf;
use tether_fuzz::{campaign, quiet_panics, Target};

fn main() {
    match run() {
        Ok(0) => {}
        Ok(_) => std::process::exit(1),
        Err(msg) => {
            eprintln!("error: {msg}");
            std::process::exit(2);
        }
    }
}

struct Args {
    targets: Vec<Target>,
    executions: u64,
    seed: u64,
    save: PathBuf,
}

fn parse() -> Result<Args, String> {
    let mut a = Args {
        targets: Target::ALL.to_vec(),
        executions: 100_000,
        seed: 1,
        save: PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/corpus")),
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let mut value = || it.next().ok_or(format!("{flag}: expected a value"));
        match flag.as_str() {
            "--target" => {
                let v = value()?;
                a.targets = match v.as_str() {
                    "all" => Target::ALL.to_vec(),
                    name => vec![Target::by_name(name).ok_or(format!(
                        "--target {name}: expected spec, params, parquet or all"
                    ))?],
                }
            }
            "--executions" => {
                let v = value()?;
                a.executions = v
                    .parse()
                    .map_err(|_| format!("--executions {v}: expected a whole number"))?
            }
            "--seed" => {
                let v = value()?;
                a.seed = v
                    .parse()
                    .map_err(|_| format!("--seed {v}: expected a whole number"))?
            }
            "--save" => a.save = PathBuf::from(value()?),
            other => return Err(format!("unknown argument `{other}`")),
        }
    }
    Ok(a)
}

fn run() -> Result<usize, String> {
    let args = parse()?;
    quiet_panics();
    let mut findings = 0;
    for target in args.targets {
        let started = std::time::Instant::now();
        let r = campaign(target, args.seed, args.executions, 50);
        let secs = started.elapsed().as_secs_f64();
        println!(
            "{:<8} {:>9} executions in {:>7.1} s ({:>7.0}/s): {} accepted, {} rejected, {} simulated, slowest {:.3} s, {} findings",
            target.name(),
            r.executions,
            secs,
            r.executions as f64 / secs,
            r.accepted,
            r.rejected,
            r.simulated,
            r.slowest_s,
            r.findings.len()
        );
        for f in &r.findings {
            let dir = args.save.join(target.name());
            std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
            let path = dir.join(format!(
                "seed{}-exec{}.{}",
                args.seed,
                f.execution,
                target.extension()
            ));
            std::fs::write(&path, &f.input).map_err(|e| format!("{}: {e}", path.display()))?;
            println!(
                "  execution {}: {} -> {}",
                f.execution,
                f.what,
                path.display()
            );
        }
        findings += r.findings.len();
    }
    Ok(findings)
}
