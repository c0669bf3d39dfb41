//! `gear_pair_node`: see `gear_pair_node --help`.

use gearphase_ros::{args, node};
use std::process::ExitCode;

fn main() -> ExitCode {
    // Arguments as the OS gives them: one that is not UTF-8 is bad input, not a panic.
    let mut argv = Vec::new();
    for (i, a) in std::env::args_os().enumerate().skip(1) {
        match a.into_string() {
            Ok(s) => argv.push(s),
            Err(a) => {
                eprintln!(
                    "gear_pair_node: argument {i} ({}) is not UTF-8 text",
                    a.to_string_lossy()
                );
                return ExitCode::from(2);
            }
        }
    }
    let parsed = match args::parse(argv) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("gear_pair_node: {e}");
            return ExitCode::from(2);
        }
    };
    match parsed {
        args::Cli::Help => {
            use std::io::Write;
            // A reader that went away (`--help | head`) is not an error.
            let _ = write!(std::io::stdout(), "{}", gearphase_ros::help());
            ExitCode::SUCCESS
        }
        args::Cli::Version => {
            println!("gear_pair_node {}", env!("CARGO_PKG_VERSION"));
            ExitCode::SUCCESS
        }
        args::Cli::Run(a) => match node::run(a) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e @ node::StartError::Usage(_)) => {
                eprintln!("gear_pair_node: {e}");
                ExitCode::from(2)
            }
            Err(e) => {
                eprintln!("gear_pair_node: {e}");
                ExitCode::FAILURE
            }
        },
    }
}
