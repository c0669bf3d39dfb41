//! `gear_pair_node`: see `gear_pair_node --help`.

use gearphase_ros::{args, node};
use std::process::ExitCode;

fn main() -> ExitCode {
    let parsed = match args::parse(std::env::args().skip(1)) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("gear_pair_node: {e}");
            return ExitCode::from(2);
        }
    };
    match parsed {
        args::Cli::Help => {
            print!("{}", gearphase_ros::help());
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
