//! The `rioc` command line.

use clap::{Parser, Subcommand};
use rioc::cli;
use std::process::ExitCode;

/// Riemannian inverse optimal control of arm pointing movements.
#[derive(Debug, Parser)]
#[command(name = "rioc", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Identify the cost weights of one movement (CSV `t,shoulder,elbow`).
    Identify(cli::identify::IdentifyArgs),
    /// Write a synthetic movement (CSV) made by the DOC at given weights.
    Synth(cli::synth::SynthArgs),
    /// Benchmarks.
    #[command(subcommand)]
    Bench(cli::bench::BenchCommand),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Identify(args) => cli::identify::run(args),
        Command::Synth(args) => cli::synth::run(args),
        Command::Bench(cli::bench::BenchCommand::Ioc(args)) => cli::bench::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
