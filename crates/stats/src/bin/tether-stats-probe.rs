//! `tether-stats-probe`: reads a JSON array of requests on stdin, runs each through
//! `tether-stats` and prints a JSON array of results — the bridge the Python cross-checks
//! (tests/python/test_stats.py) use to compare this crate with SciPy and SALib on the same
//! numbers. Each request is an object with an `"op"` key (the estimator) and its arguments;
//! each result is `{"ok": …}` or `{"error": "message"}`. Unreadable input: a message on stderr
//! and exit code 2.

use serde::Deserialize;
use serde_json::{json, Value};
use std::io::Read;
use std::process::ExitCode;
use tether_stats::proportions::{self, BoundMethod, PairedTable};
use tether_stats::{means, multiple, quantiles, sensitivity, special, twosample, Result};

#[derive(Deserialize)]
#[serde(tag = "op", rename_all = "snake_case", deny_unknown_fields)]
enum Request {
    Wilson {
        k: u64,
        n: u64,
        confidence: f64,
    },
    ClopperPearson {
        k: u64,
        n: u64,
        confidence: f64,
    },
    UpperBound {
        k: u64,
        n: u64,
        confidence: f64,
        exact: bool,
    },
    ZeroEventN {
        c: f64,
        confidence: f64,
        exact: bool,
    },
    NewcombeDifference {
        k1: u64,
        n1: u64,
        k2: u64,
        n2: u64,
        confidence: f64,
    },
    ScoreTest {
        k1: u64,
        n1: u64,
        k2: u64,
        n2: u64,
    },
    Mcnemar {
        table: PairedTable,
    },
    NewcombePaired {
        table: PairedTable,
        confidence: f64,
    },
    TQuantile {
        p: f64,
        df: f64,
    },
    StudentT {
        x: Vec<f64>,
        confidence: f64,
    },
    Welch {
        x: Vec<f64>,
        y: Vec<f64>,
        confidence: f64,
    },
    Paired {
        a: Vec<f64>,
        b: Vec<f64>,
        confidence: f64,
    },
    BcaMean {
        x: Vec<f64>,
        confidence: f64,
        resamples: usize,
        seed: u64,
    },
    SampleQuantile {
        x: Vec<f64>,
        p: f64,
    },
    QuantileInterval {
        x: Vec<f64>,
        p: f64,
        confidence: f64,
    },
    #[serde(rename = "ks_2samp")]
    Ks2samp {
        x: Vec<f64>,
        y: Vec<f64>,
    },
    AndersonKsamp {
        samples: Vec<Vec<f64>>,
        midrank: bool,
    },
    Spearman {
        x: Vec<f64>,
        y: Vec<f64>,
        confidence: f64,
    },
    Prcc {
        inputs: Vec<Vec<f64>>,
        output: Vec<f64>,
        confidence: f64,
    },
    SaltelliLayout {
        base: Vec<f64>,
        n: usize,
        k: usize,
    },
    Sobol {
        y: Vec<f64>,
        k: usize,
        confidence: f64,
        resamples: usize,
        seed: u64,
    },
    Holm {
        p: Vec<f64>,
    },
    Bonferroni {
        p: Vec<f64>,
    },
}

fn bound(exact: bool) -> BoundMethod {
    if exact {
        BoundMethod::ClopperPearson
    } else {
        BoundMethod::Wilson
    }
}

fn to_value<T: serde::Serialize>(r: Result<T>) -> Value {
    match r {
        Ok(v) => json!({ "ok": v }),
        Err(e) => json!({ "error": e.to_string() }),
    }
}

fn proportion_op(req: &Request) -> Option<Value> {
    use Request::*;
    Some(match req {
        Wilson { k, n, confidence } => to_value(proportions::wilson(*k, *n, *confidence)),
        ClopperPearson { k, n, confidence } => {
            to_value(proportions::clopper_pearson(*k, *n, *confidence))
        }
        UpperBound {
            k,
            n,
            confidence,
            exact,
        } => to_value(proportions::upper_bound(*k, *n, *confidence, bound(*exact))),
        ZeroEventN {
            c,
            confidence,
            exact,
        } => to_value(proportions::zero_event_n(*c, *confidence, bound(*exact))),
        NewcombeDifference {
            k1,
            n1,
            k2,
            n2,
            confidence,
        } => to_value(proportions::newcombe_difference(
            *k1,
            *n1,
            *k2,
            *n2,
            *confidence,
        )),
        ScoreTest { k1, n1, k2, n2 } => {
            to_value(proportions::two_proportion_score_test(*k1, *n1, *k2, *n2))
        }
        Mcnemar { table } => to_value(Ok(proportions::mcnemar_exact(table))),
        NewcombePaired { table, confidence } => {
            to_value(proportions::newcombe_paired_difference(table, *confidence))
        }
        _ => return None,
    })
}

fn sample_op(req: &Request) -> Option<Value> {
    use Request::*;
    Some(match req {
        TQuantile { p, df } => to_value(Ok(special::t_quantile(*p, *df))),
        StudentT { x, confidence } => to_value(means::student_t(x, *confidence)),
        Welch { x, y, confidence } => to_value(means::welch_difference(x, y, *confidence)),
        Paired { a, b, confidence } => to_value(means::paired_difference(a, b, *confidence)),
        BcaMean {
            x,
            confidence,
            resamples,
            seed,
        } => to_value(means::bca_mean(x, *confidence, *resamples, *seed)),
        SampleQuantile { x, p } => to_value(quantiles::sample_quantile(x, *p)),
        QuantileInterval { x, p, confidence } => {
            to_value(quantiles::quantile_interval(x, *p, *confidence))
        }
        Ks2samp { x, y } => to_value(twosample::ks_2samp(x, y)),
        AndersonKsamp { samples, midrank } => {
            let s: Vec<&[f64]> = samples.iter().map(Vec::as_slice).collect();
            to_value(twosample::anderson_ksamp(&s, *midrank))
        }
        _ => return None,
    })
}

fn sensitivity_op(req: &Request) -> Option<Value> {
    use Request::*;
    Some(match req {
        Spearman { x, y, confidence } => to_value(sensitivity::spearman(x, y, *confidence)),
        Prcc {
            inputs,
            output,
            confidence,
        } => {
            let cols: Vec<&[f64]> = inputs.iter().map(Vec::as_slice).collect();
            to_value(sensitivity::prcc(&cols, output, *confidence))
        }
        SaltelliLayout { base, n, k } => to_value(sensitivity::saltelli_layout(base, *n, *k)),
        Sobol {
            y,
            k,
            confidence,
            resamples,
            seed,
        } => to_value(sensitivity::sobol_indices(
            y,
            *k,
            *confidence,
            *resamples,
            *seed,
        )),
        Holm { p } => to_value(Ok(multiple::holm(p))),
        Bonferroni { p } => to_value(Ok(multiple::bonferroni(p))),
        _ => return None,
    })
}

fn run(req: &Request) -> Value {
    proportion_op(req)
        .or_else(|| sample_op(req))
        .or_else(|| sensitivity_op(req))
        .unwrap_or_else(|| json!({ "error": "operation not handled" }))
}

fn main() -> ExitCode {
    let mut input = String::new();
    if let Err(e) = std::io::stdin().read_to_string(&mut input) {
        eprintln!("tether-stats-probe: reading stdin: {e}");
        return ExitCode::from(2);
    }
    let requests: Vec<Request> = match serde_json::from_str(&input) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("tether-stats-probe: stdin: expected a JSON array of requests: {e}");
            return ExitCode::from(2);
        }
    };
    let results: Vec<Value> = requests.iter().map(run).collect();
    println!("{}", Value::Array(results));
    ExitCode::SUCCESS
}
