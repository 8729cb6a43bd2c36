//! The `rioc` command: DOC solves, identification, the ROS 2 node and the replay harness.

use clap::{Parser, Subcommand};

#[derive(Debug, Parser)]
#[command(name = "rioc", version, about = "Riemannian inverse optimal control of arm pointing movements")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Solve one arm pointing DOC and print the optimal movement as JSON.
    Doc(rioc::cli::doc::DocArgs),
}

fn main() {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Doc(args) => rioc::cli::doc::run(args),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(2);
    }
}
