//! The `tether` binary: a thin shell over [`tether_runner::cli`]. Errors print with their whole
//! context chain (`{:#}`); bad input (and an unusable path or an inconsistent dataset) exits
//! with code 2, an incomplete dataset with 3, other failures with 1.

fn main() {
    match tether_runner::cli::run() {
        Ok(()) => {}
        Err(err) => {
            eprintln!("error: {err:#}");
            std::process::exit(tether_runner::exit_code(&err));
        }
    }
}
